#pragma once
/// \file test_input.h
/// An input source the test sets directly (a 3D mouse, a jog pad): the axes, the buttons and
/// the time the sample says it was made. Thread-safe: the loop reads it on its own thread, and
/// latest() allocates nothing (tst_loop_allocations counts).

#include "sc/drivers/input.h"

#include <QString>

#include <array>
#include <chrono>
#include <cstdint>
#include <mutex>

namespace sc::testing {

inline constexpr std::uint32_t kClutch = 1u << 0; ///< the clutch button (bit 0)

class TestInput final : public drivers::InputSource {
public:
    using Clock = std::chrono::steady_clock;

    explicit TestInput(QString name = QStringLiteral("test input")) : m_name(std::move(name)) {}

    /// A new sample: \a axes, \a buttons, made at \a time.
    void set(const std::array<double, 6> &axes, std::uint32_t buttons, Clock::time_point time = Clock::now());
    /// Only the buttons, the axes at rest.
    void setButtons(std::uint32_t buttons) { set({}, buttons); }
    /// Held: every latest() carries the time of the call, as a live device that keeps sending
    /// (or the keyboard jog, which repeats its sample). Off: the time set() was given.
    void setHeld(bool held);

    drivers::InputSample latest() const override;
    QString name() const override { return m_name; }
    drivers::InputLinkState state() const override { return drivers::InputLinkState::Connected; }

private:
    QString m_name;
    mutable std::mutex m_mutex;
    drivers::InputSample m_sample;
    bool m_held = false;
};

} // namespace sc::testing
