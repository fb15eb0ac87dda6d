// The whole console offscreen on the simulated robot, driven as a user drives it:
// start → links up → enable → home (as technician) → teleoperation with jog input, tip moves
// → E-stop → reset. Each screen is saved under build/test-artifacts/.
#include "console_system.h"
#include "console_window.h"
#include "fake_spnavd.h"

#include "sc/drivers/control_loop.h"
#include "sc/drivers/dds_bridge.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/keyboard_jog_input.h"
#include "sc/drivers/pico_simulator.h"
#include "sc/drivers/plc_icd.h"
#include "sc/drivers/plc_simulator.h"
#include "sc/drivers/spacemouse_input.h"
#include "sc/ui/camera_view.h"
#include "sc/ui/controls_panel.h"
#include "sc/ui/main_window.h"
#include "sc/ui/page_navigator.h"
#include "sc/ui/status_panel.h"
#include "sc/ui/technician/calibration_page.h"
#include "sc/ui/technician/homing_page.h"
#include "sc/ui/technician/pin_pages.h"
#include "sc/ui/technician/self_test_page.h"
#include "sc/ui/technician_panel.h"

#include <QApplication>
#include <QDoubleSpinBox>
#include <QElapsedTimer>
#include <QFile>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QScopeGuard>
#include <QTemporaryDir>
#include <QTest>

#include <algorithm>
#include <cmath>
#include <memory>
#include <thread>

using namespace sc;

class TestConsoleE2E : public QObject {
    Q_OBJECT
private:
    void save(QWidget *w, const char *name)
    {
        QVERIFY(w->grab().save(QStringLiteral(SURGEON_TEST_ARTIFACTS "/%1.png").arg(QLatin1String(name))));
    }

    /// The defaults with a small synthetic camera, recording into \a recordings under the test's directory.
    drivers::Config smallConfig(const QString &recordings) const
    {
        drivers::Config config = drivers::ConfigStore::defaults();
        config.camera.source = QStringLiteral("synthetic");
        config.camera.width = 640;
        config.camera.height = 360;
        config.recording.directory = m_dir.filePath(recordings);
        return config;
    }

    /// A console on the simulated robot: the system and, for the screens, its window (destroyed
    /// first: it holds the system).
    struct SimConsole {
        std::unique_ptr<app::ConsoleSystem> system;
        std::unique_ptr<app::ConsoleWindow> console;
    };
    /// Starts \a sim on \a config, with the window shown at 1280×720 when \a window; "" or why not.
    static QString start(SimConsole &sim, const drivers::Config &config, bool window = true)
    {
        app::ConsoleOptions options;
        options.simulate = true;
        sim.system = std::make_unique<app::ConsoleSystem>(config, options);
        QString error;
        if (!sim.system->start(&error))
            return error.isEmpty() ? QStringLiteral("the console did not start") : error;
        if (!window)
            return {};
        sim.console = std::make_unique<app::ConsoleWindow>(*sim.system);
        sim.console->window()->resize(1280, 720);
        sim.console->window()->show();
        return QTest::qWaitForWindowExposed(sim.console->window()) ? QString() : QStringLiteral("the window was never exposed");
    }
    /// Waits up to \a ms for one of \a states; "" or the state it is in instead.
    static QString reach(app::ConsoleSystem &system, std::initializer_list<core::SystemState> states, int ms)
    {
        auto in = [&] { return std::find(states.begin(), states.end(), system.loop()->latest().state) != states.end(); };
        if (QTest::qWaitFor(in, ms))
            return {};
        return QStringLiteral("still %1 after %2 ms").arg(QLatin1String(core::describe(system.loop()->latest().state))).arg(ms);
    }
    /// CONNECTED, the drives on, every axis homed: READY; "" or where it stopped.
    static QString toReady(app::ConsoleSystem &system)
    {
        using S = core::SystemState;
        if (QString why = reach(system, {S::Connected}, 10000); !why.isEmpty())
            return QStringLiteral("links: ") + why;
        system.loop()->request(core::Request::Enable, QStringLiteral("test"));
        if (QString why = reach(system, {S::Enabled, S::Ready}, 5000); !why.isEmpty())
            return QStringLiteral("enable: ") + why;
        if (system.loop()->latest().state == S::Enabled) {
            system.loop()->requestHome(0, QStringLiteral("test"));
            if (QString why = reach(system, {S::Ready}, 30000); !why.isEmpty())
                return QStringLiteral("homing: ") + why;
        }
        return {};
    }
    /// From READY: a planned move to the validation's point A (the home pose has the tool almost
    /// vertical, as no surgical setup has it), then teleoperation; "" or where it stopped.
    static QString toTeleoperationAtA(app::ConsoleSystem &system)
    {
        using S = core::SystemState;
        drivers::MoveRequest move;
        move.target = system.loop()->kinematics().inverse(system.config().validation.from, core::LimitSet::Soft).q;
        QString why;
        if (!system.loop()->requestMove(move, &why))
            return QStringLiteral("move to A refused: ") + why;
        if (why = reach(system, {S::Moving}, 5000); !why.isEmpty())
            return QStringLiteral("move to A: ") + why;
        if (why = reach(system, {S::Ready}, 60000); !why.isEmpty())
            return QStringLiteral("move to A: ") + why;
        system.loop()->request(core::Request::EngageTeleop, QStringLiteral("surgeon"));
        if (why = reach(system, {S::Teleoperation}, 5000); !why.isEmpty())
            return QStringLiteral("engage: ") + why + QStringLiteral(" (") + system.loop()->latest().lastRefusal + QStringLiteral(")");
        return {};
    }

    /// Opens the technician screen and unlocks it with the default PIN (Argon2id on a worker thread, ~1 s).
    static ui::TechnicianPanel *unlockTechnician(app::ConsoleWindow &console)
    {
        QTest::mouseClick(console.controls()->technicianButton(), Qt::LeftButton);
        auto *tech = static_cast<ui::TechnicianPanel *>(console.technician());
        tech->pinPage()->edit()->setText(QStringLiteral("246810"));
        QTest::mouseClick(tech->pinPage()->unlockButton(), Qt::LeftButton);
        return QTest::qWaitFor([tech] { return tech->isUnlocked(); }, 10000) ? tech : nullptr;
    }

private slots:
    void initTestCase()
    {
        qApp->setStyleSheet(ui::consoleStyleSheet());
        QVERIFY(m_dir.isValid());
        qputenv("SURGEON_DATA_DIR", m_dir.path().toLocal8Bit());
        qputenv("SPNAV_SOCKET", m_dir.filePath(QStringLiteral("no-spacenavd.sock")).toLocal8Bit());
    }

    void picoAuthFailureIsLoggedWithTheEndpointNotTheToken()
    {
        // A Pico that expects another token: the refusal is in the event log with where it came
        // from, once (not once per 5 s retry), and the console's token appears nowhere in it.
        drivers::PicoSimulatorOptions picoOptions;
        picoOptions.token = QStringLiteral("the-picos-own-token");
        drivers::PicoSimulator pico(picoOptions);
        drivers::PlcSimulator plc{drivers::PlcSimOptions{}};
        QString error;
        QVERIFY2(pico.start(&error), qPrintable(error));
        QVERIFY2(plc.start(&error), qPrintable(error));
        drivers::Config config = drivers::ConfigStore::defaults();
        config.camera.source = QStringLiteral("synthetic");
        config.robot.activeTool = core::ToolKind::Instrument;
        config.pico.token = QStringLiteral("consoles-secret-7f3a");
        app::ConsoleOptions options;
        options.plc = drivers::Endpoint{QStringLiteral("127.0.0.1"), plc.port()};
        options.pico = drivers::Endpoint{QStringLiteral("127.0.0.1"), pico.port()};
        config.plc.endpoint = *options.plc;
        config.pico.endpoint = *options.pico;
        app::ConsoleSystem system(config, options);
        QVERIFY2(system.start(&error), qPrintable(error));
        const QString endpoint = options.pico->toString();
        auto refusals = [&] {
            int n = 0;
            for (const auto &e : system.eventLog()->recent())
                n += e.source == QStringLiteral("pico") && e.message.contains(QStringLiteral("refused the console's token"))
                     && e.message.contains(endpoint) && e.kind == drivers::EventKind::Fault;
            return n;
        };
        QTRY_COMPARE_WITH_TIMEOUT(refusals(), 1, 5000);
        QTest::qWait(5600); // the client retries after 5 s: refused again, not logged again
        QCOMPARE(refusals(), 1);
        system.shutdown();
        QFile file(system.eventLog()->path());
        QVERIFY(file.open(QIODevice::ReadOnly));
        const QByteArray written = file.readAll();
        QVERIFY(written.contains("refused the console's token"));
        QVERIFY2(!written.contains("consoles-secret-7f3a"), "the token is in the event log");
        QVERIFY(written.contains("PLC link"));
    }

    void aFaultSurvivesANewConfiguration()
    {
        // HZ-041: applying a configuration in Fault is allowed (it may be what fixes the cause,
        // a wrong Pico endpoint or token) and makes a new control loop; the fault stays latched in
        // it, until a reset whose cause is gone. Here: the instrument's link drops with the drives
        // on, the Pico comes back by itself, a configuration is applied.
        drivers::Config config = smallConfig(QStringLiteral("rec-carry"));
        config.robot.activeTool = core::ToolKind::Instrument;
        SimConsole sim;
        QString error = start(sim, config, false);
        QVERIFY2(error.isEmpty(), qPrintable(error));
        app::ConsoleSystem &system = *sim.system;
        auto state = [&] { return system.loop()->latest().state; };
        QTRY_COMPARE_WITH_TIMEOUT(state(), core::SystemState::Connected, 10000);
        system.loop()->request(core::Request::Enable, QStringLiteral("test"));
        QTRY_VERIFY_WITH_TIMEOUT(state() == core::SystemState::Enabled || state() == core::SystemState::Ready, 5000);
        system.picoSimulator()->dropConnection();
        QTRY_COMPARE_WITH_TIMEOUT(state(), core::SystemState::Fault, 3000);
        QCOMPARE(system.loop()->latest().fault.reason, core::FaultReason::PicoLinkLost);
        QTRY_COMPARE_WITH_TIMEOUT(system.loop()->latest().pico.health, drivers::LinkHealth::Up, 10000);

        drivers::Config next = system.config();
        next.teleop.motionScale = 0.15;
        QVERIFY2(system.applyConfig(next, &error), qPrintable(error));
        QTest::qWait(1500); // the new loop, links up, no cause left: still latched
        QCOMPARE(state(), core::SystemState::Fault);
        QCOMPARE(system.loop()->latest().fault.reason, core::FaultReason::PicoLinkLost);
        bool said = false;
        for (const drivers::Event &e : system.eventLog()->recent())
            said = said || e.message.contains(QStringLiteral("the fault is still latched under the new configuration"));
        QVERIFY2(said, "the carried fault is not in the event log");
        system.loop()->request(core::Request::ResetFault, QStringLiteral("test"));
        QTRY_COMPARE_WITH_TIMEOUT(state(), core::SystemState::Connected, 3000);
        // CONNECTED is drives off: the PLC's went off with the reset (the instrument's with its link).
        QTRY_VERIFY_WITH_TIMEOUT(!(system.plcSimulator()->inputImage()[drivers::icd::ir::Status] & drivers::icd::status::Enabled), 3000);
        system.shutdown();
    }

    void lostEventLogWritesAreShown()
    {
        // The audit trail on a full disk (/dev/full: every write fails with ENOSPC) is not lost
        // silently: the status panel and the status bar say how many events were not written.
        SimConsole sim;
        const QString error = start(sim, smallConfig(QStringLiteral("rec-eventlog")));
        QVERIFY2(error.isEmpty(), qPrintable(error));
        app::ConsoleSystem &system = *sim.system;
        app::ConsoleWindow &console = *sim.console;
        QVERIFY(console.status()->eventLogProblemText().isEmpty());
        QVERIFY(system.eventLog()->open(QStringLiteral("/dev/full")));
        system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("test"), QStringLiteral("one event the disk refuses"));
        QTRY_VERIFY_WITH_TIMEOUT(console.status()->eventLogProblemText().contains(QStringLiteral("Event log:")), 3000);
        QVERIFY(system.eventLog()->writeErrors() >= 1);
        system.shutdown();
    }

    void remoteToggleOnTheStatusPanel()
    {
        // With DDS commands accepted (docs/dds.md) the status panel warns and shows the Remote
        // toggle; a click grants remote control to the loop, a second click takes it back.
        drivers::Config config = smallConfig(QStringLiteral("rec-remote"));
        config.dds.enabled = true;
        config.dds.acceptCommands = true;
        config.dds.domainId = 201 + static_cast<int>(QCoreApplication::applicationPid() % 30);
        SimConsole sim;
        const QString error = start(sim, config);
        QVERIFY2(error.isEmpty(), qPrintable(error));
        app::ConsoleSystem &system = *sim.system;
        app::ConsoleWindow &console = *sim.console;
        QVERIFY(system.dds() && system.dds()->isRunning());
        QVERIFY2(console.status()->securityText().contains(QStringLiteral("DDS remote commands are accepted")),
                 qPrintable(console.status()->securityText()));
        QPushButton *remote = console.status()->remoteToggle();
        QVERIFY(remote->isVisible());
        QVERIFY(!remote->isChecked());
        QVERIFY(!system.loop()->remoteGranted());
        QTest::mouseClick(remote, Qt::LeftButton);
        QVERIFY(system.loop()->remoteGranted());
        QTRY_VERIFY_WITH_TIMEOUT(remote->text().contains(QStringLiteral("REMOTE (DDS) granted")), 2000);
        QVERIFY(remote->isChecked());
        QTest::mouseClick(remote, Qt::LeftButton);
        QVERIFY(!system.loop()->remoteGranted());
        QTRY_VERIFY_WITH_TIMEOUT(remote->text().contains(QStringLiteral("Remote: off")), 2000);
        // An E-stop revokes a grant: the panel follows the loop.
        QTest::mouseClick(remote, Qt::LeftButton);
        QVERIFY(system.loop()->remoteGranted());
        system.loop()->emergencyStop(QStringLiteral("test"));
        QTRY_VERIFY_WITH_TIMEOUT(!system.loop()->remoteGranted(), 2000);
        QTRY_VERIFY_WITH_TIMEOUT(!remote->isChecked(), 2000);
        system.shutdown();
    }

    void selfTestFromTheTechnicianScreen()
    {
        // The technician's Self-test page runs the same checks through the console's own loop:
        // a live checklist, the result on the surgeon screen, and with
        // safety.require_self_test = block, teleoperation refused until a self-test passed.
        drivers::Config config = smallConfig(QStringLiteral("rec-selftest"));
        config.safety.requireSelfTest = drivers::SafetySettings::SelfTestRule::Block;
        SimConsole sim;
        QString error = start(sim, config);
        QVERIFY2(error.isEmpty(), qPrintable(error));
        app::ConsoleSystem &system = *sim.system;
        app::ConsoleWindow &console = *sim.console;
        auto state = [&] { return system.loop()->latest().state; };
        QVERIFY(console.status()->selfTestText().contains(QStringLiteral("required before teleoperation")));

        // Blocked: homed and READY, EngageTeleop is refused with the reason.
        error = toReady(system);
        QVERIFY2(error.isEmpty(), qPrintable(error));
        system.loop()->request(core::Request::EngageTeleop, QStringLiteral("surgeon"));
        QTRY_VERIFY_WITH_TIMEOUT(system.loop()->latest().lastRefusal.contains(QStringLiteral("passed self-test is required")), 2000);
        QCOMPARE(state(), core::SystemState::Ready);
        system.loop()->request(core::Request::Disable, QStringLiteral("test"));
        QTRY_COMPARE_WITH_TIMEOUT(state(), core::SystemState::Connected, 5000);

        // The page: Run (no motion), every line turns green or grey, the result below.
        ui::TechnicianPanel *tech = unlockTechnician(console);
        QVERIFY(tech);
        ui::SelfTestPage *page = console.selfTestPage();
        tech->pages()->setCurrentWidget(page);
        QCOMPARE(page->verdictOf(QStringLiteral("plc.watchdog")), QStringLiteral("pending"));
        QTest::mouseClick(page->runButton(), Qt::LeftButton);
        QVERIFY(!page->runButton()->isEnabled());
        QTRY_COMPARE_WITH_TIMEOUT(page->verdictOf(QStringLiteral("estop.latency")), QStringLiteral("passed"), 30000);
        QTRY_VERIFY_WITH_TIMEOUT(page->runButton()->isEnabled(), 30000);
        QVERIFY2(page->resultLabel()->text().startsWith(QStringLiteral("Self-test passed")), qPrintable(page->resultLabel()->text()));
        for (const char *id : {"plc.connect", "plc.rtt", "camera.rate", "camera.changes", "recording.space", "estop.latency", "plc.watchdog", "limits.soft"})
            QVERIFY2(page->verdictOf(QLatin1String(id)) == QLatin1String("passed"), id);
        QCOMPARE(page->verdictOf(QStringLiteral("motion.home")), QStringLiteral("skipped"));
        QVERIFY(console.window()->grab().save(QStringLiteral(SURGEON_TEST_ARTIFACTS "/console_technician_self_test.png")));
        QVERIFY2(console.status()->selfTestText().startsWith(QStringLiteral("Self-test: passed")), qPrintable(console.status()->selfTestText()));
        QVERIFY(system.lastSelfTest().passed);
        QVERIFY(QFile::exists(system.lastSelfTest().report));

        // Passed: the same EngageTeleop is accepted now.
        system.loop()->request(core::Request::Enable, QStringLiteral("test"));
        QTRY_COMPARE_WITH_TIMEOUT(state(), core::SystemState::Ready, 5000);
        system.loop()->request(core::Request::EngageTeleop, QStringLiteral("surgeon"));
        QTRY_COMPARE_WITH_TIMEOUT(state(), core::SystemState::Teleoperation, 5000);
        system.loop()->request(core::Request::DisengageTeleop, QStringLiteral("test"));
        system.shutdown();
    }

    void selfTestAsksForTheClutch()
    {
        // With a 3D mouse connected (a fake spacenavd speaking the libspnav protocol) the page's
        // clutch check prompts the operator and passes only once the button is pressed.
        FakeSpnavd spnavd(m_dir.filePath(QStringLiteral("spnavd-clutch.sock")).toStdString());
        spnavd.setDeviceName("SpaceNavigator (fake)");
        QVERIFY(spnavd.start());
        const QByteArray previousSocket = qgetenv("SPNAV_SOCKET");
        qputenv("SPNAV_SOCKET", QByteArray::fromStdString(spnavd.path()));
        auto restoreSocket = qScopeGuard([&] { qputenv("SPNAV_SOCKET", previousSocket); });
        const drivers::Config config = smallConfig(QStringLiteral("rec-clutch"));
        SimConsole sim;
        const QString error = start(sim, config);
        QVERIFY2(error.isEmpty(), qPrintable(error));
        app::ConsoleSystem &system = *sim.system;
        app::ConsoleWindow &console = *sim.console;
        QTRY_COMPARE_WITH_TIMEOUT(system.spaceMouse()->state(), drivers::InputLinkState::Connected, 10000);
        QTRY_COMPARE_WITH_TIMEOUT(system.loop()->latest().state, core::SystemState::Connected, 10000);

        ui::TechnicianPanel *tech = unlockTechnician(console);
        QVERIFY(tech);
        ui::SelfTestPage *page = console.selfTestPage();
        tech->pages()->setCurrentWidget(page);
        QTest::mouseClick(page->runButton(), Qt::LeftButton);
        // The puck at rest passes; then the prompt, and the check waits for the button.
        QTRY_COMPARE_WITH_TIMEOUT(page->verdictOf(QStringLiteral("input.rest")), QStringLiteral("passed"), 30000);
        QTRY_COMPARE_WITH_TIMEOUT(page->verdictOf(QStringLiteral("input.clutch")), QStringLiteral("running"), 5000);
        QVERIFY2(page->figureOf(QStringLiteral("input.clutch")).contains(QStringLiteral("press and release the clutch button now")),
                 qPrintable(page->figureOf(QStringLiteral("input.clutch"))));
        QTest::qWait(1000);
        QCOMPARE(page->verdictOf(QStringLiteral("input.clutch")), QStringLiteral("running")); // not before the press
        QVERIFY(console.window()->grab().save(QStringLiteral(SURGEON_TEST_ARTIFACTS "/console_technician_self_test_clutch.png")));
        QVERIFY(spnavd.sendButton(config.input.clutchButton, true) > 0);
        QTest::qWait(100);
        QVERIFY(spnavd.sendButton(config.input.clutchButton, false) > 0);
        QTRY_COMPARE_WITH_TIMEOUT(page->verdictOf(QStringLiteral("input.clutch")), QStringLiteral("passed"), 5000);
        QVERIFY(page->figureOf(QStringLiteral("input.clutch")).contains(QStringLiteral("button %1 seen").arg(config.input.clutchButton)));
        QTRY_VERIFY_WITH_TIMEOUT(page->runButton()->isEnabled(), 60000);
        QVERIFY2(page->resultLabel()->text().startsWith(QStringLiteral("Self-test passed")), qPrintable(page->resultLabel()->text()));
        system.shutdown();
    }

    void everyParameterWriteIsRefusedWhileAMotionRuns()
    {
        // HZ-038, one route: the technician's Apply to PLC and the self-test's write of narrowed
        // soft limits (limits.plc) both go through ConsoleSystem::writePlcParameters, and both
        // are refused while a planned move runs: nothing reaches the PLC.
        using S = core::SystemState;
        SimConsole sim;
        const drivers::Config config = smallConfig(QStringLiteral("rec-param-route"));
        QString why = start(sim, config, false);
        QVERIFY2(why.isEmpty(), qPrintable(why));
        app::ConsoleSystem &system = *sim.system;
        auto stop = qScopeGuard([&] { system.shutdown(); });
        why = toReady(system);
        QVERIFY2(why.isEmpty(), qPrintable(why));
        const auto vmaxOnPlc = [&] { return drivers::icd::getI32(&system.plcSimulator()->holdingRegisters()[16]); };
        const std::int32_t vmaxBefore = vmaxOnPlc();
        drivers::Config faster = config;
        faster.robot.joints[0].maxVelocity *= 0.5;
        const drivers::PlcParameters narrowed = drivers::PlcParameters::fromRobot(faster.robot, faster.plc.watchdogMs);

        drivers::MoveRequest move;
        move.target = system.loop()->kinematics().inverse(config.validation.from, core::LimitSet::Soft).q;
        QVERIFY2(system.loop()->requestMove(move, &why), qPrintable(why));
        why = reach(system, {S::Moving}, 5000);
        QVERIFY2(why.isEmpty(), qPrintable(why));
        QString refusal;
        const drivers::PlcTicket selfTests = system.writePlcParameters(narrowed, QStringLiteral("self-test"), &refusal);
        QVERIFY(!selfTests.ok());
        QVERIFY2(refusal.contains(QStringLiteral("Moving")), qPrintable(refusal));
        QCOMPARE(system.applyPlcParameters(faster, &why), 0u);
        QVERIFY2(why.contains(QStringLiteral("Moving")), qPrintable(why));
        QTest::qWait(100);
        QCOMPARE(vmaxOnPlc(), vmaxBefore);
        int logged = 0;
        for (const drivers::Event &e : system.eventLog()->recent())
            logged += e.message.startsWith(QStringLiteral("PLC parameter write (self-test) refused: the robot is in Moving"))
                      + e.message.startsWith(QStringLiteral("Apply to PLC refused: the robot is in Moving"));
        QCOMPARE(logged, 2);

        // Once the move has ended, the same write goes through and is read back.
        why = reach(system, {S::Ready}, 60000);
        QVERIFY2(why.isEmpty(), qPrintable(why));
        const drivers::PlcTicket later = system.writePlcParameters(narrowed, QStringLiteral("self-test"), &refusal);
        QVERIFY2(later.ok(), qPrintable(later.error.describe()));
        QVERIFY(system.plc()->waitFor(later, std::chrono::seconds(3)).ok());
        QCOMPARE(vmaxOnPlc(), static_cast<std::int32_t>(std::lround(faster.robot.joints[0].maxVelocity * 1e6)));
    }

    void videoStallHoldsTeleoperation()
    {
        // HZ-020: the synthetic camera freezes during teleoperation with the jog held. Within one
        // hold time (teleop.video_hold_ms, 500 ms) the commanded target stops following the
        // input, the status panel and the event log name the video; with frames again the robot
        // follows by itself. Then the camera is lost (NO SIGNAL): the same, as "no video". No
        // screenshot while the jog key is held: a slow grab on a loaded machine can stall the
        // GUI thread, and with it the keyboard's input, into the display-not-responding latch.
        SimConsole sim;
        QString error = start(sim, smallConfig(QStringLiteral("rec-video")));
        QVERIFY2(error.isEmpty(), qPrintable(error));
        app::ConsoleSystem &system = *sim.system;
        app::ConsoleWindow &console = *sim.console;
        auto state = [&] { return system.loop()->latest().state; };
        error = toReady(system);
        QVERIFY2(error.isEmpty(), qPrintable(error));
        error = toTeleoperationAtA(system);
        QVERIFY2(error.isEmpty(), qPrintable(error));

        auto target = [&] { return system.loop()->latest().targetQ; };
        auto holdReason = [&] { return system.loop()->latest().holdReason; };
        // The keyboard is a live source: should the loaded test machine stall the GUI thread past
        // the stale-input time with the clutch held, the display latch (HZ-028) holds until the
        // clutch is pressed again, as a surgeon would. That latch is not what is tested here.
        auto reclutchIfLatched = [&] {
            if (!holdReason().contains(QStringLiteral("release the clutch")))
                return;
            system.keyboard()->setActionHeld(drivers::JogAction::Clutch, false);
            QTest::qWait(50);
            system.keyboard()->setActionHeld(drivers::JogAction::Clutch, true);
            QTest::qWait(50);
        };
        auto holdIs = [&](const QString &reason) {
            reclutchIfLatched();
            return holdReason() == reason;
        };
        auto follows = [&] {
            reclutchIfLatched();
            const Eigen::Vector3d from = target();
            QTest::qWait(200);
            return (target() - from).norm() > 1e-6;
        };
        auto logged = [&](const QString &needle) {
            for (const drivers::Event &e : system.eventLog()->recent())
                if (e.message.contains(needle))
                    return true;
            return false;
        };
        auto panelSays = [&](const QString &needle) {
            for (const QLabel *l : console.status()->findChildren<QLabel *>())
                if (l->text().contains(needle))
                    return true;
            return false;
        };
        system.keyboard()->setActionHeld(drivers::JogAction::Clutch, true);
        system.keyboard()->setActionHeld(drivers::JogAction::XPlus, true);
        QVERIFY(follows());

        // Frozen: the pipeline delivers nothing, the camera still "runs" (the screen shows STALE).
        QElapsedTimer sinceStall;
        sinceStall.start();
        QVERIFY(system.camera()->simulateStall(std::chrono::milliseconds(2000)));
        QTRY_VERIFY_WITH_TIMEOUT(holdIs(QStringLiteral("video stale: holding")), 2000);
        // The hold's timing is decided and tested in tst_control_cycle with a fixed dt; here only
        // that it came well within the stall (2 s), on a machine that may be loaded.
        QVERIFY2(sinceStall.elapsed() < 2000, qPrintable(QString::number(sinceStall.elapsed())));
        QVERIFY(!follows());
        QCOMPARE(state(), core::SystemState::Teleoperation); // a hold, not a fault
        QTRY_VERIFY_WITH_TIMEOUT(panelSays(QStringLiteral("video stale: holding")), 2000);
        QTRY_VERIFY_WITH_TIMEOUT(logged(QStringLiteral("video stale (no new camera frame")), 2000);

        // Frames again, the jog still held: the robot follows without a new engage.
        QTRY_VERIFY_WITH_TIMEOUT(holdIs(QString()), 5000);
        QVERIFY(follows());
        QTRY_VERIFY_WITH_TIMEOUT(logged(QStringLiteral("video live again: teleoperation resumes")), 2000);

        // Lost (a pulled cable): no picture at all. Back the other way, to stay clear of the limits.
        system.keyboard()->setActionHeld(drivers::JogAction::XPlus, false);
        system.keyboard()->setActionHeld(drivers::JogAction::XMinus, true);
        QVERIFY(system.camera()->simulateLoss(std::chrono::milliseconds(1000)));
        QTRY_VERIFY_WITH_TIMEOUT(holdIs(QStringLiteral("no video: holding")), 2000);
        QVERIFY(!follows());
        QTRY_VERIFY_WITH_TIMEOUT(logged(QStringLiteral("no video (camera lost")), 2000);
        QTRY_VERIFY_WITH_TIMEOUT(holdIs(QString()), 10000);
        QVERIFY(follows());
        QCOMPARE(state(), core::SystemState::Teleoperation);
        system.keyboard()->releaseAll();

        // The console's display itself hangs (HZ-028): the camera is live, but the GUI thread
        // that draws it does not run for 1.5 s. The console supervises its display: the loop
        // holds and logs it, and says when the display is back.
        std::this_thread::sleep_for(std::chrono::milliseconds(1500));
        QTRY_VERIFY_WITH_TIMEOUT(logged(QStringLiteral("console display frozen (the screen not redrawn")), 2000);
        QTRY_VERIFY_WITH_TIMEOUT(logged(QStringLiteral("console display responding again: teleoperation resumes")), 2000);
        QCOMPARE(state(), core::SystemState::Teleoperation);
        system.loop()->request(core::Request::DisengageTeleop, QStringLiteral("test"));
        QTRY_COMPARE_WITH_TIMEOUT(state(), core::SystemState::Ready, 5000);
        system.shutdown();
    }

    void surgeonSession()
    {
        const drivers::Config config = smallConfig(QStringLiteral("rec"));
        SimConsole sim;
        QString error = start(sim, config);
        QVERIFY2(error.isEmpty(), qPrintable(error));
        app::ConsoleSystem &system = *sim.system;
        app::ConsoleWindow &console = *sim.console;
        auto state = [&] { return console.status()->stateText(); };

        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("CONNECTED"), 10000);
        QVERIFY(console.status()->linkText(0).contains(QStringLiteral("up")));
        // The shipped PIN and Pico token are still in use: the status panel says so.
        QVERIFY2(console.status()->securityText().contains(QStringLiteral("default technician PIN")), qPrintable(console.status()->securityText()));
        QVERIFY2(console.status()->securityText().contains(QStringLiteral("default Pico token")), qPrintable(console.status()->securityText()));
        save(console.window(), "console_connected");

        QTest::mouseClick(console.controls()->enableButton(), Qt::LeftButton);
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("ENABLED"), 5000);
        QVERIFY(!console.controls()->teleopButton()->isEnabled()); // not homed yet

        // Homing is a technician's job: behind the PIN.
        QTest::mouseClick(console.controls()->technicianButton(), Qt::LeftButton);
        auto *tech = static_cast<ui::TechnicianPanel *>(console.technician());
        QVERIFY(tech->isVisible());
        QVERIFY(!tech->isUnlocked());
        tech->pinPage()->edit()->setText(QStringLiteral("246810"));
        QTest::mouseClick(tech->pinPage()->unlockButton(), Qt::LeftButton);
        QTRY_VERIFY_WITH_TIMEOUT(tech->isUnlocked(), 10000); // Argon2id on a worker thread, ~1 s
        QTRY_VERIFY(tech->homingPage()->homeAllButton()->isEnabled());
        QTest::mouseClick(tech->homingPage()->homeAllButton(), Qt::LeftButton);
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("HOMING"), 5000);
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("READY"), 30000);
        save(console.window(), "console_technician_homed");

        // Calibration: an invalid value is refused naming its key and nothing reaches the PLC; a
        // valid one is written to the PLC and read back.
        tech->pages()->setCurrentWidget(tech->calibrationPage());
        QDoubleSpinBox *softMax = tech->calibrationPage()->field(QStringLiteral("robot.joints.q3.soft_max_mm"));
        QDoubleSpinBox *vmax = tech->calibrationPage()->field(QStringLiteral("robot.joints.q1.max_velocity_deg_s"));
        QVERIFY(softMax && vmax);
        const auto vmaxOnPlc = [&] { return drivers::icd::getI32(&system.plcSimulator()->holdingRegisters()[16]); };
        const std::int32_t vmaxBefore = vmaxOnPlc();
        softMax->setValue(1.0); // below soft_min (2 mm)
        QTest::mouseClick(tech->calibrationPage()->applyButton(), Qt::LeftButton);
        QVERIFY2(tech->calibrationPage()->message()->text().contains(QStringLiteral("robot.joints.q3.soft_max_mm")),
                 qPrintable(tech->calibrationPage()->message()->text()));
        QTest::qWait(200);
        QCOMPARE(vmaxOnPlc(), vmaxBefore);
        softMax->setValue(298.0);
        vmax->setValue(18.0);
        QTest::mouseClick(tech->calibrationPage()->applyButton(), Qt::LeftButton);
        QTRY_VERIFY_WITH_TIMEOUT(tech->calibrationPage()->message()->text().contains(QStringLiteral("read back")), 5000);
        QCOMPARE(vmaxOnPlc(), static_cast<std::int32_t>(std::lround(18.0 * M_PI / 180.0 * 1e6)));
        save(console.window(), "console_technician_calibration_applied");
        QTest::mouseClick(console.controls()->technicianButton(), Qt::LeftButton); // leave → logged out
        QVERIFY(!tech->isUnlocked());

        // The home position has the tool almost vertical (ψ ≈ −90°): go to the reference point A
        // with a planned move first, as a surgical setup would.
        const core::IkResult a = system.loop()->kinematics().inverse(config.validation.from, core::LimitSet::Soft);
        QCOMPARE(a.status, core::KinematicsStatus::Ok);
        drivers::MoveRequest move;
        move.target = a.q;
        QString moveError;
        QVERIFY2(system.loop()->requestMove(move, &moveError), qPrintable(moveError));
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("MOVING"), 5000);
        // HZ-038: no "Apply to PLC" under a moving robot: refused, logged, nothing written.
        {
            drivers::Config faster = tech->config();
            faster.robot.joints[0].maxVelocity *= 2.0;
            QString why;
            QCOMPARE(system.applyPlcParameters(faster, &why), 0u);
            QVERIFY2(why.contains(QStringLiteral("Moving")), qPrintable(why));
            QTest::qWait(100);
            QCOMPARE(vmaxOnPlc(), static_cast<std::int32_t>(std::lround(18.0 * M_PI / 180.0 * 1e6)));
            bool logged = false;
            for (const drivers::Event &e : system.eventLog()->recent())
                logged |= e.message.startsWith(QStringLiteral("Apply to PLC refused"));
            QVERIFY(logged);
        }
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("READY"), 60000);
        QVERIFY((system.loop()->latest().tip - config.validation.from).norm() < 0.0005);

        QTest::mouseClick(console.controls()->teleopButton(), Qt::LeftButton);
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("TELEOPERATION"), 5000);
        const drivers::ControlSnapshot before = system.loop()->latest();
        QVERIFY(before.tipValid);
        // Deflect +x in the camera frame with the clutch held, for one second.
        system.keyboard()->setActionHeld(drivers::JogAction::Clutch, true);
        system.keyboard()->setActionHeld(drivers::JogAction::XPlus, true);
        QTest::qWait(1000);
        system.keyboard()->releaseAll();
        QTest::qWait(300);
        const drivers::ControlSnapshot after = system.loop()->latest();
        const Eigen::Vector3d moved = after.tip - before.tip;
        const Eigen::Vector3d cameraX = core::TeleopMapper(system.loop()->kinematics(), core::TeleopParams{})
                                            .cameraFrame(before.measuredQ).col(0);
        QVERIFY2(moved.norm() > 0.005, qPrintable(QString::number(moved.norm())));     // ≥ 5 mm in 1 s at scale 0.2
        QVERIFY2(moved.norm() < 0.060, qPrintable(QString::number(moved.norm())));     // never above the 50 mm/s limit
        QVERIFY2(moved.normalized().dot(cameraX) > 0.95, "the tip did not move along the camera x axis");
        save(console.window(), "console_teleop");
        // Readable and unclipped from 1280×720 up to 4K (at 4K with the usual 2× desktop scale the
        // logical size is 1920×1080; unscaled 3840×2160 must still lay out cleanly).
        for (const QSize size : {QSize(1920, 1080), QSize(3840, 2160)}) {
            console.window()->resize(size);
            QTest::qWait(100);
            QCOMPARE(console.window()->size(), size);
            QVERIFY(console.camera()->width() > size.width() / 2);
            QVERIFY(console.window()->estopButton()->isVisible());
            console.window()->grab().save(QStringLiteral(SURGEON_TEST_ARTIFACTS "/console_teleop_%1x%2.png").arg(size.width()).arg(size.height()));
        }
        console.window()->resize(1280, 720);

        QTest::mouseClick(console.window()->estopButton(), Qt::LeftButton);
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("E-STOP"), 2000);
        QTRY_VERIFY(system.loop()->latest().plcStatus & (1u << 5)); // the PLC reports ESTOP
        save(console.window(), "console_estop");
        QTRY_VERIFY(console.controls()->resetButton()->isEnabled());
        QTest::mouseClick(console.controls()->resetButton(), Qt::LeftButton);
        QTRY_COMPARE_WITH_TIMEOUT(state(), QStringLiteral("CONNECTED"), 5000);

        // The event log recorded the session, one JSON line per event.
        QFile log(system.eventLog()->path());
        QVERIFY(log.open(QIODevice::ReadOnly));
        const QByteArray text = log.readAll();
        for (const char *needle : {"Connected → Enabled", "Homing → Ready", "Ready → Teleoperation", "E-Stop", "E-stop requested"})
            QVERIFY2(text.contains(needle), needle);
        system.shutdown();
    }

private:
    QTemporaryDir m_dir;
};

QTEST_MAIN(TestConsoleE2E)
#include "tst_console_e2e.moc"
