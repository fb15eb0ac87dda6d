#pragma once
/// \file daemon_probe.h
/// Tells a steady hand from a frozen spacenavd. The daemon forwards only changed values, so a
/// puck held still at a deflection sends nothing, exactly like a daemon that stopped. While a
/// deflection stands, the worker asks the daemon a question (a protocol v1 request) whenever
/// nothing has proved it alive for one period; the answer, read from the stream, proves the
/// daemon alive at the moment the question was sent (it answered after that, and everything it
/// forwarded before answering has been read). That moment becomes the sample's time, so the
/// control loop's stale-input rule holds within stale_input_ms of a freeze, never for a steady
/// hand. One question is outstanding at a time: a frozen daemon is not flooded, and after it
/// resumes, the first answer still carries the old time; only a question asked after the resume
/// makes the sample fresh again, so everything the device reported during the freeze has been
/// forwarded first. Pure: no I/O, no clock of its own (docs/input.md, "Telling a steady hand from
/// a frozen daemon").

#include <algorithm>
#include <chrono>
#include <optional>

namespace sc::drivers::detail {

class DaemonProbe final {
public:
    using Clock = std::chrono::steady_clock;

    /// \param period longest time without a proof of life while a deflection stands, > 0
    explicit DaemonProbe(std::chrono::milliseconds period) : m_period(period) {}

    void setPeriod(std::chrono::milliseconds period) { m_period = period; }
    std::chrono::milliseconds period() const { return m_period; }

    /// A new connection: nothing outstanding, nothing proved yet.
    void reset()
    {
        m_outstanding = false;
        m_needEvent = false;
        m_lastProof = Clock::time_point{};
    }

    /// An event was read at \a t: the daemon was alive then.
    void heardAt(Clock::time_point t)
    {
        proved(t);
        m_needEvent = false;
    }

    /// Whether to ask now: a deflection stands, no question is outstanding, and nothing proved
    /// the daemon alive for a period.
    bool due(Clock::time_point now, bool deflected) const
    {
        return deflected && !m_outstanding && now - m_lastProof >= m_period;
    }

    /// How long the worker may wait for input before a question can be due, in ms (0: now);
    /// \a idleMs when none can become due without something happening first.
    int waitMs(Clock::time_point now, bool deflected, int idleMs) const
    {
        if (!deflected || m_outstanding)
            return idleMs;
        const auto left = std::chrono::ceil<std::chrono::milliseconds>(m_lastProof + m_period - now).count();
        return static_cast<int>(std::clamp<long long>(left, 0, idleMs));
    }

    /// The question was written at \a now.
    void sent(Clock::time_point now)
    {
        m_outstanding = true;
        m_sentAt = now;
    }

    /// The outstanding question was answered at \a now: returns the time it was sent, the last
    /// moment the daemon is proved alive; nullopt when none was outstanding (an answer to someone
    /// else), or when the daemon stood still for about the stale time. An answer more than
    /// kLateAfter periods after its question means the daemon (or this worker) stopped long enough
    /// for the sample to go stale, and after such a stop the daemon was seen to answer before it
    /// forwarded what the device sent meanwhile (a release during a SIGSTOP arrived after the
    /// answers): the standing deflection then counts as fresh again only with a new event from
    /// the daemon (heardAt), never by an answer.
    std::optional<Clock::time_point> answered(Clock::time_point now)
    {
        if (!m_outstanding)
            return std::nullopt;
        m_outstanding = false;
        if (now - m_sentAt > kLateAfter * m_period)
            m_needEvent = true;
        if (m_needEvent)
            return std::nullopt;
        proved(m_sentAt);
        return m_sentAt;
    }
    /// After a stop of the daemon: only an event makes the standing deflection fresh again.
    bool needsEvent() const { return m_needEvent; }
    static constexpr int kLateAfter = 4; ///< periods: the GUI heartbeat's 4 of the stale time's 5

    bool outstanding() const { return m_outstanding; }

private:
    std::chrono::milliseconds m_period;
    Clock::time_point m_lastProof{}; // the newest proof of life: an event read, an answered question's send time
    Clock::time_point m_sentAt{};
    bool m_outstanding = false;
    bool m_needEvent = false; // a late answer: the deflection revives only with an event
    void proved(Clock::time_point t) { m_lastProof = std::max(m_lastProof, t); }
};

} // namespace sc::drivers::detail
