#pragma once
/// \file homing_page.h
/// The technician's "Homing" page: Home q1/q2/q3/all, the limit switch, home sensor, homed and
/// busy lamps of each axis, the progress of a run and its outcome. It asks through homeRequested
/// (the console wires it to ControlLoop::requestHome) and is told what happened by snapshots.

#include "sc/drivers/control_loop.h"

#include <QWidget>

#include <array>

class QLabel;
class QPushButton;

namespace sc::ui {

class HomingPage final : public QWidget {
    Q_OBJECT
public:
    explicit HomingPage(QWidget *parent = nullptr);

    /// Follows every snapshot (visible or not): the start and the outcome of a homing run.
    void track(const drivers::ControlSnapshot &snapshot);
    /// Redraws the buttons, lamps and progress from \a snapshot (while the page is visible).
    void refresh(const drivers::ControlSnapshot &snapshot);

    /// \a axis 0..2 ("homeQ1Button".."homeQ3Button").
    QPushButton *homeButton(int axis) const { return m_homeButtons.at(static_cast<std::size_t>(axis)); }
    QPushButton *homeAllButton() const { return m_homeAllButton; } ///< "homeAllButton"
    QLabel *progress() const { return m_progress; }                ///< "homingProgress"
    QLabel *result() const { return m_result; }                    ///< "homingResult"
    /// Limit switch lamp \a bit 0..5 (b0 q1−, b1 q1+, …), home sensor / homed / busy lamp per axis.
    QLabel *limitLamp(int bit) const { return m_limitLamps.at(static_cast<std::size_t>(bit)); }
    QLabel *homeSensorLamp(int axis) const { return m_homeSensorLamps.at(static_cast<std::size_t>(axis)); }
    QLabel *homedLamp(int axis) const { return m_homedLamps.at(static_cast<std::size_t>(axis)); }
    QLabel *busyLamp(int axis) const { return m_busyLamps.at(static_cast<std::size_t>(axis)); }

signals:
    /// Home the axes in \a mask (b0 q1, b1 q2, b2 q3, b3 the instrument's wrist).
    void homeRequested(quint8 mask);

private:
    void requestHome(quint8 mask);

    core::SystemState m_prevState = core::SystemState::Disconnected;
    bool m_active = false;
    quint8 m_maskRequested = 0x7;
    std::array<QPushButton *, 3> m_homeButtons{};
    QPushButton *m_homeAllButton = nullptr;
    std::array<QLabel *, 6> m_limitLamps{};
    std::array<QLabel *, 3> m_homeSensorLamps{}, m_homedLamps{}, m_busyLamps{};
    QLabel *m_stateLabel = nullptr;
    QLabel *m_progress = nullptr;
    QLabel *m_result = nullptr;
};

} // namespace sc::ui
