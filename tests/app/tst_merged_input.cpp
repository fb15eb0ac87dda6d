// The merged operator input where it decides: which source's axes count (each only with its own
// clutch, HZ-002) and how old the merged sample is (a live source is as fresh as the thread it
// lives on, HZ-028), with an injected clock and heartbeat; then the console's own wiring with the
// GUI thread really blocked.
#include "console_system.h"
#include "merged_input.h"
#include "test_input.h"
#include "thread_heartbeat.h"

#include "sc/drivers/control_loop.h"
#include "sc/drivers/keyboard_jog_input.h"

#include <QTemporaryDir>
#include <QTest>

#include <atomic>
#include <mutex>
#include <thread>

using namespace sc;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

namespace {

constexpr std::uint32_t kClutch = 1u << 0; ///< InputSettings' default clutch_button
constexpr std::uint32_t kGrip = 1u << 1;   ///< default grip_button
constexpr std::uint32_t kOther = 1u << 2;  ///< an E-stop button, say

/// The clock MergedInput reads in these tests.
Clock::time_point g_now = Clock::time_point(100s);
Clock::time_point fakeNow()
{
    return g_now;
}

/// A source the test sets directly (tests/drivers/support/test_input.h): x deflected, \a buttons,
/// made at \a t.
void setX(testing::TestInput &source, double x, std::uint32_t buttons, Clock::time_point t)
{
    source.set({x, 0, 0, 0, 0, 0}, buttons, t);
}

double ms(Clock::duration d)
{
    return std::chrono::duration<double, std::milli>(d).count();
}

} // namespace

class TestMergedInput : public QObject {
    Q_OBJECT
private slots:
    void initTestCase()
    {
        QVERIFY(m_dir.isValid());
        qputenv("SURGEON_DATA_DIR", m_dir.path().toLocal8Bit());
        qputenv("SPNAV_SOCKET", m_dir.filePath(QStringLiteral("no-spacenavd.sock")).toLocal8Bit());
    }

    // HZ-002: the clutch of one source never enables another source's axes or grip; its other
    // buttons (an E-stop) count whoever holds them.
    void clutchEnablesOnlyItsOwnSourcesAxes_data()
    {
        QTest::addColumn<double>("mouseX");
        QTest::addColumn<std::uint32_t>("mouseButtons");
        QTest::addColumn<double>("keysX");
        QTest::addColumn<std::uint32_t>("keysButtons");
        QTest::addColumn<double>("x");
        QTest::addColumn<std::uint32_t>("buttons");
        QTest::newRow("jog pad clutch latched, 3D mouse deflected with no button") << 0.6 << 0u << 0.0 << kClutch << 0.0 << kClutch;
        QTest::newRow("3D mouse clutch held, jog key without the keyboard's clutch") << 0.0 << kClutch << 0.5 << 0u << 0.0 << kClutch;
        QTest::newRow("3D mouse with its own clutch") << 0.6 << kClutch << 0.0 << 0u << 0.6 << kClutch;
        QTest::newRow("jog key with the keyboard's clutch") << 0.0 << 0u << 0.5 << kClutch << 0.5 << kClutch;
        QTest::newRow("both clutched: the axes add up, clamped") << 0.6 << kClutch << 0.5 << kClutch << 1.0 << kClutch;
        QTest::newRow("opposite, both clutched") << 0.6 << kClutch << -0.5 << kClutch << 0.1 << kClutch;
        QTest::newRow("3D-mouse grip without its clutch is dropped") << 0.0 << kGrip << 0.0 << kClutch << 0.0 << kClutch;
        QTest::newRow("grip with its own clutch") << 0.0 << (kClutch | kGrip) << 0.0 << 0u << 0.0 << (kClutch | kGrip);
        QTest::newRow("another button of an unclutched source counts") << 0.6 << kOther << 0.0 << kClutch << 0.0 << (kClutch | kOther);
        QTest::newRow("nobody clutched") << 0.6 << 0u << 0.5 << 0u << 0.0 << 0u;
    }
    void clutchEnablesOnlyItsOwnSourcesAxes()
    {
        QFETCH(double, mouseX);
        QFETCH(std::uint32_t, mouseButtons);
        QFETCH(double, keysX);
        QFETCH(std::uint32_t, keysButtons);
        QFETCH(double, x);
        QFETCH(std::uint32_t, buttons);
        g_now = Clock::time_point(100s);
        app::ThreadHeartbeat heartbeat;
        heartbeat.beat(g_now);
        testing::TestInput mouse, keys;
        app::MergedInput merged;
        merged.setClock(&fakeNow);
        merged.addDevice(&mouse);
        merged.addLive(&keys, &heartbeat);
        setX(mouse, mouseX, mouseButtons, g_now);
        setX(keys, keysX, keysButtons, g_now);
        const drivers::InputSample s = merged.latest();
        QVERIFY2(std::abs(s.axes[0] - x) < 1e-12, qPrintable(QString::number(s.axes[0])));
        QCOMPARE(s.buttons, buttons);

        // The clutch is the configured one: moved to button 3, bit 0 enables nothing.
        merged.setButtonAssignment(3, 1);
        QCOMPARE(merged.latest().axes[0], 0.0);
    }

    // HZ-028: a live source's sample is as old as the last sign of life of its thread (its own
    // last change or the heartbeat, whichever is newer), a device's as its own time; the oldest
    // clutched deflection decides and says whose it is.
    void liveSourcesAreAsFreshAsTheirThread_data()
    {
        QTest::addColumn<int>("beatAgeMs");  ///< −1: the heartbeat never beat
        QTest::addColumn<int>("keysAgeMs");  ///< since the keyboard's last change
        QTest::addColumn<bool>("keysDeflected");
        QTest::addColumn<int>("mouseAgeMs"); ///< −1: the 3D mouse is idle (no clutch, neutral)
        QTest::addColumn<int>("ageMs");
        QTest::addColumn<bool>("live");
        QTest::newRow("jog key held 3 s, GUI alive") << 15 << 3000 << true << -1 << 15 << true;
        QTest::newRow("jog key held 3 s, GUI blocked 500 ms") << 500 << 3000 << true << -1 << 500 << true;
        QTest::newRow("jog key pressed after the last beat") << 18 << 4 << true << -1 << 4 << true;
        QTest::newRow("heartbeat never started: the key's own age") << -1 << 3000 << true << -1 << 3000 << true;
        QTest::newRow("clutch only, GUI blocked: nothing to go stale") << 500 << 3000 << false << -1 << 0 << false;
        QTest::newRow("3D mouse on its own thread, GUI blocked, keys idle") << 500 << 3000 << false << 5 << 5 << false;
        QTest::newRow("both deflected, GUI blocked: the GUI decides") << 500 << 3000 << true << 5 << 500 << true;
        QTest::newRow("both deflected, 3D mouse stalled longer") << 500 << 3000 << true << 800 << 800 << false;
    }
    void liveSourcesAreAsFreshAsTheirThread()
    {
        QFETCH(int, beatAgeMs);
        QFETCH(int, keysAgeMs);
        QFETCH(bool, keysDeflected);
        QFETCH(int, mouseAgeMs);
        QFETCH(int, ageMs);
        QFETCH(bool, live);
        g_now = Clock::time_point(100s);
        app::ThreadHeartbeat heartbeat; // not started: its beats are injected
        if (beatAgeMs >= 0)
            heartbeat.beat(g_now - std::chrono::milliseconds(beatAgeMs));
        testing::TestInput mouse, keys;
        app::MergedInput merged;
        merged.setClock(&fakeNow);
        merged.addDevice(&mouse);
        merged.addLive(&keys, &heartbeat);
        setX(keys, keysDeflected ? 0.5 : 0.0, kClutch, g_now - std::chrono::milliseconds(keysAgeMs));
        if (mouseAgeMs >= 0)
            setX(mouse, 0.4, kClutch, g_now - std::chrono::milliseconds(mouseAgeMs));
        else
            setX(mouse, 0.0, 0, g_now - 10s);
        const drivers::InputSample s = merged.latest();
        QCOMPARE(ms(g_now - s.time), double(ageMs));
        QCOMPARE(s.liveSource, live);

        // The next beat makes the live source fresh again; a device's age is its own.
        heartbeat.beat(g_now);
        const drivers::InputSample after = merged.latest();
        QCOMPARE(ms(g_now - after.time), mouseAgeMs >= 0 ? double(mouseAgeMs) : 0.0);
    }

    void heartbeatBeatsOnItsThread()
    {
        app::ThreadHeartbeat heartbeat;
        QCOMPARE(heartbeat.last(), Clock::time_point{});
        QCOMPARE(app::heartbeatPeriodFor(100), 20ms); // the default stale_input_ms
        QCOMPARE(app::heartbeatPeriodFor(10), 2ms);   // the smallest: still 5 beats per stale time
        QCOMPARE(app::heartbeatPeriodFor(1000), 20ms);
        heartbeat.start(20ms);
        QVERIFY(heartbeat.isRunning());
        QVERIFY(Clock::now() - heartbeat.last() < 5ms); // the first beat at once
        QTest::qWait(200);
        QVERIFY2(Clock::now() - heartbeat.last() < 40ms, qPrintable(QString::number(ms(Clock::now() - heartbeat.last()))));
        std::this_thread::sleep_for(150ms); // the thread blocked: no beat
        QVERIFY(Clock::now() - heartbeat.last() >= 150ms);
        heartbeat.stop();
        QVERIFY(!heartbeat.isRunning());
    }

    // The console's wiring, end to end: keyboard jog held (clutch and +x) and the GUI thread
    // blocked for 400 ms. From another thread the loop's snapshot must show the hold and say why
    // within stale_input_ms and a cycle; alive again, it asks for the clutch; released and pressed
    // again, the hold is gone. The loop decides the stale rule in every state, so the links being
    // up is enough (no homing: motion itself is tst_control_loop::guiThreadStallHolds).
    void consoleKeyboardHoldsWhenTheGuiThreadBlocks()
    {
        drivers::Config config = drivers::ConfigStore::defaults();
        config.camera.source = QStringLiteral("synthetic");
        config.camera.width = 320;
        config.camera.height = 180;
        config.recording.directory = m_dir.filePath(QStringLiteral("rec"));
        app::ConsoleOptions options;
        options.simulate = true;
        app::ConsoleSystem system(config, options);
        QString error;
        QVERIFY2(system.start(&error), qPrintable(error));
        QTRY_COMPARE_WITH_TIMEOUT(system.loop()->latest().state, core::SystemState::Connected, 10000);
        QVERIFY(system.guiHeartbeat()->isRunning());
        QCOMPARE(system.guiHeartbeat()->period(), app::heartbeatPeriodFor(config.teleop.staleInputMs));
        QCOMPARE(system.guiHeartbeat()->thread(), system.keyboard()->thread());

        drivers::KeyboardJogInput *keys = system.keyboard();
        keys->setActionHeld(drivers::JogAction::XPlus, true);
        // Held with the GUI alive: not stale. On a loaded 2-core machine this process's GUI
        // thread can itself be starved past stale_input_ms, and the console then holds, rightly
        // (a run beside a CPU hog did once): the block below is measured from a state that is
        // clutched, fresh and not held, reached by re-clutching after such a hold, not assumed.
        const auto clutchedAndFresh = [&] {
            keys->setActionHeld(drivers::JogAction::Clutch, false);
            QTest::qWait(2 * static_cast<int>(1000 / config.teleop.loopHz) + 20);
            keys->setActionHeld(drivers::JogAction::Clutch, true);
            QTest::qWait(100);
            const drivers::ControlSnapshot s = system.loop()->latest();
            if (!s.holdReason.isEmpty())
                qInfo("held before the block (this machine stalled the GUI thread): %s", qPrintable(s.holdReason));
            return s.holdReason.isEmpty() && s.clutch;
        };
        QVERIFY2(QTest::qWaitFor(clutchedAndFresh, 10000), qPrintable(system.loop()->latest().holdReason));

        const QString notResponding = QStringLiteral("console display not responding: holding");
        std::atomic<bool> watching{true};
        std::atomic<qint64> holdSeenUs{-1};
        const Clock::time_point blockStart = Clock::now();
        std::thread watcher([&] {
            while (watching) {
                const drivers::ControlSnapshot s = system.loop()->latest();
                if (holdSeenUs < 0 && s.holdReason == notResponding && s.nearLimitText == notResponding)
                    holdSeenUs = std::chrono::duration_cast<std::chrono::microseconds>(s.time - blockStart).count();
                std::this_thread::sleep_for(1ms);
            }
        });
        std::this_thread::sleep_for(400ms); // the GUI thread hangs with the jog key held
        watching = false;
        watcher.join();
        const double staleMs = config.teleop.staleInputMs, periodMs = 1000.0 / config.teleop.loopHz;
        qInfo("GUI thread blocked: hold in the loop's snapshot %.1f ms after the block (stale_input_ms %.0f, cycle %.1f ms)",
              holdSeenUs / 1000.0, staleMs, periodMs);
        QVERIFY2(holdSeenUs >= 0, "the loop never held");
        // stale_input_ms after the last beat (which came before the block), then the next cycle:
        // 10 ms allowed for that cycle's scheduling (no SCHED_FIFO in tests) and the watcher's.
        QVERIFY2(holdSeenUs / 1000.0 <= staleMs + periodMs + 10.0, qPrintable(QString::number(holdSeenUs / 1000.0)));

        // Alive again, keys still held: the hold stays and asks for the clutch.
        QTest::qWait(200);
        QCOMPARE(system.loop()->latest().holdReason, QStringLiteral("console display was not responding: release the clutch to resume"));
        keys->setActionHeld(drivers::JogAction::Clutch, false);
        QTRY_VERIFY(system.loop()->latest().holdReason.isEmpty());
        keys->setActionHeld(drivers::JogAction::Clutch, true);
        QTest::qWait(200);
        QVERIFY2(system.loop()->latest().holdReason.isEmpty(), qPrintable(system.loop()->latest().holdReason));
        keys->releaseAll();
        system.shutdown();
    }

private:
    QTemporaryDir m_dir;
};

QTEST_GUILESS_MAIN(TestMergedInput)
#include "tst_merged_input.moc"
