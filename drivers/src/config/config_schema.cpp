#include "sc/drivers/config_schema.h"

#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <numbers>
#include <type_traits>
#include <vector>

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

template <auto Section, auto Field>
double getField(const Config &c)
{
    return static_cast<double>((c.*Section).*Field);
}

template <auto Section, auto Field>
void setField(Config &c, double v)
{
    auto &field = (c.*Section).*Field;
    using T = std::remove_reference_t<decltype(field)>;
    if constexpr (std::is_same_v<T, bool>)
        field = v != 0.0;
    else if constexpr (std::is_integral_v<T>)
        field = static_cast<T>(std::llround(v));
    else
        field = static_cast<T>(v);
}

using K = ScalarKeySpec::Kind;
constexpr double kMm = 1e-3;
constexpr double kDeg = std::numbers::pi / 180.0;

/// One row of the scalar table: the member as two template arguments (section, field).
template <auto Section, auto Field>
constexpr ScalarKeySpec scalar(const char *section, const char *key, K kind, double min, double max, double scale, const char *description,
                               bool optional = false, double fallback = 0.0)
{
    return {section, key, kind, min, max, scale, optional, fallback, &getField<Section, Field>, &setField<Section, Field>, description};
}

const std::array kScalarKeys{
    scalar<&Config::plc, &PlcSettings::cycleHz>("plc", "cycle_hz", K::Integer, 10, 1000, 1, "status read / command write rate [Hz]"),
    scalar<&Config::plc, &PlcSettings::responseTimeoutMs>("plc", "response_timeout_ms", K::Integer, 10, 1000, 1, "Modbus response timeout"),
    scalar<&Config::plc, &PlcSettings::watchdogMs>("plc", "watchdog_ms", K::Integer, 50, 1000, 1, "WATCHDOG_MS written to the PLC"),
    scalar<&Config::pico, &PicoSettings::commandTimeoutMs>("pico", "command_timeout_ms", K::Integer, 20, 2000, 1, "per-command answer timeout"),
    scalar<&Config::pico, &PicoSettings::pingHz>("pico", "ping_hz", K::Integer, 20, 100, 1, "keep-alive rate [Hz]"),
    scalar<&Config::camera, &CameraSettings::width>("camera", "width", K::Integer, 16, 7680, 1, "frame width asked of the camera [px]"),
    scalar<&Config::camera, &CameraSettings::height>("camera", "height", K::Integer, 16, 4320, 1, "frame height [px]"),
    scalar<&Config::camera, &CameraSettings::fps>("camera", "fps", K::Number, 1.0, 240.0, 1, "nominal frame rate [frames/s]"),
    scalar<&Config::recording, &RecordingSettings::splitBytes>("recording", "split_megabytes", K::Integer, 0, 1000000, 1e6,
                                                               "start a new file past this size (0: never)"),
    scalar<&Config::recording, &RecordingSettings::splitSeconds>("recording", "split_minutes", K::Integer, 0, 24 * 60, 60,
                                                                 "start a new file past this duration (0: never)"),
    scalar<&Config::recording, &RecordingSettings::minFreeBytes>("recording", "min_free_megabytes", K::Integer, 1, 1000000, 1e6,
                                                                 "stop recording below this free space (statvfs on the directory)"),
    scalar<&Config::recording, &RecordingSettings::caseMinutes>("recording", "case_minutes", K::Integer, 1, 24 * 60, 1,
                                                                "a case's length, for the self-test's space check", true, 240),
    scalar<&Config::input, &InputSettings::fullScale>("input", "full_scale", K::Positive, 0, 10000.0, 1, "raw 3D-mouse value that maps to ±1"),
    scalar<&Config::input, &InputSettings::deadBand>("input", "dead_band", K::Number, 0.0, 0.5, 1, "normalised deflection ignored around zero"),
    scalar<&Config::input, &InputSettings::dominantAxis>("input", "dominant_axis", K::Boolean, 0, 1, 1,
                                                         "keep only the largest translation and the largest rotation"),
    scalar<&Config::input, &InputSettings::clutchButton>("input", "clutch_button", K::Integer, -1, 31, 1, "the clutch (hold to move); −1 none"),
    scalar<&Config::input, &InputSettings::gripButton>("input", "grip_button", K::Integer, -1, 31, 1, "grip of the instrument; −1 none"),
    scalar<&Config::input, &InputSettings::estopButton>("input", "estop_button", K::Integer, -1, 31, 1, "E-stop on the 3D mouse; −1 none"),
    scalar<&Config::teleop, &TeleopSettings::loopHz>("teleop", "loop_hz", K::Integer, 50, 1000, 1, "control loop rate [Hz]"),
    scalar<&Config::teleop, &TeleopSettings::motionScale>("teleop", "motion_scale", K::Number, 0.05, 1.0, 1, "motion scale at start"),
    scalar<&Config::teleop, &TeleopSettings::maxTipSpeed>("teleop", "max_tip_speed_mm_s", K::Positive, 0, 200.0, kMm, "tip speed limit"),
    scalar<&Config::teleop, &TeleopSettings::maxWristRate>("teleop", "max_wrist_rate_deg_s", K::Positive, 0, 720.0, kDeg, "wrist rate limit"),
    scalar<&Config::teleop, &TeleopSettings::gripRate>("teleop", "grip_rate_permille_s", K::Positive, 0, 10000.0, 1e-3,
                                                       "grip rate, ‰ of full grip per second"),
    scalar<&Config::teleop, &TeleopSettings::slowdownZoneAngle>("teleop", "slowdown_zone_deg", K::Positive, 0, 45.0, kDeg,
                                                                "q1 slow-down zone before a soft limit"),
    scalar<&Config::teleop, &TeleopSettings::slowdownZoneLength>("teleop", "slowdown_zone_mm", K::Positive, 0, 100.0, kMm,
                                                                 "q2/q3/insertion slow-down zone"),
    scalar<&Config::teleop, &TeleopSettings::staleInputMs>("teleop", "stale_input_ms", K::Integer, 10, 1000, 1,
                                                           "clutch held and no input sample for longer: hold"),
    scalar<&Config::teleop, &TeleopSettings::refusalLimit>("teleop", "refusal_limit", K::Integer, 1, 50, 1,
                                                           "consecutive refused stream or wrist targets that make a Fault", true, 5),
    scalar<&Config::teleop, &TeleopSettings::videoHoldMs>("teleop", "video_hold_ms", K::Integer, 100, 5000, 1,
                                                          "no new camera frame for longer: teleoperation holds", true, 500),
    scalar<&Config::validation, &ValidationSettings::velocityRmsFraction>("validation", "velocity_rms_fraction", K::Positive, 0, 1.0, 1,
                                                                          "velocity RMS error, of the peak planned velocity"),
    scalar<&Config::validation, &ValidationSettings::accelerationRmsFraction>("validation", "acceleration_rms_fraction", K::Positive, 0, 1.0,
                                                                              1, "acceleration RMS error, of the acceleration limit"),
    scalar<&Config::validation, &ValidationSettings::durationFraction>("validation", "duration_fraction", K::Positive, 0, 1.0, 1,
                                                                       "duration error, of the planned duration"),
    scalar<&Config::validation, &ValidationSettings::durationSlackS>("validation", "duration_slack_ms", K::Number, 0.0, 10000.0, 1e-3,
                                                                     "duration error allowed on top of the fraction"),
    scalar<&Config::validation, &ValidationSettings::tipTolerance>("validation", "tip_tolerance_mm", K::Positive, 0, 100.0, kMm,
                                                                   "distance of the tip to B at the end"),
    scalar<&Config::technician, &TechnicianSettings::maxAttempts>("technician", "max_attempts", K::Integer, 1, 10, 1,
                                                                  "wrong PIN entries before a lock-out"),
    scalar<&Config::technician, &TechnicianSettings::lockoutS>("technician", "lockout_s", K::Integer, 1, 3600, 1,
                                                               "the first lock-out [s], doubled for each further one up to 24 h"),
    scalar<&Config::safety, &SafetySettings::homingTimeoutS>("safety", "homing_timeout_s", K::Integer, 1, 1800, 1,
                                                             "a homing still running after this long: Fault, axes stopped (HZ-019) [s]",
                                                             true, 240),
    scalar<&Config::ui, &UiSettings::fullscreen>("ui", "fullscreen", K::Boolean, 0, 1, 1, "open the window full screen instead of maximised"),
    scalar<&Config::dds, &DdsSettings::enabled>("dds", "enabled", K::Boolean, 0, 1, 1, "publish the robot's state on DDS (docs/dds.md)"),
    scalar<&Config::dds, &DdsSettings::domainId>("dds", "domain_id", K::Integer, 0, 232, 1, "DDS domain (ROS_DOMAIN_ID)"),
    scalar<&Config::dds, &DdsSettings::rateHz>("dds", "rate_hz", K::Integer, 1, 1000, 1, "state publication rate [Hz]"),
    scalar<&Config::dds, &DdsSettings::acceptCommands>("dds", "accept_commands", K::Boolean, 0, 1, 1,
                                                       "subscribe to servo_jp, servo_cp, state_command (still needs the operator's grant)"),
    scalar<&Config::dds, &DdsSettings::grantIdleS>("dds", "grant_idle_s", K::Integer, 1, 600, 1,
                                                   "remote control granted and no servo target for this long: the grant is revoked (HZ-045) [s]",
                                                   true, 30),
};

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

std::span<const ScalarKeySpec> scalarKeys()
{
    return kScalarKeys;
}

QStringList scalarKeyNames(const char *section)
{
    QStringList names;
    for (const ScalarKeySpec &k : kScalarKeys)
        if (std::strcmp(k.section, section) == 0)
            names << QLatin1String(k.key);
    return names;
}

QString scalarKeyRange(const ScalarKeySpec &key)
{
    QString range;
    switch (key.kind) {
    case K::Number: range = QStringLiteral("%1..%2").arg(cap(key.min), cap(key.max)); break;
    case K::Positive: range = QStringLiteral("> 0, ≤ %1").arg(cap(key.max)); break;
    case K::Integer: range = QStringLiteral("integer %1..%2").arg(cap(key.min), cap(key.max)); break;
    case K::Boolean: range = QStringLiteral("true or false"); break;
    }
    if (key.optional)
        range += QStringLiteral("; may be absent (%1)").arg(cap(key.fallback));
    return range;
}

QString scalarKeysMarkdown()
{
    QString out;
    for (const ScalarKeySpec &k : kScalarKeys)
        out += QStringLiteral("| `%1.%2` | %3 | %4 |\n").arg(QLatin1String(k.section), QLatin1String(k.key), QString::fromUtf8(k.description), scalarKeyRange(k));
    return out;
}

namespace {

template <int I>
double getRcm(const Config &c) { return c.robot.rcm[I]; }
template <int I>
void setRcm(Config &c, double v) { c.robot.rcm[I] = v; }
template <core::ToolProfile core::RobotParams::*Tool>
double getOffset(const Config &c) { return (c.robot.*Tool).offsetM; }
template <core::ToolProfile core::RobotParams::*Tool>
void setOffset(Config &c, double v) { (c.robot.*Tool).offsetM = v; }

const ScalarKeySpec &scalarKey(const char *section, const char *key)
{
    for (const ScalarKeySpec &k : kScalarKeys)
        if (std::strcmp(k.section, section) == 0 && std::strcmp(k.key, key) == 0)
            return k;
    std::abort(); // a key the table does not hold: a programming error caught by every test
}

} // namespace

std::span<const CalibrationFieldSpec> calibrationFields()
{
    using R = core::RobotParams;
    static const ScalarKeySpec &watchdog = scalarKey("plc", "watchdog_ms");
    static const std::array fields{
        CalibrationFieldSpec{"robot.rcm_mm[0]", "RCM", "x", "mm", -kRcmLimitMm, kRcmLimitMm, 3, kMm, &getRcm<0>, &setRcm<0>},
        CalibrationFieldSpec{"robot.rcm_mm[1]", "RCM", "y", "mm", -kRcmLimitMm, kRcmLimitMm, 3, kMm, &getRcm<1>, &setRcm<1>},
        CalibrationFieldSpec{"robot.rcm_mm[2]", "RCM", "z", "mm", -kRcmLimitMm, kRcmLimitMm, 3, kMm, &getRcm<2>, &setRcm<2>},
        CalibrationFieldSpec{"robot.tools.endoscope.offset_m_mm", "Endoscope offset m", "", "mm", 0.0,
                             kToolOffsetMaxMm, 3, kMm, &getOffset<&R::endoscope>, &setOffset<&R::endoscope>},
        CalibrationFieldSpec{"robot.tools.instrument.offset_m_mm", "Instrument offset m", "", "mm", 0.0,
                             kToolOffsetMaxMm, 3, kMm, &getOffset<&R::instrument>, &setOffset<&R::instrument>},
        CalibrationFieldSpec{"plc.watchdog_ms", "PLC watchdog", "", "ms", 0.0, 5.0 * watchdog.max, 0, watchdog.scale, watchdog.get,
                             watchdog.set},
    };
    return fields;
}

std::span<const StructuredKeySpec> structuredKeys()
{
    auto keys = [](std::initializer_list<const char *> k) {
        QStringList out;
        for (const char *key : k)
            out << QLatin1String(key);
        return out;
    };
    static const std::vector<StructuredKeySpec> table{
        {keys({"schema_version"}), QStringLiteral("format version"),
         QStringLiteral("%1 (version 1 is read; its SHA-256 PIN is dropped, see below)").arg(Config::kSchemaVersion)},
        {keys({"revision"}), QStringLiteral("incremented on every save"), QStringLiteral("≥ 1")},
        {keys({"robot.rail_radius_mm"}), QStringLiteral("R"), QStringLiteral("> 0, ≤ %1").arg(cap(kRailRadiusMaxMm))},
        {keys({"robot.rcm_mm"}), QStringLiteral("RCM in the base frame"), QStringLiteral("3 numbers, each within ±%1").arg(cap(kRcmLimitMm))},
        {keys({"robot.active_tool"}), QStringLiteral("`endoscope` or `instrument` (the instrument uses the Pico)"), QString()},
        {keys({"robot.tools.<tool>.offset_m_mm"}), QStringLiteral("the tool offset m: q3 = (R − m) + insertion"),
         QStringLiteral("> 0, ≤ %1").arg(cap(kToolOffsetMaxMm))},
        {keys({"robot.tools.<tool>.min_insertion_mm"}), QStringLiteral("smallest insertion during teleoperation"), QStringLiteral("0..%1").arg(cap(kMinInsertionMaxMm))},
        {keys({"plc.host", "plc.port"}), QStringLiteral("PLC endpoint"), QStringLiteral("port 1..65535")},
        {keys({"pico.host", "pico.port", "pico.token"}), QStringLiteral("Pico endpoint and shared secret"),
         QStringLiteral("token 1..64 of `[A-Za-z0-9_-]`")},
        {keys({"camera.source"}), QStringLiteral("camera (docs/camera.md); its size and rate are scalar keys below"), QStringLiteral("not empty")},
        {keys({"recording.directory", "recording.codec", "recording.container"}),
         QStringLiteral("where, FOURCC, container; split and space keys below"),
         QStringLiteral("container `mkv`, `avi`, `mp4`; MJPG into `mp4` is refused (not crash-safe, see docs/camera.md)")},
        {keys({"input.axis_map", "input.axis_invert"}),
         QStringLiteral("which device axis drives each output, inverted or not (6 each)"),
         QStringLiteral("`axis_map` uses each device axis once; a button (below) has one function")},
        {keys({"validation.from_mm", "validation.to_mm"}), QStringLiteral("the points A and B of the validation (base frame)"),
         QStringLiteral("3 numbers each, within ±%1").arg(cap(kValidationPointLimitMm))},
        {keys({"validation.position_tolerance.q1_mrad", "validation.position_tolerance.q2_mm", "validation.position_tolerance.q3_mm"}),
         QStringLiteral("the position tolerance per joint; the other tolerances are scalar keys below"),
         QStringLiteral("> 0; ≤ %1 mrad, ≤ %2 mm").arg(cap(kToleranceMaxMrad), cap(kToleranceMaxMm))},
        {keys({"technician.pin_hash"}),
         QStringLiteral("Argon2id hash of the PIN (`$argon2id$v=19$m=262144,t=3,p=1$salt$hash`), or `\"\"` for none (nothing unlocks)"),
         QStringLiteral("written by the console only")},
        {keys({"safety.require_self_test"}),
         QStringLiteral("teleoperation without a passed self-test in this session: `off`, `warn`, `block` (docs/self-test.md)"),
         QStringLiteral("default `warn`; may be absent, as may the section"), true},
        {keys({"dds.namespace"}),
         QStringLiteral("ROS 2 namespace: topics `/<namespace>/<topic>`, on the wire `rt/<namespace>/<topic>`"),
         QStringLiteral("letters, digits, `_`, a letter first, up to 4 tokens separated by `/`; default `surgeon_console`"), true},
        {keys({"dds.interface"}),
         QStringLiteral("the one network interface DDS uses: an address (`127.0.0.1`) or a name (`eth1`); on loopback without multicast"),
         QStringLiteral("1..64 of `[A-Za-z0-9.:_-]`, default `127.0.0.1`"), true},
    };
    return table;
}

QString structuredKeysMarkdown()
{
    QString out;
    for (const StructuredKeySpec &k : structuredKeys()) {
        QStringList quoted;
        for (const QString &key : k.keys)
            quoted << QStringLiteral("`%1`").arg(key);
        out += QStringLiteral("| %1 | %2 | %3 |\n").arg(quoted.join(QStringLiteral(", ")), k.meaning, k.range);
    }
    return out;
}

QString jointFieldsMarkdown()
{
    QString out;
    for (const JointFieldSpec &f : jointFields())
        out += QStringLiteral("| `%1`, `%2` | %3 | %4 |\n").arg(jointFieldKey(0, f), jointFieldKey(1, f), QString::fromUtf8(f.description), jointFieldRange(f));
    return out;
}

} // namespace sc::drivers
