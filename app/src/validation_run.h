#pragma once
/// \file validation_run.h
/// The seed paper's functional validation (section 3, reference/validation-case.md) run by the
/// console itself: the camera tip goes from A to B sequentially (q1, q2, q3) and simultaneously
/// (q1 with q2 synchronised, then q3) through real PLC MOVEs, every PLC status image is recorded
/// next to the planned profile, and the run reports planned against measured motion of every joint
/// with numbers and pass/fail against the configured tolerances. See docs/validation.md.

#include "console_options.h"

#include "sc/drivers/config.h"

#include <QObject>
#include <QString>
#include <QStringList>
#include <QTextStream>

#include <atomic>
#include <memory>
#include <thread>
#include <optional>

namespace sc::app {

/// A following-error disturbance injected into the simulated PLC's plant: the encoder of `axis`
/// reads `amplitude` away from the plant while the axis moves (see docs/validation.md).
struct SimulatedFault {
    int axis = 0;           ///< 0 q1, 1 q2, 2 q3
    double amplitude = 0.0; ///< [rad for q1, m for q2/q3]
};

/// Parses a fault spec, "following-error:AXIS:AMOUNT" with AXIS q1|q2|q3 (or 0..2) and AMOUNT in
/// mrad (q1) or mm (q2, q3), e.g. "following-error:q2:1.0". Nothing (and `error` set) when malformed.
std::optional<SimulatedFault> parseSimulatedFault(const QString &spec, QString *error);

/// Test hooks of runValidation(). Nothing set: the run as a user runs it.
struct ValidationOverrides {
    /// Fault injected into the simulated PLC (only with --simulate). When unset, the environment
    /// variable SURGEON_SIM_FAULT is used (same syntax as parseSimulatedFault()).
    std::optional<SimulatedFault> simulatedFault;
};

/// Runs the validation: parses --from/--to (mm; default config.validation.from/to), starts the
/// simulated PLC in-process with options.simulate (else uses config.plc.endpoint), connects,
/// enables, homes, goes to A, then executes the runs of options.validateMode ("sequential",
/// "simultaneous" or "both") and writes `<run>.csv`, `<run>.png` and `summary.json` into
/// options.validateDir (created when missing). Progress goes to `out`, problems to `err`.
/// Blocks for the length of the runs (tens of seconds each at the reference speeds).
/// \return 0 every figure within tolerance, 1 at least one outside (named on `err`), 2 error
///         (bad argument, no PLC, refused command, cannot write the outputs).
/// \note Needs a QGuiApplication (offscreen is fine) for the plot text. Call from the main thread.
int runValidation(const ConsoleOptions &options, const drivers::Config &config, QTextStream &out,
                  QTextStream &err, const ValidationOverrides &overrides = {});

class ConsoleSystem;

/// Runs the validation from the running console (the technician's Validation screen), in
/// process and through the console's own control loop: the same supervised path as every other
/// motion (no second Modbus master, no suspended link). The run waits on its own thread, so the
/// GUI stays live; the E-stop acts through the normal path at once, and a fault or an E-stop
/// during the run ends it with the reason in the results. DIR is
/// `<dataDirectory()>/validation/validation-yyyyMMdd-HHmmss`.
class ValidationLauncher final : public QObject {
    Q_OBJECT
public:
    explicit ValidationLauncher(ConsoleSystem &system, QObject *parent = nullptr);
    /// Cancels a run still going and waits for its thread.
    ~ValidationLauncher() override;

    bool isRunning() const { return m_running; }
    /// The output directory of the current or last run (empty before the first).
    QString outputDirectory() const { return m_dir; }
    /// The run's settings as command-line words (--mode M [--scurve]).
    QStringList arguments() const { return m_arguments; }
    /// Test hook: a fault injected into the console's simulated PLC during the runs.
    void setOverrides(const ValidationOverrides &overrides) { m_overrides = overrides; }

    /// Starts a run of `mode` (sequential, simultaneous or both), with the S-curve run when
    /// `scurve`. False with the reason (and nothing changed) when refused: already running, bad
    /// mode, the robot busy (teleoperation, a move, homing), a fault or E-stop to reset first,
    /// no PLC, output directory not creatable.
    bool start(const QString &mode, bool scurve, QString *error = nullptr);
    /// Ends the running run at its next wait (within a few ms); finished() follows with exit
    /// code 2. The robot stops through the loop: the move in progress completes or the drives
    /// are disabled by the run's end.
    void abort();

signals:
    /// A run started: its output directory and its settings.
    void started(const QString &directory, const QStringList &arguments);
    /// One progress line (`error`: a problem).
    void outputLine(const QString &line, bool error);
    /// The run ended: exit code 0 pass, 1 fail, 2 error or aborted; `message` a one-line account.
    void finished(int exitCode, const QString &message, const QString &directory);

private:
    void onFinished(int code, const QString &message);

    ConsoleSystem &m_system;
    ConsoleOptions m_options;
    ValidationOverrides m_overrides;
    QString m_dir;
    QStringList m_arguments;
    std::thread m_thread;
    std::atomic<bool> m_cancel{false};
    bool m_running = false;
};

} // namespace sc::app
