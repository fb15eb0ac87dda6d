#include "sc/core/wrist.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace sc::core {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kRollMax = kPi;        // [rad]
constexpr double kPitchMax = kPi / 2.0; // [rad]
constexpr double kYawMax = kPi / 2.0;   // [rad]
constexpr double kMdegPerRad = 180000.0 / kPi;

bool inRange(double x, double lo, double hi)
{
    return x >= lo - kWristTolerance && x <= hi + kWristTolerance;
}

std::int32_t toCount(double x, double scale, std::int32_t lo, std::int32_t hi)
{
    const double c = std::clamp(std::round(x * scale), static_cast<double>(lo), static_cast<double>(hi));
    return static_cast<std::int32_t>(c);
}

double clampOrZero(double x, double lo, double hi)
{
    return std::isnan(x) ? 0.0 : std::clamp(x, lo, hi);
}

} // namespace

const char *describe(WristStatus s)
{
    switch (s) {
    case WristStatus::Ok: return "ok";
    case WristStatus::InvalidInput: return "invalid wrist value (NaN or infinite)";
    case WristStatus::RollOutOfRange: return "roll outside -180..180 degrees";
    case WristStatus::PitchOutOfRange: return "pitch outside -90..90 degrees";
    case WristStatus::YawOutOfRange: return "yaw outside -90..90 degrees";
    case WristStatus::GripOutOfRange: return "grip outside 0..1";
    }
    return "unknown wrist status";
}

WristStatus validate(const WristPose &p)
{
    if (!std::isfinite(p.roll) || !std::isfinite(p.pitch) || !std::isfinite(p.yaw) || !std::isfinite(p.grip))
        return WristStatus::InvalidInput;
    if (!inRange(p.roll, -kRollMax, kRollMax))
        return WristStatus::RollOutOfRange;
    if (!inRange(p.pitch, -kPitchMax, kPitchMax))
        return WristStatus::PitchOutOfRange;
    if (!inRange(p.yaw, -kYawMax, kYawMax))
        return WristStatus::YawOutOfRange;
    if (!inRange(p.grip, 0.0, 1.0))
        return WristStatus::GripOutOfRange;
    return WristStatus::Ok;
}

WristStatus toCounts(const WristPose &pose, WristCounts &out)
{
    const WristStatus s = validate(pose);
    if (s != WristStatus::Ok)
        return s;
    out.rollMdeg = toCount(pose.roll, kMdegPerRad, -180000, 180000);
    out.pitchMdeg = toCount(pose.pitch, kMdegPerRad, -90000, 90000);
    out.yawMdeg = toCount(pose.yaw, kMdegPerRad, -90000, 90000);
    out.gripPermille = toCount(pose.grip, 1000.0, 0, 1000);
    return WristStatus::Ok;
}

WristPose fromCounts(const WristCounts &c)
{
    return WristPose{c.rollMdeg / kMdegPerRad, c.pitchMdeg / kMdegPerRad, c.yawMdeg / kMdegPerRad,
                     c.gripPermille / 1000.0};
}

WristPose clampToRange(const WristPose &p)
{
    return WristPose{clampOrZero(p.roll, -kRollMax, kRollMax), clampOrZero(p.pitch, -kPitchMax, kPitchMax),
                     clampOrZero(p.yaw, -kYawMax, kYawMax), clampOrZero(p.grip, 0.0, 1.0)};
}

} // namespace sc::core
