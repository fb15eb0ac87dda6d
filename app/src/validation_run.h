#pragma once
/// \file validation_run.h
/// The seed paper's functional validation (section 3, reference/validation-case.md) run by the
/// console itself: the camera tip goes from A to B sequentially (q1, q2, q3) and simultaneously
/// (q1 with q2 synchronised, then q3) through real PLC MOVEs, every PLC status image is recorded
/// next to the planned profile, and the run reports planned against measured motion of every joint
/// with numbers and pass/fail against the configured tolerances. See docs/validation.md.

#include "console_options.h"

#include "sc/drivers/config.h"

#include <QString>
#include <QTextStream>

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

} // namespace sc::app
