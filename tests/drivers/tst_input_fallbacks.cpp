// The inputs that are not the 3D mouse (keyboard jog, scripted file) and the pure mapping
// function applyInputSettings().
#include "sc/drivers/input.h"
#include "sc/drivers/keyboard_jog_input.h"
#include "sc/drivers/scripted_input.h"

#include <QDir>
#include <QElapsedTimer>
#include <QSignalSpy>
#include <QTemporaryDir>
#include <QTest>

namespace sc::drivers {
char *toString(const InputLinkState &state)
{
    return qstrdup(qPrintable(sc::drivers::linkStateName(state)));
}
} // namespace sc::drivers

using sc::drivers::InputLinkState;
using sc::drivers::InputSample;
using sc::drivers::InputSettings;
using sc::drivers::JogAction;
using sc::drivers::KeyboardJogInput;
using sc::drivers::ScriptedInput;
using sc::drivers::ScriptError;
using sc::drivers::ScriptStep;

using Axes = std::array<double, 6>;
using AxisMap = std::array<int, 6>;
using AxisInvert = std::array<bool, 6>;
Q_DECLARE_METATYPE(Axes)
Q_DECLARE_METATYPE(AxisMap)
Q_DECLARE_METATYPE(AxisInvert)

namespace {

bool near(const Axes &a, const Axes &b, double tol = 1e-12)
{
    for (int i = 0; i < 6; ++i) {
        if (std::abs(a[i] - b[i]) > tol)
            return false;
    }
    return true;
}

QString show(const Axes &a)
{
    QStringList p;
    for (double v : a)
        p << QString::number(v, 'g', 6);
    return p.join(QLatin1Char(' '));
}

} // namespace

class TestInputFallbacks : public QObject {
    Q_OBJECT

private slots:
    // ---- applyInputSettings ----
    void applySettings_data()
    {
        QTest::addColumn<Axes>("raw");
        QTest::addColumn<AxisMap>("map");
        QTest::addColumn<AxisInvert>("invert");
        QTest::addColumn<double>("deadBand");
        QTest::addColumn<bool>("dominant");
        QTest::addColumn<Axes>("expected");
        const std::array<int, 6> id{0, 1, 2, 3, 4, 5};
        const std::array<bool, 6> none{};
        QTest::newRow("identity, no band") << Axes{0.1, -0.2, 0.3, -0.4, 0.5, -1.0} << id << none << 0.0 << false
                                           << Axes{0.1, -0.2, 0.3, -0.4, 0.5, -1.0};
        QTest::newRow("inside band is zero") << Axes{0.05, -0.05, 0.049, 0, 0, 0} << id << none << 0.05 << false
                                             << Axes{0, 0, 0, 0, 0, 0};
        // (0.525 - 0.05) / 0.95 = 0.5; full deflection still reaches 1
        QTest::newRow("band rescaled, continuous") << Axes{0.525, -0.525, 1.0, -1.0, 0.0500001, 0} << id << none << 0.05
                                                   << false << Axes{0.5, -0.5, 1.0, -1.0, 0.0000001 / 0.95, 0};
        QTest::newRow("swap y and z") << Axes{0.1, 0.2, 0.3, 0, 0, 0} << std::array<int, 6>{0, 2, 1, 3, 4, 5} << none << 0.0
                                      << false << Axes{0.1, 0.3, 0.2, 0, 0, 0};
        QTest::newRow("invert x and rz") << Axes{0.1, 0.2, 0.3, 0.4, 0.5, 0.6} << id
                                         << std::array<bool, 6>{true, false, false, false, false, true} << 0.0 << false
                                         << Axes{-0.1, 0.2, 0.3, 0.4, 0.5, -0.6};
        QTest::newRow("map then invert") << Axes{0.7, 0, 0, 0, 0, 0} << std::array<int, 6>{1, 0, 2, 3, 4, 5}
                                         << std::array<bool, 6>{false, true, false, false, false, false} << 0.0 << false
                                         << Axes{0, -0.7, 0, 0, 0, 0};
        QTest::newRow("dominant keeps largest of each triple") << Axes{0.2, -0.6, 0.5, 0.1, 0.3, -0.9} << id << none << 0.0
                                                               << true << Axes{0, -0.6, 0, 0, 0, -0.9};
        QTest::newRow("dominant tie: lower index") << Axes{0.4, -0.4, 0.1, 0.2, 0.2, 0.2} << id << none << 0.0 << true
                                                   << Axes{0.4, 0, 0, 0.2, 0, 0};
        QTest::newRow("dominant after band") << Axes{0.06, 0.04, 0, 0, 0, 0} << id << none << 0.05 << true
                                             << Axes{0.01 / 0.95, 0, 0, 0, 0, 0};
        QTest::newRow("band above 0.5 clamped") << Axes{0.75, 0, 0, 0, 0, 0} << id << none << 0.9 << false
                                                << Axes{0.5, 0, 0, 0, 0, 0};
        QTest::newRow("bad map entry gives zero") << Axes{0.3, 0.3, 0.3, 0, 0, 0} << std::array<int, 6>{0, 9, -1, 3, 4, 5}
                                                  << none << 0.0 << false << Axes{0.3, 0, 0, 0, 0, 0};
        QTest::newRow("out of range input clamped") << Axes{3.0, -2.0, 0, 0, 0, 0} << id << none << 0.0 << false
                                                    << Axes{1.0, -1.0, 0, 0, 0, 0};
    }

    void applySettings()
    {
        QFETCH(Axes, raw);
        QFETCH(AxisMap, map);
        QFETCH(AxisInvert, invert);
        QFETCH(double, deadBand);
        QFETCH(bool, dominant);
        QFETCH(Axes, expected);
        InputSettings set;
        set.axisMap = map;
        set.axisInvert = invert;
        set.deadBand = deadBand;
        set.dominantAxis = dominant;
        InputSample in;
        in.axes = raw;
        in.buttons = 0x5;
        in.sequence = 42;
        const InputSample out = sc::drivers::applyInputSettings(in, set);
        QVERIFY2(near(out.axes, expected, 1e-9), qPrintable(show(out.axes) + QStringLiteral(" != ") + show(expected)));
        QCOMPARE(out.buttons, 0x5U);
        QCOMPARE(out.sequence, std::uint64_t(42));
    }

    void applySettingsIsContinuousAtTheBandEdge()
    {
        InputSettings set;
        set.deadBand = 0.1;
        double previous = 0.0;
        for (int i = 0; i <= 1000; ++i) {
            InputSample s;
            s.axes[0] = i / 1000.0;
            const double v = sc::drivers::applyInputSettings(s, set).axes[0];
            QVERIFY(v >= previous);          // monotonic
            QVERIFY(v - previous < 0.0021); // no jump (slope 1/0.9 × 0.001)
            previous = v;
        }
        QCOMPARE(previous, 1.0);
    }

    // ---- keyboard jog ----
    void keyboardKeys_data()
    {
        QTest::addColumn<int>("key");
        QTest::addColumn<int>("axis");
        QTest::addColumn<double>("sign");
        QTest::newRow("D +x") << int(Qt::Key_D) << 0 << 1.0;
        QTest::newRow("A -x") << int(Qt::Key_A) << 0 << -1.0;
        QTest::newRow("W +y") << int(Qt::Key_W) << 1 << 1.0;
        QTest::newRow("S -y") << int(Qt::Key_S) << 1 << -1.0;
        QTest::newRow("E +z") << int(Qt::Key_E) << 2 << 1.0;
        QTest::newRow("Q -z") << int(Qt::Key_Q) << 2 << -1.0;
        QTest::newRow("I +rx") << int(Qt::Key_I) << 3 << 1.0;
        QTest::newRow("K -rx") << int(Qt::Key_K) << 3 << -1.0;
        QTest::newRow("L +ry") << int(Qt::Key_L) << 4 << 1.0;
        QTest::newRow("J -ry") << int(Qt::Key_J) << 4 << -1.0;
        QTest::newRow("O +rz") << int(Qt::Key_O) << 5 << 1.0;
        QTest::newRow("U -rz") << int(Qt::Key_U) << 5 << -1.0;
    }

    void keyboardKeys()
    {
        QFETCH(int, key);
        QFETCH(int, axis);
        QFETCH(double, sign);
        KeyboardJogInput jog;
        QSignalSpy samples(&jog, &KeyboardJogInput::sampleReceived);
        QVERIFY(jog.keyPressed(key));
        Axes expected{};
        expected[axis] = 0.5 * sign;
        QVERIFY2(near(jog.latest().axes, expected), qPrintable(show(jog.latest().axes)));
        QCOMPARE(samples.size(), 1);
        QVERIFY(jog.keyPressed(key)); // auto-repeat-like second press changes nothing
        QCOMPARE(samples.size(), 1);
        QVERIFY(jog.keyReleased(key));
        QVERIFY(jog.latest().isNeutral());
        QCOMPARE(samples.size(), 2);
    }

    void keyboardCombinationsAndButtons()
    {
        KeyboardJogInput jog;
        QCOMPARE(jog.state(), InputLinkState::Connected);
        QSignalSpy buttons(&jog, &KeyboardJogInput::buttonChanged);
        jog.setDeflection(0.3);
        jog.keyPressed(Qt::Key_D);
        jog.keyPressed(Qt::Key_W);
        QVERIFY(near(jog.latest().axes, {0.3, 0.3, 0, 0, 0, 0}));
        jog.keyPressed(Qt::Key_A); // opposite keys cancel
        QVERIFY(near(jog.latest().axes, {0, 0.3, 0, 0, 0, 0}));
        QVERIFY(!jog.keyPressed(Qt::Key_F1)); // not a jog key
        jog.keyPressed(Qt::Key_Space);
        QCOMPARE(jog.latest().buttons, 0b01U);
        jog.keyPressed(Qt::Key_G);
        QCOMPARE(jog.latest().buttons, 0b11U);
        QCOMPARE(buttons.size(), 2);
        QCOMPARE(buttons.at(0).at(0).toInt(), 0);
        QCOMPARE(buttons.at(0).at(1).toBool(), true);
        QCOMPARE(buttons.at(1).at(0).toInt(), 1);
        jog.keyReleased(Qt::Key_Space);
        QCOMPARE(jog.latest().buttons, 0b10U);
        jog.setButtonAssignment(4, 7);
        QCOMPARE(jog.latest().buttons, 1U << 7);
        const std::uint64_t seq = jog.latest().sequence;
        jog.releaseAll();
        QVERIFY(jog.latest().isNeutral());
        QCOMPARE(jog.latest().buttons, 0U);
        QVERIFY(jog.latest().sequence > seq);
        QCOMPARE(KeyboardJogInput::keyName(JogAction::Clutch), QStringLiteral("Space"));
        QCOMPARE(KeyboardJogInput::keyName(JogAction::YPlus), QStringLiteral("W"));
    }

    // ---- scripted input: parsing ----
    void scriptParseErrors_data()
    {
        QTest::addColumn<QString>("text");
        QTest::addColumn<int>("line");
        QTest::addColumn<QString>("fragment");
        QTest::newRow("too few fields") << QStringLiteral("# header\n0 0 0 0 0 0 0 0\n\n100 0 0 0 0 0 0\n") << 4
                                        << QStringLiteral("expected 8 fields");
        QTest::newRow("bad time") << QStringLiteral("abc 0 0 0 0 0 0 0") << 1 << QStringLiteral("t_ms \"abc\"");
        QTest::newRow("negative time") << QStringLiteral("-5 0 0 0 0 0 0 0") << 1 << QStringLiteral("negative");
        QTest::newRow("time goes back") << QStringLiteral("100 0 0 0 0 0 0 0\n50 0 0 0 0 0 0 0") << 2
                                        << QStringLiteral("must not decrease");
        QTest::newRow("axis not a number") << QStringLiteral("0 0 0 zz 0 0 0 0") << 1 << QStringLiteral("z \"zz\"");
        QTest::newRow("axis out of range") << QStringLiteral("0 0 0 0 1.5 0 0 0") << 1 << QStringLiteral("rx = 1.5 is outside");
        QTest::newRow("bad buttons") << QStringLiteral("0 0 0 0 0 0 0 0xG") << 1 << QStringLiteral("hexadecimal");
        QTest::newRow("too many hex digits") << QStringLiteral("0 0 0 0 0 0 0 123456789") << 1 << QStringLiteral("hexadecimal");
        QTest::newRow("empty") << QStringLiteral("# nothing\n\n") << 0 << QStringLiteral("no samples");
    }

    void scriptParseErrors()
    {
        QFETCH(QString, text);
        QFETCH(int, line);
        QFETCH(QString, fragment);
        const auto r = ScriptedInput::parse(text);
        QVERIFY(std::holds_alternative<ScriptError>(r));
        const ScriptError e = std::get<ScriptError>(r);
        QCOMPARE(e.line, line);
        QVERIFY2(e.message.contains(fragment), qPrintable(e.message));
        if (line > 0)
            QVERIFY(e.text().startsWith(QStringLiteral("line %1: ").arg(line)));
    }

    void scriptParsesValidText()
    {
        const auto r = ScriptedInput::parse(QStringLiteral("# t x y z rx ry rz buttons\n"
                                                           "0 0 0 0 0 0 0 0\n"
                                                           "  250\t0.5 -0.25 1 0 0 -1 0x3   # comment\n"
                                                           "250 0 0 0 0 0 0 ff\n"));
        QVERIFY(std::holds_alternative<std::vector<ScriptStep>>(r));
        const auto steps = std::get<std::vector<ScriptStep>>(r);
        QCOMPARE(steps.size(), std::size_t(3));
        QCOMPARE(steps[1].at.count(), 250);
        QVERIFY(near(steps[1].axes, {0.5, -0.25, 1, 0, 0, -1}));
        QCOMPARE(steps[1].buttons, 0x3U);
        QCOMPARE(steps[1].line, 3);
        QCOMPARE(steps[2].buttons, 0xffU);
    }

    void scriptFileErrorsNameTheFile()
    {
        QTemporaryDir dir;
        const QString path = dir.filePath(QStringLiteral("bad.txt"));
        QFile f(path);
        QVERIFY(f.open(QIODevice::WriteOnly));
        f.write("0 0 0 0 0 0 0 0\n10 0 0 0 0 0 0\n");
        f.close();
        ScriptedInput in;
        const auto err = in.loadFile(path);
        QVERIFY(err.has_value());
        QCOMPARE(err->text(), path + QStringLiteral(":2: expected 8 fields (t_ms x y z rx ry rz buttons_hex), got 7"));
        const auto missing = in.loadFile(dir.filePath(QStringLiteral("missing.txt")));
        QVERIFY(missing.has_value());
        QVERIFY(missing->text().contains(QStringLiteral("cannot read")));
        QVERIFY(!in.start()); // nothing loaded
    }

    void exampleScriptsParse()
    {
        const QDir dir(QStringLiteral(SURGEON_SOURCE_DIR "/resources/scripts"));
        const QStringList files = dir.entryList({QStringLiteral("*.txt")}, QDir::Files);
        QVERIFY(!files.isEmpty());
        for (const QString &f : files) {
            ScriptedInput in;
            const auto err = in.loadFile(dir.filePath(f));
            QVERIFY2(!err, qPrintable(err ? err->text() : QString()));
            QVERIFY(in.script().back().axes == Axes{}); // examples end at rest
        }
    }

    // ---- scripted input: playback ----
    void scriptPlaybackTiming()
    {
        ScriptedInput in;
        const auto parsed = ScriptedInput::parse(QStringLiteral("0 0.1 0 0 0 0 0 0\n"
                                                                "200 0.2 0 0 0 0 0 1\n"
                                                                "400 0.3 0 0 0 0 0 1\n"
                                                                "600 0 0 0 0 0 0 0\n"));
        in.setScript(std::get<std::vector<ScriptStep>>(parsed));
        QSignalSpy finished(&in, &ScriptedInput::finished);
        QSignalSpy buttons(&in, &ScriptedInput::buttonChanged);
        std::vector<std::pair<qint64, double>> arrivals;
        QElapsedTimer clock;
        connect(&in, &ScriptedInput::sampleReceived, this,
                [&](const InputSample &s) { arrivals.emplace_back(clock.elapsed(), s.axes[0]); });
        clock.start();
        QVERIFY(in.start());
        QCOMPARE(in.state(), InputLinkState::Connected);
        QTRY_COMPARE_WITH_TIMEOUT(finished.size(), 1, 5000);
        QCOMPARE(in.state(), InputLinkState::Disconnected);
        QCOMPARE(arrivals.size(), std::size_t(4));
        const qint64 due[4] = {0, 200, 400, 600};
        const double value[4] = {0.1, 0.2, 0.3, 0.0};
        for (int i = 0; i < 4; ++i) {
            QCOMPARE(arrivals[i].second, value[i]);
            QVERIFY2(arrivals[i].first >= due[i] - 1, qPrintable(QStringLiteral("step %1 early at %2 ms").arg(i).arg(arrivals[i].first)));
            QVERIFY2(arrivals[i].first <= due[i] + 300, qPrintable(QStringLiteral("step %1 late at %2 ms").arg(i).arg(arrivals[i].first)));
        }
        QCOMPARE(buttons.size(), 2); // pressed at 200, released at 600
        QVERIFY(in.latest().isNeutral());
    }

    void scriptEndsNeutralAndStopNeutralises()
    {
        ScriptedInput in;
        in.setScript(std::get<std::vector<ScriptStep>>(ScriptedInput::parse(QStringLiteral("0 0.5 0 0 0 0 0 1\n"
                                                                                             "100 0.5 0 0 0 0 0 1\n"))));
        QSignalSpy finished(&in, &ScriptedInput::finished);
        QVERIFY(in.start());
        QTRY_COMPARE_WITH_TIMEOUT(finished.size(), 1, 5000);
        QVERIFY2(in.latest().isNeutral() && in.latest().buttons == 0, "a finished script left a value standing");

        in.setScript(std::get<std::vector<ScriptStep>>(ScriptedInput::parse(QStringLiteral("0 0.5 0 0 0 0 0 1\n"
                                                                                             "5000 0 0 0 0 0 0 0\n"))));
        QVERIFY(in.start());
        QTRY_COMPARE(in.latest().axes[0], 0.5);
        in.stop();
        QVERIFY(in.latest().isNeutral());
        QCOMPARE(in.latest().buttons, 0U);
        QTest::qWait(100);
        QCOMPARE(finished.size(), 1); // stop() does not emit finished
    }
};

QTEST_GUILESS_MAIN(TestInputFallbacks)
#include "tst_input_fallbacks.moc"
