#pragma once
/// \file plc_parameters.h
/// The PLC parameters of ICD-PLC v1 (holding registers 2..5 and 16..57) in SI, their conversion to
/// ICD units (µrad, µm and their derivatives) and the range checks done before anything is sent.

#include "sc/core/robot_params.h"
#include "sc/drivers/plc_icd.h"

#include <QString>

#include <array>
#include <cstdint>
#include <optional>
#include <variant>

namespace sc::drivers {

/// Parameters of one axis. q1 in rad (rad/s, rad/s², rad/s³), q2 and q3 in m (m/s, m/s², m/s³).
struct PlcAxisParameters {
    double maxVelocity = 0.0;       ///< VMAX [rad/s | m/s]
    double maxAcceleration = 0.0;   ///< AMAX [rad/s² | m/s²]
    double maxJerk = 0.0;           ///< JMAX [rad/s³ | m/s³]
    double softMin = 0.0;           ///< SOFT_MIN [rad | m]
    double softMax = 0.0;           ///< SOFT_MAX [rad | m]
    double homeOffset = 0.0;        ///< HOME_OFFSET [rad | m]
    double maxFollowingError = 0.0; ///< FERROR [rad | m]
    bool operator==(const PlcAxisParameters &) const = default;
};

/// Everything the console writes after connecting (and on a calibration change).
struct PlcParameters {
    int watchdogMs = icd::kWatchdogDefault; ///< WATCHDOG_MS [ms], 50..1000
    std::array<PlcAxisParameters, icd::kAxisCount> axes{};
    bool operator==(const PlcParameters &) const = default;

    /// The robot's joint limits and home offsets with the given watchdog.
    static PlcParameters fromRobot(const core::RobotParams &robot, int watchdogMs);
};

/// The same parameters in ICD integer units, exactly as they sit in the registers.
struct PlcParameterImage {
    std::uint16_t watchdogMs = icd::kWatchdogDefault;
    std::array<std::int32_t, 3> vmax{}, amax{}, jmax{}, softMin{}, softMax{}, homeOffset{}, ferror{};
    bool operator==(const PlcParameterImage &) const = default;

    /// Writes registers 2 (WATCHDOG_MS) and 16..57 of a full holding image (58 registers).
    void store(std::array<std::uint16_t, icd::kHoldingCount> &holding) const;
    /// Reads them back from a full holding image.
    static PlcParameterImage load(const std::array<std::uint16_t, icd::kHoldingCount> &holding);
    PlcParameters toSi() const;
};

/// Converts SI parameters to ICD units and checks every ICD range: WATCHDOG_MS 50..1000, VMAX
/// 1..2e6, AMAX 1..2e7, JMAX 1..2e9, FERROR 1..1e5, SOFT_MIN ≤ SOFT_MAX and both and HOME_OFFSET
/// within the axis travel of `robot` (travelMin..travelMax), nothing NaN or infinite.
/// Returns the image, or a message naming the field and the value refused.
std::variant<PlcParameterImage, QString> toParameterImage(const PlcParameters &parameters,
                                                          const core::RobotParams &robot);

/// SI value → ICD units with a check that it is finite and fits an int32. Nothing on failure.
std::optional<std::int32_t> siToUnits(double si);
inline double unitsToSi(std::int64_t units) { return static_cast<double>(units) * icd::kSiPerUnit; }

} // namespace sc::drivers
