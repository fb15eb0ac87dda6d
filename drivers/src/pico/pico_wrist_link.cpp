// PicoClient as the control loop's WristLink: STAT decoded for the cycle, every command's
// immediate result returned, the Pico's answers (OK, ERR <code>, timeouts) handed back through
// a lock-free queue.
#include "sc/drivers/pico_client.h"

#include <atomic>

namespace sc::drivers {

namespace {

using Clock = std::chrono::steady_clock;

core::LinkState toLinkState(PicoLinkState s)
{
    switch (s) {
    case PicoLinkState::Disconnected: return core::LinkState::Down;
    case PicoLinkState::Connecting: return core::LinkState::Connecting;
    case PicoLinkState::Connected: return core::LinkState::Up;
    case PicoLinkState::Lost: return core::LinkState::Lost;
    }
    return core::LinkState::Down;
}

std::optional<core::WristOpKind> opOf(pico::CommandType t)
{
    switch (t) {
    case pico::CommandType::Enable: return core::WristOpKind::Enable;
    case pico::CommandType::Disable: return core::WristOpKind::Disable;
    case pico::CommandType::Home: return core::WristOpKind::Home;
    case pico::CommandType::Set: return core::WristOpKind::Set;
    case pico::CommandType::Stop: return core::WristOpKind::Stop;
    case pico::CommandType::Ping: return std::nullopt;
    }
    return std::nullopt;
}

LinkResult fromTicket(const PicoCommandTicket &t)
{
    if (t.accepted())
        return LinkResult::accepted(t.seq);
    return LinkResult::refused(t.error.toStdString());
}

} // namespace

struct PicoClient::LinkSide {
    std::atomic<LinkLifecycle> lifecycle{LinkLifecycle::Unconfigured};
    MpmcQueue<core::CommandOutcome, 64> outcomes;
    std::atomic<bool> connected{false};
};

std::shared_ptr<PicoClient::LinkSide> PicoClient::makeLinkSide()
{
    return std::make_shared<LinkSide>();
}

LinkResult PicoClient::configure()
{
    const PicoSettings s = settings();
    if (!pico::isValidToken(s.token.toStdString()))
        return LinkResult::refused("Pico token must be 1..64 characters of [A-Za-z0-9_-]");
    if (s.endpoint.host.isEmpty() || s.endpoint.port == 0)
        return LinkResult::refused("Pico endpoint is not HOST:PORT");
    if (s.pingHz < kMinPingHz || s.pingHz > 100)
        return LinkResult::refused("Pico ping rate outside 20..100 Hz");
    if (s.commandTimeoutMs < 20 || s.commandTimeoutMs > 2000)
        return LinkResult::refused("Pico command timeout outside 20..2000 ms");
    if (m_link->lifecycle.load() == LinkLifecycle::Unconfigured)
        m_link->lifecycle.store(LinkLifecycle::Inactive);
    return LinkResult::accepted();
}

LinkResult PicoClient::activate()
{
    if (m_link->lifecycle.load() == LinkLifecycle::Unconfigured)
        return LinkResult::refused("configure() the Pico link first");
    if (!m_link->connected.exchange(true)) {
        LinkSide *side = m_link.get();
        // Direct: runs on the client's thread and only pushes into the lock-free queue.
        connect(this, &PicoClient::commandFinished, this,
                [side](quint32, pico::CommandType type, PicoResult result, const QString &text) {
                    const auto op = opOf(type);
                    if (!op)
                        return;
                    core::CommandOutcome o;
                    o.wrist = true;
                    o.wristOp = *op;
                    o.ok = result == PicoResult::Ok;
                    o.code = static_cast<std::uint16_t>(result);
                    o.stateRefusal = result == PicoResult::State;
                    if (!o.ok)
                        o.reason.assign(QStringLiteral("instrument answered %1 %2: %3")
                                            .arg(QString::fromLatin1(pico::toString(type)), QString::fromLatin1(toString(result)), text)
                                            .toStdString());
                    side->outcomes.push(o);
                }, Qt::DirectConnection);
    }
    QString error;
    if (!start(&error))
        return LinkResult::refused(error.toStdString());
    m_link->lifecycle.store(LinkLifecycle::Active);
    return LinkResult::accepted();
}

void PicoClient::deactivate()
{
    shutdown();
    if (m_link->lifecycle.load() == LinkLifecycle::Active)
        m_link->lifecycle.store(LinkLifecycle::Inactive);
}

LinkLifecycle PicoClient::lifecycle() const
{
    return m_link->lifecycle.load();
}

core::WristLinkStatus PicoClient::status(Clock::time_point now) const
{
    markSupervised(now); // the control loop is alive: the keep-alive may go on
    const PicoSnapshot p = latest();
    core::WristLinkStatus s;
    s.link = toLinkState(p.linkState);
    s.hasTelemetry = p.hasTelemetry;
    s.telemetryAgeS = p.hasTelemetry ? std::chrono::duration<double>(now - p.receivedAt).count() : 0.0;
    s.enabled = p.flags.enabled;
    s.homed = p.flags.homed;
    s.homing = p.flags.homing;
    s.fault = p.flags.fault;
    s.axisFaults = p.axisFaultBits;
    s.position = p.position;
    s.flagBits = p.flagBits;
    s.currentMa = p.currentMa;
    return s;
}

LinkResult PicoClient::execute(const core::WristOp &op)
{
    switch (op.kind) {
    case core::WristOpKind::Enable: return fromTicket(enable());
    case core::WristOpKind::Disable: return fromTicket(disable());
    case core::WristOpKind::Home: return fromTicket(home());
    case core::WristOpKind::Stop: return fromTicket(stop());
    case core::WristOpKind::Set: return fromTicket(set(op.target));
    }
    return LinkResult::refused("unknown command");
}

bool PicoClient::nextOutcome(core::CommandOutcome &out)
{
    return m_link->outcomes.pop(out);
}

LinkDetail PicoClient::detail() const
{
    const PicoSnapshot p = latest();
    LinkDetail d;
    d.reason = p.linkState == PicoLinkState::Lost ? QString::fromLatin1(toString(p.linkReason))
             : p.telemetryStale ? QStringLiteral("telemetry stale") : QString();
    d.rttMs = p.stats.rttLastMs;
    d.ageMs = p.hasTelemetry ? std::chrono::duration<double, std::milli>(Clock::now() - p.receivedAt).count() : 0.0;
    return d;
}

} // namespace sc::drivers
