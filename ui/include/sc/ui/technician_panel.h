#pragma once
/// \file technician_panel.h
/// The technician screen: a PIN page and, once unlocked, a side list of pages (homing,
/// calibration, diagnostics, joint plots, the event log; the console adds its own), each a class
/// of ui/technician/. The panel holds what the pages share: the technician's access (PIN check,
/// lock-out, log-out) and the snapshots. Self-contained: it never talks to the drivers
/// itself; it shows snapshots (updateSnapshot) and asks through signals (homeRequested,
/// applyToPlcRequested). Leaving the screen (hide or leave()) logs the technician out.

#include "sc/drivers/config.h"
#include "sc/drivers/control_loop.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/technician_access.h"

#include <QThreadPool>
#include <QWidget>

#include <functional>

class QPushButton;
class QStackedWidget;
class QTimer;

namespace sc::ui {

class JointPlot;
class PageNavigator;
class EventLogPage;
class DiagnosticsPage;
class HomingPage;
class CalibrationPage;
class PinPage;
class ChangePinPage;

class TechnicianPanel final : public QWidget {
    Q_OBJECT
public:
    using Clock = drivers::TechnicianAccess::Clock;

    /// \a log: shown on the Event log page and written on login, lock-out and saves (may be null).
    explicit TechnicianPanel(drivers::EventLog *log, QWidget *parent = nullptr);
    ~TechnicianPanel() override;

    /// Stores the latest snapshot; the visible page is redrawn at ≤ 10 Hz. Cheap (≤ 60 Hz calls).
    void updateSnapshot(const drivers::ControlSnapshot &snapshot);

    bool isUnlocked() const { return m_unlocked; }
    /// Locks the screen and shows the PIN page.
    void logout();
    /// Leaving the technician screen: same as logout().
    void leave() { logout(); }
    /// PIN hash, attempts and lock-out, and the file that keeps the count and the lock-out across
    /// restarts (empty: memory only). Logs out and reads the file; a warning is shown and logged.
    void setAuth(const drivers::TechnicianSettings &settings, const QString &statePath = {});
    /// The time source of the lock-out (tests inject one; default: system_clock::now, as the
    /// lock-out outlives the process).
    void setClock(std::function<Clock::time_point()> clock);
    /// Submits the PIN in the entry field (what Enter and the Unlock button do). The check (one
    /// Argon2id verification, ~1 s) runs on a worker thread, so the screen and the E-stop stay
    /// live; pinChecked() reports the outcome. Ignored while a check is running.
    void submitPin();
    /// True while a PIN check or a PIN change is running on the worker thread.
    bool pinCheckPending() const { return m_checking; }
    /// Opens the "Change PIN" page (unlocked only).
    void showChangePin();
    /// Submits the Change PIN page (current PIN, new PIN twice); pinChangeFinished() reports it.
    void submitPinChange();
    const drivers::TechnicianAccess &access() const { return m_access; }
    /// The Argon2id cost of new PINs (tests lower it; default PinCost::standard()).
    void setPinCost(drivers::PinCost cost) { m_pinCost = cost; }

    /// The configuration the calibration page edits and the file Save writes (atomically).
    void setConfig(const drivers::Config &config, const QString &path);
    /// The configuration as last set or saved (not the unsaved edits).
    drivers::Config config() const;

    // Pages and controls (objectNames in brackets) for the main window and the tests; the
    // controls of each page are reached through its class.
    PinPage *pinPage() const { return m_pinPage; }               ///< "technicianPinPage"
    ChangePinPage *changePinPage() const { return m_changePinPage; } ///< "changePinPage"
    PageNavigator *pages() const { return m_pages; }             ///< "technicianPages": the side list of pages
    QPushButton *logoutButton() const { return m_logoutButton; } ///< "logoutButton"
    QPushButton *changePinButton() const { return m_changePinButton; } ///< "changePinButton"
    HomingPage *homingPage() const { return m_homingPage; }      ///< "homingPage"
    CalibrationPage *calibrationPage() const { return m_calibrationPage; } ///< "calibrationPage"
    DiagnosticsPage *diagnosticsPage() const { return m_diagnosticsPage; } ///< "diagnosticsPage"
    JointPlot *plotsPage() const { return m_plot; }              ///< "plotsPage": the joint plots
    EventLogPage *logPage() const { return m_logPage; }          ///< "logPage"

    /// Redraws the visible page from the latest snapshot now (the timer does it at 10 Hz).
    void refreshVisiblePage();

signals:
    /// Home the axes in \a mask (b0 q1, b1 q2, b2 q3); the lead wires it to ControlLoop::requestHome.
    void homeRequested(quint8 mask);
    /// Write the joint limits and watchdog of \a config to the PLC (then call
    /// calibrationPage()->showApplyResult).
    void applyToPlcRequested(const sc::drivers::Config &config);
    /// \a config was written to configPath() with its new revision.
    void configSaved(const sc::drivers::Config &config);
    void unlockedChanged(bool unlocked);
    /// A PIN entry was checked.
    void pinChecked(sc::drivers::TechnicianAccess::Outcome outcome);
    /// A PIN change finished: \a ok, or \a reason why not. On success the configuration was saved
    /// (configSaved() was emitted too).
    void pinChangeFinished(bool ok, const QString &reason);

protected:
    void hideEvent(QHideEvent *event) override;

private:
    QWidget *buildUnlockedPage();
    void updatePinMessage();
    void startPinCheck(const QString &pin);
    void startPinChange(const QString &oldPin, const QString &newPin, const QString &repeat);
    void finishPinCheck(const drivers::TechnicianAccess::Outcome &outcome);
    void finishPinChange(const drivers::TechnicianAccess::PinChange &change);
    void failPinChange(const QString &why);
    void setChecking(bool checking);
    void logPinOutcome(const drivers::TechnicianAccess::Outcome &outcome, const QString &what);

    drivers::EventLog *m_log;
    drivers::TechnicianAccess m_access;
    bool m_unlocked = false;
    bool m_checking = false;
    QThreadPool m_pinPool; ///< one worker: the PIN checks (waited for before m_access changes or dies)
    drivers::PinCost m_pinCost = drivers::PinCost::standard();
    std::function<Clock::time_point()> m_clock;
    drivers::ControlSnapshot m_snapshot;

    QStackedWidget *m_stack = nullptr;
    PinPage *m_pinPage = nullptr;
    ChangePinPage *m_changePinPage = nullptr;
    QTimer *m_lockTimer = nullptr;
    QWidget *m_unlockedPage = nullptr;
    PageNavigator *m_pages = nullptr;
    QPushButton *m_logoutButton = nullptr;
    QPushButton *m_changePinButton = nullptr;
    QTimer *m_refreshTimer = nullptr;
    HomingPage *m_homingPage = nullptr;
    CalibrationPage *m_calibrationPage = nullptr;
    DiagnosticsPage *m_diagnosticsPage = nullptr;
    JointPlot *m_plot = nullptr;
    EventLogPage *m_logPage = nullptr;
};

} // namespace sc::ui
