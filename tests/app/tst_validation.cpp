// The paper's functional validation run on the simulated robot, in-process through runValidation()
// (the real PLC client against the real simulated Modbus server on loopback).
#include "console_options.h"
#include "validation_run.h"

#include <QGuiApplication>
#include <QImage>
#include <QDir>
#include <QFile>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QTemporaryDir>
#include <QTest>

using namespace sc;

namespace {
struct Outcome {
    int code = -1;
    QString out, err;
};

Outcome runIn(const QString &dir, const QString &mode, const app::ValidationOverrides &overrides = {},
              const QString &from = {}, const QString &to = {})
{
    app::ConsoleOptions options;
    options.simulate = true;
    options.validateDir = dir;
    options.validateMode = mode;
    options.validateFrom = from;
    options.validateTo = to;
    const drivers::Config config = drivers::ConfigStore::defaults();
    Outcome o;
    QTextStream out(&o.out), err(&o.err);
    o.code = app::runValidation(options, config, out, err, overrides);
    out.flush();
    err.flush();
    return o;
}

QJsonObject readSummary(const QString &dir)
{
    QFile f(dir + QStringLiteral("/summary.json"));
    if (!f.open(QIODevice::ReadOnly))
        return {};
    return QJsonDocument::fromJson(f.readAll()).object();
}

int csvRows(const QString &path, QString *header)
{
    QFile f(path);
    if (!f.open(QIODevice::ReadOnly | QIODevice::Text))
        return -1;
    *header = QString::fromUtf8(f.readLine()).trimmed();
    int rows = 0;
    while (!f.atEnd())
        if (!f.readLine().trimmed().isEmpty())
            ++rows;
    return rows;
}
} // namespace

class TestValidation : public QObject {
    Q_OBJECT
private slots:
    void passesOnTheSimulatedRobot_data()
    {
        QTest::addColumn<QString>("mode");
        QTest::addColumn<int>("stepCount");
        QTest::newRow("sequential") << QStringLiteral("sequential") << 3;
        QTest::newRow("simultaneous") << QStringLiteral("simultaneous") << 2;
    }
    void passesOnTheSimulatedRobot()
    {
        QFETCH(QString, mode);
        QFETCH(int, stepCount);
        // Kept in the test artifacts for inspection (plots, CSV, summary).
        const QDir dir(QStringLiteral(SURGEON_TEST_ARTIFACTS "/validation-") + mode);
        QDir(dir.path()).removeRecursively();
        const Outcome o = runIn(dir.path(), mode);
        QVERIFY2(o.code == 0, qPrintable(o.err + o.out));

        const QJsonObject summary = readSummary(dir.path());
        QCOMPARE(summary.value(QStringLiteral("pass")).toBool(), true);
        const QJsonArray runs = summary.value(QStringLiteral("runs")).toArray();
        QCOMPARE(runs.size(), 1);
        const QJsonObject run = runs.at(0).toObject();
        QCOMPARE(run.value(QStringLiteral("name")).toString(), mode);
        QCOMPARE(run.value(QStringLiteral("steps")).toArray().size(), stepCount);
        QVERIFY(run.value(QStringLiteral("tip")).toObject().value(QStringLiteral("distance_mm")).toDouble() < 0.05);
        for (const QJsonValue &j : run.value(QStringLiteral("joints")).toArray())
            for (const char *q : {"position", "velocity", "acceleration"})
                QVERIFY2(j.toObject().value(QLatin1String(q)).toObject().value(QStringLiteral("pass")).toBool(), q);
        for (const QJsonValue &s : run.value(QStringLiteral("steps")).toArray()) {
            const QJsonObject step = s.toObject();
            QVERIFY(step.value(QStringLiteral("pass")).toBool());
            if (step.value(QStringLiteral("planned_s")).toDouble() > 0.0)
                QVERIFY(std::abs(step.value(QStringLiteral("measured_s")).toDouble()
                                 - step.value(QStringLiteral("planned_s")).toDouble())
                        <= step.value(QStringLiteral("tolerance_s")).toDouble());
        }

        // One row per PLC image at the 100 Hz read rate, over the recorded time.
        QString header;
        const int rows = csvRows(dir.filePath(mode + QStringLiteral(".csv")), &header);
        const double recorded = run.value(QStringLiteral("recorded_s")).toDouble();
        QVERIFY(recorded > run.value(QStringLiteral("planned_duration_s")).toDouble());
        QVERIFY2(rows > recorded * 100 * 0.9 && rows < recorded * 100 * 1.1 + 2,
                 qPrintable(QStringLiteral("%1 rows over %2 s").arg(rows).arg(recorded)));
        QVERIFY(header.startsWith(QStringLiteral("t_s,q1_planned_pos_deg,q1_measured_pos_deg,")));
        QVERIFY(header.endsWith(QStringLiteral("tip_x_mm,tip_y_mm,tip_z_mm")));
        QCOMPARE(header.split(QLatin1Char(',')).size(), 1 + 18 + 3);

        const QImage png(dir.filePath(mode + QStringLiteral(".png")));
        QCOMPARE(png.size(), QSize(1800, 1200));
    }

    void followingErrorDisturbanceFails()
    {
        const QDir dir(QStringLiteral(SURGEON_TEST_ARTIFACTS "/validation-following-error"));
        QDir(dir.path()).removeRecursively();
        app::ValidationOverrides overrides;
        overrides.simulatedFault = app::SimulatedFault{1, 0.001}; // 1 mm on q2, below its FERROR 2 mm
        const Outcome o = runIn(dir.path(), QStringLiteral("simultaneous"), overrides);
        QCOMPARE(o.code, 1);
        QVERIFY2(o.err.contains(QStringLiteral("q2 position")), qPrintable(o.err));
        const QJsonObject summary = readSummary(dir.path());
        QCOMPARE(summary.value(QStringLiteral("pass")).toBool(), false);
        const QJsonArray joints = summary.value(QStringLiteral("failing_joints")).toArray();
        QVERIFY(joints.contains(QStringLiteral("q2")));
        QVERIFY(!joints.contains(QStringLiteral("q1")));
        const QJsonObject q2 = summary.value(QStringLiteral("runs")).toArray().at(0).toObject()
                                   .value(QStringLiteral("joints")).toArray().at(1).toObject();
        QCOMPARE(q2.value(QStringLiteral("position")).toObject().value(QStringLiteral("pass")).toBool(), false);
        QVERIFY(q2.value(QStringLiteral("position")).toObject().value(QStringLiteral("max")).toDouble() > 0.9);
    }

    void faultSpec()
    {
        QString error;
        const auto f = app::parseSimulatedFault(QStringLiteral("following-error:q3:0.8"), &error);
        QVERIFY(f);
        QCOMPARE(f->axis, 2);
        QCOMPARE(f->amplitude, 0.0008);
        QVERIFY(!app::parseSimulatedFault(QStringLiteral("following-error:q4:1"), &error));
        QVERIFY(error.contains(QStringLiteral("unknown axis")));
        QVERIFY(!app::parseSimulatedFault(QStringLiteral("drive:q1"), &error));
    }

    void badPoints_data()
    {
        QTest::addColumn<QString>("from");
        QTest::addColumn<QString>("to");
        QTest::addColumn<QString>("message");
        QTest::newRow("malformed") << QStringLiteral("1,2") << QString() << QStringLiteral("--from '1,2' is not X,Y,Z");
        QTest::newRow("not a number") << QString() << QStringLiteral("1,x,3") << QStringLiteral("--to '1,x,3': component 2");
        QTest::newRow("at the RCM") << QStringLiteral("0,0,0") << QString() << QStringLiteral("cannot be reached");
        // 400 mm from the RCM: q3 = 300 − 450 + 400 = 250 mm fits, ψ > 0 does not (tip above the RCM).
        QTest::newRow("unreachable") << QString() << QStringLiteral("0,-200,100") << QStringLiteral("B (--to)");
        // Insertion 760 mm → q3 = 610 mm, outside the 0..300 mm travel.
        QTest::newRow("outside travel") << QStringLiteral("600,300,300") << QString() << QStringLiteral("q3");
    }
    void badPoints()
    {
        QFETCH(QString, from);
        QFETCH(QString, to);
        QFETCH(QString, message);
        QTemporaryDir dir;
        const Outcome o = runIn(dir.path(), QStringLiteral("both"), {}, from, to);
        QCOMPARE(o.code, 2);
        QVERIFY2(o.err.contains(message), qPrintable(o.err));
        QVERIFY(!QFile::exists(dir.filePath(QStringLiteral("summary.json"))));
    }
};

int main(int argc, char **argv)
{
    QGuiApplication app(argc, argv);
    TestValidation t;
    QTEST_SET_MAIN_SOURCE_PATH
    return QTest::qExec(&t, argc, argv);
}

#include "tst_validation.moc"
