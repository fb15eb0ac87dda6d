#pragma once
/// \file technician_panel.h
/// The technician screen: a PIN page and, once unlocked, tabs for homing, calibration,
/// diagnostics, joint plots and the event log. Self-contained: it never talks to the drivers
/// itself; it shows snapshots (updateSnapshot) and asks through signals (homeRequested,
/// applyToPlcRequested). Leaving the screen (hide or leave()) logs the technician out.

#include "sc/drivers/config.h"
#include "sc/drivers/control_loop.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/technician_access.h"

#include <QHash>
#include <QThreadPool>
#include <QWidget>

#include <array>
#include <functional>

class QAbstractSpinBox;
class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QLineEdit;
class QPushButton;
class QSpinBox;
class QStackedWidget;
class QTableWidget;
class QTimer;

namespace sc::ui {

class JointPlot;
class PageNavigator;
class EventLogPage;
class DiagnosticsPage;
class HomingPage;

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
    drivers::Config config() const { return m_config; }
    /// The configuration with the calibration page's current edits (not validated).
    drivers::Config editedConfig() const;
    QString configPath() const { return m_configPath; }
    /// Validates the edits; marks the refused field red and shows the message. True when valid.
    bool validateEdits();
    /// Saves the edits (revision + 1). False with the message shown when refused or not written.
    bool save();
    /// Validates the edits and emits applyToPlcRequested. False when refused.
    bool applyToPlc();
    /// The outcome of an apply (PLC write and read-back), shown on the calibration page.
    void showApplyResult(bool ok, const QString &text);

    // Pages and controls (objectNames in brackets) for the main window and the tests.
    QWidget *pinPage() const { return m_pinPage; }               ///< "technicianPinPage"
    QLineEdit *pinEdit() const { return m_pinEdit; }             ///< "pinEdit"
    QPushButton *unlockButton() const { return m_unlockButton; } ///< "unlockButton"
    QLabel *pinMessage() const { return m_pinMessage; }          ///< "pinMessage"
    PageNavigator *pages() const { return m_pages; }             ///< "technicianPages": the side list of pages
    QPushButton *logoutButton() const { return m_logoutButton; } ///< "logoutButton"
    QPushButton *changePinButton() const { return m_changePinButton; } ///< "changePinButton"
    QWidget *changePinPage() const { return m_changePinPage; }   ///< "changePinPage"
    /// 0 current PIN, 1 new PIN, 2 new PIN again ("currentPinEdit", "newPinEdit", "repeatPinEdit").
    QLineEdit *changePinEdit(int i) const { return m_changePinEdits.at(static_cast<std::size_t>(i)); }
    QPushButton *changePinOkButton() const { return m_changePinOk; } ///< "changePinOkButton"
    QLabel *changePinMessage() const { return m_changePinMessage; } ///< "changePinMessage"
    HomingPage *homingPage() const { return m_homingPage; }      ///< "homingPage"
    QWidget *calibrationPage() const { return m_calibrationPage; } ///< "calibrationPage"
    DiagnosticsPage *diagnosticsPage() const { return m_diagnosticsPage; } ///< "diagnosticsPage"
    JointPlot *plotsPage() const { return m_plot; }              ///< "plotsPage": the joint plots
    EventLogPage *logPage() const { return m_logPage; }          ///< "logPage"
    /// A calibration field by its configuration key, e.g. "robot.joints.q2.soft_max_mm",
    /// "robot.rcm_mm[0]", "robot.tools.endoscope.offset_m_mm", "plc.watchdog_ms". Null if none.
    QAbstractSpinBox *calibrationField(const QString &key) const { return m_fields.value(key); }
    QStringList calibrationKeys() const { return m_fieldOrder; }
    QPushButton *saveButton() const { return m_saveButton; }       ///< "saveButton"
    QPushButton *applyButton() const { return m_applyButton; }     ///< "applyButton"
    QLabel *calibrationMessage() const { return m_calibrationMessage; } ///< "calibrationMessage"
    JointPlot *jointPlot() const { return m_plot; }

    /// Redraws the visible page from the latest snapshot now (the timer does it at 10 Hz).
    void refreshVisiblePage();

signals:
    /// Home the axes in \a mask (b0 q1, b1 q2, b2 q3); the lead wires it to ControlLoop::requestHome.
    void homeRequested(quint8 mask);
    /// Write the joint limits and watchdog of \a config to the PLC (then call showApplyResult).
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
    QWidget *buildPinPage();
    QWidget *buildChangePinPage();
    QWidget *buildCalibrationPage();
    QDoubleSpinBox *addField(const QString &key, double min, double max, int decimals, const QString &suffix);
    void loadFields(const drivers::Config &config);
    void clearFieldErrors();
    void showCalibrationMessage(const QString &text, bool error);
    void updatePinMessage();
    void finishPinCheck(const drivers::TechnicianAccess::Outcome &outcome);
    void finishPinChange(const drivers::TechnicianAccess::PinChange &change);
    void setChecking(bool checking);
    void logPinOutcome(const drivers::TechnicianAccess::Outcome &outcome, const QString &what);

    drivers::EventLog *m_log;
    drivers::TechnicianAccess m_access;
    bool m_unlocked = false;
    bool m_checking = false;
    QThreadPool m_pinPool; ///< one worker: the PIN checks (waited for before m_access changes or dies)
    drivers::PinCost m_pinCost = drivers::PinCost::standard();
    std::function<Clock::time_point()> m_clock;
    drivers::Config m_config;
    QString m_configPath;
    drivers::ControlSnapshot m_snapshot;
    bool m_haveSnapshot = false;

    QStackedWidget *m_stack = nullptr;
    QWidget *m_pinPage = nullptr;
    QLineEdit *m_pinEdit = nullptr;
    QPushButton *m_unlockButton = nullptr;
    QLabel *m_pinMessage = nullptr;
    QTimer *m_lockTimer = nullptr;
    QWidget *m_unlockedPage = nullptr;
    PageNavigator *m_pages = nullptr;
    QPushButton *m_logoutButton = nullptr;
    QPushButton *m_changePinButton = nullptr;
    QWidget *m_changePinPage = nullptr;
    std::array<QLineEdit *, 3> m_changePinEdits{};
    QPushButton *m_changePinOk = nullptr;
    QPushButton *m_changePinCancel = nullptr;
    QLabel *m_changePinMessage = nullptr;
    QTimer *m_refreshTimer = nullptr;

    HomingPage *m_homingPage = nullptr;

    QWidget *m_calibrationPage = nullptr;
    QHash<QString, QAbstractSpinBox *> m_fields;
    QStringList m_fieldOrder;
    QSpinBox *m_watchdog = nullptr;
    QPushButton *m_saveButton = nullptr;
    QPushButton *m_applyButton = nullptr;
    QPushButton *m_revertButton = nullptr;
    QLabel *m_calibrationMessage = nullptr;
    QLabel *m_revisionLabel = nullptr;
    bool m_loadingFields = false;

    DiagnosticsPage *m_diagnosticsPage = nullptr;

    JointPlot *m_plot = nullptr;

    EventLogPage *m_logPage = nullptr;
};

} // namespace sc::ui
