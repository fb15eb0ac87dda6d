#include "sc/drivers/keyboard_jog_input.h"

#include <Qt>

#include <algorithm>

namespace sc::drivers {

namespace {

struct KeyBinding {
    int key;
    JogAction action;
    const char *name;
};

constexpr KeyBinding kBindings[] = {
    {Qt::Key_D, JogAction::XPlus, "D"},   {Qt::Key_A, JogAction::XMinus, "A"},
    {Qt::Key_W, JogAction::YPlus, "W"},   {Qt::Key_S, JogAction::YMinus, "S"},
    {Qt::Key_E, JogAction::ZPlus, "E"},   {Qt::Key_Q, JogAction::ZMinus, "Q"},
    {Qt::Key_I, JogAction::RxPlus, "I"},  {Qt::Key_K, JogAction::RxMinus, "K"},
    {Qt::Key_L, JogAction::RyPlus, "L"},  {Qt::Key_J, JogAction::RyMinus, "J"},
    {Qt::Key_O, JogAction::RzPlus, "O"},  {Qt::Key_U, JogAction::RzMinus, "U"},
    {Qt::Key_Space, JogAction::Clutch, "Space"}, {Qt::Key_G, JogAction::Grip, "G"},
};

constexpr int idx(JogAction a) { return static_cast<int>(a); }

} // namespace

KeyboardJogInput::KeyboardJogInput(QObject *parent) : InputSource(parent)
{
    InputSample s;
    s.time = std::chrono::steady_clock::now();
    m_latest.publish(s);
}

std::optional<JogAction> KeyboardJogInput::actionForKey(int qtKey)
{
    for (const KeyBinding &b : kBindings) {
        if (b.key == qtKey)
            return b.action;
    }
    return std::nullopt;
}

QString KeyboardJogInput::keyName(JogAction action)
{
    for (const KeyBinding &b : kBindings) {
        if (b.action == action)
            return QString::fromLatin1(b.name);
    }
    return {};
}

bool KeyboardJogInput::keyPressed(int qtKey)
{
    const auto a = actionForKey(qtKey);
    if (!a)
        return false;
    setActionHeld(*a, true);
    return true;
}

bool KeyboardJogInput::keyReleased(int qtKey)
{
    const auto a = actionForKey(qtKey);
    if (!a)
        return false;
    setActionHeld(*a, false);
    return true;
}

void KeyboardJogInput::setActionHeld(JogAction action, bool held)
{
    if (action == JogAction::Count || m_held[idx(action)] == held)
        return;
    m_held[idx(action)] = held;
    republish();
}

bool KeyboardJogInput::isActionHeld(JogAction action) const
{
    return action != JogAction::Count && m_held[idx(action)];
}

void KeyboardJogInput::releaseAll()
{
    if (std::none_of(m_held.begin(), m_held.end(), [](bool h) { return h; }))
        return;
    m_held.fill(false);
    republish();
}

void KeyboardJogInput::setDeflection(double deflection)
{
    m_deflection = clampUnit(std::max(0.0, deflection));
    republish();
}

void KeyboardJogInput::setButtonAssignment(int clutchButton, int gripButton)
{
    m_clutchButton = (clutchButton >= 0 && clutchButton < 32) ? clutchButton : -1;
    m_gripButton = (gripButton >= 0 && gripButton < 32) ? gripButton : -1;
    republish();
}

InputSample KeyboardJogInput::latest() const
{
    return m_latest.get();
}

QString KeyboardJogInput::name() const
{
    return QStringLiteral("Keyboard jog");
}

InputLinkState KeyboardJogInput::state() const
{
    return InputLinkState::Connected;
}

void KeyboardJogInput::republish()
{
    const InputSample before = m_latest.get();
    InputSample s = before;
    s.time = std::chrono::steady_clock::now();
    for (int axis = 0; axis < InputAxisCount; ++axis) {
        const bool plus = m_held[2 * axis];
        const bool minus = m_held[2 * axis + 1];
        s.axes[axis] = m_deflection * ((plus ? 1.0 : 0.0) - (minus ? 1.0 : 0.0));
    }
    s.buttons = 0;
    if (m_clutchButton >= 0 && m_held[idx(JogAction::Clutch)])
        s.buttons |= 1U << m_clutchButton;
    if (m_gripButton >= 0 && m_held[idx(JogAction::Grip)])
        s.buttons |= 1U << m_gripButton;
    if (s.axes == before.axes && s.buttons == before.buttons)
        return;
    s = m_latest.publish(s);
    const std::uint32_t changed = s.buttons ^ before.buttons;
    for (int b = 0; b < 32; ++b) {
        if ((changed >> b) & 1U)
            emit buttonChanged(b, (s.buttons >> b) & 1U);
    }
    emit sampleReceived(s);
}

} // namespace sc::drivers
