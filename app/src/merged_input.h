#pragma once
/// \file merged_input.h
/// One input for the control loop from several: the 3D mouse, keyboard jog (and its on-screen
/// pad) and a scripted input. Each source's axes and grip count only while its own clutch is
/// held (one source's clutch never enables another's motion); the axes of the clutched sources
/// add up (clamped to ±1), the other buttons are OR-ed. The oldest clutched deflection gives the
/// sample's time; a live source's time is the last sign of life of the thread it lives on.
/// See docs/input.md.

#include "thread_heartbeat.h"

#include "sc/drivers/input.h"

#include <QList>
#include <QPointer>

#include <atomic>
#include <chrono>

namespace sc::app {

class MergedInput final : public drivers::InputSource {
    Q_OBJECT
public:
    using Clock = std::chrono::steady_clock;
    using NowFunction = Clock::time_point (*)();

    using drivers::InputSource::InputSource;

    /// A device with its own thread and timestamps (the 3D mouse): its sample's time is kept for
    /// the stale-input rule.
    void addDevice(drivers::InputSource *source);
    /// A live source, which holds its value on purpose (keyboard, jog pad, script): its sample is
    /// as fresh as the thread it lives on, i.e. the newer of its own last change and the last beat
    /// of \a heartbeat, which must run on the source's thread and outlive this object. When that
    /// thread blocks, the sample ages and the loop holds (docs/control-loop.md, stale input).
    void addLive(drivers::InputSource *source, const ThreadHeartbeat *heartbeat);
    /// The configuration's clutch and grip buttons (0..31, −1: none; defaults 0 and 1).
    /// Thread-safe.
    void setButtonAssignment(int clutchButton, int gripButton);

    /// \note Called by the control loop every cycle: no allocation, no lock but the sources' own
    /// short ones. Sources are added before the loop reads it.
    drivers::InputSample latest() const override;
    QString name() const override;
    drivers::InputLinkState state() const override;

    /// Test hook: the clock latest() reads (null: steady_clock).
    void setClock(NowFunction now) { m_now.store(now); }

private:
    void add(drivers::InputSource *source, const ThreadHeartbeat *heartbeat);

    struct Entry {
        QPointer<drivers::InputSource> source;
        const ThreadHeartbeat *heartbeat; ///< null: a device with its own timestamps
    };
    QList<Entry> m_sources;
    std::atomic<int> m_clutchButton{0};
    std::atomic<int> m_gripButton{1};
    std::atomic<NowFunction> m_now{nullptr};
};

} // namespace sc::app
