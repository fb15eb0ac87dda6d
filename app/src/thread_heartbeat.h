#pragma once
/// \file thread_heartbeat.h
/// The pulse of one thread's event loop, readable from any thread: a timer on that thread
/// stores the time of each beat. The console runs one on the GUI thread, where the keyboard jog,
/// the on-screen jog pad and the scripted input live: when the GUI thread blocks, the beats stop
/// and those sources' samples age (MergedInput), so the control loop's stale-input rule holds
/// the robot. See docs/input.md.

#include "sc/drivers/video_clock.h"

#include <QObject>

#include <atomic>
#include <chrono>

class QTimer;

namespace sc::app {

class ThreadHeartbeat final : public QObject {
    Q_OBJECT
public:
    using Clock = std::chrono::steady_clock;

    explicit ThreadHeartbeat(QObject *parent = nullptr);
    ~ThreadHeartbeat() override;

    /// Beats now, then every \a period on the thread this object lives in (call from there).
    /// Calling it again changes the period.
    void start(std::chrono::milliseconds period);
    void stop();
    bool isRunning() const;
    std::chrono::milliseconds period() const;

    /// The time of the last beat; Clock::time_point{} (the clock's epoch) before the first.
    /// \note Thread-safe and lock-free: the control loop reads it every cycle.
    Clock::time_point last() const;
    /// Records a beat at \a t. The timer calls it with the current time; tests inject times.
    void beat(Clock::time_point t);
    /// The beats as a clock the control loop reads: on the GUI thread, each beat is a moment the
    /// screen could be redrawn, so a display that stopped beating shows a frozen picture (HZ-028).
    const drivers::VideoClock &clock() const { return m_clock; }

private:
    drivers::VideoClock m_clock; ///< the last beat (lock-free)
    QTimer *m_timer;
};

/// The heartbeat period the console uses for a stale-input time of \a staleInputMs: a fifth of
/// it, at most 20 ms and at least 2 ms, so a thread that still runs always beats within the
/// stale time and a blocked one is seen within it.
std::chrono::milliseconds heartbeatPeriodFor(int staleInputMs);

} // namespace sc::app
