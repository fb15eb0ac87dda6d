#include "sc/drivers/input.h"

#include <algorithm>
#include <cmath>

namespace sc::drivers {

bool InputSample::isNeutral() const
{
    for (double a : axes) {
        if (a != 0.0)
            return false;
    }
    return true;
}

QString linkStateName(InputLinkState state)
{
    switch (state) {
    case InputLinkState::Disconnected: return QStringLiteral("disconnected");
    case InputLinkState::Connecting: return QStringLiteral("connecting");
    case InputLinkState::Connected: return QStringLiteral("connected");
    }
    return QStringLiteral("unknown");
}

double clampUnit(double v)
{
    if (std::isnan(v))
        return 0.0;
    return v > 1.0 ? 1.0 : (v < -1.0 ? -1.0 : v);
}

namespace {

/// Keeps only the largest-magnitude entry of axes[first..first+2].
void keepDominant(std::array<double, 6> &axes, int first)
{
    int best = first;
    for (int i = first + 1; i < first + 3; ++i) {
        if (std::abs(axes[i]) > std::abs(axes[best]))
            best = i;
    }
    for (int i = first; i < first + 3; ++i) {
        if (i != best)
            axes[i] = 0.0;
    }
}

} // namespace

InputSample applyInputSettings(const InputSample &sample, const InputSettings &settings)
{
    InputSample out = sample;
    double band = settings.deadBand;
    if (!(band > 0.0))
        band = 0.0;
    if (band > 0.5)
        band = 0.5;
    for (int i = 0; i < InputAxisCount; ++i) {
        const int src = settings.axisMap[i];
        double v = (src >= 0 && src < InputAxisCount) ? clampUnit(sample.axes[src]) : 0.0;
        if (settings.axisInvert[i])
            v = -v;
        const double mag = std::abs(v);
        v = mag <= band ? 0.0 : std::copysign((mag - band) / (1.0 - band), v);
        out.axes[i] = clampUnit(v);
    }
    if (settings.dominantAxis) {
        keepDominant(out.axes, AxisX);
        keepDominant(out.axes, AxisRx);
    }
    return out;
}

InputSample LatestSample::get() const
{
    std::lock_guard lock(m_mutex);
    return m_sample;
}

InputSample LatestSample::publish(InputSample s)
{
    std::lock_guard lock(m_mutex);
    s.sequence = m_sample.sequence + 1;
    m_sample = s;
    return s;
}

void LatestSample::refresh(std::chrono::steady_clock::time_point t)
{
    std::lock_guard lock(m_mutex);
    m_sample.time = std::max(m_sample.time, t);
}

bool LatestSample::neutralise(InputSample *out, std::uint32_t *releasedButtons)
{
    std::lock_guard lock(m_mutex);
    if (releasedButtons)
        *releasedButtons = m_sample.buttons;
    if (m_sample.isNeutral() && m_sample.buttons == 0) {
        if (out)
            *out = m_sample;
        return false;
    }
    m_sample.axes = {};
    m_sample.buttons = 0;
    m_sample.time = std::chrono::steady_clock::now();
    ++m_sample.sequence;
    if (out)
        *out = m_sample;
    return true;
}

} // namespace sc::drivers
