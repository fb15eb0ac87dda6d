#include "sc/core/control_cycle.h"

#include <algorithm>
#include <cstring>
#include <cmath>
#include <limits>

namespace sc::core {

const char *describe(LinkState s)
{
    switch (s) {
    case LinkState::Unused: return "not used";
    case LinkState::Down: return "down";
    case LinkState::Connecting: return "connecting";
    case LinkState::Up: return "up";
    case LinkState::Lost: return "lost";
    }
    return "?";
}

const char *describe(RobotOpKind k)
{
    switch (k) {
    case RobotOpKind::SetStop: return "STOP level";
    case RobotOpKind::SetEstop: return "ESTOP level";
    case RobotOpKind::Enable: return "ENABLE";
    case RobotOpKind::Disable: return "DISABLE";
    case RobotOpKind::Home: return "HOME";
    case RobotOpKind::StartStreaming: return "STREAM on";
    case RobotOpKind::StopStreaming: return "STREAM off";
    case RobotOpKind::StreamTarget: return "stream target";
    case RobotOpKind::Move: return "MOVE";
    case RobotOpKind::Reset: return "RESET";
    }
    return "?";
}

const char *describe(WristOpKind k)
{
    switch (k) {
    case WristOpKind::Enable: return "ENABLE";
    case WristOpKind::Disable: return "DISABLE";
    case WristOpKind::Home: return "HOME";
    case WristOpKind::Stop: return "STOP";
    case WristOpKind::Set: return "SET";
    }
    return "?";
}

bool opAllowedIn(const RobotOp &op, SystemState state)
{
    switch (op.kind) {
    case RobotOpKind::StartStreaming:
    case RobotOpKind::StreamTarget: return state == SystemState::Teleoperation;
    case RobotOpKind::Move: return state == SystemState::Moving;
    case RobotOpKind::Home: return state == SystemState::Homing;
    case RobotOpKind::Enable: return state == SystemState::Connected;
    case RobotOpKind::Reset: return state == SystemState::Fault || state == SystemState::EStop;
    case RobotOpKind::SetStop: return op.level || state == SystemState::Connected || state == SystemState::Fault
                                   || state == SystemState::EStop;
    case RobotOpKind::SetEstop: return op.level || state == SystemState::EStop;
    case RobotOpKind::Disable:
    case RobotOpKind::StopStreaming: return true;
    }
    return false;
}

namespace {

bool button(std::uint32_t buttons, int n)
{
    return n >= 0 && n < 32 && ((buttons >> n) & 1u) != 0;
}

/// The surgeon's picture: live enough to steer by (or not supervised), none at all, older than
/// the hold age, or on a display that has not run for longer than the hold age (it shows a frozen
/// frame whatever the camera does, so it decides first). An age that is not a number or negative
/// (a clock gone wrong) is stale too.
enum class Picture { Live, Stale, None, DisplayFrozen };

bool fresh(double ageS, double holdAgeS)
{
    return ageS >= 0.0 && ageS <= holdAgeS;
}

Picture pictureOf(const VideoStatus &v, double holdAgeS)
{
    if (v.displayRequired && !fresh(v.displayAgeS, holdAgeS))
        return Picture::DisplayFrozen;
    if (!v.required || fresh(v.frameAgeS, holdAgeS))
        return Picture::Live;
    return v.frameAgeS == std::numeric_limits<double>::infinity() ? Picture::None : Picture::Stale;
}

/// What the snapshot, the event log and a refused engage say of a picture ("" when live).
struct PictureWords {
    const char *hold, *notice, *refusal;
};

PictureWords wordsFor(Picture p)
{
    switch (p) {
    case Picture::Live: break;
    case Picture::None:
        return {"no video: holding", "no video (camera lost or no frame): teleoperation holds until the picture is back",
                "no video: teleoperation needs a live camera picture"};
    case Picture::Stale:
        return {"video stale: holding",
                "video stale (no new camera frame within teleop.video_hold_ms): teleoperation holds until the picture is live again",
                "video stale: teleoperation needs a live camera picture"};
    case Picture::DisplayFrozen:
        return {"console display frozen: holding",
                "console display frozen (the screen not redrawn within teleop.video_hold_ms): teleoperation holds until "
                "it responds again",
                "console display frozen: teleoperation needs a responding display"};
    }
    return {"", "", ""};
}

} // namespace

ControlCycle::ControlCycle(const Kinematics &kinematics, const CycleParams &params)
    : m_kin(kinematics), m_params(params), m_supervisor(params.supervisor), m_teleop(kinematics, params.teleop)
{
    m_snap.motionScale = params.teleop.motionScale;
}

void ControlCycle::event(CycleOutputs &out, const CycleEvent &e)
{
    if (!out.events.push(e))
        ++m_snap.eventOverflow;
}

SupervisorInputs ControlCycle::observe(const CycleInputs &in)
{
    const RobotLinkStatus &r = in.robot;
    SupervisorInputs s;
    s.plcLinkUp = r.link == LinkState::Up && r.valid;
    s.picoRequired = m_params.wristRequired;
    s.picoLinkUp = in.wrist.link == LinkState::Up;
    // With a wrist, "drives on" and "homed" mean the robot's and the instrument's (STAT flags):
    // a Pico that comes back unhomed keeps the console out of Ready until the wrist is homed.
    const bool wrist = m_params.wristRequired;
    s.drivesEnabled = r.enabled && (!wrist || in.wrist.enabled);
    s.anyDriveOn = (s.plcLinkUp && r.enabled) || (wrist && s.picoLinkUp && in.wrist.enabled);
    s.allHomed = r.homed && (!wrist || in.wrist.homed);
    s.homing = r.homing || (wrist && in.wrist.homing);
    s.busy = r.busy;
    s.inPosition = r.inPosition;
    s.streaming = r.streaming;
    s.plcEStop = r.estop || r.faultCode == 5;
    s.plcFault = r.fault && !s.plcEStop;
    s.plcFaultCode = r.faultCode;
    s.plcAxisFault = r.axisFault;
    s.picoFault = wrist && in.wrist.hasTelemetry && in.wrist.fault;
    s.picoAxisFaults = in.wrist.axisFaults;
    s.picoFlags = in.wrist.flagBits;
    s.picoTelemetryLost = wrist && in.wrist.link == LinkState::Up && in.wrist.hasTelemetry
                       && !(in.wrist.telemetryAgeS <= m_params.wristLostAgeS);
    if (r.valid && r.enabled) {
        for (int j = 0; j < 3; ++j)
            if (!(std::abs(r.setpoint[j] - r.actual[j]) <= m_params.maxFollowingError[static_cast<std::size_t>(j)]))
                s.followingErrorAxes |= static_cast<std::uint8_t>(1u << j);
        s.followingErrorExceeded = s.followingErrorAxes != 0;
    }
    s.nonFinite = !r.actual.allFinite() || !r.setpoint.allFinite() || in.input.nonFinite || !std::isfinite(in.dt);
    s.busyAxes = static_cast<std::uint8_t>((r.axisBusy & kHomeRobot) | (wrist && in.wrist.homing ? kHomeWrist : 0));
    s.estopSourceActive = button(in.input.buttons, m_params.estopButton);
    // Whatever the link says: a clutch bit still set on a device that dropped would come back held.
    s.clutchHeld = button(in.input.buttons, m_params.clutchButton);
    return s;
}

void ControlCycle::feedback(const CycleInputs &in, CycleOutputs &out, SupervisorInputs &sin)
{
    // What the links did with earlier commands. A refusal the state depends on (enable, home,
    // move, stream) makes a fault in a powered state; a run of refused stream or wrist targets
    // does too: a silent loop of refusals is never normal operation.
    for (const CommandOutcome &o : in.outcomes) {
        if (o.ok) {
            if (!o.wrist && o.robotOp == RobotOpKind::StreamTarget)
                m_snap.streamRefusals = 0;
            if (o.wrist && o.wristOp == WristOpKind::Set)
                m_snap.wristRefusals = 0;
            continue;
        }
        ++m_snap.commandFailures;
        CycleEvent e;
        e.kind = CycleEventKind::CommandFailed;
        e.t = in.t;
        e.text = o.wrist ? describe(o.wristOp) : describe(o.robotOp);
        e.wrist = o.wrist;
        e.requestId = o.requestId;
        e.detail = o.reason;
        bool fatal = false;
        if (o.wrist) {
            if (o.wristOp == WristOpKind::Set) {
                // Any refusal when it repeats. ERR STATE (not enabled, not homed, fault) holds the
                // wrist at once and faults one STAT period later in the Pico's own words, unless
                // the STAT that explains it (a fault with its axis) arrives first.
                fatal = ++m_snap.wristRefusals >= static_cast<std::uint32_t>(m_params.refusalLimit);
                if (o.stateRefusal && m_stateRefusalSince < 0.0) {
                    m_stateRefusalSince = in.t;
                    m_stateRefusal = o.reason;
                }
            }
            else
                fatal = o.wristOp == WristOpKind::Enable || o.wristOp == WristOpKind::Home;
        } else {
            switch (o.robotOp) {
            case RobotOpKind::StreamTarget:
                fatal = ++m_snap.streamRefusals >= static_cast<std::uint32_t>(m_params.refusalLimit);
                break;
            case RobotOpKind::Enable:
            case RobotOpKind::Home:
            case RobotOpKind::Move:
            case RobotOpKind::StartStreaming: fatal = true; break;
            default: break;
            }
        }
        // Only in a wristed profile do wrist refusals matter.
        if (o.wrist && !m_params.wristRequired)
            fatal = false;
        if (fatal && !sin.commandRefused) {
            sin.commandRefused = true;
            m_refusal = o.reason;
        }
        event(out, e);
    }
    if (m_stateRefusalSince >= 0.0 && !sin.picoFault && in.t - m_stateRefusalSince >= m_params.wristStateRefusalGraceS
        && !sin.commandRefused) {
        sin.commandRefused = true;
        m_refusal = m_stateRefusal;
    }
    if (sin.picoFault || m_supervisor.state() == SystemState::Fault || m_supervisor.state() == SystemState::EStop)
        m_stateRefusalSince = -1.0;
}

void ControlCycle::issue(Command c, const CycleRequest *request, double t, const char *why, CycleOutputs &out)
{
    if (c == Command::None)
        return;
    CycleEvent e;
    e.kind = CycleEventKind::CommandSent;
    e.t = t;
    e.command = c;
    e.text = why;
    if (request) {
        e.requestId = request->id;
        e.origin = request->origin;
    }
    event(out, e);

    auto robot = [&](RobotOpKind k, bool level = false) {
        RobotOp op;
        op.kind = k;
        op.level = level;
        out.robot.push(op);
    };
    auto wrist = [&](WristOpKind k) {
        if (!m_params.wristRequired)
            return;
        WristOp op;
        op.kind = k;
        out.wrist.push(op);
    };
    switch (c) {
    case Command::None: break;
    case Command::Enable:
        robot(RobotOpKind::SetStop, false);
        robot(RobotOpKind::Enable);
        wrist(WristOpKind::Enable);
        break;
    case Command::Disable:
        robot(RobotOpKind::StopStreaming);
        robot(RobotOpKind::Disable);
        wrist(WristOpKind::Disable);
        break;
    case Command::Home: {
        const std::uint8_t mask = request && (request->homeMask & kHomeAll) ? static_cast<std::uint8_t>(request->homeMask & kHomeAll) : kHomeAll;
        if (mask & kHomeRobot) {
            RobotOp op;
            op.kind = RobotOpKind::Home;
            op.mask = static_cast<std::uint8_t>(mask & kHomeRobot);
            out.robot.push(op);
        }
        if (mask & kHomeWrist)
            wrist(WristOpKind::Home);
        break;
    }
    case Command::StartStreaming: {
        RobotOp op;
        op.kind = RobotOpKind::StreamTarget;
        op.target = m_snap.robot.setpoint; // start where the generator is: the first target is no jump
        out.robot.push(op);
        robot(RobotOpKind::StartStreaming);
        break;
    }
    case Command::StopStreaming: robot(RobotOpKind::StopStreaming); break;
    case Command::Move:
        if (request) {
            RobotOp op;
            op.kind = RobotOpKind::Move;
            op.move = request->move;
            op.requestId = request->id;
            out.robot.push(op);
        }
        break;
    case Command::Reset:
        robot(RobotOpKind::SetStop, false);
        robot(RobotOpKind::Reset);
        wrist(WristOpKind::Disable); // DISABLE clears a Pico fault; ENABLE comes with the next Enable
        break;
    case Command::EStop:
        robot(RobotOpKind::SetEstop, true);
        robot(RobotOpKind::StopStreaming);
        wrist(WristOpKind::Stop);
        break;
    case Command::ReleaseEStopAndReset:
        robot(RobotOpKind::SetEstop, false);
        robot(RobotOpKind::SetStop, false);
        robot(RobotOpKind::Reset);
        wrist(WristOpKind::Disable);
        break;
    case Command::Hold:
        robot(RobotOpKind::StopStreaming);
        robot(RobotOpKind::SetStop, true);
        wrist(WristOpKind::Stop);
        break;
    }
}

void ControlCycle::apply(const Decision &d, const CycleRequest *request, double t, const char *why, CycleOutputs &out)
{
    if (d.transition) {
        CycleEvent e;
        e.kind = CycleEventKind::Transition;
        e.t = t;
        e.from = d.transition->from;
        e.to = d.transition->to;
        e.text = d.transition->cause;
        if (d.transition->to == SystemState::Fault) {
            e.fault = m_supervisor.fault().reason;
            e.faultInfo = m_supervisor.fault();
            if (e.fault == FaultReason::CommandRefused)
                e.detail = m_refusal;
        }
        if (request)
            e.origin = request->origin;
        event(out, e);
        if (d.transition->to == SystemState::Teleoperation) {
            // Start from where the PLC's generator is, so the first target is not a jump.
            m_teleop.engage(m_snap.robot.setpoint, m_snap.wrist.position);
            m_snap.targetQ = m_snap.robot.setpoint;
        }
        if (d.transition->to == SystemState::Moving && request)
            m_snap.lastMoveRequestId = request->id;
    } else if (!request && d.command == Command::None && d.reason && *d.reason) {
        // The supervisor's word without a state change (a reset the device did not confirm).
        CycleEvent e;
        e.kind = CycleEventKind::Notice;
        e.t = t;
        e.text = d.reason;
        event(out, e);
    }
    issue(d.command, request, t, why, out);
}

void ControlCycle::remoteStep(const CycleInputs &in, CycleOutputs &out)
{
    // A remote joint target is a goal, never a jump: the stream target moves towards it at most
    // at each joint's velocity limit and the tip speed limit, slows down near the soft limits
    // like the local mapping, and never leaves them. A stale stream holds (no target: the PLC
    // keeps the last one).
    CycleSnapshot &w = m_snap;
    const RemoteServo &r = in.remote;
    if (!r.hasTarget || !(r.ageS <= m_params.remoteStaleS) || !r.targetQ.allFinite()) {
        if (!*w.holdReason)
            w.holdReason = "remote servo stream stale: holding";
        return;
    }
    const double dt = std::clamp(in.dt, 0.0, 0.05);
    const auto &joints = m_kin.params().joints;
    std::array<double, 3> lo{}, hi{};
    for (std::size_t j = 0; j < 3; ++j) {
        lo[j] = joints[j].softMin;
        hi[j] = joints[j].softMax;
    }
    lo[2] = std::max(lo[2], m_teleop.q3Lower());
    hi[2] = std::min(hi[2], m_teleop.q3Upper());
    const Eigen::Vector3d from = w.targetQ;
    Eigen::Vector3d delta = Eigen::Vector3d::Zero();
    double slowdown = 1.0;
    std::uint32_t near = 0;
    for (std::size_t j = 0; j < 3; ++j) {
        const auto i = static_cast<Eigen::Index>(j);
        const double goal = std::clamp(r.targetQ[i], lo[j], hi[j]);
        const double d = goal - from[i];
        const double zone = j == 0 ? m_params.teleop.slowdownZoneAngle : m_params.teleop.slowdownZoneLength;
        const double room = d > 0.0 ? hi[j] - from[i] : from[i] - lo[j];
        double f = 1.0;
        if (d != 0.0 && zone > 0.0 && room < zone) {
            f = std::clamp(room / zone, 0.05, 1.0);
            near |= 1u << (2 * j + (d > 0.0 ? 1 : 0));
        }
        slowdown = std::min(slowdown, f);
        const double step = joints[j].maxVelocity * f * dt;
        delta[i] = std::clamp(d, -step, step);
    }
    // The tip speed limit, as for the local mapping.
    const FkResult a = m_kin.forward(from);
    const FkResult b = m_kin.forward(from + delta);
    if (a.status == KinematicsStatus::Ok && b.status == KinematicsStatus::Ok) {
        const double tipStep = (b.tip - a.tip).norm();
        const double maxStep = m_params.teleop.maxTipSpeed * dt;
        if (tipStep > maxStep && tipStep > 0.0)
            delta *= maxStep / tipStep;
    }
    Eigen::Vector3d next = from + delta;
    for (std::size_t j = 0; j < 3; ++j) {
        const auto i = static_cast<Eigen::Index>(j);
        next[i] = std::clamp(next[i], lo[j], hi[j]);
    }
    w.nearLimits = near;
    w.slowdown = slowdown;
    if (!next.allFinite())
        return;
    w.targetQ = next;
    w.remoteDriving = true;
    RobotOp op;
    op.kind = RobotOpKind::StreamTarget;
    op.target = next;
    out.robot.push(op);
}

double ControlCycle::plannedDuration(const PlannedMove &move, const Eigen::Vector3d &from) const
{
    // The PLC's MOVE for the console's limits (the ones written to it at connect), from where its
    // generator stands: the same motion law, so the same duration (ICD-PLC "Motion law").
    // Allocation-free; 0 when it cannot be planned (then the PLC refuses the MOVE anyway).
    std::array<double, 3> start{}, target{};
    std::array<AxisLimits, 3> limits{};
    const auto &joints = m_kin.params().joints;
    for (std::size_t j = 0; j < 3; ++j) {
        const auto i = static_cast<Eigen::Index>(j);
        start[j] = from[i];
        target[j] = move.target[i];
        limits[j] = AxisLimits{joints[j].maxVelocity, joints[j].maxAcceleration, joints[j].maxJerk};
    }
    MultiAxisMove plan;
    if (MultiAxisMove::plan(start, target, limits, move.mask, move.profile, move.synchronised, plan) != PlanStatus::Ok)
        return 0.0;
    return plan.duration;
}

void ControlCycle::noteVideoHold(const char *notice, double t, CycleOutputs &out)
{
    // Once when a hold starts (or changes its reason: a stale camera, then a frozen display) and
    // once when it ends: the event log says why the robot stood.
    if (std::strcmp(notice, m_videoHold) == 0)
        return;
    const bool holding = *notice != '\0';
    const bool wasDisplay = std::strcmp(m_videoHold, wordsFor(Picture::DisplayFrozen).notice) == 0;
    m_videoHold = notice;
    CycleEvent e;
    e.kind = CycleEventKind::Notice;
    e.t = t;
    e.text = holding                              ? notice
           : !m_supervisor.streamingAllowed()     ? "video hold ends with teleoperation"
           : wasDisplay                           ? "console display responding again: teleoperation resumes"
                                                  : "video live again: teleoperation resumes";
    event(out, e);
}

void ControlCycle::carryFault(const FaultInfo &fault)
{
    m_supervisor.carryFault(fault, 0.0);
    m_snap.state = m_supervisor.state();
    m_snap.fault = m_supervisor.fault();
    m_faultCarried = true;
}

void ControlCycle::step(const CycleInputs &in, CycleOutputs &out)
{
    out.clear();
    CycleSnapshot &w = m_snap;
    ++w.cycles;
    if (m_faultCarried) {
        m_faultCarried = false;
        CycleEvent e;
        e.kind = CycleEventKind::Notice;
        e.t = in.t;
        e.text = "the fault is still latched under the new configuration: reset it once its cause is gone";
        event(out, e);
    }
    w.t = in.t;
    w.robot = in.robot;
    w.wrist = in.wrist;
    w.input = in.input;

    const FkResult fk = m_kin.forward(in.robot.actual);
    w.tipValid = in.robot.valid && in.robot.homed && fk.status == KinematicsStatus::Ok;
    w.tip = fk.tip;
    w.insertion = m_kin.insertion(in.robot.actual);

    const bool inputUp = in.input.link == LinkState::Up;
    w.clutch = inputUp && button(in.input.buttons, m_params.clutchButton);
    const bool grip = inputUp && button(in.input.buttons, m_params.gripButton);
    // A deflection not refreshed for longer than the stale time while the clutch is held means the
    // device or daemon stalled: hold until the next sample.
    w.inputStale = w.clutch && !in.input.rawNeutral && !(in.input.ageS <= m_params.staleInputS);
    // A live source (keyboard, jog pad, script) is only as fresh as the thread it lives on, the
    // console display's: stale, the display stopped with the clutch held. Its key and button
    // releases may still be queued there and be handled after its first sign of life, so motion
    // resumes only once the clutch has been released and pressed again, never by itself.
    const bool wasReclutch = w.reclutchNeeded;
    if (!w.clutch)
        w.reclutchNeeded = false;
    if (w.inputStale && in.input.ageFromLiveSource)
        w.reclutchNeeded = true;

    SupervisorInputs sin = observe(in);
    m_refusal = ReasonText{};
    feedback(in, out, sin);

    // An E-stop button pressed on the input device: the levels go out this cycle, first.
    const bool estopButton = button(in.input.buttons, m_params.estopButton);
    const bool estopEdge = estopButton && !button(m_lastButtons, m_params.estopButton);
    m_lastButtons = in.input.buttons;
    CycleRequest estopRequest;
    if (estopEdge) {
        estopRequest.request = Request::EStop;
        estopRequest.origin.assign("3D-mouse E-stop button");
    }

    const Picture picture = pictureOf(in.video, m_params.videoHoldAgeS);
    auto decide = [&](const CycleRequest &r) {
        Decision d;
        if (r.request == Request::StartMove
            && (!r.move.target.allFinite() || r.move.mask == 0 || r.move.mask > 7
                || !m_kin.withinLimits(r.move.target, LimitSet::Soft))) {
            // Checked where it is sent as well as where it was asked for: nothing outside the
            // soft limits reaches the PLC, whoever queued it.
            d.accepted = false;
            d.reason = "move target outside the soft limits or not finite";
        } else if (in.motionBlockedReason
                   && (r.request == Request::Home || r.request == Request::StartMove || r.request == Request::EngageTeleop)) {
            d.accepted = false;
            d.reason = in.motionBlockedReason;
        } else if (r.request == Request::EngageTeleop && in.teleopBlockedReason) {
            d.accepted = false;
            d.reason = in.teleopBlockedReason;
        } else if (r.request == Request::EngageTeleop && picture != Picture::Live && m_supervisor.check(r.request, sin).accepted) {
            // Only where the supervisor would engage: elsewhere its own reason is the one to fix.
            d.accepted = false;
            d.reason = wordsFor(picture).refusal;
        } else if (r.request == Request::StartMove) {
            // The supervisor limits the move's time by its plan (HZ-019).
            SupervisorInputs moveIn = sin;
            moveIn.plannedMoveS = plannedDuration(r.move, in.robot.setpoint);
            d = m_supervisor.request(r.request, moveIn, in.t);
        } else {
            d = m_supervisor.request(r.request, sin, in.t);
        }
        CycleEvent e;
        e.kind = CycleEventKind::RequestDecided;
        e.t = in.t;
        e.request = r.request;
        e.accepted = d.accepted;
        e.requestId = r.id;
        e.origin = r.origin;
        e.text = d.reason;
        event(out, e);
        if (d.accepted)
            w.lastRefusal = ReasonText{};
        else
            w.lastRefusal.assign(d.reason);
        apply(d, &r, in.t, describe(r.request), out);
    };
    // Observation before requests: a fault seen in this image stops the robot first, so no
    // request of the same cycle can send motion into it, and no request's command is taken as
    // confirmed by an image read before the command was sent.
    if (estopEdge)
        decide(estopRequest);
    apply(m_supervisor.update(sin, in.t), nullptr, in.t, "supervisor", out);
    for (const CycleRequest &r : in.requests)
        decide(r);

    // --- remote control (docs/dds.md): the operator's grant, revoked by the clutch, an E-stop or
    // a fault; remote teleoperation ends with the grant, so the robot never falls back to the
    // local input in the middle of a motion ---------------------------------------------------
    w.remoteRevoked = "";
    w.remoteDriving = false;
    w.remoteGranted = in.remote.granted;
    if (in.remote.granted) {
        const SystemState s = m_supervisor.state();
        if (!m_remoteWasGranted)
            m_remoteGrantedAt = in.t;
        // Idle: no servo target since the grant, or the last one older than the idle time. A
        // grant nobody uses is not left open for a later program to find (HZ-045).
        const double idleS = in.remote.hasTarget ? in.remote.ageS : in.t - m_remoteGrantedAt;
        const char *revoke = w.clutch ? "remote control revoked: the operator pressed the clutch"
                           : s == SystemState::EStop ? "remote control revoked: emergency stop"
                           : s == SystemState::Fault ? "remote control revoked: fault"
                           : !(idleS <= m_params.remoteGrantIdleS)
                               ? "remote control revoked: no remote servo target within dds.grant_idle_s"
                               : "";
        if (*revoke) {
            w.remoteGranted = false;
            w.remoteRevoked = revoke;
            CycleEvent e;
            e.kind = CycleEventKind::Notice;
            e.t = in.t;
            e.text = revoke;
            event(out, e);
        }
    }
    if (m_remoteWasGranted && !w.remoteGranted && m_supervisor.state() == SystemState::Teleoperation) {
        CycleRequest end;
        end.request = Request::DisengageTeleop;
        end.origin.assign("remote grant ended");
        decide(end);
    }
    m_remoteWasGranted = w.remoteGranted;

    // --- act: teleoperation targets only while the supervisor is in Teleoperation ------------
    m_teleop.setMotionScale(in.motionScale);
    w.motionScale = m_teleop.params().motionScale;
    w.nearLimits = 0;
    w.slowdown = 1.0;
    // Stale device data is a safety input: teleoperation holds (no target, no wrist SET; the PLC
    // keeps the last target) until it is fresh again; the supervisor faults beyond the ICD's limits.
    // So is a stale or lost picture: the surgeon would steer by what the robot no longer does.
    const PictureWords video = wordsFor(m_supervisor.streamingAllowed() ? picture : Picture::Live);
    noteVideoHold(video.notice, in.t, out);
    const char *deviceHold = "";
    if (*video.hold)
        deviceHold = video.hold; // the picture first: it is what the surgeon sees
    else if (m_params.wristRequired && (!in.wrist.hasTelemetry || !(in.wrist.telemetryAgeS <= m_params.wristHoldAgeS)))
        deviceHold = "instrument telemetry stale: holding";
    else if (m_stateRefusalSince >= 0.0)
        deviceHold = "instrument refused a target: holding";
    else if (!(in.robot.ageS <= m_params.robotHoldAgeS))
        deviceHold = "PLC status image stale: holding";
    const bool holding = *deviceHold != '\0';
    // Stale input holds as if the clutch were released (the target stands); its reason comes
    // first, it is what the surgeon acts on.
    if (w.inputStale)
        w.holdReason = in.input.ageFromLiveSource ? "console display not responding: holding" : "3D mouse input stale: holding";
    else if (w.reclutchNeeded)
        w.holdReason = "console display was not responding: release the clutch to resume";
    else
        w.holdReason = deviceHold;
    if (w.reclutchNeeded && !wasReclutch) {
        CycleEvent e;
        e.kind = CycleEventKind::Notice;
        e.t = in.t;
        e.text = "console display not responding with the clutch held: teleoperation holds until the clutch is "
                 "released and pressed again";
        event(out, e);
    }
    if (m_supervisor.streamingAllowed() && !holding && w.remoteGranted) {
        remoteStep(in, out);
    } else if (m_supervisor.streamingAllowed() && !holding) {
        TeleopInput ti;
        ti.axes = in.input.axes;
        ti.clutch = w.clutch && !w.inputStale && !w.reclutchNeeded;
        ti.grip = grip;
        const TeleopOutput t = m_teleop.step(ti, std::clamp(in.dt, 0.0, 0.05));
        w.nearLimits = t.nearLimits;
        w.slowdown = t.slowdown;
        if (t.status == KinematicsStatus::Ok && t.targetQ.allFinite()) {
            w.targetQ = t.targetQ;
            RobotOp op;
            op.kind = RobotOpKind::StreamTarget;
            op.target = t.targetQ;
            out.robot.push(op);
        }
        w.wristTarget = t.wrist;
        if (m_params.wristRequired && in.t - m_lastWristSend >= m_params.wristSendPeriodS - 1e-9) {
            m_lastWristSend = in.t;
            WristOp op;
            op.kind = WristOpKind::Set;
            op.target = t.wrist;
            out.wrist.push(op);
        }
    } else if (!m_supervisor.streamingAllowed()) {
        w.targetQ = in.robot.setpoint;
    }

    w.state = m_supervisor.state();
    w.fault = m_supervisor.fault();
    if (w.state != SystemState::Fault)
        w.faultDetail = ReasonText{};
    else if (w.fault.reason == FaultReason::CommandRefused && !m_refusal.empty())
        w.faultDetail = m_refusal;
    if (out.robot.overflow() || out.wrist.overflow())
        w.eventOverflow += out.robot.overflow() + out.wrist.overflow();
}

} // namespace sc::core
