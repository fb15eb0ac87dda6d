#include "scenario.h"

#include "console_system.h"
#include "console_window.h"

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
#include <QFile>
#include <QRegularExpression>
#include <QTimer>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <deque>
#include <limits>
#include <mutex>
#include <numbers>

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

bool isAction(ScenarioOp op)
{
    switch (op) {
    case ScenarioOp::Enable: case ScenarioOp::Disable: case ScenarioOp::Home: case ScenarioOp::MoveTo:
    case ScenarioOp::Engage: case ScenarioOp::Disengage: case ScenarioOp::EStop: case ScenarioOp::Reset:
        return true;
    default:
        return false;
    }
}

QString mmText(const Eigen::Vector3d &p)
{
    return QStringLiteral("(%1, %2, %3) mm")
        .arg(p.x() / kMm, 0, 'f', 2)
        .arg(p.y() / kMm, 0, 'f', 2)
        .arg(p.z() / kMm, 0, 'f', 2);
}

/// Line parser: one instance per line, reports the first problem.
class LineParser {
public:
    LineParser(const QStringList &tokens) : m_tokens(tokens) {}

    QString error;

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
        if (!ok || !std::isfinite(v)) {
            error = QStringLiteral("%1 '%2' is not a number").arg(QLatin1String(what), quoteInput(m_tokens[i]));
            return std::nullopt;
        }
        return v;
    }
    std::optional<int> milliseconds(int i, const char *what)
    {
        bool ok = false;
        const qlonglong v = m_tokens[i].toLongLong(&ok);
        if (!ok || v < 0 || v > 3'600'000) {
            error = QStringLiteral("%1 '%2' is not a whole number of milliseconds in 0..3600000")
                        .arg(QLatin1String(what), quoteInput(m_tokens[i]));
            return std::nullopt;
        }
        return static_cast<int>(v);
    }
    std::optional<bool> onOff(int i)
    {
        if (m_tokens[i] == QLatin1String("on"))
            return true;
        if (m_tokens[i] == QLatin1String("off"))
            return false;
        error = QStringLiteral("'%1': expected on or off").arg(quoteInput(m_tokens[i]));
        return std::nullopt;
    }
    std::optional<core::SystemState> state(int i)
    {
        if (auto s = stateFromName(m_tokens[i]))
            return s;
        error = QStringLiteral("unknown state '%1' (states: %2)").arg(quoteInput(m_tokens[i]), QLatin1String(kStateList));
        return std::nullopt;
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
    const QString &at(int i) const { return m_tokens[i]; }
    int size() const { return static_cast<int>(m_tokens.size()); }

private:
    const QStringList &m_tokens;
};

/// Parses one line (not an input sample) into \a step. False with \a error set on a mistake.
bool parseCommand(const QStringList &t, ScenarioStep &step, QString &error)
{
    LineParser p(t);
    const QString &cmd = t[0];
    auto done = [&](bool ok) {
        if (!ok)
            error = p.error;
        return ok;
    };
    if (cmd == QLatin1String("enable") || cmd == QLatin1String("disable") || cmd == QLatin1String("engage")
        || cmd == QLatin1String("disengage") || cmd == QLatin1String("estop") || cmd == QLatin1String("reset")
        || cmd == QLatin1String("mark")) {
        step.op = cmd == QLatin1String("enable")      ? ScenarioOp::Enable
                : cmd == QLatin1String("disable")     ? ScenarioOp::Disable
                : cmd == QLatin1String("engage")      ? ScenarioOp::Engage
                : cmd == QLatin1String("disengage")   ? ScenarioOp::Disengage
                : cmd == QLatin1String("estop")       ? ScenarioOp::EStop
                : cmd == QLatin1String("reset")       ? ScenarioOp::Reset
                                                      : ScenarioOp::Mark;
        return done(p.count(0, 0, qPrintable(cmd)));
    }
    if (cmd == QLatin1String("home")) {
        step.op = ScenarioOp::Home;
        if (!p.count(0, 4, "home [all | q1 q2 q3 wrist]"))
            return done(false);
        if (t.size() == 1 || (t.size() == 2 && t[1] == QLatin1String("all"))) {
            step.mask = core::kHomeAll;
            return true;
        }
        step.mask = 0;
        for (int i = 1; i < t.size(); ++i) {
            const int j = t[i] == QLatin1String("q1") ? 0 : t[i] == QLatin1String("q2") ? 1 : t[i] == QLatin1String("q3") ? 2
                        : t[i] == QLatin1String("wrist") ? 3 : -1;
            if (j < 0) {
                error = QStringLiteral("home: unknown axis '%1' (expected all, q1, q2, q3 or wrist)").arg(quoteInput(t[i]));
                return false;
            }
            if (step.mask & (1u << j)) {
                error = QStringLiteral("home: axis %1 given twice").arg(quoteInput(t[i]));
                return false;
            }
            step.mask |= static_cast<std::uint8_t>(1u << j);
        }
        return true;
    }
    if (cmd == QLatin1String("tool")) {
        step.op = ScenarioOp::Tool;
        if (!p.count(1, 1, "tool endoscope|instrument"))
            return done(false);
        if (t[1] != QLatin1String("endoscope") && t[1] != QLatin1String("instrument")) {
            error = QStringLiteral("tool: unknown profile '%1' (expected endoscope or instrument)").arg(quoteInput(t[1]));
            return false;
        }
        step.word = t[1];
        return true;
    }
    if (cmd == QLatin1String("sim")) {
        // sim pico restart | sim pico stall on|off | sim pico overcurrent roll|pitch|yaw|grip
        // sim pico refuse_sets on|off | sim pico drop
        step.op = ScenarioOp::Sim;
        if (!p.count(2, 3, "sim pico restart|drop|stall on|off|refuse_sets on|off|overcurrent AXIS"))
            return done(false);
        if (t[1] != QLatin1String("pico")) {
            error = QStringLiteral("sim: unknown device '%1' (expected pico)").arg(quoteInput(t[1]));
            return false;
        }
        const QString what = t[2];
        step.word = what;
        if (what == QLatin1String("restart") || what == QLatin1String("drop"))
            return done(p.count(2, 2, "sim pico restart|drop"));
        if (what == QLatin1String("stall") || what == QLatin1String("refuse_sets")) {
            if (!p.count(3, 3, "sim pico stall|refuse_sets on|off"))
                return done(false);
            const auto on = p.onOff(3);
            if (!on)
                return done(false);
            step.on = *on;
            return true;
        }
        if (what == QLatin1String("overcurrent")) {
            if (!p.count(3, 3, "sim pico overcurrent roll|pitch|yaw|grip"))
                return done(false);
            const QStringList axes{QStringLiteral("roll"), QStringLiteral("pitch"), QStringLiteral("yaw"), QStringLiteral("grip")};
            const int axis = static_cast<int>(axes.indexOf(t[3]));
            if (axis < 0) {
                error = QStringLiteral("sim pico overcurrent: unknown axis '%1' (expected roll, pitch, yaw or grip)").arg(quoteInput(t[3]));
                return false;
            }
            step.mask = static_cast<std::uint8_t>(axis);
            return true;
        }
        error = QStringLiteral("sim pico: unknown injection '%1' (expected restart, drop, stall, refuse_sets, overcurrent)").arg(quoteInput(what));
        return false;
    }
    if (cmd == QLatin1String("move_to")) {
        step.op = ScenarioOp::MoveTo;
        if (!p.count(3, 3, "move_to X_MM Y_MM Z_MM"))
            return done(false);
        const auto pt = p.pointMm(1);
        if (pt)
            step.point = *pt;
        return done(pt.has_value());
    }
    if (cmd == QLatin1String("scale")) {
        step.op = ScenarioOp::Scale;
        if (!p.count(1, 1, "scale 0.05..1"))
            return done(false);
        const auto v = p.number(1, "scale");
        if (!v)
            return done(false);
        if (*v < 0.05 || *v > 1.0) {
            error = QStringLiteral("scale %1 is outside 0.05..1").arg(quoteInput(t[1]));
            return false;
        }
        step.value = *v;
        return true;
    }
    if (cmd == QLatin1String("clutch") || cmd == QLatin1String("grip")) {
        step.op = cmd == QLatin1String("clutch") ? ScenarioOp::Clutch : ScenarioOp::Grip;
        if (!p.count(1, 1, cmd == QLatin1String("clutch") ? "clutch on|off" : "grip on|off"))
            return done(false);
        const auto on = p.onOff(1);
        if (on)
            step.on = *on;
        return done(on.has_value());
    }
    if (cmd == QLatin1String("record")) {
        step.op = ScenarioOp::Record;
        if (!p.count(1, 1, "record start|stop"))
            return done(false);
        if (t[1] != QLatin1String("start") && t[1] != QLatin1String("stop")) {
            error = QStringLiteral("record: expected start or stop, got '%1'").arg(quoteInput(t[1]));
            return false;
        }
        step.on = t[1] == QLatin1String("start");
        return true;
    }
    if (cmd == QLatin1String("jog")) {
        step.op = ScenarioOp::Jog;
        if (!p.count(2, 2, "jog +x|-x|+y|-y|+z|-z|+rx|-rx|+ry|-ry|+rz|-rz HOLD_MS"))
            return done(false);
        bool found = false;
        for (const JogName &j : kJogs)
            if (t[1] == QLatin1String(j.name)) {
                step.action = j.action;
                found = true;
            }
        if (!found) {
            error = QStringLiteral("jog: unknown direction '%1' (expected +x -x +y -y +z -z +rx -rx +ry -ry +rz -rz)").arg(quoteInput(t[1]));
            return false;
        }
        const auto ms = p.milliseconds(2, "hold time");
        if (ms)
            step.durationMs = *ms;
        return done(ms.has_value());
    }
    if (cmd == QLatin1String("wait")) {
        step.op = ScenarioOp::Wait;
        if (!p.count(1, 1, "wait MS"))
            return done(false);
        const auto ms = p.milliseconds(1, "wait");
        if (ms)
            step.durationMs = *ms;
        return done(ms.has_value());
    }
    if (cmd == QLatin1String("wait_state")) {
        step.op = ScenarioOp::WaitState;
        if (!p.count(1, 2, "wait_state STATE [TIMEOUT_MS]"))
            return done(false);
        const auto s = p.state(1);
        if (!s)
            return done(false);
        step.state = *s;
        step.durationMs = kDefaultWaitStateMs;
        if (t.size() == 3) {
            const auto ms = p.milliseconds(2, "timeout");
            if (!ms)
                return done(false);
            step.durationMs = *ms;
        }
        return true;
    }
    if (cmd == QLatin1String("screenshot")) {
        step.op = ScenarioOp::Screenshot;
        if (!p.count(1, 1, "screenshot FILE.png"))
            return done(false);
        step.word = t[1];
        return true;
    }
    if (cmd == QLatin1String("expect")) {
        if (t.size() < 2) {
            error = QStringLiteral("expect needs what to expect (state, tip, moved, stayed, within_limits, fault, refused, near_limit, plc_bit)");
            return false;
        }
        const QString &what = t[1];
        // The free-text expectations take the rest of the line.
        const QString rest = QStringList(t.mid(2)).join(QLatin1Char(' '));
        if (what == QLatin1String("state")) {
            step.op = ScenarioOp::ExpectState;
            if (!p.count(2, 2, "expect state STATE"))
                return done(false);
            const auto s = p.state(2);
            if (s)
                step.state = *s;
            return done(s.has_value());
        }
        if (what == QLatin1String("tip")) {
            step.op = ScenarioOp::ExpectTip;
            if (!p.count(5, 5, "expect tip X_MM Y_MM Z_MM TOL_MM"))
                return done(false);
            const auto pt = p.pointMm(2);
            const auto tol = pt ? p.number(5, "tolerance") : std::nullopt;
            if (!tol)
                return done(false);
            if (*tol <= 0.0) {
                error = QStringLiteral("tolerance %1 must be positive").arg(quoteInput(t[5]));
                return false;
            }
            step.point = *pt;
            step.value = *tol * kMm;
            return true;
        }
        if (what == QLatin1String("moved") || what == QLatin1String("stayed")) {
            const bool moved = what == QLatin1String("moved");
            step.op = moved ? ScenarioOp::ExpectMoved : ScenarioOp::ExpectStayed;
            const char *usage = moved ? "expect moved x|y|z|norm|insertion|q1|q2|q3 MIN [MAX]"
                                      : "expect stayed insertion|q1|q2|q3 MIN MAX";
            if (!p.count(moved ? 3 : 4, moved ? 4 : 4, usage))
                return done(false);
            bool found = false;
            for (const QuantityName &n : kQuantities)
                if (t[2] == QLatin1String(n.name)) {
                    step.quantity = n.quantity;
                    found = true;
                }
            const bool tipOnly = step.quantity == ScenarioQuantity::TipX || step.quantity == ScenarioQuantity::TipY
                                 || step.quantity == ScenarioQuantity::TipZ || step.quantity == ScenarioQuantity::TipNorm;
            if (!found || (!moved && tipOnly)) {
                error = QStringLiteral("expect %1: unknown quantity '%2' (usage: %3)").arg(quoteInput(what), quoteInput(t[2]), QLatin1String(usage));
                return false;
            }
            const auto lo = p.number(3, "MIN");
            if (!lo)
                return done(false);
            const double factor = 1.0 / displayFactor(step.quantity);
            step.value = *lo * factor;
            if (t.size() == 5) {
                const auto hi = p.number(4, "MAX");
                if (!hi)
                    return done(false);
                if (*hi < *lo) {
                    error = QStringLiteral("MAX %1 is below MIN %2").arg(quoteInput(t[4]), quoteInput(t[3]));
                    return false;
                }
                step.upper = *hi * factor;
            }
            return true;
        }
        if (what == QLatin1String("wrist_homed")) {
            step.op = ScenarioOp::ExpectWristHomed;
            return done(p.count(1, 1, "expect wrist_homed"));
        }
        if (what == QLatin1String("within_limits")) {
            step.op = ScenarioOp::ExpectWithinLimits;
            return done(p.count(1, 1, "expect within_limits"));
        }
        if (what == QLatin1String("fault") || what == QLatin1String("near_limit")) {
            step.op = what == QLatin1String("fault") ? ScenarioOp::ExpectFault : ScenarioOp::ExpectNearLimit;
            if (what == QLatin1String("fault") && rest.isEmpty()) {
                error = QStringLiteral("expect fault needs part of the reason, e.g. 'expect fault emergency'");
                return false;
            }
            step.word = rest;
            return true;
        }
        if (what == QLatin1String("refused")) {
            step.op = ScenarioOp::ExpectRefused;
            step.word = rest;
            return true;
        }
        if (what == QLatin1String("plc_bit")) {
            step.op = ScenarioOp::ExpectPlcBit;
            if (!p.count(2, 3, "expect plc_bit NAME [on|off]"))
                return done(false);
            bool found = false;
            for (const PlcBitName &b : kPlcBits)
                if (t[2] == QLatin1String(b.name)) {
                    step.bit = b.bit;
                    found = true;
                }
            if (!found) {
                QStringList names;
                for (const PlcBitName &b : kPlcBits)
                    names << QLatin1String(b.name);
                error = QStringLiteral("unknown PLC STATUS bit '%1' (bits: %2)").arg(quoteInput(t[2]), names.join(QStringLiteral(", ")));
                return false;
            }
            step.word = t[2];
            if (t.size() == 4) {
                const auto on = p.onOff(3);
                if (!on)
                    return done(false);
                step.on = *on;
            }
            return true;
        }
        error = QStringLiteral("unknown expectation '%1' (expected state, tip, moved, stayed, within_limits, wrist_homed, fault, refused, near_limit, plc_bit)").arg(quoteInput(what));
        return false;
    }
    error = QStringLiteral("unknown command '%1'").arg(quoteInput(cmd));
    return false;
}

/// Parses an `input T_MS x y z rx ry rz [BUTTONS_HEX]` line.
bool parseSample(const QStringList &t, drivers::ScriptStep &sample, QString &error)
{
    if (t.size() != 8 && t.size() != 9) {
        error = QStringLiteral("input takes 7 or 8 arguments (usage: input T_MS X Y Z RX RY RZ [BUTTONS_HEX]), got %1").arg(t.size() - 1);
        return false;
    }
    LineParser p(t);
    const auto ms = p.milliseconds(1, "time");
    if (!ms) {
        error = p.error;
        return false;
    }
    sample.at = std::chrono::milliseconds(*ms);
    static const char *const names[6] = {"x", "y", "z", "rx", "ry", "rz"};
    for (int i = 0; i < 6; ++i) {
        const auto v = p.number(2 + i, names[i]);
        if (!v) {
            error = p.error;
            return false;
        }
        if (*v < -1.0 || *v > 1.0) {
            error = QStringLiteral("%1 = %2 is outside -1..1").arg(QLatin1String(names[i]), quoteInput(t[2 + i]));
            return false;
        }
        sample.axes[static_cast<std::size_t>(i)] = *v;
    }
    sample.buttons = 0;
    if (t.size() == 9) {
        QString hex = t[8];
        if (hex.startsWith(QLatin1String("0x")) || hex.startsWith(QLatin1String("0X")))
            hex = hex.mid(2);
        bool ok = false;
        const qulonglong b = hex.toULongLong(&ok, 16);
        if (!ok || hex.isEmpty() || hex.size() > 8) {
            error = QStringLiteral("buttons '%1' is not a hexadecimal mask of at most 8 digits").arg(quoteInput(t[8]));
            return false;
        }
        sample.buttons = static_cast<std::uint32_t>(b);
    }
    return true;
}

} // namespace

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
    Scenario scenario;
    scenario.source = source;
    const QStringList lines = text.split(QLatin1Char('\n'));
    bool seenMark = false;
    for (int n = 0; n < lines.size(); ++n) {
        const int lineNo = n + 1;
        QString line = lines[n];
        if (const qsizetype hash = line.indexOf(QLatin1Char('#')); hash >= 0)
            line.truncate(hash);
        line = line.trimmed();
        if (line.isEmpty())
            continue;
        static const QRegularExpression space(QStringLiteral("\\s+"));
        const QStringList tokens = line.split(space, Qt::SkipEmptyParts);
        auto fail = [&](const QString &message) { return ScenarioError{source, lineNo, message}; };

        if (tokens[0] == QLatin1String("input")) {
            drivers::ScriptStep sample;
            QString error;
            if (!parseSample(tokens, sample, error))
                return fail(error);
            sample.line = lineNo;
            const bool continues = !scenario.steps.empty() && scenario.steps.back().op == ScenarioOp::Input;
            if (continues) {
                ScenarioStep &block = scenario.steps.back();
                if (sample.at < block.samples.back().at)
                    return fail(QStringLiteral("input time %1 ms is before the previous sample's %2 ms (times are relative to the block's first line and must not decrease)")
                                    .arg(sample.at.count())
                                    .arg(block.samples.back().at.count()));
                block.samples.push_back(sample);
            } else {
                ScenarioStep block;
                block.op = ScenarioOp::Input;
                block.line = lineNo;
                block.text = line;
                block.samples.push_back(sample);
                scenario.steps.push_back(std::move(block));
            }
            continue;
        }

        ScenarioStep step;
        step.line = lineNo;
        step.text = line;
        QString error;
        if (!parseCommand(tokens, step, error))
            return fail(error);
        if (step.op == ScenarioOp::ExpectRefused && (scenario.steps.empty() || !isAction(scenario.steps.back().op)))
            return fail(QStringLiteral("expect refused must follow an action (enable, disable, home, move_to, engage, disengage, reset, estop)"));
        if (step.op == ScenarioOp::ExpectMoved && !seenMark)
            return fail(QStringLiteral("expect moved needs an earlier 'mark' (the displacement is measured from it)"));
        if (step.op == ScenarioOp::Mark)
            seenMark = true;
        scenario.steps.push_back(std::move(step));
    }
    if (scenario.steps.empty())
        return ScenarioError{source, 0, QStringLiteral("the scenario has no steps")};
    return scenario;
}

std::variant<Scenario, ScenarioError> loadScenario(const QString &path)
{
    auto refuse = [&](const QString &why) { return ScenarioError{path, 0, QStringLiteral("cannot read the scenario: %1").arg(why)}; };
    auto systemError = [](int error) { return QString::fromLocal8Bit(std::strerror(error)); };
    auto kind = [](mode_t mode) {
        return S_ISDIR(mode)    ? QStringLiteral("it is a directory")
             : S_ISFIFO(mode)   ? QStringLiteral("it is a FIFO (named pipe)")
             : S_ISSOCK(mode)   ? QStringLiteral("it is a socket")
             : S_ISCHR(mode)    ? QStringLiteral("it is a character device")
             : S_ISBLK(mode)    ? QStringLiteral("it is a block device")
                                : QStringLiteral("it is a special file");
    };
    // Look before opening: opening a FIFO blocks until a writer comes, a device may never end
    // (/dev/zero) or act on being opened.
    const QByteArray name = QFile::encodeName(path);
    struct stat st {};
    if (::stat(name.constData(), &st) != 0)
        return refuse(systemError(errno));
    if (!S_ISREG(st.st_mode))
        return refuse(kind(st.st_mode) + QStringLiteral(", not a regular file"));
    if (st.st_size > kScenarioMaxBytes)
        return refuse(QStringLiteral("it is larger than 16 MiB (%1 bytes)").arg(static_cast<qint64>(st.st_size)));
    // Opened without blocking and checked again on the descriptor: the path may have been
    // replaced since the look.
    const int fd = ::open(name.constData(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0)
        return refuse(systemError(errno));
    QFile file;
    if (!file.open(fd, QIODevice::ReadOnly | QIODevice::Text, QFileDevice::AutoCloseHandle)) {
        ::close(fd);
        return refuse(file.errorString());
    }
    if (::fstat(fd, &st) != 0)
        return refuse(systemError(errno));
    if (!S_ISREG(st.st_mode))
        return refuse(kind(st.st_mode) + QStringLiteral(", not a regular file"));
    // Never more than the cap + 1 bytes, whatever the size said (a file still being written).
    QByteArray data;
    while (data.size() <= kScenarioMaxBytes) {
        const QByteArray chunk = file.read(std::min<qint64>(1 << 20, kScenarioMaxBytes + 1 - data.size()));
        if (chunk.isEmpty())
            break;
        data += chunk;
    }
    if (file.error() != QFileDevice::NoError)
        return refuse(file.errorString());
    if (data.size() > kScenarioMaxBytes)
        return refuse(QStringLiteral("it is larger than 16 MiB"));
    return parseScenario(QString::fromUtf8(data), path);
}

std::optional<ScenarioError> checkScenario(const Scenario &scenario, const core::Kinematics &kinematics)
{
    for (const ScenarioStep &step : scenario.steps) {
        if (step.op != ScenarioOp::MoveTo)
            continue;
        const core::IkResult ik = kinematics.inverse(step.point, core::LimitSet::Soft);
        if (ik.status != core::KinematicsStatus::Ok) {
            QString why = QString::fromUtf8(core::describe(ik.status));
            if (ik.joint >= 0)
                why += QStringLiteral(" (q%1)").arg(ik.joint + 1);
            return ScenarioError{scenario.source, step.line,
                                 QStringLiteral("move_to %1 cannot be reached within the soft limits: %2").arg(mmText(step.point), why)};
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
    std::optional<QString> action(const ScenarioStep &step, bool refusalExpected, std::optional<Decided> *decided);
    std::optional<QString> execute(std::size_t index);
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

std::optional<QString> Runner::action(const ScenarioStep &step, bool refusalExpected, std::optional<Decided> *decided)
{
    {
        std::lock_guard lock(m_decidedMutex);
        m_decided.clear();
    }
    const core::SystemState now = loop()->latest().state;
    core::Request request = core::Request::Enable;
    const QString origin = QStringLiteral("scenario");
    switch (step.op) {
    case ScenarioOp::Enable: request = core::Request::Enable; break;
    case ScenarioOp::Disable: request = core::Request::Disable; break;
    case ScenarioOp::Engage: request = core::Request::EngageTeleop; break;
    case ScenarioOp::Disengage: request = core::Request::DisengageTeleop; break;
    case ScenarioOp::Reset:
        request = now == core::SystemState::EStop ? core::Request::ResetEStop : core::Request::ResetFault;
        break;
    case ScenarioOp::EStop: request = core::Request::EStop; break;
    case ScenarioOp::Home: request = core::Request::Home; break;
    case ScenarioOp::MoveTo: request = core::Request::StartMove; break;
    default: break;
    }
    if (step.op == ScenarioOp::Home) {
        loop()->requestHome(step.mask, origin);
    } else if (step.op == ScenarioOp::EStop) {
        loop()->emergencyStop(origin);
    } else if (step.op == ScenarioOp::MoveTo) {
        const core::IkResult ik = loop()->kinematics().inverse(step.point, core::LimitSet::Soft);
        if (ik.status != core::KinematicsStatus::Ok)
            return QStringLiteral("expected move_to %1 to be reachable, got %2").arg(mmText(step.point), QString::fromUtf8(core::describe(ik.status)));
        drivers::MoveRequest move;
        move.target = ik.q;
        QString why;
        if (!loop()->requestMove(move, &why)) {
            *decided = Decided{request, false, why, 0};
            if (refusalExpected)
                return std::nullopt;
            return QStringLiteral("expected move_to to be accepted, got refused: %1").arg(why);
        }
    } else {
        loop()->request(request, origin);
    }
    std::optional<Decided> d;
    pumpUntil(
        [&] {
            std::lock_guard lock(m_decidedMutex);
            while (!m_decided.empty()) {
                const Decided x = m_decided.front();
                m_decided.pop_front();
                if (x.request == request) {
                    d = x;
                    return true;
                }
            }
            return false;
        },
        kDecisionTimeoutMs);
    if (!d)
        return QStringLiteral("expected a decision on %1 within %2 ms, got none").arg(QLatin1String(core::describe(request))).arg(kDecisionTimeoutMs);
    // Let the snapshot catch up with the decision's cycle, so the next step sees its new state.
    const std::uint64_t after = d->cycles + 2;
    pumpUntil([&] { return loop()->latest().cycles >= after; }, 1000);
    *decided = d;
    if (!d->accepted && !refusalExpected)
        return QStringLiteral("expected %1 to be accepted, got refused: %2").arg(QLatin1String(core::describe(request)), d->reason);
    m_note = d->accepted ? QString() : QStringLiteral("refused: ") + d->reason;
    return std::nullopt;
}

std::optional<QString> Runner::execute(std::size_t index)
{
    const ScenarioStep &step = m_scenario.steps[index];
    m_note.clear();
    if (isAction(step.op)) {
        const bool refusalExpected = index + 1 < m_scenario.steps.size()
                                     && m_scenario.steps[index + 1].op == ScenarioOp::ExpectRefused;
        return action(step, refusalExpected, &m_lastDecision);
    }
    drivers::KeyboardJogInput *keys = m_system.keyboard();
    switch (step.op) {
    case ScenarioOp::Scale:
        if (m_window) // the slider shows it (and passes it on, as when the surgeon moves it)
            m_window->controls()->setMotionScale(step.value);
        loop()->setMotionScale(step.value);
        pumpUntil([&] { return std::abs(loop()->latest().motionScale - step.value) < 1e-9; }, 1000);
        return std::nullopt;
    case ScenarioOp::Clutch:
        keys->setActionHeld(drivers::JogAction::Clutch, step.on);
        return std::nullopt;
    case ScenarioOp::Grip:
        keys->setActionHeld(drivers::JogAction::Grip, step.on);
        return std::nullopt;
    case ScenarioOp::Jog: {
        keys->setActionHeld(step.action, true);
        QElapsedTimer t;
        t.start();
        pumpUntil([] { return false; }, step.durationMs);
        keys->setActionHeld(step.action, false);
        m_note = QStringLiteral("held %1 ms").arg(t.elapsed());
        return windowClosed() ? std::optional<QString>(QStringLiteral("expected the window to stay open, got it closed")) : std::nullopt;
    }
    case ScenarioOp::Input: {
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
    case ScenarioOp::Wait:
        pumpUntil([] { return false; }, step.durationMs);
        return windowClosed() ? std::optional<QString>(QStringLiteral("expected the window to stay open, got it closed")) : std::nullopt;
    case ScenarioOp::WaitState: {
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
            step.durationMs);
        if (ok && seen == step.state) {
            m_note = QStringLiteral("after %1 ms").arg(t.elapsed());
            return std::nullopt;
        }
        const drivers::ControlSnapshot s = loop()->latest();
        QString got = QString::fromLatin1(core::describe(s.state));
        if (!s.faultText.isEmpty())
            got += QStringLiteral(" (%1)").arg(s.faultText);
        if (ok)
            return QStringLiteral("expected state %1, got %2 after %3 ms").arg(QLatin1String(core::describe(step.state)), got).arg(t.elapsed());
        return QStringLiteral("expected state %1 within %2 ms, got %3").arg(QLatin1String(core::describe(step.state))).arg(step.durationMs).arg(got);
    }
    case ScenarioOp::Mark:
        resetObservation();
        m_note = m_seen.markTipValid ? QStringLiteral("tip %1").arg(mmText(m_seen.markTip)) : QStringLiteral("tip not known");
        return std::nullopt;
    case ScenarioOp::Screenshot: {
        if (!m_window) {
            m_note = QStringLiteral("skipped (headless)");
            return std::nullopt;
        }
        if (!m_window->window()->grab().save(step.word))
            return QStringLiteral("expected the screenshot to be saved to %1, got a write error").arg(quoteInput(step.word));
        m_note = quoteInput(step.word);
        return std::nullopt;
    }
    case ScenarioOp::ExpectState: {
        const drivers::ControlSnapshot s = loop()->latest();
        if (s.state == step.state)
            return std::nullopt;
        QString got = QString::fromLatin1(core::describe(s.state));
        if (!s.faultText.isEmpty())
            got += QStringLiteral(" (%1)").arg(s.faultText);
        return QStringLiteral("expected state %1, got %2").arg(QLatin1String(core::describe(step.state)), got);
    }
    case ScenarioOp::ExpectTip: {
        const drivers::ControlSnapshot s = loop()->latest();
        if (!s.tipValid)
            return QStringLiteral("expected tip %1 ± %2 mm, got no valid tip").arg(mmText(step.point)).arg(step.value / kMm);
        const double d = (s.tip - step.point).norm();
        if (d > step.value)
            return QStringLiteral("expected tip %1 ± %2 mm, got %3 (%4 mm away)")
                .arg(mmText(step.point)).arg(step.value / kMm).arg(mmText(s.tip)).arg(d / kMm, 0, 'f', 3);
        m_note = QStringLiteral("%1 mm away").arg(d / kMm, 0, 'f', 3);
        return std::nullopt;
    }
    case ScenarioOp::ExpectMoved: {
        const drivers::ControlSnapshot s = loop()->latest();
        double v = 0.0;
        const Eigen::Vector3d d = s.tip - m_seen.markTip;
        switch (step.quantity) {
        case ScenarioQuantity::TipX: v = d.x(); break;
        case ScenarioQuantity::TipY: v = d.y(); break;
        case ScenarioQuantity::TipZ: v = d.z(); break;
        case ScenarioQuantity::TipNorm: v = d.norm(); break;
        case ScenarioQuantity::Insertion: v = s.insertion - m_seen.markInsertion; break;
        case ScenarioQuantity::Q1: v = s.measuredQ[0] - m_seen.markQ[0]; break;
        case ScenarioQuantity::Q2: v = s.measuredQ[1] - m_seen.markQ[1]; break;
        case ScenarioQuantity::Q3: v = s.measuredQ[2] - m_seen.markQ[2]; break;
        }
        const bool tipQuantity = step.quantity == ScenarioQuantity::TipX || step.quantity == ScenarioQuantity::TipY
                                 || step.quantity == ScenarioQuantity::TipZ || step.quantity == ScenarioQuantity::TipNorm;
        if (tipQuantity && (!s.tipValid || !m_seen.markTipValid))
            return QStringLiteral("expected the tip to have moved, got no valid tip %1").arg(m_seen.markTipValid ? QStringLiteral("now") : QStringLiteral("at the mark"));
        const double f = displayFactor(step.quantity);
        const QString range = step.upper ? QStringLiteral("%1..%2 %3").arg(step.value * f).arg(*step.upper * f).arg(QLatin1String(displayUnit(step.quantity)))
                                         : QStringLiteral("at least %1 %2").arg(step.value * f).arg(QLatin1String(displayUnit(step.quantity)));
        if (v < step.value || (step.upper && v > *step.upper))
            return QStringLiteral("expected %1 moved %2, got %3 %4").arg(QLatin1String(quantityName(step.quantity)), range).arg(v * f, 0, 'f', 3).arg(QLatin1String(displayUnit(step.quantity)));
        m_note = QStringLiteral("%1 %2 %3").arg(QLatin1String(quantityName(step.quantity))).arg(v * f, 0, 'f', 3).arg(QLatin1String(displayUnit(step.quantity)));
        return std::nullopt;
    }
    case ScenarioOp::ExpectStayed: {
        if (!m_seen.any)
            return QStringLiteral("expected %1 to stay within its range, got no measurement (drives never enabled)").arg(QLatin1String(quantityName(step.quantity)));
        const std::size_t i = step.quantity == ScenarioQuantity::Insertion ? 0 : step.quantity == ScenarioQuantity::Q1 ? 1 : step.quantity == ScenarioQuantity::Q2 ? 2 : 3;
        const double f = displayFactor(step.quantity);
        const char *unit = displayUnit(step.quantity);
        const QString seen = QStringLiteral("%1..%2 %3").arg(m_seen.min[i] * f, 0, 'f', 3).arg(m_seen.max[i] * f, 0, 'f', 3).arg(QLatin1String(unit));
        if (m_seen.min[i] < step.value || m_seen.max[i] > *step.upper)
            return QStringLiteral("expected %1 to stay within %2..%3 %4, got %5").arg(QLatin1String(quantityName(step.quantity))).arg(step.value * f).arg(*step.upper * f).arg(QLatin1String(unit), seen);
        m_note = QStringLiteral("seen %1").arg(seen);
        return std::nullopt;
    }
    case ScenarioOp::ExpectWristHomed: {
        const drivers::ControlSnapshot s = loop()->latest();
        if (s.pico.health == drivers::LinkHealth::Unused)
            return QStringLiteral("expected the wrist homed, but the tool profile has no wrist");
        if (!(s.picoFlags & drivers::pico::kFlagHomed))
            return QStringLiteral("expected the wrist homed, the instrument reports flags 0x%1").arg(s.picoFlags, 2, 16, QLatin1Char('0'));
        return std::nullopt;
    }
    case ScenarioOp::Record: {
        // The camera recording, as the Record button: recording.directory, telemetry per frame.
        drivers::Recorder *rec = m_system.recorder();
        if (step.on) {
            if (rec->isRecording())
                return QStringLiteral("expected to start a recording, got one already running");
            if (!rec->start())
                return QStringLiteral("expected the recording to start, got: %1").arg(rec->errorString());
            m_system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("scenario"),
                                     QStringLiteral("recording started in %1").arg(rec->directory()));
            m_note = QStringLiteral("recording in %1").arg(rec->directory());
        } else {
            if (!rec->isRecording())
                return QStringLiteral("expected a recording to stop, got none running");
            rec->stop();
            const drivers::Recorder::Stats st = rec->stats();
            m_system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("scenario"), QStringLiteral("recording stopped"));
            m_note = QStringLiteral("%1 frames, %2 dropped, %3 part(s)").arg(st.framesWritten).arg(st.framesDropped).arg(st.part);
        }
        if (m_window)
            m_window->controls()->setRecording(rec->isRecording(), false);
        return std::nullopt;
    }
    case ScenarioOp::Tool: {
        QString error;
        const core::ToolKind tool = step.word == QLatin1String("instrument") ? core::ToolKind::Instrument : core::ToolKind::Endoscope;
        if (!m_system.setTool(tool, &error))
            return QStringLiteral("tool %1 refused: %2").arg(quoteInput(step.word), error);
        m_note = QStringLiteral("tool profile %1").arg(quoteInput(step.word));
        return std::nullopt;
    }
    case ScenarioOp::Sim: {
        drivers::PicoSimulator *sim = m_system.picoSimulator();
        if (!sim)
            return QStringLiteral("sim: the simulated Pico runs only with --simulate");
        if (step.word == QLatin1String("restart"))
            sim->powerCycle();
        else if (step.word == QLatin1String("drop"))
            sim->dropConnection();
        else if (step.word == QLatin1String("stall"))
            sim->setTelemetryStalled(step.on);
        else if (step.word == QLatin1String("refuse_sets"))
            sim->setRefuseSets(step.on);
        else if (step.word == QLatin1String("overcurrent"))
            sim->injectOvercurrent(static_cast<drivers::pico::Axis>(step.mask));
        m_note = QStringLiteral("injected into the simulated Pico");
        return std::nullopt;
    }
    case ScenarioOp::ExpectWithinLimits:
        if (m_seen.limitExcessJoint >= 0) {
            const int j = m_seen.limitExcessJoint;
            return QStringLiteral("expected every joint within its soft limits, got q%1 %2 %3 beyond")
                .arg(j + 1).arg(m_seen.limitExcess * (j == 0 ? 1.0 / kDeg : 1.0 / kMm), 0, 'f', 3).arg(j == 0 ? "deg" : "mm");
        }
        return std::nullopt;
    case ScenarioOp::ExpectFault: {
        const drivers::ControlSnapshot s = loop()->latest();
        const QString text = s.faultText.isEmpty() ? QString::fromLatin1(core::describe(s.fault.reason)) : s.faultText;
        if (s.fault.reason == core::FaultReason::None || !text.contains(step.word, Qt::CaseInsensitive))
            return QStringLiteral("expected a fault containing '%1', got %2").arg(quoteInput(step.word), s.fault.reason == core::FaultReason::None ? QStringLiteral("no fault") : QStringLiteral("'%1'").arg(text));
        m_note = text;
        return std::nullopt;
    }
    case ScenarioOp::ExpectRefused: {
        if (!m_lastDecision)
            return QStringLiteral("expected a refusal, got no decision");
        if (m_lastDecision->accepted)
            return QStringLiteral("expected %1 to be refused, got accepted").arg(QLatin1String(core::describe(m_lastDecision->request)));
        if (!m_lastDecision->reason.contains(step.word, Qt::CaseInsensitive))
            return QStringLiteral("expected a refusal containing '%1', got '%2'").arg(quoteInput(step.word), m_lastDecision->reason);
        m_note = m_lastDecision->reason;
        return std::nullopt;
    }
    case ScenarioOp::ExpectNearLimit: {
        for (const QString &t : m_seen.nearLimitTexts)
            if (t.contains(step.word, Qt::CaseInsensitive)) {
                m_note = t;
                return std::nullopt;
            }
        return QStringLiteral("expected a near-limit message%1 since the mark, got %2")
            .arg(step.word.isEmpty() ? QString() : QStringLiteral(" containing '%1'").arg(quoteInput(step.word)),
                 m_seen.nearLimitTexts.isEmpty() ? QStringLiteral("none") : QStringLiteral("'%1'").arg(m_seen.nearLimitTexts.join(QStringLiteral("', '"))));
    }
    case ScenarioOp::ExpectPlcBit: {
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
            return QStringLiteral("expected PLC STATUS.%1 %2, got no PLC link").arg(quoteInput(step.word.toUpper()), step.on ? "on" : "off");
        if (set != step.on)
            return QStringLiteral("expected PLC STATUS.%1 %2, got %3 (STATUS 0x%4)")
                .arg(quoteInput(step.word.toUpper()), step.on ? "on" : "off", set ? "on" : "off")
                .arg(s.plcStatus, 4, 16, QLatin1Char('0'));
        return std::nullopt;
    }
    default:
        return std::nullopt;
    }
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

int Runner::run()
{
    // The decisions of the loop, also of a loop recreated by `tool` (a new configuration).
    QMetaObject::Connection c;
    auto follow = [this, &c] {
        QObject::disconnect(c);
        c = QObject::connect(
            loop(), &drivers::ControlLoop::requestDecided, loop(),
            [this](core::Request r, bool accepted, const QString &reason) {
                const std::uint64_t cycles = loop()->latest().cycles;
                std::lock_guard lock(m_decidedMutex);
                m_decided.push_back({r, accepted, reason, cycles});
            },
            Qt::DirectConnection);
    };
    follow();
    const QMetaObject::Connection recreated = QObject::connect(&m_system, &ConsoleSystem::loopRecreated, &m_system, follow);
    m_clock.start();
    if (m_system.eventLog())
        m_system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("scenario"),
                                 QStringLiteral("scenario %1 started (%2 steps)").arg(m_scenario.source).arg(m_scenario.steps.size()));
    resetObservation();
    int code = 0;
    for (std::size_t i = 0; i < m_scenario.steps.size(); ++i) {
        const ScenarioStep &step = m_scenario.steps[i];
        const double started = seconds();
        const std::optional<QString> failure = execute(i);
        if (failure) {
            m_out << QStringLiteral("[%1 s] line %2: %3 — FAILED").arg(started, 8, 'f', 3).arg(step.line, 3).arg(quoteInput(step.text)) << Qt::endl;
            m_err << QStringLiteral("%1:%2: %3").arg(m_scenario.source).arg(step.line).arg(*failure) << Qt::endl;
            if (m_system.eventLog())
                m_system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("scenario"),
                                         QStringLiteral("scenario failed at line %1: %2").arg(step.line).arg(*failure));
            code = 1;
            break;
        }
        m_out << QStringLiteral("[%1 s] line %2: %3 — ok%4")
                     .arg(started, 8, 'f', 3)
                     .arg(step.line, 3)
                     .arg(quoteInput(step.text), m_note.isEmpty() ? QString() : QStringLiteral(" (%1)").arg(m_note))
              << Qt::endl;
    }
    leaveSafe();
    QObject::disconnect(recreated);
    QObject::disconnect(c);
    if (code == 0) {
        m_out << QStringLiteral("scenario %1: every expectation held (%2 steps, %3 s)")
                     .arg(m_scenario.source).arg(m_scenario.steps.size()).arg(seconds(), 0, 'f', 1)
              << Qt::endl;
        if (m_system.eventLog())
            m_system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("scenario"), QStringLiteral("scenario passed"));
    }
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
