#include "test_input.h"

namespace sc::testing {

void TestInput::set(const std::array<double, 6> &axes, std::uint32_t buttons, Clock::time_point time)
{
    std::lock_guard lock(m_mutex);
    m_sample.axes = axes;
    m_sample.buttons = buttons;
    m_sample.time = time;
    ++m_sample.sequence;
}

void TestInput::setHeld(bool held)
{
    std::lock_guard lock(m_mutex);
    m_held = held;
}

drivers::InputSample TestInput::latest() const
{
    std::lock_guard lock(m_mutex);
    drivers::InputSample s = m_sample;
    if (m_held)
        s.time = Clock::now();
    return s;
}

} // namespace sc::testing
