#include "sc/ui/technician/input_settings_panel.h"

#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QPainter>
#include <QPushButton>
#include <QTimer>
#include <QVBoxLayout>

#include <cmath>

namespace sc::ui {

namespace {

const char *const kAxisNames[6] = {"X", "Y", "Z", "Rx", "Ry", "Rz"};

QString functionName(int which)
{
    switch (which) {
    case 0: return QObject::tr("clutch");
    case 1: return QObject::tr("grip");
    default: return QObject::tr("E-stop");
    }
}

} // namespace

/// A horizontal bar centred on zero, for one normalised axis value (±1).
class AxisBar final : public QWidget {
public:
    explicit AxisBar(QWidget *parent = nullptr) : QWidget(parent)
    {
        setMinimumSize(160, 22);
        setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Fixed);
    }
    void setValue(double v)
    {
        v = drivers::clampUnit(v);
        if (v == m_value)
            return;
        m_value = v;
        update();
    }
    double value() const { return m_value; }

protected:
    void paintEvent(QPaintEvent *) override
    {
        QPainter p(this);
        const QRect r = rect().adjusted(1, 1, -1, -1);
        p.fillRect(r, QColor(0x20, 0x24, 0x2a));
        const int mid = r.center().x();
        const int w = static_cast<int>(std::lround(m_value * r.width() / 2.0));
        const QRect bar = w >= 0 ? QRect(mid, r.top() + 3, w, r.height() - 6) : QRect(mid + w, r.top() + 3, -w, r.height() - 6);
        p.fillRect(bar, std::abs(m_value) >= 0.999 ? QColor(0xe0, 0x8a, 0x2a) : QColor(0x3d, 0x9b, 0xe9));
        p.setPen(QColor(0x80, 0x88, 0x90));
        p.drawLine(mid, r.top(), mid, r.bottom());
        p.drawRect(r);
        p.setPen(QColor(0xe8, 0xe8, 0xe8));
        p.drawText(r.adjusted(6, 0, -6, 0), Qt::AlignRight | Qt::AlignVCenter, QString::number(m_value, 'f', 2));
    }

private:
    double m_value = 0.0;
};

InputSettingsPanel::InputSettingsPanel(QWidget *parent) : QWidget(parent)
{
    buildUi();
    m_refreshTimer = new QTimer(this);
    m_refreshTimer->setInterval(33);
    connect(m_refreshTimer, &QTimer::timeout, this, &InputSettingsPanel::refresh);
    m_refreshTimer->start();
    loadWidgets(m_settings);
    m_revertTo = m_settings;
}

void InputSettingsPanel::buildUi()
{
    setObjectName(QStringLiteral("inputSettingsPanel"));
    // Large, high-contrast check boxes over the application's dark style sheet.
    setStyleSheet(QStringLiteral(
        "QCheckBox::indicator { width: 24px; height: 24px; border: 2px solid #5c8fb3; border-radius: 4px;"
        " background: #1b242d; }"
        "QCheckBox::indicator:checked { background: #3d9be9; border-color: #9fd0ff; }"
        // Compact rows: the whole page fits the technician area at 1280×720.
        "QComboBox, QDoubleSpinBox { font-size: 11pt; min-height: 22px; max-height: 26px; }"
        "QGroupBox { font-size: 11pt; margin-top: 16px; padding: 0px 4px 0px 4px; }"));
    auto *root = new QVBoxLayout(this);
    root->setContentsMargins(0, 0, 0, 0);
    root->setSpacing(2);

    auto *scaleBox = new QGroupBox(tr("Scale"), this);
    auto *scaleForm = new QGridLayout(scaleBox);
    m_fullScale = new QDoubleSpinBox(scaleBox);
    m_fullScale->setObjectName(QStringLiteral("fullScale"));
    m_fullScale->setRange(10.0, 10000.0);
    m_fullScale->setDecimals(0);
    m_fullScale->setSingleStep(10.0);
    m_fullScale->setToolTip(tr("Raw device value that gives full deflection (spacenavd reports about ±350)"));
    scaleForm->addWidget(new QLabel(tr("Full scale (raw units)"), scaleBox), 0, 0);
    scaleForm->addWidget(m_fullScale, 0, 1);
    m_deadBand = new QDoubleSpinBox(scaleBox);
    m_deadBand->setObjectName(QStringLiteral("deadBand"));
    m_deadBand->setRange(0.0, 0.5);
    m_deadBand->setDecimals(2);
    m_deadBand->setSingleStep(0.01);
    m_deadBand->setToolTip(tr("Normalised deflection ignored around zero; the rest is rescaled to reach ±1"));
    scaleForm->addWidget(new QLabel(tr("Dead band"), scaleBox), 0, 2);
    scaleForm->addWidget(m_deadBand, 0, 3);
    m_dominant = new QCheckBox(tr("Dominant axis only"), scaleBox);
    m_dominant->setToolTip(tr("Pass only the largest translation and the largest rotation"));
    m_dominant->setMinimumWidth(m_dominant->sizeHint().width());
    m_dominant->setObjectName(QStringLiteral("dominantAxis"));
    scaleForm->addWidget(m_dominant, 0, 4);
    scaleForm->setColumnStretch(1, 1);
    scaleForm->setColumnStretch(3, 1);
    root->addWidget(scaleBox);

    auto *axesBox = new QGroupBox(tr("Axes"), this);
    auto *grid = new QGridLayout(axesBox);
    grid->setVerticalSpacing(0);
    grid->addWidget(new QLabel(tr("Output"), axesBox), 0, 0);
    grid->addWidget(new QLabel(tr("Takes device axis"), axesBox), 0, 1);
    grid->addWidget(new QLabel(tr("Invert"), axesBox), 0, 2);
    grid->addWidget(new QLabel(tr("Device (raw)"), axesBox), 0, 3);
    grid->addWidget(new QLabel(tr("Mapped"), axesBox), 0, 4);
    for (int i = 0; i < 6; ++i) {
        const QString axis = QString::fromLatin1(kAxisNames[i]);
        grid->addWidget(new QLabel(axis, axesBox), i + 1, 0);
        m_map[i] = new QComboBox(axesBox);
        m_map[i]->setObjectName(QStringLiteral("axisMap%1").arg(i));
        for (int d = 0; d < 6; ++d)
            m_map[i]->addItem(tr("device %1").arg(QString::fromLatin1(kAxisNames[d])), d);
        grid->addWidget(m_map[i], i + 1, 1);
        m_invert[i] = new QCheckBox(axesBox);
        m_invert[i]->setObjectName(QStringLiteral("axisInvert%1").arg(i));
        m_invert[i]->setToolTip(tr("Invert output %1").arg(axis));
        grid->addWidget(m_invert[i], i + 1, 2, Qt::AlignCenter);
        m_rawBars[i] = new AxisBar(axesBox);
        m_rawBars[i]->setToolTip(tr("Device axis %1 as the input reports it").arg(axis));
        grid->addWidget(m_rawBars[i], i + 1, 3);
        m_mappedBars[i] = new AxisBar(axesBox);
        m_mappedBars[i]->setToolTip(tr("Output %1 after map, inversion, dead band and dominant axis").arg(axis));
        grid->addWidget(m_mappedBars[i], i + 1, 4);
    }
    grid->setColumnStretch(3, 1);
    grid->setColumnStretch(4, 1);
    root->addWidget(axesBox);

    auto *buttonsBox = new QGroupBox(tr("Buttons"), this);
    auto *buttonsLayout = new QVBoxLayout(buttonsBox);
    auto *assign = new QHBoxLayout;
    auto makeButtonCombo = [&](const QString &objectName) {
        auto *box = new QComboBox(buttonsBox);
        box->setObjectName(objectName);
        box->addItem(tr("None"), -1);
        for (int b = 0; b < 32; ++b)
            box->addItem(tr("Button %1").arg(b), b);
        return box;
    };
    m_clutch = makeButtonCombo(QStringLiteral("clutchButton"));
    m_grip = makeButtonCombo(QStringLiteral("gripButton"));
    m_estop = makeButtonCombo(QStringLiteral("estopButton"));
    for (auto [label, box] : {std::pair{tr("Clutch (hold to move)"), m_clutch}, std::pair{tr("Grip"), m_grip}, std::pair{tr("E-stop"), m_estop}}) {
        assign->addWidget(new QLabel(label, buttonsBox));
        assign->addWidget(box, 1);
    }
    buttonsLayout->addLayout(assign);
    auto *leds = new QHBoxLayout;
    for (int b = 0; b < kIndicatedButtons; ++b) {
        m_indicators[b] = new QLabel(QString::number(b), buttonsBox);
        m_indicators[b]->setAlignment(Qt::AlignCenter);
        m_indicators[b]->setMinimumSize(48, 24);
        m_indicators[b]->setFrameShape(QFrame::Box);
        leds->addWidget(m_indicators[b]);
    }
    buttonsLayout->addLayout(leds);
    root->addWidget(buttonsBox);

    // The live source, the outcome of the last apply, and the actions on one row.
    auto *actions = new QHBoxLayout;
    auto *texts = new QVBoxLayout;
    m_sourceLabel = new QLabel(tr("No input attached"), this);
    m_sourceLabel->setWordWrap(true);
    texts->addWidget(m_sourceLabel);
    m_message = new QLabel(this);
    m_message->setObjectName(QStringLiteral("inputSettingsMessage"));
    m_message->setWordWrap(true);
    texts->addWidget(m_message);
    actions->addLayout(texts, 1);
    m_revert = new QPushButton(tr("Revert"), this);
    m_apply = new QPushButton(tr("Apply"), this);
    m_revert->setMinimumHeight(36);
    m_apply->setMinimumHeight(36);
    actions->addWidget(m_revert);
    actions->addWidget(m_apply);
    root->addLayout(actions);
    root->addStretch(1);

    connect(m_fullScale, &QDoubleSpinBox::valueChanged, this, &InputSettingsPanel::onEdited);
    connect(m_deadBand, &QDoubleSpinBox::valueChanged, this, &InputSettingsPanel::onEdited);
    connect(m_dominant, &QCheckBox::toggled, this, &InputSettingsPanel::onEdited);
    for (int i = 0; i < 6; ++i) {
        connect(m_map[i], &QComboBox::currentIndexChanged, this, &InputSettingsPanel::onEdited);
        connect(m_invert[i], &QCheckBox::toggled, this, &InputSettingsPanel::onEdited);
    }
    for (QComboBox *box : {m_clutch, m_grip, m_estop})
        connect(box, &QComboBox::currentIndexChanged, this, [this, box] { onButtonEdited(box); });
    connect(m_apply, &QPushButton::clicked, this, [this] { emit applyRequested(m_settings); });
    connect(m_revert, &QPushButton::clicked, this, [this] {
        loadWidgets(m_revertTo);
        setMessage(tr("Reverted"));
        emit settingsChanged(m_settings);
    });
}

drivers::InputSettings InputSettingsPanel::settings() const
{
    return m_settings;
}

bool InputSettingsPanel::setSettings(const drivers::InputSettings &s)
{
    auto refuse = [this](const QString &why) {
        setMessage(tr("Settings refused: %1").arg(why));
        return false;
    };
    if (!(s.fullScale > 0.0) || s.fullScale > 10000.0)
        return refuse(tr("full scale %1 is outside (0, 10000]").arg(s.fullScale));
    if (!(s.deadBand >= 0.0 && s.deadBand <= 0.5))
        return refuse(tr("dead band %1 is outside [0, 0.5]").arg(s.deadBand));
    for (int i = 0; i < 6; ++i) {
        if (s.axisMap[i] < 0 || s.axisMap[i] > 5)
            return refuse(tr("axis map entry %1 is %2, not a device axis 0..5").arg(i).arg(s.axisMap[i]));
    }
    const int buttons[3] = {s.clutchButton, s.gripButton, s.estopButton};
    for (int i = 0; i < 3; ++i) {
        if (buttons[i] < -1 || buttons[i] > 31)
            return refuse(tr("%1 button %2 is outside -1..31").arg(functionName(i)).arg(buttons[i]));
        for (int j = 0; j < i; ++j) {
            if (buttons[i] >= 0 && buttons[i] == buttons[j])
                return refuse(tr("button %1 is assigned to both %2 and %3").arg(buttons[i]).arg(functionName(j), functionName(i)));
        }
    }
    loadWidgets(s);
    m_revertTo = s;
    setMessage(QString());
    return true;
}

void InputSettingsPanel::loadWidgets(const drivers::InputSettings &s)
{
    m_loading = true;
    m_fullScale->setValue(s.fullScale);
    m_deadBand->setValue(s.deadBand);
    m_dominant->setChecked(s.dominantAxis);
    for (int i = 0; i < 6; ++i) {
        m_map[i]->setCurrentIndex(m_map[i]->findData(s.axisMap[i]));
        m_invert[i]->setChecked(s.axisInvert[i]);
    }
    m_clutch->setCurrentIndex(m_clutch->findData(s.clutchButton));
    m_grip->setCurrentIndex(m_grip->findData(s.gripButton));
    m_estop->setCurrentIndex(m_estop->findData(s.estopButton));
    m_loading = false;
    m_settings = s;
    m_dirty = true;
}

int InputSettingsPanel::comboButton(const QComboBox *box)
{
    return box->currentData().toInt();
}

void InputSettingsPanel::onEdited()
{
    if (m_loading)
        return;
    m_settings.fullScale = m_fullScale->value();
    m_settings.deadBand = m_deadBand->value();
    m_settings.dominantAxis = m_dominant->isChecked();
    for (int i = 0; i < 6; ++i) {
        m_settings.axisMap[i] = m_map[i]->currentData().toInt();
        m_settings.axisInvert[i] = m_invert[i]->isChecked();
    }
    m_dirty = true;
    setMessage(QString());
    emit settingsChanged(m_settings);
}

void InputSettingsPanel::onButtonEdited(QComboBox *edited)
{
    if (m_loading)
        return;
    QComboBox *const boxes[3] = {m_clutch, m_grip, m_estop};
    int *const fields[3] = {&m_settings.clutchButton, &m_settings.gripButton, &m_settings.estopButton};
    int which = 0;
    while (boxes[which] != edited)
        ++which;
    const int wanted = comboButton(edited);
    for (int other = 0; other < 3; ++other) {
        if (other != which && wanted >= 0 && *fields[other] == wanted) {
            // A button cannot do two things: put the edited box back.
            m_loading = true;
            edited->setCurrentIndex(edited->findData(*fields[which]));
            m_loading = false;
            setMessage(tr("Button %1 is already the %2 button; choose another or free it first")
                           .arg(wanted).arg(functionName(other)));
            return;
        }
    }
    *fields[which] = wanted;
    m_dirty = true;
    setMessage(QString());
    emit settingsChanged(m_settings);
}

void InputSettingsPanel::setSource(drivers::InputSource *source)
{
    disconnect(m_sourceConnection);
    m_source = source;
    if (source) {
        m_sourceConnection = connect(source, &drivers::InputSource::sampleReceived, this, &InputSettingsPanel::showSample);
        m_sourceLabel->setText(tr("Live input: %1").arg(source->name()));
        showSample(source->latest());
    } else {
        m_sourceLabel->setText(tr("No input attached"));
        showSample(drivers::InputSample{});
    }
}

void InputSettingsPanel::showSample(const drivers::InputSample &raw)
{
    m_lastRaw = raw;
    m_dirty = true;
}

void InputSettingsPanel::refresh()
{
    if (!m_dirty || !isVisible())
        return;
    m_dirty = false;
    const drivers::InputSample mapped = drivers::applyInputSettings(m_lastRaw, m_settings);
    for (int i = 0; i < 6; ++i) {
        m_rawBars[i]->setValue(m_lastRaw.axes[i]);
        m_mappedBars[i]->setValue(mapped.axes[i]);
    }
    for (int b = 0; b < kIndicatedButtons; ++b) {
        QString text = QString::number(b);
        if (b == m_settings.clutchButton)
            text += QLatin1Char(' ') + functionName(0);
        else if (b == m_settings.gripButton)
            text += QLatin1Char(' ') + functionName(1);
        else if (b == m_settings.estopButton)
            text += QLatin1Char(' ') + functionName(2);
        const bool lit = m_lastRaw.button(b);
        m_indicators[b]->setText(text);
        m_indicators[b]->setProperty("lit", lit);
        m_indicators[b]->setStyleSheet(lit ? QStringLiteral("background:#2e8b57; color:white; font-weight:bold;")
                                           : QString());
    }
    if (m_source)
        m_sourceLabel->setText(tr("Live input: %1 (%2)").arg(m_source->name(), drivers::linkStateName(m_source->state())));
}

double InputSettingsPanel::rawBarValue(int axis) const
{
    return m_rawBars.at(axis)->value();
}

double InputSettingsPanel::mappedBarValue(int axis) const
{
    return m_mappedBars.at(axis)->value();
}

bool InputSettingsPanel::buttonIndicatorLit(int n) const
{
    return n >= 0 && n < kIndicatedButtons && m_indicators[n]->property("lit").toBool();
}

QString InputSettingsPanel::message() const
{
    return m_message->text();
}

void InputSettingsPanel::setMessage(const QString &text)
{
    m_message->setText(text);
}

} // namespace sc::ui
