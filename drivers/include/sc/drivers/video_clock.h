#pragma once
/// \file video_clock.h
/// When the newest camera frame arrived, for the control loop (HZ-020): the capture thread stores
/// it per frame, the loop reads it each cycle; one atomic, no lock on either side.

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
    /// Since the newest frame arrived at \a now [s]; +inf without a picture.
    double ageS(Clock::time_point now) const
    {
        const std::int64_t at = m_ns.load(std::memory_order_acquire);
        return at == 0 ? std::numeric_limits<double>::infinity() : double(nanoseconds(now) - at) * 1e-9;
    }

private:
    static std::int64_t nanoseconds(Clock::time_point t)
    {
        return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
    }
    std::atomic<std::int64_t> m_ns{0}; ///< steady clock [ns]; 0: no picture
};

} // namespace sc::drivers
