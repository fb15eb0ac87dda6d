#pragma once
/// \file supervisor.h
/// The system state machine: decides at every cycle whether anything may move. Pure: no clocks
/// (time is passed in, in seconds of a monotonic clock), no I/O. The GUI only asks (request());
/// the control loop feeds what the links report (update()) and executes the commands returned.

#include <array>
#include <cstdint>
#include <optional>

namespace sc::core {

enum class SystemState : std::uint8_t {
    Disconnected,  ///< a required link is down; nothing can move
    Connected,     ///< links up, drives off
    Enabled,       ///< drives on, not (all) homed
    Homing,        ///< the PLC homes the axes
    Ready,         ///< homed, holding position
    Teleoperation, ///< the surgeon is in control (PLC STREAM)
    Moving,        ///< a planned point-to-point move (PLC MOVE)
    Fault,         ///< stopped; reason and what clears it in FaultInfo
    EStop,         ///< latched emergency stop: cause gone + explicit reset
};
inline constexpr int kSystemStateCount = 9;
const char *describe(SystemState state);

/// What an operator (GUI, scenario, 3D-mouse button) asks for.
enum class Request : std::uint8_t {
    Enable, Disable, Home, EngageTeleop, DisengageTeleop, StartMove, ResetFault, EStop, ResetEStop,
};
inline constexpr int kRequestCount = 9;
const char *describe(Request request);

/// What the control loop must send as a consequence of a request or an update.
enum class Command : std::uint8_t {
    None, Enable, Disable, Home, StartStreaming, StopStreaming, Move, Reset, EStop, ReleaseEStopAndReset, Hold,
};
const char *describe(Command command);

enum class FaultReason : std::uint8_t {
    None, PlcLinkLost, PicoLinkLost, PlcFault, PicoFault, FollowingError, NonFiniteValue, HomingFailed,
    MoveFailed, StreamingLost, EnableTimeout, EmergencyStop, CommandRefused, PicoTelemetryLost,
    HomingTimeout, ///< homing confirmed but still running past SupervisorParams::homingTimeoutS
    MoveTimeout,   ///< a planned move still running well past its planned duration
};
const char *describe(FaultReason reason);
/// What the operator must do to clear a fault, in plain words.
const char *clearHint(FaultReason reason);

/// What the links and the loop report, every cycle.
struct SupervisorInputs {
    bool plcLinkUp = false;
    bool picoRequired = false;   ///< the instrument profile needs the Pico
    bool picoLinkUp = false;
    bool drivesEnabled = false;  ///< PLC STATUS.ENABLED (and, with an instrument, the Pico's: all drives on)
    bool anyDriveOn = false;     ///< some drive reports on (the PLC's or the instrument's): not "off" yet
    bool allHomed = false;       ///< PLC STATUS.HOMED
    bool homing = false;         ///< PLC STATUS.HOMING
    bool busy = false;           ///< PLC STATUS.BUSY
    bool inPosition = false;     ///< PLC STATUS.IN_POSITION
    bool streaming = false;      ///< PLC STATUS.STREAMING
    bool plcFault = false;       ///< PLC STATUS.FAULT (code other than 5)
    std::uint16_t plcFaultCode = 0;
    bool plcEStop = false;       ///< PLC STATUS.ESTOP or FAULT_CODE 5
    bool picoFault = false;
    std::uint8_t picoAxisFaults = 0; ///< STAT axis_faults: b0 roll, b1 pitch, b2 yaw, b3 grip
    std::uint8_t picoFlags = 0;      ///< STAT flags when the fault was seen (overcurrent, watchdog)
    bool picoTelemetryLost = false;  ///< the instrument's STAT is older than the ICD watchdog (250 ms)
    bool followingErrorExceeded = false; ///< measured by the console against the configured limit
    std::uint8_t followingErrorAxes = 0; ///< the axes beyond it (b0 q1, b1 q2, b2 q3)
    std::uint8_t plcAxisFault = 0;       ///< PLC AXIS_FAULT: the axes that caused a PLC fault
    bool commandRefused = false; ///< a link refused a command the state depends on (reason in the cycle)
    bool nonFinite = false;      ///< NaN/inf seen in any input of this cycle
    bool estopSourceActive = false; ///< an E-stop button still held (the cause is not gone)
    bool clutchHeld = false;     ///< the operator's clutch (dead-man) is held this cycle
    /// The axes still moving or homing (PLC AXIS_BUSY b0 q1, b1 q2, b2 q3; b3 the instrument's
    /// wrist homing): named by a homing or move time-out.
    std::uint8_t busyAxes = 0;
    /// Request::StartMove: the planned duration of the move asked for [s] (the PLC's profile for
    /// the console's limits, from where the generator stands); 0: unknown, no time limit beyond
    /// the start's confirmation.
    double plannedMoveS = 0.0;
};

/// The supervisor's time limits, from the configuration.
struct SupervisorParams {
    /// A homing the PLC (or the instrument) confirmed and that is still running after this long
    /// faults HomingTimeout [s]. Default: the ICD's slowest worst case (q1 across its whole
    /// 360° travel at 10 % of 20°/s = 180 s) with a third of margin (safety.homing_timeout_s).
    double homingTimeoutS = 240.0;
};

struct Transition {
    SystemState from;
    SystemState to;
    double time;           ///< [s], the time passed in
    const char *cause;     ///< request name or the observation that caused it
};

struct Decision {
    bool accepted = false;
    const char *reason = "";          ///< why refused, or what was done
    Command command = Command::None;
    std::optional<Transition> transition;
};

struct FaultInfo {
    FaultReason reason = FaultReason::None;
    std::uint16_t plcFaultCode = 0;
    double since = 0.0; ///< [s]
    std::uint8_t axes = 0; ///< the axes concerned, when known (b0 q1, b1 q2, b2 q3; HomingTimeout: b3 the wrist)
    std::uint8_t wristAxes = 0; ///< instrument axes concerned (b0 roll, b1 pitch, b2 yaw, b3 grip)
    std::uint8_t wristFlags = 0; ///< the instrument's STAT flags at the fault
    double limitS = 0.0; ///< HomingTimeout, MoveTimeout: the time limit that was exceeded [s]
};

/// The guarded state machine. Not thread-safe: owned by the control loop thread.
class Supervisor {
public:
    /// Seconds allowed for the PLC to confirm a command (ENABLE, HOME start, STREAM, MOVE start).
    static constexpr double kConfirmTimeoutS = 1.0;
    /// A planned move still busy after planned × kMoveTimeFactor + kMoveTimeMarginS (from the
    /// MOVE request) faults MoveTimeout. The PLC runs the same motion law in 64-bit floating
    /// point (ICD-PLC "Motion law"), so a healthy move ends within a PLC cycle of its plan; the
    /// 10 % cover a PLC whose limits were applied a little lower than the console's (HZ-038),
    /// the second covers the start (confirmed within kConfirmTimeoutS) and the plant's settling
    /// into IN_POSITION.
    static constexpr double kMoveTimeFactor = 1.1;
    static constexpr double kMoveTimeMarginS = 1.0;

    explicit Supervisor(const SupervisorParams &params = {}) : m_params(params) {}

    SystemState state() const { return m_state; }
    const FaultInfo &fault() const { return m_fault; }
    /// True only in states where the console may send motion (MOVE / STREAM targets).
    bool motionAllowed() const;
    /// True when teleoperation targets may be streamed this cycle.
    bool streamingAllowed() const { return m_state == SystemState::Teleoperation; }

    /// Whether \a request would be accepted now, without doing it.
    Decision check(Request request, const SupervisorInputs &in) const;
    /// An operator request: guarded; on acceptance the state may change and a command is returned.
    Decision request(Request request, const SupervisorInputs &in, double now);
    /// One cycle of observation: faults, confirmations and link changes.
    Decision update(const SupervisorInputs &in, double now);
    /// Starts latched in \a fault, as the supervisor before this one was (a new configuration
    /// applied in Fault makes a new loop): a latch is cleared by a reset whose cause is gone, never
    /// by a restart. Call before the first update().
    void carryFault(const FaultInfo &fault, double now);

private:
    Decision enter(SystemState to, double now, const char *cause, Command command);
    Decision enterFault(FaultReason reason, std::uint16_t code, double now, Command command, std::uint8_t axes = 0);

    SupervisorParams m_params;
    double m_moveLimitS = 0.0;   ///< Moving: the time allowed from the request [s]; 0 none
    SystemState m_state = SystemState::Disconnected;
    FaultInfo m_fault;
    double m_enteredAt = 0.0;
    bool m_confirmed = false;    ///< the PLC showed the commanded activity (HOMING, BUSY, STREAMING)
    bool m_enablePending = false;
    double m_enableRequestedAt = 0.0;
    bool m_resetPending = false;
    double m_resetRequestedAt = 0.0;
    double m_strayPowerOffAt = -1.0; ///< Connected, drives on without an Enable: when Disable was last sent
};

} // namespace sc::core
