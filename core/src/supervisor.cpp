#include "sc/core/supervisor.h"

#include <cmath>

namespace sc::core {

const char *describe(SystemState s)
{
    switch (s) {
    case SystemState::Disconnected: return "Disconnected";
    case SystemState::Connected: return "Connected";
    case SystemState::Enabled: return "Enabled";
    case SystemState::Homing: return "Homing";
    case SystemState::Ready: return "Ready";
    case SystemState::Teleoperation: return "Teleoperation";
    case SystemState::Moving: return "Moving";
    case SystemState::Fault: return "Fault";
    case SystemState::EStop: return "E-Stop";
    }
    return "?";
}

const char *describe(Request r)
{
    switch (r) {
    case Request::Enable: return "enable";
    case Request::Disable: return "disable";
    case Request::Home: return "home";
    case Request::EngageTeleop: return "engage teleoperation";
    case Request::DisengageTeleop: return "disengage teleoperation";
    case Request::StartMove: return "start move";
    case Request::ResetFault: return "reset fault";
    case Request::EStop: return "E-stop";
    case Request::ResetEStop: return "reset E-stop";
    }
    return "?";
}

const char *describe(Command c)
{
    switch (c) {
    case Command::None: return "none";
    case Command::Enable: return "ENABLE";
    case Command::Disable: return "DISABLE";
    case Command::Home: return "HOME";
    case Command::StartStreaming: return "STREAM on";
    case Command::StopStreaming: return "STREAM off";
    case Command::Move: return "MOVE";
    case Command::Reset: return "RESET";
    case Command::EStop: return "ESTOP";
    case Command::ReleaseEStopAndReset: return "ESTOP off + RESET";
    case Command::Hold: return "hold (STOP)";
    }
    return "?";
}

const char *describe(FaultReason r)
{
    switch (r) {
    case FaultReason::None: return "no fault";
    case FaultReason::PlcLinkLost: return "PLC link lost";
    case FaultReason::PicoLinkLost: return "instrument (Pico) link lost";
    case FaultReason::PlcFault: return "PLC reports a fault";
    case FaultReason::PicoFault: return "instrument (Pico) reports a fault";
    case FaultReason::FollowingError: return "following error beyond the configured limit";
    case FaultReason::NonFiniteValue: return "invalid value (NaN or infinity) in the control path";
    case FaultReason::HomingFailed: return "homing did not complete";
    case FaultReason::MoveFailed: return "move did not reach its target";
    case FaultReason::StreamingLost: return "PLC left or refused teleoperation streaming";
    case FaultReason::EnableTimeout: return "the drives did not power up (PLC, or the instrument with a wrist tool)";
    case FaultReason::EmergencyStop: return "emergency stop";
    case FaultReason::CommandRefused: return "a command was refused";
    case FaultReason::PicoTelemetryLost: return "instrument telemetry lost";
    case FaultReason::HomingTimeout: return "homing took longer than its time limit";
    case FaultReason::MoveTimeout: return "move took much longer than planned";
    }
    return "?";
}

const char *clearHint(FaultReason r)
{
    switch (r) {
    case FaultReason::None: return "";
    case FaultReason::PlcLinkLost: return "restore the PLC connection, then Reset fault";
    case FaultReason::PicoLinkLost: return "restore the instrument connection, then Reset fault";
    case FaultReason::PlcFault: return "remove the cause shown by the PLC, then Reset fault";
    case FaultReason::PicoFault: return "check the instrument (overcurrent, watchdog), then Reset fault";
    case FaultReason::FollowingError: return "check the axis for an obstruction, then Reset fault and home";
    case FaultReason::NonFiniteValue: return "check the input device and configuration, then Reset fault";
    case FaultReason::HomingFailed: return "check the home sensors, then Reset fault and home again";
    case FaultReason::MoveFailed: return "Reset fault and repeat the move";
    case FaultReason::StreamingLost: return "Reset fault, then engage teleoperation again";
    case FaultReason::EnableTimeout: return "check the drive power, then Reset fault";
    case FaultReason::EmergencyStop: return "release every E-stop, then Reset E-stop";
    case FaultReason::CommandRefused: return "remove the cause the refusal names, then Reset fault";
    case FaultReason::PicoTelemetryLost: return "check the instrument cable and controller, then Reset fault";
    case FaultReason::HomingTimeout: return "check the home sensor of the axis still homing, then Reset fault and home again";
    case FaultReason::MoveTimeout: return "check the axis still moving for an obstruction and the PLC's speed limits, then Reset fault";
    }
    return "";
}

namespace {

bool isPowered(SystemState s)
{
    return s == SystemState::Enabled || s == SystemState::Homing || s == SystemState::Ready
        || s == SystemState::Teleoperation || s == SystemState::Moving;
}

/// Some drive is (still) on: all of them (drivesEnabled), or the PLC's or the instrument's alone.
bool driveOn(const SupervisorInputs &in)
{
    return in.drivesEnabled || in.anyDriveOn;
}

Decision refused(const char *reason)
{
    Decision d;
    d.accepted = false;
    d.reason = reason;
    return d;
}

} // namespace

bool Supervisor::motionAllowed() const
{
    return m_state == SystemState::Homing || m_state == SystemState::Teleoperation || m_state == SystemState::Moving;
}

Decision Supervisor::check(Request r, const SupervisorInputs &in) const
{
    Supervisor copy = *this;
    return copy.request(r, in, m_enteredAt);
}

Decision Supervisor::enter(SystemState to, double now, const char *cause, Command command)
{
    Decision d;
    d.accepted = true;
    d.reason = cause;
    d.command = command;
    if (to != m_state) {
        d.transition = Transition{m_state, to, now, cause};
        m_state = to;
        m_enteredAt = now;
        m_confirmed = false;
    }
    return d;
}

Decision Supervisor::enterFault(FaultReason reason, std::uint16_t code, double now, Command command, std::uint8_t axes)
{
    m_fault = FaultInfo{reason, code, now, axes};
    m_enablePending = false;
    m_resetPending = false;
    return enter(SystemState::Fault, now, describe(reason), command);
}

void Supervisor::carryFault(const FaultInfo &fault, double now)
{
    m_state = SystemState::Fault;
    m_fault = fault;
    m_fault.since = now;
    m_enteredAt = now;
    m_confirmed = false;
    m_enablePending = false;
    m_resetPending = false;
}

Decision Supervisor::request(Request r, const SupervisorInputs &in, double now)
{
    switch (r) {
    case Request::EStop:
        // Always accepted, from every state: the ESTOP bit goes out in the next cycle.
        m_enablePending = false;
        m_resetPending = false;
        m_fault = FaultInfo{FaultReason::EmergencyStop, 5, now};
        return enter(SystemState::EStop, now, "E-stop requested", Command::EStop);

    case Request::ResetEStop:
        if (m_state != SystemState::EStop)
            return refused("not in E-stop");
        if (in.estopSourceActive)
            return refused("an E-stop is still active: release it first");
        if (!in.plcLinkUp)
            return refused("PLC link is down: the reset cannot be sent");
        m_resetPending = true;
        m_resetRequestedAt = now;
        return enter(SystemState::EStop, now, "E-stop reset sent", Command::ReleaseEStopAndReset);

    case Request::ResetFault:
        if (m_state != SystemState::Fault)
            return refused("there is no fault to reset");
        if (!in.plcLinkUp)
            return refused("PLC link is down: restore it first");
        if (in.picoRequired && !in.picoLinkUp)
            return refused("instrument link is down: restore it first");
        if (in.nonFinite)
            return refused("invalid values are still present");
        m_resetPending = true;
        m_resetRequestedAt = now;
        return enter(SystemState::Fault, now, "fault reset sent", Command::Reset);

    case Request::Enable:
        if (m_state != SystemState::Connected)
            return refused(m_state == SystemState::Disconnected ? "links are not up" : "drives are already enabled or the system is stopped");
        if (in.plcFault || in.plcEStop)
            return refused("the PLC is in fault: reset first");
        m_enablePending = true;
        m_enableRequestedAt = now;
        return enter(SystemState::Connected, now, "enable sent", Command::Enable);

    case Request::Disable:
        // "Drives off" works wherever the drives may be on: in a powered state, in a fault the
        // console found (the PLC keeps them on and holding), and in Connected while the PLC
        // still reports them on. Refused only where nothing is on to switch off.
        if (m_state == SystemState::Fault)
            return enter(SystemState::Fault, now, "drives off requested", Command::Disable);
        if (m_state == SystemState::Connected && (driveOn(in) || m_enablePending)) {
            m_enablePending = false;
            return enter(SystemState::Connected, now, "drives off requested", Command::Disable);
        }
        if (!isPowered(m_state))
            return refused("drives are not enabled");
        m_enablePending = false;
        return enter(SystemState::Connected, now, "disable requested", Command::Disable);

    case Request::Home:
        if (m_state != SystemState::Enabled && m_state != SystemState::Ready)
            return refused("homing needs the drives enabled and the robot at rest");
        if (in.busy)
            return refused("an axis is still moving");
        return enter(SystemState::Homing, now, "home requested", Command::Home);

    case Request::EngageTeleop:
        if (m_state != SystemState::Ready)
            return refused(m_state == SystemState::Enabled ? "home the robot first" : "teleoperation needs the Ready state");
        if (!in.allHomed)
            return refused("home the robot first");
        // A clutch already held when teleoperation engages is a stuck or latched dead-man (or a
        // hand resting on it): the robot would follow the input at once. Engage from released.
        if (in.clutchHeld)
            return refused("release the clutch first");
        return enter(SystemState::Teleoperation, now, "teleoperation engaged", Command::StartStreaming);

    case Request::DisengageTeleop:
        if (m_state != SystemState::Teleoperation)
            return refused("teleoperation is not engaged");
        return enter(SystemState::Ready, now, "teleoperation disengaged", Command::StopStreaming);

    case Request::StartMove:
        if (m_state != SystemState::Ready)
            return refused("a move needs the Ready state");
        if (in.busy)
            return refused("an axis is still moving");
        m_moveLimitS = in.plannedMoveS > 0.0 && std::isfinite(in.plannedMoveS)
                         ? in.plannedMoveS * kMoveTimeFactor + kMoveTimeMarginS
                         : 0.0;
        return enter(SystemState::Moving, now, "move started", Command::Move);
    }
    return refused("unknown request");
}

Decision Supervisor::update(const SupervisorInputs &in, double now)
{
    const double inState = now - m_enteredAt;

    if (in.nonFinite && m_state != SystemState::Fault && m_state != SystemState::EStop)
        return enterFault(FaultReason::NonFiniteValue, 0, now, Command::Hold);

    if (m_state == SystemState::EStop) {
        if (m_resetPending && in.plcLinkUp && !in.plcEStop && !in.plcFault) {
            m_resetPending = false;
            m_fault = FaultInfo{};
            return enter(SystemState::Connected, now, "E-stop cleared by the PLC", Command::None);
        }
        if (m_resetPending && now - m_resetRequestedAt > kConfirmTimeoutS) {
            m_resetPending = false;
            return Decision{true, "the PLC did not clear the E-stop", Command::None, std::nullopt};
        }
        return Decision{true, "", Command::None, std::nullopt};
    }
    if (in.plcLinkUp && in.plcEStop) {
        m_enablePending = false;
        m_resetPending = false;
        m_fault = FaultInfo{FaultReason::EmergencyStop, 5, now};
        return enter(SystemState::EStop, now, "PLC reports an emergency stop", Command::EStop);
    }

    if (m_state == SystemState::Fault) {
        const bool linksUp = in.plcLinkUp && (!in.picoRequired || in.picoLinkUp);
        if (m_resetPending && linksUp && !in.plcFault && !in.picoFault && !in.followingErrorExceeded
            && !(in.picoRequired && in.picoTelemetryLost)) {
            m_resetPending = false;
            m_fault = FaultInfo{};
            // RESET never re-powers, and the console's state says the drives are off after a
            // fault: a fault the console found left them on (holding), so they go off now and
            // Enable is needed again, as after the PLC's own faults.
            if (driveOn(in))
                return enter(SystemState::Connected, now, "fault cleared: drives off, enable them again", Command::Disable);
            return enter(SystemState::Connected, now, "fault cleared", Command::None);
        }
        if (m_resetPending && now - m_resetRequestedAt > kConfirmTimeoutS) {
            m_resetPending = false;
            return Decision{true, "the fault is still present after the reset", Command::None, std::nullopt};
        }
        return Decision{true, "", Command::None, std::nullopt};
    }

    const bool powered = isPowered(m_state);
    if (!in.plcLinkUp) {
        if (powered)
            return enterFault(FaultReason::PlcLinkLost, 0, now, Command::Hold);
        m_enablePending = false;
        if (m_state == SystemState::Disconnected)
            return Decision{true, "", Command::None, std::nullopt}; // still down: no news every cycle
        return enter(SystemState::Disconnected, now, "PLC link down", Command::None);
    }
    if (in.picoRequired && !in.picoLinkUp) {
        if (powered)
            return enterFault(FaultReason::PicoLinkLost, 0, now, Command::Hold);
        m_enablePending = false;
        if (m_state == SystemState::Disconnected)
            return Decision{true, "", Command::None, std::nullopt};
        return enter(SystemState::Disconnected, now, "instrument link down", Command::None);
    }
    if (in.plcFault)
        return enterFault(FaultReason::PlcFault, in.plcFaultCode, now, Command::Hold, in.plcAxisFault);
    if (in.picoFault) {
        const Decision d = enterFault(FaultReason::PicoFault, 0, now, Command::Hold);
        m_fault.wristAxes = in.picoAxisFaults;
        m_fault.wristFlags = in.picoFlags;
        return d;
    }
    if (powered && in.picoRequired && in.picoTelemetryLost)
        return enterFault(FaultReason::PicoTelemetryLost, 0, now, Command::Hold);
    if (powered && in.followingErrorExceeded)
        return enterFault(FaultReason::FollowingError, 0, now, Command::Hold, in.followingErrorAxes);
    if (in.commandRefused && (powered || m_enablePending))
        return enterFault(FaultReason::CommandRefused, 0, now, Command::Hold);

    switch (m_state) {
    case SystemState::Disconnected:
        return enter(SystemState::Connected, now, "links up", Command::None);
    case SystemState::Connected:
        if (m_enablePending && in.drivesEnabled) {
            m_enablePending = false;
            return enter(in.allHomed ? SystemState::Ready : SystemState::Enabled, now, "drives enabled", Command::None);
        }
        if (m_enablePending && now - m_enableRequestedAt > kConfirmTimeoutS)
            return enterFault(FaultReason::EnableTimeout, 0, now, Command::Disable);
        // Connected means drives off. Drives that stay on without an Enable of this console (a
        // disable or a reset not yet carried out, a console restarted while they were on, another
        // master) are switched off, once per confirmation time while they stay on.
        if (!m_enablePending && driveOn(in) && inState > kConfirmTimeoutS
            && (m_strayPowerOffAt < 0.0 || now - m_strayPowerOffAt > kConfirmTimeoutS)) {
            m_strayPowerOffAt = now;
            return enter(SystemState::Connected, now, "the drives are on without an Enable: drives off", Command::Disable);
        }
        if (!driveOn(in))
            m_strayPowerOffAt = -1.0;
        break;
    case SystemState::Enabled:
    case SystemState::Ready:
        if (!in.drivesEnabled && inState > kConfirmTimeoutS)
            return enter(SystemState::Connected, now, in.picoRequired ? "the drives were powered off (PLC or instrument)" : "the PLC powered the drives off", Command::None);
        if (m_state == SystemState::Enabled && in.allHomed)
            return enter(SystemState::Ready, now, "all axes homed", Command::None);
        if (m_state == SystemState::Ready && !in.allHomed && inState > kConfirmTimeoutS)
            return enter(SystemState::Enabled, now, "an axis lost its homing", Command::None);
        break;
    case SystemState::Homing:
        if (in.homing)
            m_confirmed = true;
        if (m_confirmed && !in.homing) {
            // Per-axis homing leaves the other axes as they were: Ready only once all are homed.
            if (in.allHomed)
                return enter(SystemState::Ready, now, "homing complete", Command::None);
            return enter(SystemState::Enabled, now, "homing finished, not all axes homed", Command::None);
        }
        if (!m_confirmed && inState > kConfirmTimeoutS)
            return enterFault(FaultReason::HomingFailed, 0, now, Command::Hold);
        // HZ-019: a homing that started and never ends (a home sensor that never switches, an
        // axis that does not reach it) stops at the limit, naming the axes still homing.
        if (m_confirmed && inState > m_params.homingTimeoutS) {
            const Decision d = enterFault(FaultReason::HomingTimeout, 0, now, Command::Hold, in.busyAxes);
            m_fault.limitS = m_params.homingTimeoutS;
            return d;
        }
        break;
    case SystemState::Moving:
        if (in.busy)
            m_confirmed = true;
        if (m_confirmed && !in.busy) {
            if (in.inPosition)
                return enter(SystemState::Ready, now, "move complete", Command::None);
            return enterFault(FaultReason::MoveFailed, 0, now, Command::Hold);
        }
        if (!m_confirmed && inState > kConfirmTimeoutS) {
            if (in.inPosition)
                return enter(SystemState::Ready, now, "move complete", Command::None);
            return enterFault(FaultReason::MoveFailed, 0, now, Command::Hold);
        }
        if (m_moveLimitS > 0.0 && inState > m_moveLimitS) {
            const Decision d = enterFault(FaultReason::MoveTimeout, 0, now, Command::Hold, static_cast<std::uint8_t>(in.busyAxes & 0x7));
            m_fault.limitS = m_moveLimitS;
            return d;
        }
        break;
    case SystemState::Teleoperation:
        if (in.streaming)
            m_confirmed = true;
        if ((m_confirmed && !in.streaming) || (!m_confirmed && inState > kConfirmTimeoutS))
            return enterFault(FaultReason::StreamingLost, 0, now, Command::Hold);
        break;
    case SystemState::Fault:
    case SystemState::EStop:
        break;
    }
    return Decision{true, "", Command::None, std::nullopt};
}

} // namespace sc::core
