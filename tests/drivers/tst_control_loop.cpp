// The control loop against the simulated PLC and Pico on loopback: teleoperation direction and
// speed, limits under random input, and every injected fault ending in Fault with no further
// motion command.
#include "sc/core/kinematics.h"
#include "sc/drivers/control_loop.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/pico_client.h"
#include "sc/drivers/pico_simulator.h"
#include "sc/drivers/plc_client.h"
#include "sc/drivers/plc_icd.h"
#include "sc/drivers/plc_simulator.h"
#include "sc/drivers/keyboard_jog_input.h"

#include "loop_rig.h"
#include "merged_input.h"
#include "thread_heartbeat.h"

#include <QElapsedTimer>
#include <QTest>

#include <atomic>
#include <thread>

#include <memory>
#include <mutex>
#include <random>

using namespace sc;
using namespace std::chrono_literals;

namespace {

using testing::kClutch;

std::array<std::int32_t, 3> wireTargets(const drivers::PlcSimulator &sim)
{
    const auto h = sim.holdingRegisters();
    return {drivers::icd::getI32(&h[10]), drivers::icd::getI32(&h[12]), drivers::icd::getI32(&h[14])};
}

bool wireStreaming(const drivers::PlcSimulator &sim)
{
    return (sim.holdingRegisters()[0] & (1u << 5)) != 0;
}

} // namespace

class TestControlLoop : public QObject {
    Q_OBJECT

    using Rig = testing::LoopRig;

    /// Simulators, clients and loop (tests/drivers/support/loop_rig.h).
    std::unique_ptr<Rig> makeRig(bool instrument, int loopHz = 100)
    {
        testing::LoopRigOptions o;
        o.instrument = instrument;
        o.loopHz = loopHz;
        QString error;
        auto rig = Rig::start(o, &error);
        if (!rig)
            qWarning("%s", qPrintable(error));
        return rig;
    }

    /// \a atA: go to the reference point A first (the home pose has the tool nearly vertical).
    bool toTeleop(Rig &r, bool atA = true)
    {
        using S = core::SystemState;
        if (!r.enableAndHome())
            return false;
        if (atA) {
            const core::IkResult a = r.loop->kinematics().inverse(r.config.validation.from, core::LimitSet::Soft);
            drivers::MoveRequest m;
            m.target = a.q;
            if (!r.loop->requestMove(m))
                return false;
            if (!r.waitState(S::Moving, 5000) || !r.waitState(S::Ready, 60000))
                return false;
        }
        r.loop->request(core::Request::EngageTeleop);
        return r.waitState(S::Teleoperation, 5000);
    }

private slots:
    void teleopMovesAtTheExpectedSpeedAndDirection()
    {
        auto r = makeRig(false);
        QVERIFY(r);
        QVERIFY(toTeleop(*r));
        const Eigen::Vector3d q0 = r->loop->latest().measuredQ;
        const core::TeleopMapper mapper(r->loop->kinematics(), core::TeleopParams{});
        const Eigen::Vector3d up = mapper.cameraFrame(q0).col(1);
        // y deflection 0.55 → 0.5 after the 0.05 dead band; scale 0.2 → 0.5 · 0.25 m/s · 0.2 = 25 mm/s.
        QElapsedTimer feed;
        feed.start();
        Eigen::Vector3d tipA = Eigen::Vector3d::Zero(), tipB = Eigen::Vector3d::Zero();
        while (feed.elapsed() < 1500) {
            r->input.set({0, 0.55, 0, 0, 0, 0}, kClutch); // a 3D mouse keeps sending while deflected
            if (feed.elapsed() >= 500 && tipA.isZero())
                tipA = r->loop->latest().tip;
            QTest::qWait(10);
        }
        tipB = r->loop->latest().tip;
        const double seconds = (feed.elapsed() - 500) / 1000.0;
        r->input.set({}, 0);
        const Eigen::Vector3d moved = tipB - tipA;
        const double speed = moved.norm() / seconds;
        qInfo("measured tip speed %.2f mm/s (expected 25)", speed * 1e3);
        QVERIFY2(std::abs(speed - 0.025) < 0.004, qPrintable(QString::number(speed * 1e3)));
        QVERIFY2(moved.normalized().dot(up) > 0.98, "tip did not move up in the image");
    }

    void randomInputNeverLeavesTheLimits()
    {
        auto r = makeRig(false, 500);
        QVERIFY(r);
        QVERIFY(toTeleop(*r));
        r->loop->setMotionScale(1.0);
        std::mt19937 rng(20261214);
        std::uniform_real_distribution<double> u(-1.0, 1.0);
        const auto &joints = r->config.robot.joints;
        QElapsedTimer t;
        t.start();
        int checks = 0;
        std::array<double, 6> axes{};
        while (t.elapsed() < 6000) { // 3000 loop cycles at 500 Hz
            if (checks % 5 == 0)
                for (double &a : axes)
                    a = u(rng) > 0.3 ? (u(rng) > 0 ? 1.0 : -1.0) : u(rng);
            r->input.set(axes, u(rng) > -0.8 ? kClutch : 0);
            QTest::qWait(10);
            const auto target = wireTargets(*r->plcSim);
            for (int j = 0; j < 3; ++j) {
                const double si = target[j] * 1e-6;
                QVERIFY2(si >= joints[j].softMin - 1e-6 && si <= joints[j].softMax + 1e-6,
                         qPrintable(QStringLiteral("q%1 target %2 outside the soft limits").arg(j + 1).arg(si)));
            }
            const drivers::ControlSnapshot s = r->loop->latest();
            QVERIFY(s.state == core::SystemState::Teleoperation);
            QVERIFY(r->loop->kinematics().insertion(s.targetQ) >= r->config.robot.tool().minInsertion - 1e-9);
            ++checks;
        }
        QVERIFY(r->loop->latest().cycles > 2500);
        QVERIFY(checks > 300);
    }

    void staleInputHolds()
    {
        auto r = makeRig(false);
        QVERIFY(r);
        QVERIFY(toTeleop(*r, false));
        // A deflection that stopped being refreshed 200 ms ago (device stalled): hold.
        r->input.set({0.9, 0, 0, 0, 0, 0}, kClutch, std::chrono::steady_clock::now() - 200ms);
        QTest::qWait(100);
        const auto before = wireTargets(*r->plcSim);
        QTest::qWait(300);
        QCOMPARE(wireTargets(*r->plcSim), before);
        QVERIFY(r->loop->latest().inputStale);
        QCOMPARE(r->state(), core::SystemState::Teleoperation);
    }

    // HZ-028 end to end: the console's merged input (a 3D mouse with its own thread and the
    // keyboard jog on this thread, under this thread's heartbeat) streaming in teleoperation, and
    // this thread blocked for 500 ms. Keyboard jog: the commanded target stops changing within
    // stale_input_ms and a cycle of the block (measured in the loop's own snapshots, and on the
    // PLC's wire) and stays until the clutch has been released and pressed again after the thread
    // came back. The 3D mouse, fed from its own thread, keeps moving the robot through the block.
    void guiThreadStallHolds_data()
    {
        QTest::addColumn<bool>("keyboard");
        QTest::newRow("keyboard jog on the blocked thread") << true;
        QTest::newRow("3D mouse on its own thread") << false;
    }
    void guiThreadStallHolds()
    {
        QFETCH(bool, keyboard);
        using Clock = std::chrono::steady_clock;
        app::ThreadHeartbeat heartbeat;
        drivers::KeyboardJogInput keys;
        app::MergedInput merged;
        auto r = makeRig(false);
        QVERIFY(r);
        merged.addDevice(&r->input);
        merged.addLive(&keys, &heartbeat);
        heartbeat.start(app::heartbeatPeriodFor(r->config.teleop.staleInputMs));
        r->loop->setInput(&merged);
        r->loop->setDisplay(&heartbeat.clock()); // the console's display is this thread (HZ-028)
        QVERIFY(toTeleop(*r, false));

        if (!keyboard) { // a 3D mouse keeps sending while deflected
            r->input.setHeld(true);
            r->input.set({0.0, 0.55, 0, 0, 0, 0}, kClutch);
        } else {
            keys.setActionHeld(drivers::JogAction::Clutch, true);
            keys.setActionHeld(drivers::JogAction::YPlus, true);
        }
        QTest::qWait(300);
        const Eigen::Vector3d moving = r->loop->latest().targetQ;
        QTest::qWait(100);
        QVERIFY2((r->loop->latest().targetQ - moving).norm() > 1e-6, "not streaming before the block");

        struct Seen {
            Clock::time_point cycle; ///< the snapshot's cycle time
            Eigen::Vector3d targetQ;
            std::array<std::int32_t, 3> wire;
            Clock::time_point at;    ///< when the wire was read
            bool displayHold;  ///< the live sources' hold (keyboard)
            bool displayFrozen; ///< the display's hold (every input)
        };
        std::vector<Seen> seen;
        seen.reserve(4000);
        std::atomic<bool> watching{true};
        std::thread watcher([&] {
            while (watching && seen.size() < seen.capacity()) {
                const drivers::ControlSnapshot s = r->loop->latest();
                seen.push_back({s.time, s.targetQ, wireTargets(*r->plcSim), Clock::now(),
                                s.holdReason == QStringLiteral("console display not responding: holding"),
                                s.holdReason == QStringLiteral("console display frozen: holding")});
                std::this_thread::sleep_for(1ms);
            }
        });
        // The GUI thread hangs: longer than the display's hold time for the 3D mouse.
        const double staleMs = r->config.teleop.staleInputMs, periodMs = 1000.0 / r->config.teleop.loopHz;
        const double displayHoldMs = r->config.teleop.videoHoldMs;
        const auto blockFor = keyboard ? 500ms : std::chrono::milliseconds(static_cast<int>(displayHoldMs) + 500);
        const Clock::time_point blockStart = Clock::now();
        std::this_thread::sleep_for(blockFor);
        const Clock::time_point blockEnd = Clock::now();
        watching = false;
        watcher.join();

        auto msAfterStart = [&](Clock::time_point t) { return std::chrono::duration<double, std::milli>(t - blockStart).count(); };
        double lastChangeMs = -1e9;
        for (std::size_t i = 1; i < seen.size(); ++i)
            if (seen[i].cycle <= blockEnd && (seen[i].targetQ - seen[i - 1].targetQ).norm() > 0.0)
                lastChangeMs = msAfterStart(seen[i].cycle);
        qInfo("%s: the last change of the commanded target %.1f ms into the %lld ms block (stale_input_ms %.0f, video_hold_ms %.0f, cycle %.0f ms), %zu snapshots",
              keyboard ? "keyboard" : "3D mouse", lastChangeMs, static_cast<long long>(blockFor.count()), staleMs, displayHoldMs, periodMs,
              seen.size());
        QVERIFY(seen.size() > 200);
        if (!keyboard) {
            // The 3D mouse is fresh on its own thread: it moves the robot until the display's
            // heartbeat is older than video_hold_ms, then holds as for a frozen picture.
            // (The last beat came up to one heartbeat period before the block.)
            const double beatMs = static_cast<double>(app::heartbeatPeriodFor(r->config.teleop.staleInputMs).count());
            QVERIFY2(lastChangeMs > displayHoldMs - beatMs - 3 * periodMs, qPrintable(QString::number(lastChangeMs)));
            QVERIFY2(lastChangeMs <= displayHoldMs + periodMs + 5.0, qPrintable(QString::number(lastChangeMs)));
            const Seen *firstHeld = nullptr;
            for (const Seen &x : seen)
                if (!firstHeld && x.at > blockStart + std::chrono::milliseconds(static_cast<int>(displayHoldMs + periodMs + 10.0)))
                    firstHeld = &x;
            QVERIFY(firstHeld);
            bool frozenSeen = false;
            for (const Seen &x : seen) {
                QVERIFY(!x.displayHold); // not the live sources' rule: its samples are fresh
                if (&x < firstHeld)
                    continue;
                QCOMPARE(x.wire, firstHeld->wire);
                frozenSeen = frozenSeen || x.displayFrozen;
            }
            QVERIFY2(frozenSeen, "the snapshot never said why it held");
            // Running again, the hand still on the puck: it moves by itself, as after a stale
            // picture (the device's samples were never queued behind the display).
            const Eigen::Vector3d held = r->loop->latest().targetQ;
            QTRY_VERIFY_WITH_TIMEOUT((r->loop->latest().targetQ - held).norm() > 1e-6, 1000);
            QVERIFY(r->loop->latest().holdReason.isEmpty());
            QCOMPARE(r->state(), core::SystemState::Teleoperation);
            return;
        }
        // The last cycle that moved saw the last beat (before the block) at most stale_input_ms
        // old; a snapshot skipped by the loop's try-lock shows it with the next cycle's time, a
        // cycle later and late by that cycle's scheduling delay (5 ms allowed: no SCHED_FIFO here).
        QVERIFY2(lastChangeMs <= staleMs + periodMs + 5.0, qPrintable(QString::number(lastChangeMs)));
        // On the wire: nothing new once the hold began (the PLC client writes every 4 ms).
        const Seen *firstHeld = nullptr;
        for (const Seen &x : seen)
            if (!firstHeld && x.at > blockStart + std::chrono::milliseconds(static_cast<int>(staleMs + periodMs + 10.0)))
                firstHeld = &x;
        QVERIFY(firstHeld);
        bool heldReasonSeen = false;
        for (const Seen &x : seen) {
            if (&x < firstHeld)
                continue;
            QCOMPARE(x.wire, firstHeld->wire);
            heldReasonSeen = heldReasonSeen || x.displayHold;
        }
        QVERIFY2(heldReasonSeen, "the snapshot never said why it held");

        // Alive again, the jog key and the clutch still held: still holding, asking for the clutch.
        const Eigen::Vector3d held = r->loop->latest().targetQ;
        QTest::qWait(300);
        QCOMPARE(r->loop->latest().targetQ, held);
        QCOMPARE(r->loop->latest().holdReason, QStringLiteral("console display was not responding: release the clutch to resume"));
        QCOMPARE(r->state(), core::SystemState::Teleoperation); // a hold, not a fault
        // Released and pressed again: the surgeon is back in control.
        keys.setActionHeld(drivers::JogAction::Clutch, false);
        QTest::qWait(50);
        QCOMPARE(r->loop->latest().targetQ, held);
        QVERIFY(r->loop->latest().holdReason.isEmpty());
        keys.setActionHeld(drivers::JogAction::Clutch, true);
        QTest::qWait(300);
        QVERIFY2((r->loop->latest().targetQ - held).norm() > 1e-6, "no motion after the clutch was pressed again");
        keys.releaseAll();
    }

    void injectedFaultStopsMotion_data()
    {
        QTest::addColumn<QString>("fault");
        QTest::addColumn<bool>("instrument");
        QTest::addColumn<int>("reason");
        QTest::newRow("PLC drop") << "drop" << false << int(core::FaultReason::PlcLinkLost);
        QTest::newRow("PLC freeze") << "freeze" << false << int(core::FaultReason::PlcLinkLost);
        QTest::newRow("following error") << "ferror" << false << -1;
        QTest::newRow("drive fault") << "drive" << false << int(core::FaultReason::PlcFault);
        QTest::newRow("Pico overcurrent") << "overcurrent" << true << int(core::FaultReason::PicoFault);
        QTest::newRow("Pico link loss") << "picodrop" << true << int(core::FaultReason::PicoLinkLost);
        QTest::newRow("NaN input") << "nan" << false << int(core::FaultReason::NonFiniteValue);
    }

    void injectedFaultStopsMotion()
    {
        QFETCH(QString, fault);
        QFETCH(bool, instrument);
        QFETCH(int, reason);
        auto r = makeRig(instrument);
        QVERIFY(r);
        QVERIFY(toTeleop(*r, false));
        // Keep commanding motion the whole time: after the fault nothing may follow it.
        r->input.setHeld(true);
        r->input.set({0.6, 0.3, 0, 0.5, 0, 0}, kClutch);
        QTest::qWait(300);
        QElapsedTimer t;
        t.start();
        if (fault == QLatin1String("drop"))
            r->plcSim->dropConnections();
        else if (fault == QLatin1String("freeze"))
            r->plcSim->setFrozen(true);
        else if (fault == QLatin1String("ferror"))
            r->plcSim->setEncoderDisturbance(1, 3000.0); // 3 mm on q2, limit 2 mm
        else if (fault == QLatin1String("drive"))
            r->plcSim->setFault(drivers::PlcSimFault::DriveFault, 0, true);
        else if (fault == QLatin1String("overcurrent"))
            r->picoSim->injectOvercurrent(drivers::pico::kAxisRoll);
        else if (fault == QLatin1String("picodrop"))
            r->picoSim->dropConnection();
        else if (fault == QLatin1String("nan"))
            r->input.set({0.6, std::numeric_limits<double>::quiet_NaN(), 0, 0.5, 0, 0}, kClutch);
        QTRY_COMPARE_WITH_TIMEOUT(r->state(), core::SystemState::Fault, 2000);
        const qint64 detectedMs = t.elapsed();
        qInfo("%s → Fault after %lld ms: %s", qPrintable(fault), detectedMs, qPrintable(r->loop->latest().faultText));
        if (reason >= 0)
            QCOMPARE(int(r->loop->latest().fault.reason), reason);
        else
            QVERIFY(r->loop->latest().fault.reason == core::FaultReason::FollowingError
                    || r->loop->latest().fault.reason == core::FaultReason::PlcFault);
        QVERIFY(detectedMs < 1000);
        if (fault == QLatin1String("freeze"))
            r->plcSim->setFrozen(false);
        // No further motion command: STREAM off on the wire and the targets stand still.
        QTest::qWait(200);
        QTRY_VERIFY_WITH_TIMEOUT(!wireStreaming(*r->plcSim), 2000);
        const auto held = wireTargets(*r->plcSim);
        QTest::qWait(500);
        QCOMPARE(wireTargets(*r->plcSim), held);
        QVERIFY(!r->loop->latest().faultText.isEmpty());
        QVERIFY(!r->loop->latest().clearHint.isEmpty());
    }

    // ICD-PICO: STAT at 50 Hz. Older than 3 periods (60 ms): teleoperation holds, no wrist SET
    // and no new target; older than the Pico's watchdog (250 ms): Fault "instrument telemetry
    // lost", with no SET sent after the hold began.
    void stalledWristTelemetryHoldsThenFaults()
    {
        auto r = makeRig(true);
        QVERIFY(r);
        QVERIFY(toTeleop(*r, false));
        r->input.setHeld(true); // a 3D mouse that keeps sending
        r->input.set({0.0, 0.6, 0, 0.5, 0, 0}, kClutch);
        QTest::qWait(300);
        QVERIFY2(r->loop->latest().holdReason.isEmpty(), qPrintable(r->loop->latest().holdReason));
        QElapsedTimer t;
        t.start();
        r->picoSim->setTelemetryStalled(true);
        QTRY_VERIFY_WITH_TIMEOUT(!r->loop->latest().holdReason.isEmpty(), 500);
        const qint64 holdMs = t.elapsed();
        const std::uint64_t commandsAtHold = r->picoSim->state().commands;
        const auto targetsAtHold = wireTargets(*r->plcSim);
        QTRY_COMPARE_WITH_TIMEOUT(r->state(), core::SystemState::Fault, 1000);
        const qint64 faultMs = t.elapsed();
        const drivers::ControlSnapshot s = r->loop->latest();
        qInfo("telemetry stalled: hold after %lld ms, Fault after %lld ms: %s", holdMs, faultMs, qPrintable(s.faultText));
        QCOMPARE(s.fault.reason, core::FaultReason::PicoTelemetryLost);
        QVERIFY2(s.faultText.contains(QStringLiteral("instrument telemetry lost")), qPrintable(s.faultText));
        QVERIFY(holdMs < 60 + 100);   // 60 ms and the loop's and the check's periods
        QVERIFY(faultMs < 250 + 150);
        QCOMPARE(wireTargets(*r->plcSim), targetsAtHold); // the robot held its last target
        // Commands after the hold: PINGs (the client's keep-alive) and the Fault's STOP, never a SET:
        // the simulator's target did not change.
        const auto target = r->picoSim->state().target;
        QTest::qWait(200);
        QCOMPARE(r->picoSim->state().target, target);
        QVERIFY(r->picoSim->state().commands >= commandsAtHold);
        r->picoSim->setTelemetryStalled(false);
    }

    // A fault in the Pico's words: what, where, what to do — the same text on the status panel
    // and in the event log.
    void wristFaultNamesTheAxis()
    {
        auto r = makeRig(true);
        QVERIFY(r);
        QVERIFY(toTeleop(*r, false));
        r->input.set({0.0, 0.0, 0, 0.8, 0.5, 0}, kClutch);
        r->picoSim->injectOvercurrent(drivers::pico::kAxisPitch);
        QTRY_COMPARE_WITH_TIMEOUT(r->state(), core::SystemState::Fault, 2000);
        const QString text = r->loop->latest().faultText;
        qInfo("%s", qPrintable(text));
        QVERIFY2(text.startsWith(QStringLiteral("instrument: overcurrent on pitch — motors stopped; DISABLE then ENABLE")), qPrintable(text));
        bool logged = false;
        QTRY_VERIFY_WITH_TIMEOUT([&] {
            for (const drivers::Event &e : r->log.recent())
                logged = logged || (e.kind == drivers::EventKind::Fault && e.message.contains(text));
            return logged;
        }(), 2000);
    }

    // HZ-041: a fault the console itself found (here NaN input) leaves the PLC's drives on,
    // holding; the PLC knows no fault. Its reset switches them off, so that CONNECTED on the
    // screen is what the drives are, and Enable is needed again.
    void aConsoleFaultsResetSwitchesTheDrivesOff()
    {
        auto r = makeRig(false);
        QVERIFY(r);
        QVERIFY(toTeleop(*r, false));
        auto plcEnabled = [&] { return (r->plcSim->inputImage()[drivers::icd::ir::Status] & drivers::icd::status::Enabled) != 0; };
        r->input.set({0.0, std::numeric_limits<double>::quiet_NaN(), 0, 0, 0, 0}, kClutch);
        QTRY_COMPARE_WITH_TIMEOUT(r->state(), core::SystemState::Fault, 2000);
        QCOMPARE(r->loop->latest().fault.reason, core::FaultReason::NonFiniteValue);
        r->input.set({0, 0, 0, 0, 0, 0}, 0);
        QTest::qWait(300);
        QVERIFY2(plcEnabled(), "the PLC was expected to keep its drives on through a console fault");
        // Drives off is not refused in the fault either; here the reset does it.
        r->loop->request(core::Request::ResetFault, QStringLiteral("test"));
        QTRY_COMPARE_WITH_TIMEOUT(r->state(), core::SystemState::Connected, 3000);
        QElapsedTimer off;
        off.start();
        QTRY_VERIFY_WITH_TIMEOUT(!plcEnabled(), 2000);
        qInfo("the PLC's drives off %lld ms after CONNECTED was seen", off.elapsed());
        QTest::qWait(1500); // and they stay off, with the state
        QVERIFY(!plcEnabled());
        QCOMPARE(r->state(), core::SystemState::Connected);
        r->loop->request(core::Request::Enable, QStringLiteral("test"));
        QTRY_COMPARE_WITH_TIMEOUT(r->state(), core::SystemState::Ready, 3000);
        QVERIFY(plcEnabled());
    }

    // A Pico that loses power mid-teleoperation comes back unhomed: the console faults (link
    // lost), and after the reset and enable it stays Enabled — asking for wrist homing — until
    // the wrist is homed; only then Ready.
    void restartedPicoNeedsWristHoming()
    {
        auto r = makeRig(true);
        QVERIFY(r);
        QVERIFY(toTeleop(*r, false));
        r->picoSim->powerCycle();
        QTRY_COMPARE_WITH_TIMEOUT(r->state(), core::SystemState::Fault, 2000);
        QCOMPARE(r->loop->latest().fault.reason, core::FaultReason::PicoLinkLost);
        QTRY_COMPARE_WITH_TIMEOUT(r->loop->latest().pico.health, drivers::LinkHealth::Up, 5000);
        r->loop->request(core::Request::ResetFault);
        QTRY_COMPARE_WITH_TIMEOUT(r->state(), core::SystemState::Connected, 3000);
        r->loop->request(core::Request::Enable);
        QTRY_COMPARE_WITH_TIMEOUT(r->state(), core::SystemState::Enabled, 3000);
        QTest::qWait(1500); // stays there: the PLC is homed, the wrist is not
        QCOMPARE(r->state(), core::SystemState::Enabled);
        QVERIFY(!(r->loop->latest().picoFlags & drivers::pico::kFlagHomed));
        r->loop->request(core::Request::EngageTeleop);
        QTRY_VERIFY_WITH_TIMEOUT(!r->loop->latest().lastRefusal.isEmpty(), 2000);
        QCOMPARE(r->state(), core::SystemState::Enabled);
        r->loop->requestHome(core::kHomeWrist, QStringLiteral("test"));
        QTRY_COMPARE_WITH_TIMEOUT(r->state(), core::SystemState::Ready, 5000);
        QVERIFY(r->loop->latest().picoFlags & drivers::pico::kFlagHomed);
    }

    void aStalledLoopLetsThePlcWatchdogTrip()
    {
        // The heartbeat follows the supervisor: when the control loop stops cycling (a deadlock,
        // a starved thread) while the drives are on, the PLC client stops advancing HEARTBEAT and
        // the PLC trips WATCHDOG — the robot never holds a target with nobody watching it.
        auto rig = makeRig(false);
        QVERIFY(rig);
        using S = core::SystemState;
        QVERIFY(QTest::qWaitFor([&] { return rig->state() == S::Connected; }, 10000));
        rig->loop->request(core::Request::Enable);
        QVERIFY(QTest::qWaitFor([&] { return rig->state() == S::Enabled; }, 5000));
        QTest::qWait(400); // well past WATCHDOG_MS: a running loop keeps the watchdog fed
        QVERIFY(!rig->plc->latest().watchdog);
        QCOMPARE(rig->plc->supervisionLapses(), 0u);
        const auto t0 = std::chrono::steady_clock::now();
        rig->loop->stop(); // as if it had hung: the PLC client's own thread keeps running
        QVERIFY(rig->plc->waitForSnapshot([](const drivers::PlcSnapshot &s) { return s.watchdog && !s.enabled; }, std::chrono::seconds(2)));
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        qInfo("WATCHDOG %.0f ms after the loop stopped (supervision timeout %lld ms + WATCHDOG_MS %d)", ms,
              static_cast<long long>(drivers::PlcClient::kSupervisionTimeout.count()), rig->config.plc.watchdogMs);
        QVERIFY2(ms < drivers::PlcClient::kSupervisionTimeout.count() + rig->config.plc.watchdogMs + 150.0, qPrintable(QString::number(ms)));
        QCOMPARE(rig->plc->latest().faultCode, std::uint16_t{1});
        QCOMPARE(rig->plc->supervisionLapses(), 1u);
    }

    void aStalledLoopLetsThePicoWatchdogTrip()
    {
        // The same for the instrument: with the loop stopped, the Pico client sends no PING, so
        // the enabled Pico trips its 250 ms watchdog and stops its motors.
        auto rig = makeRig(true);
        QVERIFY(rig);
        using S = core::SystemState;
        QVERIFY(QTest::qWaitFor([&] { return rig->state() == S::Connected; }, 10000));
        rig->loop->request(core::Request::Enable);
        QVERIFY(QTest::qWaitFor([&] { return rig->state() == S::Enabled && rig->pico->latest().flags.enabled; }, 5000));
        QTest::qWait(400); // a running loop keeps it fed
        QVERIFY(!rig->pico->latest().flags.watchdog);
        const auto t0 = std::chrono::steady_clock::now();
        rig->loop->stop();
        QVERIFY(QTest::qWaitFor([&] { return rig->pico->latest().flags.watchdog; }, 2000));
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        qInfo("Pico watchdog %.0f ms after the loop stopped (supervision timeout %lld ms + 250 ms)", ms,
              static_cast<long long>(drivers::PicoClient::kSupervisionTimeout.count()));
        QVERIFY2(ms < drivers::PicoClient::kSupervisionTimeout.count() + 250.0 + 200.0, qPrintable(QString::number(ms)));
    }

    // HZ-019 end to end: a home sensor that never switches (plc-sim HomeSensorStuck on q2) keeps
    // the PLC homing; past safety.homing_timeout_s the console faults naming q2, sends STOP (the
    // PLC cancels the HOME and the axes stand), and the event log says why.
    void homingWithAStuckSensorTimesOut()
    {
        testing::LoopRigOptions o;
        o.configure = [](drivers::Config &c) { c.safety.homingTimeoutS = 2; };
        QString error;
        auto r = Rig::start(o, &error);
        QVERIFY2(r, qPrintable(error));
        using S = core::SystemState;
        QVERIFY(r->waitState(S::Connected, 10000));
        r->loop->request(core::Request::Enable);
        QVERIFY(r->waitState(S::Enabled, 5000));
        r->plcSim->setFault(drivers::PlcSimFault::HomeSensorStuck, 1, true);
        QElapsedTimer t;
        t.start();
        r->loop->requestHome(0x3, QStringLiteral("test")); // q1 homes in < 0.5 s, q2 never
        QVERIFY(r->waitState(S::Homing, 2000));
        QVERIFY(r->waitState(S::Fault, 5000));
        const qint64 ms = t.elapsed();
        const drivers::ControlSnapshot s = r->loop->latest();
        qInfo("HOME with a stuck q2 sensor → Fault after %lld ms (limit 2000 ms): %s", ms, qPrintable(s.faultText));
        QCOMPARE(s.fault.reason, core::FaultReason::HomingTimeout);
        QCOMPARE(int(s.fault.axes), 0x2);
        QVERIFY2(s.faultText.startsWith(QStringLiteral("homing took longer than 2 s (still homing: q2)")), qPrintable(s.faultText));
        QVERIFY2(s.faultText.contains(QStringLiteral("check the home sensor of q2")), qPrintable(s.faultText));
        QVERIFY2(ms >= 2000 && ms < 2000 + 1000, qPrintable(QString::number(ms)));
        // STOP on the wire; the PLC no longer homes and the axes stand still.
        QTRY_VERIFY_WITH_TIMEOUT(r->plcSim->holdingRegisters()[drivers::icd::hr::Cmd] & drivers::icd::cmd::Stop, 1000);
        QTRY_VERIFY_WITH_TIMEOUT(!(r->plcSim->inputImage()[drivers::icd::ir::Status]
                                   & (drivers::icd::status::Busy | drivers::icd::status::Homing)), 1000);
        const auto image = r->plcSim->inputImage();
        QCOMPARE(image[drivers::icd::ir::AxisHomed] & 0x3, 0x1); // q1 homed, q2 not
        const auto stood = r->plcSim->physicalPosition();
        QTest::qWait(300);
        const auto now = r->plcSim->physicalPosition();
        for (std::size_t i = 0; i < 3; ++i)
            QVERIFY2(std::abs(now[i] - stood[i]) < 2.0, qPrintable(QStringLiteral("q%1 moved %2").arg(i + 1).arg(now[i] - stood[i])));
        bool logged = false;
        QTRY_VERIFY_WITH_TIMEOUT([&] {
            for (const drivers::Event &e : r->log.recent())
                logged = logged || (e.kind == drivers::EventKind::Fault && e.message.contains(QStringLiteral("homing took longer than 2 s")));
            return logged;
        }(), 2000);
        // The cause gone, the reset and a new homing work.
        r->plcSim->setFault(drivers::PlcSimFault::HomeSensorStuck, 1, false);
        r->loop->request(core::Request::ResetFault);
        QVERIFY(r->waitState(S::Connected, 3000));
    }

    // HZ-016: the E-stop with the instrument profile reaches the Pico. With the wrist moving (SET
    // targets streaming), emergencyStop() → the simulated Pico receives STOP within 50 ms (it
    // records when), and no SET follows: the wrist's target stands while the hand still moves.
    void estopReachesThePico()
    {
        auto r = makeRig(true);
        QVERIFY(r);
        QVERIFY(toTeleop(*r, false));
        r->input.setHeld(true); // a 3D mouse that keeps sending: the wrist keeps moving
        r->input.set({0.0, 0.0, 0, 0.8, 0.5, 0}, kClutch);
        QTest::qWait(300);
        const auto moving0 = r->picoSim->state().target;
        QTest::qWait(100);
        const drivers::PicoSimulatorState before = r->picoSim->state();
        QVERIFY2(before.target != moving0, "the wrist is not moving: no SET targets streamed");
        const auto t0 = std::chrono::steady_clock::now();
        r->loop->emergencyStop(QStringLiteral("test"));
        drivers::PicoSimulatorState after = r->picoSim->state();
        while (after.stops == before.stops && std::chrono::steady_clock::now() - t0 < 1s) {
            std::this_thread::sleep_for(100us);
            after = r->picoSim->state();
        }
        QVERIFY2(after.stops > before.stops, "no STOP reached the Pico");
        const double ms = std::chrono::duration<double, std::milli>(after.lastStopAt - t0).count();
        qInfo("E-stop request → STOP received by the Pico: %.2f ms", ms);
        QVERIFY2(ms < 50.0, qPrintable(QString::number(ms)));
        QTRY_COMPARE(r->state(), core::SystemState::EStop);
        const auto target = r->picoSim->state().target;
        QTest::qWait(300);
        QCOMPARE(r->picoSim->state().target, target);
    }

    // HZ-038: blockMotion() answers with the state of a cycle decided under the block; from then
    // on a move, a homing or teleoperation is refused with the block's reason until it is lifted;
    // a stopped loop gives no state (the caller writes nothing).
    void blockMotionGivesTheStateAndHoldsEveryStart()
    {
        auto r = makeRig(false);
        QVERIFY(r);
        QVERIFY(r->enableAndHome());
        static const char *const kReason = "PLC parameters are being written: try again in a moment";
        QElapsedTimer t;
        t.start();
        const std::optional<core::SystemState> state = r->loop->blockMotion(kReason, 500ms);
        qInfo("blockMotion answered in %.2f ms", t.nsecsElapsed() / 1e6);
        QVERIFY(state);
        QCOMPARE(*state, core::SystemState::Ready);
        drivers::MoveRequest m;
        m.target = r->loop->latest().measuredQ + Eigen::Vector3d(0.02, 0.0, 0.0);
        QVERIFY(r->loop->requestMove(m));
        r->loop->requestHome(0, QStringLiteral("test"));
        r->loop->request(core::Request::EngageTeleop, QStringLiteral("test"));
        QTest::qWait(200);
        QCOMPARE(r->state(), core::SystemState::Ready);
        QCOMPARE(r->loop->latest().lastRefusal, QString::fromLatin1(kReason));
        QVERIFY(!r->plcSim->inputImage()[drivers::icd::ir::AxisBusy]);
        r->loop->unblockMotion();
        QVERIFY(r->loop->requestMove(m));
        QVERIFY(r->waitState(core::SystemState::Moving, 2000));
        QVERIFY(r->waitState(core::SystemState::Ready, 30000));
        r->loop->stop();
        QVERIFY(!r->loop->blockMotion(kReason, 100ms));
    }

    void estopGoesOutAtOnce()
    {
        auto r = makeRig(false);
        QVERIFY(r);
        QTRY_COMPARE_WITH_TIMEOUT(r->state(), core::SystemState::Connected, 10000);
        QElapsedTimer t;
        t.start();
        r->loop->emergencyStop(QStringLiteral("test"));
        while (!(r->plcSim->holdingRegisters()[0] & (1u << 6)) && t.elapsed() < 1000)
            std::this_thread::sleep_for(50us);
        const qint64 us = t.nsecsElapsed() / 1000;
        qInfo("E-stop request → ESTOP in the PLC's registers: %lld µs", us);
        QVERIFY(us < 20000);
        QTRY_COMPARE(r->state(), core::SystemState::EStop);
    }
};

QTEST_GUILESS_MAIN(TestControlLoop)
#include "tst_control_loop.moc"
