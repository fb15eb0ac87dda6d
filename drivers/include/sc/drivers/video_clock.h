#pragma once
/// \file video_clock.h
/// When the newest picture arrived, for the control loop: the capture thread stores each camera
/// frame's arrival (HZ-020), and the console's display thread each of its heartbeats, the times it
/// could redraw the screen (HZ-028); the loop reads them each cycle. One atomic, no lock on either
/// side.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <limits>

namespace sc::drivers {

class VideoClock {
public:
    using Clock = std::chrono::steady_clock;

    /// A frame arrived at \a captured (the capture thread).
    void frameArrived(Clock::time_point captured) { m_ns.store(nanoseconds(captured), std::memory_order_release); }
    /// No picture (lost, opening, stopped): the screen shows NO SIGNAL, whatever the last frame's age.
    void pictureGone() { m_ns.store(0, std::memory_order_release); }
    /// The newest frame's arrival; Clock::time_point{} (the clock's epoch) when there is none.
    Clock::time_point last() const { return Clock::time_point(std::chrono::nanoseconds(m_ns.load(std::memory_order_acquire))); }
    /// Since the newest frame arrived at \a now [s]; +inf without a picture. A frame stored
    /// after the caller took \a now (the loop takes its cycle's time first) is 0 s old, not
    /// negative: the cycle treats a negative age as a clock gone wrong, and would hold.
    double ageS(Clock::time_point now) const
    {
        const std::int64_t at = m_ns.load(std::memory_order_acquire);
        if (at == 0)
            return std::numeric_limits<double>::infinity();
        return std::max(0.0, double(nanoseconds(now) - at) * 1e-9);
    }

private:
    static std::int64_t nanoseconds(Clock::time_point t)
    {
        return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
    }
    std::atomic<std::int64_t> m_ns{0}; ///< steady clock [ns]; 0: no picture
};

} // namespace sc::drivers
