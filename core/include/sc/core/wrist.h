#pragma once
/// \file wrist.h
/// The active instrument's wrist (ICD-PICO v1 ranges): roll −180..180° (no wrap-around),
/// pitch −90..90°, yaw −90..90°, grip 0..1 (0 open, 1 closed), and their ICD integer counts
/// (millidegrees, permille).

#include <cstdint>

namespace sc::core {

/// Wrist pose in SI: angles in rad, grip as a fraction.
struct WristPose {
    double roll = 0.0;  ///< [rad], −π..π
    double pitch = 0.0; ///< [rad], −π/2..π/2
    double yaw = 0.0;   ///< [rad], −π/2..π/2
    double grip = 0.0;  ///< [0..1], 0 open, 1 closed
};

enum class WristStatus { Ok, InvalidInput, RollOutOfRange, PitchOutOfRange, YawOutOfRange, GripOutOfRange };

/// Plain-words description. Never null.
const char *describe(WristStatus s);

/// Range slack for validate() [rad | fraction]: absorbs rounding at the bounds.
inline constexpr double kWristTolerance = 1e-9;

/// Ok when every component is finite and within range (± kWristTolerance); otherwise the first
/// problem in the order InvalidInput, roll, pitch, yaw, grip.
WristStatus validate(const WristPose &pose);

/// ICD integers of a pose.
struct WristCounts {
    std::int32_t rollMdeg = 0;     ///< −180000..180000
    std::int32_t pitchMdeg = 0;    ///< −90000..90000
    std::int32_t yawMdeg = 0;      ///< −90000..90000
    std::int32_t gripPermille = 0; ///< 0..1000
};

/// Validates, then rounds to the nearest count (the result always lies in the ICD ranges).
/// On error `out` is left unchanged.
WristStatus toCounts(const WristPose &pose, WristCounts &out);

/// Pose from counts (no range check: telemetry is reported as is).
WristPose fromCounts(const WristCounts &c);

/// Clamps every component into its range (±inf to the bound, NaN to 0). For integrating operator
/// rates: explicit, the caller decides to use it.
WristPose clampToRange(const WristPose &pose);

} // namespace sc::core
