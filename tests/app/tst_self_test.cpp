// The pre-operative self-test run as a technician runs it (surgeon-console --self-test) on the
// simulated robot: it passes on a sound robot, moves nothing without --allow-motion, and each
// defect a check exists for (a PLC whose watchdog never trips, a frozen camera, a Pico without a
// watchdog, a drifting 3D mouse) fails the run with exit 1, naming that check.
#include <QCryptographicHash>
#include <QDir>
#include <QFile>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QTemporaryDir>
#include <QTest>

namespace {

struct Run {
    int code = -1;
    QString out, err;
    QJsonObject report;
    QByteArray events; ///< the event log(s) of the run
};

QString testConfig(const QTemporaryDir &dir, bool instrument);

Run selfTest(const QTemporaryDir &dir, const QStringList &extra, const QMap<QString, QString> &env = {})
{
    QProcess p;
    p.setProgram(QStringLiteral(SURGEON_BIN_DIR "/surgeon-console"));
    const QString out = dir.filePath(QStringLiteral("report"));
    QStringList args{QStringLiteral("--simulate"), QStringLiteral("--self-test"), out};
    if (!extra.contains(QStringLiteral("--config")))
        args << QStringLiteral("--config") << testConfig(dir, false);
    p.setArguments(args + extra);
    QProcessEnvironment e = QProcessEnvironment::systemEnvironment();
    e.insert(QStringLiteral("SURGEON_DATA_DIR"), dir.filePath(QStringLiteral("data")));
    e.insert(QStringLiteral("SPNAV_SOCKET"), dir.filePath(QStringLiteral("no-spacenavd.sock")));
    for (auto it = env.begin(); it != env.end(); ++it)
        e.insert(it.key(), it.value());
    p.setProcessEnvironment(e);
    p.start();
    Run r;
    if (!p.waitForFinished(120000)) {
        p.kill();
        p.waitForFinished();
        r.err = QStringLiteral("timed out");
        return r;
    }
    r.code = p.exitCode();
    r.out = QString::fromUtf8(p.readAllStandardOutput());
    r.err = QString::fromUtf8(p.readAllStandardError());
    QFile f(QDir(out).filePath(QStringLiteral("self-test.json")));
    if (f.open(QIODevice::ReadOnly))
        r.report = QJsonDocument::fromJson(f.readAll()).object();
    const QDir data(dir.filePath(QStringLiteral("data")));
    for (const QString &name : data.entryList({QStringLiteral("events-*.jsonl")})) {
        QFile log(data.filePath(name));
        if (log.open(QIODevice::ReadOnly))
            r.events += log.readAll();
    }
    return r;
}

QJsonObject checkOf(const Run &r, const QString &id)
{
    for (const QJsonValue &v : r.report.value(QStringLiteral("checks")).toArray())
        if (v.toObject().value(QStringLiteral("id")).toString() == id)
            return v.toObject();
    return {};
}

QString verdictOf(const Run &r, const QString &id)
{
    const QJsonObject c = checkOf(r, id);
    return c.isEmpty() ? QStringLiteral("(absent)") : c.value(QStringLiteral("verdict")).toString();
}

/// The shipped defaults with a 640×360 camera (the synthetic 1080p picture and its probe
/// recording would load the two cores the self-test measures latencies on), and optionally the
/// instrument profile.
QString testConfig(const QTemporaryDir &dir, bool instrument)
{
    QFile in(QStringLiteral(SURGEON_SOURCE_DIR "/resources/config/default-config.json"));
    in.open(QIODevice::ReadOnly);
    QJsonObject root = QJsonDocument::fromJson(in.readAll()).object();
    QJsonObject camera = root.value(QStringLiteral("camera")).toObject();
    camera.insert(QStringLiteral("width"), 640);
    camera.insert(QStringLiteral("height"), 360);
    root.insert(QStringLiteral("camera"), camera);
    if (instrument) {
        QJsonObject robot = root.value(QStringLiteral("robot")).toObject();
        robot.insert(QStringLiteral("active_tool"), QStringLiteral("instrument"));
        root.insert(QStringLiteral("robot"), robot);
    }
    const QString path = dir.filePath(instrument ? QStringLiteral("instrument.json") : QStringLiteral("endoscope.json"));
    QFile out(path);
    out.open(QIODevice::WriteOnly);
    out.write(QJsonDocument(root).toJson());
    return path;
}

QString instrumentConfig(const QTemporaryDir &dir)
{
    return testConfig(dir, true);
}

} // namespace

class TestSelfTest : public QObject {
    Q_OBJECT
private slots:
    void passesOnTheSimulatedRobotAndMovesNothing()
    {
        QTemporaryDir dir;
        const Run r = selfTest(dir, {});
        QVERIFY2(r.code == 0, qPrintable(r.out + r.err));
        QCOMPARE(r.report.value(QStringLiteral("verdict")).toString(), QStringLiteral("passed"));
        for (const char *id : {"plc.connect", "plc.version", "plc.rtt", "plc.clock", "camera.rate", "camera.changes",
                               "recording.space", "estop.latency", "plc.watchdog", "limits.soft"})
            QVERIFY2(verdictOf(r, QLatin1String(id)) == QLatin1String("passed"), id);
        for (const char *id : {"limits.plc", "motion.home", "motion.q1", "motion.q2", "motion.q3", "pico.watchdog"})
            QVERIFY2(verdictOf(r, QLatin1String(id)) == QLatin1String("skipped"), id);
        // Nothing moved: no HOME and no MOVE reached the state machine.
        QVERIFY2(!r.events.contains("\"to\":\"Homing\"") && !r.events.contains("\"to\":\"Moving\""), r.events.right(2000).constData());
        // One line per check on stdout; the report, its HTML page and its SHA-256 in the event log.
        QVERIFY(r.out.contains(QStringLiteral("[PASSED ] plc.watchdog: WATCHDOG after")));
        QVERIFY(QFile::exists(dir.filePath(QStringLiteral("report/self-test.html"))));
        QFile json(dir.filePath(QStringLiteral("report/self-test.json")));
        QVERIFY(json.open(QIODevice::ReadOnly));
        const QByteArray sha = QCryptographicHash::hash(json.readAll(), QCryptographicHash::Sha256).toHex();
        QVERIFY2(r.events.contains(sha), "the report's SHA-256 is not in the event log");
        QVERIFY(r.report.value(QStringLiteral("config_sha256")).toString().size() == 64);
        QVERIFY(!r.report.value(QStringLiteral("git_revision")).toString().isEmpty());
        // The probe recording is measured and removed: the report directory holds the report.
        QCOMPARE(QDir(dir.filePath(QStringLiteral("report"))).entryList(QDir::AllEntries | QDir::NoDotAndDotDot),
                 QStringList({QStringLiteral("self-test.html"), QStringLiteral("self-test.json")}));
    }

    void withMotionHomesAndMovesEachAxis()
    {
        QTemporaryDir dir;
        const Run r = selfTest(dir, {QStringLiteral("--allow-motion"), QStringLiteral("--config"), instrumentConfig(dir)});
        QVERIFY2(r.code == 0, qPrintable(r.out + r.err));
        for (const char *id : {"pico.hello", "pico.rtt", "pico.telemetry", "pico.watchdog", "limits.plc", "motion.home", "motion.q1", "motion.q2", "motion.q3"})
            QVERIFY2(verdictOf(r, QLatin1String(id)) == QLatin1String("passed"), id);
        QVERIFY(r.events.contains("\"to\":\"Moving\""));
        // Every end of every axis was probed on the PLC, each refused.
        const QJsonObject plcLimits = checkOf(r, QStringLiteral("limits.plc")).value(QStringLiteral("values")).toObject();
        QCOMPARE(plcLimits.value(QStringLiteral("refused")).toInt(), 6);
        QCOMPARE(plcLimits.value(QStringLiteral("probes")).toArray().size(), 6);
        QVERIFY(plcLimits.value(QStringLiteral("not_probed")).toArray().isEmpty());
    }

    void eachDefectFailsItsCheck_data()
    {
        QTest::addColumn<QString>("defect");
        QTest::addColumn<bool>("instrument");
        QTest::addColumn<QString>("script");
        QTest::addColumn<QString>("check");
        QTest::addColumn<bool>("motion");
        QTest::newRow("PLC watchdog never trips") << "no-watchdog" << false << "" << "plc.watchdog" << false;
        QTest::newRow("frozen camera") << "frozen-camera" << false << "" << "camera.rate" << false;
        QTest::newRow("Pico without watchdog") << "pico-no-watchdog" << true << "" << "pico.watchdog" << false;
        QTest::newRow("drifting 3D mouse") << "" << false << "0 0.2 0 0 0 0 0 0\n4000 0.2 0 0 0 0 0 0\n" << "input.rest" << false;
        QTest::newRow("PLC soft limit not enforced") << "no-soft-limits" << false << "" << "limits.plc" << true;
        QTest::newRow("PLC checks SOFT_MAX only") << "no-soft-min" << false << "" << "limits.plc" << true;
        QTest::newRow("slow PLC link") << "slow-plc" << false << "" << "plc.rtt" << false;
        QTest::newRow("slow Pico link") << "slow-pico" << true << "" << "pico.rtt" << false;
    }
    void eachDefectFailsItsCheck()
    {
        QFETCH(QString, defect);
        QFETCH(bool, instrument);
        QFETCH(QString, script);
        QFETCH(QString, check);
        QFETCH(bool, motion);
        QTemporaryDir dir;
        QMap<QString, QString> env;
        if (!defect.isEmpty())
            env.insert(QStringLiteral("SURGEON_SIM_DEFECT"), defect);
        if (!script.isEmpty()) {
            const QString path = dir.filePath(QStringLiteral("drift.txt"));
            QFile f(path);
            QVERIFY(f.open(QIODevice::WriteOnly));
            f.write(script.toUtf8());
            env.insert(QStringLiteral("SURGEON_SELF_TEST_INPUT"), path);
        }
        QStringList extra = instrument ? QStringList{QStringLiteral("--config"), instrumentConfig(dir)} : QStringList{};
        if (motion)
            extra << QStringLiteral("--allow-motion");
        const Run r = selfTest(dir, extra, env);
        QVERIFY2(r.code == 1, qPrintable(QStringLiteral("exit %1\n").arg(r.code) + r.out + r.err));
        QCOMPARE(verdictOf(r, check), QStringLiteral("failed"));
        QVERIFY2(r.err.contains(QStringLiteral("self-test failed: ") ) && r.err.contains(check), qPrintable(r.err));
        QVERIFY2(r.out.contains(QStringLiteral("[FAILED ] ") + check), qPrintable(r.out));
        QCOMPARE(r.report.value(QStringLiteral("verdict")).toString(), QStringLiteral("failed"));
        // Only the defective part fails: the checks of the sound parts still pass (checks that
        // measure no latency: the timed ones are asserted by the runs on the sound robot).
        QCOMPARE(verdictOf(r, QStringLiteral("plc.version")), QStringLiteral("passed"));
        QCOMPARE(verdictOf(r, QStringLiteral("limits.soft")), QStringLiteral("passed"));
        QCOMPARE(verdictOf(r, QStringLiteral("plc.connect")), QStringLiteral("passed"));
        if (check == QLatin1String("plc.rtt")) {
            // A slow link stays slow: every one of the three sets is measured and reported.
            const QJsonObject v = checkOf(r, check).value(QStringLiteral("values")).toObject();
            const QJsonArray sets = v.value(QStringLiteral("sets")).toArray();
            QCOMPARE(sets.size(), 3);
            for (const QJsonValue &set : sets)
                QVERIFY2(set.toObject().value(QStringLiteral("p99_ms")).toDouble() >= 5.0, qPrintable(r.out));
        }
        if (check == QLatin1String("pico.rtt")) {
            // A Pico that answers 25 ms late is slow in every set: measured three times, all over.
            const QJsonArray sets = checkOf(r, check).value(QStringLiteral("values")).toObject().value(QStringLiteral("sets")).toArray();
            QCOMPARE(sets.size(), 3);
            for (const QJsonValue &set : sets)
                QVERIFY2(set.toObject().value(QStringLiteral("max_ms")).toDouble() >= 20.0, qPrintable(r.out));
        }
    }

    void aStallOfThisComputerIsMeasuredAgain()
    {
        // One 40 ms stall with a command waiting (the simulated Pico's thread loses its CPU, as on
        // a loaded 2-core machine): the set it falls in is over the limit, the next one is not,
        // and the check passes naming both sets. A check whose figure is one maximum of the whole
        // session (before) failed here.
        QTemporaryDir dir;
        const Run r = selfTest(dir, {QStringLiteral("--config"), instrumentConfig(dir)},
                               {{QStringLiteral("SURGEON_SIM_DEFECT"), QStringLiteral("stall-during-pico-rtt")}});
        QVERIFY2(r.code == 0, qPrintable(r.out + r.err));
        const QJsonObject c = checkOf(r, QStringLiteral("pico.rtt"));
        QCOMPARE(c.value(QStringLiteral("verdict")).toString(), QStringLiteral("passed"));
        const QJsonArray sets = c.value(QStringLiteral("values")).toObject().value(QStringLiteral("sets")).toArray();
        QVERIFY2(sets.size() == 2, qPrintable(r.out));
        QVERIFY2(sets[0].toObject().value(QStringLiteral("max_ms")).toDouble() >= 35.0, qPrintable(r.out));
        QVERIFY2(!sets[0].toObject().value(QStringLiteral("within_limit")).toBool(), qPrintable(r.out));
        QVERIFY2(sets[1].toObject().value(QStringLiteral("max_ms")).toDouble() < 20.0, qPrintable(r.out));
        QVERIFY2(r.out.contains(QStringLiteral("[PASSED ] pico.rtt: ")) && r.out.contains(QStringLiteral("(set 2 of 3; set 1: max ")), qPrintable(r.out));
    }

    void noPlcCannotRun()
    {
        QTemporaryDir dir;
        QProcess p;
        p.setProgram(QStringLiteral(SURGEON_BIN_DIR "/surgeon-console"));
        p.setArguments({QStringLiteral("--plc"), QStringLiteral("127.0.0.1:9"), QStringLiteral("--camera"), QStringLiteral("synthetic"),
                        QStringLiteral("--self-test"), dir.filePath(QStringLiteral("r"))});
        QProcessEnvironment e = QProcessEnvironment::systemEnvironment();
        e.insert(QStringLiteral("SURGEON_DATA_DIR"), dir.filePath(QStringLiteral("data")));
        p.setProcessEnvironment(e);
        p.start();
        QVERIFY(p.waitForFinished(60000));
        QCOMPARE(p.exitCode(), 2);
        QVERIFY(QString::fromUtf8(p.readAllStandardOutput()).contains(QStringLiteral("[FAILED ] plc.connect")));
    }
};

QTEST_GUILESS_MAIN(TestSelfTest)
#include "tst_self_test.moc"
