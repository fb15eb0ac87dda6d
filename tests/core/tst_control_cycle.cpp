// The control cycle at a fixed 500 Hz against a simulated PLC and Pico: every fault source stops
// the robot within one cycle, random sequences never let a motion command out of a state that
// forbids it and replay identically, E-stop from every source, teleoperation streaming, and the
// events the cycle reports. No sockets, threads or clocks: time is passed in.
#include "sc/core/control_cycle.h"

#include <QTest>

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

using namespace sc::core;

Q_DECLARE_METATYPE(SystemState)
Q_DECLARE_METATYPE(FaultReason)
Q_DECLARE_METATYPE(Request)
Q_DECLARE_METATYPE(LinkState)

namespace {

constexpr double kDt = 0.002; // 500 Hz
const double kNaN = std::numeric_limits<double>::quiet_NaN();

bool isMotion(RobotOpKind k)
{
    return k == RobotOpKind::StreamTarget || k == RobotOpKind::Move || k == RobotOpKind::Home
        || k == RobotOpKind::StartStreaming;
}

/// Levels and stream off: a link never refuses them.
bool isLevel(RobotOpKind k)
{
    return k == RobotOpKind::SetStop || k == RobotOpKind::SetEstop || k == RobotOpKind::Disable
        || k == RobotOpKind::StopStreaming;
}

bool anyMotion(const CycleOutputs &out)
{
    for (const RobotOp &op : out.robot)
        if (isMotion(op.kind))
            return true;
    return false;
}

/// Index of the first op of \a kind (for the levels: with \a level), or −1.
int indexOf(const CycleOutputs &out, RobotOpKind kind, bool level = false)
{
    const bool hasLevel = kind == RobotOpKind::SetStop || kind == RobotOpKind::SetEstop;
    for (std::size_t i = 0; i < out.robot.size(); ++i)
        if (out.robot[i].kind == kind && (!hasLevel || out.robot[i].level == level))
            return static_cast<int>(i);
    return -1;
}

int count(const CycleOutputs &out, RobotOpKind kind)
{
    int n = 0;
    for (const RobotOp &op : out.robot)
        n += op.kind == kind ? 1 : 0;
    return n;
}

const CycleEvent *findEvent(const CycleOutputs &out, CycleEventKind kind)
{
    for (const CycleEvent &e : out.events)
        if (e.kind == kind)
            return &e;
    return nullptr;
}

std::string opText(const RobotOp &op)
{
    std::string s = describe(op.kind);
    if (op.kind == RobotOpKind::SetStop || op.kind == RobotOpKind::SetEstop)
        s += op.level ? " on" : " off";
    if (op.kind == RobotOpKind::StreamTarget || op.kind == RobotOpKind::Move) {
        const Eigen::Vector3d &q = op.kind == RobotOpKind::Move ? op.move.target : op.target;
        s += " (" + std::to_string(q[0]) + ", " + std::to_string(q[1]) + ", " + std::to_string(q[2]) + ")";
    }
    return s;
}

/// The ops of a cycle in words, for failure messages.
std::string opsText(const CycleOutputs &out)
{
    std::string s;
    for (const RobotOp &op : out.robot)
        s += (s.empty() ? "" : ", ") + opText(op);
    return s.empty() ? "no ops" : s;
}

/// The PLC (STATUS, CMD_RESULT) and the Pico (STAT, ERR) reduced to what the cycle observes. The
/// ops of a cycle are applied at its end, in order, as the loop thread executes them; the next
/// cycle sees the result. Results go back as command outcomes the way the loop reports them: a
/// refusal for any command, and a result for every stream target and wrist SET.
struct Plant {
    Kinematics robot{referenceRobotParams()};
    RobotLinkStatus s;
    WristLinkStatus w;
    bool wristUsed = false;
    Eigen::Vector3d home{0.2, 0.25, 0.2}; ///< where homing leaves the axes: well inside the soft limits
    int enableCycles = 3, homeCycles = 10, moveCycles = 50;
    int enableIn = 0, homeIn = 0, moveIn = 0;
    std::uint8_t homeMask = 0;
    Eigen::Vector3d moveFrom = Eigen::Vector3d::Zero(), moveTarget = Eigen::Vector3d::Zero();
    bool stopLevel = false, estopLevel = false;
    bool estopHeld = false;        ///< a hardware E-stop wired to the PLC is held: RESET cannot clear it
    std::array<int, 10> refuse{};  ///< the next n ops of each RobotOpKind are refused
    int refuseWristSet = 0;        ///< the next n wrist SETs are refused
    std::vector<CommandOutcome> pending; ///< for the next cycle

    Plant()
    {
        s.link = LinkState::Up;
        s.valid = true;
        s.actual = s.setpoint = home;
    }
    void useWrist()
    {
        wristUsed = true;
        w.link = LinkState::Up;
        w.hasTelemetry = true;
    }

    RobotLinkStatus report() const
    {
        RobotLinkStatus r = s;
        r.valid = s.link == LinkState::Up && s.valid;
        return r;
    }

    void outcome(RobotOpKind k, bool ok, std::uint32_t id, const char *reason = "")
    {
        CommandOutcome o;
        o.robotOp = k;
        o.ok = ok;
        o.code = ok ? 0 : 3;
        o.requestId = id;
        o.reason.assign(reason);
        pending.push_back(o);
    }
    void wristOutcome(WristOpKind k, bool ok, const char *reason = "")
    {
        CommandOutcome o;
        o.wrist = true;
        o.wristOp = k;
        o.ok = ok;
        o.code = ok ? 0 : 2;
        o.reason.assign(reason);
        pending.push_back(o);
    }

    /// A STOP, a fault or an E-stop: the PLC aborts whatever it was doing.
    void abort()
    {
        s.streaming = false;
        if (s.busy || s.homing)
            s.inPosition = false;
        s.busy = s.homing = false;
        homeIn = moveIn = 0;
    }
    void latchFault(std::uint16_t code, std::uint8_t axes)
    {
        s.fault = true;
        s.faultCode = code;
        s.axisFault = axes;
        abort();
    }

    bool withinTravel(const Eigen::Vector3d &q) const { return robot.withinLimits(q, LimitSet::Travel); }

    void apply(const RobotOp &op)
    {
        const RobotOpKind k = op.kind;
        if (s.link != LinkState::Up) {
            if (!isLevel(k))
                outcome(k, false, op.requestId, "robot link is not up");
            return;
        }
        int &refusals = refuse[static_cast<std::size_t>(k)];
        if (!isLevel(k) && refusals > 0) {
            --refusals;
            outcome(k, false, op.requestId, "CMD_RESULT 3: refused by the PLC");
            return;
        }
        switch (k) {
        case RobotOpKind::SetStop:
            stopLevel = op.level;
            if (op.level)
                abort();
            break;
        case RobotOpKind::SetEstop:
            estopLevel = op.level;
            if (op.level) {
                s.estop = true;
                s.enabled = false;
                enableIn = 0;
                abort();
            }
            break;
        case RobotOpKind::Enable:
            if (s.estop || s.fault)
                outcome(k, false, op.requestId, "CMD_RESULT 4: the PLC is in fault");
            else if (!s.enabled && enableIn == 0)
                enableIn = enableCycles;
            break;
        case RobotOpKind::Disable:
            s.enabled = false;
            enableIn = 0;
            abort();
            break;
        case RobotOpKind::Home:
            if (!s.enabled || s.busy || s.fault || s.estop || stopLevel) {
                outcome(k, false, op.requestId, "CMD_RESULT 4: HOME not possible now");
            } else {
                s.homing = s.busy = true;
                homeIn = homeCycles;
                homeMask = op.mask & 0x7;
                s.axisHomed = static_cast<std::uint8_t>(s.axisHomed & ~homeMask);
                s.homed = false;
            }
            break;
        case RobotOpKind::StartStreaming:
            if (!s.enabled || !s.homed || s.busy || s.fault || s.estop || stopLevel)
                outcome(k, false, op.requestId, "CMD_RESULT 4: STREAM not possible now");
            else
                s.streaming = true;
            break;
        case RobotOpKind::StopStreaming: s.streaming = false; break;
        case RobotOpKind::StreamTarget:
            if (!op.target.allFinite() || !withinTravel(op.target)) {
                outcome(k, false, 0, "stream target invalid or outside the travel");
                break;
            }
            if (s.streaming)
                s.setpoint = s.actual = op.target; // the axes follow the stream exactly
            outcome(k, true, 0);
            break;
        case RobotOpKind::Move:
            if (!s.enabled || !s.homed || s.busy || s.fault || s.estop || stopLevel) {
                outcome(k, false, op.requestId, "CMD_RESULT 4: MOVE not possible now");
            } else if (!op.move.target.allFinite() || !withinTravel(op.move.target)) {
                outcome(k, false, op.requestId, "CMD_RESULT 2: MOVE target outside the travel");
            } else {
                s.busy = true;
                s.inPosition = false;
                moveIn = moveCycles;
                moveFrom = s.setpoint;
                moveTarget = op.move.target;
            }
            break;
        case RobotOpKind::Reset:
            if (!estopLevel) {
                s.fault = false;
                s.faultCode = 0;
                s.axisFault = 0;
                if (!estopHeld)
                    s.estop = false;
            }
            break;
        }
    }

    void apply(const WristOp &op)
    {
        if (!wristUsed)
            return;
        if (w.link != LinkState::Up) {
            if (op.kind != WristOpKind::Stop && op.kind != WristOpKind::Disable)
                wristOutcome(op.kind, false, "wrist link is not up");
            return;
        }
        switch (op.kind) {
        case WristOpKind::Enable:
            if (w.fault)
                wristOutcome(op.kind, false, "ERR 5: in fault");
            else
                w.enabled = true;
            break;
        case WristOpKind::Disable:
            w.enabled = false;
            w.fault = false;
            w.axisFaults = 0;
            break;
        case WristOpKind::Home: w.homed = true; break;
        case WristOpKind::Stop: break;
        case WristOpKind::Set:
            if (refuseWristSet > 0) {
                --refuseWristSet;
                wristOutcome(op.kind, false, "ERR 3: SET refused");
            } else {
                w.position = op.target;
                wristOutcome(op.kind, true);
            }
            break;
        }
    }

    void apply(const CycleOutputs &out)
    {
        for (const RobotOp &op : out.robot)
            apply(op);
        for (const WristOp &op : out.wrist)
            apply(op);
    }

    /// One cycle of the PLC's own time.
    void tick()
    {
        if (enableIn > 0 && --enableIn == 0 && !s.estop && !s.fault)
            s.enabled = true;
        if (homeIn > 0 && --homeIn == 0) {
            s.homing = s.busy = false;
            s.axisHomed = static_cast<std::uint8_t>(s.axisHomed | homeMask);
            s.homed = s.axisHomed == 0x7;
            for (int j = 0; j < 3; ++j)
                if (homeMask & (1u << j))
                    s.actual[j] = s.setpoint[j] = home[j];
        }
        if (moveIn > 0) {
            --moveIn;
            const double f = 1.0 - static_cast<double>(moveIn) / moveCycles;
            s.setpoint = s.actual = moveFrom + f * (moveTarget - moveFrom);
            if (moveIn == 0) {
                s.busy = false;
                s.inPosition = true;
            }
        }
    }
};

/// A cycle, its kinematics and the plant, stepped at a fixed dt.
struct Rig {
    explicit Rig(const CycleParams &p = CycleParams{})
        : kin(referenceRobotParams()), params(p), cycle(kin, params)
    {
        if (params.wristRequired)
            plant.useWrist();
        input.link = LinkState::Up;
        input.ageS = 0.001;
    }
    Rig(const Rig &) = delete;
    Rig &operator=(const Rig &) = delete;

    Kinematics kin;
    CycleParams params;
    ControlCycle cycle;
    Plant plant;
    OperatorInput input;
    double t = 0.0;
    double dt = kDt;
    std::function<void(CycleInputs &)> perturb; ///< applied to every cycle's inputs from now on
    std::vector<CommandOutcome> extra;          ///< fed once, with the next cycle
    std::vector<CommandOutcome> fed;            ///< what the last cycle was given
    CycleOutputs out;
    std::uint32_t nextId = 1;

    SystemState state() const { return cycle.snapshot().state; }
    const CycleSnapshot &snap() const { return cycle.snapshot(); }

    /// Steps \a cycles; true when the commanded target moved. With \a held (the target should
    /// stand), true at once when a stream target leaves the standing one. Every Notice of these
    /// cycles is appended to \a notices.
    bool moves(int cycles, bool held, QStringList *notices = nullptr);

    CycleRequest request(Request r, const char *origin = "surgeon")
    {
        CycleRequest q;
        q.request = r;
        q.origin.assign(origin);
        q.id = nextId++;
        return q;
    }
    CycleRequest move(const Eigen::Vector3d &target, const char *origin = "scenario")
    {
        CycleRequest q = request(Request::StartMove, origin);
        q.move.target = target;
        return q;
    }

    const CycleOutputs &step(const std::vector<CycleRequest> &requests = {})
    {
        fed = std::move(plant.pending);
        plant.pending.clear();
        fed.insert(fed.end(), extra.begin(), extra.end());
        extra.clear();
        t += kDt;
        CycleInputs in;
        in.t = t;
        in.dt = dt;
        in.robot = plant.report();
        in.wrist = plant.w;
        in.input = input;
        in.motionScale = 0.2;
        in.requests = requests;
        in.outcomes = fed;
        if (perturb)
            perturb(in);
        cycle.step(in, out);
        plant.apply(out);
        plant.tick();
        return out;
    }

    bool runUntil(SystemState target, int maxCycles)
    {
        for (int i = 0; i < maxCycles && state() != target; ++i)
            step();
        return state() == target;
    }

    /// Brings the cycle to \a target the way an operator would, with the plant answering.
    bool bringTo(SystemState target)
    {
        if (target == SystemState::Disconnected) {
            plant.s.link = LinkState::Down;
            step();
            return state() == SystemState::Disconnected;
        }
        step();
        if (state() != SystemState::Connected)
            return false;
        if (target == SystemState::Connected)
            return true;
        if (target == SystemState::EStop) {
            step({request(Request::EStop)});
            return state() == SystemState::EStop;
        }
        step({request(Request::Enable)});
        if (!runUntil(SystemState::Enabled, 20))
            return false;
        if (target == SystemState::Enabled)
            return true;
        step({request(Request::Home)});
        if (state() != SystemState::Homing)
            return false;
        if (target == SystemState::Homing) {
            step();
            step();
            return state() == SystemState::Homing && plant.s.homing;
        }
        if (!runUntil(SystemState::Ready, 50))
            return false;
        if (target == SystemState::Ready)
            return true;
        if (target == SystemState::Teleoperation) {
            step({request(Request::EngageTeleop)});
            for (int i = 0; i < 3; ++i)
                step();
            return state() == SystemState::Teleoperation && plant.s.streaming;
        }
        if (target == SystemState::Moving) {
            step({move(plant.home + Eigen::Vector3d(0.05, 0.01, 0.01))});
            step();
            step();
            return state() == SystemState::Moving && plant.s.busy;
        }
        if (target == SystemState::Fault) {
            plant.latchFault(2, 0x1);
            step();
            return state() == SystemState::Fault;
        }
        return false;
    }
};

bool Rig::moves(int cycles, bool held, QStringList *notices)
{
    const Eigen::Vector3d from = snap().targetQ;
    for (int i = 0; i < cycles; ++i) {
        const CycleOutputs &o = step();
        if (held)
            for (const RobotOp &op : o.robot)
                if (op.kind == RobotOpKind::StreamTarget && op.target != from)
                    return true;
        if (notices)
            for (const CycleEvent &e : o.events)
                if (e.kind == CycleEventKind::Notice)
                    *notices << QString::fromLatin1(e.text);
    }
    return (snap().targetQ - from).norm() > 1e-7;
}

CommandOutcome refusal(RobotOpKind k, const char *reason, std::uint32_t requestId = 0)
{
    CommandOutcome o;
    o.robotOp = k;
    o.ok = false;
    o.code = 4;
    o.requestId = requestId;
    o.reason.assign(reason);
    return o;
}

/// What a fault source does, from the next cycle on; the counted sources fault only once
/// \a Armed::refusals refused outcomes of that kind have arrived.
struct Armed {
    int refusals = 0; ///< 0: the fault is due in the very next cycle
    bool wrist = false;
    RobotOpKind kind = RobotOpKind::StreamTarget;
    QString detail;   ///< the link's words expected in snapshot().faultDetail ("" unchecked)
};

Armed arm(Rig &rig, const QString &source)
{
    Armed a;
    Plant &p = rig.plant;
    const CycleParams &cp = rig.params;
    auto feFault = [&rig, &cp](int j) {
        rig.perturb = [j, &cp](CycleInputs &in) {
            in.robot.actual[j] = in.robot.setpoint[j] + 3.0 * cp.maxFollowingError[static_cast<std::size_t>(j)];
        };
    };
    if (source == QLatin1String("PLC link lost")) p.s.link = LinkState::Lost;
    else if (source == QLatin1String("PLC link down")) p.s.link = LinkState::Down;
    else if (source == QLatin1String("PLC status invalid")) p.s.valid = false;
    else if (source == QLatin1String("PLC fault bit")) p.latchFault(3, 0x2);
    else if (source == QLatin1String("PLC E-stop bit")) { p.estopHeld = true; p.s.estop = true; p.abort(); }
    else if (source == QLatin1String("PLC fault code 5")) p.latchFault(5, 0);
    else if (source == QLatin1String("following error q1")) feFault(0);
    else if (source == QLatin1String("following error q2")) feFault(1);
    else if (source == QLatin1String("following error q3")) feFault(2);
    else if (source == QLatin1String("NaN actual")) rig.perturb = [](CycleInputs &in) { in.robot.actual[1] = kNaN; };
    else if (source == QLatin1String("NaN setpoint")) rig.perturb = [](CycleInputs &in) { in.robot.setpoint[2] = kNaN; };
    else if (source == QLatin1String("non-finite input")) {
        rig.input.axes[1] = kNaN;
        rig.input.nonFinite = true;
    } else if (source == QLatin1String("NaN dt")) rig.dt = kNaN;
    else if (source == QLatin1String("wrist link lost")) p.w.link = LinkState::Lost;
    else if (source == QLatin1String("wrist fault")) { p.w.fault = true; p.w.axisFaults = 0x2; }
    else if (source == QLatin1String("refused MOVE")) {
        a.detail = QStringLiteral("CMD_RESULT 2: MOVE target outside the travel");
        rig.extra.push_back(refusal(RobotOpKind::Move, "CMD_RESULT 2: MOVE target outside the travel",
                                    rig.snap().lastMoveRequestId));
    } else if (source == QLatin1String("refused HOME")) {
        a.detail = QStringLiteral("CMD_RESULT 4: axis 2 home sensor missing");
        rig.extra.push_back(refusal(RobotOpKind::Home, "CMD_RESULT 4: axis 2 home sensor missing"));
    } else if (source == QLatin1String("refused STREAM on")) {
        a.detail = QStringLiteral("CMD_RESULT 4: STREAM refused");
        rig.extra.push_back(refusal(RobotOpKind::StartStreaming, "CMD_RESULT 4: STREAM refused"));
    } else if (source == QLatin1String("5 refused stream targets")) {
        p.refuse[static_cast<std::size_t>(RobotOpKind::StreamTarget)] = 1000;
        a.refusals = 5;
        a.detail = QStringLiteral("CMD_RESULT 3: refused by the PLC");
    } else if (source == QLatin1String("5 refused stream targets in one cycle")) {
        for (int i = 0; i < 5; ++i)
            rig.extra.push_back(refusal(RobotOpKind::StreamTarget, "target register write failed"));
        a.refusals = 5; // all in the next cycle
        a.detail = QStringLiteral("target register write failed");
    } else if (source == QLatin1String("wrist: 5 refused SETs")) {
        p.refuseWristSet = 1000;
        a.refusals = 5;
        a.wrist = true;
        a.detail = QStringLiteral("ERR 3: SET refused");
    } else {
        qFatal("unknown fault source %s", qPrintable(source));
    }
    return a;
}

int refusedIn(const std::vector<CommandOutcome> &fed, const Armed &a)
{
    int n = 0;
    for (const CommandOutcome &o : fed)
        if (!o.ok && o.wrist == a.wrist
            && (a.wrist ? o.wristOp == WristOpKind::Set : o.robotOp == a.kind))
            ++n;
    return n;
}

/// Sets the operator's hand to "clutch held, deflected up": anything that may stream would.
void deflect(Rig &rig)
{
    rig.input.buttons |= 1u << static_cast<unsigned>(rig.params.clutchButton);
    rig.input.axes[1] = 0.8;
    rig.input.rawNeutral = false;
}

/// Steps \a n cycles asking for every kind of motion in turn; none may go out while the state
/// stays \a expected.
void noMotionFor(Rig &rig, int n, SystemState expected)
{
    const Request asks[] = {Request::EngageTeleop, Request::StartMove, Request::Home, Request::Enable};
    for (int i = 0; i < n; ++i) {
        const Request r = asks[i % 4];
        const CycleRequest q = r == Request::StartMove ? rig.move(rig.plant.home) : rig.request(r);
        rig.step({q});
        QCOMPARE(rig.state(), expected);
        QVERIFY2(!anyMotion(rig.out), opsText(rig.out).c_str());
    }
}

// --- random sequences ------------------------------------------------------------------------

struct Hasher {
    std::uint64_t h = 1469598103934665603ull;
    void bytes(const void *p, std::size_t n)
    {
        const auto *b = static_cast<const unsigned char *>(p);
        for (std::size_t i = 0; i < n; ++i) {
            h ^= b[i];
            h *= 1099511628211ull;
        }
    }
    template <typename T>
    void add(const T &v) { bytes(&v, sizeof v); }
    void add(const Eigen::Vector3d &v)
    {
        for (int i = 0; i < 3; ++i)
            add(v[i]);
    }
};

/// How many robot ops ControlCycle::issue() sends for a command (wrist ops aside).
int robotOpsOf(Command c)
{
    switch (c) {
    case Command::None: return 0;
    case Command::Home:
    case Command::StopStreaming:
    case Command::Move: return 1;
    case Command::Enable:
    case Command::Disable:
    case Command::StartStreaming:
    case Command::Reset:
    case Command::EStop:
    case Command::Hold: return 2;
    case Command::ReleaseEStopAndReset: return 3;
    }
    return -1;
}

struct RunStats {
    std::array<long, kSystemStateCount> cyclesIn{};
    long streamTargets = 0, moves = 0, homes = 0, requests = 0, refusedRequests = 0;
    std::uint32_t faultReasons = 0; ///< bit per FaultReason seen
    long knownMotion = 0, knownConfirm = 0;
    std::string firstKnownMotion, firstKnownConfirm;
    std::vector<std::string> violations; ///< unexpected ones, the first few
    long violationCount = 0;
    std::vector<std::uint64_t> trace;    ///< one hash per cycle: state, ops, events
};

void violation(RunStats &st, const std::string &what)
{
    if (++st.violationCount <= 5)
        st.violations.push_back(what);
}

const char *kOrigins[] = {"surgeon", "technician", "scenario", "validation", "3D-mouse"};

/// One random sequence of \a cycles cycles from \a seed, checked after every cycle.
void runRandomSequence(std::uint32_t seed, int cycles, RunStats &st)
{
    std::mt19937 rng(seed);
    auto uniform = [&rng](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
    auto pick = [&rng](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); };
    auto chance = [&uniform](double p) { return uniform(0.0, 1.0) < p; };

    CycleParams cp;
    cp.estopButton = 2;
    cp.wristRequired = chance(0.3);
    Rig rig(cp);
    Plant &plant = rig.plant;
    const RobotParams &rp = rig.kin.params();

    // Degradations of the images, each for a number of cycles.
    int invalidFor = 0, feFor = 0, feAxis = 0, nanFor = 0, nanWhich = 0, linkOutFor = 0, wristOutFor = 0;
    double feMag = 0.0;
    int estopHeldFor = 0, estopPressFor = 0, staleFor = 0, inputDownFor = 0;
    rig.perturb = [&](CycleInputs &in) {
        if (invalidFor > 0)
            in.robot.valid = false;
        if (feFor > 0)
            in.robot.actual[feAxis] = in.robot.setpoint[feAxis] + feMag * cp.maxFollowingError[static_cast<std::size_t>(feAxis)];
        if (nanFor > 0) {
            if (nanWhich < 3)
                in.robot.actual[nanWhich] = kNaN;
            else
                in.robot.setpoint[nanWhich - 3] = kNaN;
        }
    };

    auto randomRequest = [&]() {
        static constexpr Request all[] = {Request::Enable, Request::Disable, Request::Home, Request::EngageTeleop,
                                          Request::DisengageTeleop, Request::StartMove, Request::ResetFault,
                                          Request::EStop, Request::ResetEStop};
        Request r = all[pick(0, kRequestCount - 1)];
        if (chance(0.65)) { // what an operator would ask for next, so that every state is visited
            switch (rig.state()) {
            case SystemState::Connected: r = Request::Enable; break;
            case SystemState::Enabled: r = Request::Home; break;
            case SystemState::Ready: {
                const Request next[] = {Request::EngageTeleop, Request::EngageTeleop, Request::EngageTeleop,
                                        Request::StartMove, Request::StartMove, Request::Home};
                r = next[pick(0, 5)];
                if (r == Request::EngageTeleop) // engaging needs the clutch released: an operator lets go first
                    rig.input.buttons &= ~(1u << cp.clutchButton);
                break;
            }
            case SystemState::Teleoperation: r = chance(0.3) ? Request::DisengageTeleop : Request::EngageTeleop; break;
            case SystemState::Fault: r = Request::ResetFault; break;
            case SystemState::EStop: r = Request::ResetEStop; break;
            default: break;
            }
        }
        CycleRequest q = rig.request(r, kOrigins[pick(0, 4)]);
        q.homeMask = static_cast<std::uint8_t>(chance(0.7) ? 0x7 : pick(0, 7));
        Eigen::Vector3d target;
        for (int j = 0; j < 3; ++j) {
            const JointLimits &l = rp.joints[static_cast<std::size_t>(j)];
            const double span = j == 0 ? 0.3 : 0.05;
            target[j] = std::clamp(plant.home[j] + uniform(-span, span), l.softMin, l.softMax);
        }
        q.move.target = target;
        q.move.mask = static_cast<std::uint8_t>(chance(0.8) ? 0x7 : pick(1, 7));
        return q;
    };

    const std::uint32_t clutchBit = 1u << cp.clutchButton, gripBit = 1u << cp.gripButton, estopBit = 1u << cp.estopButton;
    for (int c = 0; c < cycles; ++c) {
        // The PLC and its link.
        if (linkOutFor > 0) {
            if (--linkOutFor == 0)
                plant.s.link = LinkState::Up;
        } else if (chance(0.0015)) {
            linkOutFor = pick(5, 100);
            const LinkState bad[] = {LinkState::Down, LinkState::Lost, LinkState::Connecting};
            plant.s.link = bad[pick(0, 2)];
        }
        if (invalidFor > 0)
            --invalidFor;
        else if (chance(0.001))
            invalidFor = pick(1, 10);
        if (chance(0.0008))
            plant.latchFault(static_cast<std::uint16_t>(pick(1, 9)), static_cast<std::uint8_t>(pick(0, 7)));
        if (estopHeldFor > 0) {
            if (--estopHeldFor == 0)
                plant.estopHeld = false;
        } else if (chance(0.0003)) {
            estopHeldFor = pick(10, 200);
            plant.estopHeld = true;
            plant.s.estop = true;
            plant.abort();
        }
        if (feFor > 0) {
            --feFor;
        } else if (chance(0.002)) {
            feFor = pick(1, 20);
            feAxis = pick(0, 2);
            feMag = (chance(0.5) ? 1.0 : -1.0) * uniform(1.2, 5.0);
        }
        if (nanFor > 0) {
            --nanFor;
        } else if (chance(0.0008)) {
            nanFor = pick(1, 3);
            nanWhich = pick(0, 5);
        }
        if (chance(0.003))
            plant.refuse[static_cast<std::size_t>(pick(0, 9))] += pick(1, 6);
        if (cp.wristRequired) {
            if (wristOutFor > 0) {
                if (--wristOutFor == 0)
                    plant.w.link = LinkState::Up;
            } else if (chance(0.0005)) {
                wristOutFor = pick(5, 50);
                plant.w.link = LinkState::Lost;
            }
            if (chance(0.0005))
                plant.w.fault = true;
            if (chance(0.001))
                plant.refuseWristSet += pick(1, 6);
        }
        rig.dt = kDt;
        if (chance(0.001))
            rig.dt = kNaN;
        else if (chance(0.002))
            rig.dt = 0.0;
        else if (chance(0.01))
            rig.dt = kDt * uniform(0.5, 3.0);

        // The operator's hand.
        OperatorInput &in = rig.input;
        if (chance(0.05)) {
            bool neutral = true;
            for (double &a : in.axes) {
                a = chance(0.5) ? 0.0 : uniform(-1.0, 1.0);
                neutral = neutral && a == 0.0;
            }
            in.rawNeutral = neutral;
        }
        for (double &a : in.axes)
            if (std::isnan(a))
                a = 0.0;
        in.nonFinite = false;
        if (chance(0.001)) {
            in.axes[static_cast<std::size_t>(pick(0, 5))] = kNaN;
            in.nonFinite = chance(0.8); // now and then only the mapper's own guard sees it
            in.rawNeutral = false;
        }
        if (chance(0.02))
            in.buttons ^= clutchBit;
        if (chance(0.02))
            in.buttons ^= gripBit;
        if (estopPressFor > 0) {
            if (--estopPressFor == 0)
                in.buttons &= ~estopBit;
        } else if (chance(0.0008)) {
            estopPressFor = pick(1, 100);
            in.buttons |= estopBit;
        }
        if (staleFor > 0) {
            --staleFor;
            in.ageS = 0.3;
        } else if (chance(0.004)) {
            staleFor = pick(5, 50);
        } else {
            in.ageS = chance(0.0005) ? kNaN : 0.001;
        }
        if (inputDownFor > 0)
            --inputDownFor;
        else if (chance(0.001))
            inputDownFor = pick(5, 50);
        in.link = inputDownFor > 0 ? LinkState::Down : LinkState::Up;

        std::vector<CycleRequest> requests;
        if (chance(0.08))
            requests.push_back(randomRequest());

        const SystemState before = rig.state();
        const CycleOutputs &out = rig.step(requests);
        const CycleSnapshot &snap = rig.snap();
        const SystemState after = snap.state;

        // Which decision issued each op, and in which state that decision left the supervisor.
        struct Issued {
            SystemState in = SystemState::Disconnected;
            bool byRequest = false;
            Command command = Command::None;
            int event = INT_MAX;
        };
        std::array<Issued, 24> issued{};
        SystemState cur = before;
        std::size_t next = 0;
        int lastUpdateTransition = -1;
        bool mapped = true;
        for (std::size_t i = 0; i < out.events.size(); ++i) {
            const CycleEvent &e = out.events[i];
            if (e.kind == CycleEventKind::Transition) {
                cur = e.to;
                if (e.origin.empty())
                    lastUpdateTransition = static_cast<int>(i);
            } else if (e.kind == CycleEventKind::CommandSent) {
                for (int k = 0; k < robotOpsOf(e.command); ++k) {
                    if (next >= out.robot.size()) {
                        mapped = false;
                        break;
                    }
                    issued[next++] = Issued{cur, !e.origin.empty(), e.command, static_cast<int>(i)};
                }
            } else if (e.kind == CycleEventKind::RequestDecided) {
                ++st.requests;
                st.refusedRequests += e.accepted ? 0 : 1;
            }
        }
        if (next + 1 < out.robot.size() || (next < out.robot.size() && out.robot[next].kind != RobotOpKind::StreamTarget))
            mapped = false;
        if (next < out.robot.size())
            issued[next] = Issued{after, false, Command::None, INT_MAX}; // the teleoperation target
        const std::string where = "seed " + std::to_string(seed) + " cycle " + std::to_string(c) + ": "
                                + describe(before) + " -> " + describe(after) + ", ops: " + opsText(out);
        if (!mapped || out.robot.overflow() || snap.eventOverflow)
            violation(st, where + " (ops do not match the commands sent, or outputs overflowed)");

        Hasher h;
        h.add(after);
        h.add(snap.fault.reason);
        h.add(snap.targetQ);
        for (std::size_t i = 0; i < out.robot.size(); ++i) {
            const RobotOp &op = out.robot[i];
            h.add(op.kind);
            h.add(op.level);
            h.add(op.mask);
            h.add(op.requestId);
            h.add(op.target);
            h.add(op.move.target);
            h.add(op.move.mask);
            if (op.kind == RobotOpKind::StreamTarget)
                ++st.streamTargets;
            if (op.kind == RobotOpKind::Move)
                ++st.moves;
            if (op.kind == RobotOpKind::Home)
                ++st.homes;

            const Issued &is = issued[i];
            // The signature of the two known defects: the op was right for the state its request
            // left, but update() moved on in the same cycle, on the image taken before the op.
            const bool supersededByUpdate = is.byRequest && lastUpdateTransition > is.event;
            if (!opAllowedIn(op, after)) {
                if (supersededByUpdate && opAllowedIn(op, is.in)) {
                    long &n = isMotion(op.kind) ? st.knownMotion : st.knownConfirm;
                    std::string &first = isMotion(op.kind) ? st.firstKnownMotion : st.firstKnownConfirm;
                    if (n++ == 0)
                        first = where;
                } else {
                    violation(st, where + ": " + opText(op) + " not allowed in " + describe(after));
                }
            }
            if (op.kind == RobotOpKind::StreamTarget
                && !(op.target.allFinite() && rig.kin.withinLimits(op.target, LimitSet::Soft))) {
                // The engage target is the PLC's setpoint as read this cycle: NaN when the image
                // is, which update() then faults on: the same defect.
                if (supersededByUpdate && is.command == Command::StartStreaming
                    && snap.fault.reason == FaultReason::NonFiniteValue) {
                    if (st.knownMotion++ == 0)
                        st.firstKnownMotion = where;
                } else {
                    violation(st, where + ": stream target not finite or outside the soft limits");
                }
            }
        }
        for (const WristOp &op : out.wrist) {
            h.add(op.kind);
            h.add(op.target.roll);
            h.add(op.target.pitch);
            h.add(op.target.yaw);
            h.add(op.target.grip);
        }
        for (const CycleEvent &e : out.events) {
            h.add(e.kind);
            h.add(e.from);
            h.add(e.to);
            h.add(e.accepted);
            h.add(e.request);
            h.add(e.command);
            h.add(e.fault);
            h.add(e.requestId);
        }
        st.trace.push_back(h.h);
        ++st.cyclesIn[static_cast<std::size_t>(after)];
        if (after == SystemState::Fault || after == SystemState::EStop)
            st.faultReasons |= 1u << static_cast<unsigned>(snap.fault.reason);
    }
}

} // namespace

class TestControlCycle : public QObject {
    Q_OBJECT
private slots:
    void bringUpReachesEveryState_data()
    {
        QTest::addColumn<SystemState>("target");
        for (SystemState s : {SystemState::Disconnected, SystemState::Connected, SystemState::Enabled,
                              SystemState::Homing, SystemState::Ready, SystemState::Teleoperation,
                              SystemState::Moving, SystemState::Fault, SystemState::EStop})
            QTest::addRow("%s", describe(s)) << s;
    }
    void bringUpReachesEveryState()
    {
        // The helpers every other test relies on: the plant answers the cycle's ops as the PLC would.
        QFETCH(SystemState, target);
        Rig rig;
        QVERIFY(rig.bringTo(target));
        QCOMPARE(rig.state(), target);
        const bool homed = target == SystemState::Ready || target == SystemState::Teleoperation
                        || target == SystemState::Moving || target == SystemState::Fault;
        QCOMPARE(rig.plant.s.homed, homed);
    }

    void teleopBlockRefusesOnlyEngage()
    {
        // safety.require_self_test = block: EngageTeleop is refused with the reason while the
        // block is set, every other request is decided as usual, and lifting it lets it through.
        Rig rig;
        QVERIFY(rig.bringTo(SystemState::Ready));
        static const char *const kReason = "a passed self-test is required before teleoperation";
        rig.perturb = [](CycleInputs &in) { in.teleopBlockedReason = kReason; };
        rig.step({rig.request(Request::EngageTeleop)});
        rig.step();
        QCOMPARE(rig.state(), SystemState::Ready);
        QCOMPARE(QString::fromLatin1(rig.snap().lastRefusal.c_str()), QString::fromLatin1(kReason));
        QVERIFY(!anyMotion(rig.out));
        rig.step({rig.move(rig.plant.s.actual + Eigen::Vector3d(0.01, 0.0, 0.0))});
        QVERIFY(rig.runUntil(SystemState::Moving, 5));
        QVERIFY(rig.runUntil(SystemState::Ready, 200));
        rig.perturb = nullptr;
        rig.step({rig.request(Request::EngageTeleop)});
        QVERIFY(rig.runUntil(SystemState::Teleoperation, 5));
    }

    void aLinkThatStaysDownIsReportedOnce_data()
    {
        QTest::addColumn<bool>("wrist");
        QTest::addColumn<bool>("startUp");
        QTest::newRow("PLC down from the start") << false << false;
        QTest::newRow("instrument down from the start") << true << false;
        QTest::newRow("PLC lost while connected") << false << true;
        QTest::newRow("instrument lost while connected") << true << true;
    }
    void aLinkThatStaysDownIsReportedOnce()
    {
        // A link that stays down is news once (the transition), not once per cycle: at 500 Hz the
        // event log would otherwise fill with thousands of lines a second and bury every fault.
        QFETCH(bool, wrist);
        QFETCH(bool, startUp);
        CycleParams p;
        p.wristRequired = wrist;
        Rig rig(p);
        if (startUp)
            QVERIFY(rig.bringTo(SystemState::Connected));
        if (wrist)
            rig.plant.w.link = LinkState::Down;
        else
            rig.plant.s.link = LinkState::Down;
        int events = 0;
        for (int i = 0; i < 2000; ++i)
            events += static_cast<int>(rig.step().events.size());
        QCOMPARE(rig.state(), SystemState::Disconnected);
        QCOMPARE(events, startUp ? 1 : 0);
    }

    void everyFaultSourceStopsInOneCycle_data()
    {
        QTest::addColumn<SystemState>("from");
        QTest::addColumn<QString>("source");
        QTest::addColumn<SystemState>("to");
        QTest::addColumn<FaultReason>("reason");
        QTest::addColumn<int>("axes"); // the expected FaultInfo::axes, −1: not checked
        QTest::addColumn<int>("code"); // the expected FaultInfo::plcFaultCode, −1: not checked
        struct Row {
            const char *source;
            SystemState to;
            FaultReason reason;
            int axes, code;
        };
        const Row common[] = {
            {"PLC link lost", SystemState::Fault, FaultReason::PlcLinkLost, -1, -1},
            {"PLC link down", SystemState::Fault, FaultReason::PlcLinkLost, -1, -1},
            {"PLC status invalid", SystemState::Fault, FaultReason::PlcLinkLost, -1, -1},
            {"PLC fault bit", SystemState::Fault, FaultReason::PlcFault, 0x2, 3},
            {"PLC E-stop bit", SystemState::EStop, FaultReason::EmergencyStop, -1, 5},
            {"PLC fault code 5", SystemState::EStop, FaultReason::EmergencyStop, -1, 5},
            {"following error q1", SystemState::Fault, FaultReason::FollowingError, 0x1, -1},
            {"following error q2", SystemState::Fault, FaultReason::FollowingError, 0x2, -1},
            {"following error q3", SystemState::Fault, FaultReason::FollowingError, 0x4, -1},
            {"NaN actual", SystemState::Fault, FaultReason::NonFiniteValue, -1, -1},
            {"NaN setpoint", SystemState::Fault, FaultReason::NonFiniteValue, -1, -1},
            {"non-finite input", SystemState::Fault, FaultReason::NonFiniteValue, -1, -1},
            {"NaN dt", SystemState::Fault, FaultReason::NonFiniteValue, -1, -1},
            {"wrist link lost", SystemState::Fault, FaultReason::PicoLinkLost, -1, -1},
            {"wrist fault", SystemState::Fault, FaultReason::PicoFault, -1, -1},
        };
        for (SystemState from : {SystemState::Teleoperation, SystemState::Moving, SystemState::Homing})
            for (const Row &r : common)
                QTest::addRow("%s, %s", describe(from), r.source)
                    << from << QString::fromLatin1(r.source) << r.to << r.reason << r.axes << r.code;
        const struct { SystemState from; Row r; } only[] = {
            {SystemState::Moving, {"refused MOVE", SystemState::Fault, FaultReason::CommandRefused, -1, -1}},
            {SystemState::Homing, {"refused HOME", SystemState::Fault, FaultReason::CommandRefused, -1, -1}},
            {SystemState::Teleoperation, {"refused STREAM on", SystemState::Fault, FaultReason::CommandRefused, -1, -1}},
            {SystemState::Teleoperation, {"5 refused stream targets", SystemState::Fault, FaultReason::CommandRefused, -1, -1}},
            {SystemState::Teleoperation, {"5 refused stream targets in one cycle", SystemState::Fault, FaultReason::CommandRefused, -1, -1}},
            {SystemState::Teleoperation, {"wrist: 5 refused SETs", SystemState::Fault, FaultReason::CommandRefused, -1, -1}},
        };
        for (const auto &o : only)
            QTest::addRow("%s, %s", describe(o.from), o.r.source)
                << o.from << QString::fromLatin1(o.r.source) << o.r.to << o.r.reason << o.r.axes << o.r.code;
    }
    void everyFaultSourceStopsInOneCycle()
    {
        QFETCH(SystemState, from);
        QFETCH(QString, source);
        QFETCH(SystemState, to);
        QFETCH(FaultReason, reason);
        QFETCH(int, axes);
        QFETCH(int, code);
        CycleParams cp;
        cp.wristRequired = source.startsWith(QLatin1String("wrist"));
        Rig rig(cp);
        QVERIFY(rig.bringTo(from));
        deflect(rig); // the surgeon keeps pushing: a stream target would go out if anything allowed it

        const Armed a = arm(rig, source);
        int refused = 0;
        for (int i = 0; i < 200; ++i) {
            rig.step();
            refused += refusedIn(rig.fed, a);
            if (refused >= a.refusals)
                break;
            // Below the count nothing stops.
            QCOMPARE(rig.state(), from);
        }
        QCOMPARE(refused, a.refusals);

        // The cycle in which the cause is seen: stopped, with the levels, and no motion.
        const CycleOutputs &out = rig.out;
        QCOMPARE(rig.state(), to);
        QCOMPARE(rig.snap().fault.reason, reason);
        if (axes >= 0)
            QCOMPARE(int(rig.snap().fault.axes), axes);
        if (code >= 0)
            QCOMPARE(int(rig.snap().fault.plcFaultCode), code);
        QVERIFY2(indexOf(out, RobotOpKind::StopStreaming) >= 0, opsText(out).c_str());
        if (to == SystemState::EStop)
            QVERIFY2(indexOf(out, RobotOpKind::SetEstop, true) >= 0, opsText(out).c_str());
        else
            QVERIFY2(indexOf(out, RobotOpKind::SetStop, true) >= 0, opsText(out).c_str());
        QVERIFY2(!anyMotion(out), opsText(out).c_str());
        QVERIFY(!rig.cycle.supervisor().motionAllowed());
        if (cp.wristRequired) {
            bool wristStopped = false;
            for (const WristOp &op : out.wrist)
                wristStopped = wristStopped || op.kind == WristOpKind::Stop;
            QVERIFY(wristStopped);
        }
        const CycleEvent *e = findEvent(out, CycleEventKind::Transition);
        QVERIFY(e);
        QCOMPARE(e->from, from);
        QCOMPARE(e->to, to);
        QCOMPARE(e->t, rig.t);
        if (to == SystemState::Fault)
            QCOMPARE(e->fault, reason);
        if (reason == FaultReason::CommandRefused) {
            QCOMPARE(QString::fromLatin1(rig.snap().faultDetail.c_str()), a.detail);
            QCOMPARE(QString::fromLatin1(e->detail.c_str()), a.detail);
            QVERIFY(findEvent(out, CycleEventKind::CommandFailed));
        }

        // With the cause still present, nothing moves for the next 50 cycles, whatever is asked.
        noMotionFor(rig, 50, to);
        if (reason == FaultReason::CommandRefused)
            QCOMPARE(QString::fromLatin1(rig.snap().faultDetail.c_str()), a.detail);
    }

    void belowTheLimitsNothingStops_data()
    {
        QTest::addColumn<QString>("case_");
        QTest::newRow("4 refused stream targets, one accepted, 4 refused") << "stream";
        QTest::newRow("wrist SETs refused without an instrument") << "wristSet";
        QTest::newRow("wrist link lost without an instrument") << "wristLink";
        QTest::newRow("following error just below the limit on every axis") << "ferror";
    }
    void belowTheLimitsNothingStops()
    {
        QFETCH(QString, case_);
        Rig rig;
        QVERIFY(rig.bringTo(SystemState::Teleoperation));
        deflect(rig);
        std::uint32_t most = 0;
        if (case_ == QLatin1String("stream")) {
            // Four refusals, then the accepted targets reset the count, then four again.
            rig.plant.refuse[static_cast<std::size_t>(RobotOpKind::StreamTarget)] = 4;
            for (int i = 0; i < 10; ++i) {
                rig.step();
                QCOMPARE(rig.state(), SystemState::Teleoperation);
                most = std::max(most, rig.snap().streamRefusals);
            }
            QCOMPARE(most, 4u);
            QCOMPARE(rig.snap().streamRefusals, 0u);
            rig.plant.refuse[static_cast<std::size_t>(RobotOpKind::StreamTarget)] = 4;
        } else if (case_ == QLatin1String("wristSet")) {
            for (int i = 0; i < 6; ++i) {
                CommandOutcome o;
                o.wrist = true;
                o.wristOp = WristOpKind::Set;
                o.ok = false;
                o.reason.assign("ERR 3");
                rig.extra.push_back(o);
            }
        } else if (case_ == QLatin1String("wristLink")) {
            rig.plant.w.link = LinkState::Lost;
            rig.plant.w.fault = true;
            rig.plant.w.hasTelemetry = true;
        } else {
            rig.perturb = [&rig](CycleInputs &in) {
                for (int j = 0; j < 3; ++j)
                    in.robot.actual[j] = in.robot.setpoint[j] + 0.9 * rig.params.maxFollowingError[static_cast<std::size_t>(j)];
            };
        }
        for (int i = 0; i < 30; ++i) {
            rig.step();
            QCOMPARE(rig.state(), SystemState::Teleoperation);
            QCOMPARE(count(rig.out, RobotOpKind::StreamTarget), 1);
            most = std::max(most, rig.snap().streamRefusals);
        }
        QVERIFY(most <= 4u);
    }

    void randomSequencesNeverMoveOutOfPlace()
    {
        // 200 sequences of 300 cycles: random requests, hand, E-stop button, link failures, PLC
        // faults, following errors, NaNs and refusals. After every cycle every op must be allowed
        // in the state the cycle ended in, and every stream target finite and inside the soft limits.
        RunStats st;
        for (std::uint32_t seed = 1; seed <= 200; ++seed)
            runRandomSequence(seed, 300, st);
        std::string first;
        for (const std::string &v : st.violations)
            first += "\n  " + v;
        QVERIFY2(st.violationCount == 0, (std::to_string(st.violationCount) + " violations:" + first).c_str());

        // The sequences went everywhere, so the property is not vacuous.
        for (int s = 0; s < kSystemStateCount; ++s)
            QVERIFY2(st.cyclesIn[static_cast<std::size_t>(s)] > 500, describe(static_cast<SystemState>(s)));
        QVERIFY(st.streamTargets > 3000);
        QVERIFY(st.moves > 50);
        QVERIFY(st.homes > 100);
        QVERIFY(st.refusedRequests > 500);
        int reasons = 0;
        for (std::uint32_t b = st.faultReasons; b; b &= b - 1)
            ++reasons;
        QVERIFY2(reasons >= 6, std::to_string(reasons).c_str());
        qInfo("%ld cycles in Teleoperation, %ld stream targets, %ld moves, %ld homes, %ld requests (%ld refused), "
              "%d fault reasons; known-defect cases: %ld motion, %ld confirmation",
              st.cyclesIn[static_cast<std::size_t>(SystemState::Teleoperation)], st.streamTargets, st.moves, st.homes,
              st.requests, st.refusedRequests, reasons, st.knownMotion, st.knownConfirm);
        std::string perState;
        for (int s = 0; s < kSystemStateCount; ++s)
            perState += std::string(s ? ", " : "") + describe(static_cast<SystemState>(s)) + " "
                      + std::to_string(st.cyclesIn[static_cast<std::size_t>(s)]);
        qInfo("cycles per state: %s", perState.c_str());
        if (st.knownMotion > 0)
            qInfo("first motion case: %s", st.firstKnownMotion.c_str());
        if (st.knownConfirm > 0)
            qInfo("first confirmation case: %s", st.firstKnownConfirm.c_str());

        // Motion sent into a fault seen in the same image, or a command taken as confirmed by an
        // image read before it was sent: both were defects of the first cycle (requests were
        // decided before the observation), fixed by observing first.
        QVERIFY2(st.knownMotion == 0, st.firstKnownMotion.c_str());
        QVERIFY2(st.knownConfirm == 0, st.firstKnownConfirm.c_str());
    }

    void randomSequencesAreDeterministic()
    {
        // The same seed gives the same states, ops and events, cycle by cycle.
        for (std::uint32_t seed = 1; seed <= 200; ++seed) {
            RunStats a, b;
            runRandomSequence(seed, 300, a);
            runRandomSequence(seed, 300, b);
            QCOMPARE(a.trace.size(), std::size_t(300));
            QVERIFY2(a.trace == b.trace, ("seed " + std::to_string(seed)).c_str());
        }
        RunStats a, b;
        runRandomSequence(7, 300, a);
        runRandomSequence(8, 300, b);
        QVERIFY(a.trace != b.trace); // the trace does depend on the inputs
    }

    void estopFromEveryState_data()
    {
        QTest::addColumn<SystemState>("from");
        QTest::addColumn<QString>("source");
        for (SystemState s : {SystemState::Disconnected, SystemState::Connected, SystemState::Enabled,
                              SystemState::Homing, SystemState::Ready, SystemState::Teleoperation,
                              SystemState::Moving, SystemState::Fault}) {
            QTest::addRow("%s, request", describe(s)) << s << "request";
            QTest::addRow("%s, 3D-mouse button", describe(s)) << s << "button";
            if (s != SystemState::Disconnected) // a PLC that is not connected reports nothing
                QTest::addRow("%s, PLC", describe(s)) << s << "PLC";
        }
    }
    void estopFromEveryState()
    {
        QFETCH(SystemState, from);
        QFETCH(QString, source);
        CycleParams cp;
        cp.estopButton = 2;
        Rig rig(cp);
        QVERIFY(rig.bringTo(from));
        deflect(rig);
        std::vector<CycleRequest> requests;
        if (source == QLatin1String("request"))
            requests.push_back(rig.request(Request::EStop, "technician"));
        else if (source == QLatin1String("button"))
            rig.input.buttons |= 1u << 2;
        else
            arm(rig, QStringLiteral("PLC E-stop bit"));
        const CycleOutputs &out = rig.step(requests);
        QCOMPARE(rig.state(), SystemState::EStop);
        QCOMPARE(rig.snap().fault.reason, FaultReason::EmergencyStop);
        // The E-stop level is the first thing the loop sends.
        QVERIFY2(indexOf(out, RobotOpKind::SetEstop, true) == 0, opsText(out).c_str());
        QVERIFY2(indexOf(out, RobotOpKind::StopStreaming) > 0, opsText(out).c_str());
        QVERIFY2(!anyMotion(out), opsText(out).c_str());
        const CycleEvent *e = findEvent(out, CycleEventKind::Transition);
        QVERIFY(e);
        QCOMPARE(e->from, from);
        QCOMPARE(e->to, SystemState::EStop);
        if (source == QLatin1String("button")) {
            const CycleEvent *d = findEvent(out, CycleEventKind::RequestDecided);
            QVERIFY(d);
            QCOMPARE(d->request, Request::EStop);
            QVERIFY(d->accepted);
            QVERIFY(!d->origin.empty());
        }
        noMotionFor(rig, 20, SystemState::EStop);
    }

    void estopResetNeedsTheButtonReleased()
    {
        CycleParams cp;
        cp.estopButton = 2;
        Rig rig(cp);
        QVERIFY(rig.bringTo(SystemState::Teleoperation));
        rig.input.buttons |= 1u << 2;
        rig.step();
        QCOMPARE(rig.state(), SystemState::EStop);
        for (int i = 0; i < 10; ++i) // held: no second E-stop, still latched
            rig.step();
        QCOMPARE(rig.state(), SystemState::EStop);

        // Still held: the reset is refused, nothing is released.
        const CycleOutputs &refused = rig.step({rig.request(Request::ResetEStop, "technician")});
        QCOMPARE(rig.state(), SystemState::EStop);
        const CycleEvent *d = findEvent(refused, CycleEventKind::RequestDecided);
        QVERIFY(d);
        QCOMPARE(d->request, Request::ResetEStop);
        QVERIFY(!d->accepted);
        QVERIFY(std::string(d->text).size() > 5);
        QVERIFY(!rig.snap().lastRefusal.empty());
        QCOMPARE(indexOf(refused, RobotOpKind::SetEstop, false), -1);
        QCOMPARE(indexOf(refused, RobotOpKind::Reset), -1);

        // Released: accepted, and exactly E-stop off, STOP off, RESET go out, in that order.
        rig.input.buttons &= ~(1u << 2);
        rig.step();
        const CycleOutputs &accepted = rig.step({rig.request(Request::ResetEStop, "technician")});
        QVERIFY(rig.snap().lastRefusal.empty());
        QCOMPARE(accepted.robot.size(), std::size_t(3));
        QCOMPARE(accepted.robot[0].kind, RobotOpKind::SetEstop);
        QVERIFY(!accepted.robot[0].level);
        QCOMPARE(accepted.robot[1].kind, RobotOpKind::SetStop);
        QVERIFY(!accepted.robot[1].level);
        QCOMPARE(accepted.robot[2].kind, RobotOpKind::Reset);
        QCOMPARE(rig.state(), SystemState::EStop); // the PLC has not cleared it yet
        QVERIFY(rig.runUntil(SystemState::Connected, 5));
        QCOMPARE(rig.snap().fault.reason, FaultReason::None);
        QVERIFY(!rig.plant.s.estop);
    }

    void teleoperationStreamsWithTheClutch_data()
    {
        QTest::addColumn<bool>("clutch");
        QTest::addColumn<double>("ageS");
        QTest::addColumn<LinkState>("link");
        QTest::addColumn<bool>("moves");
        QTest::addColumn<bool>("stale");
        QTest::newRow("clutch held") << true << 0.001 << LinkState::Up << true << false;
        QTest::newRow("clutch released") << false << 0.001 << LinkState::Up << false << false;
        QTest::newRow("clutch held, input stale") << true << 0.2 << LinkState::Up << false << true;
        QTest::newRow("clutch held, input age NaN") << true << kNaN << LinkState::Up << false << true;
        QTest::newRow("clutch held, input age at the limit") << true << 0.1 << LinkState::Up << true << false;
        QTest::newRow("clutch held, input device down") << true << 0.001 << LinkState::Down << false << false;
    }
    void teleoperationStreamsWithTheClutch()
    {
        QFETCH(bool, clutch);
        QFETCH(double, ageS);
        QFETCH(LinkState, link);
        QFETCH(bool, moves);
        QFETCH(bool, stale);
        Rig rig;
        QVERIFY(rig.bringTo(SystemState::Teleoperation));
        const Eigen::Vector3d start = rig.snap().targetQ;
        QCOMPARE(start, rig.plant.home);
        rig.input.axes = {0.0, 0.8, 0.0, 0.0, 0.0, 0.0};
        rig.input.rawNeutral = false;
        rig.input.buttons = clutch ? 1u : 0u;
        rig.input.ageS = ageS;
        rig.input.link = link;
        Eigen::Vector3d previous = start;
        const int n = 100;
        for (int i = 0; i < n; ++i) {
            const CycleOutputs &out = rig.step();
            QCOMPARE(rig.state(), SystemState::Teleoperation);
            // One target every cycle, moving or held.
            QCOMPARE(count(out, RobotOpKind::StreamTarget), 1);
            const Eigen::Vector3d q = out.robot[static_cast<std::size_t>(indexOf(out, RobotOpKind::StreamTarget))].target;
            QVERIFY(q.allFinite());
            QVERIFY(rig.kin.withinLimits(q, LimitSet::Soft));
            if (moves)
                QVERIFY((q - previous).norm() > 1e-7);
            else
                QCOMPARE(q, previous);
            previous = q;
        }
        QCOMPARE(rig.snap().inputStale, stale);
        QCOMPARE(rig.snap().targetQ, previous);
        if (moves) {
            // Up in the image at 0.8 × 0.25 m/s × scale 0.2 = 40 mm/s, for 0.2 s.
            const TeleopMapper mapper(rig.kin, TeleopParams{});
            const Eigen::Vector3d up = mapper.cameraFrame(start).col(1);
            const Eigen::Vector3d d = rig.kin.forward(previous).tip - rig.kin.forward(start).tip;
            QVERIFY2(d.normalized().dot(up) > 0.99, std::to_string(d.normalized().dot(up)).c_str());
            QVERIFY2(std::abs(d.norm() - 0.040 * n * kDt) < 0.1 * 0.040 * n * kDt, std::to_string(d.norm()).c_str());
        }
    }

    // The DDS bridge's remote servo (docs/dds.md): with the operator's grant the stream target
    // moves towards the remote joint target at most at each joint's velocity limit and the tip
    // speed limit, never outside the soft limits, and holds (no target) once it is 100 ms old.
    void remoteServoStaysInsideTheLimits()
    {
        Rig rig;
        QVERIFY(rig.bringTo(SystemState::Teleoperation));
        const auto &joints = rig.kin.params().joints;
        RemoteServo remote;
        remote.granted = true;
        remote.hasTarget = true;
        remote.targetQ = rig.plant.home + Eigen::Vector3d(1.0, 1.0, 1.0); // far beyond every soft limit
        rig.perturb = [&](CycleInputs &in) { in.remote = remote; };
        Eigen::Vector3d previous = rig.snap().targetQ;
        bool reachedLimit = false;
        for (int i = 0; i < 20000; ++i) {
            const CycleOutputs &out = rig.step();
            QCOMPARE(rig.state(), SystemState::Teleoperation);
            QCOMPARE(count(out, RobotOpKind::StreamTarget), 1);
            const Eigen::Vector3d q = out.robot[static_cast<std::size_t>(indexOf(out, RobotOpKind::StreamTarget))].target;
            QVERIFY(q.allFinite());
            QVERIFY2(rig.kin.withinLimits(q, LimitSet::Soft), opText(out.robot[0]).c_str());
            for (int j = 0; j < 3; ++j)
                QVERIFY2(std::abs(q[j] - previous[j]) <= joints[static_cast<std::size_t>(j)].maxVelocity * kDt * (1 + 1e-9),
                         std::to_string(std::abs(q[j] - previous[j])).c_str());
            const double tipStep = (rig.kin.forward(q).tip - rig.kin.forward(previous).tip).norm();
            QVERIFY2(tipStep <= rig.params.teleop.maxTipSpeed * kDt * 1.01, std::to_string(tipStep).c_str());
            QVERIFY(rig.snap().remoteDriving);
            reachedLimit = reachedLimit || rig.snap().nearLimits != 0;
            previous = q;
        }
        QVERIFY2(reachedLimit, (opText(rig.out.robot[0]) + " soft max " + std::to_string(joints[0].softMax) + " "
                                + std::to_string(joints[1].softMax) + " " + std::to_string(joints[2].softMax)).c_str());
        // Stale: no target at all; the PLC keeps the last one.
        remote.ageS = 0.101;
        const CycleOutputs &stale = rig.step();
        QCOMPARE(count(stale, RobotOpKind::StreamTarget), 0);
        QCOMPARE(std::string(rig.snap().holdReason), std::string("remote servo stream stale: holding"));
        QCOMPARE(rig.snap().targetQ, previous);
        // A target that is not finite holds too.
        remote.ageS = 0.0;
        remote.targetQ[1] = kNaN;
        QCOMPARE(count(rig.step(), RobotOpKind::StreamTarget), 0);
        // Without a grant the remote target is ignored: the local mapping (no clutch: holds).
        remote.targetQ = rig.plant.home;
        remote.granted = false;
        rig.step();
        QCOMPARE(rig.state(), SystemState::Ready); // the grant ended: remote teleoperation with it
    }

    void remoteGrantEnds_data()
    {
        QTest::addColumn<QString>("how");
        QTest::addColumn<SystemState>("state");
        QTest::addColumn<QString>("revoked");
        QTest::newRow("clutch") << "clutch" << SystemState::Ready << "remote control revoked: the operator pressed the clutch";
        QTest::newRow("E-stop") << "estop" << SystemState::EStop << "remote control revoked: emergency stop";
        QTest::newRow("fault") << "fault" << SystemState::Fault << "remote control revoked: fault";
        QTest::newRow("withdrawn by the operator") << "withdrawn" << SystemState::Ready << "";
    }
    void remoteGrantEnds()
    {
        QFETCH(QString, how);
        QFETCH(SystemState, state);
        QFETCH(QString, revoked);
        Rig rig;
        QVERIFY(rig.bringTo(SystemState::Teleoperation));
        RemoteServo remote;
        remote.granted = true;
        remote.hasTarget = true;
        remote.targetQ = rig.plant.home + Eigen::Vector3d(0.05, 0.0, 0.0);
        rig.perturb = [&](CycleInputs &in) { in.remote = remote; };
        for (int i = 0; i < 10; ++i)
            rig.step();
        QVERIFY(rig.snap().remoteDriving);
        std::vector<CycleRequest> requests;
        if (how == QLatin1String("clutch"))
            rig.input.buttons = 1u;
        else if (how == QLatin1String("estop"))
            requests.push_back(rig.request(Request::EStop));
        else if (how == QLatin1String("fault"))
            rig.plant.s.fault = true, rig.plant.s.faultCode = 1;
        else
            remote.granted = false;
        const CycleOutputs &out = rig.step(requests);
        QCOMPARE(rig.state(), state);
        QCOMPARE(QString::fromLatin1(rig.snap().remoteRevoked), revoked);
        QVERIFY(!rig.snap().remoteGranted);
        QVERIFY(!rig.snap().remoteDriving);
        QCOMPARE(count(out, RobotOpKind::StreamTarget), 0);
        if (!revoked.isEmpty()) {
            bool logged = false;
            for (const CycleEvent &e : out.events)
                logged = logged || (e.kind == CycleEventKind::Notice && revoked == QLatin1String(e.text));
            QVERIFY(logged);
        }
        // Nothing moves in the next cycles, whatever the remote side sends.
        for (int i = 0; i < 20; ++i)
            QCOMPARE(count(rig.step(), RobotOpKind::StreamTarget), 0);
    }

    // HZ-038: while motion is blocked (PLC parameters being written) nothing may start to move:
    // Home, a planned move and EngageTeleop are refused with the block's reason; stopping,
    // disabling and the E-stop are not.
    void motionBlockRefusesEveryStart_data()
    {
        QTest::addColumn<SystemState>("from");
        QTest::addColumn<Request>("request");
        QTest::addColumn<bool>("refused");
        QTest::newRow("home") << SystemState::Ready << Request::Home << true;
        QTest::newRow("planned move") << SystemState::Ready << Request::StartMove << true;
        QTest::newRow("engage teleoperation") << SystemState::Ready << Request::EngageTeleop << true;
        QTest::newRow("drives off") << SystemState::Ready << Request::Disable << false;
        QTest::newRow("disengage") << SystemState::Teleoperation << Request::DisengageTeleop << false;
        QTest::newRow("E-stop") << SystemState::Ready << Request::EStop << false;
        QTest::newRow("enable") << SystemState::Connected << Request::Enable << false;
    }
    void motionBlockRefusesEveryStart()
    {
        QFETCH(SystemState, from);
        QFETCH(Request, request);
        QFETCH(bool, refused);
        static const char *const kReason = "PLC parameters are being written: try again in a moment";
        Rig rig;
        QVERIFY(rig.bringTo(from));
        bool blocked = true;
        rig.perturb = [&](CycleInputs &in) { in.motionBlockedReason = blocked ? kReason : nullptr; };
        CycleRequest r = rig.request(request);
        if (request == Request::StartMove)
            r = rig.move(rig.plant.s.actual + Eigen::Vector3d(0.01, 0.0, 0.0));
        const CycleOutputs &out = rig.step({r});
        const CycleEvent *d = findEvent(out, CycleEventKind::RequestDecided);
        QVERIFY(d);
        QCOMPARE(d->accepted, !refused);
        if (!refused)
            return;
        QCOMPARE(QString::fromLatin1(d->text), QString::fromLatin1(kReason));
        QCOMPARE(rig.state(), from);
        QVERIFY(!anyMotion(out));
        // Lifted: the same request is accepted.
        blocked = false;
        CycleRequest again = rig.request(request);
        if (request == Request::StartMove)
            again = rig.move(rig.plant.s.actual + Eigen::Vector3d(0.01, 0.0, 0.0));
        const CycleEvent *d2 = findEvent(rig.step({again}), CycleEventKind::RequestDecided);
        QVERIFY(d2);
        QVERIFY2(d2->accepted, d2->text);
    }

    // HZ-045: a grant nobody uses is revoked after dds.grant_idle_s: no servo target since the
    // grant, or the last one that old. A stream that keeps coming keeps it. Fixed dt, the limit
    // one cycle either side.
    void anIdleGrantIsRevoked_data()
    {
        QTest::addColumn<QString>("how");
        QTest::newRow("no target since the grant") << "never";
        QTest::newRow("the stream stopped") << "stopped";
        QTest::newRow("the stream keeps coming") << "streaming";
    }
    void anIdleGrantIsRevoked()
    {
        QFETCH(QString, how);
        CycleParams p;
        p.remoteGrantIdleS = 2.0;
        Rig rig(p);
        QVERIFY(rig.bringTo(SystemState::Ready));
        RemoteServo remote;
        remote.granted = true;
        remote.hasTarget = how != QLatin1String("never");
        remote.targetQ = rig.snap().targetQ;
        rig.perturb = [&](CycleInputs &in) { in.remote = remote; };
        const double grantedAt = rig.t + rig.dt; // the next cycle sees the grant
        auto revokedNow = [&] {
            const CycleOutputs &out = rig.step();
            for (const CycleEvent &e : out.events)
                if (e.kind == CycleEventKind::Notice && std::string(e.text).find("no remote servo target") != std::string::npos)
                    return true;
            return false;
        };
        const double stoppedAfter = 0.5; // the stopped stream's last target, after the grant
        double lastTargetAt = grantedAt;
        double revokedAt = -1.0;
        while (rig.t < grantedAt + 6.0 && revokedAt < 0.0) {
            const double now = rig.t + rig.dt;
            if (how == QLatin1String("streaming") || (how == QLatin1String("stopped") && now - grantedAt <= stoppedAfter))
                lastTargetAt = now;
            remote.ageS = now - lastTargetAt;
            if (revokedNow())
                revokedAt = rig.t;
            else
                QVERIFY(rig.snap().remoteGranted);
        }
        if (how == QLatin1String("streaming")) {
            QCOMPARE(revokedAt, -1.0);
            return;
        }
        const double idleFrom = how == QLatin1String("never") ? grantedAt : lastTargetAt;
        QVERIFY2(revokedAt > idleFrom + 2.0 && revokedAt <= idleFrom + 2.0 + rig.dt + 1e-9,
                 qPrintable(QStringLiteral("revoked %1 s after it went idle").arg(revokedAt - idleFrom)));
        QVERIFY(!rig.snap().remoteGranted);
        QCOMPARE(QString::fromLatin1(rig.snap().remoteRevoked), QStringLiteral("remote control revoked: no remote servo target within dds.grant_idle_s"));
        QCOMPARE(rig.state(), SystemState::Ready);
    }

    // HZ-002 at the cycle: the clutch bit of the input this cycle (from any source, on any link
    // state) refuses EngageTeleop with "release the clutch first"; nothing is streamed.
    void engageNeedsTheClutchReleased_data()
    {
        QTest::addColumn<std::uint32_t>("buttons");
        QTest::addColumn<LinkState>("link");
        QTest::addColumn<bool>("accepted");
        QTest::newRow("no button") << 0u << LinkState::Up << true;
        QTest::newRow("grip only") << 2u << LinkState::Up << true;
        QTest::newRow("clutch held") << 1u << LinkState::Up << false;
        QTest::newRow("clutch and grip held") << 3u << LinkState::Up << false;
        QTest::newRow("clutch bit on an input link that is down") << 1u << LinkState::Down << false;
    }
    void engageNeedsTheClutchReleased()
    {
        QFETCH(std::uint32_t, buttons);
        QFETCH(LinkState, link);
        QFETCH(bool, accepted);
        Rig rig;
        QVERIFY(rig.bringTo(SystemState::Ready));
        rig.input.buttons = buttons;
        rig.input.link = link;
        rig.input.axes = {0.0, 0.8, 0.0, 0.0, 0.0, 0.0};
        rig.input.rawNeutral = false;
        const CycleOutputs &out = rig.step({rig.request(Request::EngageTeleop, "surgeon")});
        const CycleEvent *d = findEvent(out, CycleEventKind::RequestDecided);
        QVERIFY(d);
        QCOMPARE(d->accepted, accepted);
        if (accepted) {
            QCOMPARE(rig.state(), SystemState::Teleoperation);
            QVERIFY(rig.snap().lastRefusal.empty());
            return;
        }
        QCOMPARE(QString::fromLatin1(d->text), QStringLiteral("release the clutch first"));
        QCOMPARE(QString::fromLatin1(rig.snap().lastRefusal.c_str()), QStringLiteral("release the clutch first"));
        QCOMPARE(rig.state(), SystemState::Ready);
        QVERIFY(!anyMotion(out));
        for (int i = 0; i < 10; ++i)
            QVERIFY(!anyMotion(rig.step()));
        // Released, then engaged: accepted, and the robot stays put until the clutch is pressed.
        rig.input.buttons = 0;
        rig.input.link = LinkState::Up;
        rig.step({rig.request(Request::EngageTeleop, "surgeon")});
        QCOMPARE(rig.state(), SystemState::Teleoperation);
        const Eigen::Vector3d engagedAt = rig.snap().targetQ;
        for (int i = 0; i < 10; ++i)
            rig.step();
        QCOMPARE(rig.snap().targetQ, engagedAt);
    }

    // HZ-028 at the cycle. A live source's age is the display's (the GUI thread's) heartbeat:
    // stale with the clutch held and a deflection, it holds like a stalled 3D mouse, says why,
    // and — unlike the 3D mouse, whose next sample resumes — motion comes back only after the
    // clutch has been released and pressed again (key releases may still be queued on the
    // display's thread). A clutch held with no deflection holds nothing and latches nothing.
    void staleLiveInputNeedsTheClutchAgain_data()
    {
        QTest::addColumn<bool>("live");
        QTest::addColumn<bool>("deflected");
        QTest::addColumn<QString>("staleReason");
        QTest::addColumn<bool>("resumesAtOnce");
        QTest::newRow("3D mouse stalled, deflected") << false << true << QStringLiteral("3D mouse input stale: holding") << true;
        QTest::newRow("display stalled, jog key held")
            << true << true << QStringLiteral("console display not responding: holding") << false;
        QTest::newRow("display stalled, clutch only") << true << false << QString() << true;
    }
    void staleLiveInputNeedsTheClutchAgain()
    {
        QFETCH(bool, live);
        QFETCH(bool, deflected);
        QFETCH(QString, staleReason);
        QFETCH(bool, resumesAtOnce);
        Rig rig;
        QVERIFY(rig.bringTo(SystemState::Teleoperation));
        const std::array<double, 6> jog{0.0, 0.5, 0.0, 0.0, 0.0, 0.0};
        rig.input.ageFromLiveSource = live;
        rig.input.buttons = 1u;
        rig.input.axes = deflected ? jog : std::array<double, 6>{};
        rig.input.rawNeutral = !deflected;
        int cyclesWithoutOneTarget = 0; // moving or held: one target a cycle
        auto run = [&](int cycles, int *notices = nullptr) -> bool {
            const Eigen::Vector3d from = rig.snap().targetQ;
            for (int i = 0; i < cycles; ++i) {
                const CycleOutputs &out = rig.step();
                cyclesWithoutOneTarget += count(out, RobotOpKind::StreamTarget) == 1 ? 0 : 1;
                for (const CycleEvent &e : out.events)
                    if (notices && e.kind == CycleEventKind::Notice)
                        ++*notices;
            }
            return (rig.snap().targetQ - from).norm() > 1e-7;
        };
        QCOMPARE(run(20), deflected);

        // The source's thread (or the device) stops: the age passes stale_input_ms (100 ms).
        rig.input.ageS = 0.101;
        int notices = 0;
        QVERIFY(!run(30, &notices));
        QCOMPARE(QString::fromLatin1(rig.snap().holdReason), staleReason);
        QCOMPARE(rig.snap().inputStale, deflected);
        QCOMPARE(rig.snap().reclutchNeeded, live && deflected);
        QCOMPARE(notices, live && deflected ? 1 : 0); // one line in the event log, not one per cycle
        QCOMPARE(rig.state(), SystemState::Teleoperation); // a hold, not a fault

        // Alive again, the clutch and the deflection still held.
        rig.input.ageS = 0.001;
        rig.input.axes = jog;
        rig.input.rawNeutral = false;
        QCOMPARE(run(20), resumesAtOnce);
        if (resumesAtOnce) {
            QCOMPARE(QString::fromLatin1(rig.snap().holdReason), QString());
            QCOMPARE(cyclesWithoutOneTarget, 0);
            return;
        }
        QCOMPARE(QString::fromLatin1(rig.snap().holdReason),
                 QStringLiteral("console display was not responding: release the clutch to resume"));
        QVERIFY(rig.snap().reclutchNeeded);
        rig.input.buttons = 0; // released: nothing moves, the latch is gone
        QVERIFY(!run(5));
        QVERIFY(!rig.snap().reclutchNeeded);
        QCOMPARE(QString::fromLatin1(rig.snap().holdReason), QString());
        rig.input.buttons = 1u; // pressed again: the hand is back in control
        QVERIFY(run(20));
        QCOMPARE(cyclesWithoutOneTarget, 0);
    }

    // HZ-020: the surgeon steers by the camera picture. While it is stale (no new frame for longer
    // than teleop.video_hold_ms, the age of the screen's STALE banner) or gone (NO SIGNAL),
    // teleoperation holds like the device holds: no stream target, the target stands, one line in
    // the event log when the hold starts and one when it ends, and motion resumes by itself with a
    // live picture. Without a camera to supervise (required = false) nothing holds.
    void staleVideoHoldsTeleoperation_data()
    {
        const double inf = std::numeric_limits<double>::infinity();
        QTest::addColumn<bool>("required");
        QTest::addColumn<double>("ageS");
        QTest::addColumn<QString>("holdReason"); // "": moves
        QTest::newRow("fresh picture moves") << true << 0.033 << QString();
        QTest::newRow("exactly at the limit moves") << true << 0.500 << QString();
        QTest::newRow("just beyond the limit holds") << true << 0.502 << QStringLiteral("video stale: holding");
        QTest::newRow("long frozen picture holds") << true << 30.0 << QStringLiteral("video stale: holding");
        QTest::newRow("no picture holds") << true << inf << QStringLiteral("no video: holding");
        QTest::newRow("age NaN holds") << true << kNaN << QStringLiteral("video stale: holding");
        QTest::newRow("negative age holds") << true << -0.010 << QStringLiteral("video stale: holding");
        QTest::newRow("not required, no picture moves") << false << inf << QString();
        QTest::newRow("not required, age NaN moves") << false << kNaN << QString();
    }
    void staleVideoHoldsTeleoperation()
    {
        QFETCH(bool, required);
        QFETCH(double, ageS);
        QFETCH(QString, holdReason);
        const bool holds = !holdReason.isEmpty();
        Rig rig;
        VideoStatus video{required, 0.020};
        rig.perturb = [&video](CycleInputs &in) { in.video = video; };
        QVERIFY(rig.bringTo(SystemState::Teleoperation));
        rig.input.axes = {0.0, 0.8, 0.0, 0.0, 0.0, 0.0};
        rig.input.rawNeutral = false;
        rig.input.buttons = 1u;
        QStringList notices;
        auto run = [&](int cycles, bool held) { return rig.moves(cycles, held, &notices); };
        auto videoNotices = [&] { return notices.filter(QStringLiteral("video")).size(); };
        QVERIFY(run(10, false));

        video.frameAgeS = ageS;
        QCOMPARE(run(50, holds), !holds);
        QCOMPARE(QString::fromLatin1(rig.snap().holdReason), holdReason);
        QCOMPARE(rig.state(), SystemState::Teleoperation); // a hold, not a fault
        QCOMPARE(videoNotices(), holds ? 1 : 0);           // one line when it starts, not one per cycle
        if (holds)
            QVERIFY(!anyMotion(rig.out));

        // The picture is live again, the clutch and the deflection still held: it moves by itself.
        video.frameAgeS = 0.020;
        QVERIFY(run(20, false));
        QCOMPARE(QString::fromLatin1(rig.snap().holdReason), QString());
        QCOMPARE(videoNotices(), holds ? 2 : 0);
    }

    // HZ-028: the console display shows the picture. A display thread that has not run for longer
    // than teleop.video_hold_ms shows a frozen frame, without its STALE banner, however live the
    // camera is: the 3D mouse (a device on its own thread, fresh) holds as the picture's holds do,
    // resumes by itself once the display runs again, and the event log says which hold it was.
    void frozenDisplayHoldsTeleoperation_data()
    {
        const double inf = std::numeric_limits<double>::infinity();
        QTest::addColumn<bool>("displayRequired");
        QTest::addColumn<double>("displayAgeS");
        QTest::addColumn<double>("frameAgeS");
        QTest::addColumn<QString>("holdReason"); // "": moves
        QTest::newRow("display running moves") << true << 0.020 << 0.033 << QString();
        QTest::newRow("display at the limit moves") << true << 0.500 << 0.033 << QString();
        QTest::newRow("display just beyond the limit holds") << true << 0.502 << 0.033 << QStringLiteral("console display frozen: holding");
        QTest::newRow("display hung for seconds holds") << true << 12.0 << 0.033 << QStringLiteral("console display frozen: holding");
        QTest::newRow("display never ran holds") << true << inf << 0.033 << QStringLiteral("console display frozen: holding");
        QTest::newRow("display age NaN holds") << true << kNaN << 0.033 << QStringLiteral("console display frozen: holding");
        QTest::newRow("display age negative holds") << true << -0.010 << 0.033 << QStringLiteral("console display frozen: holding");
        QTest::newRow("frozen display before a stale camera") << true << 2.0 << 2.0 << QStringLiteral("console display frozen: holding");
        QTest::newRow("running display, stale camera") << true << 0.020 << 2.0 << QStringLiteral("video stale: holding");
        QTest::newRow("no display (headless), age NaN moves") << false << kNaN << 0.033 << QString();
    }
    void frozenDisplayHoldsTeleoperation()
    {
        QFETCH(bool, displayRequired);
        QFETCH(double, displayAgeS);
        QFETCH(double, frameAgeS);
        QFETCH(QString, holdReason);
        const bool holds = !holdReason.isEmpty();
        Rig rig;
        VideoStatus video{true, 0.033, displayRequired, 0.020};
        rig.perturb = [&video](CycleInputs &in) { in.video = video; };
        QVERIFY(rig.bringTo(SystemState::Teleoperation));
        rig.input.axes = {0.0, 0.8, 0.0, 0.0, 0.0, 0.0};
        rig.input.rawNeutral = false;
        rig.input.buttons = 1u;
        QVERIFY(!rig.input.ageFromLiveSource); // the 3D mouse: fresh samples from its own thread
        QStringList notices;
        auto run = [&](int cycles, bool held) { return rig.moves(cycles, held, &notices); };
        QVERIFY(run(10, false));

        video.displayAgeS = displayAgeS;
        video.frameAgeS = frameAgeS;
        QCOMPARE(run(50, holds), !holds);
        QCOMPARE(QString::fromLatin1(rig.snap().holdReason), holdReason);
        QCOMPARE(rig.state(), SystemState::Teleoperation); // a hold, not a fault
        QCOMPARE(notices.size(), holds ? 1 : 0);          // one line when it starts, not one per cycle
        if (!holds)
            return;
        QVERIFY(!anyMotion(rig.out));
        const bool display = holdReason.startsWith(QStringLiteral("console display"));
        QVERIFY2(notices.last().startsWith(display ? QStringLiteral("console display frozen (") : QStringLiteral("video stale (")),
                 qPrintable(notices.last()));

        // Engaging again is refused for the same reason while it lasts (the clutch released: it
        // has a refusal of its own).
        rig.input.buttons = 0;
        rig.step({rig.request(Request::DisengageTeleop)});
        QVERIFY(rig.runUntil(SystemState::Ready, 5));
        rig.step({rig.request(Request::EngageTeleop)});
        rig.step();
        QCOMPARE(rig.state(), SystemState::Ready);
        QVERIFY2(QString::fromLatin1(rig.snap().lastRefusal.c_str())
                     .startsWith(display ? QStringLiteral("console display frozen: teleoperation needs a responding display")
                                         : QStringLiteral("video stale")),
                 qPrintable(QString::fromLatin1(rig.snap().lastRefusal.c_str())));

        // Running again: engaged, and the hand moves the robot by itself (no re-clutch for a device).
        video.displayAgeS = 0.020;
        video.frameAgeS = 0.033;
        rig.step({rig.request(Request::EngageTeleop)});
        QVERIFY(rig.runUntil(SystemState::Teleoperation, 5));
        rig.input.buttons = 1u;
        QVERIFY(run(20, false));
        QCOMPARE(QString::fromLatin1(rig.snap().holdReason), QString());
    }

    void aFrozenDisplayAfterAStaleCameraIsLoggedAsSuch()
    {
        // One hold that changes its reason: each reason has its line, and the end names the last.
        Rig rig;
        VideoStatus video{true, 0.033, true, 0.020};
        rig.perturb = [&video](CycleInputs &in) { in.video = video; };
        QVERIFY(rig.bringTo(SystemState::Teleoperation));
        QStringList notices;
        auto run = [&](int cycles) { rig.moves(cycles, false, &notices); };
        video.frameAgeS = 1.0;
        run(10);
        video.displayAgeS = 1.0;
        run(10);
        video.frameAgeS = 0.033;
        video.displayAgeS = 0.020;
        run(10);
        QCOMPARE(notices.size(), 3);
        QVERIFY2(notices[0].startsWith(QStringLiteral("video stale (")), qPrintable(notices[0]));
        QVERIFY2(notices[1].startsWith(QStringLiteral("console display frozen (")), qPrintable(notices[1]));
        QCOMPARE(notices[2], QStringLiteral("console display responding again: teleoperation resumes"));
    }

    void engageRefusedWithoutALivePicture_data()
    {
        QTest::addColumn<bool>("required");
        QTest::addColumn<double>("ageS");
        QTest::addColumn<QString>("refusal"); // "": engaged
        QTest::newRow("fresh picture") << true << 0.033 << QString();
        QTest::newRow("stale picture") << true << 0.7 << QStringLiteral("video stale: teleoperation needs a live camera picture");
        QTest::newRow("no picture") << true << std::numeric_limits<double>::infinity()
                                    << QStringLiteral("no video: teleoperation needs a live camera picture");
        QTest::newRow("NaN age") << true << kNaN << QStringLiteral("video stale: teleoperation needs a live camera picture");
        QTest::newRow("not required") << false << std::numeric_limits<double>::infinity() << QString();
    }
    void engageRefusedWithoutALivePicture()
    {
        QFETCH(bool, required);
        QFETCH(double, ageS);
        QFETCH(QString, refusal);
        Rig rig;
        VideoStatus video{required, ageS};
        rig.perturb = [&video](CycleInputs &in) { in.video = video; };
        // Where the supervisor refuses anyway, its reason is the one to act on, not the picture's.
        QVERIFY(rig.bringTo(SystemState::Connected));
        rig.step({rig.request(Request::EngageTeleop)});
        QCOMPARE(rig.state(), SystemState::Connected);
        QVERIFY(!QString::fromLatin1(rig.snap().lastRefusal.c_str()).contains(QStringLiteral("video")));

        QVERIFY(rig.bringTo(SystemState::Ready));
        QCOMPARE(QString::fromLatin1(rig.snap().holdReason), QString()); // nothing to hold outside teleoperation
        rig.step({rig.request(Request::EngageTeleop)});
        rig.step();
        if (refusal.isEmpty()) {
            QCOMPARE(rig.state(), SystemState::Teleoperation);
            return;
        }
        QCOMPARE(rig.state(), SystemState::Ready);
        QCOMPARE(QString::fromLatin1(rig.snap().lastRefusal.c_str()), refusal);
        QVERIFY(!anyMotion(rig.out));
        video.frameAgeS = 0.020; // live again: the same request is accepted
        rig.step({rig.request(Request::EngageTeleop)});
        QVERIFY(rig.runUntil(SystemState::Teleoperation, 5));
    }

    void eventsReportTransitionsAndRefusals()
    {
        Rig rig;
        // The first cycle with the links up: a transition with both ends.
        const CycleOutputs &first = rig.step();
        const CycleEvent *e = findEvent(first, CycleEventKind::Transition);
        QVERIFY(e);
        QCOMPARE(e->from, SystemState::Disconnected);
        QCOMPARE(e->to, SystemState::Connected);
        QCOMPARE(e->t, rig.t);
        QVERIFY(std::string(e->text).size() > 0);

        // A refused request: decided, not accepted, with its reason, kept in the snapshot.
        const CycleRequest engage = rig.request(Request::EngageTeleop, "surgeon");
        const CycleOutputs &refused = rig.step({engage});
        QCOMPARE(rig.state(), SystemState::Connected);
        const CycleEvent *d = findEvent(refused, CycleEventKind::RequestDecided);
        QVERIFY(d);
        QCOMPARE(d->request, Request::EngageTeleop);
        QVERIFY(!d->accepted);
        QCOMPARE(d->requestId, engage.id);
        QCOMPARE(QString::fromLatin1(d->origin.c_str()), QStringLiteral("surgeon"));
        QVERIFY(std::string(d->text).size() > 5);
        QCOMPARE(QString::fromLatin1(rig.snap().lastRefusal.c_str()), QString::fromLatin1(d->text));
        QVERIFY(!findEvent(refused, CycleEventKind::Transition));
        QVERIFY(!findEvent(refused, CycleEventKind::CommandSent));
        QCOMPARE(refused.robot.size(), std::size_t(0));

        // An accepted one clears the refusal and says what it sent.
        const CycleOutputs &enable = rig.step({rig.request(Request::Enable, "technician")});
        d = findEvent(enable, CycleEventKind::RequestDecided);
        QVERIFY(d);
        QVERIFY(d->accepted);
        QVERIFY(rig.snap().lastRefusal.empty());
        const CycleEvent *sent = findEvent(enable, CycleEventKind::CommandSent);
        QVERIFY(sent);
        QCOMPARE(sent->command, Command::Enable);
        QCOMPARE(QString::fromLatin1(sent->origin.c_str()), QStringLiteral("technician"));

        // The PLC's confirmation is a transition of the supervisor's own (no origin).
        QVERIFY(rig.runUntil(SystemState::Enabled, 10));
        e = findEvent(rig.out, CycleEventKind::Transition);
        QVERIFY(e);
        QCOMPARE(e->from, SystemState::Connected);
        QCOMPARE(e->to, SystemState::Enabled);
        QVERIFY(e->origin.empty());

        // A request's transition carries its origin; a fault's carries the reason.
        rig.step({rig.request(Request::Home)});
        QVERIFY(rig.runUntil(SystemState::Ready, 30));
        const CycleOutputs &engaged = rig.step({rig.request(Request::EngageTeleop, "surgeon")});
        e = findEvent(engaged, CycleEventKind::Transition);
        QVERIFY(e);
        QCOMPARE(e->from, SystemState::Ready);
        QCOMPARE(e->to, SystemState::Teleoperation);
        QCOMPARE(QString::fromLatin1(e->origin.c_str()), QStringLiteral("surgeon"));
        rig.step();
        rig.plant.latchFault(7, 0x4);
        const CycleOutputs &fault = rig.step();
        e = findEvent(fault, CycleEventKind::Transition);
        QVERIFY(e);
        QCOMPARE(e->from, SystemState::Teleoperation);
        QCOMPARE(e->to, SystemState::Fault);
        QCOMPARE(e->fault, FaultReason::PlcFault);
        QCOMPARE(rig.snap().eventOverflow, std::uint64_t(0));
    }

    // --- the defects, each in its smallest case ----------------------------------------------

    void motionRequestInTheCycleOfAFault_data()
    {
        QTest::addColumn<Request>("request");
        QTest::addColumn<QString>("source");
        QTest::addColumn<SystemState>("to");
        for (Request r : {Request::EngageTeleop, Request::StartMove, Request::Home}) {
            QTest::addRow("%s, PLC link lost", describe(r)) << r << "PLC link lost" << SystemState::Fault;
            QTest::addRow("%s, PLC fault bit", describe(r)) << r << "PLC fault bit" << SystemState::Fault;
            QTest::addRow("%s, following error q2", describe(r)) << r << "following error q2" << SystemState::Fault;
            QTest::addRow("%s, NaN setpoint", describe(r)) << r << "NaN setpoint" << SystemState::Fault;
            QTest::addRow("%s, PLC E-stop bit", describe(r)) << r << "PLC E-stop bit" << SystemState::EStop;
        }
    }
    void motionRequestInTheCycleOfAFault()
    {
        // Ready, and in the same cycle a motion request arrives and the PLC image shows a fault.
        QFETCH(Request, request);
        QFETCH(QString, source);
        QFETCH(SystemState, to);
        Rig rig;
        QVERIFY(rig.bringTo(SystemState::Ready));
        arm(rig, source);
        const CycleRequest q = request == Request::StartMove ? rig.move(rig.plant.home + Eigen::Vector3d(0.1, 0.0, 0.0))
                                                             : rig.request(request);
        const CycleOutputs &out = rig.step({q});
        QCOMPARE(rig.state(), to);
        QVERIFY(indexOf(out, RobotOpKind::StopStreaming) >= 0);
        // No motion command may leave in the cycle that stops the robot.
        QVERIFY2(!anyMotion(out), opsText(out).c_str());
        if (request == Request::EngageTeleop && source == QLatin1String("NaN setpoint")) {
            // Worse: the engage target is the NaN setpoint itself.
            bool finite = true;
            for (const RobotOp &op : out.robot)
                if (op.kind == RobotOpKind::StreamTarget)
                    finite = finite && op.target.allFinite();
            QVERIFY2(finite, opsText(out).c_str());
        }
        // From the next cycle on nothing moves.
        noMotionFor(rig, 10, to);
    }

    void commandConfirmedBeforeItIsSent_data()
    {
        QTest::addColumn<QString>("case_");
        QTest::newRow("fault reset, cause gone") << "reset";
        QTest::newRow("enable after a fault reset switched the drives off") << "enable";
        QTest::newRow("E-stop reset, the PLC never latched it") << "estop";
    }
    // HZ-019 at the cycle: the MOVE request's time limit is the PLC's profile for the console's
    // limits from where the generator stands (planned × 1.1 + 1 s); a MOVE that never ends faults
    // in the first cycle past it, with STOP and the wrist's STOP; a HOME that never ends faults at
    // the configured homing limit the same way.
    void motionTimeLimits_data()
    {
        QTest::addColumn<bool>("homing");
        QTest::newRow("planned move") << false;
        QTest::newRow("homing") << true;
    }

    void motionTimeLimits()
    {
        QFETCH(bool, homing);
        CycleParams p;
        p.wristRequired = true;
        p.supervisor.homingTimeoutS = 0.5;
        Rig rig(p);
        QVERIFY(rig.bringTo(homing ? SystemState::Enabled : SystemState::Ready));
        rig.plant.moveCycles = 1'000'000; // never ends
        rig.plant.homeCycles = 1'000'000;
        double limit = p.supervisor.homingTimeoutS;
        const double t0 = rig.t + kDt; // the request's cycle
        if (homing) {
            rig.perturb = [](CycleInputs &in) { in.robot.axisBusy = in.robot.homing ? 0x2 : 0; };
            rig.step({rig.request(Request::Home, "technician")});
            QCOMPARE(rig.state(), SystemState::Homing);
        } else {
            const Eigen::Vector3d target = rig.plant.home + Eigen::Vector3d(0.3, 0.05, 0.02);
            // The reference: the ICD's motion law (core::MultiAxisMove) for the joint limits.
            std::array<double, 3> from{}, to{};
            std::array<AxisLimits, 3> limits{};
            for (int j = 0; j < 3; ++j) {
                from[j] = rig.plant.s.setpoint[j];
                to[j] = target[j];
                const JointLimits &L = rig.kin.params().joints[static_cast<std::size_t>(j)];
                limits[static_cast<std::size_t>(j)] = {L.maxVelocity, L.maxAcceleration, L.maxJerk};
            }
            MultiAxisMove plan;
            QCOMPARE(MultiAxisMove::plan(from, to, limits, 0x7, ProfileKind::Trapezoidal, true, plan), PlanStatus::Ok);
            QVERIFY2(plan.duration > 1.0, qPrintable(QString::number(plan.duration)));
            limit = plan.duration * Supervisor::kMoveTimeFactor + Supervisor::kMoveTimeMarginS;
            rig.step({rig.move(target)});
            QCOMPARE(rig.state(), SystemState::Moving);
        }
        bool stopSent = false, wristStopSent = false;
        const int maxCycles = static_cast<int>(limit / kDt) + 10;
        for (int i = 0; i < maxCycles && rig.state() != SystemState::Fault; ++i) {
            const CycleOutputs &out = rig.step();
            for (const RobotOp &op : out.robot)
                stopSent = stopSent || (op.kind == RobotOpKind::SetStop && op.level);
            for (const WristOp &op : out.wrist)
                wristStopSent = wristStopSent || op.kind == WristOpKind::Stop;
        }
        QCOMPARE(rig.state(), SystemState::Fault);
        const double faultAfter = rig.t - t0;
        qInfo("limit %.4f s, Fault %.4f s after the request", limit, faultAfter);
        QCOMPARE(rig.snap().fault.reason, homing ? FaultReason::HomingTimeout : FaultReason::MoveTimeout);
        QVERIFY(qFuzzyCompare(rig.snap().fault.limitS, limit));
        QVERIFY2(faultAfter > limit - 1e-9 && faultAfter <= limit + kDt + 1e-9, qPrintable(QString::number(faultAfter)));
        if (homing)
            QCOMPARE(int(rig.snap().fault.axes), 0x2);
        QVERIFY(stopSent);
        QVERIFY(wristStopSent);
    }

    void commandConfirmedBeforeItIsSent()
    {
        QFETCH(QString, case_);
        Rig rig;
        std::vector<CycleRequest> requests;
        if (case_ == QLatin1String("estop")) {
            // E-stop asked while the PLC was not connected; it comes back without the E-stop.
            QVERIFY(rig.bringTo(SystemState::Disconnected));
            rig.step({rig.request(Request::EStop, "technician")});
            QCOMPARE(rig.state(), SystemState::EStop);
            rig.plant.s.link = LinkState::Up;
            rig.step();
            rig.step();
            QCOMPARE(rig.state(), SystemState::EStop);
            requests.push_back(rig.request(Request::ResetEStop, "technician"));
        } else {
            // A refused MOVE: a fault the PLC itself does not report.
            QVERIFY(rig.bringTo(SystemState::Moving));
            rig.extra.push_back(refusal(RobotOpKind::Move, "CMD_RESULT 2", rig.snap().lastMoveRequestId));
            rig.step();
            QCOMPARE(rig.state(), SystemState::Fault);
            rig.step();
            if (case_ == QLatin1String("enable")) {
                rig.step({rig.request(Request::ResetFault, "technician")});
                QVERIFY(rig.runUntil(SystemState::Connected, 5));
                rig.step();
                QCOMPARE(rig.state(), SystemState::Connected);
                // RESET does not power the drives off; the console's reset of its own fault does,
                // so that CONNECTED is true (HZ-041).
                for (int i = 0; i < 5 && rig.plant.s.enabled; ++i)
                    rig.step();
                QVERIFY(!rig.plant.s.enabled);
                requests.push_back(rig.request(Request::Enable, "technician"));
            } else {
                requests.push_back(rig.request(Request::ResetFault, "technician"));
            }
        }
        const SystemState before = rig.state();
        const CycleOutputs &out = rig.step(requests);
        std::string refusedOps;
        for (const RobotOp &op : out.robot)
            if (!opAllowedIn(op, rig.state()))
                refusedOps += opText(op) + "; ";
        qInfo("%s -> %s in the cycle of the request, ops: %s", describe(before), describe(rig.state()), opsText(out).c_str());
        // Every op of the cycle must be allowed in the state it ends in.
        QVERIFY2(refusedOps.empty(), ("not allowed in " + std::string(describe(rig.state())) + ": " + refusedOps).c_str());
        QVERIFY(!anyMotion(out));
    }
};

QTEST_APPLESS_MAIN(TestControlCycle)
#include "tst_control_cycle.moc"
