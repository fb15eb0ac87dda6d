// PlcClient as the control loop's RobotLink: status decoded for the cycle, every command's
// immediate result returned, and the PLC's late answers (CMD_RESULT, timeouts, lost links)
// handed back through a lock-free queue.
#include "sc/drivers/plc_client.h"

#include <array>
#include <atomic>

namespace sc::drivers {

namespace {

using Clock = std::chrono::steady_clock;

/// A command's late answer as the PLC worker reports it.
struct RawOutcome {
    std::uint16_t seq = 0;
    bool ok = true;
    std::uint16_t code = 0;
    core::ReasonText reason;
};

/// What a CMD_SEQ was issued for (loop thread only).
struct Issued {
    std::uint16_t seq = 0;
    core::RobotOpKind op = core::RobotOpKind::Enable;
    std::uint32_t requestId = 0;
    bool used = false;
};

core::LinkState toLinkState(PlcLinkState s)
{
    switch (s) {
    case PlcLinkState::Stopped: return core::LinkState::Down;
    case PlcLinkState::Connecting: return core::LinkState::Connecting;
    case PlcLinkState::Connected: return core::LinkState::Up;
    case PlcLinkState::Lost: return core::LinkState::Lost;
    }
    return core::LinkState::Down;
}

LinkResult fromError(const PlcError &e, std::uint32_t id = 0)
{
    if (e.ok())
        return LinkResult::accepted(id);
    return LinkResult::refused(e.describe().toStdString(), e.code);
}

} // namespace

struct PlcClient::LinkSide {
    std::atomic<LinkLifecycle> lifecycle{LinkLifecycle::Unconfigured};
    MpmcQueue<RawOutcome, 64> outcomes;
    std::array<Issued, 16> issued{};
    std::size_t nextIssued = 0;
    std::atomic<bool> connected{false};
};

std::shared_ptr<PlcClient::LinkSide> PlcClient::makeLinkSide()
{
    return std::make_shared<LinkSide>();
}

LinkResult PlcClient::configure()
{
    // The settings are checked by start(); the lifecycle records that the owner configured it.
    if (m_link->lifecycle.load() == LinkLifecycle::Unconfigured)
        m_link->lifecycle.store(LinkLifecycle::Inactive);
    return LinkResult::accepted();
}

LinkResult PlcClient::activate()
{
    if (m_link->lifecycle.load() == LinkLifecycle::Unconfigured)
        return LinkResult::refused("configure() the PLC link first");
    if (!m_link->connected.exchange(true)) {
        // Direct: runs on the PLC worker and only pushes into the lock-free queue.
        LinkSide *side = m_link.get();
        connect(this, &PlcClient::commandFinished, this, [side](quint16 seq, const PlcError &result) {
            RawOutcome o;
            o.seq = seq;
            o.ok = result.ok();
            o.code = result.code;
            if (!o.ok)
                o.reason.assign(result.describe().toStdString());
            side->outcomes.push(o); // a full queue drops the answer; the supervisor's timeouts still hold
        }, Qt::DirectConnection);
    }
    if (const PlcError e = start(); !e.ok())
        return fromError(e);
    m_link->lifecycle.store(LinkLifecycle::Active);
    return LinkResult::accepted();
}

void PlcClient::deactivate()
{
    stop();
    if (m_link->lifecycle.load() == LinkLifecycle::Active)
        m_link->lifecycle.store(LinkLifecycle::Inactive);
}

LinkLifecycle PlcClient::lifecycle() const
{
    return isRunning() ? LinkLifecycle::Active : m_link->lifecycle.load();
}

core::RobotLinkStatus PlcClient::status(Clock::time_point now) const
{
    markSupervised(now); // the control loop is alive: the heartbeat may go on
    const PlcSnapshot p = latest();
    core::RobotLinkStatus s;
    s.link = toLinkState(p.link);
    s.valid = p.valid;
    s.ageS = p.valid ? std::chrono::duration<double>(now - p.receivedAt).count() : 0.0;
    s.enabled = p.enabled;
    s.homed = p.homed;
    s.busy = p.busy;
    s.inPosition = p.inPosition;
    s.fault = p.fault;
    s.estop = p.estop;
    s.streaming = p.streaming;
    s.homing = p.homing;
    s.faultCode = p.faultCode;
    s.axisHomed = p.axisHomed;
    s.axisBusy = p.axisBusy;
    s.axisFault = p.axisFault;
    s.actual = p.actualPosition;
    s.setpoint = p.setpointPosition;
    s.statusBits = p.status;
    s.limitSwitch = p.limitSwitch;
    s.homeSensor = p.homeSensor;
    s.deviceTimeMs = p.plcTimeMs;
    s.actualVelocity = p.actualVelocity;
    s.setpointVelocity = p.setpointVelocity;
    s.setpointAcceleration = p.setpointAcceleration;
    s.registers = p.raw;
    return s;
}

LinkResult PlcClient::execute(const core::RobotOp &op)
{
    auto remember = [&](const PlcTicket &t) {
        if (t.ok()) {
            Issued &slot = m_link->issued[m_link->nextIssued++ % m_link->issued.size()];
            slot = Issued{static_cast<std::uint16_t>(t.id), op.kind, op.requestId, true};
        }
        return fromError(t.error, t.id);
    };
    switch (op.kind) {
    case core::RobotOpKind::SetStop: setStop(op.level); return LinkResult::accepted();
    case core::RobotOpKind::SetEstop: setEstop(op.level); return LinkResult::accepted();
    case core::RobotOpKind::Disable: disable(); return LinkResult::accepted();
    case core::RobotOpKind::StopStreaming: stopStreaming(); return LinkResult::accepted();
    case core::RobotOpKind::Enable: return remember(enable());
    case core::RobotOpKind::Home: return remember(home(op.mask));
    case core::RobotOpKind::StartStreaming: return remember(startStreaming());
    case core::RobotOpKind::Reset: return remember(reset());
    case core::RobotOpKind::Move:
        return remember(move(op.move.target, op.move.profile, op.move.synchronised, op.move.mask));
    case core::RobotOpKind::StreamTarget: return fromError(setStreamTarget(op.target));
    }
    return LinkResult::refused("unknown command");
}

bool PlcClient::nextOutcome(core::CommandOutcome &out)
{
    RawOutcome raw;
    while (m_link->outcomes.pop(raw)) {
        for (Issued &i : m_link->issued) {
            if (!i.used || i.seq != raw.seq)
                continue;
            i.used = false;
            out = core::CommandOutcome{};
            out.robotOp = i.op;
            out.ok = raw.ok;
            out.code = raw.code;
            out.requestId = i.requestId;
            out.reason = raw.reason;
            return true;
        }
        // A command the loop did not issue (a test's, the validation's of old): not the loop's.
    }
    return false;
}

LinkDetail PlcClient::detail() const
{
    const PlcSnapshot p = latest();
    LinkDetail d;
    d.reason = p.linkReason;
    d.rttMs = p.stats.rttLastMs;
    d.ageMs = p.valid ? std::chrono::duration<double, std::milli>(Clock::now() - p.receivedAt).count() : 0.0;
    d.faultText = p.faultCode ? p.describeFault() : QString();
    return d;
}

const char *describe(LinkLifecycle l)
{
    switch (l) {
    case LinkLifecycle::Unconfigured: return "unconfigured";
    case LinkLifecycle::Inactive: return "inactive";
    case LinkLifecycle::Active: return "active";
    }
    return "?";
}

} // namespace sc::drivers
