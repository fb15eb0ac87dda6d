#pragma once
/// \file motion_law.h
/// The motion law of ICD-PLC v1 ("Motion law" and "Streaming"): rest-to-rest point-to-point
/// profiles (trapezoidal or jerk-limited S-curve, optionally synchronised) and the streaming
/// tracker. The simulated PLC and the console's planner both use this code, so a plan and its
/// simulation agree by construction. Units: whatever the caller uses consistently (SI here:
/// rad or m, per s, s², s³); time in s.
///
/// \note Allocation-free, exception-free and deterministic. Bad input gives a status, never NaN.

#include <array>
#include <cstdint>

namespace sc::core {

/// ICD PROFILE register.
enum class ProfileKind : std::uint8_t { Trapezoidal = 0, SCurve = 1 };

/// Limits of one axis. All must be > 0 and finite; maxJerk is only checked (and used) for SCurve.
struct AxisLimits {
    double maxVelocity = 0.0;     ///< [unit/s]
    double maxAcceleration = 0.0; ///< [unit/s²], also the deceleration
    double maxJerk = 0.0;         ///< [unit/s³]
};

/// Generator output at one instant.
struct MotionSample {
    double position = 0.0;     ///< [unit]
    double velocity = 0.0;     ///< [unit/s]
    double acceleration = 0.0; ///< [unit/s²]
};

enum class PlanStatus {
    Ok,
    InvalidLimits,   ///< a limit ≤ 0, NaN or infinite
    InvalidInput,    ///< non-finite position, unknown profile kind, bad axis mask (0 or > 7)
    InvalidDuration, ///< requested duration non-finite or shorter than the time-optimal one
};

/// Plain-words description. Never null.
const char *describe(PlanStatus s);

/// One axis, rest to rest: up to seven segments of constant jerk (S-curve) or three of constant
/// acceleration (trapezoid). Trivially copyable, no allocation. A default-constructed profile
/// rests at 0 with duration 0.
class AxisProfile {
public:
    /// Time-optimal profile from `start` to `target` under `limits`.
    /// Trapezoid: T = |d|/v + v/a, or 2√(|d|/a) when |d| < v²/a (peak velocity √(|d|·a)).
    /// S-curve: acceleration phases of jerk j, capped at a; peak acceleration √(v·j) when
    /// v < a²/j; peak velocity reduced for short moves. Zero-length moves have duration 0.
    /// On error `out` is left unchanged.
    static PlanStatus plan(double start, double target, const AxisLimits &limits, ProfileKind kind,
                           AxisProfile &out);

    /// Same limits, lower cruise velocity only, so that the profile lasts exactly `duration` [s]
    /// (ICD SYNC_MODE 1). `duration` shorter than the time-optimal one (beyond a relative 1e-12)
    /// → InvalidDuration. A zero-length move rests at `start` for `duration`.
    static PlanStatus planWithDuration(double start, double target, const AxisLimits &limits,
                                       ProfileKind kind, double duration, AxisProfile &out);

    /// Total duration [s].
    double duration() const { return m_duration; }
    /// Position, velocity, acceleration at time t [s] after the start; t < 0 → start at rest,
    /// t ≥ duration → target at rest. NaN t → start at rest.
    MotionSample sample(double t) const;

    double start() const { return m_start; }
    double target() const { return m_target; }
    /// Largest |velocity| reached [unit/s].
    double peakVelocity() const { return m_peakVelocity; }
    /// Largest |acceleration| reached [unit/s²].
    double peakAcceleration() const { return m_peakAcceleration; }
    ProfileKind kind() const { return m_kind; }
    /// Number of stored segments: 3 (trapezoid), 7 (S-curve), 0 at rest; some may last 0 s.
    int segmentCount() const { return m_segmentCount; }

private:
    static constexpr int kMaxSegments = 7;
    /// Fills the segments for peak velocity vp > 0 (cruising for whatever `duration` leaves), or
    /// a rest profile when vp ≤ 0 or start == target.
    void build(double start, double target, const AxisLimits &limits, ProfileKind kind,
               double peakVelocity, double duration);

    double m_start = 0.0;
    double m_target = 0.0;
    double m_duration = 0.0;
    double m_peakVelocity = 0.0;
    double m_peakAcceleration = 0.0;
    ProfileKind m_kind = ProfileKind::Trapezoidal;
    int m_segmentCount = 0;
    std::array<double, kMaxSegments> m_t0{};  ///< segment start times [s]
    std::array<double, kMaxSegments> m_p0{};  ///< position at segment start
    std::array<double, kMaxSegments> m_v0{};  ///< velocity at segment start
    std::array<double, kMaxSegments> m_a0{};  ///< acceleration at segment start
    std::array<double, kMaxSegments> m_jerk{};///< constant jerk in the segment
};

/// The ICD MOVE: AXIS_MASK (b0 = q1, b1 = q2, b2 = q3), PROFILE, SYNC_MODE.
struct MultiAxisMove {
    std::array<AxisProfile, 3> axes{};
    std::uint8_t mask = 0;
    double duration = 0.0; ///< longest axis duration [s]

    /// Plans the axes in `mask` from start to target; axes outside the mask rest at their start
    /// (their target is ignored). Synchronised: the longest time-optimal duration T sets the pace
    /// and every other masked axis lowers only its cruise velocity to last exactly T.
    /// mask 0 or > 7 → InvalidInput. On error `out` is left unchanged.
    static PlanStatus plan(const std::array<double, 3> &start, const std::array<double, 3> &target,
                           const std::array<AxisLimits, 3> &limits, std::uint8_t mask,
                           ProfileKind kind, bool synchronised, MultiAxisMove &out);

    /// All three axes at time t [s] from the start of the move.
    std::array<MotionSample, 3> sample(double t) const;
};

/// State of one streaming axis.
struct StreamState {
    double position = 0.0;     ///< [unit]
    double velocity = 0.0;     ///< [unit/s]
    double acceleration = 0.0; ///< acceleration applied during the last step [unit/s²]
};

/// ICD "Streaming": one PLC cycle of the time-optimal (bang-bang) tracker. Follows `target` with
/// |v| ≤ maxVelocity and |a| ≤ maxAcceleration (maxJerk ignored), the acceleration constant over
/// the step of `dt` [s]. Exact in discrete time: from rest it reaches a constant target at rest
/// without overshoot. A live maxVelocity below |velocity| is reached by decelerating at
/// maxAcceleration. Returns Ok, or on error leaves `out` at the input state with zero acceleration
/// (state made finite): InvalidLimits, InvalidDuration (dt ≤ 0 or non-finite), InvalidInput
/// (non-finite state; a non-finite target is treated as "stop as soon as possible" and reported).
PlanStatus streamStep(const StreamState &state, double target, const AxisLimits &limits, double dt,
                      StreamState &out);

/// Convenience form of the above; on error returns the (finite) input state at zero acceleration,
/// or, for a non-finite target, the braking step.
StreamState streamStep(const StreamState &state, double target, const AxisLimits &limits, double dt);

/// True when `limits` is valid for `kind` (all relevant limits > 0 and finite).
bool validLimits(const AxisLimits &limits, ProfileKind kind);

} // namespace sc::core
