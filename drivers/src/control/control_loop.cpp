#include "sc/drivers/control_loop.h"

#include "sc/drivers/event_log.h"
#include "sc/drivers/pico_client.h"
#include "sc/drivers/plc_client.h"

#include "sc/core/stats.h"

#include <QJsonArray>

#include <algorithm>
#include <cmath>

namespace sc::drivers {

namespace {

using Clock = std::chrono::steady_clock;

double msBetween(Clock::time_point a, Clock::time_point b)
{
    return std::chrono::duration<double, std::milli>(b - a).count();
}

core::TeleopParams teleopParams(const Config &c)
{
    core::TeleopParams p;
    p.motionScale = c.teleop.motionScale;
    p.maxTipSpeed = c.teleop.maxTipSpeed;
    p.maxWristRate = c.teleop.maxWristRate;
    p.gripRate = c.teleop.gripRate;
    p.slowdownZoneAngle = c.teleop.slowdownZoneAngle;
    p.slowdownZoneLength = c.teleop.slowdownZoneLength;
    return p;
}

bool finite(const Eigen::Vector3d &v)
{
    return v.allFinite();
}

} // namespace

const char *toString(LinkHealth h)
{
    switch (h) {
    case LinkHealth::Unused: return "not used";
    case LinkHealth::Down: return "down";
    case LinkHealth::Connecting: return "connecting";
    case LinkHealth::Up: return "up";
    case LinkHealth::Lost: return "lost";
    }
    return "?";
}

ControlLoop::ControlLoop(const Config &config, PlcClient *plc, PicoClient *pico, EventLog *log, QObject *parent)
    : QObject(parent), m_config(config), m_kin(config.robot), m_teleop(m_kin, teleopParams(config)), m_plc(plc),
      m_pico(config.robot.activeTool == core::ToolKind::Instrument ? pico : nullptr), m_log(log)
{
    qRegisterMetaType<sc::drivers::ControlSnapshot>();
    qRegisterMetaType<sc::core::Request>();
    qRegisterMetaType<sc::core::SystemState>();
    m_motionScale = config.teleop.motionScale;
    m_periods.assign(512, 0.0);
    m_work.tool = config.robot.activeTool;
    m_work.motionScale = config.teleop.motionScale;
    m_snapshot = m_work;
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
    m_start = Clock::now();
    m_thread = std::thread([this] { run(); });
}

void ControlLoop::stop()
{
    if (!m_running.exchange(false))
        return;
    if (m_thread.joinable())
        m_thread.join();
}

void ControlLoop::setInput(InputSource *input)
{
    QObject::disconnect(m_inputConnection);
    m_input.store(input);
    if (input) {
        // Direct: runs on the input's thread and only wakes the loop.
        m_inputConnection = connect(input, &InputSource::sampleReceived, input, [this](const InputSample &) {
            if (!m_teleopActive.load())
                return;
            {
                std::lock_guard lock(m_wakeMutex);
                m_inputPending = true;
            }
            m_wakeCv.notify_one();
        }, Qt::DirectConnection);
    }
}

void ControlLoop::setCameraHealth(const LinkView &camera)
{
    std::lock_guard lock(m_snapshotMutex);
    m_camera = camera;
}

void ControlLoop::request(core::Request r, const QString &origin)
{
    if (r == core::Request::EStop) {
        emergencyStop(origin);
        return;
    }
    std::lock_guard lock(m_requestMutex);
    m_requests.push_back({r, origin});
}

void ControlLoop::emergencyStop(const QString &origin)
{
    // Straight to the wire: the PLC client writes ESTOP at once, the Pico gets STOP; the loop then
    // latches the EStop state in its next cycle.
    if (m_plc)
        m_plc->setEstop(true);
    if (m_pico)
        m_pico->stop();
    std::lock_guard lock(m_requestMutex);
    m_requests.push_front({core::Request::EStop, origin});
}

bool ControlLoop::requestMove(const MoveRequest &move, QString *error)
{
    auto fail = [&](const QString &why) {
        if (error)
            *error = why;
        if (m_log)
            m_log->log(EventKind::Operator, QStringLiteral("control"), QStringLiteral("move refused: ") + why);
        return false;
    };
    if (!finite(move.target))
        return fail(QStringLiteral("target is not finite"));
    if (move.mask == 0 || move.mask > 7)
        return fail(QStringLiteral("axis mask must be 1..7"));
    int joint = -1;
    if (!m_kin.withinLimits(move.target, core::LimitSet::Soft, &joint))
        return fail(QStringLiteral("q%1 target outside its soft limits").arg(joint + 1));
    {
        std::lock_guard lock(m_requestMutex);
        m_pendingMove = move;
        m_requests.push_back({core::Request::StartMove, QStringLiteral("planner")});
    }
    return true;
}

void ControlLoop::requestHome(std::uint8_t mask, const QString &origin)
{
    std::lock_guard lock(m_requestMutex);
    m_homeMask = (mask & 0x7) ? (mask & 0x7) : 0x7;
    m_requests.push_back({core::Request::Home, origin});
}

void ControlLoop::setMotionScale(double scale)
{
    if (std::isfinite(scale))
        m_motionScale = std::clamp(scale, 0.05, 1.0);
}

ControlSnapshot ControlLoop::latest() const
{
    std::lock_guard lock(m_snapshotMutex);
    return m_snapshot;
}

void ControlLoop::run()
{
    const auto period = std::chrono::nanoseconds(1'000'000'000LL / std::max(1, m_config.teleop.loopHz));
    auto deadline = Clock::now();
    auto last = deadline;
    auto lastScheduled = deadline;
    deadline += period;
    while (m_running.load()) {
        bool early = false;
        {
            std::unique_lock lock(m_wakeMutex);
            early = m_wakeCv.wait_until(lock, deadline, [this] { return m_inputPending; });
            m_inputPending = false;
        }
        const auto now = Clock::now();
        const double dt = std::chrono::duration<double>(now - last).count();
        last = now;
        if (early && now < deadline) {
            cycle(now, std::clamp(dt, 1e-5, 0.05)); // an extra cycle for a new input sample
            continue;
        }
        m_periods[m_periodIndex++ % m_periods.size()] = std::chrono::duration<double, std::micro>(now - lastScheduled).count();
        lastScheduled = now;
        deadline += period;
        cycle(now, std::clamp(dt, 1e-5, 0.05));
        if (now - deadline > 10 * period)
            deadline = now; // fell far behind (debugger, suspend): restart the schedule
    }
    // Leaving: nothing may stay in motion because the console stopped.
    if (m_plc)
        m_plc->stopStreaming();
}

void ControlLoop::applyDecision(const core::Decision &d, const QString &what)
{
    if (d.transition) {
        const QString from = QString::fromLatin1(core::describe(d.transition->from));
        const QString to = QString::fromLatin1(core::describe(d.transition->to));
        if (m_log)
            m_log->log(d.transition->to == core::SystemState::Fault ? EventKind::Fault : EventKind::Transition,
                       QStringLiteral("supervisor"), QStringLiteral("%1 → %2: %3").arg(from, to, QString::fromUtf8(d.transition->cause)),
                       QJsonObject{{QStringLiteral("from"), from}, {QStringLiteral("to"), to},
                                   {QStringLiteral("cause"), QString::fromUtf8(d.transition->cause)}});
        emit stateChanged(d.transition->from, d.transition->to, QString::fromUtf8(d.transition->cause));
        if (d.transition->to == core::SystemState::Teleoperation) {
            // Start from where the PLC's generator is, so the first target is not a jump.
            m_teleop.engage(m_work.setpointQ, m_work.wristMeasured);
            m_work.targetQ = m_work.setpointQ;
        }
    }
    if (d.command != core::Command::None)
        execute(d.command, what);
}

void ControlLoop::execute(core::Command c, const QString &why)
{
    if (m_log)
        m_log->log(EventKind::Command, QStringLiteral("control"), QStringLiteral("%1 (%2)").arg(QString::fromLatin1(core::describe(c)), why));
    if (!m_plc)
        return;
    switch (c) {
    case core::Command::None:
        break;
    case core::Command::Enable:
        m_plc->setStop(false);
        m_plc->enable();
        if (m_pico)
            m_pico->enable();
        break;
    case core::Command::Disable:
        m_plc->stopStreaming();
        m_plc->disable();
        if (m_pico)
            m_pico->disable();
        break;
    case core::Command::Home: {
        std::uint8_t mask = 0x7;
        {
            std::lock_guard lock(m_requestMutex);
            std::swap(mask, m_homeMask);
        }
        m_plc->home(mask);
        if (m_pico)
            m_pico->home();
        break;
    }
    case core::Command::StartStreaming:
        m_plc->setStreamTarget(m_work.setpointQ);
        m_plc->startStreaming();
        break;
    case core::Command::StopStreaming:
        m_plc->stopStreaming();
        break;
    case core::Command::Move: {
        std::optional<MoveRequest> move;
        {
            std::lock_guard lock(m_requestMutex);
            move.swap(m_pendingMove);
        }
        if (move) {
            const PlcTicket t = m_plc->move(move->target, move->profile, move->synchronised, move->mask);
            if (!t.ok() && m_log)
                m_log->log(EventKind::Command, QStringLiteral("plc"), QStringLiteral("MOVE refused: ") + t.error.describe());
        }
        break;
    }
    case core::Command::Reset:
        m_plc->setStop(false);
        m_plc->reset();
        if (m_pico)
            m_pico->disable(); // DISABLE clears a Pico fault; ENABLE comes with the next Enable
        break;
    case core::Command::EStop:
        m_plc->setEstop(true);
        m_plc->stopStreaming();
        if (m_pico)
            m_pico->stop();
        break;
    case core::Command::ReleaseEStopAndReset:
        m_plc->setEstop(false);
        m_plc->setStop(false);
        m_plc->reset();
        if (m_pico)
            m_pico->disable();
        break;
    case core::Command::Hold:
        m_plc->stopStreaming();
        m_plc->setStop(true);
        if (m_pico)
            m_pico->stop();
        break;
    }
}

void ControlLoop::cycle(Clock::time_point now, double dt)
{
    const double t = std::chrono::duration<double>(now - m_start).count();
    ControlSnapshot &w = m_work;
    w.time = now;
    ++w.cycles;

    // --- gather ---------------------------------------------------------------------------
    const PlcSnapshot plc = m_plc ? m_plc->latest() : PlcSnapshot{};
    const bool plcUp = plc.link == PlcLinkState::Connected && plc.valid;
    w.plc.health = plc.link == PlcLinkState::Connected ? LinkHealth::Up
                 : plc.link == PlcLinkState::Connecting ? LinkHealth::Connecting
                 : plc.link == PlcLinkState::Lost ? LinkHealth::Lost : LinkHealth::Down;
    w.plc.detail = plc.linkReason;
    w.plc.rttMs = plc.stats.rttLastMs;
    w.plc.ageMs = plc.valid ? msBetween(plc.receivedAt, now) : 0.0;
    w.plcStatus = plc.status;
    w.plcFaultCode = plc.faultCode;
    w.homedMask = plc.axisHomed;
    w.limitSwitches = plc.limitSwitch;
    w.homeSensors = plc.homeSensor;
    w.busyMask = plc.axisBusy;
    w.axisFaultMask = plc.axisFault;
    w.plcTimeMs = plc.plcTimeMs;
    w.plcRegisters = plc.raw;
    w.measuredQ = plc.actualPosition;
    w.measuredQd = plc.actualVelocity;
    w.setpointQ = plc.setpointPosition;
    w.setpointQd = plc.setpointVelocity;
    w.setpointQdd = plc.setpointAcceleration;
    const core::FkResult fk = m_kin.forward(plc.actualPosition);
    w.tipValid = plc.valid && plc.homed && fk.status == core::KinematicsStatus::Ok;
    w.tip = fk.tip;
    w.insertion = m_kin.insertion(plc.actualPosition);

    bool picoUp = false;
    bool picoFault = false;
    if (m_pico) {
        const PicoSnapshot pico = m_pico->latest();
        picoUp = pico.linkState == PicoLinkState::Connected;
        picoFault = pico.hasTelemetry && pico.flags.fault;
        w.pico.health = picoUp ? LinkHealth::Up
                      : pico.linkState == PicoLinkState::Connecting ? LinkHealth::Connecting
                      : pico.linkState == PicoLinkState::Lost ? LinkHealth::Lost : LinkHealth::Down;
        w.pico.detail = pico.linkState == PicoLinkState::Lost ? QString::fromLatin1(toString(pico.linkReason))
                      : pico.telemetryStale ? QStringLiteral("telemetry stale") : QString();
        w.pico.rttMs = pico.stats.rttLastMs;
        w.pico.ageMs = pico.hasTelemetry ? msBetween(pico.receivedAt, now) : 0.0;
        w.wristMeasured = pico.position;
        w.wristCurrentMa = pico.currentMa;
        w.picoFlags = pico.flagBits;
        w.picoAxisFaults = pico.axisFaultBits;
    } else {
        w.pico = LinkView{LinkHealth::Unused, QStringLiteral("endoscope profile"), 0, 0};
    }

    InputSource *input = m_input.load();
    const InputSample raw = input ? input->latest() : InputSample{};
    const InputSample sample = applyInputSettings(raw, m_config.input);
    w.input = sample;
    w.clutch = input && sample.button(m_config.input.clutchButton);
    const bool grip = input && sample.button(m_config.input.gripButton);
    const bool estopButton = input && sample.button(m_config.input.estopButton);
    if (input) {
        const InputLinkState s = input->state();
        w.input.time = raw.time;
        w.inputLink.health = s == InputLinkState::Connected ? LinkHealth::Up
                             : s == InputLinkState::Connecting ? LinkHealth::Connecting : LinkHealth::Down;
        w.inputLink.detail = input->name();
        w.inputLink.ageMs = raw.sequence ? msBetween(raw.time, now) : 0.0;
    } else {
        w.inputLink = LinkView{LinkHealth::Down, QStringLiteral("no input device"), 0, 0};
    }
    // A deflection not refreshed for longer than the stale time while the clutch is held means the
    // device or daemon stalled → hold until the next sample. (Sources that hold a value on purpose,
    // keyboard jog and scripts, are refreshed by the input merger.)
    w.inputStale = w.clutch && !raw.isNeutral() && msBetween(raw.time, now) > m_config.teleop.staleInputMs;
    // The GUI sets the camera's health under this mutex: never wait for it here.
    if (std::unique_lock lock(m_snapshotMutex, std::try_to_lock); lock.owns_lock())
        w.camera = m_camera;

    bool nonFinite = !finite(plc.actualPosition) || !finite(plc.setpointPosition);
    for (double a : raw.axes)
        nonFinite = nonFinite || !std::isfinite(a);

    core::SupervisorInputs in;
    in.plcLinkUp = plcUp;
    in.picoRequired = m_pico != nullptr;
    in.picoLinkUp = picoUp;
    in.drivesEnabled = plc.enabled;
    in.allHomed = plc.homed;
    in.homing = plc.homing;
    in.busy = plc.busy;
    in.inPosition = plc.inPosition;
    in.streaming = plc.streaming;
    in.plcEStop = plc.estop || plc.faultCode == 5;
    in.plcFault = plc.fault && !in.plcEStop;
    in.plcFaultCode = plc.faultCode;
    in.picoFault = picoFault;
    if (plc.valid && plc.enabled) {
        for (int j = 0; j < 3; ++j)
            if (std::abs(plc.setpointPosition[j] - plc.actualPosition[j]) > m_config.robot.joints[j].maxFollowingError)
                in.followingErrorExceeded = true;
    }
    in.nonFinite = nonFinite;
    in.estopSourceActive = estopButton;

    // --- decide ---------------------------------------------------------------------------
    if (estopButton && !(m_lastButtons & (1u << m_config.input.estopButton)))
        emergencyStop(QStringLiteral("3D-mouse E-stop button"));
    m_lastButtons = raw.buttons;

    std::deque<PendingRequest> requests;
    if (std::unique_lock lock(m_requestMutex, std::try_to_lock); lock.owns_lock())
        requests.swap(m_requests);
    for (const PendingRequest &r : requests) {
        const core::Decision d = m_supervisor.request(r.request, in, t);
        const QString what = QStringLiteral("%1 by %2").arg(QString::fromLatin1(core::describe(r.request)), r.origin);
        if (m_log)
            m_log->log(EventKind::Operator, r.origin, QStringLiteral("%1: %2").arg(what, d.accepted ? QStringLiteral("accepted") : QStringLiteral("refused, ") + QString::fromUtf8(d.reason)));
        w.lastRefusal = d.accepted ? QString() : QString::fromUtf8(d.reason);
        emit requestDecided(r.request, d.accepted, QString::fromUtf8(d.reason));
        if (!d.accepted && r.request == core::Request::StartMove) {
            std::lock_guard lock(m_requestMutex);
            m_pendingMove.reset();
        }
        applyDecision(d, what);
    }
    applyDecision(m_supervisor.update(in, t), QStringLiteral("supervisor"));

    // --- act ------------------------------------------------------------------------------
    m_teleop.setMotionScale(m_motionScale.load());
    w.motionScale = m_teleop.params().motionScale;
    w.nearLimits = 0;
    w.slowdown = 1.0;
    if (m_supervisor.streamingAllowed()) {
        core::TeleopInput ti;
        ti.axes = sample.axes;
        ti.clutch = w.clutch && !w.inputStale;
        ti.grip = grip;
        const core::TeleopOutput out = m_teleop.step(ti, dt);
        w.nearLimits = out.nearLimits;
        w.slowdown = out.slowdown;
        if (out.status == core::KinematicsStatus::Ok && finite(out.targetQ)) {
            w.targetQ = out.targetQ;
            const PlcError e = m_plc->setStreamTarget(out.targetQ);
            if (!e.ok() && m_log)
                m_log->log(EventKind::Command, QStringLiteral("plc"), QStringLiteral("stream target refused: ") + e.describe());
        }
        w.wristTarget = out.wrist;
        if (m_pico && msBetween(m_lastWristSend, now) >= 20.0) {
            m_lastWristSend = now;
            m_pico->set(out.wrist);
        }
    } else {
        w.targetQ = plc.setpointPosition;
    }
    w.nearLimitText = QString::fromLatin1(core::describeNearLimit(w.nearLimits));
    if (w.inputStale)
        w.nearLimitText = QStringLiteral("3D mouse input stale: holding");

    // --- publish --------------------------------------------------------------------------
    w.state = m_supervisor.state();
    m_teleopActive = m_supervisor.streamingAllowed();
    w.fault = m_supervisor.fault();
    w.faultText = w.fault.reason == core::FaultReason::None ? QString() : QString::fromLatin1(core::describe(w.fault.reason));
    if (w.fault.reason == core::FaultReason::PlcFault && plc.faultCode)
        w.faultText += QStringLiteral(": ") + plc.describeFault();
    w.clearHint = QString::fromLatin1(core::clearHint(w.fault.reason));
    if (w.cycles % 64 == 0) {
        w.periodP50Us = core::percentile(m_periods, 0.5);
        w.periodP99Us = core::percentile(m_periods, 0.99);
        const double nominal = 1e6 / std::max(1, m_config.teleop.loopHz);
        std::vector<double> jitter(m_periods.size());
        std::transform(m_periods.begin(), m_periods.end(), jitter.begin(), [&](double p) { return std::abs(p - nominal); });
        w.jitterP99Us = core::percentile(jitter, 0.99);
    }
    if (std::unique_lock lock(m_snapshotMutex, std::try_to_lock); lock.owns_lock())
        m_snapshot = w;
    if (msBetween(m_lastPublish, now) >= 1000.0 / 60.0) {
        m_lastPublish = now;
        emit snapshotPublished(w);
    }
}

} // namespace sc::drivers
