// SpaceMouseInput against the real spacenavd (Debian's 1.1, package `spacenavd`, unpacked by
// scripts/setup into build/third-party) through the real libspnav 1.0, with a pty playing a serial Magellan SpaceMouse.
// Issue #26: the daemon forwards only changes, so a puck held still sends nothing; the console
// must tell that steady hand from a daemon that froze (SIGSTOP) or died.
//
// The daemon runs from a temporary directory without root: Debian's binary binds the relative
// path run/spnav.sock. Its device probe takes about 2.3 s (a Spaceball reset first, 2 s), so one
// daemon serves the whole suite, started in initTestCase.
// SURGEON_SPACENAVD_HOLD_MS lengthens the steady hold (default 1000 ms), for measurements;
// SURGEON_SPACENAVD_SPEED_TABLE=1 measures the speed for every raw value 160..190.
#include "magellan_pty.h"

#include "sc/core/teleop.h"
#include "sc/drivers/config.h"
#include "sc/drivers/control_loop.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/plc_client.h"
#include "sc/drivers/plc_simulator.h"
#include "sc/drivers/spacemouse_input.h"

#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QProcess>
#include <QStandardPaths>
#include <QTemporaryDir>
#include <QTest>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <thread>
#include <vector>

#include <csignal>
#include <sys/types.h>

using sc::drivers::InputLinkState;
using sc::drivers::SpaceMouseInput;

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kStaleMs = 100.0; // teleop.stale_input_ms by default
constexpr double kFullScale = 350.0;

double msSince(Clock::time_point t)
{
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

double ageMs(const SpaceMouseInput &in)
{
    return msSince(in.latest().time);
}

/// Waits up to \a limitMs for \a done, checking every ms; returns the ms it took, or -1.
template<typename Pred>
double msUntil(Pred done, int limitMs)
{
    const Clock::time_point start = Clock::now();
    while (!done()) {
        if (msSince(start) > limitMs)
            return -1.0;
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return msSince(start);
}

double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2.0;
}

/// The 3D mouse with its clutch button held (the pty plays no key packets): the axes are the real
/// daemon's, only the dead-man bit is added.
class ClutchHeld final : public sc::drivers::InputSource {
public:
    ClutchHeld(sc::drivers::InputSource &device, int clutchButton) : m_device(device), m_clutch(clutchButton) {}
    sc::drivers::InputSample latest() const override
    {
        sc::drivers::InputSample s = m_device.latest();
        if (m_held.load())
            s.buttons |= 1u << m_clutch;
        return s;
    }
    QString name() const override { return m_device.name(); }
    sc::drivers::InputLinkState state() const override { return m_device.state(); }
    void setHeld(bool held) { m_held.store(held); }

private:
    sc::drivers::InputSource &m_device;
    int m_clutch;
    std::atomic<bool> m_held{false};
};

} // namespace

class TestSpacenavd : public QObject {
    Q_OBJECT

private:
    QTemporaryDir m_dir;
    MagellanPty m_device;
    QProcess m_daemon;
    std::unique_ptr<SpaceMouseInput> m_input;

    QString daemonLog() const
    {
        QFile f(m_dir.filePath(QStringLiteral("spnavd.log")));
        return f.open(QIODevice::ReadOnly) ? QString::fromLocal8Bit(f.readAll()) : QStringLiteral("(no log)");
    }

    bool signalDaemon(int sig) { return ::kill(static_cast<pid_t>(m_daemon.processId()), sig) == 0; }

    /// Deflects the puck and waits until the input shows it.
    bool deflect(const std::array<int, 6> &raw, int axis)
    {
        m_device.setAxes(raw);
        const double expected = raw[axis] / kFullScale * (axis == 2 || axis == 5 ? -1.0 : 1.0);
        return msUntil([&] { return std::abs(m_input->latest().axes[axis] - expected) < 1e-9; }, 2000) >= 0.0;
    }

private slots:
    void initTestCase()
    {
        // Debian's binary as scripts/setup unpacks it into the build tree (no system service),
        // else an installed one.
        QString exe = QStringLiteral(SURGEON_BUILD_DIR "/third-party/spacenavd/usr/bin/spacenavd");
        if (!QFileInfo(exe).isExecutable())
            exe = QStandardPaths::findExecutable(QStringLiteral("spacenavd"), {QStringLiteral("/usr/sbin"), QStringLiteral("/usr/bin"), QStringLiteral("/sbin")});
        if (exe.isEmpty())
            QFAIL("spacenavd not found: this test needs the real daemon (Debian's `spacenavd`; scripts/setup "
                  "unpacks it into build/third-party/spacenavd)");
        QVERIFY(m_dir.isValid());
        QVERIFY(QDir(m_dir.path()).mkpath(QStringLiteral("run")));
        QVERIFY2(m_device.open(), "cannot open a pty");
        const QString rc = m_dir.filePath(QStringLiteral("spnavrc"));
        {
            QFile f(rc);
            QVERIFY(f.open(QIODevice::WriteOnly));
            f.write(QByteArray("serial = ") + QByteArray::fromStdString(m_device.devicePath()) + "\n");
        }
        m_daemon.setWorkingDirectory(m_dir.path());
        m_daemon.setProcessChannelMode(QProcess::MergedChannels);
        m_daemon.start(exe, {QStringLiteral("-d"), QStringLiteral("-c"), rc, QStringLiteral("-l"),
                             m_dir.filePath(QStringLiteral("spnavd.log"))});
        QVERIFY2(m_daemon.waitForStarted(5000), qPrintable(m_daemon.errorString()));
        const QString socket = m_dir.filePath(QStringLiteral("run/spnav.sock"));
        QTRY_VERIFY2_WITH_TIMEOUT(QFile::exists(socket), qPrintable(daemonLog()), 8000);
        QVERIFY2(m_device.probed(), qPrintable(daemonLog()));

        qputenv("SPNAV_SOCKET", socket.toLocal8Bit());
        m_input = std::make_unique<SpaceMouseInput>(kFullScale);
        m_input->setRetryInterval(std::chrono::milliseconds(200));
        m_input->start();
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Connected, 5000);
        QCOMPARE(m_input->protocol(), 1);
        QCOMPARE(m_input->name(), QStringLiteral("Magellan SpaceMouse"));
    }

    void cleanupTestCase()
    {
        m_input.reset();
        if (m_daemon.state() != QProcess::NotRunning) {
            signalDaemon(SIGCONT);
            m_daemon.kill();
            m_daemon.waitForFinished(2000);
        }
    }

    // A constant deflection, held perfectly still: the device keeps reporting it, the daemon
    // forwards nothing, and the sample stays fresh for as long as it is held.
    void steadyDeflectionStaysFresh()
    {
        QVERIFY(deflect({120, 0, 0, 0, 0, 0}, 0));
        const std::uint64_t sequence = m_input->latest().sequence;
        const int holdMs = qEnvironmentVariableIsSet("SURGEON_SPACENAVD_HOLD_MS")
                               ? qEnvironmentVariableIntValue("SURGEON_SPACENAVD_HOLD_MS") : 1000;
        double worst = 0.0;
        const Clock::time_point end = Clock::now() + std::chrono::milliseconds(holdMs);
        while (Clock::now() < end) {
            worst = std::max(worst, ageMs(*m_input));
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
        qInfo("held still %d ms: oldest sample %.1f ms", holdMs, worst);
        QCOMPARE(m_input->latest().sequence, sequence); // not one event: it is the daemon's answers
        QVERIFY2(worst < kStaleMs, qPrintable(QStringLiteral("a steady hand went stale: %1 ms old").arg(worst)));
        QVERIFY(!m_input->latest().isNeutral());
    }

    // SIGSTOP: the daemon answers nothing and the sample ages past the stale time within
    // stale_input_ms of the stop; SIGCONT: fresh again. In the last round the puck is released
    // while the daemon is stopped: after SIGCONT the old deflection never looks fresh, the zero
    // comes first.
    void stoppedDaemonGoesStaleWithinTheStaleTime()
    {
        QVERIFY(deflect({0, 0, 0, 0, 90, 0}, 4));
        std::vector<double> staleAfter;
        for (int round = 0; round < 7; ++round) {
            // Fresh for a while first; the extra 0..19 ms spreads the stop over the probe period
            // (otherwise it would fall at the same point of it every round).
            std::this_thread::sleep_for(std::chrono::milliseconds(60 + (round * 7) % 20));
            QVERIFY2(ageMs(*m_input) < kStaleMs, "not fresh before the stop");
            QVERIFY(signalDaemon(SIGSTOP));
            const double ms = msUntil([&] { return ageMs(*m_input) > kStaleMs; }, 1000);
            QVERIFY2(ms >= 0.0, "a stopped daemon was taken for a steady hand");
            staleAfter.push_back(ms);
            QCOMPARE(m_input->state(), InputLinkState::Connected);
            const bool release = round == 6;
            if (release)
                m_device.setAxes({0, 0, 0, 0, 0, 0});
            QVERIFY(signalDaemon(SIGCONT));
            if (!release) {
                // An answer after the stop never revives the standing deflection (the device's
                // input of the stop may still be on its way); the hand's next change does.
                QVERIFY2(msUntil([&] { return ageMs(*m_input) <= kStaleMs; }, 60) < 0.0,
                         "an answer after SIGCONT revived the standing deflection");
                m_device.setAxes({0, 0, 0, 0, 90 + (round % 2 ? -1 : 1), 0});
                QVERIFY2(msUntil([&] { return ageMs(*m_input) < 30.0; }, 1000) >= 0.0, "no recovery after SIGCONT and a new event");
                continue;
            }
            bool revived = false;
            const double neutral = msUntil([&] {
                const auto s = m_input->latest();
                revived = revived || (!s.isNeutral() && msSince(s.time) <= kStaleMs);
                return s.isNeutral();
            }, 1000);
            QVERIFY2(neutral >= 0.0, "the release during the stop never arrived");
            QVERIFY2(!revived, "the released deflection looked fresh again after SIGCONT");
        }
        const double worst = *std::max_element(staleAfter.begin(), staleAfter.end());
        QString all;
        for (const double v : staleAfter)
            all += QStringLiteral(" %1").arg(v, 0, 'f', 1);
        qInfo("SIGSTOP -> sample older than %.0f ms after (ms):%s; median %.1f, worst %.1f", kStaleMs,
              qPrintable(all), median(staleAfter), worst);
        QVERIFY2(worst <= kStaleMs + 30.0, qPrintable(QStringLiteral("stale only %1 ms after SIGSTOP").arg(worst)));
    }

    // The whole path: Magellan → spacenavd → libspnav → SpaceMouseInput → the control loop → the
    // PLC client → plc-sim. A pure push along the tool at q2's homed 5 mm (3 mm above its soft
    // limit, inside its slow-down zone) runs at the documented speed for every raw value, in and
    // out: (|raw|/350 − dead band)/(1 − dead band) × 250 mm/s × motion scale 0.2 (issue #26: 7 of
    // those values ran at about 30 % before). Held still, the puck keeps the robot moving.
    // SURGEON_SPACENAVD_SPEED_TABLE=1 measures every raw value 160..190 and prints the table.
    void drivesTheRobotAtTheDocumentedSpeed()
    {
        using S = sc::core::SystemState;
        sc::drivers::Config config = sc::drivers::ConfigStore::defaults();
        config.teleop.loopHz = 500;
        sc::drivers::PlcSimulator sim;
        QVERIFY(sim.start());
        config.plc.endpoint = {QStringLiteral("127.0.0.1"), sim.port()};
        sc::drivers::PlcClient plc(config.plc, config.robot);
        QVERIFY(plc.configure().ok && plc.activate().ok);
        sc::drivers::EventLog log;
        ClutchHeld input(*m_input, config.input.clutchButton);
        sc::drivers::ControlLoop loop(config, &plc, nullptr, &log);
        loop.setInput(&input);
        loop.start();
        auto state = [&] { return loop.latest().state; };
        QTRY_COMPARE_WITH_TIMEOUT(state(), S::Connected, 10000);
        loop.request(sc::core::Request::Enable);
        QTRY_VERIFY_WITH_TIMEOUT(state() == S::Enabled || state() == S::Ready, 5000);
        if (state() == S::Enabled) {
            loop.request(sc::core::Request::Home);
            QTRY_COMPARE_WITH_TIMEOUT(state(), S::Ready, 60000);
        }
        // q3 to the middle of its travel (q1 and q2 stay homed): room to push both ways.
        const Eigen::Vector3d home = loop.latest().measuredQ;
        sc::drivers::MoveRequest mid;
        mid.target = home;
        mid.target[2] = 0.5 * (config.robot.joints[2].softMin + config.robot.joints[2].softMax);
        mid.mask = 0b100;
        QVERIFY(loop.requestMove(mid));
        QTRY_COMPARE_WITH_TIMEOUT(state(), S::Moving, 5000);
        QTRY_COMPARE_WITH_TIMEOUT(state(), S::Ready, 60000);
        loop.request(sc::core::Request::EngageTeleop);
        QTRY_COMPARE_WITH_TIMEOUT(state(), S::Teleoperation, 5000);
        input.setHeld(true);

        const double scale = config.teleop.motionScale, band = config.input.deadBand;
        std::vector<int> raws = {160, 170, 173, 174, 175, 180, 190};
        if (qEnvironmentVariableIsSet("SURGEON_SPACENAVD_SPEED_TABLE")) {
            raws.clear();
            for (int r = 160; r <= 190; ++r)
                raws.push_back(r);
        }
        QString table = QStringLiteral("raw  documented  in  out [mm/s]");
        double worstError = 0.0;
        for (const int raw : raws) {
            const double documented = (raw / kFullScale - band) / (1.0 - band) * sc::core::TeleopParams{}.fullDeflectionSpeed * scale * 1000.0;
            double speeds[2] = {0, 0}, dq3[2] = {0, 0};
            for (int dir = 0; dir < 2; ++dir) {
                // A pure z deflection, one way and back (spacenavd negates z on the way).
                m_device.setAxes({0, 0, dir == 0 ? -raw : raw, 0, 0, 0});
                std::this_thread::sleep_for(std::chrono::milliseconds(60)); // the event is through
                const sc::drivers::ControlSnapshot a = loop.latest();
                std::this_thread::sleep_for(std::chrono::milliseconds(400)); // held still: no event
                const sc::drivers::ControlSnapshot b = loop.latest();
                // The commanded tip (the stream targets sent to the PLC), over the loop's own
                // time: the PLC follows it under its acceleration limit (ICD-PLC), which is not
                // what is measured here.
                const double s = std::chrono::duration<double>(b.time - a.time).count();
                const auto tipOf = [&](const Eigen::Vector3d &q) { return loop.kinematics().forward(q).tip; };
                speeds[dir] = (tipOf(b.targetQ) - tipOf(a.targetQ)).norm() / s * 1000.0;
                QVERIFY2(std::abs(b.targetQ[1] - home[1]) < 1e-5, "q2 moved in a pure insertion");
                dq3[dir] = b.targetQ[2] - a.targetQ[2];
                m_device.setAxes({0, 0, 0, 0, 0, 0});
                std::this_thread::sleep_for(std::chrono::milliseconds(60));
            }
            QVERIFY2(dq3[0] * dq3[1] < 0.0, "the two pushes did not move the tool in and out");
            table += QStringLiteral("\n%1  %2  %3  %4").arg(raw).arg(documented, 0, 'f', 2).arg(speeds[0], 0, 'f', 2).arg(speeds[1], 0, 'f', 2);
            for (const double v : speeds)
                worstError = std::max(worstError, std::abs(v - documented) / documented);
        }
        input.setHeld(false);
        loop.stop();
        plc.deactivate();
        sim.stop();
        qInfo("%s\nworst deviation from the documented speed: %.2f %%", qPrintable(table), 100.0 * worstError);
        QVERIFY2(worstError < 0.02, qPrintable(table));
    }

    // Killed: end of file on the socket, neutral at once.
    void killedDaemonNeutralisesAtOnce()
    {
        QVERIFY(deflect({0, 0, 150, 0, 0, 0}, 2));
        QVERIFY(signalDaemon(SIGKILL));
        const double ms = msUntil([&] { return m_input->latest().isNeutral(); }, 1000);
        qInfo("SIGKILL -> neutral after %.1f ms", ms);
        QVERIFY2(ms >= 0.0 && ms < kStaleMs, qPrintable(QStringLiteral("neutral after %1 ms").arg(ms)));
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Disconnected, 2000);
        QTRY_COMPARE_WITH_TIMEOUT(m_daemon.state(), QProcess::NotRunning, 2000);
    }
};

QTEST_GUILESS_MAIN(TestSpacenavd)
#include "tst_spacenavd.moc"
