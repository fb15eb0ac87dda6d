#include "merged_input.h"

#include <algorithm>

namespace sc::app {

void MergedInput::add(drivers::InputSource *source, bool live)
{
    m_sources.append({source, live});
    connect(source, &drivers::InputSource::buttonChanged, this, &MergedInput::buttonChanged);
    // Direct: a new sample reaches the control loop's wake-up at once, from the source's thread.
    connect(source, &drivers::InputSource::sampleReceived, this, [this](const drivers::InputSample &) { emit sampleReceived(latest()); },
            Qt::DirectConnection);
    connect(source, &drivers::InputSource::stateChanged, this,
            [this](drivers::InputLinkState, const QString &detail) { emit stateChanged(state(), detail); });
}

drivers::InputSample MergedInput::latest() const
{
    drivers::InputSample out;
    const auto now = std::chrono::steady_clock::now();
    out.time = now; // neutral contributions never make the merged sample stale
    for (const Entry &e : m_sources) {
        if (!e.source || e.source->state() != drivers::InputLinkState::Connected)
            continue;
        const drivers::InputSample s = e.source->latest();
        if (s.sequence == 0)
            continue;
        for (int i = 0; i < 6; ++i)
            out.axes[i] = std::clamp(out.axes[i] + s.axes[i], -1.0, 1.0);
        out.buttons |= s.buttons;
        out.sequence += s.sequence;
        // The oldest deflection decides staleness; a live source is fresh by definition.
        if (!e.live && !s.isNeutral())
            out.time = std::min(out.time, s.time);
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
