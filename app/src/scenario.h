#pragma once
/// \file scenario.h
/// Scripted sessions: `surgeon-console --scenario FILE` drives the console through the actions a
/// user takes (enable, home, move, engage, 3D-mouse samples, jog keys, E-stop, reset, waits) and
/// checks expectations on what the console shows. The format is documented in docs/scenarios.md;
/// examples are in resources/scenarios/.

#include "console_options.h"

#include "sc/core/kinematics.h"
#include "sc/core/control_cycle.h"
#include "sc/core/supervisor.h"
#include "sc/drivers/config.h"
#include "sc/drivers/keyboard_jog_input.h"
#include "sc/drivers/scripted_input.h"

#include <Eigen/Core>

#include <QString>
#include <QStringView>
#include <QTextStream>

#include <cstdint>
#include <optional>
#include <variant>
#include <vector>

namespace sc::app {

class ConsoleSystem;
class ConsoleWindow;

/// What one scenario line does.
enum class ScenarioOp {
    // actions (requests to the control loop: their acceptance is checked)
    Enable, Disable, Home, MoveTo, Engage, Disengage, EStop, Reset,
    // operator input
    Scale, Input, Clutch, Grip, Jog,
    // pacing and bookkeeping
    Wait, WaitState, Mark, Screenshot,
    // expectations
    ExpectState, ExpectTip, ExpectMoved, ExpectFault, ExpectRefused, ExpectPlcBit, ExpectNearLimit,
    ExpectStayed, ExpectWithinLimits, ExpectWristHomed,
    // the tool profile (drives off) and the simulated devices (with --simulate only)
    Tool, Sim,
    // the camera recording (record start|stop)
    Record,
};

/// What `expect moved` and `expect stayed` measure.
enum class ScenarioQuantity {
    TipX, TipY, TipZ, TipNorm, ///< tip displacement since the mark, base frame [m]
    Insertion,                 ///< insertion beyond the RCM [m]
    Q1, Q2, Q3,                ///< measured joints [rad, m, m]
};

/// One step of a scenario. Only the fields of its op are meaningful.
struct ScenarioStep {
    ScenarioOp op = ScenarioOp::Wait;
    int line = 0;                      ///< 1-based source line (first line of an input block)
    QString text;                      ///< the source line, trimmed, without its comment
    core::SystemState state = core::SystemState::Disconnected; ///< wait_state, expect state
    std::uint8_t mask = core::kHomeAll; ///< home: b0 q1, b1 q2, b2 q3, b3 the wrist
    Eigen::Vector3d point = Eigen::Vector3d::Zero(); ///< move_to, expect tip [m]
    double value = 0.0;                ///< scale; tolerance [m]; lower bound [SI]
    std::optional<double> upper;       ///< upper bound [SI] (expect moved, expect stayed)
    int durationMs = 0;                ///< jog hold, wait, wait_state timeout [ms]
    bool on = true;                    ///< clutch/grip on|off, plc_bit on|off, record start|stop
    QString word;                      ///< fault/refusal/near-limit substring, plc bit name, file
    std::uint16_t bit = 0;             ///< expect plc_bit: STATUS bit mask
    ScenarioQuantity quantity = ScenarioQuantity::TipNorm;
    drivers::JogAction action = drivers::JogAction::XPlus;
    std::vector<drivers::ScriptStep> samples; ///< input block, times relative to its start
};

struct Scenario {
    QString source;                    ///< file path as given (used in messages)
    std::vector<ScenarioStep> steps;
};

/// A mistake in a scenario file.
struct ScenarioError {
    QString source;
    int line = 0;                      ///< 1-based; 0 when not tied to a line (unreadable file)
    QString message;
    /// "FILE:LINE: message" (or "FILE: message" without a line).
    QString text() const;
};

/// Longest quotation of scenario text in a message [characters], without the ellipsis.
inline constexpr qsizetype kQuoteMaxChars = 120;
/// Largest scenario file loadScenario() reads [bytes].
inline constexpr qint64 kScenarioMaxBytes = 16 * 1024 * 1024;

/// \a text from a scenario file (a line, a token) as a message quotes it: backslash, tab, CR,
/// LF and every non-printable character escaped (`\\`, `\t`, `\r`, `\n`, `\x1b`, `\u202e`,
/// `\U000e0001`), at most kQuoteMaxChars characters of the result, and "…" after them when the
/// text was cut (an escape is never split). Every message that echoes scenario text goes through
/// it, so that a long line or terminal escape sequences reach neither the terminal nor the event
/// log as they are.
QString quoteInput(QStringView text);

/// Parses scenario text. The first mistake is reported with its line; nothing is run.
std::variant<Scenario, ScenarioError> parseScenario(const QString &text, const QString &source);
/// Reads and parses a file: a regular file (or a link to one) of at most kScenarioMaxBytes. A
/// directory, FIFO, socket or device (/dev/zero) is refused before it is opened, a larger file by
/// its size, and at most kScenarioMaxBytes + 1 bytes are ever read (a file growing meanwhile).
std::variant<Scenario, ScenarioError> loadScenario(const QString &path);
/// Checks what needs the robot model: every move_to target must be reachable within the soft
/// limits by the inverse model of \a kinematics. Returns the first problem.
std::optional<ScenarioError> checkScenario(const Scenario &scenario, const core::Kinematics &kinematics);

/// Plays \a scenario on a started system (and its window, when not null). Blocks, processing
/// events, until the last step or the first failed expectation; then leaves the robot safe
/// (teleoperation disengaged, drives disabled). One line per step goes to \a out; the failure, as
/// "FILE:LINE: expected …, got …", to \a err.
/// \return 0 every expectation held, 1 one did not.
/// \note Call from the GUI thread (the one that owns the system's inputs).
int runScenario(const Scenario &scenario, ConsoleSystem &system, ConsoleWindow *window, QTextStream &out,
                QTextStream &err);

/// The whole `--scenario` command: loads and checks options.scenario, starts a ConsoleSystem
/// (simulated with options.simulate), shows the ConsoleWindow unless options.headless, runs.
/// \return 0 success, 1 an expectation failed, 2 bad file or the console could not start.
/// \note Needs a QApplication (offscreen is fine for --headless).
int runScenarioCommand(const ConsoleOptions &options, const drivers::Config &config, QTextStream &out,
                       QTextStream &err);

} // namespace sc::app
