#include "sc/ui/controls_panel.h"

#include "sc/drivers/plc_icd.h"

#include <QComboBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>
#include <QSlider>
#include <QVBoxLayout>

namespace sc::ui {

namespace {
QPushButton *button(const QString &text, const QString &name, const QKeySequence &key, QWidget *parent)
{
    auto *b = new QPushButton(text, parent);
    b->setObjectName(name);
    b->setShortcut(key);
    b->setToolTip(QStringLiteral("%1 (%2)").arg(text.split(QLatin1Char('\n')).first(), key.toString()));
    return b;
}
} // namespace

ControlsPanel::ControlsPanel(QWidget *parent) : QWidget(parent)
{
    setObjectName(QStringLiteral("controlsView"));
    auto *row = new QHBoxLayout(this);
    row->setContentsMargins(8, 4, 8, 4);
    m_enable = button(tr("Drives on\nF2"), QStringLiteral("enableButton"), QKeySequence(Qt::Key_F2), this);
    m_teleop = button(tr("Teleop on\nF3"), QStringLiteral("teleopButton"), QKeySequence(Qt::Key_F3), this);
    m_reset = button(tr("Reset\nF8"), QStringLiteral("resetButton"), QKeySequence(Qt::Key_F8), this);
    m_record = button(tr("Record\nF4"), QStringLiteral("recordButton"), QKeySequence(Qt::Key_F4), this);
    m_pause = button(tr("Pause\nF6"), QStringLiteral("pauseButton"), QKeySequence(Qt::Key_F6), this);
    m_snapshot = button(tr("Snapshot\nF5"), QStringLiteral("snapshotButton"), QKeySequence(Qt::Key_F5), this);
    m_technician = button(tr("Technician\nF9"), QStringLiteral("technicianButton"), QKeySequence(Qt::Key_F9), this);
    for (QPushButton *b : {m_enable, m_teleop, m_reset, m_record, m_pause, m_snapshot, m_technician})
        row->addWidget(b);

    auto *scaleBox = new QVBoxLayout;
    m_scaleLabel = new QLabel(this);
    m_scaleLabel->setObjectName(QStringLiteral("scaleLabel"));
    m_scale = new QSlider(Qt::Horizontal, this);
    m_scale->setObjectName(QStringLiteral("scaleSlider"));
    m_scale->setRange(5, 100); // hundredths
    m_scale->setMinimumWidth(150);
    m_scaleLabel->setStyleSheet(QStringLiteral("font-size: 11pt;"));
    m_scale->setToolTip(tr("Motion scale 0.05–1.0 (+ / − keys)"));
    scaleBox->addWidget(m_scaleLabel);
    scaleBox->addWidget(m_scale);
    row->addLayout(scaleBox);
    m_tool = new QComboBox(this);
    m_tool->setObjectName(QStringLiteral("toolCombo"));
    m_tool->addItem(tr("Endoscope"), static_cast<int>(core::ToolKind::Endoscope));
    m_tool->addItem(tr("Instrument"), static_cast<int>(core::ToolKind::Instrument));
    m_tool->setToolTip(tr("Tool profile: only while the drives are off"));
    m_tool->setMinimumWidth(150);
    row->addWidget(m_tool);
    row->addStretch(1);
    setMotionScale(0.2);

    connect(m_enable, &QPushButton::clicked, this, [this] {
        emit requestRaised(m_drivesOn ? core::Request::Disable : core::Request::Enable);
    });
    connect(m_teleop, &QPushButton::clicked, this, [this] {
        emit requestRaised(m_state == core::SystemState::Teleoperation ? core::Request::DisengageTeleop : core::Request::EngageTeleop);
    });
    connect(m_reset, &QPushButton::clicked, this, [this] {
        emit requestRaised(m_state == core::SystemState::EStop ? core::Request::ResetEStop : core::Request::ResetFault);
    });
    connect(m_record, &QPushButton::clicked, this, [this] { emit recordToggled(!m_recording); });
    connect(m_pause, &QPushButton::clicked, this, [this] { emit pauseToggled(!m_paused); });
    connect(m_snapshot, &QPushButton::clicked, this, &ControlsPanel::snapshotRequested);
    connect(m_technician, &QPushButton::clicked, this, &ControlsPanel::technicianRequested);
    connect(m_scale, &QSlider::valueChanged, this, [this](int v) {
        m_scaleLabel->setText(tr("Motion scale %1").arg(v / 100.0, 0, 'f', 2));
        emit motionScaleChanged(v / 100.0);
    });
    connect(m_tool, &QComboBox::activated, this, [this](int index) {
        emit toolChanged(static_cast<core::ToolKind>(m_tool->itemData(index).toInt()));
    });
    updateSnapshot(drivers::ControlSnapshot{});
    setRecording(false, false);
}

void ControlsPanel::updateSnapshot(const drivers::ControlSnapshot &s)
{
    m_state = s.state;
    using S = core::SystemState;
    const bool powered = s.state == S::Enabled || s.state == S::Homing || s.state == S::Ready
                      || s.state == S::Teleoperation || s.state == S::Moving;
    // "Drives off" in a powered state, and in a fault the console found, where the PLC keeps them
    // on and holding (HZ-041). Not in CONNECTED: there the PLC still reports them on for a moment
    // after Drives off (a click then would be taken back), and the supervisor switches off by
    // itself drives that stay on there.
    const bool plcDrivesOn = (s.plcStatus & drivers::icd::status::Enabled) != 0;
    m_drivesOn = powered || (s.state == S::Fault && plcDrivesOn);
    m_enable->setText(m_drivesOn ? tr("Drives off\nF2") : tr("Drives on\nF2"));
    m_enable->setEnabled(m_drivesOn || s.state == S::Connected);
    m_teleop->setText(s.state == S::Teleoperation ? tr("Teleop off\nF3") : tr("Teleop on\nF3"));
    m_teleop->setEnabled(s.state == S::Ready || s.state == S::Teleoperation);
    m_reset->setText(s.state == S::EStop ? tr("Reset E-stop\nF8") : tr("Reset fault\nF8"));
    m_reset->setEnabled(s.state == S::Fault || s.state == S::EStop);
    m_tool->setEnabled(!powered);
    m_tool->setCurrentIndex(m_tool->findData(static_cast<int>(s.tool)));
}

void ControlsPanel::setRecording(bool recording, bool paused)
{
    m_recording = recording;
    m_paused = paused;
    m_record->setText(recording ? tr("Stop rec\nF4") : tr("Record\nF4"));
    m_record->setStyleSheet(recording ? QStringLiteral("background: #8e1b1b;") : QString());
    m_pause->setEnabled(recording);
    m_pause->setText(paused ? tr("Resume\nF6") : tr("Pause\nF6"));
}

void ControlsPanel::setMotionScale(double scale)
{
    m_scale->setValue(static_cast<int>(std::lround(scale * 100.0)));
    m_scaleLabel->setText(tr("Motion scale %1").arg(m_scale->value() / 100.0, 0, 'f', 2));
}

void ControlsPanel::setTool(core::ToolKind tool)
{
    m_tool->setCurrentIndex(m_tool->findData(static_cast<int>(tool)));
}

} // namespace sc::ui
