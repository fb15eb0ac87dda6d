// `surgeon-console --scenario FILE`, run as a user runs it: the real executable on the simulated
// robot (headless, and once with its window offscreen). The example session passes (exit 0), the
// failure example fails at its line (exit 1), bad files are refused before anything starts (exit 2):
// also files that are not regular files or too large, promptly, and messages quote the offending
// text short and escaped. quoteInput() itself is checked directly.
#include "scenario.h"

#include <QDir>
#include <QElapsedTimer>
#include <QFile>
#include <QFileInfo>
#include <QImage>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QRegularExpression>
#include <QTemporaryDir>
#include <QTest>

#include <sys/stat.h>

#include <cmath>

class TestScenario : public QObject {
    Q_OBJECT
private:
    struct Run {
        int code = -1;
        QString out, err;
    };

    Run run(const QString &file, bool headless = true, int timeoutMs = 90000)
    {
        QProcess p;
        p.setProgram(QStringLiteral(SURGEON_BIN_DIR "/surgeon-console"));
        QStringList args{QStringLiteral("--simulate"), QStringLiteral("--camera"), QStringLiteral("synthetic"),
                         QStringLiteral("--config"), m_config, QStringLiteral("--scenario"), file};
        if (headless)
            args << QStringLiteral("--headless");
        p.setArguments(args);
        QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
        env.insert(QStringLiteral("SURGEON_DATA_DIR"), m_dir.path());
        env.insert(QStringLiteral("SPNAV_SOCKET"), m_dir.filePath(QStringLiteral("no-spacenavd.sock")));
        env.insert(QStringLiteral("QT_QPA_PLATFORM"), QStringLiteral("offscreen"));
        env.insert(QStringLiteral("XDG_RUNTIME_DIR"), m_dir.path()); // 0700: no Qt warning on stderr
        p.setProcessEnvironment(env);
        p.setWorkingDirectory(m_dir.path());
        p.start();
        Run r;
        if (!p.waitForStarted(10000) || !p.waitForFinished(timeoutMs)) {
            p.kill();
            p.waitForFinished(3000);
            r.err = QStringLiteral("did not finish: ") + QString::fromLocal8Bit(p.readAllStandardError());
            return r;
        }
        r.code = p.exitStatus() == QProcess::NormalExit ? p.exitCode() : -2;
        r.out = QString::fromLocal8Bit(p.readAllStandardOutput());
        r.err = QString::fromLocal8Bit(p.readAllStandardError());
        return r;
    }

    QString write(const QString &name, const QString &text) { return writeBytes(name, text.toUtf8()); }
    QString writeBytes(const QString &name, const QByteArray &bytes)
    {
        const QString path = m_dir.filePath(name);
        QFile f(path);
        if (!f.open(QIODevice::WriteOnly | QIODevice::Truncate) || f.write(bytes) != bytes.size())
            return {};
        return path;
    }

    static QString example(const char *name)
    {
        return QStringLiteral(SURGEON_SOURCE_DIR "/resources/scenarios/") + QLatin1String(name);
    }

private slots:
    void initTestCase()
    {
        QVERIFY(m_dir.isValid());
        // The shipped defaults with a 640×360 synthetic camera: rendering the 1080p picture at
        // 30 fps took most of a core, so that with a second test and a CPU hog beside it the
        // console's own GUI thread (which plays the scripts) was starved past stale_input_ms and
        // teleoperation held, rightly, in the middle of an `input` step (limitsDemoPasses failed
        // so once in a run beside `sha256sum /dev/zero`).
        QFile in(QStringLiteral(SURGEON_SOURCE_DIR "/resources/config/default-config.json"));
        QVERIFY(in.open(QIODevice::ReadOnly));
        QJsonObject root = QJsonDocument::fromJson(in.readAll()).object();
        QJsonObject camera = root.value(QStringLiteral("camera")).toObject();
        camera.insert(QStringLiteral("width"), 640);
        camera.insert(QStringLiteral("height"), 360);
        root.insert(QStringLiteral("camera"), camera);
        m_config = m_dir.filePath(QStringLiteral("scenario-config.json"));
        QFile out(m_config);
        QVERIFY(out.open(QIODevice::WriteOnly));
        out.write(QJsonDocument(root).toJson());
        QVERIFY(QFileInfo::exists(QStringLiteral(SURGEON_BIN_DIR "/surgeon-console")));
    }

    void sessionExamplePasses()
    {
        const Run r = run(example("surgeon-session.scn"));
        QVERIFY2(r.code == 0, qPrintable(QStringLiteral("exit %1\n%2\n%3").arg(r.code).arg(r.out, r.err)));
        QVERIFY2(r.out.contains(QStringLiteral("every expectation held")), qPrintable(r.out));
        // One line per step, each ok; the refusal was seen and the tip moved.
        QVERIFY(r.out.contains(QRegularExpression(QStringLiteral("line +8: expect refused — ok \\(.+\\)"))));
        QVERIFY(r.out.contains(QRegularExpression(QStringLiteral("expect moved norm 5 60 — ok \\(norm [0-9.]+ mm\\)"))));
        QVERIFY(r.out.contains(QStringLiteral("expect state E-Stop — ok")));
        QVERIFY(!r.out.contains(QStringLiteral("FAILED")));
        QVERIFY2(!r.err.contains(QStringLiteral(".scn:")), qPrintable(r.err));
        // The event log of the run recorded the scenario and the E-stop.
        const QStringList logs = QDir(m_dir.path()).entryList({QStringLiteral("events-*.jsonl")}, QDir::Files, QDir::Time);
        QVERIFY(!logs.isEmpty());
        QFile log(m_dir.filePath(logs.first()));
        QVERIFY(log.open(QIODevice::ReadOnly));
        const QByteArray text = log.readAll();
        QVERIFY(text.contains("scenario passed"));
        QVERIFY(text.contains("E-stop"));
    }

    void limitsDemoPasses()
    {
        const Run r = run(example("limits-demo.scn"));
        QVERIFY2(r.code == 0, qPrintable(QStringLiteral("exit %1\n%2\n%3").arg(r.code).arg(r.out, r.err)));
        QVERIFY2(r.out.contains(QStringLiteral("expect near_limit lower limit — ok (q3 near its lower limit (retracted))")), qPrintable(r.out));
        // The measured insertion range is printed: it went down to the limit (152 mm), not past it.
        const QRegularExpression seen(QStringLiteral("expect stayed insertion 151.5 176 — ok \\(seen ([0-9.]+)\\.\\.([0-9.]+) mm\\)"));
        const QRegularExpressionMatch m = seen.match(r.out);
        QVERIFY2(m.hasMatch(), qPrintable(r.out));
        QVERIFY2(m.captured(1).toDouble() < 155.0, qPrintable(m.captured(0)));
    }

    // The instrument's rules end to end on pico-sim: a restart comes back unhomed and needs
    // `home wrist`, stalled telemetry faults, an overcurrent names its axis, an ERR storm faults.
    void instrumentFaultsExamplePasses()
    {
        const Run r = run(example("instrument-faults.scn"));
        QVERIFY2(r.code == 0, qPrintable(QStringLiteral("exit %1\n%2\n%3").arg(r.code).arg(r.out, r.err)));
        QVERIFY2(r.out.contains(QStringLiteral("expect state Enabled — ok")), qPrintable(r.out));
        QVERIFY2(r.out.contains(QStringLiteral("expect fault telemetry lost — ok")), qPrintable(r.out));
        QVERIFY2(r.out.contains(QStringLiteral("expect fault overcurrent on pitch — ok")), qPrintable(r.out));
        QVERIFY2(r.out.contains(QStringLiteral("expect fault refused — ok")), qPrintable(r.out));
        QVERIFY(!r.out.contains(QStringLiteral("FAILED")));
    }

    void failureExampleExitsOneAtItsLine()
    {
        const QString file = example("expect-fails.scn");
        const Run r = run(file);
        QVERIFY2(r.code == 1, qPrintable(QStringLiteral("exit %1\n%2\n%3").arg(r.code).arg(r.out, r.err)));
        QVERIFY2(r.err.contains(file + QStringLiteral(":8: expected state Ready, got Enabled")), qPrintable(r.err));
        QVERIFY(r.out.contains(QStringLiteral("expect state Ready — FAILED")));
        QVERIFY(!r.out.contains(QStringLiteral("expect state Enabled"))); // stopped at the failure
        // Left safe: the drives were disabled after the failure.
        const QStringList logs = QDir(m_dir.path()).entryList({QStringLiteral("events-*.jsonl")}, QDir::Files, QDir::Time);
        QVERIFY(!logs.isEmpty());
        QFile log(m_dir.filePath(logs.first()));
        QVERIFY(log.open(QIODevice::ReadOnly));
        const QByteArray text = log.readAll();
        QVERIFY(text.contains("scenario failed at line 8"));
        QVERIFY(text.contains("disable by scenario end: accepted"));
    }

    void badFileExitsTwo_data()
    {
        QTest::addColumn<QString>("text");
        QTest::addColumn<int>("line");
        QTest::addColumn<QString>("message");
        QTest::newRow("unknown command") << "wait_state Connected\n# comment\nfly_to 1 2 3\n" << 3 << "unknown command 'fly_to'";
        QTest::newRow("bad number") << "wait 100\nmove_to 10 abc 30\n" << 2 << "Y 'abc' is not a number";
        QTest::newRow("bad state") << "\nwait_state Flying 1000\n" << 2 << "unknown state 'Flying'";
        QTest::newRow("bad expect state") << "enable\nexpect state Armed\n" << 2 << "unknown state 'Armed'";
        QTest::newRow("negative wait") << "wait -5\n" << 1 << "'-5' is not a whole number of milliseconds";
        QTest::newRow("axis out of range") << "input 0 0 0 0 0 0 0\ninput 100 1.5 0 0 0 0 0\n" << 2 << "x = 1.5 is outside -1..1";
        QTest::newRow("time backwards") << "input 100 0 0 0 0 0 0\ninput 50 0 0 0 0 0 0\n" << 2 << "before the previous sample";
        QTest::newRow("refused without action") << "wait 10\nexpect refused\n" << 2 << "must follow an action";
        QTest::newRow("moved without mark") << "expect moved norm 1\n" << 1 << "needs an earlier 'mark'";
        QTest::newRow("unreachable target") << "wait 1\nmove_to 0 0 5\n" << 2 << "cannot be reached";
        QTest::newRow("missing argument") << "jog +x\n" << 1 << "jog takes 2 arguments";
        QTest::newRow("record what") << "wait 1\nrecord pause\n" << 2 << "record: expected start or stop, got 'pause'";
        QTest::newRow("record alone") << "record\n" << 1 << "record takes 1 argument";
    }

    void badFileExitsTwo()
    {
        QFETCH(QString, text);
        QFETCH(int, line);
        QFETCH(QString, message);
        const QString file = write(QStringLiteral("bad.scn"), text);
        QVERIFY(!file.isEmpty());
        const Run r = run(file, true, 20000);
        QVERIFY2(r.code == 2, qPrintable(QStringLiteral("exit %1\n%2\n%3").arg(r.code).arg(r.out, r.err)));
        const QString expected = QStringLiteral("%1:%2: ").arg(file).arg(line);
        const QStringList lines = r.err.split(QLatin1Char('\n'), Qt::SkipEmptyParts);
        QVERIFY2(lines.size() == 1, qPrintable(r.err)); // the first mistake only
        QVERIFY2(lines[0].startsWith(expected), qPrintable(r.err));
        QVERIFY2(lines[0].contains(message), qPrintable(r.err));
        QVERIFY2(r.out.isEmpty(), qPrintable(r.out)); // nothing was started
    }

    void missingFileExitsTwo()
    {
        const Run r = run(m_dir.filePath(QStringLiteral("absent.scn")), true, 20000);
        QCOMPARE(r.code, 2);
        QVERIFY2(r.err.contains(QStringLiteral("cannot read the scenario")), qPrintable(r.err));
    }

    // Only regular files of at most 16 MiB are read: a device that never ends, a FIFO nobody
    // writes, a directory and a 17 MiB file are refused at once, by what they are.
    void notAScenarioFileExitsTwoPromptly_data()
    {
        QTest::addColumn<QString>("path");
        QTest::addColumn<QString>("message");
        QTest::newRow("/dev/zero") << QStringLiteral("/dev/zero") << QStringLiteral("it is a character device, not a regular file");
        const QString fifo = m_dir.filePath(QStringLiteral("fifo.scn"));
        QFile::remove(fifo);
        QVERIFY(::mkfifo(QFile::encodeName(fifo).constData(), 0600) == 0);
        QTest::newRow("fifo") << fifo << QStringLiteral("it is a FIFO (named pipe), not a regular file");
        const QString dir = m_dir.filePath(QStringLiteral("dir.scn"));
        QVERIFY(QDir().mkpath(dir));
        QTest::newRow("directory") << dir << QStringLiteral("it is a directory, not a regular file");
        // 17 MiB of comment lines: would be "no steps" if it were read.
        const QByteArray comment = QByteArray("#") + QByteArray(1022, 'x') + '\n';
        const QString big = writeBytes(QStringLiteral("big.scn"), comment.repeated(17 * 1024));
        QVERIFY(!big.isEmpty());
        QCOMPARE(QFileInfo(big).size(), 17LL * 1024 * 1024);
        QTest::newRow("17 MiB") << big << QStringLiteral("it is larger than 16 MiB (17825792 bytes)");
    }

    void notAScenarioFileExitsTwoPromptly()
    {
        QFETCH(QString, path);
        QFETCH(QString, message);
        QElapsedTimer t;
        t.start();
        const Run r = run(path, true, 20000);
        QVERIFY2(r.code == 2, qPrintable(QStringLiteral("exit %1\n%2\n%3").arg(r.code).arg(r.out, r.err)));
        QVERIFY2(t.elapsed() < 10000, qPrintable(QString::number(t.elapsed())));
        const QStringList lines = r.err.split(QLatin1Char('\n'), Qt::SkipEmptyParts);
        QVERIFY2(lines.size() == 1, qPrintable(r.err));
        QCOMPARE(lines[0], QStringLiteral("%1: cannot read the scenario: %2").arg(path, message));
        QVERIFY2(r.out.isEmpty(), qPrintable(r.out));
    }

    // A 10 MB line is quoted by its first 120 characters and "…": the message stays short.
    void longLineIsQuotedShort()
    {
        const QString file = writeBytes(QStringLiteral("long.scn"), QByteArray(10'000'000, 'A') + '\n');
        QVERIFY(!file.isEmpty());
        const Run r = run(file, true, 30000);
        QVERIFY2(r.code == 2, qPrintable(QStringLiteral("exit %1, %2 bytes on stderr").arg(r.code).arg(r.err.size())));
        const QStringList lines = r.err.split(QLatin1Char('\n'), Qt::SkipEmptyParts);
        QVERIFY2(lines.size() == 1, qPrintable(r.err.left(400)));
        QVERIFY2(lines[0].size() <= 300, qPrintable(QStringLiteral("%1 characters: %2").arg(lines[0].size()).arg(lines[0].left(400))));
        QCOMPARE(lines[0], QStringLiteral("%1:1: unknown command '%2…'").arg(file, QString(120, QLatin1Char('A'))));
    }

    // Terminal escape sequences in the file reach the terminal escaped, not as they are: in parse
    // errors (exit 2) and in what a run prints and fails with (exit 1).
    void escapeSequencesAreEscaped_data()
    {
        QTest::addColumn<QByteArray>("text");
        QTest::addColumn<int>("code");
        QTest::addColumn<QString>("message");
        QTest::newRow("unknown command") << QByteArray("wait 10\n\x1b[2J\n") << 2 << QStringLiteral(":2: unknown command '\\x1b[2J'");
        QTest::newRow("token") << QByteArray("wait_state \x1b[2J\x1b]0;owned\x07\n") << 2
                               << QStringLiteral(":1: unknown state '\\x1b[2J\\x1b]0;owned\\x07' (states:");
        QTest::newRow("number") << QByteArray("wait 1\x1b[8m\n") << 2 << QStringLiteral(":1: wait '1\\x1b[8m' is not a whole number");
        QTest::newRow("expectation text") << QByteArray("expect fault \x1b[31mred\x1b[0m\n") << 1
                                          << QStringLiteral(":1: expected a fault containing '\\x1b[31mred\\x1b[0m', got no fault");
    }

    void escapeSequencesAreEscaped()
    {
        QFETCH(QByteArray, text);
        QFETCH(int, code);
        QFETCH(QString, message);
        const QString file = writeBytes(QStringLiteral("escape.scn"), text);
        QVERIFY(!file.isEmpty());
        const Run r = run(file, true, 60000);
        QVERIFY2(r.code == code, qPrintable(QStringLiteral("exit %1\n%2\n%3").arg(r.code).arg(r.out, r.err)));
        QVERIFY2(r.err.contains(file + message), qPrintable(r.err));
        QVERIFY2(!r.err.contains(QChar(0x1b)) && !r.err.contains(QChar(0x07)), qPrintable(r.err));
        QVERIFY2(!r.out.contains(QChar(0x1b)) && !r.out.contains(QChar(0x07)), qPrintable(r.out));
        if (code == 1) // the step line on stdout is escaped too
            QVERIFY2(r.out.contains(QStringLiteral("line   1: expect fault \\x1b[31mred\\x1b[0m — FAILED")), qPrintable(r.out));
    }

    // The one helper every quoting message uses.
    void quoteInput_data()
    {
        QTest::addColumn<QString>("text");
        QTest::addColumn<QString>("quoted");
        const QString a118(118, QLatin1Char('a'));
        QTest::newRow("plain") << QStringLiteral("fly_to") << QStringLiteral("fly_to");
        QTest::newRow("empty") << QString() << QString();
        QTest::newRow("esc") << QStringLiteral("\x1b[2J") << QStringLiteral("\\x1b[2J");
        QTest::newRow("whitespace") << QStringLiteral("a\tb\nc\rd e") << QStringLiteral("a\\tb\\nc\\rd e");
        QTest::newRow("backslash") << QStringLiteral("a\\x1b") << QStringLiteral("a\\\\x1b");
        QTest::newRow("bel del nul") << QString::fromUtf16(u"\a\x7f\0", 3) << QStringLiteral("\\x07\\x7f\\x00");
        QTest::newRow("c1 csi") << QString(QChar(0x9b)) + QStringLiteral("2J") << QStringLiteral("\\x9b2J");
        QTest::newRow("bidi override") << QString(QChar(0x202e)) << QStringLiteral("\\u202e");
        QTest::newRow("line separator") << QString(QChar(0x2028)) << QStringLiteral("\\u2028");
        QTest::newRow("lone surrogate") << QString(QChar(0xd800)) << QStringLiteral("\\ud800");
        QTest::newRow("tag character") << QString::fromUcs4(U"\U000e0001", 1) << QStringLiteral("\\U000e0001");
        QTest::newRow("printable non-ascii") << QStringLiteral("déjà vu µm °") << QStringLiteral("déjà vu µm °");
        QTest::newRow("emoji") << QString::fromUcs4(U"\U0001f600", 1) << QString::fromUcs4(U"\U0001f600", 1);
        QTest::newRow("120 fits") << QString(120, QLatin1Char('x')) << QString(120, QLatin1Char('x'));
        QTest::newRow("121 cut") << QString(121, QLatin1Char('x')) << QString(120, QLatin1Char('x')) + QChar(0x2026);
        QTest::newRow("escape not split") << a118 + QStringLiteral("\x1b") << a118 + QChar(0x2026);
        QTest::newRow("pair not split") << a118 + QLatin1Char('a') + QString::fromUcs4(U"\U0001f600", 1) << a118 + QLatin1Char('a') + QChar(0x2026);
        QTest::newRow("all escapes") << QString(1000, QChar(0x1b)) << QStringLiteral("\\x1b").repeated(30) + QChar(0x2026);
    }

    void quoteInput()
    {
        QFETCH(QString, text);
        QFETCH(QString, quoted);
        QCOMPARE(sc::app::quoteInput(text), quoted);
    }

    // Through a symbolic link, a regular file is a regular file.
    void linkToScenarioIsRead()
    {
        const QString file = write(QStringLiteral("target.scn"), QStringLiteral("wait 10\nmark\n"));
        const QString link = m_dir.filePath(QStringLiteral("link.scn"));
        QFile::remove(link);
        QVERIFY(QFile::link(file, link));
        const auto loaded = sc::app::loadScenario(link);
        if (const auto *e = std::get_if<sc::app::ScenarioError>(&loaded))
            QFAIL(qPrintable(e->text()));
        QCOMPARE(std::get<sc::app::Scenario>(loaded).steps.size(), std::size_t(2));
    }

    // Each line becomes the step of its command, holding that command's values in SI units; the
    // lines of an input block become one step.
    void parsesIntoOneStepPerCommand()
    {
        using namespace sc::app;
        const auto parsed = parseScenario(QStringLiteral("wait 250\n"
                                                         "wait_state Ready\n"
                                                         "home q1 wrist   # a comment\n"
                                                         "input 0 0.5 0 0 0 0 0 0x1\n"
                                                         "input 100 0 0 0 0 0 0\n"
                                                         "mark\n"
                                                         "expect moved q1 -5 5\n"
                                                         "sim pico overcurrent yaw\n"
                                                         "expect plc_bit homed off\n"),
                                          QStringLiteral("kinds.scn"));
        if (const auto *e = std::get_if<ScenarioError>(&parsed))
            QFAIL(qPrintable(e->text()));
        const std::vector<ScenarioStep> &steps = std::get<Scenario>(parsed).steps;
        QCOMPARE(steps.size(), std::size_t(8));
        QCOMPARE(std::get<WaitStep>(steps[0].kind).durationMs, 250);
        QCOMPARE(std::get<WaitStateStep>(steps[1].kind).state, sc::core::SystemState::Ready);
        QCOMPARE(std::get<WaitStateStep>(steps[1].kind).timeoutMs, 10000);
        QCOMPARE(std::get<HomeStep>(steps[2].kind).mask, std::uint8_t(0b1001));
        QCOMPARE(steps[2].text, QStringLiteral("home q1 wrist"));
        const InputStep &input = std::get<InputStep>(steps[3].kind);
        QCOMPARE(steps[3].line, 4);
        QCOMPARE(input.samples.size(), std::size_t(2));
        QCOMPARE(input.samples[0].buttons, 1u);
        QCOMPARE(input.samples[1].at.count(), 100);
        QCOMPARE(input.samples[1].line, 5);
        QVERIFY(std::holds_alternative<MarkStep>(steps[4].kind));
        const ExpectMovedStep &moved = std::get<ExpectMovedStep>(steps[5].kind);
        QCOMPARE(moved.quantity, ScenarioQuantity::Q1);
        QVERIFY(std::abs(moved.min + 5.0 * M_PI / 180.0) < 1e-12);
        QVERIFY(moved.max && std::abs(*moved.max - 5.0 * M_PI / 180.0) < 1e-12);
        QCOMPARE(std::get<SimPicoStep>(steps[6].kind).injection, SimPicoStep::Injection::Overcurrent);
        QCOMPARE(std::get<SimPicoStep>(steps[6].kind).axis, sc::drivers::pico::kAxisYaw);
        QCOMPARE(std::get<ExpectPlcBitStep>(steps[7].kind).on, false);
    }

    // docs/scenarios.md's command tables list the parser's commands and expectations, row for row.
    void commandTableIsTheDocs()
    {
        QFile doc(QStringLiteral(SURGEON_SOURCE_DIR "/docs/scenarios.md"));
        QVERIFY(doc.open(QIODevice::ReadOnly));
        QStringList documented;
        static const QRegularExpression row(QStringLiteral("^\\| `(expect [a-z_]+|[a-z_]+)"));
        for (const QString &line : QString::fromUtf8(doc.readAll()).split(QLatin1Char('\n')))
            if (const QRegularExpressionMatch m = row.match(line); m.hasMatch())
                documented << m.captured(1);
        QStringList parsed;
        for (const sc::app::ScenarioCommandInfo &c : sc::app::scenarioCommands()) {
            parsed << QLatin1String(c.keyword);
            QVERIFY2(QLatin1String(c.usage).startsWith(QLatin1String(c.keyword)), c.usage);
            QVERIFY2(*c.summary, c.keyword);
        }
        documented.sort();
        parsed.sort();
        QCOMPARE(documented, parsed);
    }

    void withWindowOffscreen()
    {
        const QString shot = QStringLiteral(SURGEON_TEST_ARTIFACTS "/scenario_window.png");
        QFile::remove(shot);
        const QString file = write(QStringLiteral("window.scn"),
                                   QStringLiteral("wait_state Connected 15000\n"
                                                  "enable\n"
                                                  "wait_state Enabled 5000\n"
                                                  "expect plc_bit enabled\n"
                                                  "expect plc_bit homed off\n"
                                                  "wait 300\n"
                                                  "screenshot %1\n")
                                       .arg(shot));
        const Run r = run(file, false, 30000);
        QVERIFY2(r.code == 0, qPrintable(QStringLiteral("exit %1\n%2\n%3").arg(r.code).arg(r.out, r.err)));
        QVERIFY(!r.out.contains(QStringLiteral("skipped (headless)")));
        const QImage image(shot);
        QVERIFY(!image.isNull());
        QVERIFY(image.width() >= 1000);
    }

private:
    QTemporaryDir m_dir;
    QString m_config; ///< the defaults with a small camera (initTestCase)
};

QTEST_MAIN(TestScenario)
#include "tst_scenario.moc"
