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
#include "sc/drivers/pico_codec.h"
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

/// What `expect moved` and `expect stayed` measure.
enum class ScenarioQuantity {
    TipX, TipY, TipZ, TipNorm, ///< tip displacement since the mark, base frame [m]
    Insertion,                 ///< insertion beyond the RCM [m]
    Q1, Q2, Q3,                ///< measured joints [rad, m, m]
};

/// \name Scenario steps
/// One struct per command of docs/scenarios.md, holding only what that command needs. Adding a
/// command: a struct here (deriving from ActionStep if it is a request to the loop; and in
/// StepKind), a row of the command table and a Runner handler in
/// scenario.cpp.
///@{
/// Actions are requests to the control loop: the runner waits for the decision on them, and only
/// they may be followed by `expect refused`. A step is one by deriving from this tag.
struct ActionStep {};
struct EnableStep : ActionStep {};
struct DisableStep : ActionStep {};
struct HomeStep : ActionStep {
    std::uint8_t mask = core::kHomeAll; ///< b0 q1, b1 q2, b2 q3, b3 the wrist
};
struct MoveToStep : ActionStep {
    Eigen::Vector3d point = Eigen::Vector3d::Zero(); ///< tip target, base frame [m]
};
struct EngageStep : ActionStep {};
struct DisengageStep : ActionStep {};
struct EStopStep : ActionStep {};
struct ResetStep : ActionStep {}; ///< the E-stop in E-Stop, the fault otherwise
// operator input
struct ScaleStep {
    double scale = 1.0; ///< motion scale, 0.05..1
};
/// A block of consecutive `input` lines.
struct InputStep {
    std::vector<drivers::ScriptStep> samples; ///< times relative to the block's first line
};
struct ClutchStep {
    bool on = true;
};
struct GripStep {
    bool on = true;
};
struct JogStep {
    drivers::JogAction action = drivers::JogAction::XPlus;
    int holdMs = 0; ///< [ms]
};
// pacing and bookkeeping
struct WaitStep {
    int durationMs = 0; ///< [ms]
};
struct WaitStateStep {
    core::SystemState state = core::SystemState::Disconnected;
    int timeoutMs = 0; ///< [ms]
};
struct MarkStep {};
struct ScreenshotStep {
    QString file; ///< as written (relative to the working directory)
};
/// The camera recording, as the Record button.
struct RecordStep {
    bool start = true; ///< record start (true) or record stop
};
// the tool profile (drives off) and the simulated devices (with --simulate only)
struct ToolStep {
    core::ToolKind tool = core::ToolKind::Endoscope;
};
/// `sim pico …`: a fault injected into the simulated Pico.
struct SimPicoStep {
    enum class Injection { Restart, Drop, Stall, RefuseSets, Overcurrent };
    Injection injection = Injection::Restart;
    bool on = true;                                    ///< stall, refuse_sets
    drivers::pico::Axis axis = drivers::pico::kAxisRoll; ///< overcurrent
};
// expectations
struct ExpectStateStep {
    core::SystemState state = core::SystemState::Disconnected;
};
struct ExpectTipStep {
    Eigen::Vector3d point = Eigen::Vector3d::Zero(); ///< base frame [m]
    double tolerance = 0.0;                          ///< [m], > 0
};
struct ExpectMovedStep {
    ScenarioQuantity quantity = ScenarioQuantity::TipNorm;
    double min = 0.0;          ///< lower bound of the displacement since the mark [SI]
    std::optional<double> max; ///< upper bound [SI]; none: at least min
};
struct ExpectStayedStep {
    ScenarioQuantity quantity = ScenarioQuantity::Insertion; ///< Insertion, Q1, Q2 or Q3
    double min = 0.0; ///< [SI]
    double max = 0.0; ///< [SI]
};
struct ExpectWithinLimitsStep {};
struct ExpectWristHomedStep {};
struct ExpectFaultStep {
    QString text; ///< part of the fault's description (not empty)
};
struct ExpectRefusedStep {
    QString text; ///< part of the refusal's reason (may be empty)
};
struct ExpectNearLimitStep {
    QString text; ///< part of a near-limit message (may be empty)
};
struct ExpectPlcBitStep {
    QString name;          ///< as written, e.g. "homed"
    std::uint16_t bit = 0; ///< STATUS bit mask
    bool on = true;
};
///@}

/// What one scenario step does.
using StepKind = std::variant<EnableStep, DisableStep, HomeStep, MoveToStep, EngageStep, DisengageStep, EStopStep,
                              ResetStep, ScaleStep, InputStep, ClutchStep, GripStep, JogStep, WaitStep, WaitStateStep,
                              MarkStep, ScreenshotStep, RecordStep, ToolStep, SimPicoStep, ExpectStateStep,
                              ExpectTipStep, ExpectMovedStep, ExpectStayedStep, ExpectWithinLimitsStep,
                              ExpectWristHomedStep, ExpectFaultStep, ExpectRefusedStep, ExpectNearLimitStep,
                              ExpectPlcBitStep>;

/// One step of a scenario: a line (or a block of `input` lines) and what it does.
struct ScenarioStep {
    int line = 0;  ///< 1-based source line (first line of an input block)
    QString text;  ///< the source line, trimmed, without its comment
    StepKind kind;
};

/// One command of the scenario language, as the parser's table holds it.
struct ScenarioCommandInfo {
    const char *keyword; ///< "wait", "expect tip", … (an expectation with its "expect ")
    const char *usage;   ///< the syntax, as the arity errors show it
    const char *summary; ///< one line: what it does or checks
};
/// Every command and expectation the parser knows, in the table's order.
std::vector<ScenarioCommandInfo> scenarioCommands();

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
