#include "merged_input.h"

#include <algorithm>

namespace sc::app {

void MergedInput::addDevice(drivers::InputSource *source)
{
    add(source, nullptr);
}

void MergedInput::addLive(drivers::InputSource *source, const ThreadHeartbeat *heartbeat)
{
    // A heartbeat of another thread would say nothing about the source's: refuse to mix them up.
    Q_ASSERT_X(heartbeat && heartbeat->thread() == source->thread(), "MergedInput::addLive",
               "the heartbeat must run on the thread the live source lives on");
    add(source, heartbeat);
}

void MergedInput::add(drivers::InputSource *source, const ThreadHeartbeat *heartbeat)
{
    m_sources.append({source, heartbeat});
    connect(source, &drivers::InputSource::buttonChanged, this, &MergedInput::buttonChanged);
    // Direct: a new sample reaches the control loop's wake-up at once, from the source's thread.
    connect(source, &drivers::InputSource::sampleReceived, this, [this](const drivers::InputSample &) { emit sampleReceived(latest()); },
            Qt::DirectConnection);
    connect(source, &drivers::InputSource::stateChanged, this,
            [this](drivers::InputLinkState, const QString &detail) { emit stateChanged(state(), detail); });
}

void MergedInput::setButtonAssignment(int clutchButton, int gripButton)
{
    m_clutchButton.store(clutchButton >= 0 && clutchButton < 32 ? clutchButton : -1);
    m_gripButton.store(gripButton >= 0 && gripButton < 32 ? gripButton : -1);
}

drivers::InputSample MergedInput::latest() const
{
    const NowFunction clock = m_now.load(std::memory_order_relaxed);
    const Clock::time_point now = clock ? clock() : Clock::now();
    const int clutch = m_clutchButton.load(std::memory_order_relaxed);
    const int grip = m_gripButton.load(std::memory_order_relaxed);
    const std::uint32_t gripBit = grip >= 0 ? 1U << grip : 0U;
    drivers::InputSample out;
    out.time = now; // neutral contributions never make the merged sample stale
    for (const Entry &e : m_sources) {
        if (!e.source || e.source->state() != drivers::InputLinkState::Connected)
            continue;
        const drivers::InputSample s = e.source->latest();
        if (s.sequence == 0)
            continue;
        out.sequence += s.sequence;
        // The dead-man is per source: without its own clutch a source contributes its buttons
        // (clutch, E-stop) but neither its axes nor its grip. A latched jog-pad clutch must not
        // let the 3D mouse move the robot with no button held on it, nor a held 3D-mouse button
        // the keyboard.
        if (!s.button(clutch)) {
            out.buttons |= s.buttons & ~gripBit;
            continue;
        }
        out.buttons |= s.buttons;
        for (int i = 0; i < 6; ++i)
            out.axes[i] = std::clamp(out.axes[i] + s.axes[i], -1.0, 1.0);
        if (s.isNeutral())
            continue;
        // The oldest deflection decides staleness. A live source holds its value on purpose, so
        // it is as old as the last sign of life of its thread: its own last change or the last
        // heartbeat, whichever is newer.
        const Clock::time_point fresh = e.heartbeat ? std::max(s.time, e.heartbeat->last()) : s.time;
        if (fresh < out.time) {
            out.time = fresh;
            out.liveSource = e.heartbeat != nullptr;
        }
    }
    return out;
}

QString MergedInput::name() const
{
    QStringList names;
    for (const Entry &e : m_sources)
        if (e.source && e.source->state() == drivers::InputLinkState::Connected)
            names << e.source->name();
    return names.isEmpty() ? QStringLiteral("no input") : names.join(QStringLiteral(" + "));
}

drivers::InputLinkState MergedInput::state() const
{
    drivers::InputLinkState best = drivers::InputLinkState::Disconnected;
    for (const Entry &e : m_sources) {
        if (!e.source)
            continue;
        const auto s = e.source->state();
        if (s == drivers::InputLinkState::Connected)
            return s;
        if (s == drivers::InputLinkState::Connecting)
            best = s;
    }
    return best;
}

} // namespace sc::app
