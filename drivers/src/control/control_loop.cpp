#include "sc/drivers/control_loop.h"

#include "sc/core/stats.h"

#include "sc/drivers/event_log.h"
#include "sc/drivers/pico_codec.h"
#include "sc/drivers/plc_icd.h"
#include "sc/drivers/realtime.h"

#include <QJsonObject>

#include <algorithm>
#include <cmath>

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

namespace sc::drivers {

namespace {

using Clock = std::chrono::steady_clock;

std::atomic<std::uint64_t (*)()> g_allocationCounter{nullptr};

core::CycleParams cycleParams(const Config &c)
{
    core::CycleParams p;
    p.teleop.motionScale = c.teleop.motionScale;
    p.teleop.maxTipSpeed = c.teleop.maxTipSpeed;
    p.teleop.maxWristRate = c.teleop.maxWristRate;
    p.teleop.gripRate = c.teleop.gripRate;
    p.teleop.slowdownZoneAngle = c.teleop.slowdownZoneAngle;
    p.teleop.slowdownZoneLength = c.teleop.slowdownZoneLength;
    for (std::size_t j = 0; j < 3; ++j)
        p.maxFollowingError[j] = c.robot.joints[j].maxFollowingError;
    p.clutchButton = c.input.clutchButton;
    p.gripButton = c.input.gripButton;
    p.estopButton = c.input.estopButton;
    p.staleInputS = c.teleop.staleInputMs / 1000.0;
    p.wristRequired = c.robot.activeTool == core::ToolKind::Instrument;
    p.refusalLimit = c.teleop.refusalLimit;
    p.videoHoldAgeS = c.teleop.videoHoldMs / 1000.0;
    p.robotHoldAgeS = std::max(0.030, 3.0 / std::max(1, c.plc.cycleHz)); // 3 read periods
    p.supervisor.homingTimeoutS = c.safety.homingTimeoutS;
    p.remoteGrantIdleS = c.dds.grantIdleS;
    return p;
}

core::LinkState inputLinkState(InputLinkState s)
{
    switch (s) {
    case InputLinkState::Connected: return core::LinkState::Up;
    case InputLinkState::Connecting: return core::LinkState::Connecting;
    case InputLinkState::Disconnected: return core::LinkState::Down;
    }
    return core::LinkState::Down;
}

QString axisList(std::uint8_t bits, const char *const *names, int count)
{
    QStringList out;
    for (int j = 0; j < count; ++j)
        if (bits & (1u << j))
            out << QLatin1String(names[j]);
    return out.join(QStringLiteral(", "));
}

QString originOf(const core::OriginText &o)
{
    return o.empty() ? QStringLiteral("supervisor") : QString::fromUtf8(o.c_str());
}

} // namespace

struct ControlLoop::Shared {
    MpmcQueue<core::CycleRequest, 64> requests;
    SpscRing<core::CycleEvent, 1024> events;
    std::atomic<std::uint64_t> requestsDropped{0};
    std::atomic<std::uint64_t> eventsDropped{0};
    std::atomic<bool> wakePending{false};
    std::atomic<bool> reporterPending{false};
    /// Wakes the loop between its deadlines (a new input sample, an E-stop): a write never
    /// blocks the waker and takes no lock; the loop waits on it with ppoll until its deadline
    /// (precise to the scheduler, unlike a timed semaphore wait).
    int wakeFd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    ~Shared()
    {
        if (wakeFd >= 0)
            ::close(wakeFd);
    }
    void wake()
    {
        if (!wakePending.exchange(true)) {
            const std::uint64_t one = 1;
            [[maybe_unused]] const auto n = ::write(wakeFd, &one, sizeof one);
        }
    }
    /// Waits until \a deadline or a wake; true when woken.
    bool waitUntil(std::chrono::steady_clock::time_point deadline)
    {
        const auto left = deadline - std::chrono::steady_clock::now();
        timespec ts{};
        if (left > std::chrono::steady_clock::duration::zero()) {
            const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(left).count();
            ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
            ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
        }
        pollfd p{wakeFd, POLLIN, 0};
        const int rc = ::ppoll(&p, 1, &ts, nullptr);
        wakePending.store(false);
        if (rc > 0 && (p.revents & POLLIN)) {
            std::uint64_t count = 0;
            [[maybe_unused]] const auto n = ::read(wakeFd, &count, sizeof count);
            return true;
        }
        return false;
    }

    /// The remote servo target: a sequence lock (odd: being written). The loop reads it without
    /// waiting (a few tries, else the previous value); the writers serialise on remoteWriter.
    std::atomic<std::uint64_t> remoteSeq{0};
    std::array<std::atomic<double>, 3> remoteQ{};
    std::atomic<std::int64_t> remoteAtNs{0};      ///< steady clock [ns]
    std::atomic<std::uint64_t> remoteEpoch{0};    ///< the grant it was written under
    std::mutex remoteWriter;
    // Loop thread only: the last consistent read.
    Eigen::Vector3d remoteLastQ = Eigen::Vector3d::Zero();
    std::int64_t remoteLastAtNs = 0;
    std::uint64_t remoteLastEpoch = 0;

    // Published by the loop with try-lock; read by latest() on any thread.
    mutable std::mutex snapMutex;
    core::CycleSnapshot snap;
    LoopStats stats;
    std::uint32_t lastMoveWireId = 0, lastMoveWireRequestId = 0;

    // Loop thread only.
    std::unique_ptr<core::ControlCycle> cycle;
    core::CycleOutputs out;
    std::array<core::CycleRequest, core::kMaxRequestsPerCycle> requestBuffer{};
    core::StaticVector<core::CommandOutcome, 64> outcomes;     // for this cycle
    core::StaticVector<core::CommandOutcome, 64> nextOutcomes; // results of this cycle's ops
    Clock::time_point start{};
    std::array<double, 512> periods{};
    std::array<double, 512> scratch{};
    std::size_t periodCount = 0;
    LoopStats local;
    std::uint32_t moveWireId = 0, moveWireRequestId = 0;
    RealtimeResult realtime;
};

void ControlLoop::setAllocationCounter(std::uint64_t (*counter)())
{
    g_allocationCounter.store(counter);
}

QString describeFault(const core::FaultInfo &f, const core::ReasonText &detail)
{
    static constexpr const char *kJoints[] = {"q1", "q2", "q3"};
    static constexpr const char *kWrist[] = {"roll", "pitch", "yaw", "grip"};
    const QString hint = QString::fromLatin1(core::clearHint(f.reason));
    switch (f.reason) {
    case core::FaultReason::None: return {};
    case core::FaultReason::PlcFault: {
        QString what = QStringLiteral("PLC: %1").arg(icd::describe(static_cast<icd::FaultCode>(f.plcFaultCode)));
        if (f.axes)
            what += QStringLiteral(" on %1").arg(axisList(f.axes, kJoints, 3));
        return QStringLiteral("%1 — axes stopped; %2").arg(what, hint);
    }
    case core::FaultReason::PicoFault: {
        QString what = QStringLiteral("instrument: %1")
                           .arg(f.wristFlags & pico::kFlagOvercurrent ? QStringLiteral("overcurrent")
                                : f.wristFlags & pico::kFlagWatchdog  ? QStringLiteral("watchdog (no command answered for 250 ms)")
                                                                      : QStringLiteral("fault"));
        if (f.wristAxes)
            what += QStringLiteral(" on %1").arg(axisList(f.wristAxes, kWrist, 4));
        return QStringLiteral("%1 — motors stopped; DISABLE then ENABLE to clear (Reset fault, then Enable)").arg(what);
    }
    case core::FaultReason::HomingTimeout: {
        // Which axis is still homing names which home sensor to check (AXIS_BUSY at the time-out).
        QStringList where;
        if (f.axes & core::kHomeRobot)
            where << axisList(static_cast<std::uint8_t>(f.axes & core::kHomeRobot), kJoints, 3);
        if (f.axes & core::kHomeWrist)
            where << QStringLiteral("the instrument's wrist");
        const QString limit = QString::number(f.limitS, 'g', 4);
        if (where.isEmpty())
            return QStringLiteral("homing took longer than %1 s — axes stopped; %2").arg(limit, hint);
        return QStringLiteral("homing took longer than %1 s (still homing: %2) — axes stopped; check the home sensor of %3, "
                              "then Reset fault and home again")
            .arg(limit, where.join(QStringLiteral(", ")), where.join(QStringLiteral(" and ")));
    }
    case core::FaultReason::MoveTimeout:
        return QStringLiteral("move took longer than %1 s (planned × %2 + %3 s)%4 — axes stopped; %5")
            .arg(QString::number(f.limitS, 'f', 1), QString::number(core::Supervisor::kMoveTimeFactor),
                 QString::number(core::Supervisor::kMoveTimeMarginS),
                 f.axes ? QStringLiteral(", still moving: ") + axisList(f.axes, kJoints, 3) : QString(), hint);
    case core::FaultReason::FollowingError:
        return QStringLiteral("following error beyond the configured limit%1 — axes stopped; %2")
            .arg(f.axes ? QStringLiteral(" on ") + axisList(f.axes, kJoints, 3) : QString(), hint);
    default: break;
    }
    QString text = QString::fromLatin1(core::describe(f.reason));
    if (!detail.empty())
        text += QStringLiteral(": ") + QString::fromUtf8(detail.c_str());
    return text;
}

ControlLoop::ControlLoop(const Config &config, RobotLink *robot, WristLink *wrist, EventLog *log, QObject *parent)
    : QObject(parent), m_config(config), m_kin(config.robot), m_robot(robot),
      m_wrist(config.robot.activeTool == core::ToolKind::Instrument ? wrist : nullptr), m_log(log),
      m_shared(std::make_unique<Shared>())
{
    qRegisterMetaType<sc::drivers::ControlSnapshot>();
    qRegisterMetaType<sc::core::Request>();
    qRegisterMetaType<sc::core::SystemState>();
    m_motionScale = config.teleop.motionScale;
    m_shared->cycle = std::make_unique<core::ControlCycle>(m_kin, cycleParams(config));
    m_shared->snap = m_shared->cycle->snapshot();
}

ControlLoop::~ControlLoop()
{
    QObject::disconnect(m_inputConnection);
    stop();
}

void ControlLoop::start()
{
    if (m_running.exchange(true))
        return;
    m_shared->start = Clock::now();
    m_thread = std::thread([this] { run(); });
    m_reporter = std::thread([this] { report(); });
}

void ControlLoop::carryFault(const core::FaultInfo &fault)
{
    if (m_running.load())
        return;
    m_shared->cycle->carryFault(fault);
    m_shared->snap = m_shared->cycle->snapshot();
}

std::optional<core::SystemState> ControlLoop::blockMotion(const char *reason, std::chrono::milliseconds timeout)
{
    m_motionBlockCycles.store(0);
    m_motionBlock.store(reason);
    const auto deadline = Clock::now() + timeout;
    // A cycle counts only if it read the block before deciding (a cycle running when it was set
    // may have read its inputs before): every decision of it was under the block, and every
    // earlier cycle's commands were carried out before it.
    while (m_motionBlockCycles.load(std::memory_order_acquire) < 1) {
        if (!m_running.load() || Clock::now() > deadline) {
            unblockMotion();
            return std::nullopt;
        }
        std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    return m_motionBlockState.load();
}

void ControlLoop::unblockMotion()
{
    m_motionBlock.store(nullptr);
}

void ControlLoop::stop()
{
    if (!m_running.exchange(false))
        return;
    m_shared->wake();
    if (m_thread.joinable())
        m_thread.join();
    // A binary semaphore may not be released twice: the same pending flag as the loop's wakes.
    if (!m_shared->reporterPending.exchange(true))
        m_reporterWake.release();
    if (m_reporter.joinable())
        m_reporter.join();
}

void ControlLoop::setInput(InputSource *input)
{
    QObject::disconnect(m_inputConnection);
    m_input.store(input);
    if (input) {
        // Direct: runs on the input's thread and only wakes the loop (never waits).
        m_inputConnection = connect(input, &InputSource::sampleReceived, input, [this](const InputSample &) {
            if (m_teleopActive.load())
                m_shared->wake();
        }, Qt::DirectConnection);
    }
}

void ControlLoop::setCameraHealth(const LinkView &camera)
{
    std::lock_guard lock(m_cameraMutex);
    m_camera = camera;
}

std::uint32_t ControlLoop::enqueue(core::CycleRequest r)
{
    r.id = m_nextRequestId.fetch_add(1);
    if (!m_shared->requests.push(r)) {
        m_shared->requestsDropped.fetch_add(1);
        if (m_log)
            m_log->log(EventKind::Operator, QString::fromUtf8(r.origin.c_str()),
                       QStringLiteral("%1 refused: the request queue is full").arg(QString::fromLatin1(core::describe(r.request))));
        return 0;
    }
    return r.id;
}

std::uint32_t ControlLoop::request(core::Request r, const QString &origin)
{
    if (r == core::Request::EStop) {
        emergencyStop(origin);
        return 0;
    }
    core::CycleRequest q;
    q.request = r;
    q.origin.assign(origin.toStdString());
    return enqueue(q);
}

void ControlLoop::emergencyStop(const QString &origin)
{
    // Straight to the wire on the caller's thread: the PLC client writes ESTOP at once, the Pico
    // gets STOP; the loop then latches the EStop state in its next cycle (also from the PLC's
    // ESTOP status, should the request queue be full).
    if (m_robot) {
        core::RobotOp op;
        op.kind = core::RobotOpKind::SetEstop;
        op.level = true;
        if (const LinkResult r = m_robot->execute(op); !r.ok && m_log)
            m_log->log(EventKind::Fault, QStringLiteral("plc"), QStringLiteral("ESTOP level not written: %1").arg(QString::fromUtf8(r.reason.c_str())));
    }
    if (m_wrist) {
        core::WristOp op;
        op.kind = core::WristOpKind::Stop;
        if (const LinkResult r = m_wrist->execute(op); !r.ok && m_log)
            m_log->log(EventKind::Fault, QStringLiteral("pico"), QStringLiteral("STOP not sent: %1").arg(QString::fromUtf8(r.reason.c_str())));
    }
    core::CycleRequest q;
    q.request = core::Request::EStop;
    q.origin.assign(origin.toStdString());
    enqueue(q);
    m_shared->wake();
}

std::uint32_t ControlLoop::requestMove(const MoveRequest &move, QString *error, const QString &origin)
{
    auto fail = [&](const QString &why) -> std::uint32_t {
        if (error)
            *error = why;
        if (m_log)
            m_log->log(EventKind::Operator, origin, QStringLiteral("move refused: ") + why);
        return 0;
    };
    if (!move.target.allFinite())
        return fail(QStringLiteral("target is not finite"));
    if (move.mask == 0 || move.mask > 7)
        return fail(QStringLiteral("axis mask must be 1..7"));
    int joint = -1;
    if (!m_kin.withinLimits(move.target, core::LimitSet::Soft, &joint))
        return fail(QStringLiteral("q%1 target outside its soft limits").arg(joint + 1));
    core::CycleRequest q;
    q.request = core::Request::StartMove;
    q.origin.assign(origin.toStdString());
    q.move = move;
    const std::uint32_t id = enqueue(q);
    if (!id)
        return fail(QStringLiteral("the request queue is full"));
    return id;
}

std::uint32_t ControlLoop::requestHome(std::uint8_t mask, const QString &origin)
{
    core::CycleRequest q;
    q.request = core::Request::Home;
    q.origin.assign(origin.toStdString());
    q.homeMask = (mask & core::kHomeAll) ? static_cast<std::uint8_t>(mask & core::kHomeAll) : core::kHomeAll;
    return enqueue(q);
}

void ControlLoop::setMotionScale(double scale)
{
    if (std::isfinite(scale))
        m_motionScale = std::clamp(scale, 0.05, 1.0);
}

bool ControlLoop::setRemoteGrant(bool granted, const QString &origin)
{
    if (granted && !m_config.dds.acceptCommands) {
        if (m_log)
            m_log->log(EventKind::Operator, origin, QStringLiteral("remote control refused: dds.accept_commands is off"));
        return false;
    }
    if (granted)
        m_remoteGrantEpoch.fetch_add(1);
    const bool was = m_remoteGrant.exchange(granted);
    if (was != granted && m_log)
        m_log->log(EventKind::Operator, origin,
                   granted ? QStringLiteral("remote control granted: DDS commands (servo_jp, servo_cp, state_command) accepted")
                           : QStringLiteral("remote control withdrawn: DDS commands refused (except estop)"));
    m_shared->wake();
    return true;
}

void ControlLoop::setRemoteTarget(const Eigen::Vector3d &q)
{
    Shared &sh = *m_shared;
    std::lock_guard lock(sh.remoteWriter); // writers only; the loop never takes it
    const auto now = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
    sh.remoteSeq.fetch_add(1, std::memory_order_acq_rel); // odd: writing
    for (int j = 0; j < 3; ++j)
        sh.remoteQ[static_cast<std::size_t>(j)].store(q[j], std::memory_order_relaxed);
    sh.remoteAtNs.store(now, std::memory_order_relaxed);
    sh.remoteEpoch.store(m_remoteGrantEpoch.load(), std::memory_order_relaxed);
    sh.remoteSeq.fetch_add(1, std::memory_order_release); // even: done
}

core::CycleSnapshot ControlLoop::cycleSnapshot() const
{
    std::lock_guard lock(m_shared->snapMutex);
    return m_shared->snap;
}

std::chrono::steady_clock::time_point ControlLoop::startTime() const
{
    return m_shared->start;
}

LoopStats ControlLoop::stats() const
{
    std::lock_guard lock(m_shared->snapMutex);
    LoopStats s = m_shared->stats;
    s.requestsDropped = m_shared->requestsDropped.load();
    s.eventsDropped = m_shared->eventsDropped.load();
    return s;
}

ControlSnapshot ControlLoop::latest() const
{
    core::CycleSnapshot c;
    LoopStats st;
    std::uint32_t wireId = 0, wireRequest = 0;
    {
        std::lock_guard lock(m_shared->snapMutex);
        c = m_shared->snap;
        st = m_shared->stats;
        wireId = m_shared->lastMoveWireId;
        wireRequest = m_shared->lastMoveWireRequestId;
    }
    ControlSnapshot w;
    w.time = m_shared->start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(c.t));
    w.state = c.state;
    w.fault = c.fault;
    w.tool = m_config.robot.activeTool;
    const LinkDetail robot = m_robot ? m_robot->detail() : LinkDetail{};
    w.faultText = describeFault(c.fault, c.faultDetail);
    w.clearHint = QString::fromLatin1(core::clearHint(c.fault.reason));
    w.lastRefusal = QString::fromUtf8(c.lastRefusal.c_str());

    w.plc = LinkView{c.robot.link, robot.reason, robot.rttMs, c.robot.valid ? c.robot.ageS * 1000.0 : 0.0};
    if (m_wrist) {
        const LinkDetail d = m_wrist->detail();
        w.pico = LinkView{c.wrist.link, d.reason, d.rttMs, c.wrist.hasTelemetry ? c.wrist.telemetryAgeS * 1000.0 : 0.0};
    } else {
        w.pico = LinkView{LinkHealth::Unused, QStringLiteral("endoscope profile"), 0, 0};
    }
    if (InputSource *input = m_input.load())
        w.inputLink = LinkView{c.input.link, input->name(), 0.0, c.input.ageS * 1000.0};
    else
        w.inputLink = LinkView{LinkHealth::Down, QStringLiteral("no input device"), 0, 0};
    {
        std::lock_guard lock(m_cameraMutex);
        w.camera = m_camera;
    }

    const core::RobotLinkStatus &r = c.robot;
    w.plcStatus = r.statusBits;
    w.plcFaultCode = r.faultCode;
    w.homedMask = r.axisHomed;
    w.limitSwitches = r.limitSwitch;
    w.homeSensors = r.homeSensor;
    w.busyMask = r.axisBusy;
    w.axisFaultMask = r.axisFault;
    w.plcTimeMs = r.deviceTimeMs;
    w.plcRegisters = r.registers;
    w.measuredQ = r.actual;
    w.measuredQd = r.actualVelocity;
    w.setpointQ = r.setpoint;
    w.setpointQd = r.setpointVelocity;
    w.setpointQdd = r.setpointAcceleration;
    w.targetQ = c.targetQ;
    w.tip = c.tip;
    w.tipValid = c.tipValid;
    w.insertion = c.insertion;

    w.wristMeasured = c.wrist.position;
    w.wristTarget = c.wristTarget;
    w.wristCurrentMa = c.wrist.currentMa;
    w.picoFlags = c.wrist.flagBits;
    w.picoAxisFaults = c.wrist.axisFaults;

    w.input.axes = c.input.axes;
    w.input.buttons = c.input.buttons;
    w.input.time = w.time - std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(c.input.ageS));
    w.clutch = c.clutch;
    w.inputStale = c.inputStale;
    w.nearLimits = c.nearLimits;
    w.nearLimitText = *c.holdReason ? QString::fromLatin1(c.holdReason) : QString::fromLatin1(core::describeNearLimit(c.nearLimits));
    w.holdReason = QString::fromLatin1(c.holdReason);
    w.slowdown = c.slowdown;
    w.motionScale = c.motionScale;

    w.cycles = c.cycles;
    w.periodP50Us = st.periodP50Us;
    w.periodP99Us = st.periodP99Us;
    w.jitterP99Us = st.jitterP99Us;
    w.realtime = st.realtime;
    w.lastMoveRequestId = c.lastMoveRequestId;
    w.lastMoveWireId = wireId;
    w.lastMoveWireRequestId = wireRequest;
    w.commandFailures = c.commandFailures;
    w.eventsDropped = m_shared->eventsDropped.load();
    w.remoteGranted = c.remoteGranted;
    w.remoteDriving = c.remoteDriving;
    return w;
}

void ControlLoop::run()
{
    Shared &sh = *m_shared;
    sh.realtime = makeThreadRealtime(kLoopPriority);
    sh.local.realtime = sh.realtime.scheduling;
    sh.local.memoryLocked = sh.realtime.memoryLocked;
    const auto period = std::chrono::nanoseconds(1'000'000'000LL / std::clamp(m_config.teleop.loopHz, 1, 1000));
    auto deadline = Clock::now();
    auto last = deadline;
    auto lastScheduled = deadline;
    deadline += period;
    while (m_running.load()) {
        const bool woken = sh.waitUntil(deadline);
        if (!m_running.load())
            break;
        const auto now = Clock::now();
        const double dt = std::chrono::duration<double>(now - last).count();
        last = now;
        if (woken && now < deadline) {
            cycle(now, std::clamp(dt, 1e-5, 0.05)); // an extra cycle for a new input sample or an E-stop
            continue;
        }
        sh.periods[sh.periodCount++ % sh.periods.size()] = std::chrono::duration<double, std::micro>(now - lastScheduled).count();
        lastScheduled = now;
        deadline += period;
        cycle(now, std::clamp(dt, 1e-5, 0.05));
        if (now - deadline > 10 * period)
            deadline = now; // fell far behind (debugger, suspend): restart the schedule
    }
    // Leaving: nothing may stay in motion because the console stopped.
    if (m_robot) {
        core::RobotOp op;
        op.kind = core::RobotOpKind::StopStreaming;
        (void)m_robot->execute(op); // a level: never refused
    }
}

void ControlLoop::cycle(Clock::time_point now, double dt)
{
    Shared &sh = *m_shared;
    std::uint64_t (*counter)() = g_allocationCounter.load(std::memory_order_relaxed);
    const std::uint64_t allocationsBefore = counter ? counter() : 0;

    // --- gather ---------------------------------------------------------------------------
    core::CycleInputs in;
    in.t = std::chrono::duration<double>(now - sh.start).count();
    in.dt = dt;
    in.robot = m_robot ? m_robot->status(now) : core::RobotLinkStatus{};
    if (m_wrist)
        in.wrist = m_wrist->status(now);
    if (InputSource *input = m_input.load()) {
        const InputSample raw = input->latest();
        const InputSample shaped = applyInputSettings(raw, m_config.input);
        in.input.link = inputLinkState(input->state());
        in.input.axes = shaped.axes;
        in.input.buttons = raw.buttons;
        in.input.ageS = std::chrono::duration<double>(now - raw.time).count();
        in.input.rawNeutral = raw.isNeutral();
        in.input.ageFromLiveSource = raw.liveSource;
        for (double a : raw.axes)
            in.input.nonFinite = in.input.nonFinite || !std::isfinite(a);
    }
    if (const VideoClock *video = m_video.load()) {
        in.video.required = true;
        in.video.frameAgeS = video->ageS(now);
    }
    if (const VideoClock *display = m_display.load()) {
        in.video.displayRequired = true;
        in.video.displayAgeS = display->ageS(now);
    }
    in.motionScale = m_motionScale.load();
    in.teleopBlockedReason = m_teleopBlock.load();
    in.motionBlockedReason = m_motionBlock.load();
    in.remote.granted = m_remoteGrant.load();
    if (in.remote.granted) {
        // Sequence lock: a consistent copy, or the previous one (never waits on the writer).
        for (int attempt = 0; attempt < 4; ++attempt) {
            const std::uint64_t s0 = sh.remoteSeq.load(std::memory_order_acquire);
            if (s0 & 1u)
                continue;
            Eigen::Vector3d q;
            for (int j = 0; j < 3; ++j)
                q[j] = sh.remoteQ[static_cast<std::size_t>(j)].load(std::memory_order_relaxed);
            const std::int64_t at = sh.remoteAtNs.load(std::memory_order_relaxed);
            const std::uint64_t epoch = sh.remoteEpoch.load(std::memory_order_relaxed);
            std::atomic_thread_fence(std::memory_order_acquire);
            if (sh.remoteSeq.load(std::memory_order_relaxed) == s0) {
                sh.remoteLastQ = q;
                sh.remoteLastAtNs = at;
                sh.remoteLastEpoch = epoch;
                break;
            }
        }
        // Only a target sent under the present grant counts (not one left from an earlier one).
        in.remote.hasTarget = sh.remoteLastAtNs != 0 && sh.remoteLastEpoch == m_remoteGrantEpoch.load();
        in.remote.targetQ = sh.remoteLastQ;
        in.remote.ageS = static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(now.time_since_epoch()).count()
                                             - sh.remoteLastAtNs) * 1e-9;
    }

    std::size_t nRequests = 0;
    while (nRequests < sh.requestBuffer.size() && sh.requests.pop(sh.requestBuffer[nRequests]))
        ++nRequests;
    in.requests = std::span<const core::CycleRequest>(sh.requestBuffer.data(), nRequests);

    sh.outcomes.clear();
    for (const core::CommandOutcome &o : sh.nextOutcomes)
        sh.outcomes.push(o);
    sh.nextOutcomes.clear();
    core::CommandOutcome o;
    while (sh.outcomes.size() < sh.outcomes.capacity() && m_robot && m_robot->nextOutcome(o))
        sh.outcomes.push(o);
    while (sh.outcomes.size() < sh.outcomes.capacity() && m_wrist && m_wrist->nextOutcome(o))
        sh.outcomes.push(o);
    in.outcomes = sh.outcomes.span();

    // --- decide ---------------------------------------------------------------------------
    sh.cycle->step(in, sh.out);

    // --- act: every result is checked and goes back into the next cycle --------------------
    for (const core::RobotOp &op : sh.out.robot) {
        if (!m_robot)
            break;
        const LinkResult r = m_robot->execute(op);
        const bool streamed = op.kind == core::RobotOpKind::StreamTarget;
        if (r.ok && op.kind == core::RobotOpKind::Move) {
            sh.moveWireId = r.id;
            sh.moveWireRequestId = op.requestId;
        }
        if (!r.ok || streamed) {
            core::CommandOutcome x;
            x.robotOp = op.kind;
            x.ok = r.ok;
            x.code = r.code;
            x.requestId = op.requestId;
            x.reason = r.reason;
            sh.nextOutcomes.push(x);
        }
    }
    for (const core::WristOp &op : sh.out.wrist) {
        if (!m_wrist)
            break;
        const LinkResult r = m_wrist->execute(op);
        // Only refusals here: the Pico's own answers (OK or ERR) come back through nextOutcome(),
        // so a queued SET does not count as accepted before the Pico said so.
        if (!r.ok) {
            core::CommandOutcome x;
            x.wrist = true;
            x.wristOp = op.kind;
            x.ok = r.ok;
            x.code = r.code;
            x.reason = r.reason;
            sh.nextOutcomes.push(x);
        }
    }
    const core::CycleSnapshot &snap = sh.cycle->snapshot();
    m_teleopActive = snap.state == core::SystemState::Teleoperation;
    if (in.motionBlockedReason && in.motionBlockedReason == m_motionBlock.load()) {
        // Decided and carried out under the block: its state is the one a blocker may rely on.
        m_motionBlockState.store(snap.state);
        m_motionBlockCycles.fetch_add(1, std::memory_order_release);
    }
    if (*snap.remoteRevoked)
        m_remoteGrant.store(false); // the cycle's Notice event says why

    // --- report: events to the reporter thread, the snapshot to whoever reads it -----------
    for (const core::CycleEvent &e : sh.out.events)
        if (!sh.events.push(e))
            sh.eventsDropped.fetch_add(1, std::memory_order_relaxed);
    if (!sh.out.events.empty() && !sh.reporterPending.exchange(true))
        m_reporterWake.release();

    ++sh.local.cycles;
    if (sh.local.cycles % 64 == 0) {
        const std::size_t n = std::min(sh.periodCount, sh.periods.size());
        std::copy_n(sh.periods.begin(), n, sh.scratch.begin());
        sh.local.periodP50Us = core::percentileInPlace(std::span<double>(sh.scratch.data(), n), 0.5);
        std::copy_n(sh.periods.begin(), n, sh.scratch.begin());
        sh.local.periodP99Us = core::percentileInPlace(std::span<double>(sh.scratch.data(), n), 0.99);
        const double nominal = 1e6 / std::clamp(m_config.teleop.loopHz, 1, 1000);
        for (std::size_t i = 0; i < n; ++i)
            sh.scratch[i] = std::abs(sh.periods[i] - nominal);
        sh.local.jitterP99Us = core::percentileInPlace(std::span<double>(sh.scratch.data(), n), 0.99);
    }
    sh.local.outputOverflow = snap.eventOverflow;
    if (counter)
        sh.local.allocations += counter() - allocationsBefore;
    if (std::unique_lock lock(sh.snapMutex, std::try_to_lock); lock.owns_lock()) {
        sh.snap = snap;
        sh.stats = sh.local;
        sh.lastMoveWireId = sh.moveWireId;
        sh.lastMoveWireRequestId = sh.moveWireRequestId;
    }
}

void ControlLoop::logEvent(const core::CycleEvent &e)
{
    const QString text = QString::fromUtf8(e.text);
    // The event's own instant (the cycle's time), not the reporter's, which writes it up to a
    // reporter period later: the replay puts markers on frames by this time (docs/replay.md).
    const auto when = m_shared->start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(e.t));
    switch (e.kind) {
    case core::CycleEventKind::Transition: {
        const QString from = QString::fromLatin1(core::describe(e.from));
        const QString to = QString::fromLatin1(core::describe(e.to));
        QString cause = text;
        if (e.to == core::SystemState::Fault)
            cause = describeFault(e.faultInfo, e.detail); // the status panel's words
        else if (!e.detail.empty())
            cause += QStringLiteral(": ") + QString::fromUtf8(e.detail.c_str());
        if (m_log)
            m_log->logAt(when, e.to == core::SystemState::Fault ? EventKind::Fault : EventKind::Transition, QStringLiteral("supervisor"),
                       QStringLiteral("%1 → %2: %3").arg(from, to, cause),
                       QJsonObject{{QStringLiteral("from"), from}, {QStringLiteral("to"), to}, {QStringLiteral("cause"), cause},
                                   {QStringLiteral("t"), e.t}});
        emit stateChanged(e.from, e.to, cause);
        break;
    }
    case core::CycleEventKind::RequestDecided: {
        const QString origin = originOf(e.origin);
        const QString what = QStringLiteral("%1 by %2").arg(QString::fromLatin1(core::describe(e.request)), origin);
        if (m_log)
            m_log->logAt(when, EventKind::Operator, origin,
                       QStringLiteral("%1: %2").arg(what, e.accepted ? QStringLiteral("accepted") : QStringLiteral("refused, ") + text),
                       QJsonObject{{QStringLiteral("request_id"), static_cast<qint64>(e.requestId)}, {QStringLiteral("t"), e.t}});
        emit requestDecided(e.request, e.accepted, text);
        break;
    }
    case core::CycleEventKind::CommandSent:
        if (m_log)
            m_log->logAt(when, EventKind::Command, QStringLiteral("control"),
                       QStringLiteral("%1 (%2%3)").arg(QString::fromLatin1(core::describe(e.command)), text,
                                                       e.origin.empty() ? QString() : QStringLiteral(" by ") + originOf(e.origin)),
                       QJsonObject{{QStringLiteral("t"), e.t}});
        break;
    case core::CycleEventKind::CommandFailed:
        if (m_log)
            m_log->logAt(when, EventKind::Command, e.wrist ? QStringLiteral("pico") : QStringLiteral("plc"),
                       QStringLiteral("%1 refused: %2").arg(text, QString::fromUtf8(e.detail.c_str())),
                       QJsonObject{{QStringLiteral("t"), e.t}});
        break;
    case core::CycleEventKind::Notice:
        if (m_log)
            m_log->logAt(when, EventKind::Info, QStringLiteral("control"),
                       e.detail.empty() ? text : QStringLiteral("%1: %2").arg(text, QString::fromUtf8(e.detail.c_str())));
        break;
    }
}

void ControlLoop::report()
{
    // The loop's voice: writes its events into the event log (file I/O happens here, never on
    // the loop thread), emits the Qt signals and publishes the snapshot at ≤ 60 Hz.
    Shared &sh = *m_shared;
    bool toldRealtime = false;
    std::uint64_t toldDropped = 0, toldOverflow = 0;
    auto lastPublish = Clock::now();
    auto drain = [&] {
        core::CycleEvent e;
        while (sh.events.pop(e))
            logEvent(e);
    };
    while (m_running.load()) {
        m_reporterWake.try_acquire_for(std::chrono::milliseconds(16));
        sh.reporterPending.store(false);
        drain();
        const LoopStats st = stats();
        if (!toldRealtime && st.cycles > 0) {
            toldRealtime = true;
            if (m_log)
                m_log->log(EventKind::Info, QStringLiteral("control"), QString::fromUtf8(sh.realtime.describe().c_str()),
                           QJsonObject{{QStringLiteral("sched_fifo"), sh.realtime.scheduling},
                                       {QStringLiteral("mlockall"), sh.realtime.memoryLocked},
                                       {QStringLiteral("loop_hz"), m_config.teleop.loopHz}});
        }
        if (st.eventsDropped != toldDropped) {
            if (m_log)
                m_log->log(EventKind::Fault, QStringLiteral("control"),
                           QStringLiteral("%1 loop events were lost: the event writer fell behind").arg(st.eventsDropped - toldDropped));
            toldDropped = st.eventsDropped;
        }
        if (st.outputOverflow != toldOverflow) {
            if (m_log)
                m_log->log(EventKind::Fault, QStringLiteral("control"),
                           QStringLiteral("%1 loop events or commands did not fit a cycle").arg(st.outputOverflow - toldOverflow));
            toldOverflow = st.outputOverflow;
        }
        const auto now = Clock::now();
        if (now - lastPublish >= std::chrono::microseconds(16'600)) {
            lastPublish = now;
            emit snapshotPublished(latest());
        }
    }
    drain();
}

} // namespace sc::drivers
