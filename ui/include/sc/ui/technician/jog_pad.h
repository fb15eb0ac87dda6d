#pragma once
/// \file jog_pad.h
/// On-screen jog controls driving a sc::drivers::KeyboardJogInput.

#include "sc/drivers/keyboard_jog_input.h"

#include <QPointer>
#include <QWidget>

#include <array>

class QDoubleSpinBox;
class QPushButton;

namespace sc::ui {

/// Large press-and-hold buttons for ±X ±Y ±Z and ±Rx ±Ry ±Rz, a grip button (hold) and a clutch
/// button. With a mouse only one button can be held at a time, so the clutch is a latching
/// toggle here (press to engage, press again to release); it is released whenever the pad is
/// hidden or detached, together with every held button.
class JogPad final : public QWidget {
    Q_OBJECT
public:
    explicit JogPad(QWidget *parent = nullptr);
    ~JogPad() override;

    /// The input this pad drives (not owned; nullptr detaches and releases everything).
    void setInput(drivers::KeyboardJogInput *input);
    drivers::KeyboardJogInput *input() const { return m_input; }

    /// The button of an action (Clutch is checkable).
    QPushButton *button(drivers::JogAction action) const;
    /// Deflection of a held button (0.05..1), forwarded to the input.
    QDoubleSpinBox *deflectionEdit() const { return m_deflection; }

protected:
    void hideEvent(QHideEvent *event) override;

private:
    void releaseAll();

    QPointer<drivers::KeyboardJogInput> m_input;
    std::array<QPushButton *, static_cast<int>(drivers::JogAction::Count)> m_buttons{};
    QDoubleSpinBox *m_deflection = nullptr;
};

} // namespace sc::ui
