#include "sc/ui/technician/jog_pad.h"

#include <QDoubleSpinBox>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>
#include <QVBoxLayout>

namespace sc::ui {

using drivers::JogAction;
using drivers::KeyboardJogInput;

namespace {

struct PadButton {
    JogAction action;
    const char *text;
    int row;
    int column;
};

// Translations on the left (X across, Y up/down, Z on the side), rotations on the right.
constexpr PadButton kTranslation[] = {
    {JogAction::YPlus, "+Y", 0, 1}, {JogAction::XMinus, "\u2212X", 1, 0}, {JogAction::XPlus, "+X", 1, 2},
    {JogAction::YMinus, "\u2212Y", 2, 1}, {JogAction::ZPlus, "+Z", 0, 3}, {JogAction::ZMinus, "\u2212Z", 2, 3},
};
constexpr PadButton kRotation[] = {
    {JogAction::RxPlus, "+Rx", 0, 0}, {JogAction::RxMinus, "\u2212Rx", 1, 0},
    {JogAction::RyPlus, "+Ry", 0, 1}, {JogAction::RyMinus, "\u2212Ry", 1, 1},
    {JogAction::RzPlus, "+Rz", 0, 2}, {JogAction::RzMinus, "\u2212Rz", 1, 2},
};

constexpr int idx(JogAction a) { return static_cast<int>(a); }

} // namespace

JogPad::JogPad(QWidget *parent) : QWidget(parent)
{
    setObjectName(QStringLiteral("jogPad"));
    // Cascades over the application's dark style sheet: large targets, clear pressed/latched state.
    setStyleSheet(QStringLiteral(
        "QPushButton[jog=\"true\"] { min-height: 64px; min-width: 72px; font-size: 18pt; font-weight: bold; }"
        "QPushButton[jog=\"true\"]:pressed { background: #3d7ea6; }"
        "QPushButton[jog=\"true\"]:checked { background: #2e7d32; border-color: #81c784; }"));
    auto *root = new QVBoxLayout(this);
    auto *pads = new QHBoxLayout;

    auto makeButton = [this](JogAction action, const QString &text, QWidget *owner) {
        auto *b = new QPushButton(text, owner);
        b->setObjectName(QStringLiteral("jog_%1").arg(idx(action)));
        b->setProperty("jog", true);
        b->setMinimumSize(72, 64);
        b->setFocusPolicy(Qt::NoFocus); // keyboard jog keys keep going to the window
        b->setToolTip(tr("Hold to jog (key %1)").arg(KeyboardJogInput::keyName(action)));
        m_buttons[idx(action)] = b;
        if (action != JogAction::Clutch) {
            connect(b, &QPushButton::pressed, this, [this, action] {
                if (m_input)
                    m_input->setActionHeld(action, true);
            });
            connect(b, &QPushButton::released, this, [this, action] {
                if (m_input)
                    m_input->setActionHeld(action, false);
            });
        }
        return b;
    };

    auto *tBox = new QGroupBox(tr("Translate"), this);
    auto *tGrid = new QGridLayout(tBox);
    for (const PadButton &p : kTranslation)
        tGrid->addWidget(makeButton(p.action, QString::fromUtf8(p.text), tBox), p.row, p.column);
    pads->addWidget(tBox);

    auto *rBox = new QGroupBox(tr("Rotate wrist"), this);
    auto *rGrid = new QGridLayout(rBox);
    for (const PadButton &p : kRotation)
        rGrid->addWidget(makeButton(p.action, QString::fromUtf8(p.text), rBox), p.row, p.column);
    pads->addWidget(rBox);
    root->addLayout(pads);

    auto *bottom = new QHBoxLayout;
    QPushButton *clutch = makeButton(JogAction::Clutch, tr("Clutch"), this);
    clutch->setCheckable(true);
    clutch->setMinimumWidth(160);
    clutch->setToolTip(tr("Engage/release the clutch (key Space, held)"));
    connect(clutch, &QPushButton::toggled, this, [this, clutch](bool on) {
        clutch->setText(on ? tr("Clutch ENGAGED") : tr("Clutch"));
        if (m_input)
            m_input->setActionHeld(JogAction::Clutch, on);
    });
    bottom->addWidget(clutch);
    QPushButton *grip = makeButton(JogAction::Grip, tr("Grip"), this);
    grip->setToolTip(tr("Hold to grip (key G)"));
    bottom->addWidget(grip);
    bottom->addStretch(1);
    bottom->addWidget(new QLabel(tr("Deflection"), this));
    m_deflection = new QDoubleSpinBox(this);
    m_deflection->setObjectName(QStringLiteral("jogDeflection"));
    m_deflection->setRange(0.05, 1.0);
    m_deflection->setSingleStep(0.05);
    m_deflection->setDecimals(2);
    m_deflection->setValue(0.5);
    m_deflection->setMinimumHeight(44);
    connect(m_deflection, &QDoubleSpinBox::valueChanged, this, [this](double v) {
        if (m_input)
            m_input->setDeflection(v);
    });
    bottom->addWidget(m_deflection);
    root->addLayout(bottom);
}

JogPad::~JogPad()
{
    releaseAll();
}

void JogPad::setInput(KeyboardJogInput *input)
{
    if (m_input == input)
        return;
    releaseAll();
    m_input = input;
    if (m_input)
        m_input->setDeflection(m_deflection->value());
}

QPushButton *JogPad::button(JogAction action) const
{
    return action == JogAction::Count ? nullptr : m_buttons[idx(action)];
}

void JogPad::hideEvent(QHideEvent *event)
{
    releaseAll();
    QWidget::hideEvent(event);
}

void JogPad::releaseAll()
{
    for (QPushButton *b : m_buttons) {
        if (b && b->isDown())
            b->setDown(false);
    }
    if (QPushButton *clutch = m_buttons[idx(JogAction::Clutch)]; clutch && clutch->isChecked())
        clutch->setChecked(false); // toggled → releases the clutch on the input
    if (m_input)
        m_input->releaseAll();
}

} // namespace sc::ui
