#pragma once
/// \file config_schema.h
/// One definition of the joint keys of the configuration (robot.joints.q1..q3.*): name, unit,
/// member, range and description. The parser and the writer (config.cpp), the technician's
/// calibration form and the key table of docs/configuration.md are all made from this table
/// (tst_config checks the doc table against it).

#include "sc/core/robot_params.h"

#include <QString>

#include <span>

namespace sc::drivers {

struct JointFieldSpec {
    /// How the value is bounded when read (in the file's unit, deg for q1, mm for q2 and q3).
    enum class Bound {
        Travel,       ///< within the axis's mechanical range (±180°, the half rail, 0..2000 mm)
        AfterMin,     ///< like Travel, and above the field before it (travel_max > travel_min)
        WithinTravel, ///< within [travel_min, travel_max]
        AboveSoftMin, ///< within [soft_min, travel_max]
        Positive,     ///< > 0 and ≤ the cap
    };
    const char *name;       ///< "max_velocity"
    const char *rateSuffix; ///< after the unit: "", "_s", "_s2", "_s3"
    double core::JointLimits::*member;
    Bound bound;
    double angularCap, linearCap; ///< Positive: the largest value, deg… / mm…
    double angularSpan, linearSpan; ///< the calibration form's spin box range (±, or 0.. when not signed)
    bool signedValue;
    const char *label;       ///< the calibration form's row
    const char *description; ///< docs/configuration.md
};

/// Every joint field, in the order they are read (travel before soft limits).
std::span<const JointFieldSpec> jointFields();

/// The file key of \a field for joint \a axis (0 q1 in deg, 1 q2 and 2 q3 in mm): "max_velocity_mm_s".
QString jointFieldKey(int axis, const JointFieldSpec &field);
/// The unit shown for it: "deg", "mm/s²".
QString jointFieldUnit(int axis, const JointFieldSpec &field);
/// The factor from the file's unit to SI (rad or m).
double jointFieldScale(int axis);
/// The range rule of \a field in words, for the docs ("> 0, ≤ 114 deg/s; ≤ 2000 mm/s").
QString jointFieldRange(const JointFieldSpec &field);
/// The Markdown rows of the joint key table of docs/configuration.md (one per field).
QString jointFieldsMarkdown();

} // namespace sc::drivers
