#pragma once
/// \file self_test.h
/// The pre-operative self-test (docs/self-test.md): proves, on this robot and before a case, the
/// links, the devices and the safety chain — E-stop, the PLC and Pico watchdogs, the soft limits —
/// and, with the operator's consent, a small supervised move of each axis. Every check has a
/// measured figure, a limit, a verdict and what to do when it fails; the run leaves
/// self-test.json and self-test.html in its output directory and the JSON's SHA-256 in the event
/// log. It drives the robot only through the console's control loop and supervisor.

#include <QJsonObject>
#include <QObject>
#include <QString>
#include <QStringList>
#include <QTextStream>

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace sc::drivers {
struct Config;
class ScriptedInput;
} // namespace sc::drivers

namespace sc::app {

class ConsoleSystem;
struct ConsoleOptions;

enum class CheckVerdict { Pending, Running, Passed, Failed, Skipped };
const char *toString(CheckVerdict verdict); ///< "pending", "running", "passed", "failed", "skipped"

struct SelfTestCheck {
    QString id;        ///< "plc.rtt", "estop.latency", … (docs/self-test.md)
    QString group;     ///< "Links and devices", "Safety chain", "Motion"
    QString title;     ///< what is checked, in words
    QString limit;     ///< the pass condition, in words with its unit
    QString figure;    ///< what was measured, in words with its unit
    QString detail;    ///< why it failed or was skipped
    QString remedy;    ///< what to do when it fails
    CheckVerdict verdict = CheckVerdict::Pending;
    QJsonObject values; ///< the figures as numbers (for the JSON report)
};

struct SelfTestOptions {
    QString outputDir;        ///< where self-test.json / .html go (created)
    bool allowMotion = false; ///< HOME and the small moves; without it nothing moves
    bool interactive = false; ///< an operator can press the clutch (GUI); headless: skipped
};

/// The run. Construct on any thread; run() blocks (tens of seconds) and must not be called on the
/// GUI thread. Progress reports each check as it starts and ends (from the run's thread).
class SelfTest {
public:
    using Progress = std::function<void(const SelfTestCheck &check)>;

    SelfTest(ConsoleSystem &system, SelfTestOptions options, Progress progress = {});

    /// Runs every check. 0 every check that ran passed, 1 a check failed, 2 the test could not
    /// run (no PLC link, the output directory cannot be written).
    int run(const std::atomic<bool> *cancel = nullptr);

    /// The checks in order (a copy: safe while running).
    std::vector<SelfTestCheck> checks() const;
    /// The check list before a run: ids, titles and limits (for the GUI checklist).
    static std::vector<SelfTestCheck> plan(const drivers::Config &config);
    QString reportJsonPath() const;
    QString reportHtmlPath() const;
    QString reportSha256() const { return m_sha256; }
    QString failureSummary() const; ///< "plc.watchdog: …; camera.changes: …" ("" when none failed)

private:
    struct Impl;
    /// One measurement of a timed check. A timed check judges a figure the console's own clock
    /// takes part in, so one stall of the console's computer can fail one set while a slow link
    /// or device fails every set (docs/self-test.md, "Timed checks are measured in sets").
    struct TimedSet {
        bool within = false; ///< the set meets the check's limit
        bool final = false;  ///< a failure no other set can change (no answer, a failed read): measure no more
        QString figure;      ///< what the set measured, in words with units
        QString summary;     ///< the set in a few words, for the figure of a later set ("" = figure)
        QString failure;     ///< why the set does not meet the limit
        QJsonObject values;  ///< the set's figures as numbers
    };
    static constexpr int kTimedSets = 3; ///< sets measured at most
    /// Measures \a id with \a measure until a set meets the limit, a set fails for good, or
    /// kTimedSets sets were measured; the verdict is the last set's, the figure names the sets
    /// before it, the values keep every set ("sets"). True when it passed.
    bool timedCheck(const QString &id, const std::function<TimedSet()> &measure, const QString &passSuffix = {});
    int runChecks(const std::atomic<bool> *cancel);
    bool checkPlcConnect(); ///< false: no link, nothing else can be checked
    void checkPlcVersion();
    void checkPlcTiming();  ///< plc.rtt, plc.clock
    void checkPico();       ///< pico.hello, pico.rtt, pico.telemetry
    void checkCamera();     ///< camera.rate, camera.changes
    void checkInput();      ///< input.rest, input.clutch
    void checkRecordingSpace();
    void checkEStop();
    void checkPlcWatchdog();
    void checkPicoWatchdog();
    void checkSoftLimits();
    bool checkHome();          ///< false: not READY, the moves are skipped
    bool checkAxisMove(int j); ///< motion.q<j+1>; false: the robot is not READY afterwards
    void plcSoftLimitProbe();
    bool writeReport(QString *error);
    SelfTestCheck &check(const QString &id);
    void begin(const QString &id);
    void pass(const QString &id, const QString &figure, const QJsonObject &values = {});
    void fail(const QString &id, const QString &figure, const QString &detail, const QJsonObject &values = {});
    void skip(const QString &id, const QString &why);
    void report(const SelfTestCheck &c);

    ConsoleSystem &m_system;
    SelfTestOptions m_options;
    Progress m_progress;
    mutable std::mutex m_mutex;
    std::vector<SelfTestCheck> m_checks;
    QString m_startedAt, m_endedAt;
    QString m_sha256;
    QString m_abort; ///< why the run could not go on ("" when it ran to the end)
};

/// Runs the self-test from the running console (the technician's Self-test page) on its own
/// thread, through the console's control loop: the GUI and the E-stop stay live. DIR is
/// `<dataDirectory()>/self-test/self-test-yyyyMMdd-HHmmss`. The result is kept in the
/// ConsoleSystem (the surgeon screen shows it; safety.require_self_test reads it).
class SelfTestLauncher final : public QObject {
    Q_OBJECT
public:
    explicit SelfTestLauncher(ConsoleSystem &system, QObject *parent = nullptr);
    /// Aborts a run still going and waits for its thread.
    ~SelfTestLauncher() override;

    /// Starts a run. False with the reason when refused: already running, or the robot busy
    /// (teleoperation, a move, homing, a validation run).
    bool start(bool allowMotion, QString *error);
    /// Asks the run to stop after the current check (the robot is left with the drives off).
    void abort();
    bool isRunning() const { return m_running; }
    QString outputDirectory() const { return m_dir; }

signals:
    /// A check started or ended (on the GUI thread).
    void checkUpdated(const sc::app::SelfTestCheck &check);
    /// The run ended: \a code as runSelfTestCommand's exit code, \a text in words.
    void finished(int code, const QString &text);

private:
    ConsoleSystem &m_system;
    std::thread m_thread;
    std::atomic<bool> m_cancel{false};
    bool m_running = false;
    QString m_dir;
};

/// `surgeon-console --self-test OUTDIR [--allow-motion] [--simulate | --plc … --pico …]`:
/// starts the console headless, runs the self-test, prints a line per check on \a out.
/// Test hooks (environment): SURGEON_SELF_TEST_INPUT=FILE plays a 3D-mouse script (docs/input.md)
/// during the input checks; with --simulate, SURGEON_SIM_DEFECT=no-watchdog|no-soft-limits|
/// no-soft-min|slow-plc|frozen-camera|pico-no-watchdog|slow-pico gives the simulated robot the
/// defect a check must catch, and stall-during-pico-rtt a sound robot whose simulated Pico thread
/// stalls once for 40 ms during pico.rtt (a stall of this computer, which the check must pass).
int runSelfTestCommand(const ConsoleOptions &options, const drivers::Config &config, QTextStream &out,
                       QTextStream &err);

} // namespace sc::app
