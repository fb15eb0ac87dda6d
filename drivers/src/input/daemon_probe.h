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
        return deflected && !m_outstanding && !m_needEvent && now - m_lastProof >= m_period;
    }

    /// How long the worker may wait for input before a question can be due, in ms (0: now);
    /// \a idleMs when none can become due without something happening first.
    int waitMs(Clock::time_point now, bool deflected, int idleMs) const
    {
        if (!deflected || m_needEvent) // nothing to ask until an event comes
            return idleMs;
        if (m_outstanding) { // wake when the daemon would have been silent for kSilentPeriods
            const auto left = std::chrono::ceil<std::chrono::milliseconds>(m_lastProof + kSilentPeriods * m_period - now).count() + 1;
            return static_cast<int>(std::clamp<long long>(left, 1, idleMs));
        }
        const auto left = std::chrono::ceil<std::chrono::milliseconds>(m_lastProof + m_period - now).count();
        return static_cast<int>(std::clamp<long long>(left, 0, idleMs));
    }

    /// The question was written at \a now.
    void sent(Clock::time_point now)
    {
        m_outstanding = true;
        m_sentAt = now;
    }

    /// The worker was awake at \a now and nothing was readable from the daemon: if a question is
    /// outstanding and nothing proved the daemon alive for kSilentPeriods periods (the sample is
    /// about to go stale), the daemon itself stood still (a stall of this worker cannot look like
    /// this: it would not have been awake to see it). After such a stop the daemon was seen to
    /// answer before it forwarded what the device sent meanwhile (a release during a SIGSTOP
    /// arrived after the answers), so from here on answers refresh nothing and the standing
    /// deflection counts as fresh again only with the daemon's next event (heardAt). A shorter
    /// silence (a daemon starved of CPU for a few periods) changes nothing: the sample stays
    /// fresh meanwhile, so what the daemon forwards late is at most what the stale rule allows.
    void silentAt(Clock::time_point now)
    {
        if (m_outstanding && now - m_lastProof >= kSilentPeriods * m_period)
            m_needEvent = true;
    }
    static constexpr int kSilentPeriods = 4; ///< of the 5 in stale_input_ms (the console's period)

    /// The outstanding question was answered: returns the time it was sent, the last moment the
    /// daemon is proved alive; nullopt when none was outstanding (an answer to someone else) or
    /// while an event is needed (silentAt).
    std::optional<Clock::time_point> answered()
    {
        if (!m_outstanding)
            return std::nullopt;
        m_outstanding = false;
        if (m_needEvent)
            return std::nullopt;
        proved(m_sentAt);
        return m_sentAt;
    }

    bool outstanding() const { return m_outstanding; }

private:
    std::chrono::milliseconds m_period;
    Clock::time_point m_lastProof{}; // the newest proof of life: an event read, an answered question's send time
    Clock::time_point m_sentAt{};
    bool m_outstanding = false;
    bool m_needEvent = false; // the daemon was seen silent: the deflection revives only with an event
    void proved(Clock::time_point t) { m_lastProof = std::max(m_lastProof, t); }
};

} // namespace sc::drivers::detail
