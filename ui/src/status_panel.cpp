#include "sc/ui/status_panel.h"

#include "sc/drivers/technician_access.h"

#include <QFontMetrics>
#include <QGridLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QProgressBar>
#include <QPushButton>
#include <QRegularExpression>
#include <QVBoxLayout>

#include <cmath>
#include <numbers>

namespace sc::ui {

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

QLabel *heading(const QString &text, QWidget *parent)
{
    auto *l = new QLabel(text, parent);
    l->setProperty("role", "heading");
    return l;
}

QLabel *value(QWidget *parent, const QString &name)
{
    auto *l = new QLabel(parent);
    l->setProperty("role", "value");
    l->setObjectName(name);
    l->setTextFormat(Qt::RichText);
    return l;
}

QString healthColor(drivers::LinkHealth h)
{
    switch (h) {
    case drivers::LinkHealth::Up: return QStringLiteral("#66bb6a");
    case drivers::LinkHealth::Connecting: return QStringLiteral("#ffca28");
    case drivers::LinkHealth::Lost: return QStringLiteral("#ef5350");
    case drivers::LinkHealth::Down: return QStringLiteral("#ef5350");
    case drivers::LinkHealth::Unused: return QStringLiteral("#78909c");
    }
    return QStringLiteral("#ffffff");
}

} // namespace

QColor stateColor(core::SystemState s)
{
    switch (s) {
    case core::SystemState::Disconnected: return QColor(0x78, 0x90, 0x9c);
    case core::SystemState::Connected: return QColor(0x90, 0xa4, 0xae);
    case core::SystemState::Enabled: return QColor(0x42, 0xa5, 0xf5);
    case core::SystemState::Homing: return QColor(0xff, 0xca, 0x28);
    case core::SystemState::Ready: return QColor(0x66, 0xbb, 0x6a);
    case core::SystemState::Teleoperation: return QColor(0x26, 0xc6, 0xda);
    case core::SystemState::Moving: return QColor(0xff, 0xa7, 0x26);
    case core::SystemState::Fault: return QColor(0xef, 0x53, 0x50);
    case core::SystemState::EStop: return QColor(0xd5, 0x00, 0x00);
    }
    return Qt::white;
}

StatusPanel::StatusPanel(const drivers::Config &config, QWidget *parent) : QWidget(parent), m_config(config)
{
    setObjectName(QStringLiteral("statusView"));
    auto *layout = new QVBoxLayout(this);
    layout->setContentsMargins(10, 10, 10, 10);
    layout->setSpacing(4);

    m_state = new QLabel(this);
    m_state->setObjectName(QStringLiteral("stateBanner"));
    m_state->setAlignment(Qt::AlignCenter);
    m_state->setMinimumHeight(48);
    layout->addWidget(m_state);
    m_fault = value(this, QStringLiteral("faultText"));
    m_fault->setWordWrap(true);
    m_hint = value(this, QStringLiteral("faultHint"));
    m_hint->setWordWrap(true);
    layout->addWidget(m_fault);
    layout->addWidget(m_hint);
    m_security = value(this, QStringLiteral("securityWarning"));
    m_security->setWordWrap(true);
    m_security->setStyleSheet(QStringLiteral("color: #ffd54f; font-size: 11pt;"));
    layout->addWidget(m_security);
    m_remote = new QPushButton(this);
    m_remote->setObjectName(QStringLiteral("remoteToggle"));
    m_remote->setCheckable(true);
    m_remote->setToolTip(tr("Hand control to a remote DDS/ROS 2 client (servo_jp, servo_cp, state_command). "
                            "Taken back by a click, the clutch, an E-stop or a fault. DDS has no authentication."));
    layout->addWidget(m_remote);
    connect(m_remote, &QPushButton::clicked, this, [this](bool on) { emit remoteToggled(on); });
    m_selfTest = value(this, QStringLiteral("selfTestStatus"));
    m_selfTest->setWordWrap(true);
    m_selfTest->setVisible(false);
    layout->addWidget(m_selfTest);
    m_eventLogProblem = value(this, QStringLiteral("eventLogProblem"));
    m_eventLogProblem->setStyleSheet(QStringLiteral("color: #ff8a80; font-size: 11pt; font-weight: bold;"));
    m_eventLogProblem->setVisible(false);
    layout->addWidget(m_eventLogProblem);

    // Links, joints, tip and wrist in one grid: a name column and a value column, so that every
    // row is one line of text at 1280×720 (the panel has about 560 px there).
    auto *facts = new QGridLayout;
    facts->setHorizontalSpacing(10);
    facts->setVerticalSpacing(2);
    int row = 0;
    auto addRow = [&](const QString &name, QWidget *v) {
        auto *l = new QLabel(name, this);
        l->setProperty("role", "name");
        facts->addWidget(l, row, 0, Qt::AlignTop | Qt::AlignLeft);
        facts->addWidget(v, row, 1);
        ++row;
    };
    auto addHeading = [&](const QString &text) {
        facts->addWidget(heading(text, this), row, 0, 1, 2);
        ++row;
    };
    addHeading(tr("Links"));
    const char *names[] = {"PLC", "Instrument", "3D mouse", "Camera"};
    for (int i = 0; i < 4; ++i) {
        m_links[i] = value(this, QStringLiteral("link%1").arg(i));
        m_links[i]->setWordWrap(true);
        addRow(QString::fromLatin1(names[i]), m_links[i]);
    }
    addHeading(tr("Joints"));
    m_homed = value(this, QStringLiteral("homedAxes"));
    addRow(tr("Homed"), m_homed);
    for (int j = 0; j < 3; ++j) {
        auto *bar = new QWidget(this);
        auto *barLayout = new QHBoxLayout(bar);
        barLayout->setContentsMargins(0, 0, 0, 0);
        barLayout->setSpacing(8);
        m_jointBars[j] = new QProgressBar(bar);
        m_jointBars[j]->setRange(0, 1000);
        m_jointBars[j]->setTextVisible(false);
        m_jointBars[j]->setFixedHeight(12);
        barLayout->addWidget(m_jointBars[j], 1);
        m_jointValues[j] = value(bar, QStringLiteral("joint%1").arg(j + 1));
        m_jointValues[j]->setMinimumWidth(QFontMetrics(m_jointValues[j]->font()).horizontalAdvance(QStringLiteral("-180.00 mm")) + 8);
        m_jointValues[j]->setAlignment(Qt::AlignRight | Qt::AlignVCenter);
        barLayout->addWidget(m_jointValues[j]);
        addRow(QStringLiteral("q%1").arg(j + 1), bar);
    }
    m_tip = value(this, QStringLiteral("tipPosition"));
    m_tip->setWordWrap(true);
    addRow(tr("Tip"), m_tip);
    m_insertion = value(this, QStringLiteral("insertionDepth"));
    addRow(QString(), m_insertion);
    m_wrist = value(this, QStringLiteral("wrist"));
    m_wrist->setWordWrap(true);
    addRow(tr("Wrist"), m_wrist);
    facts->setColumnStretch(1, 1);
    layout->addLayout(facts);
    m_limit = value(this, QStringLiteral("nearLimit"));
    m_limit->setWordWrap(true);
    layout->addWidget(m_limit);
    layout->addStretch(1);
    m_loop = value(this, QStringLiteral("loopStats"));
    m_loop->setToolTip(tr("Control loop period, p50 / p99; real-time: SCHED_FIFO in force on the loop thread"));
    m_loop->setStyleSheet(QStringLiteral("font-size: 11pt; color: #90a4ae;"));
    layout->addWidget(m_loop);

    setConfig(config);
    updateSnapshot(drivers::ControlSnapshot{});
}

void StatusPanel::setConfig(const drivers::Config &config)
{
    m_config = config;
    const QStringList warnings = drivers::securityWarnings(config);
    // On the panel one line (it must fit at 1280×720): "⚠ Default in use: technician PIN, Pico
    // token", else the first clause of each; all of it on hover.
    static const QRegularExpression defaultInUse(QStringLiteral("^The default (.+) is in use$"));
    QStringList defaults, others;
    for (const QString &w : warnings) {
        const QString first = w.section(QLatin1Char(':'), 0, 0);
        if (const QRegularExpressionMatch m = defaultInUse.match(first); m.hasMatch())
            defaults << m.captured(1);
        else
            others << first;
    }
    if (!defaults.isEmpty())
        others.prepend(tr("Default in use: %1").arg(defaults.join(QStringLiteral(", "))));
    m_security->setText(others.isEmpty() ? QString() : QStringLiteral("⚠ ") + others.join(QStringLiteral(" · ")));
    m_security->setToolTip(warnings.join(QLatin1Char('\n')));
    m_security->setVisible(!warnings.isEmpty());
    m_remote->setVisible(config.dds.enabled && config.dds.acceptCommands);
}

void StatusPanel::setSelfTest(const QString &text, bool warn)
{
    m_selfTest->setText(text);
    m_selfTest->setStyleSheet(warn ? QStringLiteral("color: #ffd54f; font-size: 11pt;") : QStringLiteral("color: #a5d6a7; font-size: 11pt;"));
    m_selfTest->setVisible(!text.isEmpty());
}

void StatusPanel::setEventLogProblem(const QString &text)
{
    m_eventLogProblem->setText(text);
    m_eventLogProblem->setVisible(!text.isEmpty());
}

QString StatusPanel::eventLogProblemText() const
{
    return m_eventLogProblem->text();
}

QString StatusPanel::selfTestText() const
{
    return m_selfTest->text();
}

QString StatusPanel::securityText() const
{
    return m_security->toolTip();
}

void StatusPanel::updateSnapshot(const drivers::ControlSnapshot &s)
{
    if (!isVisible() && m_state->text().size() > 0)
        return;
    const QColor c = stateColor(s.state);
    m_state->setText(QString::fromLatin1(core::describe(s.state)).toUpper());
    m_state->setStyleSheet(QStringLiteral("background: %1; color: #0b1014; font-size: 20pt; font-weight: bold; border-radius: 6px;")
                               .arg(c.name()));
    m_fault->setText(s.faultText.isEmpty() ? (s.lastRefusal.isEmpty() ? QString() : tr("Refused: %1").arg(s.lastRefusal.toHtmlEscaped()))
                                           : QStringLiteral("<span style='color:#ff8a80; font-weight:bold'>%1</span>").arg(s.faultText.toHtmlEscaped()));
    // The grant as the loop has it (the cycle revokes it by itself on the clutch, E-stop, fault).
    m_remote->setChecked(s.remoteGranted);
    m_remote->setText(s.remoteGranted ? (s.remoteDriving ? tr("REMOTE (DDS) IN CONTROL — click to take back")
                                                         : tr("REMOTE (DDS) granted — click to take back"))
                                      : tr("Remote: off — click to hand control to DDS"));
    m_remote->setStyleSheet(s.remoteGranted ? QStringLiteral("background: #ff6f00; color: #0b1014; font-weight: bold;") : QString());
    // What clears the fault, once: most fault texts end with it already.
    const bool hint = !s.clearHint.isEmpty() && !s.faultText.contains(s.clearHint);
    m_hint->setText(hint ? tr("To clear: %1").arg(s.clearHint.toHtmlEscaped()) : QString());
    m_hint->setVisible(hint);
    m_fault->setVisible(!m_fault->text().isEmpty());

    const drivers::LinkView *views[] = {&s.plc, &s.pico, &s.inputLink, &s.camera};
    for (int i = 0; i < 4; ++i) {
        const drivers::LinkView &v = *views[i];
        QString text = QStringLiteral("<span style='color:%1'>●</span> %2").arg(healthColor(v.health), QString::fromLatin1(drivers::toString(v.health)));
        if (v.health == drivers::LinkHealth::Up && i < 2)
            text += QStringLiteral(" · %1 ms · age %2 ms").arg(v.rttMs, 0, 'f', 1).arg(v.ageMs, 0, 'f', 0);
        if (!v.detail.isEmpty() && (v.health != drivers::LinkHealth::Up || i >= 2))
            text += QStringLiteral(" · ") + v.detail.toHtmlEscaped();
        m_links[i]->setText(text);
        m_links[i]->setToolTip(v.detail);
    }

    QStringList homed;
    for (int j = 0; j < 3; ++j)
        homed << QStringLiteral("q%1 %2").arg(j + 1).arg((s.homedMask >> j) & 1 ? QStringLiteral("<span style='color:#66bb6a'>✔</span>")
                                                                                : QStringLiteral("<span style='color:#ffca28'>✘</span>"));
    m_homed->setText(homed.join(QStringLiteral("  ")));
    for (int j = 0; j < 3; ++j) {
        const core::JointLimits &l = m_config.robot.joints[j];
        const bool known = (s.homedMask >> j) & 1;
        const double q = s.measuredQ[j];
        const double frac = (q - l.travelMin) / (l.travelMax - l.travelMin);
        m_jointBars[j]->setValue(known ? static_cast<int>(std::clamp(frac, 0.0, 1.0) * 1000) : 0);
        m_jointBars[j]->setEnabled(known);
        m_jointValues[j]->setText(!known ? QStringLiteral("—")
                                  : j == 0 ? QStringLiteral("%1°").arg(q * kRadToDeg, 0, 'f', 2)
                                           : QStringLiteral("%1 mm").arg(q * 1e3, 0, 'f', 2));
    }
    if (s.tipValid) {
        m_tip->setText(QStringLiteral("X %1  Y %2  Z %3 mm").arg(s.tip.x() * 1e3, 0, 'f', 1).arg(s.tip.y() * 1e3, 0, 'f', 1).arg(s.tip.z() * 1e3, 0, 'f', 1));
        m_insertion->setText(tr("Insertion %1 mm").arg(s.insertion * 1e3, 0, 'f', 1));
    } else {
        m_tip->setText(tr("unknown: home the robot"));
        m_insertion->setText(QString());
    }
    if (s.tool == core::ToolKind::Endoscope) {
        m_wrist->setText(tr("none (endoscope profile)"));
    } else {
        m_wrist->setText(QStringLiteral("roll %1° pitch %2° yaw %3° · grip %4 %")
                             .arg(s.wristMeasured.roll * kRadToDeg, 0, 'f', 1)
                             .arg(s.wristMeasured.pitch * kRadToDeg, 0, 'f', 1)
                             .arg(s.wristMeasured.yaw * kRadToDeg, 0, 'f', 1)
                             .arg(s.wristMeasured.grip * 100.0, 0, 'f', 0));
    }
    m_limit->setText(s.nearLimitText.isEmpty() ? QString()
                                               : QStringLiteral("<span style='color:#ffca28'>⚠ %1</span>").arg(s.nearLimitText.toHtmlEscaped()));
    m_loop->setText(s.periodP50Us > 0.0
                        ? tr("loop %1 / %2 ms · %3 · scale %4")
                              .arg(s.periodP50Us / 1000.0, 0, 'f', 2)
                              .arg(s.periodP99Us / 1000.0, 0, 'f', 2)
                              .arg(s.realtime ? tr("real-time") : tr("normal"))
                              .arg(s.motionScale, 0, 'f', 2)
                        : tr("loop starting · scale %1").arg(s.motionScale, 0, 'f', 2));
}

QString StatusPanel::stateText() const
{
    return m_state->text();
}

QString StatusPanel::faultText() const
{
    return m_fault->text();
}

QString StatusPanel::linkText(int link) const
{
    return (link >= 0 && link < 4) ? m_links[link]->text() : QString();
}

} // namespace sc::ui
