// The surgeon-console command line, run as a user runs it.
#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QProcess>
#include <QTemporaryDir>
#include <QTest>

namespace {
struct Run {
    int code;
    QString out;
    QString err;
};

Run run(const QStringList &args, const QByteArray &input = {}, const QString &dataDir = {})
{
    QProcess p;
    p.setProgram(QStringLiteral(SURGEON_BIN_DIR "/surgeon-console"));
    p.setArguments(args);
    if (!dataDir.isEmpty()) {
        QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
        env.insert(QStringLiteral("SURGEON_DATA_DIR"), dataDir);
        p.setProcessEnvironment(env);
    }
    p.start();
    p.write(input);
    p.closeWriteChannel();
    if (!p.waitForFinished(20000)) {
        p.kill();
        p.waitForFinished();
        return {-1, {}, QStringLiteral("timed out")};
    }
    return {p.exitCode(), QString::fromLocal8Bit(p.readAllStandardOutput()), QString::fromLocal8Bit(p.readAllStandardError())};
}
} // namespace

class TestCli : public QObject {
    Q_OBJECT
private slots:
    void help()
    {
        const Run r = run({QStringLiteral("--help")});
        QCOMPARE(r.code, 0);
        for (const char *opt : {"--simulate", "--config", "--plc", "--pico", "--camera", "--version", "--dds"})
            QVERIFY2(r.out.contains(QLatin1String(opt)), opt);
    }
    void version()
    {
        const Run r = run({QStringLiteral("--version")});
        QCOMPARE(r.code, 0);
        QVERIFY(r.out.startsWith(QStringLiteral("surgeon-console ")));
    }
    void badArgument_data()
    {
        QTest::addColumn<QStringList>("args");
        QTest::addColumn<QString>("message");
        QTest::newRow("unknown option") << QStringList{"--frobnicate"} << "Unknown option 'frobnicate'";
        QTest::newRow("plc without port") << QStringList{"--plc", "10.0.0.1"} << "--plc '10.0.0.1'";
        QTest::newRow("pico bad port") << QStringList{"--pico", "host:99999"} << "--pico 'host:99999'";
        QTest::newRow("missing value") << QStringList{"--config"} << "Missing value after '--config'";
        QTest::newRow("positional") << QStringList{"extra"} << "unexpected argument 'extra'";
        QTest::newRow("simulate with plc") << QStringList{"--simulate", "--plc", "h:1"} << "cannot be combined";
        QTest::newRow("bad config file") << QStringList{"--config", "/nonexistent.json"} << "cannot read /nonexistent.json";
        QTest::newRow("endless config file") << QStringList{"--config", "/dev/zero"} << "/dev/zero: a character device, not a regular file";
        QTest::newRow("config is a directory") << QStringList{"--config", "/"} << "a directory, not a regular file";
        QTest::newRow("headless alone") << QStringList{"--headless", "--simulate"} << "--headless needs --scenario FILE, --validate OUTDIR or --self-test OUTDIR";
        QTest::newRow("empty scenario") << QStringList{"--scenario", ""} << "--scenario: the file name is empty";
        QTest::newRow("allow-motion alone") << QStringList{"--simulate", "--allow-motion"} << "--allow-motion needs --self-test OUTDIR";
        QTest::newRow("self-test with scenario") << QStringList{"--self-test", "x", "--scenario", "y"} << "cannot be combined";
        QTest::newRow("set-pin without config") << QStringList{"--set-pin"} << "--set-pin needs --config FILE";
        QTest::newRow("set-pin with more") << QStringList{"--set-pin", "--config", "x.json", "--simulate"} << "--set-pin takes only --config FILE";
        QTest::newRow("fullscreen headless") << QStringList{"--fullscreen", "--self-test", "x", "--simulate"} << "--fullscreen needs a window";
        QTest::newRow("fullscreen set-pin") << QStringList{"--set-pin", "--config", "x.json", "--fullscreen"} << "--set-pin takes only --config FILE";
        QTest::newRow("dds domain not a number") << QStringList{"--simulate", "--dds", "seven"} << "--dds 'seven': expected a domain id in 0..232";
        QTest::newRow("dds domain too big") << QStringList{"--simulate", "--dds", "233"} << "--dds '233': expected a domain id in 0..232";
        QTest::newRow("dds domain empty") << QStringList{"--simulate", "--dds="} << "--dds '': expected a domain id in 0..232";
        QTest::newRow("dds domain negative") << QStringList{"--simulate", "--dds=-1"} << "--dds '-1': expected a domain id in 0..232";
        QTest::newRow("dds with set-pin") << QStringList{"--set-pin", "--config", "x.json", "--dds"} << "--set-pin takes only --config FILE";
        // A scenario that is not a regular file is a bad file (exit 2), refused without reading it.
        QTest::newRow("scenario device") << QStringList{"--headless", "--scenario", "/dev/zero"}
                                         << "/dev/zero: cannot read the scenario: it is a character device, not a regular file";
        QTest::newRow("scenario directory") << QStringList{"--headless", "--scenario", "/"}
                                            << "/: cannot read the scenario: it is a directory, not a regular file";
        // The session review (docs/replay.md).
        QTest::newRow("empty replay") << QStringList{"--replay", ""} << "--replay: the recording path is empty";
        QTest::newRow("summary alone") << QStringList{"--summary"} << "--export-csv and --summary need --replay PATH";
        QTest::newRow("export-csv alone") << QStringList{"--export-csv", "t.csv"} << "--export-csv and --summary need --replay PATH";
        QTest::newRow("empty export-csv") << QStringList{"--replay", "r", "--export-csv", ""} << "--export-csv: the file name is empty";
        QTest::newRow("replay with simulate") << QStringList{"--replay", "r", "--simulate"} << "--replay cannot be combined with --simulate";
        QTest::newRow("replay with scenario") << QStringList{"--replay", "r", "--scenario", "s.scn"} << "--replay cannot be combined with --scenario";
        QTest::newRow("replay with camera") << QStringList{"--replay", "r", "--camera", "0"} << "--replay cannot be combined with --camera";
        QTest::newRow("from not seconds") << QStringList{"--replay", "r", "--export-csv", "t.csv", "--from", "1,2,3"}
                                          << "--from '1,2,3': expected seconds since the recording's start";
        QTest::newRow("negative to") << QStringList{"--replay", "r", "--export-csv", "t.csv", "--to", "-1"} << "--to '-1': expected seconds";
        QTest::newRow("from after to") << QStringList{"--replay", "r", "--export-csv", "t.csv", "--from", "5", "--to", "2"} << "--from 5 is after --to 2";
        QTest::newRow("range without csv") << QStringList{"--replay", "r", "--summary", "--from", "1"} << "--from and --to with --replay need --export-csv FILE";
        QTest::newRow("no such recording") << QStringList{"--replay", "/nonexistent/rec", "--summary"} << "/nonexistent/rec: no such recording";
        QTest::newRow("not a recording") << QStringList{"--replay", "/etc/hostname", "--summary"} << "is not a recording";
        QTest::newRow("no window either") << QStringList{"--replay", "/nonexistent/rec"} << "no such recording";
    }
    void badArgument()
    {
        QFETCH(QStringList, args);
        QFETCH(QString, message);
        const Run r = run(args);
        QCOMPARE(r.code, 2);
        QVERIFY2(r.err.contains(message), qPrintable(r.err));
    }
    void corruptConfigFileNamesTheKey()
    {
        QTemporaryDir dir;
        const QString path = dir.filePath(QStringLiteral("bad.json"));
        QFile f(path);
        QVERIFY(f.open(QIODevice::WriteOnly));
        f.write("{\"schema_version\": 1, \"revision\": 1}");
        f.close();
        const Run r = run({QStringLiteral("--config"), path});
        QCOMPARE(r.code, 2);
        QVERIFY2(r.err.contains(QStringLiteral("robot: missing key")), qPrintable(r.err));
    }

    void setPinFromStandardInput_data()
    {
        QTest::addColumn<QByteArray>("input");
        QTest::addColumn<int>("code");
        QTest::addColumn<QString>("message");
        QTest::newRow("ok") << QByteArray("975310\n975310\n") << 0 << "Technician PIN set in";
        QTest::newRow("ok, CRLF") << QByteArray("975310\r\n975310\r\n") << 0 << "Technician PIN set in";
        QTest::newRow("differ") << QByteArray("975310\n975311\n") << 2 << "the two PINs differ";
        QTest::newRow("too short") << QByteArray("97531\n97531\n") << 2 << "at least 6 digits";
        QTest::newRow("letters") << QByteArray("97531x\n97531x\n") << 2 << "digits only";
        QTest::newRow("the default") << QByteArray("246810\n246810\n") << 2 << "not be the default PIN";
        QTest::newRow("once only") << QByteArray("975310\n") << 2 << "typed twice";
        QTest::newRow("nothing") << QByteArray() << 2 << "typed twice";
        QTest::newRow("a huge line") << QByteArray(1 << 20, '7') + "\n" << 2 << "at most 12 digits";
    }
    void setPinFromStandardInput()
    {
        QFETCH(QByteArray, input);
        QFETCH(int, code);
        QFETCH(QString, message);
        QTemporaryDir dir;
        const QString path = dir.filePath(QStringLiteral("robot.json"));
        QFile f(path);
        QVERIFY(f.open(QIODevice::WriteOnly));
        QFile defaults(QStringLiteral(SURGEON_SOURCE_DIR "/resources/config/default-config.json"));
        QVERIFY(defaults.open(QIODevice::ReadOnly));
        const QByteArray before = defaults.readAll();
        f.write(before);
        f.close();
        // A lock-out in force is cleared by a successful --set-pin (the way back in).
        const QString state = dir.filePath(QStringLiteral("data/technician-access.json"));
        QVERIFY(QDir().mkpath(dir.filePath(QStringLiteral("data"))));
        QFile s(state);
        QVERIFY(s.open(QIODevice::WriteOnly));
        s.write(R"({"wrong":0,"lockouts":3,"locked_for_s":2400,"locked_until_ms":9000000000000})");
        s.close();

        const Run r = run({QStringLiteral("--config"), path, QStringLiteral("--set-pin")}, input, dir.filePath(QStringLiteral("data")));
        QCOMPARE(r.code, code);
        QVERIFY2(r.err.contains(message), qPrintable(r.err.left(400)));
        QVERIFY(!r.err.contains(QStringLiteral("975310")) && !r.out.contains(QStringLiteral("975310"))); // never echoed
        QVERIFY(f.open(QIODevice::ReadOnly));
        const QByteArray after = f.readAll();
        f.close();
        QVERIFY(s.open(QIODevice::ReadOnly));
        const QByteArray stateAfter = s.readAll();
        s.close();
        if (code != 0) {
            QCOMPARE(after, before); // nothing changed
            QVERIFY(stateAfter.contains("\"lockouts\":3"));
            return;
        }
        QVERIFY(after.contains("$argon2id$v=19$m=262144,t=3,p=1$"));
        QVERIFY(!after.contains("975310"));
        QVERIFY(after.contains("\"revision\": 2"));
        QCOMPARE(QFileInfo(path).permissions() & (QFileDevice::ReadGroup | QFileDevice::ReadOther), QFileDevice::Permissions{});
        QVERIFY2(stateAfter.contains("\"lockouts\":0") && stateAfter.contains("\"locked_until_ms\":0"), stateAfter.constData());
        // The change is in the event log, the PIN is not.
        const QStringList logs = QDir(dir.filePath(QStringLiteral("data"))).entryList({QStringLiteral("events-*.jsonl")});
        QCOMPARE(logs.size(), 1);
        QFile log(QDir(dir.filePath(QStringLiteral("data"))).filePath(logs.first()));
        QVERIFY(log.open(QIODevice::ReadOnly));
        const QByteArray events = log.readAll();
        QVERIFY(events.contains("technician PIN changed with --set-pin"));
        QVERIFY(!events.contains("975310"));
    }

    void setPinRefusesABadConfiguration()
    {
        const Run r = run({QStringLiteral("--config"), QStringLiteral("/dev/zero"), QStringLiteral("--set-pin")}, "975310\n975310\n");
        QCOMPARE(r.code, 2);
        QVERIFY2(r.err.contains(QStringLiteral("not a regular file")), qPrintable(r.err));
    }
};

QTEST_GUILESS_MAIN(TestCli)
#include "tst_cli.moc"
