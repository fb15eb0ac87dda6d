#pragma once
/// \file keyboard_jog_input.h
/// Keyboard and on-screen jog: held keys (or JogPad buttons) give fixed axis deflections.

#include "sc/drivers/input.h"

#include <array>
#include <optional>

namespace sc::drivers {

/// One thing the operator can hold.
enum class JogAction : int {
    XPlus, XMinus, YPlus, YMinus, ZPlus, ZMinus,
    RxPlus, RxMinus, RyPlus, RyMinus, RzPlus, RzMinus,
    Clutch, Grip,
    Count
};

/// A fallback input fed by key press/release calls from the UI (and by sc::ui::JogPad).
///
/// Keys (Qt::Key values; letters are case-insensitive):
///   D / A = +x / −x,  W / S = +y / −y,  E / Q = +z / −z,
///   I / K = +rx / −rx, L / J = +ry / −ry, O / U = +rz / −rz,
///   Space held = clutch button, G held = grip button.
/// Each held motion key deflects its axis by deflection() (default 0.5); opposite keys cancel.
/// The clutch and grip actions set the button bits given by setButtonAssignment() (defaults
/// 0 and 1, as InputSettings), so the samples look like the 3D mouse's.
/// \note Call from the GUI thread; latest() is thread-safe. Feed only non-auto-repeat key
/// events (QKeyEvent::isAutoRepeat()), and call releaseAll() when the window loses focus.
class KeyboardJogInput final : public InputSource {
    Q_OBJECT
public:
    explicit KeyboardJogInput(QObject *parent = nullptr);

    /// The action bound to a Qt::Key, if any.
    static std::optional<JogAction> actionForKey(int qtKey);
    /// The documented key for an action, e.g. "W" or "Space".
    static QString keyName(JogAction action);

    /// Returns true when the key is a jog key (the caller should then accept the event).
    bool keyPressed(int qtKey);
    bool keyReleased(int qtKey);

    /// Holds or releases one action (JogPad buttons use this).
    void setActionHeld(JogAction action, bool held);
    bool isActionHeld(JogAction action) const;
    /// Releases every action: axes go to zero, buttons are released.
    void releaseAll();

    /// Deflection of a held motion key, normalised, clamped to [0, 1].
    void setDeflection(double deflection);
    double deflection() const { return m_deflection; }
    /// Button numbers produced by Clutch and Grip (-1: none), 0..31.
    void setButtonAssignment(int clutchButton, int gripButton);

    InputSample latest() const override;
    QString name() const override;
    /// Always Connected: the keyboard cannot be unplugged from the console's point of view.
    InputLinkState state() const override;

private:
    void republish();

    LatestSample m_latest;
    std::array<bool, static_cast<int>(JogAction::Count)> m_held{};
    double m_deflection = 0.5;
    int m_clutchButton = 0;
    int m_gripButton = 1;
};

} // namespace sc::drivers
