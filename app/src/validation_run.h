#pragma once
/// \file validation_run.h
/// The seed paper's functional validation (section 3, reference/validation-case.md) run by the
/// console itself: the camera tip goes from A to B sequentially (q1, q2, q3) and simultaneously
/// (q1 with q2 synchronised, then q3) through real PLC MOVEs, every PLC status image is recorded
/// next to the planned profile, and the run reports planned against measured motion of every joint
/// with numbers and pass/fail against the configured tolerances. See docs/validation.md.

#include "console_options.h"

#include "sc/drivers/config.h"

#include <QByteArray>
#include <QObject>
#include <QProcess>
#include <QString>
#include <QStringList>
#include <QTextStream>

#include <memory>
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

/// Runs the validation from the running console (the technician's Validation screen). The
/// console's PlcClient is the PLC's single Modbus master, so the run cannot share the link: with
/// the drives off it suspends the console's PLC client and loop (ConsoleSystem::suspendPlc()),
/// runs `surgeon-console --validate DIR --mode M [--scurve] --plc HOST:PORT [--config FILE]` as a
/// subprocess against the console's PLC endpoint (the in-process simulator's port with
/// --simulate: the subprocess never starts a simulator of its own), streams its output lines, and
/// when it exits resumes the PLC client and the loop. DIR is
/// `<dataDirectory()>/validation/validation-yyyyMMdd-HHmmss`.
class ValidationLauncher final : public QObject {
    Q_OBJECT
public:
    explicit ValidationLauncher(ConsoleSystem &system, QObject *parent = nullptr);
    /// Kills a run still going and resumes the PLC link.
    ~ValidationLauncher() override;

    /// The surgeon-console executable run as the subprocess. Default: this program when it is
    /// surgeon-console, else surgeon-console beside it.
    void setProgram(const QString &path) { m_program = path; }
    QString program() const { return m_program; }

    bool isRunning() const { return m_process != nullptr; }
    /// The output directory of the current or last run (empty before the first).
    QString outputDirectory() const { return m_dir; }
    /// The subprocess arguments of the current or last run.
    QStringList arguments() const { return m_arguments; }

    /// Starts a run of `mode` (sequential, simultaneous or both), with the S-curve run when
    /// `scurve`. False with the reason (and nothing changed) when refused: already running, bad
    /// mode, drives on, output directory not creatable, program missing or not started.
    bool start(const QString &mode, bool scurve, QString *error = nullptr);
    /// Kills the running subprocess (the PLC's watchdog stops the axes when its master goes
    /// silent); finished() follows with exit code 2.
    void abort();
    /// The console's E-stop while a run goes on (the console's loop is stopped then): kills the
    /// subprocess like abort(), and once the PLC link is back sends the E-stop through the
    /// recreated loop. Without a run: does nothing (the loop handles the E-stop itself).
    void emergencyStop();

signals:
    /// A run started: its output directory and the subprocess arguments.
    void started(const QString &directory, const QStringList &arguments);
    /// One line of the subprocess output (`error`: from stderr).
    void outputLine(const QString &line, bool error);
    /// The run ended and the PLC link is back: exit code 0 pass, 1 fail, 2 error; `message`
    /// a one-line account (the last error line for 2).
    void finished(int exitCode, const QString &message, const QString &directory);

private:
    void drain(bool error, bool flush);
    void onFinished(int code, QProcess::ExitStatus status);

    ConsoleSystem &m_system;
    QString m_program;
    QString m_dir;
    QStringList m_arguments;
    QProcess *m_process = nullptr;
    QByteArray m_outBuffer, m_errBuffer;
    QString m_lastError;
    bool m_aborted = false;
    bool m_estop = false;
};

} // namespace sc::app
