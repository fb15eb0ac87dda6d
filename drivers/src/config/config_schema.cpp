#include "sc/drivers/config_schema.h"

#include <array>
#include <numbers>

namespace sc::drivers {
namespace {

using B = JointFieldSpec::Bound;
using L = core::JointLimits;

constexpr std::array kJointFields{
    JointFieldSpec{"travel_min", "", &L::travelMin, B::Travel, 0, 0, 360.0, 5000.0, true, "Travel min",
                   "lower end of the axis's travel (the limit switch side)"},
    JointFieldSpec{"travel_max", "", &L::travelMax, B::AfterMin, 0, 0, 360.0, 5000.0, true, "Travel max",
                   "upper end of the travel; greater than travel_min"},
    JointFieldSpec{"soft_min", "", &L::softMin, B::WithinTravel, 0, 0, 360.0, 5000.0, true, "Soft limit min",
                   "lowest target the console and the PLC accept"},
    JointFieldSpec{"soft_max", "", &L::softMax, B::AboveSoftMin, 0, 0, 360.0, 5000.0, true, "Soft limit max",
                   "highest target the console and the PLC accept"},
    JointFieldSpec{"max_velocity", "_s", &L::maxVelocity, B::Positive, 114.0, 2000.0, 1000.0, 100000.0, false, "Max velocity",
                   "velocity limit of planned moves and teleoperation"},
    JointFieldSpec{"max_acceleration", "_s2", &L::maxAcceleration, B::Positive, 1145.0, 20000.0, 100000.0, 1.0e6, false,
                   "Max acceleration", "acceleration limit"},
    JointFieldSpec{"max_jerk", "_s3", &L::maxJerk, B::Positive, 114591.0, 2.0e6, 1.0e7, 1.0e8, false, "Max jerk",
                   "jerk limit of the S-curve profile"},
    JointFieldSpec{"max_following_error", "", &L::maxFollowingError, B::Positive, 5.72, 100.0, 100.0, 1000.0, false,
                   "Following-error limit", "setpoint − measured beyond this is a fault (PLC and console)"},
    JointFieldSpec{"home_offset", "", &L::homeOffset, B::WithinTravel, 0, 0, 360.0, 5000.0, true, "Home offset",
                   "position of the home sensor in the axis's frame"},
};

QString cap(double v)
{
    return QString::number(v, 'g', 7);
}

} // namespace

std::span<const JointFieldSpec> jointFields()
{
    return kJointFields;
}

QString jointFieldKey(int axis, const JointFieldSpec &field)
{
    return QLatin1String(field.name) + (axis == 0 ? QStringLiteral("_deg") : QStringLiteral("_mm")) + QLatin1String(field.rateSuffix);
}

QString jointFieldUnit(int axis, const JointFieldSpec &field)
{
    QString u = axis == 0 ? QStringLiteral("deg") : QStringLiteral("mm");
    const QLatin1String rate(field.rateSuffix);
    if (rate == QLatin1String("_s"))
        u += QStringLiteral("/s");
    else if (rate == QLatin1String("_s2"))
        u += QStringLiteral("/s²");
    else if (rate == QLatin1String("_s3"))
        u += QStringLiteral("/s³");
    return u;
}

double jointFieldScale(int axis)
{
    return axis == 0 ? std::numbers::pi / 180.0 : 1e-3;
}

QString jointFieldRange(const JointFieldSpec &field)
{
    switch (field.bound) {
    case B::Travel: return QStringLiteral("q1 within ±180°, q2 within the half rail πR, q3 within 0..2000 mm");
    case B::AfterMin: return QStringLiteral("as travel_min, and > travel_min");
    case B::WithinTravel: return QStringLiteral("within [travel_min, travel_max]");
    case B::AboveSoftMin: return QStringLiteral("within [soft_min, travel_max]");
    case B::Positive:
        return QStringLiteral("> 0; ≤ %1 %2 (q1), ≤ %3 %4 (q2, q3)")
            .arg(cap(field.angularCap), jointFieldUnit(0, field), cap(field.linearCap), jointFieldUnit(1, field));
    }
    return {};
}

QString jointFieldsMarkdown()
{
    QString out;
    for (const JointFieldSpec &f : jointFields())
        out += QStringLiteral("| `%1`, `%2` | %3 | %4 |\n").arg(jointFieldKey(0, f), jointFieldKey(1, f), QString::fromUtf8(f.description), jointFieldRange(f));
    return out;
}

} // namespace sc::drivers
