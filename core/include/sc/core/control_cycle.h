#pragma once
/// \file control_cycle.h
/// The heart of the control loop as a pure function: (operator input, link snapshots, requests,
/// command outcomes, t, dt) → (robot and wrist commands, snapshot, events). No clock (time is
/// passed in), no lock, no allocation, no I/O: the same inputs give the same outputs, so every
/// safety rule is tested here at a fixed dt without sockets (tests/core/tst_control_cycle.cpp).
///
/// The thread that runs it (sc::drivers::ControlLoop) only gathers the inputs from the links,
/// executes the commands on them and hands the events to the event-log writer. Every motion the
/// robot makes — homing, planned moves, validation runs, teleoperation — is a request to this
/// cycle and passes its supervisor.

#include "sc/core/kinematics.h"
#include "sc/core/motion_law.h"
#include "sc/core/supervisor.h"
#include "sc/core/teleop.h"
#include "sc/core/wrist.h"

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace sc::core {

/// One link's state as the control layer sees it; the same five values for every link.
enum class LinkState : std::uint8_t {
    Unused,     ///< not needed by this configuration (the Pico with the endoscope profile)
    Down,       ///< not started, stopped, or no device
    Connecting, ///< connect or handshake in progress
    Up,         ///< data flows; commands possible
    Lost,       ///< was up, failed; reconnecting
};
const char *describe(LinkState state);

/// A short text kept inline (no allocation): origins and reasons. Longer text is cut.
template <std::size_t N>
struct FixedText {
    std::array<char, N> chars{};
    void assign(std::string_view s)
    {
        const std::size_t n = s.size() < N - 1 ? s.size() : N - 1;
        for (std::size_t i = 0; i < n; ++i)
            chars[i] = s[i];
        chars[n] = '\0';
    }
    const char *c_str() const { return chars.data(); }
    bool empty() const { return chars[0] == '\0'; }
};
using OriginText = FixedText<32>;
using ReasonText = FixedText<120>;

/// A vector of at most N elements in place; a push beyond N is counted, never allocated.
template <typename T, std::size_t N>
class StaticVector {
public:
    bool push(const T &v)
    {
        if (m_size == N) {
            ++m_overflow;
            return false;
        }
        m_items[m_size++] = v;
        return true;
    }
    void clear()
    {
        m_size = 0;
        m_overflow = 0;
    }
    std::size_t size() const { return m_size; }
    bool empty() const { return m_size == 0; }
    std::size_t overflow() const { return m_overflow; }
    static constexpr std::size_t capacity() { return N; }
    const T &operator[](std::size_t i) const { return m_items[i]; }
    const T *begin() const { return m_items.data(); }
    const T *end() const { return m_items.data() + m_size; }
    std::span<const T> span() const { return {m_items.data(), m_size}; }

private:
    std::array<T, N> m_items{};
    std::size_t m_size = 0;
    std::size_t m_overflow = 0;
};

/// What the robot link (the PLC) reports, decoded to SI, at the cycle's time.
struct RobotLinkStatus {
    LinkState link = LinkState::Down;
    bool valid = false;        ///< a status image was received on the current connection
    double ageS = 0.0;         ///< age of that image [s]
    bool enabled = false, homed = false, busy = false, inPosition = false, fault = false, estop = false,
         streaming = false, homing = false;
    std::uint16_t faultCode = 0;
    std::uint8_t axisHomed = 0, axisBusy = 0, axisFault = 0; ///< b0 q1, b1 q2, b2 q3
    Eigen::Vector3d actual = Eigen::Vector3d::Zero();   ///< encoder [rad, m, m]
    Eigen::Vector3d setpoint = Eigen::Vector3d::Zero(); ///< the PLC's profile generator [rad, m, m]
    // For display and diagnostics only (the cycle decides on the fields above).
    std::uint16_t statusBits = 0;                       ///< the device's raw status word
    std::uint8_t limitSwitch = 0, homeSensor = 0;
    std::uint32_t deviceTimeMs = 0;                     ///< the device's clock in this image
    Eigen::Vector3d actualVelocity = Eigen::Vector3d::Zero();
    Eigen::Vector3d setpointVelocity = Eigen::Vector3d::Zero();
    Eigen::Vector3d setpointAcceleration = Eigen::Vector3d::Zero();
    std::array<std::uint16_t, 44> registers{};          ///< the raw status image
};

/// What the wrist link (the Pico) reports.
struct WristLinkStatus {
    LinkState link = LinkState::Unused;
    bool hasTelemetry = false; ///< a STAT arrived in this session
    double telemetryAgeS = 0.0;
    bool enabled = false, homed = false, homing = false, fault = false;
    std::uint8_t axisFaults = 0; ///< b0 roll, b1 pitch, b2 yaw, b3 grip
    WristPose position;
    std::uint8_t flagBits = 0;                ///< raw STAT flags (display)
    std::array<std::int32_t, 4> currentMa{};  ///< [mA] (display)
};

/// The operator's hand this cycle.
struct OperatorInput {
    LinkState link = LinkState::Down;
    std::array<double, 6> axes{}; ///< after the input settings (dead band, axis map), −1..1
    std::uint32_t buttons = 0;    ///< bit n: button n held
    double ageS = 0.0;            ///< since the source produced the sample [s]
    bool rawNeutral = true;       ///< the device reports no deflection
    bool nonFinite = false;       ///< a raw axis was NaN or infinite
    /// The age is a live source's (keyboard, on-screen jog pad, script): the time since the
    /// thread it lives on, the console display's, last showed a sign of life — not a device's
    /// event. Stale, it means the display stopped responding with the clutch held.
    bool ageFromLiveSource = false;
};

/// A remote client's servo stream (the DDS bridge, docs/dds.md): joint targets that drive the
/// robot in Teleoperation instead of the operator's input, only while the operator has granted
/// remote control. Limits, the slow-down and every guard of the cycle apply to them.
struct RemoteServo {
    bool granted = false;   ///< the operator handed control to the remote side (and the site allows it)
    bool hasTarget = false; ///< a target arrived since the grant
    Eigen::Vector3d targetQ = Eigen::Vector3d::Zero(); ///< [rad, m, m]
    double ageS = 0.0;      ///< since the target arrived [s]
};

/// The surgeon's camera picture as the cycle sees it (HZ-020): teleoperation holds on a picture
/// that no longer shows what the robot does, as the screen's STALE and NO SIGNAL banners say.
struct VideoStatus {
    bool required = false;  ///< a camera runs for the surgeon; false: nothing is supervised (unit rigs, headless runs)
    double frameAgeS = 0.0; ///< since the newest frame arrived [s]; +inf when none or the camera is lost
    /// The console display that shows the picture (HZ-028): a display thread that stopped shows a
    /// frozen frame, without its STALE banner, however live the camera is.
    bool displayRequired = false; ///< a display shows the picture; false: none (headless runs, unit rigs)
    double displayAgeS = 0.0;     ///< since the display thread last ran [s]
};

/// Request::Home masks: the robot's axes and the instrument's wrist.
inline constexpr std::uint8_t kHomeRobot = 0x7;
inline constexpr std::uint8_t kHomeWrist = 0x8;
inline constexpr std::uint8_t kHomeAll = kHomeRobot | kHomeWrist;

/// A planned point-to-point move, executed by the PLC's MOVE.
struct PlannedMove {
    Eigen::Vector3d target = Eigen::Vector3d::Zero(); ///< [rad, m, m]
    std::uint8_t mask = 0x7;                          ///< b0 q1, b1 q2, b2 q3
    ProfileKind profile = ProfileKind::Trapezoidal;
    bool synchronised = true;
};

/// An operator request as the cycle receives it.
struct CycleRequest {
    Request request = Request::Enable;
    OriginText origin;          ///< "surgeon", "technician", "scenario", "validation", …
    std::uint32_t id = 0;       ///< given by the loop: matches the request to its decision
    std::uint8_t homeMask = kHomeAll; ///< Request::Home: b0 q1, b1 q2, b2 q3, b3 the wrist
    PlannedMove move;           ///< Request::StartMove
};

/// The commands a link understands. Levels (stop, E-stop, disable, stream off) are never
/// refused; the others can be, synchronously or by the device later.
enum class RobotOpKind : std::uint8_t {
    SetStop, SetEstop, Enable, Disable, Home, StartStreaming, StopStreaming, StreamTarget, Move, Reset,
};
const char *describe(RobotOpKind kind);

struct RobotOp {
    RobotOpKind kind = RobotOpKind::StopStreaming;
    bool level = false;       ///< SetStop, SetEstop
    std::uint8_t mask = 0x7;  ///< Home
    std::uint32_t requestId = 0; ///< Move: the request it executes
    PlannedMove move;         ///< Move
    Eigen::Vector3d target = Eigen::Vector3d::Zero(); ///< StreamTarget [rad, m, m]
};

enum class WristOpKind : std::uint8_t { Enable, Disable, Home, Stop, Set };
const char *describe(WristOpKind kind);

struct WristOp {
    WristOpKind kind = WristOpKind::Stop;
    WristPose target; ///< Set
};

/// What became of a command: refused when it was issued, or answered later by the device
/// (PLC CMD_RESULT, Pico ERR). Fed back into the next cycle.
struct CommandOutcome {
    bool wrist = false;                         ///< false: robot link
    RobotOpKind robotOp = RobotOpKind::Enable;  ///< when !wrist
    WristOpKind wristOp = WristOpKind::Enable;  ///< when wrist
    bool ok = true;
    std::uint16_t code = 0;                     ///< CMD_RESULT, Modbus exception, ICD-PICO error code
    std::uint32_t requestId = 0;                ///< Move: the request it executed
    bool stateRefusal = false;                  ///< the device refused it in its present state (Pico ERR STATE)
    ReasonText reason;                          ///< in words, when !ok
};

enum class CycleEventKind : std::uint8_t {
    Transition,     ///< state change: from, to, text = cause
    RequestDecided, ///< request, accepted, origin, requestId, text = reason
    CommandSent,    ///< command, text = why
    CommandFailed,  ///< a refused or failed command: detail = the link's reason
    Notice,         ///< text, detail
};

struct CycleEvent {
    CycleEventKind kind = CycleEventKind::Notice;
    double t = 0.0; ///< [s] the cycle's time
    SystemState from = SystemState::Disconnected, to = SystemState::Disconnected;
    Request request = Request::Enable;
    bool accepted = false;
    bool wrist = false;    ///< CommandFailed: the wrist link (else the robot link)
    std::uint32_t requestId = 0;
    OriginText origin;
    Command command = Command::None;
    FaultReason fault = FaultReason::None;
    FaultInfo faultInfo;   ///< Transition into Fault: what, where
    const char *text = ""; ///< static text
    ReasonText detail;     ///< text made at run time (a link's reason)
};

/// Parameters of the cycle, from the configuration.
struct CycleParams {
    TeleopParams teleop;
    std::array<double, 3> maxFollowingError{0.0087, 0.002, 0.002}; ///< [rad, m, m]
    int clutchButton = 0, gripButton = 1, estopButton = -1;       ///< -1: none
    double staleInputS = 0.1;        ///< a held deflection older than this while clutched: hold
    double wristSendPeriodS = 0.02;  ///< wrist SET at ≤ 50 Hz
    bool wristRequired = false;      ///< the tool has a wrist: the Pico is required
    int refusalLimit = 5;            ///< consecutive refused stream/wrist targets that make a fault
    double wristHoldAgeS = 0.060;    ///< STAT older than this (3 periods): hold, nothing streamed
    double wristLostAgeS = 0.250;    ///< STAT older than this (the ICD watchdog): Fault
    double robotHoldAgeS = 0.030;    ///< PLC image older than this (3 read periods): hold
    double wristStateRefusalGraceS = 0.045; ///< ERR STATE on a SET: hold, Fault after this unless STAT explains it
    double remoteStaleS = 0.100;     ///< a remote servo target older than this: hold
    double remoteGrantIdleS = 30.0;  ///< granted, and no servo target since the grant or for this long: revoked (HZ-045)
    double videoHoldAgeS = 0.500;    ///< a camera frame older than this (the STALE banner's age): hold
    SupervisorParams supervisor;     ///< the supervisor's time limits (homing)
};

/// Everything one cycle needs.
struct CycleInputs {
    double t = 0.0;  ///< [s] monotonic
    double dt = 0.0; ///< [s] since the previous cycle
    RobotLinkStatus robot;
    WristLinkStatus wrist;
    OperatorInput input;
    double motionScale = 0.2;
    /// Set: EngageTeleop is refused with this reason (e.g. no passed self-test and the site
    /// requires one). A static string; null: teleoperation may be engaged.
    const char *teleopBlockedReason = nullptr;
    /// Set: nothing may start to move — Home, StartMove and EngageTeleop are refused with this
    /// reason (a static string; e.g. PLC parameters being written, HZ-038). Null: no block.
    const char *motionBlockedReason = nullptr;
    RemoteServo remote;
    VideoStatus video;
    std::span<const CycleRequest> requests;
    std::span<const CommandOutcome> outcomes;
};

/// What one cycle decides. The thread executes robot then wrist ops, in order.
struct CycleOutputs {
    // Sized for the worst cycle: 8 requests of at most 3 robot ops each, the supervisor's own
    // command and a stream target; an op that did not fit would be a lost command, so the
    // thread never passes more than 8 requests per cycle.
    StaticVector<RobotOp, 48> robot;
    StaticVector<WristOp, 24> wrist;
    StaticVector<CycleEvent, 128> events;
    void clear()
    {
        robot.clear();
        wrist.clear();
        events.clear();
    }
};

/// The state the GUI sees (plain data; the loop copies it out with try-lock).
struct CycleSnapshot {
    std::uint64_t cycles = 0;
    double t = 0.0;
    SystemState state = SystemState::Disconnected;
    FaultInfo fault;
    ReasonText faultDetail;   ///< the link's words for the fault ("" when none)
    ReasonText lastRefusal;   ///< why the last request was refused ("" when accepted)
    RobotLinkStatus robot;
    WristLinkStatus wrist;
    OperatorInput input;
    bool clutch = false;
    bool inputStale = false;
    /// Why teleoperation holds this cycle ("" when it does not): the operator's input first
    /// (the display not responding, a re-clutch needed, 3D-mouse input stale), then the video
    /// (no picture, a stale one), then the devices' data (instrument telemetry, a refused wrist
    /// target, the PLC's image).
    const char *holdReason = "";
    /// The display stopped responding with the clutch held: motion only after the clutch is
    /// released and pressed again (set until the clutch is released).
    bool reclutchNeeded = false;
    Eigen::Vector3d targetQ = Eigen::Vector3d::Zero(); ///< what the console streams
    Eigen::Vector3d tip = Eigen::Vector3d::Zero();     ///< FGM of the measured joints [m]
    bool tipValid = false;
    double insertion = 0.0;
    WristPose wristTarget;
    std::uint32_t nearLimits = 0;
    double slowdown = 1.0;
    double motionScale = 0.2;
    std::uint32_t lastMoveRequestId = 0; ///< the last StartMove request accepted
    std::uint32_t streamRefusals = 0;    ///< consecutive refused stream targets
    std::uint32_t wristRefusals = 0;     ///< consecutive refused wrist targets
    std::uint64_t commandFailures = 0;   ///< refused or failed commands since start
    std::uint64_t eventOverflow = 0;     ///< events or ops that did not fit a cycle's outputs
    bool remoteGranted = false;          ///< remote control granted and not revoked in this cycle
    bool remoteDriving = false;          ///< this cycle's stream target came from the remote servo
    /// Why the cycle revoked the operator's grant in this cycle ("" when it did not): the clutch,
    /// an E-stop, a fault. The loop then clears the grant; the operator must give it again.
    const char *remoteRevoked = "";
};

/// At most this many requests per cycle (the rest wait in the queue for the next cycle).
inline constexpr std::size_t kMaxRequestsPerCycle = 8;

/// The control cycle. Not thread-safe: owned by the loop thread. Holds the supervisor and the
/// teleoperation mapper it composes.
class ControlCycle {
public:
    ControlCycle(const Kinematics &kinematics, const CycleParams &params);

    /// One cycle: decides and writes its commands and events into \a out (cleared first).
    void step(const CycleInputs &in, CycleOutputs &out);
    /// Starts latched in \a fault (Supervisor::carryFault); the first step says so in the event
    /// log. Call before the first step.
    void carryFault(const FaultInfo &fault);

    const CycleSnapshot &snapshot() const { return m_snap; }
    const Supervisor &supervisor() const { return m_supervisor; }
    const CycleParams &params() const { return m_params; }

private:
    SupervisorInputs observe(const CycleInputs &in);
    void feedback(const CycleInputs &in, CycleOutputs &out, SupervisorInputs &sin);
    void apply(const Decision &d, const CycleRequest *request, double t, const char *why, CycleOutputs &out);
    void issue(Command command, const CycleRequest *request, double t, const char *why, CycleOutputs &out);
    void event(CycleOutputs &out, const CycleEvent &e);
    void remoteStep(const CycleInputs &in, CycleOutputs &out);
    void noteVideoHold(const char *notice, double t, CycleOutputs &out);
    double plannedDuration(const PlannedMove &move, const Eigen::Vector3d &from) const;

    const Kinematics &m_kin;
    CycleParams m_params;
    Supervisor m_supervisor;
    TeleopMapper m_teleop;
    CycleSnapshot m_snap;
    std::uint32_t m_lastButtons = 0;
    double m_lastWristSend = -1e9;
    ReasonText m_refusal;
    double m_stateRefusalSince = -1.0; ///< a SET answered ERR STATE, not yet explained by STAT [s]
    ReasonText m_stateRefusal;
    bool m_remoteWasGranted = false;
    double m_remoteGrantedAt = 0.0; ///< [s] the cycle that first saw the grant
    bool m_faultCarried = false;  ///< carryFault() was called and the first step has not said it yet
    const char *m_videoHold = ""; ///< the notice of the picture's hold in force, "" none (its start, change and end are logged)
};

/// Whether \a op may be sent when the supervisor is in \a state after the cycle that issued it:
/// motion (MOVE, HOME, STREAM and its targets) only in the states made for it. Levels that stop
/// (STOP on, E-stop on, disable, stream off) are always allowed.
bool opAllowedIn(const RobotOp &op, SystemState state);

} // namespace sc::core
