#include "scenario.h"

#include "console_system.h"
#include "console_window.h"

#include "sc/drivers/bounded_file.h"
#include "sc/drivers/control_loop.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/pico_simulator.h"
#include "sc/drivers/plc_icd.h"
#include "sc/drivers/recorder.h"
#include "sc/ui/controls_panel.h"
#include "sc/ui/main_window.h"

#include <QCoreApplication>
#include <QElapsedTimer>
#include <QEventLoop>
#include <QRegularExpression>
#include <QTimer>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <deque>
#include <limits>
#include <mutex>
#include <numbers>
#include <span>
#include <type_traits>

namespace sc::app {
namespace {

constexpr double kMm = 1e-3;
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int kDefaultWaitStateMs = 10000;
constexpr int kDecisionTimeoutMs = 3000;
constexpr int kSliceMs = 10;
/// How long `expect plc_bit` waits for the PLC's status image to show the bit [ms].
constexpr int kPlcBitGraceMs = 500;

const char *const kStateList = "Disconnected, Connected, Enabled, Homing, Ready, Teleoperation, Moving, Fault, E-Stop";

QString normalised(QString s)
{
    s = s.toLower();
    s.remove(QLatin1Char('-'));
    s.remove(QLatin1Char('_'));
    return s;
}

std::optional<core::SystemState> stateFromName(const QString &name)
{
    const QString n = normalised(name);
    for (int i = 0; i < core::kSystemStateCount; ++i) {
        const auto s = static_cast<core::SystemState>(i);
        if (normalised(QString::fromLatin1(core::describe(s))) == n)
            return s;
    }
    return std::nullopt;
}

struct PlcBitName {
    const char *name;
    std::uint16_t bit;
};
constexpr PlcBitName kPlcBits[] = {
    {"enabled", drivers::icd::status::Enabled},     {"homed", drivers::icd::status::Homed},
    {"busy", drivers::icd::status::Busy},           {"in_position", drivers::icd::status::InPosition},
    {"fault", drivers::icd::status::Fault},         {"estop", drivers::icd::status::Estop},
    {"watchdog", drivers::icd::status::Watchdog},   {"streaming", drivers::icd::status::Streaming},
    {"homing", drivers::icd::status::Homing},       {"limit_clamp", drivers::icd::status::LimitClamp},
    {"brakes", drivers::icd::status::Brakes},
};

struct JogName {
    const char *name;
    drivers::JogAction action;
};
constexpr JogName kJogs[] = {
    {"+x", drivers::JogAction::XPlus},   {"-x", drivers::JogAction::XMinus},   {"+y", drivers::JogAction::YPlus},
    {"-y", drivers::JogAction::YMinus},  {"+z", drivers::JogAction::ZPlus},    {"-z", drivers::JogAction::ZMinus},
    {"+rx", drivers::JogAction::RxPlus}, {"-rx", drivers::JogAction::RxMinus}, {"+ry", drivers::JogAction::RyPlus},
    {"-ry", drivers::JogAction::RyMinus}, {"+rz", drivers::JogAction::RzPlus}, {"-rz", drivers::JogAction::RzMinus},
};

struct QuantityName {
    const char *name;
    ScenarioQuantity quantity;
};
constexpr QuantityName kQuantities[] = {
    {"x", ScenarioQuantity::TipX},           {"y", ScenarioQuantity::TipY}, {"z", ScenarioQuantity::TipZ},
    {"norm", ScenarioQuantity::TipNorm},     {"insertion", ScenarioQuantity::Insertion},
    {"q1", ScenarioQuantity::Q1},            {"q2", ScenarioQuantity::Q2},  {"q3", ScenarioQuantity::Q3},
};

/// Display factor SI → scenario unit (deg for q1, mm otherwise).
double displayFactor(ScenarioQuantity q) { return q == ScenarioQuantity::Q1 ? 1.0 / kDeg : 1.0 / kMm; }
const char *displayUnit(ScenarioQuantity q) { return q == ScenarioQuantity::Q1 ? "deg" : "mm"; }
const char *quantityName(ScenarioQuantity q)
{
    for (const QuantityName &n : kQuantities)
        if (n.quantity == q)
            return n.name;
    return "?";
}

bool isTipQuantity(ScenarioQuantity q)
{
    return q == ScenarioQuantity::TipX || q == ScenarioQuantity::TipY || q == ScenarioQuantity::TipZ
           || q == ScenarioQuantity::TipNorm;
}

std::optional<ScenarioQuantity> quantityFromName(const QString &name)
{
    for (const QuantityName &n : kQuantities)
        if (name == QLatin1String(n.name))
            return n.quantity;
    return std::nullopt;
}

/// An action (ActionStep): the runner waits for the loop's decision on it.
template <typename Step>
inline constexpr bool kIsAction = std::is_base_of_v<ActionStep, Step>;

bool isAction(const StepKind &kind)
{
    return std::visit([](const auto &step) { return kIsAction<std::decay_t<decltype(step)>>; }, kind);
}

QString mmText(const Eigen::Vector3d &p)
{
    return QStringLiteral("(%1, %2, %3) mm")
        .arg(p.x() / kMm, 0, 'f', 2)
        .arg(p.y() / kMm, 0, 'f', 2)
        .arg(p.z() / kMm, 0, 'f', 2);
}

// --- parser ---------------------------------------------------------------------------------

/// The tokens of one line and the first problem found in them.
class LineParser {
public:
    explicit LineParser(const QStringList &tokens) : m_tokens(tokens) {}

    QString error;

    /// Sets the error: `return p.fail(…);` from a parse function.
    std::nullopt_t fail(const QString &message)
    {
        error = message;
        return std::nullopt;
    }
    /// The usage the arity errors of count() show (the command table's).
    void setUsage(const char *usage) { m_usage = usage; }
    bool count(int min, int max) { return count(min, max, m_usage); }
    bool count(int min, int max, const char *usage)
    {
        const int args = static_cast<int>(m_tokens.size()) - 1;
        if (args < min || args > max) {
            error = QStringLiteral("%1 takes %2 (usage: %3)")
                        .arg(quoteInput(m_tokens[0]),
                             min == max ? QStringLiteral("%1 argument%2").arg(min).arg(min == 1 ? "" : "s")
                                        : QStringLiteral("%1 to %2 arguments").arg(min).arg(max),
                             QLatin1String(usage));
            return false;
        }
        return true;
    }
    std::optional<double> number(int i, const char *what)
    {
        bool ok = false;
        const double v = m_tokens[i].toDouble(&ok);
        if (!ok || !std::isfinite(v))
            return fail(QStringLiteral("%1 '%2' is not a number").arg(QLatin1String(what), quoteInput(m_tokens[i])));
        return v;
    }
    std::optional<int> milliseconds(int i, const char *what)
    {
        bool ok = false;
        const qlonglong v = m_tokens[i].toLongLong(&ok);
        if (!ok || v < 0 || v > 3'600'000)
            return fail(QStringLiteral("%1 '%2' is not a whole number of milliseconds in 0..3600000")
                            .arg(QLatin1String(what), quoteInput(m_tokens[i])));
        return static_cast<int>(v);
    }
    std::optional<bool> onOff(int i)
    {
        if (m_tokens[i] == QLatin1String("on"))
            return true;
        if (m_tokens[i] == QLatin1String("off"))
            return false;
        return fail(QStringLiteral("'%1': expected on or off").arg(quoteInput(m_tokens[i])));
    }
    std::optional<core::SystemState> state(int i)
    {
        if (auto s = stateFromName(m_tokens[i]))
            return s;
        return fail(QStringLiteral("unknown state '%1' (states: %2)").arg(quoteInput(m_tokens[i]), QLatin1String(kStateList)));
    }
    std::optional<Eigen::Vector3d> pointMm(int first)
    {
        Eigen::Vector3d p;
        for (int k = 0; k < 3; ++k) {
            const auto v = number(first + k, k == 0 ? "X" : k == 1 ? "Y" : "Z");
            if (!v)
                return std::nullopt;
            p[k] = *v * kMm;
        }
        return p;
    }
    /// The tokens from \a first on, joined by single spaces (the free-text expectations).
    QString rest(int first) const { return QStringList(m_tokens.mid(first)).join(QLatin1Char(' ')); }
    const QString &at(int i) const { return m_tokens[i]; }
    int size() const { return static_cast<int>(m_tokens.size()); }

private:
    const QStringList &m_tokens;
    const char *m_usage = "";
};

/// Parses the arguments of one command (their number already checked, unless kFreeArity).
using ParseFn = std::optional<StepKind> (*)(LineParser &);

/// The arguments are checked by the parse function itself (free text, its own message).
constexpr int kFreeArity = -1;

/// One row of a command table: adding a command is a row, a step struct and a Runner handler.
struct CommandSpec {
    const char *keyword;
    int minArgs, maxArgs; ///< tokens after the command word (for an expectation: after "expect")
    ParseFn parse;
    const char *usage;    ///< shown by the arity errors
    const char *summary;  ///< one line for scenarioCommands()
};

const CommandSpec *findCommand(std::span<const CommandSpec> table, const QString &keyword)
{
    for (const CommandSpec &c : table)
        if (keyword == QLatin1String(c.keyword))
            return &c;
    return nullptr;
}

std::optional<StepKind> parseWith(const CommandSpec &command, LineParser &p)
{
    p.setUsage(command.usage);
    if (command.minArgs != kFreeArity && !p.count(command.minArgs, command.maxArgs))
        return std::nullopt;
    return command.parse(p);
}

// -- commands without arguments, and the on|off switches

template <typename Step>
std::optional<StepKind> parseBare(LineParser &)
{
    return Step{};
}

template <typename Step>
std::optional<StepKind> parseSwitch(LineParser &p)
{
    const auto on = p.onOff(1);
    if (!on)
        return std::nullopt;
    return Step{*on};
}

// -- actions

std::optional<StepKind> parseHome(LineParser &p)
{
    if (p.size() == 1 || (p.size() == 2 && p.at(1) == QLatin1String("all")))
        return HomeStep{{}, core::kHomeAll};
    static const QStringList axes{QStringLiteral("q1"), QStringLiteral("q2"), QStringLiteral("q3"), QStringLiteral("wrist")};
    HomeStep step{{}, 0};
    for (int i = 1; i < p.size(); ++i) {
        const auto j = static_cast<int>(axes.indexOf(p.at(i)));
        if (j < 0)
            return p.fail(QStringLiteral("home: unknown axis '%1' (expected all, q1, q2, q3 or wrist)").arg(quoteInput(p.at(i))));
        if (step.mask & (1u << j))
            return p.fail(QStringLiteral("home: axis %1 given twice").arg(quoteInput(p.at(i))));
        step.mask |= static_cast<std::uint8_t>(1u << j);
    }
    return step;
}

std::optional<StepKind> parseMoveTo(LineParser &p)
{
    const auto point = p.pointMm(1);
    if (!point)
        return std::nullopt;
    return MoveToStep{{}, *point};
}

std::optional<StepKind> parseTool(LineParser &p)
{
    if (p.at(1) == QLatin1String("endoscope"))
        return ToolStep{core::ToolKind::Endoscope};
    if (p.at(1) == QLatin1String("instrument"))
        return ToolStep{core::ToolKind::Instrument};
    return p.fail(QStringLiteral("tool: unknown profile '%1' (expected endoscope or instrument)").arg(quoteInput(p.at(1))));
}

std::optional<StepKind> parseOvercurrent(LineParser &p)
{
    if (!p.count(3, 3, "sim pico overcurrent roll|pitch|yaw|grip"))
        return std::nullopt;
    static const QStringList axes{QStringLiteral("roll"), QStringLiteral("pitch"), QStringLiteral("yaw"), QStringLiteral("grip")};
    const auto axis = static_cast<int>(axes.indexOf(p.at(3)));
    if (axis < 0)
        return p.fail(QStringLiteral("sim pico overcurrent: unknown axis '%1' (expected roll, pitch, yaw or grip)").arg(quoteInput(p.at(3))));
    return SimPicoStep{.injection = SimPicoStep::Injection::Overcurrent, .axis = static_cast<drivers::pico::Axis>(axis)};
}

/// sim pico restart | drop | stall on|off | refuse_sets on|off | overcurrent roll|pitch|yaw|grip
std::optional<StepKind> parseSim(LineParser &p)
{
    using Injection = SimPicoStep::Injection;
    if (p.at(1) != QLatin1String("pico"))
        return p.fail(QStringLiteral("sim: unknown device '%1' (expected pico)").arg(quoteInput(p.at(1))));
    const QString &what = p.at(2);
    if (what == QLatin1String("restart") || what == QLatin1String("drop")) {
        if (!p.count(2, 2, "sim pico restart|drop"))
            return std::nullopt;
        return SimPicoStep{.injection = what == QLatin1String("restart") ? Injection::Restart : Injection::Drop};
    }
    if (what == QLatin1String("stall") || what == QLatin1String("refuse_sets")) {
        if (!p.count(3, 3, "sim pico stall|refuse_sets on|off"))
            return std::nullopt;
        const auto on = p.onOff(3);
        if (!on)
            return std::nullopt;
        return SimPicoStep{.injection = what == QLatin1String("stall") ? Injection::Stall : Injection::RefuseSets, .on = *on};
    }
    if (what == QLatin1String("overcurrent"))
        return parseOvercurrent(p);
    return p.fail(QStringLiteral("sim pico: unknown injection '%1' (expected restart, drop, stall, refuse_sets, overcurrent)").arg(quoteInput(what)));
}

// -- operator input

std::optional<StepKind> parseScale(LineParser &p)
{
    const auto v = p.number(1, "scale");
    if (!v)
        return std::nullopt;
    if (*v < 0.05 || *v > 1.0)
        return p.fail(QStringLiteral("scale %1 is outside 0.05..1").arg(quoteInput(p.at(1))));
    return ScaleStep{*v};
}

std::optional<StepKind> parseJog(LineParser &p)
{
    const JogName *jog = nullptr;
    for (const JogName &j : kJogs)
        if (p.at(1) == QLatin1String(j.name))
            jog = &j;
    if (!jog)
        return p.fail(QStringLiteral("jog: unknown direction '%1' (expected +x -x +y -y +z -z +rx -rx +ry -ry +rz -rz)").arg(quoteInput(p.at(1))));
    const auto ms = p.milliseconds(2, "hold time");
    if (!ms)
        return std::nullopt;
    return JogStep{jog->action, *ms};
}

std::optional<std::uint32_t> parseButtons(LineParser &p, int i)
{
    QString hex = p.at(i);
    if (hex.startsWith(QLatin1String("0x")) || hex.startsWith(QLatin1String("0X")))
        hex = hex.mid(2);
    bool ok = false;
    const qulonglong b = hex.toULongLong(&ok, 16);
    if (!ok || hex.isEmpty() || hex.size() > 8)
        return p.fail(QStringLiteral("buttons '%1' is not a hexadecimal mask of at most 8 digits").arg(quoteInput(p.at(i))));
    return static_cast<std::uint32_t>(b);
}

/// `input T_MS x y z rx ry rz [BUTTONS_HEX]`: a block of one sample (parseScenario joins them).
std::optional<StepKind> parseInput(LineParser &p)
{
    if (p.size() != 8 && p.size() != 9)
        return p.fail(QStringLiteral("input takes 7 or 8 arguments (usage: input T_MS X Y Z RX RY RZ [BUTTONS_HEX]), got %1").arg(p.size() - 1));
    drivers::ScriptStep sample;
    const auto ms = p.milliseconds(1, "time");
    if (!ms)
        return std::nullopt;
    sample.at = std::chrono::milliseconds(*ms);
    static const char *const names[6] = {"x", "y", "z", "rx", "ry", "rz"};
    for (int i = 0; i < 6; ++i) {
        const auto v = p.number(2 + i, names[i]);
        if (!v)
            return std::nullopt;
        if (*v < -1.0 || *v > 1.0)
            return p.fail(QStringLiteral("%1 = %2 is outside -1..1").arg(QLatin1String(names[i]), quoteInput(p.at(2 + i))));
        sample.axes[static_cast<std::size_t>(i)] = *v;
    }
    sample.buttons = 0;
    if (p.size() == 9) {
        const auto buttons = parseButtons(p, 8);
        if (!buttons)
            return std::nullopt;
        sample.buttons = *buttons;
    }
    return InputStep{{sample}};
}

// -- pacing and bookkeeping

std::optional<StepKind> parseWait(LineParser &p)
{
    const auto ms = p.milliseconds(1, "wait");
    if (!ms)
        return std::nullopt;
    return WaitStep{*ms};
}

std::optional<StepKind> parseWaitState(LineParser &p)
{
    const auto s = p.state(1);
    if (!s)
        return std::nullopt;
    WaitStateStep step{*s, kDefaultWaitStateMs};
    if (p.size() == 3) {
        const auto ms = p.milliseconds(2, "timeout");
        if (!ms)
            return std::nullopt;
        step.timeoutMs = *ms;
    }
    return step;
}

std::optional<StepKind> parseScreenshot(LineParser &p) { return ScreenshotStep{p.at(1)}; }

std::optional<StepKind> parseRecord(LineParser &p)
{
    if (p.at(1) != QLatin1String("start") && p.at(1) != QLatin1String("stop"))
        return p.fail(QStringLiteral("record: expected start or stop, got '%1'").arg(quoteInput(p.at(1))));
    return RecordStep{p.at(1) == QLatin1String("start")};
}

// -- expectations (the tokens are "expect", what, arguments…)

std::optional<StepKind> parseExpectState(LineParser &p)
{
    const auto s = p.state(2);
    if (!s)
        return std::nullopt;
    return ExpectStateStep{*s};
}

std::optional<StepKind> parseExpectTip(LineParser &p)
{
    const auto point = p.pointMm(2);
    const auto tolerance = point ? p.number(5, "tolerance") : std::nullopt;
    if (!tolerance)
        return std::nullopt;
    if (*tolerance <= 0.0)
        return p.fail(QStringLiteral("tolerance %1 must be positive").arg(quoteInput(p.at(5))));
    return ExpectTipStep{*point, *tolerance * kMm};
}

/// What `expect moved` and `expect stayed` have in common: Q MIN [MAX], in SI units.
struct QuantityRange {
    ScenarioQuantity quantity;
    double min;
    std::optional<double> max;
};

std::optional<QuantityRange> parseQuantityRange(LineParser &p, const char *usage, bool tipAllowed)
{
    const std::optional<ScenarioQuantity> q = quantityFromName(p.at(2));
    if (!q || (!tipAllowed && isTipQuantity(*q)))
        return p.fail(QStringLiteral("expect %1: unknown quantity '%2' (usage: %3)").arg(quoteInput(p.at(1)), quoteInput(p.at(2)), QLatin1String(usage)));
    const auto lo = p.number(3, "MIN");
    if (!lo)
        return std::nullopt;
    const double factor = 1.0 / displayFactor(*q);
    QuantityRange range{*q, *lo * factor, std::nullopt};
    if (p.size() == 5) {
        const auto hi = p.number(4, "MAX");
        if (!hi)
            return std::nullopt;
        if (*hi < *lo)
            return p.fail(QStringLiteral("MAX %1 is below MIN %2").arg(quoteInput(p.at(4)), quoteInput(p.at(3))));
        range.max = *hi * factor;
    }
    return range;
}

constexpr const char *kExpectMovedUsage = "expect moved x|y|z|norm|insertion|q1|q2|q3 MIN [MAX]";
constexpr const char *kExpectStayedUsage = "expect stayed insertion|q1|q2|q3 MIN MAX";

std::optional<StepKind> parseExpectMoved(LineParser &p)
{
    const auto r = parseQuantityRange(p, kExpectMovedUsage, true);
    if (!r)
        return std::nullopt;
    return ExpectMovedStep{r->quantity, r->min, r->max};
}

std::optional<StepKind> parseExpectStayed(LineParser &p)
{
    const auto r = parseQuantityRange(p, kExpectStayedUsage, false);
    if (!r)
        return std::nullopt;
    return ExpectStayedStep{r->quantity, r->min, *r->max}; // MAX is required (arity 4)
}

std::optional<StepKind> parseExpectFault(LineParser &p)
{
    const QString text = p.rest(2);
    if (text.isEmpty())
        return p.fail(QStringLiteral("expect fault needs part of the reason, e.g. 'expect fault emergency'"));
    return ExpectFaultStep{text};
}

std::optional<StepKind> parseExpectRefused(LineParser &p) { return ExpectRefusedStep{p.rest(2)}; }
std::optional<StepKind> parseExpectNearLimit(LineParser &p) { return ExpectNearLimitStep{p.rest(2)}; }

std::optional<StepKind> parseExpectPlcBit(LineParser &p)
{
    const PlcBitName *bit = nullptr;
    for (const PlcBitName &b : kPlcBits)
        if (p.at(2) == QLatin1String(b.name))
            bit = &b;
    if (!bit) {
        QStringList names;
        for (const PlcBitName &b : kPlcBits)
            names << QLatin1String(b.name);
        return p.fail(QStringLiteral("unknown PLC STATUS bit '%1' (bits: %2)").arg(quoteInput(p.at(2)), names.join(QStringLiteral(", "))));
    }
    ExpectPlcBitStep step{p.at(2), bit->bit, true};
    if (p.size() == 4) {
        const auto on = p.onOff(3);
        if (!on)
            return std::nullopt;
        step.on = *on;
    }
    return step;
}

/// `expect WHAT …`, in the order of the "unknown expectation" message.
constexpr CommandSpec kExpectations[] = {
    {"state", 2, 2, parseExpectState, "expect state STATE", "the console is in STATE"},
    {"tip", 5, 5, parseExpectTip, "expect tip X_MM Y_MM Z_MM TOL_MM", "the measured tip is within TOL_MM of (X, Y, Z) mm"},
    {"moved", 3, 4, parseExpectMoved, kExpectMovedUsage, "the displacement of Q since `mark` lies within MIN..MAX (or is at least MIN)"},
    {"stayed", 4, 4, parseExpectStayed, kExpectStayedUsage, "every measurement of Q since `mark` stayed within MIN..MAX"},
    {"within_limits", 1, 1, parseBare<ExpectWithinLimitsStep>, "expect within_limits", "since `mark`, no joint went beyond its soft limit"},
    {"wrist_homed", 1, 1, parseBare<ExpectWristHomedStep>, "expect wrist_homed", "the instrument reports its wrist homed"},
    {"fault", kFreeArity, 0, parseExpectFault, "expect fault TEXT", "the console reports a fault containing TEXT"},
    {"refused", kFreeArity, 0, parseExpectRefused, "expect refused [TEXT]", "the action on the line before was refused (reason containing TEXT)"},
    {"near_limit", kFreeArity, 0, parseExpectNearLimit, "expect near_limit [TEXT]", "since `mark`, a near-limit message (containing TEXT) was shown"},
    {"plc_bit", 2, 3, parseExpectPlcBit, "expect plc_bit NAME [on|off]", "the PLC STATUS bit NAME is set (on) or clear"},
};

std::optional<StepKind> parseExpect(LineParser &p)
{
    if (p.size() < 2)
        return p.fail(QStringLiteral("expect needs what to expect (state, tip, moved, stayed, within_limits, fault, refused, near_limit, plc_bit)"));
    if (const CommandSpec *e = findCommand(kExpectations, p.at(1)))
        return parseWith(*e, p);
    QStringList names;
    for (const CommandSpec &e : kExpectations)
        names << QLatin1String(e.keyword);
    return p.fail(QStringLiteral("unknown expectation '%1' (expected %2)").arg(quoteInput(p.at(1)), names.join(QStringLiteral(", "))));
}

/// Every command, in the order of docs/scenarios.md. The usage of a command without arguments
/// is its keyword (as the arity error shows it).
constexpr CommandSpec kCommands[] = {
    // actions
    {"enable", 0, 0, parseBare<EnableStep>, "enable", "drives on"},
    {"disable", 0, 0, parseBare<DisableStep>, "disable", "drives off"},
    {"home", 0, 4, parseHome, "home [all | q1 q2 q3 wrist]", "homes all axes (and the wrist), or the ones listed"},
    {"tool", 1, 1, parseTool, "tool endoscope|instrument", "switches the tool profile (drives off)"},
    {"sim", 2, 3, parseSim, "sim pico restart|drop|stall on|off|refuse_sets on|off|overcurrent AXIS",
     "injects a fault into the simulated Pico (--simulate only)"},
    {"move_to", 3, 3, parseMoveTo, "move_to X_MM Y_MM Z_MM", "planned move of the tip to (X, Y, Z) mm"},
    {"engage", 0, 0, parseBare<EngageStep>, "engage", "teleoperation on"},
    {"disengage", 0, 0, parseBare<DisengageStep>, "disengage", "teleoperation off"},
    {"estop", 0, 0, parseBare<EStopStep>, "estop", "E-stop, as the red button"},
    {"reset", 0, 0, parseBare<ResetStep>, "reset", "resets the E-stop in E-Stop, the fault otherwise"},
    // operator input
    {"scale", 1, 1, parseScale, "scale 0.05..1", "motion scale (the slider)"},
    {"clutch", 1, 1, parseSwitch<ClutchStep>, "clutch on|off", "holds or releases the clutch"},
    {"grip", 1, 1, parseSwitch<GripStep>, "grip on|off", "holds or releases the grip button"},
    {"jog", 2, 2, parseJog, "jog +x|-x|+y|-y|+z|-z|+rx|-rx|+ry|-ry|+rz|-rz HOLD_MS", "holds a jog key for HOLD_MS ms"},
    {"input", kFreeArity, 0, parseInput, "input T_MS X Y Z RX RY RZ [BUTTONS_HEX]",
     "one 3D-mouse sample; consecutive lines form one block played in time"},
    // pacing and bookkeeping
    {"wait", 1, 1, parseWait, "wait MS", "lets time pass"},
    {"wait_state", 1, 2, parseWaitState, "wait_state STATE [TIMEOUT_MS]", "waits until the console is in STATE"},
    {"mark", 0, 0, parseBare<MarkStep>, "mark", "starts a measurement window"},
    {"screenshot", 1, 1, parseScreenshot, "screenshot FILE.png", "saves the console window (skipped headless)"},
    {"record", 1, 1, parseRecord, "record start|stop", "starts or stops the camera recording"},
    // expectations
    {"expect", kFreeArity, 0, parseExpect, "expect WHAT …", "checks an expectation (kExpectations)"},
};

/// Parses one line.
std::optional<StepKind> parseLine(LineParser &p)
{
    if (const CommandSpec *c = findCommand(kCommands, p.at(0)))
        return parseWith(*c, p);
    return p.fail(QStringLiteral("unknown command '%1'").arg(quoteInput(p.at(0))));
}

/// Collects the steps of a file and checks where each may stand.
class ScenarioBuilder {
public:
    explicit ScenarioBuilder(const QString &source) { m_scenario.source = source; }

    /// Appends \a step (an input line to the block before it). The problem, if it cannot stand here.
    std::optional<QString> add(ScenarioStep step)
    {
        std::vector<ScenarioStep> &steps = m_scenario.steps;
        if (auto *input = std::get_if<InputStep>(&step.kind)) {
            input->samples.front().line = step.line;
            if (auto *block = steps.empty() ? nullptr : std::get_if<InputStep>(&steps.back().kind))
                return join(*block, input->samples.front());
        }
        if (std::holds_alternative<ExpectRefusedStep>(step.kind) && (steps.empty() || !isAction(steps.back().kind)))
            return QStringLiteral("expect refused must follow an action (enable, disable, home, move_to, engage, disengage, reset, estop)");
        if (std::holds_alternative<ExpectMovedStep>(step.kind) && !m_seenMark)
            return QStringLiteral("expect moved needs an earlier 'mark' (the displacement is measured from it)");
        m_seenMark = m_seenMark || std::holds_alternative<MarkStep>(step.kind);
        steps.push_back(std::move(step));
        return std::nullopt;
    }
    Scenario take() { return std::move(m_scenario); }

private:
    static std::optional<QString> join(InputStep &block, const drivers::ScriptStep &sample)
    {
        if (sample.at < block.samples.back().at)
            return QStringLiteral("input time %1 ms is before the previous sample's %2 ms (times are relative to the block's first line and must not decrease)")
                .arg(sample.at.count())
                .arg(block.samples.back().at.count());
        block.samples.push_back(sample);
        return std::nullopt;
    }

    Scenario m_scenario;
    bool m_seenMark = false;
};

/// \a line without its comment, trimmed.
QString withoutComment(QString line)
{
    if (const qsizetype hash = line.indexOf(QLatin1Char('#')); hash >= 0)
        line.truncate(hash);
    return line.trimmed();
}

} // namespace

std::vector<ScenarioCommandInfo> scenarioCommands()
{
    // The expectations' keywords with their "expect ": static, so that the pointers stay valid.
    static const std::vector<QByteArray> expectKeywords = [] {
        std::vector<QByteArray> k;
        for (const CommandSpec &e : kExpectations)
            k.push_back(QByteArray("expect ") + e.keyword);
        return k;
    }();
    std::vector<ScenarioCommandInfo> list;
    for (const CommandSpec &c : kCommands)
        if (c.parse != parseExpect)
            list.push_back({c.keyword, c.usage, c.summary});
    for (std::size_t i = 0; i < std::size(kExpectations); ++i)
        list.push_back({expectKeywords[i].constData(), kExpectations[i].usage, kExpectations[i].summary});
    return list;
}

QString quoteInput(QStringView text)
{
    QString out;
    out.reserve(std::min<qsizetype>(text.size(), kQuoteMaxChars) + 1);
    for (qsizetype i = 0; i < text.size();) {
        // One code point (a surrogate pair counts as one; a lone surrogate is escaped).
        char32_t c = text[i].unicode();
        qsizetype units = 1;
        if (text[i].isHighSurrogate() && i + 1 < text.size() && text[i + 1].isLowSurrogate()) {
            c = QChar::surrogateToUcs4(text[i], text[i + 1]);
            units = 2;
        }
        QString piece;
        if (c == U'\\')
            piece = QStringLiteral("\\\\");
        else if (c == U'\t')
            piece = QStringLiteral("\\t");
        else if (c == U'\n')
            piece = QStringLiteral("\\n");
        else if (c == U'\r')
            piece = QStringLiteral("\\r");
        else if (QChar::isPrint(c) && QChar::category(c) != QChar::Separator_Line && QChar::category(c) != QChar::Separator_Paragraph)
            piece = text.mid(i, units).toString();
        else if (c < 0x100) // C0 and C1 controls (ESC, CSI), DEL
            piece = QStringLiteral("\\x%1").arg(static_cast<uint>(c), 2, 16, QLatin1Char('0'));
        else if (c < 0x10000) // format characters (bidi overrides), separators, lone surrogates, …
            piece = QStringLiteral("\\u%1").arg(static_cast<uint>(c), 4, 16, QLatin1Char('0'));
        else
            piece = QStringLiteral("\\U%1").arg(static_cast<uint>(c), 8, 16, QLatin1Char('0'));
        if (out.size() + piece.size() > kQuoteMaxChars) {
            out += QChar(0x2026); // …
            break;
        }
        out += piece;
        i += units;
    }
    return out;
}

QString ScenarioError::text() const
{
    if (line > 0)
        return QStringLiteral("%1:%2: %3").arg(source).arg(line).arg(message);
    return QStringLiteral("%1: %2").arg(source, message);
}

std::variant<Scenario, ScenarioError> parseScenario(const QString &text, const QString &source)
{
    ScenarioBuilder builder(source);
    const QStringList lines = text.split(QLatin1Char('\n'));
    for (int n = 0; n < lines.size(); ++n) {
        const int lineNo = n + 1;
        const QString line = withoutComment(lines[n]);
        if (line.isEmpty())
            continue;
        static const QRegularExpression space(QStringLiteral("\\s+"));
        const QStringList tokens = line.split(space, Qt::SkipEmptyParts);
        LineParser parser(tokens);
        std::optional<StepKind> kind = parseLine(parser);
        if (!kind)
            return ScenarioError{source, lineNo, parser.error};
        if (const auto misplaced = builder.add(ScenarioStep{lineNo, line, std::move(*kind)}))
            return ScenarioError{source, lineNo, *misplaced};
    }
    Scenario scenario = builder.take();
    if (scenario.steps.empty())
        return ScenarioError{source, 0, QStringLiteral("the scenario has no steps")};
    return scenario;
}

namespace {

/// The content of the scenario file \a path, CRs dropped as a text file is read, or why it is
/// not read (see loadScenario()), in the scenario's words.
std::variant<QByteArray, QString> readScenarioFile(const QString &path)
{
    auto content = drivers::readRegularFile(path, kScenarioMaxBytes);
    if (auto *data = std::get_if<QByteArray>(&content)) {
        data->removeIf([](char c) { return c == '\r'; });
        return std::move(*data);
    }
    const drivers::FileRefusal &r = std::get<drivers::FileRefusal>(content);
    switch (r.reason) {
    case drivers::FileRefusal::Reason::System: return QString::fromLocal8Bit(std::strerror(r.error));
    case drivers::FileRefusal::Reason::NotRegular:
        return QStringLiteral("it is %1, not a regular file").arg(drivers::describeFileKind(r.mode));
    case drivers::FileRefusal::Reason::TooLarge:
        return QStringLiteral("it is larger than %1 (%2 bytes)").arg(drivers::describeByteLimit(kScenarioMaxBytes)).arg(r.size);
    case drivers::FileRefusal::Reason::Grew: break;
    }
    return QStringLiteral("it is larger than %1").arg(drivers::describeByteLimit(kScenarioMaxBytes));
}

} // namespace

std::variant<Scenario, ScenarioError> loadScenario(const QString &path)
{
    auto content = readScenarioFile(path);
    if (const auto *why = std::get_if<QString>(&content))
        return ScenarioError{path, 0, QStringLiteral("cannot read the scenario: %1").arg(*why)};
    return parseScenario(QString::fromUtf8(std::get<QByteArray>(content)), path);
}

std::optional<ScenarioError> checkScenario(const Scenario &scenario, const core::Kinematics &kinematics)
{
    for (const ScenarioStep &step : scenario.steps) {
        const auto *move = std::get_if<MoveToStep>(&step.kind);
        if (!move)
            continue;
        const core::IkResult ik = kinematics.inverse(move->point, core::LimitSet::Soft);
        if (ik.status != core::KinematicsStatus::Ok) {
            QString why = QString::fromUtf8(core::describe(ik.status));
            if (ik.joint >= 0)
                why += QStringLiteral(" (q%1)").arg(ik.joint + 1);
            return ScenarioError{scenario.source, step.line,
                                 QStringLiteral("move_to %1 cannot be reached within the soft limits: %2").arg(mmText(move->point), why)};
        }
    }
    return std::nullopt;
}
// --- runner ---------------------------------------------------------------------------------

namespace {

/// A decision of the control loop, as received (from the loop thread).
struct Decided {
    core::Request request;
    bool accepted;
    QString reason;
    std::uint64_t cycles; ///< latest().cycles when received: the decision's cycle is later
};

/// What was seen since the last `mark`, sampled every event-loop slice.
struct Observed {
    Eigen::Vector3d markTip = Eigen::Vector3d::Zero();
    bool markTipValid = false;
    double markInsertion = 0.0;
    Eigen::Vector3d markQ = Eigen::Vector3d::Zero();
    QStringList nearLimitTexts;
    std::array<double, 4> min{}, max{}; ///< insertion, q1, q2, q3 [SI]
    bool any = false;
    int limitExcessJoint = -1;           ///< first joint seen outside its soft limits
    double limitExcess = 0.0;            ///< by how much [rad | m]
};

/// The origin of the scenario's requests (event log, supervisor decisions).
QString scenarioOrigin() { return QStringLiteral("scenario"); }

class Runner {
public:
    Runner(const Scenario &scenario, ConsoleSystem &system, ConsoleWindow *window, QTextStream &out, QTextStream &err)
        : m_scenario(scenario), m_system(system), m_window(window), m_out(out), m_err(err)
    {
    }

    int run();

private:
    drivers::ControlLoop *loop() const { return m_system.loop(); }
    void pump(int ms);
    /// Pumps until \a done() or the timeout; observes every slice. Returns whether done() held.
    template <typename Pred>
    bool pumpUntil(Pred done, int timeoutMs);
    void observe();
    void resetObservation();
    bool windowClosed() const;

    /// Issues an action and waits for the loop's decision. nullopt: ok; otherwise the failure text.
    /// Runs step \a index: its handler below. nullopt: ok; otherwise the failure text.
    std::optional<QString> executeAt(std::size_t index);
    // One handler per step kind (the actions wait for the loop's decision).
    std::optional<QString> execute(const EnableStep &) { return simpleAction(core::Request::Enable); }
    std::optional<QString> execute(const DisableStep &) { return simpleAction(core::Request::Disable); }
    std::optional<QString> execute(const HomeStep &step);
    std::optional<QString> execute(const MoveToStep &step);
    std::optional<QString> execute(const EngageStep &) { return simpleAction(core::Request::EngageTeleop); }
    std::optional<QString> execute(const DisengageStep &) { return simpleAction(core::Request::DisengageTeleop); }
    std::optional<QString> execute(const EStopStep &);
    std::optional<QString> execute(const ResetStep &);
    std::optional<QString> execute(const ScaleStep &step);
    std::optional<QString> execute(const InputStep &step);
    std::optional<QString> execute(const ClutchStep &step);
    std::optional<QString> execute(const GripStep &step);
    std::optional<QString> execute(const JogStep &step);
    std::optional<QString> execute(const WaitStep &step);
    std::optional<QString> execute(const WaitStateStep &step);
    std::optional<QString> execute(const MarkStep &);
    std::optional<QString> execute(const ScreenshotStep &step);
    std::optional<QString> execute(const RecordStep &step);
    std::optional<QString> execute(const ToolStep &step);
    std::optional<QString> execute(const SimPicoStep &step);
    std::optional<QString> execute(const ExpectStateStep &step);
    std::optional<QString> execute(const ExpectTipStep &step);
    std::optional<QString> execute(const ExpectMovedStep &step);
    std::optional<QString> execute(const ExpectStayedStep &step);
    std::optional<QString> execute(const ExpectWithinLimitsStep &);
    std::optional<QString> execute(const ExpectWristHomedStep &);
    std::optional<QString> execute(const ExpectFaultStep &step);
    std::optional<QString> execute(const ExpectRefusedStep &step);
    std::optional<QString> execute(const ExpectNearLimitStep &step);
    std::optional<QString> execute(const ExpectPlcBitStep &step);

    void clearDecisions();
    /// Sends \a request (an action without arguments) and waits for the decision on it.
    std::optional<QString> simpleAction(core::Request request);
    /// Waits for the loop's decision on \a request, just sent. nullopt: accepted, or refused
    /// when the next step expects it.
    std::optional<QString> awaitDecision(core::Request request);
    /// Takes the decisions received so far up to the first on \a request, into \a decided.
    bool takeDecision(core::Request request, std::optional<Decided> &decided);
    /// The failure of a step that pumped (wait, jog) when the window was closed meanwhile.
    std::optional<QString> windowStillOpen() const;
    std::optional<QString> startRecording(drivers::Recorder &recorder);
    std::optional<QString> stopRecording(drivers::Recorder &recorder);
    /// Follows the decisions of the loop, also of one recreated by `tool` (a new configuration).
    void followDecisions(QMetaObject::Connection &connection);
    void reportFailure(const ScenarioStep &step, double started, const QString &failure);
    void reportOk(const ScenarioStep &step, double started);
    void reportPassed();
    void leaveSafe();
    double seconds() const { return m_clock.elapsed() / 1000.0; }
    const Scenario &m_scenario;
    ConsoleSystem &m_system;
    ConsoleWindow *m_window;
    QTextStream &m_out;
    QTextStream &m_err;
    QElapsedTimer m_clock;
    std::mutex m_decidedMutex;
    std::deque<Decided> m_decided;
    std::optional<Decided> m_lastDecision; ///< of the last action
    bool m_refusalExpected = false;        ///< the step after the current one is `expect refused`
    Observed m_seen;
    QString m_note; ///< detail printed after "ok"
};

void Runner::pump(int ms)
{
    QEventLoop events;
    QTimer::singleShot(std::max(0, ms), &events, &QEventLoop::quit);
    events.exec();
}

template <typename Pred>
bool Runner::pumpUntil(Pred done, int timeoutMs)
{
    QElapsedTimer t;
    t.start();
    for (;;) {
        observe();
        if (done())
            return true;
        if (t.elapsed() >= timeoutMs || windowClosed())
            return false;
        pump(kSliceMs);
    }
}

bool Runner::windowClosed() const
{
    return m_window && !m_window->window()->isVisible();
}

void Runner::resetObservation()
{
    const drivers::ControlSnapshot s = loop()->latest();
    m_seen = Observed{};
    m_seen.markTip = s.tip;
    m_seen.markTipValid = s.tipValid;
    m_seen.markInsertion = s.insertion;
    m_seen.markQ = s.measuredQ;
    observe();
}

void Runner::observe()
{
    const drivers::ControlSnapshot s = loop()->latest();
    if (!s.nearLimitText.isEmpty() && !m_seen.nearLimitTexts.contains(s.nearLimitText))
        m_seen.nearLimitTexts << s.nearLimitText;
    // Joint figures only once the PLC reports positions (homed or at least enabled).
    if (s.plc.health != drivers::LinkHealth::Up || !(s.plcStatus & drivers::icd::status::Enabled))
        return;
    const std::array<double, 4> v{s.insertion, s.measuredQ[0], s.measuredQ[1], s.measuredQ[2]};
    for (std::size_t i = 0; i < v.size(); ++i) {
        m_seen.min[i] = m_seen.any ? std::min(m_seen.min[i], v[i]) : v[i];
        m_seen.max[i] = m_seen.any ? std::max(m_seen.max[i], v[i]) : v[i];
    }
    m_seen.any = true;
    if (m_seen.limitExcessJoint < 0 && (s.homedMask & 0x7) == 0x7) {
        const auto &joints = m_system.config().robot.joints;
        for (int j = 0; j < 3; ++j) {
            // Allowed: the PLC's in-position window and its following error, never more.
            const double slack = joints[j].maxFollowingError;
            const double below = joints[j].softMin - s.measuredQ[j];
            const double above = s.measuredQ[j] - joints[j].softMax;
            if (below > slack || above > slack) {
                m_seen.limitExcessJoint = j;
                m_seen.limitExcess = std::max(below, above);
                break;
            }
        }
    }
}

// -- actions

void Runner::clearDecisions()
{
    std::lock_guard lock(m_decidedMutex);
    m_decided.clear();
}

std::optional<QString> Runner::simpleAction(core::Request request)
{
    clearDecisions();
    loop()->request(request, scenarioOrigin());
    return awaitDecision(request);
}

bool Runner::takeDecision(core::Request request, std::optional<Decided> &decided)
{
    std::lock_guard lock(m_decidedMutex);
    while (!m_decided.empty()) {
        const Decided x = m_decided.front();
        m_decided.pop_front();
        if (x.request == request) {
            decided = x;
            return true;
        }
    }
    return false;
}

std::optional<QString> Runner::awaitDecision(core::Request request)
{
    std::optional<Decided> d;
    pumpUntil([&] { return takeDecision(request, d); }, kDecisionTimeoutMs);
    if (!d)
        return QStringLiteral("expected a decision on %1 within %2 ms, got none").arg(QLatin1String(core::describe(request))).arg(kDecisionTimeoutMs);
    // Let the snapshot catch up with the decision's cycle, so the next step sees its new state.
    const std::uint64_t after = d->cycles + 2;
    pumpUntil([&] { return loop()->latest().cycles >= after; }, 1000);
    m_lastDecision = d;
    if (!d->accepted && !m_refusalExpected)
        return QStringLiteral("expected %1 to be accepted, got refused: %2").arg(QLatin1String(core::describe(request)), d->reason);
    m_note = d->accepted ? QString() : QStringLiteral("refused: ") + d->reason;
    return std::nullopt;
}

std::optional<QString> Runner::execute(const HomeStep &step)
{
    clearDecisions();
    loop()->requestHome(step.mask, scenarioOrigin());
    return awaitDecision(core::Request::Home);
}

std::optional<QString> Runner::execute(const MoveToStep &step)
{
    clearDecisions();
    const core::IkResult ik = loop()->kinematics().inverse(step.point, core::LimitSet::Soft);
    if (ik.status != core::KinematicsStatus::Ok)
        return QStringLiteral("expected move_to %1 to be reachable, got %2").arg(mmText(step.point), QString::fromUtf8(core::describe(ik.status)));
    drivers::MoveRequest move;
    move.target = ik.q;
    QString why;
    if (!loop()->requestMove(move, &why)) {
        // Refused when queued: that is the decision.
        m_lastDecision = Decided{core::Request::StartMove, false, why, 0};
        if (m_refusalExpected)
            return std::nullopt;
        return QStringLiteral("expected move_to to be accepted, got refused: %1").arg(why);
    }
    return awaitDecision(core::Request::StartMove);
}

std::optional<QString> Runner::execute(const EStopStep &)
{
    clearDecisions();
    loop()->emergencyStop(scenarioOrigin());
    return awaitDecision(core::Request::EStop);
}

std::optional<QString> Runner::execute(const ResetStep &)
{
    clearDecisions();
    const core::Request request = loop()->latest().state == core::SystemState::EStop ? core::Request::ResetEStop
                                                                                      : core::Request::ResetFault;
    loop()->request(request, scenarioOrigin());
    return awaitDecision(request);
}

// -- operator input

std::optional<QString> Runner::execute(const ScaleStep &step)
{
    if (m_window) // the slider shows it (and passes it on, as when the surgeon moves it)
        m_window->controls()->setMotionScale(step.scale);
    loop()->setMotionScale(step.scale);
    pumpUntil([&] { return std::abs(loop()->latest().motionScale - step.scale) < 1e-9; }, 1000);
    return std::nullopt;
}

std::optional<QString> Runner::execute(const InputStep &step)
{
    drivers::ScriptedInput *script = m_system.script();
    script->setScript(step.samples);
    bool finished = false;
    const QMetaObject::Connection c = QObject::connect(script, &drivers::ScriptedInput::finished, [&] { finished = true; });
    script->start();
    const int length = static_cast<int>(step.samples.back().at.count());
    const bool ok = pumpUntil([&] { return finished; }, length + 5000);
    QObject::disconnect(c);
    if (!ok) {
        script->stop();
        return QStringLiteral("expected the %1 samples to play within %2 ms, got %3 ms").arg(step.samples.size()).arg(length).arg(script->elapsed().count());
    }
    m_note = QStringLiteral("%1 samples over %2 ms").arg(step.samples.size()).arg(length);
    return std::nullopt;
}

std::optional<QString> Runner::execute(const ClutchStep &step)
{
    m_system.keyboard()->setActionHeld(drivers::JogAction::Clutch, step.on);
    return std::nullopt;
}

std::optional<QString> Runner::execute(const GripStep &step)
{
    m_system.keyboard()->setActionHeld(drivers::JogAction::Grip, step.on);
    return std::nullopt;
}

std::optional<QString> Runner::windowStillOpen() const
{
    if (windowClosed())
        return QStringLiteral("expected the window to stay open, got it closed");
    return std::nullopt;
}

std::optional<QString> Runner::execute(const JogStep &step)
{
    drivers::KeyboardJogInput *keys = m_system.keyboard();
    keys->setActionHeld(step.action, true);
    QElapsedTimer t;
    t.start();
    pumpUntil([] { return false; }, step.holdMs);
    keys->setActionHeld(step.action, false);
    m_note = QStringLiteral("held %1 ms").arg(t.elapsed());
    return windowStillOpen();
}

// -- pacing and bookkeeping

std::optional<QString> Runner::execute(const WaitStep &step)
{
    pumpUntil([] { return false; }, step.durationMs);
    return windowStillOpen();
}

/// The state as the messages show it, with the fault's text.
QString stateText(const drivers::ControlSnapshot &s)
{
    QString text = QString::fromLatin1(core::describe(s.state));
    if (!s.faultText.isEmpty())
        text += QStringLiteral(" (%1)").arg(s.faultText);
    return text;
}

std::optional<QString> Runner::execute(const WaitStateStep &step)
{
    QElapsedTimer t;
    t.start();
    // Entering Fault or E-Stop while waiting for another state ends the wait at once (a state
    // the wait started in, e.g. E-Stop before a reset is confirmed, does not).
    const core::SystemState initial = loop()->latest().state;
    auto isStop = [](core::SystemState x) { return x == core::SystemState::Fault || x == core::SystemState::EStop; };
    core::SystemState seen = initial;
    const bool ok = pumpUntil(
        [&] {
            seen = loop()->latest().state;
            return seen == step.state || (isStop(seen) && seen != initial);
        },
        step.timeoutMs);
    if (ok && seen == step.state) {
        m_note = QStringLiteral("after %1 ms").arg(t.elapsed());
        return std::nullopt;
    }
    const QString got = stateText(loop()->latest());
    if (ok)
        return QStringLiteral("expected state %1, got %2 after %3 ms").arg(QLatin1String(core::describe(step.state)), got).arg(t.elapsed());
    return QStringLiteral("expected state %1 within %2 ms, got %3").arg(QLatin1String(core::describe(step.state))).arg(step.timeoutMs).arg(got);
}

std::optional<QString> Runner::execute(const MarkStep &)
{
    resetObservation();
    m_note = m_seen.markTipValid ? QStringLiteral("tip %1").arg(mmText(m_seen.markTip)) : QStringLiteral("tip not known");
    return std::nullopt;
}

std::optional<QString> Runner::execute(const ScreenshotStep &step)
{
    if (!m_window) {
        m_note = QStringLiteral("skipped (headless)");
        return std::nullopt;
    }
    if (!m_window->window()->grab().save(step.file))
        return QStringLiteral("expected the screenshot to be saved to %1, got a write error").arg(quoteInput(step.file));
    m_note = quoteInput(step.file);
    return std::nullopt;
}

std::optional<QString> Runner::startRecording(drivers::Recorder &recorder)
{
    if (recorder.isRecording())
        return QStringLiteral("expected to start a recording, got one already running");
    if (!recorder.start())
        return QStringLiteral("expected the recording to start, got: %1").arg(recorder.errorString());
    m_system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("scenario"),
                             QStringLiteral("recording started in %1").arg(recorder.directory()));
    m_note = QStringLiteral("recording in %1").arg(recorder.directory());
    return std::nullopt;
}

std::optional<QString> Runner::stopRecording(drivers::Recorder &recorder)
{
    if (!recorder.isRecording())
        return QStringLiteral("expected a recording to stop, got none running");
    recorder.stop();
    const drivers::Recorder::Stats st = recorder.stats();
    m_system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("scenario"), QStringLiteral("recording stopped"));
    m_note = QStringLiteral("%1 frames, %2 dropped, %3 part(s)").arg(st.framesWritten).arg(st.framesDropped).arg(st.part);
    return std::nullopt;
}

std::optional<QString> Runner::execute(const RecordStep &step)
{
    // The camera recording, as the Record button: recording.directory, telemetry per frame.
    drivers::Recorder *rec = m_system.recorder();
    if (const auto failure = step.start ? startRecording(*rec) : stopRecording(*rec))
        return failure;
    if (m_window)
        m_window->controls()->setRecording(rec->isRecording(), false);
    return std::nullopt;
}

std::optional<QString> Runner::execute(const ToolStep &step)
{
    const QString name = step.tool == core::ToolKind::Instrument ? QStringLiteral("instrument") : QStringLiteral("endoscope");
    QString error;
    if (!m_system.setTool(step.tool, &error))
        return QStringLiteral("tool %1 refused: %2").arg(quoteInput(name), error);
    m_note = QStringLiteral("tool profile %1").arg(quoteInput(name));
    return std::nullopt;
}

std::optional<QString> Runner::execute(const SimPicoStep &step)
{
    drivers::PicoSimulator *sim = m_system.picoSimulator();
    if (!sim)
        return QStringLiteral("sim: the simulated Pico runs only with --simulate");
    switch (step.injection) {
    case SimPicoStep::Injection::Restart: sim->powerCycle(); break;
    case SimPicoStep::Injection::Drop: sim->dropConnection(); break;
    case SimPicoStep::Injection::Stall: sim->setTelemetryStalled(step.on); break;
    case SimPicoStep::Injection::RefuseSets: sim->setRefuseSets(step.on); break;
    case SimPicoStep::Injection::Overcurrent: sim->injectOvercurrent(step.axis); break;
    }
    m_note = QStringLiteral("injected into the simulated Pico");
    return std::nullopt;
}

// -- expectations

std::optional<QString> Runner::execute(const ExpectStateStep &step)
{
    const drivers::ControlSnapshot s = loop()->latest();
    if (s.state == step.state)
        return std::nullopt;
    return QStringLiteral("expected state %1, got %2").arg(QLatin1String(core::describe(step.state)), stateText(s));
}

std::optional<QString> Runner::execute(const ExpectTipStep &step)
{
    const drivers::ControlSnapshot s = loop()->latest();
    if (!s.tipValid)
        return QStringLiteral("expected tip %1 ± %2 mm, got no valid tip").arg(mmText(step.point)).arg(step.tolerance / kMm);
    const double d = (s.tip - step.point).norm();
    if (d > step.tolerance)
        return QStringLiteral("expected tip %1 ± %2 mm, got %3 (%4 mm away)")
            .arg(mmText(step.point)).arg(step.tolerance / kMm).arg(mmText(s.tip)).arg(d / kMm, 0, 'f', 3);
    m_note = QStringLiteral("%1 mm away").arg(d / kMm, 0, 'f', 3);
    return std::nullopt;
}

/// The change of \a q from the mark in \a seen to the snapshot \a s [SI].
double displacement(const drivers::ControlSnapshot &s, const Observed &seen, ScenarioQuantity q)
{
    const Eigen::Vector3d d = s.tip - seen.markTip;
    switch (q) {
    case ScenarioQuantity::TipX: return d.x();
    case ScenarioQuantity::TipY: return d.y();
    case ScenarioQuantity::TipZ: return d.z();
    case ScenarioQuantity::TipNorm: return d.norm();
    case ScenarioQuantity::Insertion: return s.insertion - seen.markInsertion;
    case ScenarioQuantity::Q1: return s.measuredQ[0] - seen.markQ[0];
    case ScenarioQuantity::Q2: return s.measuredQ[1] - seen.markQ[1];
    case ScenarioQuantity::Q3: return s.measuredQ[2] - seen.markQ[2];
    }
    return 0.0;
}

std::optional<QString> Runner::execute(const ExpectMovedStep &step)
{
    const drivers::ControlSnapshot s = loop()->latest();
    const double v = displacement(s, m_seen, step.quantity);
    if (isTipQuantity(step.quantity) && (!s.tipValid || !m_seen.markTipValid))
        return QStringLiteral("expected the tip to have moved, got no valid tip %1").arg(m_seen.markTipValid ? QStringLiteral("now") : QStringLiteral("at the mark"));
    const double f = displayFactor(step.quantity);
    const QLatin1String unit(displayUnit(step.quantity));
    const QLatin1String name(quantityName(step.quantity));
    const QString range = step.max ? QStringLiteral("%1..%2 %3").arg(step.min * f).arg(*step.max * f).arg(unit)
                                   : QStringLiteral("at least %1 %2").arg(step.min * f).arg(unit);
    if (v < step.min || (step.max && v > *step.max))
        return QStringLiteral("expected %1 moved %2, got %3 %4").arg(name, range).arg(v * f, 0, 'f', 3).arg(unit);
    m_note = QStringLiteral("%1 %2 %3").arg(name).arg(v * f, 0, 'f', 3).arg(unit);
    return std::nullopt;
}

std::optional<QString> Runner::execute(const ExpectStayedStep &step)
{
    const QLatin1String name(quantityName(step.quantity));
    if (!m_seen.any)
        return QStringLiteral("expected %1 to stay within its range, got no measurement (drives never enabled)").arg(name);
    // Observed::min and max: insertion, q1, q2, q3.
    const std::size_t i = step.quantity == ScenarioQuantity::Insertion ? 0 : step.quantity == ScenarioQuantity::Q1 ? 1 : step.quantity == ScenarioQuantity::Q2 ? 2 : 3;
    const double f = displayFactor(step.quantity);
    const QLatin1String unit(displayUnit(step.quantity));
    const QString seen = QStringLiteral("%1..%2 %3").arg(m_seen.min[i] * f, 0, 'f', 3).arg(m_seen.max[i] * f, 0, 'f', 3).arg(unit);
    if (m_seen.min[i] < step.min || m_seen.max[i] > step.max)
        return QStringLiteral("expected %1 to stay within %2..%3 %4, got %5").arg(name).arg(step.min * f).arg(step.max * f).arg(unit, seen);
    m_note = QStringLiteral("seen %1").arg(seen);
    return std::nullopt;
}

std::optional<QString> Runner::execute(const ExpectWithinLimitsStep &)
{
    if (m_seen.limitExcessJoint < 0)
        return std::nullopt;
    const int j = m_seen.limitExcessJoint;
    return QStringLiteral("expected every joint within its soft limits, got q%1 %2 %3 beyond")
        .arg(j + 1).arg(m_seen.limitExcess * (j == 0 ? 1.0 / kDeg : 1.0 / kMm), 0, 'f', 3).arg(j == 0 ? "deg" : "mm");
}

std::optional<QString> Runner::execute(const ExpectWristHomedStep &)
{
    const drivers::ControlSnapshot s = loop()->latest();
    if (s.pico.health == drivers::LinkHealth::Unused)
        return QStringLiteral("expected the wrist homed, but the tool profile has no wrist");
    if (!(s.picoFlags & drivers::pico::kFlagHomed))
        return QStringLiteral("expected the wrist homed, the instrument reports flags 0x%1").arg(s.picoFlags, 2, 16, QLatin1Char('0'));
    return std::nullopt;
}

std::optional<QString> Runner::execute(const ExpectFaultStep &step)
{
    const drivers::ControlSnapshot s = loop()->latest();
    const QString text = s.faultText.isEmpty() ? QString::fromLatin1(core::describe(s.fault.reason)) : s.faultText;
    if (s.fault.reason == core::FaultReason::None || !text.contains(step.text, Qt::CaseInsensitive))
        return QStringLiteral("expected a fault containing '%1', got %2").arg(quoteInput(step.text), s.fault.reason == core::FaultReason::None ? QStringLiteral("no fault") : QStringLiteral("'%1'").arg(text));
    m_note = text;
    return std::nullopt;
}

std::optional<QString> Runner::execute(const ExpectRefusedStep &step)
{
    if (!m_lastDecision)
        return QStringLiteral("expected a refusal, got no decision");
    if (m_lastDecision->accepted)
        return QStringLiteral("expected %1 to be refused, got accepted").arg(QLatin1String(core::describe(m_lastDecision->request)));
    if (!m_lastDecision->reason.contains(step.text, Qt::CaseInsensitive))
        return QStringLiteral("expected a refusal containing '%1', got '%2'").arg(quoteInput(step.text), m_lastDecision->reason);
    m_note = m_lastDecision->reason;
    return std::nullopt;
}

std::optional<QString> Runner::execute(const ExpectNearLimitStep &step)
{
    for (const QString &t : m_seen.nearLimitTexts)
        if (t.contains(step.text, Qt::CaseInsensitive)) {
            m_note = t;
            return std::nullopt;
        }
    return QStringLiteral("expected a near-limit message%1 since the mark, got %2")
        .arg(step.text.isEmpty() ? QString() : QStringLiteral(" containing '%1'").arg(quoteInput(step.text)),
             m_seen.nearLimitTexts.isEmpty() ? QStringLiteral("none") : QStringLiteral("'%1'").arg(m_seen.nearLimitTexts.join(QStringLiteral("', '"))));
}

std::optional<QString> Runner::execute(const ExpectPlcBitStep &step)
{
    // The PLC reports a command in its next status image(s): allow it a few of its cycles.
    pumpUntil(
        [&] {
            const drivers::ControlSnapshot s = loop()->latest();
            return s.plc.health == drivers::LinkHealth::Up && ((s.plcStatus & step.bit) != 0) == step.on;
        },
        kPlcBitGraceMs);
    const drivers::ControlSnapshot s = loop()->latest();
    const bool set = (s.plcStatus & step.bit) != 0;
    if (s.plc.health != drivers::LinkHealth::Up)
        return QStringLiteral("expected PLC STATUS.%1 %2, got no PLC link").arg(quoteInput(step.name.toUpper()), step.on ? "on" : "off");
    if (set != step.on)
        return QStringLiteral("expected PLC STATUS.%1 %2, got %3 (STATUS 0x%4)")
            .arg(quoteInput(step.name.toUpper()), step.on ? "on" : "off", set ? "on" : "off")
            .arg(s.plcStatus, 4, 16, QLatin1Char('0'));
    return std::nullopt;
}

std::optional<QString> Runner::executeAt(std::size_t index)
{
    const ScenarioStep &step = m_scenario.steps[index];
    m_note.clear();
    m_refusalExpected = index + 1 < m_scenario.steps.size()
                        && std::holds_alternative<ExpectRefusedStep>(m_scenario.steps[index + 1].kind);
    return std::visit([this](const auto &s) { return execute(s); }, step.kind);
}
void Runner::leaveSafe()
{
    m_system.script()->stop();
    m_system.keyboard()->releaseAll();
    const core::SystemState s = loop()->latest().state;
    if (s == core::SystemState::Teleoperation) {
        loop()->request(core::Request::DisengageTeleop, QStringLiteral("scenario end"));
        pumpUntil([&] { return loop()->latest().state != core::SystemState::Teleoperation; }, 2000);
    }
    const core::SystemState t = loop()->latest().state;
    if (t == core::SystemState::Enabled || t == core::SystemState::Homing || t == core::SystemState::Ready
        || t == core::SystemState::Moving || t == core::SystemState::Teleoperation) {
        loop()->request(core::Request::Disable, QStringLiteral("scenario end"));
        pumpUntil([&] { return loop()->latest().state == core::SystemState::Connected
                               || loop()->latest().state == core::SystemState::Disconnected
                               || loop()->latest().state == core::SystemState::Fault
                               || loop()->latest().state == core::SystemState::EStop; },
                  3000);
    }
}


void Runner::followDecisions(QMetaObject::Connection &connection)
{
    QObject::disconnect(connection);
    connection = QObject::connect(
        loop(), &drivers::ControlLoop::requestDecided, loop(),
        [this](core::Request r, bool accepted, const QString &reason) {
            const std::uint64_t cycles = loop()->latest().cycles;
            std::lock_guard lock(m_decidedMutex);
            m_decided.push_back({r, accepted, reason, cycles});
        },
        Qt::DirectConnection);
}

void Runner::reportFailure(const ScenarioStep &step, double started, const QString &failure)
{
    m_out << QStringLiteral("[%1 s] line %2: %3 — FAILED").arg(started, 8, 'f', 3).arg(step.line, 3).arg(quoteInput(step.text)) << Qt::endl;
    m_err << QStringLiteral("%1:%2: %3").arg(m_scenario.source).arg(step.line).arg(failure) << Qt::endl;
    if (m_system.eventLog())
        m_system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("scenario"),
                                 QStringLiteral("scenario failed at line %1: %2").arg(step.line).arg(failure));
}

void Runner::reportOk(const ScenarioStep &step, double started)
{
    m_out << QStringLiteral("[%1 s] line %2: %3 — ok%4")
                 .arg(started, 8, 'f', 3)
                 .arg(step.line, 3)
                 .arg(quoteInput(step.text), m_note.isEmpty() ? QString() : QStringLiteral(" (%1)").arg(m_note))
          << Qt::endl;
}

void Runner::reportPassed()
{
    m_out << QStringLiteral("scenario %1: every expectation held (%2 steps, %3 s)")
                 .arg(m_scenario.source).arg(m_scenario.steps.size()).arg(seconds(), 0, 'f', 1)
          << Qt::endl;
    if (m_system.eventLog())
        m_system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("scenario"), QStringLiteral("scenario passed"));
}

int Runner::run()
{
    // The decisions of the loop, also of a loop recreated by `tool` (a new configuration).
    QMetaObject::Connection decisions;
    followDecisions(decisions);
    const QMetaObject::Connection recreated =
        QObject::connect(&m_system, &ConsoleSystem::loopRecreated, &m_system, [this, &decisions] { followDecisions(decisions); });
    m_clock.start();
    if (m_system.eventLog())
        m_system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("scenario"),
                                 QStringLiteral("scenario %1 started (%2 steps)").arg(m_scenario.source).arg(m_scenario.steps.size()));
    resetObservation();
    int code = 0;
    for (std::size_t i = 0; i < m_scenario.steps.size() && code == 0; ++i) {
        const double started = seconds();
        if (const std::optional<QString> failure = executeAt(i)) {
            reportFailure(m_scenario.steps[i], started, *failure);
            code = 1;
        } else {
            reportOk(m_scenario.steps[i], started);
        }
    }
    leaveSafe();
    QObject::disconnect(recreated);
    QObject::disconnect(decisions);
    if (code == 0)
        reportPassed();
    return code;
}

} // namespace

int runScenario(const Scenario &scenario, ConsoleSystem &system, ConsoleWindow *window, QTextStream &out, QTextStream &err)
{
    Runner runner(scenario, system, window, out, err);
    return runner.run();
}

int runScenarioCommand(const ConsoleOptions &options, const drivers::Config &config, QTextStream &out, QTextStream &err)
{
    auto loaded = loadScenario(options.scenario);
    if (const auto *e = std::get_if<ScenarioError>(&loaded)) {
        err << e->text() << Qt::endl;
        return 2;
    }
    const Scenario &scenario = std::get<Scenario>(loaded);
    if (const auto e = checkScenario(scenario, core::Kinematics(config.robot))) {
        err << e->text() << Qt::endl;
        return 2;
    }
    ConsoleSystem system(config, options);
    QString error;
    if (!system.start(&error)) {
        err << "surgeon-console: " << error << Qt::endl;
        return 2;
    }
    std::unique_ptr<ConsoleWindow> window;
    if (!options.headless) {
        window = std::make_unique<ConsoleWindow>(system);
        window->window()->resize(1280, 720);
        window->window()->show();
    }
    out << QStringLiteral("scenario %1: %2 steps on %3%4")
               .arg(options.scenario)
               .arg(scenario.steps.size())
               .arg(options.simulate ? QStringLiteral("the simulated robot") : QStringLiteral("PLC %1").arg(system.config().plc.endpoint.toString()))
               .arg(options.headless ? QStringLiteral(", headless") : QString())
        << Qt::endl;
    const int code = runScenario(scenario, system, window.get(), out, err);
    window.reset();
    system.shutdown();
    return code;
}

} // namespace sc::app
