#pragma once
/// \file status_panel.h
/// The surgeon screen's status panel: system state in words and colour, each link with its state,
/// round-trip time and data age, homed axes, joints with travel bars, tip and insertion, wrist and
/// grip, the current fault in plain words with what clears it, and the nearest limit.

#include "sc/drivers/config.h"
#include "sc/drivers/control_loop.h"

#include <QWidget>

#include <array>

class QLabel;
class QProgressBar;
class QPushButton;

namespace sc::ui {

/// Colour of a system state (the same everywhere: banner, overlay).
QColor stateColor(core::SystemState state);

class StatusPanel final : public QWidget {
    Q_OBJECT
public:
    explicit StatusPanel(const drivers::Config &config, QWidget *parent = nullptr);

    void setConfig(const drivers::Config &config);
    /// Cheap: called with every published snapshot (≤ 60 Hz); skipped while hidden.
    void updateSnapshot(const drivers::ControlSnapshot &s);

    QString stateText() const;
    QString faultText() const;
    QString linkText(int link) const; ///< 0 PLC, 1 Pico, 2 3D mouse, 3 camera
    /// The security warnings shown (default PIN or token in use, no PIN); "" when none.
    QString securityText() const;
    /// The last self-test in words ("Self-test: passed 12 min ago"); \a warn colours it. "" hides it.
    void setSelfTest(const QString &text, bool warn);
    QString selfTestText() const;
    /// Writes to the event log were lost: shown in the warning colour ("" hides it).
    void setEventLogProblem(const QString &text);
    QString eventLogProblemText() const;
    /// The Remote toggle (docs/dds.md): shown when DDS commands may be accepted
    /// (dds.enabled and dds.accept_commands); checked while the operator's grant stands.
    QPushButton *remoteToggle() const { return m_remote; }

signals:
    /// The operator clicked Remote: true hands control to the remote (DDS) side, false takes it back.
    void remoteToggled(bool granted);

private:
    drivers::Config m_config;
    QLabel *m_state = nullptr;
    QLabel *m_fault = nullptr;
    QLabel *m_hint = nullptr;
    QLabel *m_security = nullptr;
    QLabel *m_selfTest = nullptr;
    QLabel *m_eventLogProblem = nullptr;
    std::array<QLabel *, 4> m_links{};
    QLabel *m_homed = nullptr;
    std::array<QProgressBar *, 3> m_jointBars{};
    std::array<QLabel *, 3> m_jointValues{};
    QLabel *m_tip = nullptr;
    QLabel *m_insertion = nullptr;
    QLabel *m_wrist = nullptr;
    QLabel *m_limit = nullptr;
    QLabel *m_loop = nullptr;
    QPushButton *m_remote = nullptr;
};

} // namespace sc::ui
