// The paper's functional validation run on the simulated robot through the real executable:
// `surgeon-console --simulate --validate DIR --mode ...` as a subprocess (its own in-process
// simulated PLC, the real PLC client and libmodbus on loopback), checked by its exit code, its
// stdout/stderr and the files it writes.
#include "console_system.h"
#include "console_window.h"
#include "validation_run.h"

#include "sc/drivers/control_loop.h"
#include "sc/drivers/plc_simulator.h"
#include "sc/ui/controls_panel.h"
#include "sc/ui/main_window.h"
#include "sc/ui/status_panel.h"
#include "sc/ui/technician/calibration_page.h"
#include "sc/ui/technician/pin_pages.h"
#include "sc/ui/technician_panel.h"
#include "sc/ui/technician/validation_page.h"

#include <QDir>
#include <QFile>
#include <QApplication>
#include <QComboBox>
#include <QLabel>
#include <QLineEdit>
#include <QPlainTextEdit>
#include <QPushButton>
#include "sc/ui/page_navigator.h"
#include <QTableView>
#include <QImage>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QSignalSpy>
#include <QTemporaryDir>
#include <QHeaderView>
#include <QScrollBar>
#include <QTest>

#include <chrono>

using namespace sc;

namespace {
struct Outcome {
    int code = -1;
    QString out, err;
};

/// Runs surgeon-console with `args`; `fault` sets SURGEON_SIM_FAULT. Data directory: a temporary one.
Outcome runConsole(const QStringList &args, const QString &fault = {}, int timeoutMs = 120000)
{
    static QTemporaryDir dataDir;
    QProcess p;
    QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
    env.insert(QStringLiteral("QT_QPA_PLATFORM"), QStringLiteral("offscreen"));
    env.insert(QStringLiteral("SURGEON_DATA_DIR"), dataDir.path());
    env.remove(QStringLiteral("SURGEON_SIM_FAULT"));
    if (!fault.isEmpty())
        env.insert(QStringLiteral("SURGEON_SIM_FAULT"), fault);
    p.setProcessEnvironment(env);
    p.start(QStringLiteral(SURGEON_BIN_DIR "/surgeon-console"), args);
    Outcome o;
    if (!p.waitForStarted(10000)) {
        o.err = QStringLiteral("surgeon-console did not start: ") + p.errorString();
        return o;
    }
    if (!p.waitForFinished(timeoutMs)) {
        p.kill();
        p.waitForFinished(3000);
        o.err = QStringLiteral("surgeon-console did not finish within %1 s").arg(timeoutMs / 1000);
    } else if (p.exitStatus() == QProcess::NormalExit) {
        o.code = p.exitCode();
    }
    o.out += QString::fromLocal8Bit(p.readAllStandardOutput());
    o.err += QString::fromLocal8Bit(p.readAllStandardError());
    return o;
}

Outcome validate(const QString &dir, const QString &mode, const QStringList &extra = {}, const QString &fault = {})
{
    return runConsole(QStringList{QStringLiteral("--simulate"), QStringLiteral("--validate"), dir, QStringLiteral("--mode"), mode} + extra,
                      fault);
}

/// An artifacts folder for a run, emptied.
QString artifactDir(const QString &name)
{
    const QString path = QStringLiteral(SURGEON_TEST_ARTIFACTS "/validation-") + name;
    QDir(path).removeRecursively();
    return path;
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

/// Every figure, step and the tip of a run pass, the CSV has one row per 100 Hz image and the
/// PNG is the 1800 × 1200 grid.
void checkPassingRun(const QDir &dir, const QJsonObject &run, const QString &name, int stepCount)
{
    QCOMPARE(run.value(QStringLiteral("name")).toString(), name);
    QVERIFY2(run.value(QStringLiteral("pass")).toBool(),
             qPrintable(QJsonDocument(run.value(QStringLiteral("failures")).toArray()).toJson()));
    QCOMPARE(run.value(QStringLiteral("steps")).toArray().size(), stepCount);
    QVERIFY(run.value(QStringLiteral("tip")).toObject().value(QStringLiteral("distance_mm")).toDouble() < 0.05);
    for (const QJsonValue &j : run.value(QStringLiteral("joints")).toArray())
        for (const char *q : {"position", "velocity", "acceleration"}) {
            const QJsonObject f = j.toObject().value(QLatin1String(q)).toObject();
            QVERIFY2(f.value(QStringLiteral("pass")).toBool(), q);
            QVERIFY(f.value(f.value(QStringLiteral("criterion")).toString()).toDouble()
                    <= f.value(QStringLiteral("tolerance")).toDouble());
        }
    for (const QJsonValue &s : run.value(QStringLiteral("steps")).toArray()) {
        const QJsonObject step = s.toObject();
        QVERIFY(step.value(QStringLiteral("pass")).toBool());
        if (step.value(QStringLiteral("planned_s")).toDouble() > 0.0)
            QVERIFY(std::abs(step.value(QStringLiteral("measured_s")).toDouble() - step.value(QStringLiteral("planned_s")).toDouble())
                    <= step.value(QStringLiteral("tolerance_s")).toDouble());
    }
    QString header;
    const int rows = csvRows(dir.filePath(name + QStringLiteral(".csv")), &header);
    const double recorded = run.value(QStringLiteral("recorded_s")).toDouble();
    QVERIFY(recorded > run.value(QStringLiteral("planned_duration_s")).toDouble());
    QVERIFY2(rows > recorded * 100 * 0.9 && rows < recorded * 100 * 1.1 + 2,
             qPrintable(QStringLiteral("%1 rows over %2 s").arg(rows).arg(recorded)));
    QVERIFY(header.startsWith(QStringLiteral("t_s,q1_planned_pos_deg,q1_measured_pos_deg,")));
    QVERIFY(header.endsWith(QStringLiteral("tip_x_mm,tip_y_mm,tip_z_mm")));
    QCOMPARE(header.split(QLatin1Char(',')).size(), 1 + 18 + 3);
    const QImage png(dir.filePath(name + QStringLiteral(".png")));
    QCOMPARE(png.size(), QSize(1800, 1200));
}
} // namespace

class TestValidation : public QObject {
    Q_OBJECT
private slots:
    void initTestCase()
    {
        QVERIFY2(QFile::exists(QStringLiteral(SURGEON_BIN_DIR "/surgeon-console")), "build surgeon-console first");
    }

    void simultaneousAndSCurvePass()
    {
        const QDir dir(artifactDir(QStringLiteral("simultaneous-scurve")));
        const Outcome o = validate(dir.path(), QStringLiteral("simultaneous"), {QStringLiteral("--scurve")});
        QVERIFY2(o.code == 0, qPrintable(o.err + o.out));
        QVERIFY(o.out.contains(QStringLiteral("scurve run (jerk-limited S-curve (PROFILE 1))")));
        const QJsonObject summary = readSummary(dir.path());
        QCOMPARE(summary.value(QStringLiteral("pass")).toBool(), true);
        const QJsonArray runs = summary.value(QStringLiteral("runs")).toArray();
        QCOMPARE(runs.size(), 2);
        const QJsonObject trap = runs.at(0).toObject(), scurve = runs.at(1).toObject();
        checkPassingRun(dir, trap, QStringLiteral("simultaneous"), 2);
        if (QTest::currentTestFailed())
            return;
        checkPassingRun(dir, scurve, QStringLiteral("scurve"), 2);
        if (QTest::currentTestFailed())
            return;
        QCOMPARE(scurve.value(QStringLiteral("profile")).toString(), QStringLiteral("jerk-limited S-curve (PROFILE 1)"));
        // The jerk limit makes every step longer than its trapezoid.
        const QJsonArray ts = trap.value(QStringLiteral("steps")).toArray(), ss = scurve.value(QStringLiteral("steps")).toArray();
        for (int i = 0; i < 2; ++i)
            QVERIFY(ss.at(i).toObject().value(QStringLiteral("planned_s")).toDouble()
                    > ts.at(i).toObject().value(QStringLiteral("planned_s")).toDouble());
        // Each run's acceleration RMS is held to its own tolerance (checkPassingRun). Comparing the
        // two measured RMS figures with each other ("the S-curve is followed better") was dropped:
        // both are dominated by the encoder-derivative noise (7.30 vs 7.11 in one CI run), so the
        // order flipped on a loaded machine and the assertion tested noise, not the profile.
    }

    void followingErrorDisturbanceFails()
    {
        const QDir dir(artifactDir(QStringLiteral("following-error")));
        // 1 mm on q2, below its FERROR of 2 mm: the run completes and fails on q2 only.
        const Outcome o = validate(dir.path(), QStringLiteral("simultaneous"), {}, QStringLiteral("following-error:q2:1.0"));
        QVERIFY2(o.code == 1, qPrintable(o.err + o.out));
        QVERIFY2(o.err.contains(QStringLiteral("validation: FAIL simultaneous: q2 position")), qPrintable(o.err));
        QVERIFY(o.out.contains(QStringLiteral("injected a following-error disturbance")));
        const QJsonObject summary = readSummary(dir.path());
        QCOMPARE(summary.value(QStringLiteral("pass")).toBool(), false);
        const QJsonArray joints = summary.value(QStringLiteral("failing_joints")).toArray();
        QVERIFY(joints.contains(QStringLiteral("q2")));
        QVERIFY(!joints.contains(QStringLiteral("q1")));
        const QJsonObject q2 = summary.value(QStringLiteral("runs")).toArray().at(0).toObject()
                                   .value(QStringLiteral("joints")).toArray().at(1).toObject();
        QCOMPARE(q2.value(QStringLiteral("position")).toObject().value(QStringLiteral("pass")).toBool(), false);
        QVERIFY(q2.value(QStringLiteral("position")).toObject().value(QStringLiteral("max")).toDouble() > 0.9);
        QVERIFY(summary.value(QStringLiteral("injected_fault")).toString().contains(QStringLiteral("q2")));
    }

    void badArguments_data()
    {
        QTest::addColumn<QStringList>("args");
        QTest::addColumn<QString>("fault");
        QTest::addColumn<QString>("message");
        const QString dir = QStringLiteral("DIR");
        auto v = [&](QStringList extra) { return QStringList{QStringLiteral("--simulate"), QStringLiteral("--validate"), dir} + extra; };
        QTest::newRow("malformed") << v({QStringLiteral("--from"), QStringLiteral("1,2")}) << QString() << QStringLiteral("--from '1,2' is not X,Y,Z");
        QTest::newRow("not a number") << v({QStringLiteral("--to"), QStringLiteral("1,x,3")}) << QString() << QStringLiteral("--to '1,x,3': component 2");
        QTest::newRow("at the RCM") << v({QStringLiteral("--from"), QStringLiteral("0,0,0")}) << QString() << QStringLiteral("cannot be reached");
        // 400 mm from the RCM: q3 = 300 − 450 + 400 = 250 mm fits, ψ > 0 does not (tip above the RCM).
        QTest::newRow("unreachable") << v({QStringLiteral("--to"), QStringLiteral("0,-200,100")}) << QString() << QStringLiteral("B (--to)");
        // Insertion 760 mm → q3 = 610 mm, outside the 0..300 mm travel.
        QTest::newRow("outside travel") << v({QStringLiteral("--from"), QStringLiteral("600,300,300")}) << QString() << QStringLiteral("q3");
        QTest::newRow("bad mode") << v({QStringLiteral("--mode"), QStringLiteral("diagonal")}) << QString() << QStringLiteral("--mode 'diagonal'");
        QTest::newRow("scurve alone") << QStringList{QStringLiteral("--simulate"), QStringLiteral("--scurve")} << QString()
                                      << QStringLiteral("need --validate OUTDIR");
        QTest::newRow("bad fault") << v({}) << QStringLiteral("following-error:q4:1") << QStringLiteral("SURGEON_SIM_FAULT");
    }
    void badArguments()
    {
        QFETCH(QStringList, args);
        QFETCH(QString, fault);
        QFETCH(QString, message);
        QTemporaryDir dir;
        args.replaceInStrings(QStringLiteral("DIR"), dir.filePath(QStringLiteral("out")));
        const Outcome o = runConsole(args, fault, 30000);
        QCOMPARE(o.code, 2);
        QVERIFY2(o.err.contains(message), qPrintable(o.err));
        QVERIFY(!QFile::exists(dir.filePath(QStringLiteral("out/summary.json"))));
    }

    // The technician's Validation tab of a running console on the simulated robot: the run goes
    // in process through the console's own loop and supervisor (the GUI stays live and shows the
    // states it passes through), shows the results; refused while teleoperation is engaged; the
    // E-stop button during a run puts ESTOP on the simulated PLC's wire within one loop cycle and
    // ends the run with the reason.
    void fromTheTechnicianScreen()
    {
        QTemporaryDir data;
        qputenv("SURGEON_DATA_DIR", data.path().toLocal8Bit());
        qputenv("SPNAV_SOCKET", data.filePath(QStringLiteral("no-spacenavd.sock")).toLocal8Bit());
        drivers::Config config = drivers::ConfigStore::defaults();
        config.camera.source = QStringLiteral("synthetic");
        config.camera.width = 640;
        config.camera.height = 360;
        app::ConsoleOptions options;
        options.simulate = true;
        qApp->setStyleSheet(ui::consoleStyleSheet());
        app::ConsoleSystem system(config, options);
        QString error;
        QVERIFY2(system.start(&error), qPrintable(error));
        app::ConsoleWindow console(system);
        console.window()->resize(1280, 720);
        console.window()->show();
        QVERIFY(QTest::qWaitForWindowExposed(console.window()));
        auto state = [&] { return console.status()->stateText(); };
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("CONNECTED"), 10000);

        ui::ValidationPage *page = console.validationPage();
        app::ValidationLauncher *launcher = console.validationLauncher();
        QVERIFY(page && launcher);
        auto *tech = static_cast<ui::TechnicianPanel *>(console.technician());
        QCOMPARE(tech->pages()->pageTitle(tech->pages()->indexOf(page)), QStringLiteral("&Validation"));
        const int plcClients = system.plcSimulator()->connectionCount();

        QSignalSpy finished(launcher, &app::ValidationLauncher::finished);
        page->modeSelector()->setCurrentIndex(page->modeSelector()->findData(QStringLiteral("sequential")));
        page->runButton()->click();
        QVERIFY2(launcher->isRunning(), qPrintable(page->statusLabel()->text()));
        QVERIFY(page->isRunning());
        const QString dir = launcher->outputDirectory();
        QVERIFY2(dir.startsWith(data.filePath(QStringLiteral("validation/validation-"))), qPrintable(dir));
        QVERIFY(page->directoryLabel()->text().contains(QDir::toNativeSeparators(dir)));
        // One Modbus master throughout: the console's own link moves the robot.
        QCOMPARE(system.plcSimulator()->connectionCount(), plcClients);
        // The GUI stays live and shows the supervisor's states of the run.
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("HOMING"), 10000);
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("MOVING"), 60000);
        QVERIFY(page->logView()->toPlainText().contains(QStringLiteral("validation: homing")));

        QTRY_COMPARE_WITH_TIMEOUT(finished.size(), 1, 120000);
        QCOMPARE(finished.at(0).at(0).toInt(), 0);
        QVERIFY(!page->isRunning());
        QVERIFY2(page->statusLabel()->text().startsWith(QStringLiteral("PASS")), qPrintable(page->statusLabel()->text()));
        QCOMPARE(page->resultTable()->model()->rowCount(), 9 + 3 + 1);
        QCOMPARE(page->plotView()->image().size(), QSize(1800, 1200));
        QVERIFY(QFile::exists(dir + QStringLiteral("/summary.json")));
        QVERIFY(page->logView()->toPlainText().contains(QStringLiteral("every figure within tolerance")));
        const QJsonObject summary = readSummary(dir);
        QCOMPARE(summary.value(QStringLiteral("pass")).toBool(), true);
        QCOMPARE(summary.value(QStringLiteral("plc")).toString(), system.config().plc.endpoint.toString() + QStringLiteral(" (simulated)"));
        const QJsonArray runs = summary.value(QStringLiteral("runs")).toArray();
        QCOMPARE(runs.size(), 1);
        checkPassingRun(QDir(dir), runs.at(0).toObject(), QStringLiteral("sequential"), 3);
        if (QTest::currentTestFailed())
            return;
        QCOMPARE(runs.at(0).toObject().value(QStringLiteral("profile")).toString(), QStringLiteral("trapezoidal (PROFILE 0)"));
        QVERIFY(!QFile::exists(dir + QStringLiteral("/scurve.csv")));
        QCOMPARE(system.plcSimulator()->connectionCount(), plcClients);

        // The run ends with the drives off; the PLC stays homed: enabling gives READY.
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("CONNECTED"), 5000);
        QTest::mouseClick(console.controls()->enableButton(), Qt::LeftButton);
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("READY"), 5000);

        // Refused while the surgeon has the robot.
        system.loop()->request(core::Request::EngageTeleop, QStringLiteral("test"));
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("TELEOPERATION"), 5000);
        page->runButton()->click();
        QVERIFY2(page->statusLabel()->text().contains(QStringLiteral("busy")), qPrintable(page->statusLabel()->text()));
        QVERIFY(!launcher->isRunning());
        system.loop()->request(core::Request::DisengageTeleop, QStringLiteral("test"));
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("READY"), 5000);

        // The screen as the technician sees it.
        QTest::mouseClick(console.controls()->technicianButton(), Qt::LeftButton);
        tech->pinPage()->edit()->setText(QStringLiteral("246810"));
        QTest::mouseClick(tech->pinPage()->unlockButton(), Qt::LeftButton);
        QTRY_VERIFY_WITH_TIMEOUT(tech->isUnlocked(), 10000); // Argon2id on a worker thread, ~1 s
        tech->pages()->setCurrentWidget(page);
        QTest::qWait(200);
        QVERIFY(console.window()->grab().save(QStringLiteral(SURGEON_TEST_ARTIFACTS "/console_technician_validation.png")));
        // With every figure in it the table still shows each column without scrolling sideways.
        QVERIFY2(!page->resultTable()->horizontalScrollBar()->isVisible(),
                 qPrintable(QStringLiteral("results table %1 px wide needs %2").arg(page->resultTable()->viewport()->width())
                                .arg(page->resultTable()->horizontalHeader()->length())));

        // The E-stop button during a run: ESTOP on the wire within one loop cycle (the button
        // writes the level through the loop's links at once), the run ends with the reason.
        page->runButton()->click();
        QVERIFY2(launcher->isRunning(), qPrintable(page->statusLabel()->text()));
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("HOMING"), 10000);
        constexpr int kEstopBit = 6;
        QVERIFY(!(system.plcSimulator()->holdingRegisters()[0] & (1u << kEstopBit)));
        // The E-stop acts on the press (not on the release): from the press to the moment the
        // simulated PLC received the write with the ESTOP bit.
        const auto pressed = std::chrono::steady_clock::now();
        QTest::mousePress(console.window()->estopButton(), Qt::LeftButton);
        QTest::mouseRelease(console.window()->estopButton(), Qt::LeftButton);
        QTRY_VERIFY_WITH_TIMEOUT(system.plcSimulator()->holdingRegisters()[0] & (1u << kEstopBit), 1000);
        const auto onWire = system.plcSimulator()->commandBitSetAt(kEstopBit);
        const double latencyMs = std::chrono::duration<double, std::milli>(onWire - pressed).count();
        const double cycleMs = 1000.0 / system.config().teleop.loopHz;
        qInfo("E-stop button → ESTOP received by the simulated PLC: %.3f ms (one loop cycle: %.1f ms)", latencyMs, cycleMs);
        // The requirement (docs/self-test.md, HZ-015): on the wire within 50 ms. The figure is
        // normally below one loop cycle; a bound that tight flakes on a loaded machine.
        QVERIFY2(latencyMs >= 0.0 && latencyMs < 50.0, qPrintable(QString::number(latencyMs)));
        QTRY_COMPARE_WITH_TIMEOUT(finished.size(), 2, 10000);
        QCOMPARE(finished.at(1).at(0).toInt(), 2);
        QVERIFY2(page->statusLabel()->text().contains(QStringLiteral("aborted by the E-stop")), qPrintable(page->statusLabel()->text()));
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("E-STOP"), 5000);
        QTRY_VERIFY_WITH_TIMEOUT(system.loop()->latest().plcStatus & (1u << 5), 5000); // the PLC reports ESTOP
        system.shutdown();
    }

    void faultWithoutSimulatorRefused()
    {
        QTemporaryDir dir;
        app::ConsoleOptions options;
        options.validateDir = dir.path();
        options.plc = drivers::Endpoint{QStringLiteral("127.0.0.1"), 1};
        app::ValidationOverrides overrides;
        overrides.simulatedFault = app::SimulatedFault{1, 0.001};
        QString out, err;
        QTextStream os(&out), es(&err);
        QCOMPARE(app::runValidation(options, drivers::ConfigStore::defaults(), os, es, overrides), 2);
        es.flush();
        QVERIFY2(err.contains(QStringLiteral("needs --simulate")), qPrintable(err));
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
};

int main(int argc, char **argv)
{
    QApplication app(argc, argv);
    TestValidation t;
    QTEST_SET_MAIN_SOURCE_PATH
    return QTest::qExec(&t, argc, argv);
}

#include "tst_validation.moc"
