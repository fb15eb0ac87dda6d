// The surgeon-console command line, run as a user runs it.
#include <QProcess>
#include <QTemporaryDir>
#include <QTest>

namespace {
struct Run {
    int code;
    QString out;
    QString err;
};

Run run(const QStringList &args)
{
    QProcess p;
    p.setProgram(QStringLiteral(SURGEON_BIN_DIR "/surgeon-console"));
    p.setArguments(args);
    p.start();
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
        for (const char *opt : {"--simulate", "--config", "--plc", "--pico", "--camera", "--version"})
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
        // A scenario that is not a regular file is a bad file (exit 2), refused without reading it.
        QTest::newRow("scenario device") << QStringList{"--headless", "--scenario", "/dev/zero"}
                                         << "/dev/zero: cannot read the scenario: it is a character device, not a regular file";
        QTest::newRow("scenario directory") << QStringList{"--headless", "--scenario", "/"}
                                            << "/: cannot read the scenario: it is a directory, not a regular file";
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
};

QTEST_GUILESS_MAIN(TestCli)
#include "tst_cli.moc"
