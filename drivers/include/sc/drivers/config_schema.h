#pragma once
/// \file config_schema.h
/// One definition of the configuration's keys that hold one number or flag: the joint keys
/// (robot.joints.q1..q3.*) and the scalar keys of the other sections (plc.cycle_hz,
/// teleop.max_tip_speed_mm_s, …): name, unit, member, range and description. The parser and the
/// writer (config.cpp), the technician's calibration form and the key tables of
/// docs/configuration.md are all made from these tables (tst_config checks the doc tables).
/// Keys with a structure of their own (endpoints, strings, arrays, enums) are read by hand; the
/// numbers among them that the calibration form edits (the RCM, the tool offsets) take their
/// limits from here too, and the form's fields are calibrationFields().

#include "sc/core/robot_params.h"
#include "sc/drivers/config.h"

#include <QString>
#include <QStringList>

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

/// A key of a section that holds one number or flag.
struct ScalarKeySpec {
    enum class Kind {
        Number,   ///< within [min, max]
        Positive, ///< > 0 and ≤ max
        Integer,  ///< an integer within [min, max]
        Boolean,  ///< true or false
    };
    const char *section; ///< "teleop"
    const char *key;     ///< "max_tip_speed_mm_s" (the unit is in the name)
    Kind kind;
    double min, max;     ///< in the file's unit
    double scale;        ///< memory = file value × scale (e.g. mm → m: 1e-3)
    bool optional;       ///< may be absent (files written before it existed): then fallback
    double fallback;     ///< in the file's unit
    double (*get)(const Config &);
    void (*set)(Config &, double);
    const char *description;
};

/// Every scalar key, section by section.
std::span<const ScalarKeySpec> scalarKeys();
/// The key names of \a section ("teleop") in the table.
QStringList scalarKeyNames(const char *section);
/// The range rule of \a key in words ("50..1000", "> 0, ≤ 200", "true or false").
QString scalarKeyRange(const ScalarKeySpec &key);
/// The Markdown rows of the scalar key table of docs/configuration.md.
QString scalarKeysMarkdown();

/// The limits of the structured keys the parser reads by hand (in the file's unit); the parser
/// and structuredKeys()' range column both use them.
inline constexpr double kRailRadiusMaxMm = 5000.0;        ///< robot.rail_radius_mm: > 0, ≤
inline constexpr double kRcmLimitMm = 10000.0;            ///< robot.rcm_mm: each coordinate within ±
inline constexpr double kToolOffsetMaxMm = 2000.0;        ///< robot.tools.*.offset_m_mm: > 0, ≤
inline constexpr double kMinInsertionMaxMm = 1000.0;      ///< robot.tools.*.min_insertion_mm: 0..
inline constexpr double kValidationPointLimitMm = 10000.0; ///< validation.from_mm, to_mm: each coordinate within ±
inline constexpr double kToleranceMaxMrad = 1000.0;       ///< validation.position_tolerance.q1_mrad: > 0, ≤
inline constexpr double kToleranceMaxMm = 100.0;          ///< validation.position_tolerance.q2_mm, q3_mm: > 0, ≤

/// A number on the technician's calibration form that is not a joint field: the RCM, the tool
/// offsets, the PLC watchdog. The joint fields follow jointFields().
struct CalibrationFieldSpec {
    const char *key;   ///< the key as the configuration check names it: "robot.rcm_mm[0]", "plc.watchdog_ms"
    const char *row;   ///< the form row it sits in (fields of one row are consecutive): "RCM"
    const char *caption; ///< the field's name in its row ("x", "endoscope"), empty when alone
    const char *unit;  ///< "mm", "ms" (one per row)
    double min, max;   ///< the spin box range in the file's unit (the PLC watchdog's is wider than
                       ///< its rule, so that the check refuses an entry and says why)
    int decimals;      ///< 0: an integer field
    double scale;      ///< memory = shown × scale
    double (*get)(const Config &);
    void (*set)(Config &, double);
};

/// The calibration form's fields besides the joints, row by row.
std::span<const CalibrationFieldSpec> calibrationFields();

/// Keys with a structure of their own (an endpoint, a string, an enumeration, an array, an
/// object): config.cpp reads and checks them by hand; this table names them, once, for
/// docs/configuration.md and for tst_config, which checks that every key of the shipped defaults
/// is in one of the three tables (scalar, joint, structured) and every key here is in the defaults.
struct StructuredKeySpec {
    QStringList keys; ///< full keys as in the file ("plc.host", "plc.port"); `<tool>` stands for either tool
    QString meaning;
    QString range;
    bool optional = false; ///< may be absent from a file (then its default)
};
std::span<const StructuredKeySpec> structuredKeys();
/// The Markdown rows of the main key table of docs/configuration.md.
QString structuredKeysMarkdown();

} // namespace sc::drivers
