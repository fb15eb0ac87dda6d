// PicoClient as the control loop's WristLink: STAT decoded for the cycle, every command's
// immediate result returned, the Pico's answers (OK, ERR <code>, timeouts) handed back through
// a lock-free queue.
#include "sc/drivers/pico_client.h"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <string_view>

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

/// "instrument answered SET STATE: <text>" into \a out without allocating (the text narrowed to
/// ASCII character by character, cut at the end of \a out).
void formatOutcome(core::ReasonText &out, pico::CommandType type, PicoResult result, const QString &text)
{
    char buf[sizeof out.chars];
    const std::string_view name = pico::toString(type);
    int n = std::snprintf(buf, sizeof buf, "instrument answered %.*s %s: ", static_cast<int>(name.size()), name.data(), toString(result));
    n = std::clamp(n, 0, static_cast<int>(sizeof buf) - 1);
    for (const QChar c : text) {
        if (n >= static_cast<int>(sizeof buf) - 1)
            break;
        buf[n++] = c.unicode() >= 0x20 && c.unicode() < 0x7f ? static_cast<char>(c.unicode()) : '?';
    }
    out.assign(std::string_view(buf, static_cast<std::size_t>(n)));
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
                    if (!o.ok) // in place: this runs on the loop thread for a STOP's cancelled SETs
                        formatOutcome(o.reason, type, result, text);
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
    // The loop thread's path: admit() decides without allocating (no QString, no queued call).
    pico::CommandType type = pico::CommandType::Ping;
    pico::Counts counts{};
    switch (op.kind) {
    case core::WristOpKind::Enable: type = pico::CommandType::Enable; break;
    case core::WristOpKind::Disable: type = pico::CommandType::Disable; break;
    case core::WristOpKind::Home: type = pico::CommandType::Home; break;
    case core::WristOpKind::Stop: type = pico::CommandType::Stop; break;
    case core::WristOpKind::Set: {
        core::WristCounts c;
        if (const core::WristStatus st = core::toCounts(op.target, c); st != core::WristStatus::Ok)
            return LinkResult::refused(core::describe(st));
        type = pico::CommandType::Set;
        counts = pico::Counts{c.rollMdeg, c.pitchMdeg, c.yawMdeg, c.gripPermille};
        break;
    }
    default: return LinkResult::refused("unknown command");
    }
    const Admission a = admit(type, counts);
    reportCancelled(a);
    return a.seq ? LinkResult::accepted(a.seq) : LinkResult::refused(a.why.c_str());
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
