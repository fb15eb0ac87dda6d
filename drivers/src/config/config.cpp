#include "sc/drivers/config.h"

#include "sc/drivers/bounded_file.h"
#include "sc/drivers/config_schema.h"
#include "sc/drivers/technician_access.h"

#include <QDir>
#include <QFile>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QRegularExpression>
#include <QSaveFile>
#include <QSet>

#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>

namespace sc::drivers {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kMm = 1e-3;

struct Refused {
    ConfigError error;
};

QString describe(const QJsonValue &v)
{
    switch (v.type()) {
    case QJsonValue::Null: return QStringLiteral("null");
    case QJsonValue::Bool: return v.toBool() ? QStringLiteral("true") : QStringLiteral("false");
    case QJsonValue::Double: return QString::number(v.toDouble(), 'g', 12);
    case QJsonValue::String: return QLatin1Char('"') + v.toString() + QLatin1Char('"');
    case QJsonValue::Array: return QStringLiteral("[array]");
    case QJsonValue::Object: return QStringLiteral("{object}");
    case QJsonValue::Undefined: return QString();
    }
    return QString();
}

/// "must be ≤ 5000", "must be ≥ 1", "must be within [10, 1000]": only the bounds that exist.
QString describeRange(double min, double max)
{
    const bool lo = min > -std::numeric_limits<double>::max();
    const bool hi = max < std::numeric_limits<double>::max();
    if (lo && hi)
        return QStringLiteral("must be within [%1, %2]").arg(min).arg(max);
    if (hi)
        return QStringLiteral("must be ≤ %1").arg(max);
    if (lo)
        return QStringLiteral("must be ≥ %1").arg(min);
    return QStringLiteral("must be a number");
}

[[noreturn]] void refuse(const QString &key, const QString &value, const QString &reason)
{
    throw Refused{ConfigError{key, value, reason}};
}

/// Reads one JSON object, naming every key by its dotted path in errors.
class Reader {
public:
    Reader(QJsonObject object, QString path) : m_object(std::move(object)), m_path(std::move(path)) {}

    QString keyPath(const QString &key) const
    {
        return m_path.isEmpty() ? key : m_path + QLatin1Char('.') + key;
    }

    QJsonValue value(const QString &key) const
    {
        const auto it = m_object.constFind(key);
        if (it == m_object.constEnd())
            refuse(keyPath(key), QString(), QStringLiteral("missing key"));
        return *it;
    }

    Reader object(const QString &key) const
    {
        const QJsonValue v = value(key);
        if (!v.isObject())
            refuse(keyPath(key), describe(v), QStringLiteral("wrong type: expected an object"));
        return Reader(v.toObject(), keyPath(key));
    }

    double number(const QString &key, double min, double max) const
    {
        const QJsonValue v = value(key);
        if (!v.isDouble())
            refuse(keyPath(key), describe(v), QStringLiteral("wrong type: expected a number"));
        const double d = v.toDouble();
        if (!std::isfinite(d))
            refuse(keyPath(key), describe(v), QStringLiteral("not a finite number"));
        if (d < min || d > max)
            refuse(keyPath(key), describe(v), QStringLiteral("out of range: ") + describeRange(min, max));
        return d;
    }

    /// A number strictly greater than zero and at most \a max.
    double positive(const QString &key, double max) const
    {
        const double d = number(key, -std::numeric_limits<double>::max(), max);
        if (d <= 0.0)
            refuse(keyPath(key), describe(value(key)), QStringLiteral("out of range: must be > 0"));
        return d;
    }

    int integer(const QString &key, int min, int max) const
    {
        const double d = number(key, min, max);
        if (d != std::floor(d))
            refuse(keyPath(key), describe(value(key)), QStringLiteral("wrong type: expected an integer"));
        return static_cast<int>(d);
    }

    bool contains(const QString &key) const { return m_object.contains(key); }

    /// An integer that files written before it existed may lack: \a fallback when absent.
    int integerOr(const QString &key, int min, int max, int fallback) const
    {
        return m_object.contains(key) ? integer(key, min, max) : fallback;
    }

    bool boolean(const QString &key) const
    {
        const QJsonValue v = value(key);
        if (!v.isBool())
            refuse(keyPath(key), describe(v), QStringLiteral("wrong type: expected true or false"));
        return v.toBool();
    }

    QString string(const QString &key) const
    {
        const QJsonValue v = value(key);
        if (!v.isString())
            refuse(keyPath(key), describe(v), QStringLiteral("wrong type: expected a string"));
        return v.toString();
    }

    QJsonArray array(const QString &key, qsizetype size) const
    {
        const QJsonValue v = value(key);
        if (!v.isArray())
            refuse(keyPath(key), describe(v), QStringLiteral("wrong type: expected an array"));
        const QJsonArray a = v.toArray();
        if (a.size() != size)
            refuse(keyPath(key), describe(v),
                   QStringLiteral("wrong size: expected %1 elements, got %2").arg(size).arg(a.size()));
        return a;
    }

    Eigen::Vector3d vector3(const QString &key, double limit) const
    {
        const QJsonArray a = array(key, 3);
        Eigen::Vector3d out;
        for (int i = 0; i < 3; ++i) {
            const QString k = keyPath(key) + QStringLiteral("[%1]").arg(i);
            if (!a[i].isDouble())
                refuse(k, describe(a[i]), QStringLiteral("wrong type: expected a number"));
            const double d = a[i].toDouble();
            if (!std::isfinite(d))
                refuse(k, describe(a[i]), QStringLiteral("not a finite number"));
            if (std::abs(d) > limit)
                refuse(k, describe(a[i]), QStringLiteral("out of range: must be within ±%1").arg(limit));
            out[i] = d;
        }
        return out;
    }

    void rejectUnknown(const QStringList &known) const
    {
        for (auto it = m_object.constBegin(); it != m_object.constEnd(); ++it)
            if (!known.contains(it.key()))
                refuse(keyPath(it.key()), describe(it.value()), QStringLiteral("unknown key"));
    }

private:
    QJsonObject m_object;
    QString m_path;
};

Endpoint readEndpoint(const Reader &r)
{
    Endpoint e;
    e.host = r.string(QStringLiteral("host"));
    if (e.host.trimmed().isEmpty() || e.host.contains(QLatin1Char(' ')))
        refuse(r.keyPath(QStringLiteral("host")), describe(e.host), QStringLiteral("must be a host name or address"));
    e.port = static_cast<quint16>(r.integer(QStringLiteral("port"), 1, 65535));
    return e;
}

/// One joint from its object, by the schema (config_schema.h): keys carry the unit of the file,
/// memory is SI. \a axis 0 q1 (deg), 1 q2 and 2 q3 (mm); travel within [travelLo, travelHi].
core::JointLimits readJoint(const Reader &r, int axis, double travelLo, double travelHi)
{
    using B = JointFieldSpec::Bound;
    const double k = jointFieldScale(axis);
    core::JointLimits j;
    QStringList known;
    double previous = 0.0;
    for (const JointFieldSpec &f : jointFields()) {
        const QString key = jointFieldKey(axis, f);
        known << key;
        double v = 0.0;
        switch (f.bound) {
        case B::Travel: v = r.number(key, travelLo, travelHi); break;
        case B::AfterMin:
            v = r.number(key, travelLo, travelHi);
            if (v <= previous)
                refuse(r.keyPath(key), QString::number(v), QStringLiteral("out of range: must be greater than %1").arg(known.value(known.size() - 2)));
            break;
        case B::WithinTravel: v = r.number(key, j.travelMin / k, j.travelMax / k); break;
        case B::AboveSoftMin: v = r.number(key, j.softMin / k, j.travelMax / k); break;
        case B::Positive: v = r.positive(key, axis == 0 ? f.angularCap : f.linearCap); break;
        }
        j.*f.member = v * k;
        previous = v;
    }
    r.rejectUnknown(known);
    return j;
}

core::ToolProfile readTool(const Reader &r, bool usesPico)
{
    core::ToolProfile t;
    t.offsetM = r.positive(QStringLiteral("offset_m_mm"), kToolOffsetMaxMm) * kMm;
    t.minInsertion = r.number(QStringLiteral("min_insertion_mm"), 0.0, kMinInsertionMaxMm) * kMm;
    t.usesPico = usesPico;
    r.rejectUnknown({QStringLiteral("offset_m_mm"), QStringLiteral("min_insertion_mm")});
    return t;
}

/// The scalar keys of \a section (config_schema.h), read from \a r into \a c.
void readScalars(const Reader &r, const char *section, Config &c)
{
    using K = ScalarKeySpec::Kind;
    for (const ScalarKeySpec &k : scalarKeys()) {
        if (std::strcmp(k.section, section) != 0)
            continue;
        const QString key = QLatin1String(k.key);
        double v = 0.0;
        switch (k.kind) {
        case K::Number: v = r.number(key, k.min, k.max); break;
        case K::Positive: v = r.positive(key, k.max); break;
        case K::Integer:
            v = k.optional ? r.integerOr(key, static_cast<int>(k.min), static_cast<int>(k.max), static_cast<int>(k.fallback))
                           : r.integer(key, static_cast<int>(k.min), static_cast<int>(k.max));
            break;
        case K::Boolean: v = r.boolean(key) ? 1.0 : 0.0; break;
        }
        k.set(c, v * k.scale);
    }
}

/// Refuses a key of \a r that is neither one of \a section's scalar keys nor in \a others.
void rejectUnknown(const Reader &r, const char *section, QStringList others)
{
    r.rejectUnknown(others << scalarKeyNames(section));
}

/// The scalar keys of \a section into \a o, in the file's units.
void writeScalars(QJsonObject &o, const char *section, const Config &c)
{
    using K = ScalarKeySpec::Kind;
    for (const ScalarKeySpec &k : scalarKeys()) {
        if (std::strcmp(k.section, section) != 0)
            continue;
        const double v = k.get(c) / k.scale;
        const QString key = QLatin1String(k.key);
        if (k.kind == K::Boolean)
            o.insert(key, v != 0.0);
        else if (k.kind == K::Integer)
            o.insert(key, static_cast<qint64>(std::llround(v)));
        else
            o.insert(key, v);
    }
}

Config parse(const QJsonObject &root)
{
    const Reader top(root, QString());
    Config c;
    c.schemaVersion = top.integer(QStringLiteral("schema_version"), 0, 1000);
    if (c.schemaVersion != Config::kSchemaVersion && c.schemaVersion != 1)
        refuse(QStringLiteral("schema_version"), QString::number(c.schemaVersion),
               QStringLiteral("unsupported schema version: this console reads versions 1 and %1").arg(Config::kSchemaVersion));
    c.revision = top.integer(QStringLiteral("revision"), 1, std::numeric_limits<int>::max());

    const Reader robot = top.object(QStringLiteral("robot"));
    c.robot.railRadius = robot.positive(QStringLiteral("rail_radius_mm"), kRailRadiusMaxMm) * kMm;
    c.robot.rcm = robot.vector3(QStringLiteral("rcm_mm"), kRcmLimitMm) * kMm;
    const QString tool = robot.string(QStringLiteral("active_tool"));
    if (tool == QLatin1String("endoscope"))
        c.robot.activeTool = core::ToolKind::Endoscope;
    else if (tool == QLatin1String("instrument"))
        c.robot.activeTool = core::ToolKind::Instrument;
    else
        refuse(robot.keyPath(QStringLiteral("active_tool")), describe(tool),
               QStringLiteral("must be \"endoscope\" or \"instrument\""));
    const Reader tools = robot.object(QStringLiteral("tools"));
    c.robot.endoscope = readTool(tools.object(QStringLiteral("endoscope")), false);
    c.robot.instrument = readTool(tools.object(QStringLiteral("instrument")), true);
    tools.rejectUnknown({QStringLiteral("endoscope"), QStringLiteral("instrument")});
    const Reader joints = robot.object(QStringLiteral("joints"));
    c.robot.joints[0] = readJoint(joints.object(QStringLiteral("q1")), 0, -180.0, 180.0);
    // q2 is an arc length on the rail: at most a half circle (ψ from −90° to +90°).
    const double halfArcMm = std::numbers::pi * c.robot.railRadius / kMm;
    c.robot.joints[1] = readJoint(joints.object(QStringLiteral("q2")), 1, 0.0, halfArcMm + 1e-6);
    c.robot.joints[2] = readJoint(joints.object(QStringLiteral("q3")), 2, 0.0, 2000.0);
    joints.rejectUnknown({QStringLiteral("q1"), QStringLiteral("q2"), QStringLiteral("q3")});
    robot.rejectUnknown({QStringLiteral("rail_radius_mm"), QStringLiteral("rcm_mm"), QStringLiteral("active_tool"),
                         QStringLiteral("tools"), QStringLiteral("joints")});

    const Reader plc = top.object(QStringLiteral("plc"));
    c.plc.endpoint = readEndpoint(plc);
    readScalars(plc, "plc", c);
    rejectUnknown(plc, "plc", {QStringLiteral("host"), QStringLiteral("port")});

    const Reader pico = top.object(QStringLiteral("pico"));
    c.pico.endpoint = readEndpoint(pico);
    c.pico.token = pico.string(QStringLiteral("token"));
    static const QRegularExpression tokenRe(QStringLiteral("^[A-Za-z0-9_-]{1,64}$"));
    if (!tokenRe.match(c.pico.token).hasMatch())
        refuse(pico.keyPath(QStringLiteral("token")), describe(c.pico.token),
               QStringLiteral("must be 1..64 characters of [A-Za-z0-9_-]"));
    readScalars(pico, "pico", c);
    rejectUnknown(pico, "pico", {QStringLiteral("host"), QStringLiteral("port"), QStringLiteral("token")});

    const Reader cam = top.object(QStringLiteral("camera"));
    c.camera.source = cam.string(QStringLiteral("source"));
    if (c.camera.source.trimmed().isEmpty())
        refuse(cam.keyPath(QStringLiteral("source")), describe(c.camera.source), QStringLiteral("must not be empty"));
    readScalars(cam, "camera", c);
    rejectUnknown(cam, "camera", {QStringLiteral("source")});

    const Reader rec = top.object(QStringLiteral("recording"));
    c.recording.directory = rec.string(QStringLiteral("directory"));
    if (c.recording.directory.trimmed().isEmpty())
        refuse(rec.keyPath(QStringLiteral("directory")), describe(c.recording.directory), QStringLiteral("must not be empty"));
    c.recording.codec = rec.string(QStringLiteral("codec"));
    if (c.recording.codec.size() != 4)
        refuse(rec.keyPath(QStringLiteral("codec")), describe(c.recording.codec), QStringLiteral("must be a four-character FOURCC"));
    c.recording.container = rec.string(QStringLiteral("container"));
    static const QStringList containers{QStringLiteral("mkv"), QStringLiteral("avi"), QStringLiteral("mp4")};
    if (!containers.contains(c.recording.container))
        refuse(rec.keyPath(QStringLiteral("container")), describe(c.recording.container),
               QStringLiteral("must be one of mkv, avi, mp4"));
    if (c.recording.codec.compare(QLatin1String("MJPG"), Qt::CaseInsensitive) == 0
        && c.recording.container.compare(QLatin1String("mp4"), Qt::CaseInsensitive) == 0)
        refuse(rec.keyPath(QStringLiteral("container")), describe(c.recording.container),
               QStringLiteral("MJPG cannot be recorded into .mp4 (not crash-safe: its index is written only when the file "
                              "is closed); use mkv"));
    readScalars(rec, "recording", c);
    rejectUnknown(rec, "recording", {QStringLiteral("directory"), QStringLiteral("codec"), QStringLiteral("container")});

    const Reader in = top.object(QStringLiteral("input"));
    readScalars(in, "input", c);
    const QJsonArray map = in.array(QStringLiteral("axis_map"), 6);
    const QJsonArray inv = in.array(QStringLiteral("axis_invert"), 6);
    for (int i = 0; i < 6; ++i) {
        const QString k = in.keyPath(QStringLiteral("axis_map[%1]").arg(i));
        if (!map[i].isDouble() || map[i].toDouble() != std::floor(map[i].toDouble()))
            refuse(k, describe(map[i]), QStringLiteral("wrong type: expected an integer"));
        if (map[i].toInt() < 0 || map[i].toInt() > 5)
            refuse(k, describe(map[i]), QStringLiteral("out of range: must be within [0, 5]"));
        c.input.axisMap[i] = map[i].toInt();
        for (int j = 0; j < i; ++j)
            if (c.input.axisMap[j] == c.input.axisMap[i])
                refuse(k, describe(map[i]),
                       QStringLiteral("device axis %1 already drives output axis %2: each device axis may drive one output")
                           .arg(c.input.axisMap[i]).arg(j));
        if (!inv[i].isBool())
            refuse(in.keyPath(QStringLiteral("axis_invert[%1]").arg(i)), describe(inv[i]),
                   QStringLiteral("wrong type: expected true or false"));
        c.input.axisInvert[i] = inv[i].toBool();
    }
    for (const auto &[name, b] : {std::pair{QStringLiteral("grip_button"), c.input.gripButton},
                                  std::pair{QStringLiteral("estop_button"), c.input.estopButton}}) {
        if (b >= 0 && (b == c.input.clutchButton || (name == QLatin1String("estop_button") && b == c.input.gripButton)))
            refuse(in.keyPath(name), QString::number(b), QStringLiteral("button already assigned to another function"));
    }
    rejectUnknown(in, "input", {QStringLiteral("axis_map"), QStringLiteral("axis_invert")});

    const Reader tel = top.object(QStringLiteral("teleop"));
    readScalars(tel, "teleop", c);
    rejectUnknown(tel, "teleop", {});

    const Reader val = top.object(QStringLiteral("validation"));
    c.validation.from = val.vector3(QStringLiteral("from_mm"), kValidationPointLimitMm) * kMm;
    c.validation.to = val.vector3(QStringLiteral("to_mm"), kValidationPointLimitMm) * kMm;
    const Reader ptol = val.object(QStringLiteral("position_tolerance"));
    c.validation.positionTolerance = {ptol.positive(QStringLiteral("q1_mrad"), kToleranceMaxMrad) * 1e-3,
                                      ptol.positive(QStringLiteral("q2_mm"), kToleranceMaxMm) * kMm,
                                      ptol.positive(QStringLiteral("q3_mm"), kToleranceMaxMm) * kMm};
    ptol.rejectUnknown({QStringLiteral("q1_mrad"), QStringLiteral("q2_mm"), QStringLiteral("q3_mm")});
    readScalars(val, "validation", c);
    rejectUnknown(val, "validation", {QStringLiteral("from_mm"), QStringLiteral("to_mm"), QStringLiteral("position_tolerance")});

    const Reader tech = top.object(QStringLiteral("technician"));
    if (c.schemaVersion == 1) {
        // Version 1 kept a salted SHA-256 of the PIN, which falls to brute force: it is read
        // (so nothing else in the file is lost) but never trusted. No PIN is configured until
        // one is set with --set-pin, which writes version 2.
        static const QRegularExpression hexRe(QStringLiteral("^[0-9a-f]+$"));
        for (const char *k : {"pin_salt", "pin_sha256"}) {
            const QString v = tech.string(QLatin1String(k));
            if (v.isEmpty() || !hexRe.match(v).hasMatch())
                refuse(tech.keyPath(QLatin1String(k)), describe(v), QStringLiteral("must be lower-case hex digits"));
        }
        c.technician.pinHash.clear();
        c.technician.legacyPinDropped = true;
        c.schemaVersion = Config::kSchemaVersion;
    } else {
        c.technician.pinHash = tech.string(QStringLiteral("pin_hash"));
        if (!c.technician.pinHash.isEmpty() && !isPinHash(c.technician.pinHash))
            refuse(tech.keyPath(QStringLiteral("pin_hash")), describe(c.technician.pinHash),
                   QStringLiteral("must be an Argon2id hash string (\"$argon2id$v=19$m=…\") or \"\" for none; "
                                  "set the PIN with surgeon-console --config FILE --set-pin"));
    }
    readScalars(tech, "technician", c);
    rejectUnknown(tech, "technician",
                  c.technician.legacyPinDropped ? QStringList{QStringLiteral("pin_salt"), QStringLiteral("pin_sha256")}
                                                : QStringList{QStringLiteral("pin_hash")});

    if (root.contains(QStringLiteral("safety"))) { // optional: files written before it existed lack it
        const Reader safety = top.object(QStringLiteral("safety"));
        // Each key of the section may be absent too (a file that sets only homing_timeout_s).
        const QString rule = safety.contains(QStringLiteral("require_self_test")) ? safety.string(QStringLiteral("require_self_test"))
                                                                                  : QStringLiteral("warn");
        if (rule == QLatin1String("off"))
            c.safety.requireSelfTest = SafetySettings::SelfTestRule::Off;
        else if (rule == QLatin1String("warn"))
            c.safety.requireSelfTest = SafetySettings::SelfTestRule::Warn;
        else if (rule == QLatin1String("block"))
            c.safety.requireSelfTest = SafetySettings::SelfTestRule::Block;
        else
            refuse(safety.keyPath(QStringLiteral("require_self_test")), describe(rule), QStringLiteral("must be \"off\", \"warn\" or \"block\""));
        readScalars(safety, "safety", c);
        rejectUnknown(safety, "safety", {QStringLiteral("require_self_test")});
    }
    if (root.contains(QStringLiteral("ui"))) { // optional, like safety
        const Reader ui = top.object(QStringLiteral("ui"));
        readScalars(ui, "ui", c);
        rejectUnknown(ui, "ui", {});
    }
    if (root.contains(QStringLiteral("dds"))) { // optional: files written before it existed lack it
        const Reader dds = top.object(QStringLiteral("dds"));
        readScalars(dds, "dds", c);
        c.dds.ns = dds.string(QStringLiteral("namespace"));
        // A ROS 2 name token: a letter first, then letters, digits and underscores; '/' separates tokens.
        static const QRegularExpression nsRe(QStringLiteral("^[A-Za-z][A-Za-z0-9_]{0,62}(/[A-Za-z][A-Za-z0-9_]{0,62}){0,3}$"));
        if (!nsRe.match(c.dds.ns).hasMatch() || c.dds.ns.contains(QStringLiteral("__")))
            refuse(dds.keyPath(QStringLiteral("namespace")), describe(c.dds.ns),
                   QStringLiteral("must be a ROS 2 namespace: letters, digits and '_', starting with a letter, tokens separated by '/'"));
        c.dds.interface = dds.string(QStringLiteral("interface"));
        static const QRegularExpression ifRe(QStringLiteral("^[A-Za-z0-9.:_-]{1,64}$"));
        if (!ifRe.match(c.dds.interface).hasMatch())
            refuse(dds.keyPath(QStringLiteral("interface")), describe(c.dds.interface),
                   QStringLiteral("must be an interface address or name (1..64 of [A-Za-z0-9.:_-])"));
        rejectUnknown(dds, "dds", {QStringLiteral("namespace"), QStringLiteral("interface")});
    }
    top.rejectUnknown({QStringLiteral("ui"), QStringLiteral("dds"), QStringLiteral("safety"), QStringLiteral("schema_version"), QStringLiteral("revision"), QStringLiteral("robot"),
                       QStringLiteral("plc"), QStringLiteral("pico"), QStringLiteral("camera"), QStringLiteral("recording"),
                       QStringLiteral("input"), QStringLiteral("teleop"), QStringLiteral("validation"),
                       QStringLiteral("technician")});
    return c;
}

/// Finds a key that appears twice in one object of \a json (already known to be valid JSON):
/// QJsonDocument keeps the last silently, so "max_velocity" twice would hide the first value.
/// Returns the dotted path of the second occurrence.
class DuplicateKeyScanner {
public:
    explicit DuplicateKeyScanner(const QByteArray &json) : m_s(json) {}

    std::optional<QString> find()
    {
        try {
            value(QString());
        } catch (const QString &path) {
            return path;
        }
        return std::nullopt;
    }

private:
    void skipSpace()
    {
        while (m_i < m_s.size() && (m_s[m_i] == ' ' || m_s[m_i] == '\t' || m_s[m_i] == '\n' || m_s[m_i] == '\r'))
            ++m_i;
    }
    QString string()
    {
        // m_s[m_i] == '"'; decode enough to compare keys ("a" and "\u0061" are the same key).
        const qsizetype start = m_i;
        ++m_i;
        while (m_i < m_s.size() && m_s[m_i] != '"')
            m_i += m_s[m_i] == '\\' ? 2 : 1;
        ++m_i;
        const QJsonDocument d = QJsonDocument::fromJson("[" + m_s.mid(start, m_i - start) + "]");
        return d.array().at(0).toString();
    }
    void value(const QString &path)
    {
        skipSpace();
        if (m_i >= m_s.size())
            return;
        const char c = m_s[m_i];
        if (c == '{') {
            ++m_i;
            QSet<QString> seen;
            for (;;) {
                skipSpace();
                if (m_i >= m_s.size() || m_s[m_i] == '}') {
                    ++m_i;
                    return;
                }
                if (m_s[m_i] == ',') {
                    ++m_i;
                    continue;
                }
                const QString key = string();
                const QString keyPath = path.isEmpty() ? key : path + QLatin1Char('.') + key;
                if (seen.contains(key))
                    throw keyPath;
                seen.insert(key);
                skipSpace();
                ++m_i; // ':'
                value(keyPath);
            }
        }
        if (c == '[') {
            ++m_i;
            int index = 0;
            for (;;) {
                skipSpace();
                if (m_i >= m_s.size() || m_s[m_i] == ']') {
                    ++m_i;
                    return;
                }
                if (m_s[m_i] == ',') {
                    ++m_i;
                    continue;
                }
                value(path + QStringLiteral("[%1]").arg(index++));
            }
        }
        if (c == '"') {
            string();
            return;
        }
        while (m_i < m_s.size() && !strchr(",]} \t\r\n", m_s[m_i]))
            ++m_i; // number, true, false, null
    }

    const QByteArray &m_s;
    qsizetype m_i = 0;
};

QJsonArray vec(const Eigen::Vector3d &v, double unit)
{
    return QJsonArray{v.x() / unit, v.y() / unit, v.z() / unit};
}

QJsonObject jointJson(const core::JointLimits &j, int axis)
{
    QJsonObject o;
    for (const JointFieldSpec &f : jointFields())
        o.insert(jointFieldKey(axis, f), j.*f.member / jointFieldScale(axis));
    return o;
}

QJsonObject endpointJson(const Endpoint &e)
{
    return QJsonObject{{QStringLiteral("host"), e.host}, {QStringLiteral("port"), e.port}};
}

} // namespace

std::optional<Endpoint> Endpoint::parse(const QString &text)
{
    const qsizetype colon = text.lastIndexOf(QLatin1Char(':'));
    if (colon <= 0 || colon == text.size() - 1)
        return std::nullopt;
    bool ok = false;
    const uint port = text.mid(colon + 1).toUInt(&ok);
    if (!ok || port == 0 || port > 65535)
        return std::nullopt;
    const QString host = text.left(colon);
    if (host.contains(QLatin1Char(' ')))
        return std::nullopt;
    return Endpoint{host, static_cast<quint16>(port)};
}

QString ConfigError::message() const
{
    if (key.isEmpty())
        return reason;
    if (value.isEmpty())
        return QStringLiteral("%1: %2").arg(key, reason);
    return QStringLiteral("%1 = %2: %3").arg(key, value, reason);
}

QByteArray ConfigStore::defaultsJson()
{
    QFile f(QStringLiteral(":/surgeon/config/default-config.json"));
    if (!f.open(QIODevice::ReadOnly))
        throw std::runtime_error("built-in default configuration missing from the resources");
    return f.readAll();
}

Config ConfigStore::defaults()
{
    auto result = fromJson(defaultsJson());
    if (auto *err = std::get_if<ConfigError>(&result))
        throw std::runtime_error("built-in default configuration is invalid: " + err->message().toStdString());
    return std::get<Config>(result);
}

std::variant<Config, ConfigError> ConfigStore::fromJson(const QByteArray &json)
{
    QJsonParseError perr{};
    const QJsonDocument doc = QJsonDocument::fromJson(json, &perr);
    if (perr.error != QJsonParseError::NoError)
        return ConfigError{QString(), QString(),
                           QStringLiteral("not valid JSON: %1 at offset %2").arg(perr.errorString()).arg(perr.offset)};
    if (!doc.isObject())
        return ConfigError{QString(), QString(), QStringLiteral("not valid JSON: the top level must be an object")};
    if (const auto dup = DuplicateKeyScanner(json).find())
        return ConfigError{*dup, QString(), QStringLiteral("duplicate key: each key may appear once per object")};
    try {
        return parse(doc.object());
    } catch (const Refused &r) {
        return r.error;
    }
}

std::variant<Config, ConfigError> ConfigStore::load(const QString &path)
{
    auto content = readBoundedFile(path, kMaxFileBytes);
    if (auto *why = std::get_if<QString>(&content))
        return ConfigError{QString(), QString(), *why};
    return fromJson(std::get<QByteArray>(content));
}

QByteArray ConfigStore::toJson(const Config &c)
{
    const auto &r = c.robot;
    QJsonObject robot{
        {QStringLiteral("rail_radius_mm"), r.railRadius / kMm},
        {QStringLiteral("rcm_mm"), vec(r.rcm, kMm)},
        {QStringLiteral("active_tool"), r.activeTool == core::ToolKind::Endoscope ? QStringLiteral("endoscope") : QStringLiteral("instrument")},
        {QStringLiteral("tools"), QJsonObject{
            {QStringLiteral("endoscope"), QJsonObject{{QStringLiteral("offset_m_mm"), r.endoscope.offsetM / kMm},
                                                      {QStringLiteral("min_insertion_mm"), r.endoscope.minInsertion / kMm}}},
            {QStringLiteral("instrument"), QJsonObject{{QStringLiteral("offset_m_mm"), r.instrument.offsetM / kMm},
                                                       {QStringLiteral("min_insertion_mm"), r.instrument.minInsertion / kMm}}}}},
        {QStringLiteral("joints"), QJsonObject{{QStringLiteral("q1"), jointJson(r.joints[0], 0)},
                                               {QStringLiteral("q2"), jointJson(r.joints[1], 1)},
                                               {QStringLiteral("q3"), jointJson(r.joints[2], 2)}}},
    };
    QJsonObject plc = endpointJson(c.plc.endpoint);
    QJsonObject pico = endpointJson(c.pico.endpoint);
    pico.insert(QStringLiteral("token"), c.pico.token);
    QJsonArray map, inv;
    for (int i = 0; i < 6; ++i) {
        map.append(c.input.axisMap[i]);
        inv.append(c.input.axisInvert[i]);
    }
    QJsonObject camera{{QStringLiteral("source"), c.camera.source}};
    QJsonObject recording{{QStringLiteral("directory"), c.recording.directory},
                          {QStringLiteral("codec"), c.recording.codec},
                          {QStringLiteral("container"), c.recording.container}};
    QJsonObject input{{QStringLiteral("axis_map"), map}, {QStringLiteral("axis_invert"), inv}};
    QJsonObject teleop;
    QJsonObject validation{
        {QStringLiteral("from_mm"), vec(c.validation.from, kMm)},
        {QStringLiteral("to_mm"), vec(c.validation.to, kMm)},
        {QStringLiteral("position_tolerance"), QJsonObject{{QStringLiteral("q1_mrad"), c.validation.positionTolerance[0] * 1e3},
                                                           {QStringLiteral("q2_mm"), c.validation.positionTolerance[1] / kMm},
                                                           {QStringLiteral("q3_mm"), c.validation.positionTolerance[2] / kMm}}}};
    QJsonObject safety{{QStringLiteral("require_self_test"),
                        c.safety.requireSelfTest == SafetySettings::SelfTestRule::Off    ? QStringLiteral("off")
                        : c.safety.requireSelfTest == SafetySettings::SelfTestRule::Block ? QStringLiteral("block")
                                                                                          : QStringLiteral("warn")}};
    QJsonObject ui;
    QJsonObject dds{{QStringLiteral("namespace"), c.dds.ns}, {QStringLiteral("interface"), c.dds.interface}};
    QJsonObject technician{{QStringLiteral("pin_hash"), c.technician.pinHash}};
    for (auto [section, object] : {std::pair{"plc", &plc}, std::pair{"pico", &pico}, std::pair{"camera", &camera},
                                   std::pair{"recording", &recording}, std::pair{"input", &input}, std::pair{"teleop", &teleop},
                                   std::pair{"validation", &validation}, std::pair{"safety", &safety}, std::pair{"ui", &ui}, std::pair{"dds", &dds},
                                   std::pair{"technician", &technician}})
        writeScalars(*object, section, c);
    const QJsonObject root{
        {QStringLiteral("schema_version"), c.schemaVersion},
        {QStringLiteral("revision"), c.revision},
        {QStringLiteral("robot"), robot},
        {QStringLiteral("plc"), plc},
        {QStringLiteral("pico"), pico},
        {QStringLiteral("camera"), camera},
        {QStringLiteral("recording"), recording},
        {QStringLiteral("input"), input},
        {QStringLiteral("teleop"), teleop},
        {QStringLiteral("validation"), validation},
        {QStringLiteral("safety"), safety},
        {QStringLiteral("ui"), ui},
        {QStringLiteral("dds"), dds},
        {QStringLiteral("technician"), technician},
    };
    return QJsonDocument(root).toJson(QJsonDocument::Indented);
}

std::optional<ConfigError> ConfigStore::validate(const Config &config)
{
    // One validation path: what is saved is exactly what a later load accepts.
    auto result = fromJson(toJson(config));
    if (auto *err = std::get_if<ConfigError>(&result))
        return *err;
    return std::nullopt;
}

std::optional<ConfigError> ConfigStore::save(const QString &path, const Config &config)
{
    if (auto err = validate(config))
        return err;
    const QByteArray json = toJson(config);
    constexpr QFileDevice::Permissions kOwnerOnly = QFileDevice::ReadOwner | QFileDevice::WriteOwner;
    if (QFile::exists(path)) {
        const QString prev = path + QStringLiteral(".prev");
        QFile::remove(prev);
        if (!QFile::copy(path, prev) || !QFile::setPermissions(prev, kOwnerOnly))
            return ConfigError{QString(), QString(), QStringLiteral("cannot keep the previous version as %1").arg(prev)};
    }
    QSaveFile out(path);
    if (!out.open(QIODevice::WriteOnly))
        return ConfigError{QString(), QString(), QStringLiteral("cannot write %1: %2").arg(path, out.errorString())};
    // The file holds the Pico token and the PIN hash: owner only, set before a byte is written.
    if (::fchmod(out.handle(), S_IRUSR | S_IWUSR) != 0)
        return ConfigError{QString(), QString(), QStringLiteral("cannot restrict %1 to its owner: %2").arg(path, QString::fromLocal8Bit(strerror(errno)))};
    if (out.write(json) != json.size() || !out.commit())
        return ConfigError{QString(), QString(), QStringLiteral("cannot write %1: %2").arg(path, out.errorString())};
    return std::nullopt;
}

} // namespace sc::drivers
