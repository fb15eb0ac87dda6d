// The configuration file: every kind of bad file is refused with its own message, nothing is
// half-applied, saving is atomic and keeps the previous version.
#include "sc/drivers/config.h"
#include "sc/drivers/config_schema.h"

#include <QElapsedTimer>
#include <QFile>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QTemporaryDir>
#include <QTest>

#include <functional>

#include <sys/stat.h>

#include <cmath>
#include <numbers>

using sc::drivers::Config;
using sc::drivers::ConfigError;
using sc::drivers::ConfigStore;

namespace {

QJsonObject defaultsObject()
{
    return QJsonDocument::fromJson(ConfigStore::defaultsJson()).object();
}

/// Sets (or, with an undefined value, removes) the value at a dotted path.
QJsonObject edited(QJsonObject root, const QStringList &path, const QJsonValue &value)
{
    if (path.size() == 1) {
        if (value.isUndefined())
            root.remove(path.first());
        else
            root.insert(path.first(), value);
        return root;
    }
    root.insert(path.first(), edited(root.value(path.first()).toObject(), path.mid(1), value));
    return root;
}

QByteArray editedJson(const QString &dotted, const QJsonValue &value)
{
    return QJsonDocument(edited(defaultsObject(), dotted.split(QLatin1Char('.')), value)).toJson();
}

} // namespace

class TestConfig : public QObject {
    Q_OBJECT
private slots:
    void defaultsHoldTheReferenceParameters()
    {
        const Config c = ConfigStore::defaults();
        QCOMPARE(c.schemaVersion, 2);
        QCOMPARE(c.robot.railRadius, 0.300);
        QCOMPARE(c.robot.endoscope.offsetM, 0.450);
        QCOMPARE(c.robot.rcm, Eigen::Vector3d::Zero().eval());
        QVERIFY(std::abs(c.robot.joints[0].maxVelocity - 20.0 * std::numbers::pi / 180.0) < 1e-12);
        QVERIFY(std::abs(c.robot.joints[1].maxAcceleration - 0.100) < 1e-12);
        QVERIFY(std::abs(c.robot.joints[2].maxJerk - 0.600) < 1e-12);
        QVERIFY(std::abs(c.robot.joints[1].travelMax - 0.47124) < 1e-12);
        QVERIFY(std::abs(c.validation.from.x() - 0.2431147) < 1e-12);
        QVERIFY(std::abs(c.validation.to.z() + 0.0215508) < 1e-12);
        // The DDS bridge: off, loopback, no commands (docs/dds.md).
        QVERIFY(!c.dds.enabled);
        QCOMPARE(c.dds.domainId, 0);
        QCOMPARE(c.dds.ns, QStringLiteral("surgeon_console"));
        QCOMPARE(c.dds.rateHz, 100);
        QVERIFY(!c.dds.acceptCommands);
        QCOMPARE(c.dds.interface, QStringLiteral("127.0.0.1"));
        // A file written before the dds section existed loads with those defaults.
        const auto old = ConfigStore::fromJson(editedJson("dds", QJsonValue::Undefined));
        QVERIFY(std::holds_alternative<Config>(old));
        QCOMPARE(std::get<Config>(old).dds.interface, QStringLiteral("127.0.0.1"));
    }

    void badFileIsRefused_data()
    {
        QTest::addColumn<QByteArray>("json");
        QTest::addColumn<QString>("key");
        QTest::addColumn<QString>("reason");

        QTest::newRow("not json") << QByteArray("{\"schema_version\": 1,") << QString() << "not valid JSON";
        QTest::newRow("not an object") << QByteArray("[1, 2]") << QString() << "top level must be an object";
        QTest::newRow("NaN literal") << editedJson("robot.rail_radius_mm", 1).replace("\"rail_radius_mm\": 1", "\"rail_radius_mm\": NaN")
                                     << QString() << "not valid JSON";
        QTest::newRow("infinite") << editedJson("robot.rail_radius_mm", 1).replace("\"rail_radius_mm\": 1", "\"rail_radius_mm\": 1e999")
                                  << QString() << "not valid JSON"; // Qt refuses overflowing numbers
        QTest::newRow("missing key") << editedJson("robot.joints.q2.max_velocity_mm_s", QJsonValue::Undefined)
                                     << "robot.joints.q2.max_velocity_mm_s" << "missing key";
        QTest::newRow("missing section") << editedJson("plc", QJsonValue::Undefined) << "plc" << "missing key";
        QTest::newRow("fullscreen not a boolean") << editedJson("ui", QJsonObject{{QStringLiteral("fullscreen"), 1}})
                                                  << "ui.fullscreen" << "expected true or false";
        QTest::newRow("unknown ui key") << editedJson("ui", QJsonObject{{QStringLiteral("fullscreen"), true}, {QStringLiteral("kiosk"), true}})
                                        << "ui.kiosk" << "unknown key";
        QTest::newRow("wrong type string") << editedJson("robot.rail_radius_mm", QStringLiteral("300"))
                                           << "robot.rail_radius_mm" << "expected a number";
        QTest::newRow("wrong type object") << editedJson("robot.joints", 3) << "robot.joints" << "expected an object";
        QTest::newRow("wrong type integer") << editedJson("plc.port", 502.5) << "plc.port" << "expected an integer";
        QTest::newRow("negative velocity") << editedJson("robot.joints.q1.max_velocity_deg_s", -20)
                                           << "robot.joints.q1.max_velocity_deg_s" << "must be > 0";
        QTest::newRow("zero jerk") << editedJson("robot.joints.q3.max_jerk_mm_s3", 0)
                                   << "robot.joints.q3.max_jerk_mm_s3" << "must be > 0";
        QTest::newRow("travel out of range") << editedJson("robot.joints.q1.travel_max_deg", 270)
                                             << "robot.joints.q1.travel_max_deg" << "out of range";
        QTest::newRow("soft outside travel") << editedJson("robot.joints.q3.soft_max_mm", 301)
                                             << "robot.joints.q3.soft_max_mm" << "out of range";
        QTest::newRow("port out of range") << editedJson("plc.port", 70000) << "plc.port" << "out of range";
        QTest::newRow("watchdog out of ICD range") << editedJson("plc.watchdog_ms", 20) << "plc.watchdog_ms" << "out of range";
        QTest::newRow("bad token") << editedJson("pico.token", QStringLiteral("has space")) << "pico.token" << "[A-Za-z0-9_-]";
        QTest::newRow("bad tool") << editedJson("robot.active_tool", QStringLiteral("laser")) << "robot.active_tool" << "endoscope";
        QTest::newRow("wrong schema") << editedJson("schema_version", 3) << "schema_version" << "unsupported schema version";
        QTest::newRow("unknown key") << editedJson("camera.colour", 1) << "camera.colour" << "unknown key";
        QTest::newRow("vector size") << editedJson("robot.rcm_mm", QJsonArray{0, 0}) << "robot.rcm_mm" << "expected 3 elements";
        QTest::newRow("vector element type") << editedJson("validation.to_mm", QJsonArray{0, QStringLiteral("x"), 0})
                                             << "validation.to_mm[1]" << "expected a number";
        QTest::newRow("dds domain out of range") << editedJson("dds.domain_id", 233) << "dds.domain_id" << "out of range";
        QTest::newRow("dds rate zero") << editedJson("dds.rate_hz", 0) << "dds.rate_hz" << "out of range";
        QTest::newRow("dds rate too high") << editedJson("dds.rate_hz", 1001) << "dds.rate_hz" << "out of range";
        QTest::newRow("dds namespace with a space") << editedJson("dds.namespace", QStringLiteral("surgeon console")) << "dds.namespace" << "ROS 2 namespace";
        QTest::newRow("dds namespace leading digit") << editedJson("dds.namespace", QStringLiteral("1robot")) << "dds.namespace" << "ROS 2 namespace";
        QTest::newRow("dds namespace empty") << editedJson("dds.namespace", QStringLiteral("")) << "dds.namespace" << "ROS 2 namespace";
        QTest::newRow("dds interface empty") << editedJson("dds.interface", QStringLiteral("")) << "dds.interface" << "interface address or name";
        QTest::newRow("dds interface xml") << editedJson("dds.interface", QStringLiteral("\"/><x")) << "dds.interface" << "interface address or name";
        QTest::newRow("dds accept_commands not a bool") << editedJson("dds.accept_commands", 1) << "dds.accept_commands" << "expected true or false";
        QTest::newRow("dds unknown key") << editedJson("dds.password", QStringLiteral("x")) << "dds.password" << "unknown key";
        QTest::newRow("homing time limit zero") << editedJson("safety.homing_timeout_s", 0) << "safety.homing_timeout_s" << "out of range";
        QTest::newRow("homing time limit too long") << editedJson("safety.homing_timeout_s", 1801) << "safety.homing_timeout_s" << "out of range";
        QTest::newRow("homing time limit not an integer") << editedJson("safety.homing_timeout_s", 60.5) << "safety.homing_timeout_s" << "expected an integer";
        QTest::newRow("motion scale") << editedJson("teleop.motion_scale", 2.0) << "teleop.motion_scale" << "out of range";
        QTest::newRow("duplicate button") << editedJson("input.grip_button", 0) << "input.grip_button" << "already assigned";
        QTest::newRow("MJPG into mp4") << editedJson("recording.container", QStringLiteral("mp4")) << "recording.container" << "not crash-safe";
        QTest::newRow("bad fourcc") << editedJson("recording.codec", QStringLiteral("MJPEG")) << "recording.codec" << "FOURCC";
        QTest::newRow("bad pin hash") << editedJson("technician.pin_hash", QStringLiteral("abc")) << "technician.pin_hash" << "Argon2id";
        QTest::newRow("sha-256 pin in schema 2") << editedJson("technician.pin_hash", QStringLiteral("fc40e31f6b05ae5a87e32b57c0892d13744a4026d2d829db9c0322b76a8b0517"))
                                                 << "technician.pin_hash" << "Argon2id";
        QTest::newRow("legacy key in schema 2") << editedJson("technician.pin_sha256", QStringLiteral("ab")) << "technician.pin_sha256" << "unknown key";
        QTest::newRow("axis map twice the same device axis")
            << editedJson("input.axis_map", QJsonArray{0, 0, 1, 2, 3, 4}) << "input.axis_map[1]" << "device axis 0 already drives output axis 0";
        QTest::newRow("axis map permutation with a repeat")
            << editedJson("input.axis_map", QJsonArray{5, 4, 3, 2, 1, 4}) << "input.axis_map[5]" << "device axis 4 already drives output axis 1";
        // Duplicate keys: QJsonDocument would keep the last silently.
        QTest::newRow("duplicate top-level key")
            << QByteArray(ConfigStore::defaultsJson()).replace("\"revision\":", "\"revision\": 1, \"revision\":")
            << "revision" << "duplicate key";
        QTest::newRow("duplicate nested key")
            << QByteArray(ConfigStore::defaultsJson()).replace("\"watchdog_ms\":", "\"watchdog_ms\": 1000, \"watchdog_ms\":")
            << "plc.watchdog_ms" << "duplicate key";
        QTest::newRow("duplicate key spelled with an escape")
            << QByteArray(ConfigStore::defaultsJson()).replace("\"cycle_hz\":", "\"cycle\\u005fhz\": 10, \"cycle_hz\":")
            << "plc.cycle_hz" << "duplicate key";
    }

    void badFileIsRefused()
    {
        QFETCH(QByteArray, json);
        QFETCH(QString, key);
        QFETCH(QString, reason);
        const auto result = ConfigStore::fromJson(json);
        const auto *err = std::get_if<ConfigError>(&result);
        QVERIFY2(err, "a bad configuration was accepted");
        QCOMPARE(err->key, key);
        QVERIFY2(err->reason.contains(reason), qPrintable(err->message()));
        if (!key.isEmpty())
            QVERIFY2(err->message().startsWith(key), qPrintable(err->message()));
    }

    void messageNamesTheValue()
    {
        const auto result = ConfigStore::fromJson(editedJson("robot.joints.q2.max_velocity_mm_s", -5));
        const ConfigError err = std::get<ConfigError>(result);
        QCOMPARE(err.value, QStringLiteral("-5"));
        QCOMPARE(err.message(), QStringLiteral("robot.joints.q2.max_velocity_mm_s = -5: out of range: must be > 0"));
    }

    void rangeMessagesNameOnlyRealBounds_data()
    {
        QTest::addColumn<QByteArray>("json");
        QTest::addColumn<QString>("message");
        QTest::newRow("upper bound only") << editedJson("robot.rail_radius_mm", 6000)
                                          << "robot.rail_radius_mm = 6000: out of range: must be ≤ 5000";
        QTest::newRow("both bounds") << editedJson("plc.cycle_hz", 5) << "plc.cycle_hz = 5: out of range: must be within [10, 1000]";
        QTest::newRow("positive") << editedJson("robot.rail_radius_mm", 0) << "robot.rail_radius_mm = 0: out of range: must be > 0";
    }
    void rangeMessagesNameOnlyRealBounds()
    {
        QFETCH(QByteArray, json);
        QFETCH(QString, message);
        const ConfigError err = std::get<ConfigError>(ConfigStore::fromJson(json));
        QCOMPARE(err.message(), message);
        QVERIFY(!err.message().contains(QStringLiteral("e+308")));
    }

    void endlessOrHugeFilesAreRefusedUnread_data()
    {
        QTest::addColumn<QString>("path");
        QTest::addColumn<QString>("reason");
        QTest::newRow("/dev/zero") << "/dev/zero" << "a character device, not a regular file";
        QTest::newRow("/dev/urandom") << "/dev/urandom" << "a character device, not a regular file";
        QTest::newRow("directory") << "/tmp" << "a directory, not a regular file";
        QTest::newRow("fifo") << "FIFO" << "a FIFO (named pipe), not a regular file";
        QTest::newRow("1 MiB + 1") << "BIG" << "larger than 1 MiB";
    }
    void endlessOrHugeFilesAreRefusedUnread()
    {
        QFETCH(QString, path);
        QFETCH(QString, reason);
        QTemporaryDir dir;
        if (path == QLatin1String("FIFO")) {
            path = dir.filePath(QStringLiteral("fifo"));
            QCOMPARE(::mkfifo(path.toLocal8Bit().constData(), 0600), 0); // no writer: opening must not block
        } else if (path == QLatin1String("BIG")) {
            path = dir.filePath(QStringLiteral("big.json"));
            QFile f(path);
            QVERIFY(f.open(QIODevice::WriteOnly));
            QVERIFY(f.resize(ConfigStore::kMaxFileBytes + 1));
        }
        QElapsedTimer timer;
        timer.start();
        const auto result = ConfigStore::load(path);
        const auto *err = std::get_if<ConfigError>(&result);
        QVERIFY(err);
        QVERIFY2(err->message().contains(reason), qPrintable(err->message()));
        QVERIFY2(err->message().contains(path), qPrintable(err->message()));
        QVERIFY2(timer.elapsed() < 2000, "the file was read instead of refused");
    }

    void fileAtTheCapIsRead()
    {
        // A valid file padded with white space to exactly 1 MiB is still a configuration.
        QTemporaryDir dir;
        const QString path = dir.filePath(QStringLiteral("padded.json"));
        QByteArray json = ConfigStore::defaultsJson();
        json.append(QByteArray(ConfigStore::kMaxFileBytes - json.size(), ' '));
        QFile f(path);
        QVERIFY(f.open(QIODevice::WriteOnly));
        QCOMPARE(f.write(json), ConfigStore::kMaxFileBytes);
        f.close();
        QVERIFY(std::holds_alternative<Config>(ConfigStore::load(path)));
    }

    void schemaOneIsReadButItsPinDropped()
    {
        // A version 1 file (salted SHA-256 PIN): every other value is kept, the PIN is not trusted.
        QJsonObject root = defaultsObject();
        root.insert(QStringLiteral("schema_version"), 1);
        QJsonObject tech = root.value(QStringLiteral("technician")).toObject();
        tech.remove(QStringLiteral("pin_hash"));
        tech.insert(QStringLiteral("pin_salt"), QStringLiteral("4f1c7a9e2b6d8035"));
        tech.insert(QStringLiteral("pin_sha256"), QStringLiteral("fc40e31f6b05ae5a87e32b57c0892d13744a4026d2d829db9c0322b76a8b0517"));
        root.insert(QStringLiteral("technician"), tech);
        root = edited(root, {QStringLiteral("plc"), QStringLiteral("watchdog_ms")}, 321);
        const auto result = ConfigStore::fromJson(QJsonDocument(root).toJson());
        const Config *c = std::get_if<Config>(&result);
        QVERIFY2(c, c ? "" : qPrintable(std::get<ConfigError>(result).message()));
        QCOMPARE(c->plc.watchdogMs, 321);
        QVERIFY(c->technician.pinHash.isEmpty());
        QVERIFY(c->technician.legacyPinDropped);
        // Saved again it is version 2, and nothing of the old hash remains.
        const QByteArray saved = ConfigStore::toJson(*c);
        QVERIFY(saved.contains("\"schema_version\": 2"));
        QVERIFY(!saved.contains("pin_sha256"));
    }

    void savedFileIsOwnerOnly()
    {
        // It holds the Pico token and the PIN hash: 0600, the previous version too, even when
        // the file it replaces was world-readable.
        QTemporaryDir dir;
        const QString path = dir.filePath(QStringLiteral("robot.json"));
        QFile f(path);
        QVERIFY(f.open(QIODevice::WriteOnly));
        f.write(ConfigStore::defaultsJson());
        f.close();
        QVERIFY(QFile::setPermissions(path, QFileDevice::ReadOwner | QFileDevice::WriteOwner | QFileDevice::ReadGroup | QFileDevice::ReadOther));
        QVERIFY(!ConfigStore::save(path, ConfigStore::defaults()));
        for (const QString &p : {path, path + QStringLiteral(".prev")}) {
            struct stat st {};
            QCOMPARE(::stat(p.toLocal8Bit().constData(), &st), 0);
            QCOMPARE(st.st_mode & 0777, 0600u);
        }
    }

    void loadOfMissingFileSaysSo()
    {
        const auto result = ConfigStore::load(QStringLiteral("/nonexistent/robot.json"));
        const ConfigError err = std::get<ConfigError>(result);
        QVERIFY(err.message().contains(QStringLiteral("cannot read /nonexistent/robot.json")));
    }

    void saveIsAtomicAndKeepsPreviousVersion()
    {
        QTemporaryDir dir;
        const QString path = dir.filePath(QStringLiteral("robot.json"));
        Config c = ConfigStore::defaults();
        QVERIFY(!ConfigStore::save(path, c));
        QVERIFY(!QFile::exists(path + QStringLiteral(".prev")));

        c.revision = 2;
        c.robot.endoscope.offsetM = 0.455;
        QVERIFY(!ConfigStore::save(path, c));
        const Config reread = std::get<Config>(ConfigStore::load(path));
        QCOMPARE(reread.revision, 2);
        QVERIFY(std::abs(reread.robot.endoscope.offsetM - 0.455) < 1e-12);
        const Config previous = std::get<Config>(ConfigStore::load(path + QStringLiteral(".prev")));
        QCOMPARE(previous.revision, 1);
        QVERIFY(std::abs(previous.robot.endoscope.offsetM - 0.450) < 1e-12);

        // An invalid config is refused before anything on disk changes.
        const QByteArray before = [&] { QFile f(path); f.open(QIODevice::ReadOnly); return f.readAll(); }();
        c.robot.joints[0].maxVelocity = std::nan("");
        const auto err = ConfigStore::save(path, c);
        QVERIFY(err);
        QVERIFY2(err->key.contains(QStringLiteral("max_velocity")), qPrintable(err->message()));
        QFile f(path);
        QVERIFY(f.open(QIODevice::ReadOnly));
        QCOMPARE(f.readAll(), before);
    }

    void docTablesAreTheSchema()
    {
        // docs/configuration.md's scalar and joint key tables are the schema's, row for row.
        QFile doc(QStringLiteral(SURGEON_SOURCE_DIR "/docs/configuration.md"));
        QVERIFY(doc.open(QIODevice::ReadOnly));
        const QString text = QString::fromUtf8(doc.readAll());
        auto table = [&text](const QString &name) {
            const qsizetype begin = text.indexOf(QStringLiteral("<!-- %1:").arg(name));
            const qsizetype end = text.indexOf(QStringLiteral("<!-- /%1 -->").arg(name));
            if (begin < 0 || end < begin)
                return QStringLiteral("(the %1 markers are missing from docs/configuration.md)").arg(name);
            return text.mid(begin, end - begin).split(QLatin1Char('\n')).mid(3).join(QLatin1Char('\n')); // marker, header, separator
        };
        // A table that differs fails, and the rows the schema makes are written where a maintainer
        // can paste them from.
        for (const auto &[name, rows] : {std::pair{QStringLiteral("joint-keys"), sc::drivers::jointFieldsMarkdown()},
                                         std::pair{QStringLiteral("scalar-keys"), sc::drivers::scalarKeysMarkdown()},
                                         std::pair{QStringLiteral("structured-keys"), sc::drivers::structuredKeysMarkdown()}}) {
            if (table(name) == rows)
                continue;
            const QString path = QStringLiteral(SURGEON_TEST_ARTIFACTS "/%1.md").arg(name);
            QFile out(path);
            QVERIFY(out.open(QIODevice::WriteOnly | QIODevice::Truncate));
            out.write(rows.toUtf8());
            QFAIL(qPrintable(QStringLiteral("docs/configuration.md's %1 table is not the schema's: its rows are in %2").arg(name, path)));
        }
        // Every scalar key is in the shipped defaults, with its section (the optional ones may be absent).
        const QJsonObject defaults = defaultsObject();
        for (const sc::drivers::ScalarKeySpec &k : sc::drivers::scalarKeys()) {
            const QJsonObject section = defaults.value(QLatin1String(k.section)).toObject();
            const bool sectionOptional = QLatin1String(k.section) == QLatin1String("ui") || QLatin1String(k.section) == QLatin1String("dds");
            QVERIFY2(section.contains(QLatin1String(k.key)) || k.optional || (sectionOptional && section.isEmpty()),
                     qPrintable(QStringLiteral("%1.%2").arg(QLatin1String(k.section), QLatin1String(k.key))));
        }
        // And the schema is the parser's: each of its keys, for each joint, is in the defaults.
        const QJsonObject joints = defaultsObject().value(QStringLiteral("robot")).toObject().value(QStringLiteral("joints")).toObject();
        for (int axis = 0; axis < 3; ++axis) {
            const QJsonObject j = joints.value(QStringLiteral("q%1").arg(axis + 1)).toObject();
            QCOMPARE(j.size(), static_cast<qsizetype>(sc::drivers::jointFields().size()));
            for (const sc::drivers::JointFieldSpec &f : sc::drivers::jointFields())
                QVERIFY2(j.contains(sc::drivers::jointFieldKey(axis, f)), qPrintable(sc::drivers::jointFieldKey(axis, f)));
        }
    }

    // One definition of which keys exist: every key of the shipped defaults is in exactly one of
    // the schema's tables (scalar, joint, structured), and every key of a table is in the defaults
    // (or marked optional).
    void everyKeyIsInTheSchema()
    {
        QStringList leaves;
        std::function<void(const QJsonObject &, const QString &)> walk = [&](const QJsonObject &o, const QString &prefix) {
            for (auto it = o.begin(); it != o.end(); ++it) {
                const QString key = prefix.isEmpty() ? it.key() : prefix + QLatin1Char('.') + it.key();
                if (it.value().isObject())
                    walk(it.value().toObject(), key);
                else
                    leaves << key;
            }
        };
        walk(defaultsObject(), QString());
        QMap<QString, int> tables; // key → how many tables name it
        QStringList optional;
        for (const sc::drivers::ScalarKeySpec &k : sc::drivers::scalarKeys()) {
            const QString key = QStringLiteral("%1.%2").arg(QLatin1String(k.section), QLatin1String(k.key));
            ++tables[key];
            if (k.optional)
                optional << key;
        }
        for (int axis = 0; axis < 3; ++axis)
            for (const sc::drivers::JointFieldSpec &f : sc::drivers::jointFields())
                ++tables[QStringLiteral("robot.joints.q%1.%2").arg(axis + 1).arg(sc::drivers::jointFieldKey(axis, f))];
        for (const sc::drivers::StructuredKeySpec &k : sc::drivers::structuredKeys())
            for (const QString &key : k.keys)
                for (const char *tool : {"endoscope", "instrument"}) {
                    const QString expanded = QString(key).replace(QStringLiteral("<tool>"), QLatin1String(tool));
                    if (expanded == key && QLatin1String(tool) == QLatin1String("instrument"))
                        continue; // no <tool> in it: once
                    ++tables[expanded];
                    if (k.optional)
                        optional << expanded;
                }
        for (const QString &leaf : std::as_const(leaves))
            QVERIFY2(tables.value(leaf) == 1, qPrintable(QStringLiteral("%1: in %2 schema tables").arg(leaf).arg(tables.value(leaf))));
        for (auto it = tables.begin(); it != tables.end(); ++it) {
            const bool optionalSection = it.key().startsWith(QLatin1String("ui.")) || it.key().startsWith(QLatin1String("dds."));
            QVERIFY2(leaves.contains(it.key()) || optional.contains(it.key()) || optionalSection,
                     qPrintable(QStringLiteral("%1: in the schema, not in the defaults").arg(it.key())));
        }
    }

    // The calibration form marks the field the configuration check names: each form field's
    // key is the key the check reports for a value beyond its rule, and its accessors are the
    // member the file's key fills.
    void calibrationFieldsAreTheCheckedKeys()
    {
        for (const sc::drivers::CalibrationFieldSpec &f : sc::drivers::calibrationFields()) {
            const QString key = QLatin1String(f.key);
            Config c = ConfigStore::defaults();
            const double before = f.get(c);
            f.set(c, before + 1.0 * f.scale);
            QVERIFY2(std::abs(f.get(c) - (before + f.scale)) < 1e-12, qPrintable(key));
            QVERIFY2(!ConfigStore::validate(c), qPrintable(key)); // +1 in the file's unit is within the rule
            const Config again = std::get<Config>(ConfigStore::fromJson(ConfigStore::toJson(c)));
            QVERIFY2(std::abs(f.get(again) - f.get(c)) < 1e-9, qPrintable(key)); // written and read back as that key
            f.set(c, (f.max + 1.0) * f.scale); // beyond the form's range, so beyond the rule too
            const auto error = ConfigStore::validate(c);
            QVERIFY2(error, qPrintable(key));
            QCOMPARE(error->key, key);
        }
    }

    void roundTripIsLossless()
    {
        const Config c = ConfigStore::defaults();
        const Config again = std::get<Config>(ConfigStore::fromJson(ConfigStore::toJson(c)));
        QCOMPARE(ConfigStore::toJson(again), ConfigStore::toJson(c));
        for (int j = 0; j < 3; ++j)
            QVERIFY(std::abs(again.robot.joints[j].softMax - c.robot.joints[j].softMax) < 1e-12);
        Config full = c;
        full.ui.fullscreen = true;
        QVERIFY(std::get<Config>(ConfigStore::fromJson(ConfigStore::toJson(full))).ui.fullscreen);
        QVERIFY(!again.ui.fullscreen);
        // safety.homing_timeout_s (HZ-019): 240 s when absent (the shipped defaults have no safety
        // section), written and read back, and a section that sets only it keeps the other's default.
        QCOMPARE(c.safety.homingTimeoutS, 240);
        full.safety.homingTimeoutS = 90;
        QCOMPARE(std::get<Config>(ConfigStore::fromJson(ConfigStore::toJson(full))).safety.homingTimeoutS, 90);
        const Config onlyHoming = std::get<Config>(ConfigStore::fromJson(editedJson("safety.homing_timeout_s", 60)));
        QCOMPARE(onlyHoming.safety.homingTimeoutS, 60);
        QVERIFY(onlyHoming.safety.requireSelfTest == sc::drivers::SafetySettings::SelfTestRule::Warn);
    }

    void endpointParsing_data()
    {
        QTest::addColumn<QString>("text");
        QTest::addColumn<bool>("valid");
        QTest::newRow("ok") << "127.0.0.1:1502" << true;
        QTest::newRow("name") << "plc.local:502" << true;
        QTest::newRow("no port") << "127.0.0.1" << false;
        QTest::newRow("empty port") << "127.0.0.1:" << false;
        QTest::newRow("zero port") << "host:0" << false;
        QTest::newRow("big port") << "host:65536" << false;
        QTest::newRow("no host") << ":502" << false;
        QTest::newRow("text port") << "host:abc" << false;
    }
    void endpointParsing()
    {
        QFETCH(QString, text);
        QFETCH(bool, valid);
        QCOMPARE(sc::drivers::Endpoint::parse(text).has_value(), valid);
    }
};

QTEST_GUILESS_MAIN(TestConfig)
#include "tst_config.moc"
