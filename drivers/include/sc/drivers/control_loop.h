#pragma once
/// \file control_loop.h
/// The thin thread around the pure control cycle (sc::core::ControlCycle). At a fixed period
/// (default 500 Hz, and at once for a new input sample during teleoperation) it reads the links'
/// status, takes the queued requests and the links' late answers, runs one cycle, executes the
/// cycle's commands on the links and hands its events to the reporter thread. It never blocks on
/// the GUI (requests arrive through a lock-free queue, the snapshot leaves with try-lock), never
/// touches a file (the reporter thread writes the event log) and allocates nothing per cycle.
/// See docs/control-loop.md.

#include "sc/core/control_cycle.h"
#include "sc/core/kinematics.h"
#include "sc/core/motion_law.h"
#include "sc/core/supervisor.h"
#include "sc/core/wrist.h"
#include "sc/drivers/config.h"
#include "sc/drivers/input.h"
#include "sc/drivers/robot_link.h"
#include "sc/drivers/video_clock.h"

#include <QObject>
#include <QString>

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <semaphore>
#include <optional>
#include <thread>

namespace sc::drivers {

class EventLog;

/// A fault in plain words: what, where, what to do ("instrument: overcurrent on pitch — motors
/// stopped; DISABLE then ENABLE to clear …"). The status panel, the event log and the scenario
/// runner's `expect fault` all see this text.
QString describeFault(const core::FaultInfo &fault, const core::ReasonText &detail = {});

/// Health of one link, as the status panel shows it: the control layer's one LinkState.
using LinkHealth = core::LinkState;
inline const char *toString(LinkHealth health) { return core::describe(health); }

struct LinkView {
    LinkHealth health = LinkHealth::Down;
    QString detail;           ///< reason when not Up, device name for the 3D mouse
    double rttMs = 0.0;       ///< last round trip [ms]
    double ageMs = 0.0;       ///< age of the newest data from this link [ms]
};

/// What the GUI sees of the whole system; copied at ≤ 60 Hz.
struct ControlSnapshot {
    std::chrono::steady_clock::time_point time{};
    core::SystemState state = core::SystemState::Disconnected;
    core::FaultInfo fault;
    QString faultText;        ///< plain words, "" without fault
    QString clearHint;        ///< what clears it
    QString lastRefusal;      ///< why the last request was refused ("" when accepted)
    core::ToolKind tool = core::ToolKind::Endoscope;

    LinkView plc, pico, inputLink, camera;
    std::uint16_t plcStatus = 0, plcFaultCode = 0, homedMask = 0, limitSwitches = 0, homeSensors = 0,
                  busyMask = 0, axisFaultMask = 0;
    std::uint32_t plcTimeMs = 0;
    std::array<std::uint16_t, 44> plcRegisters{};

    Eigen::Vector3d measuredQ = Eigen::Vector3d::Zero();   ///< encoder [rad, m, m]
    Eigen::Vector3d measuredQd = Eigen::Vector3d::Zero();
    Eigen::Vector3d setpointQ = Eigen::Vector3d::Zero();   ///< PLC profile generator
    Eigen::Vector3d setpointQd = Eigen::Vector3d::Zero();
    Eigen::Vector3d setpointQdd = Eigen::Vector3d::Zero();
    Eigen::Vector3d targetQ = Eigen::Vector3d::Zero();     ///< what the console streams
    Eigen::Vector3d tip = Eigen::Vector3d::Zero();         ///< FGM of the measured joints [m]
    bool tipValid = false;
    double insertion = 0.0;                                ///< [m]

    core::WristPose wristMeasured, wristTarget;
    std::array<std::int32_t, 4> wristCurrentMa{};
    std::uint8_t picoFlags = 0, picoAxisFaults = 0;

    InputSample input;        ///< after the input settings
    bool clutch = false;
    bool inputStale = false;
    std::uint32_t nearLimits = 0;
    QString nearLimitText;
    QString holdReason;       ///< why teleoperation holds (stale input or device data, the display not responding), "" when it does not
    double slowdown = 1.0;
    double motionScale = 0.2;

    std::uint64_t cycles = 0;
    double periodP50Us = 0.0, periodP99Us = 0.0; ///< measured loop period
    double jitterP99Us = 0.0;                    ///< |period − nominal|, p99
    bool realtime = false;                       ///< SCHED_FIFO on the loop thread

    std::uint32_t lastMoveRequestId = 0; ///< the last planned move the supervisor accepted
    std::uint32_t lastMoveWireId = 0;    ///< its CMD_SEQ on the wire (0 until sent)
    std::uint32_t lastMoveWireRequestId = 0; ///< the request of lastMoveWireId
    std::uint64_t commandFailures = 0;   ///< refused or failed commands since the loop started
    std::uint64_t eventsDropped = 0;     ///< events the reporter could not take
    bool remoteGranted = false;          ///< the operator's remote-control grant (docs/dds.md)
    bool remoteDriving = false;          ///< the stream target comes from the remote servo
};

/// A planned point-to-point move (homing follow-ups, validation runs), executed by the PLC's MOVE.
using MoveRequest = core::PlannedMove;

/// What the loop thread measures of itself (not part of the pure cycle).
struct LoopStats {
    std::uint64_t cycles = 0;
    double periodP50Us = 0.0, periodP99Us = 0.0, jitterP99Us = 0.0;
    std::uint64_t requestsDropped = 0; ///< requests refused because the queue was full
    std::uint64_t eventsDropped = 0;   ///< events lost because the reporter fell behind
    std::uint64_t outputOverflow = 0;  ///< events or commands that did not fit a cycle's outputs
    std::uint64_t allocations = 0;     ///< heap allocations counted on the loop thread (when counted)
    bool realtime = false;             ///< SCHED_FIFO in force on the loop thread
    bool memoryLocked = false;         ///< mlockall in force
};

class ControlLoop final : public QObject {
    Q_OBJECT
public:
    /// \a wrist may be null (endoscope profile: no wrist). The links must outlive the loop; the
    /// loop does not activate them (their owner does).
    ControlLoop(const Config &config, RobotLink *robot, WristLink *wrist, EventLog *log, QObject *parent = nullptr);
    ~ControlLoop() override;

    void start();
    void stop();
    /// Before start(): the loop begins latched in \a fault (the loop this one replaces was in
    /// Fault; a new configuration never clears a fault, HZ-041). Ignored once running.
    void carryFault(const core::FaultInfo &fault);
    bool isRunning() const { return m_running.load(); }

    /// Thread-safe: the input the loop reads each cycle (may be changed while running; null: none).
    void setInput(InputSource *input);
    /// Thread-safe: the surgeon's camera picture; set, teleoperation holds (and is not engaged)
    /// while its newest frame is older than teleop.video_hold_ms or there is none (HZ-020).
    /// Null: video is not supervised (rigs and runs without a camera). Must outlive the loop.
    void setVideo(const VideoClock *video) { m_video.store(video); }
    /// Thread-safe: the console display's redraws (the GUI thread's heartbeat); set,
    /// teleoperation holds (and is not engaged) while the display has not run for longer than
    /// teleop.video_hold_ms: the surgeon would steer by a frozen screen (HZ-028). Null: no display
    /// (headless runs, rigs). Must outlive the loop.
    void setDisplay(const VideoClock *display) { m_display.store(display); }
    /// The camera's health, shown with the links (the loop does not use it).
    void setCameraHealth(const LinkView &camera);

    /// Thread-safe operator requests (lock-free queue, never blocks). The decision comes with
    /// requestDecided (and is logged). Returns the request id, 0 when the queue was full.
    std::uint32_t request(core::Request request, const QString &origin = QStringLiteral("operator"));
    /// A planned move: validated (finite, mask, soft limits) now; refused moves never reach the
    /// loop. Returns the request id (see ControlSnapshot::lastMoveRequestId), 0 when refused.
    std::uint32_t requestMove(const MoveRequest &move, QString *error = nullptr,
                              const QString &origin = QStringLiteral("planner"));
    /// Homes the axes in \a mask (b0 q1, b1 q2, b2 q3, b3 the instrument's wrist; 0: all); the
    /// same guards as Request::Home.
    std::uint32_t requestHome(std::uint8_t mask, const QString &origin = QStringLiteral("operator"));
    void setMotionScale(double scale);
    /// Thread-safe: while set, EngageTeleop is refused with \a reason (a string literal, it is
    /// kept as a pointer); null lifts the block. Used for safety.require_self_test = block.
    void setTeleopBlock(const char *reason) { m_teleopBlock.store(reason); }
    /// Thread-safe: from the first cycle that sees it, nothing may start to move (Home, moves,
    /// EngageTeleop refused with \a reason, a string literal). Waits up to \a timeout for a
    /// whole cycle decided and carried out under the block and returns the state that cycle
    /// ended in: no motion starts after it until unblockMotion(). Empty: the loop did not run a
    /// cycle in time (the block is lifted again). For changes that must not race a motion
    /// starting, such as writing the PLC's parameters (HZ-038).
    std::optional<core::SystemState> blockMotion(const char *reason, std::chrono::milliseconds timeout);
    void unblockMotion();

    /// The latest state, with the links' details, built on the caller's thread.
    ControlSnapshot latest() const;
    /// The latest cycle snapshot as the cycle made it (plain data: no text is built, nothing is
    /// allocated); for publishers that run faster than the GUI (the DDS bridge).
    core::CycleSnapshot cycleSnapshot() const;
    /// The steady-clock time of the cycle snapshots' t = 0 (set by start()).
    std::chrono::steady_clock::time_point startTime() const;

    /// Remote control (docs/dds.md). The operator hands control to the remote side (the GUI's
    /// Remote toggle) or takes it back; refused (false) unless dds.accept_commands is on. The
    /// cycle revokes the grant by itself on the clutch, an E-stop or a fault. Thread-safe.
    bool setRemoteGrant(bool granted, const QString &origin = QStringLiteral("operator"));
    bool remoteGranted() const { return m_remoteGrant.load(); }
    /// The remote side's latest joint target [rad, m, m], stamped now. Thread-safe, lock-free
    /// for the loop (a sequence lock it reads without waiting); one writer at a time.
    void setRemoteTarget(const Eigen::Vector3d &q);
    LoopStats stats() const;
    const core::Kinematics &kinematics() const { return m_kin; }
    const Config &config() const { return m_config; }

    /// E-stop from anywhere: the ESTOP level is written at once on the caller's thread (the PLC
    /// client wakes its worker; the Pico gets STOP), then the loop latches the EStop state in its
    /// next cycle.
    void emergencyStop(const QString &origin);

    /// Counts heap allocations on the loop thread (tests and the benchmark install a counting
    /// operator new and set this hook; null: not counted).
    static void setAllocationCounter(std::uint64_t (*counter)());

signals:
    /// ≤ 60 Hz, from the reporter thread.
    void snapshotPublished(const sc::drivers::ControlSnapshot &snapshot);
    void requestDecided(sc::core::Request request, bool accepted, const QString &reason);
    void stateChanged(sc::core::SystemState from, sc::core::SystemState to, const QString &cause);

private:
    void run();
    void cycle(std::chrono::steady_clock::time_point now, double dt);
    void report();
    void logEvent(const core::CycleEvent &e);
    std::uint32_t enqueue(core::CycleRequest r);

    Config m_config;
    core::Kinematics m_kin;
    RobotLink *m_robot;
    WristLink *m_wrist;
    EventLog *m_log;

    std::atomic<InputSource *> m_input{nullptr};
    std::atomic<const VideoClock *> m_video{nullptr};
    std::atomic<const VideoClock *> m_display{nullptr};
    QMetaObject::Connection m_inputConnection;
    // A new input sample during teleoperation runs a cycle at once (between the scheduled ones):
    // Shared::wake() / waitUntil().
    std::atomic<bool> m_teleopActive{false};
    std::atomic<bool> m_running{false};
    std::thread m_thread;
    std::thread m_reporter;
    std::binary_semaphore m_reporterWake{0};
    std::atomic<double> m_motionScale{0.2};
    std::atomic<const char *> m_teleopBlock{nullptr};
    std::atomic<const char *> m_motionBlock{nullptr};
    std::atomic<std::uint64_t> m_motionBlockCycles{0}; ///< cycles decided under m_motionBlock since it was set
    std::atomic<core::SystemState> m_motionBlockState{core::SystemState::Disconnected}; ///< the state they ended in
    std::atomic<std::uint32_t> m_nextRequestId{1};
    std::atomic<bool> m_remoteGrant{false};
    std::atomic<std::uint64_t> m_remoteGrantEpoch{0}; ///< counts grants: a target from before the grant is not used

    struct Shared;
    std::unique_ptr<Shared> m_shared;

    mutable std::mutex m_cameraMutex; ///< GUI side only
    LinkView m_camera;
};

} // namespace sc::drivers

Q_DECLARE_METATYPE(sc::drivers::ControlSnapshot)
