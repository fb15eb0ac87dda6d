// SpaceMouseInput against the real spacenavd (Debian's 1.1, package `spacenavd`, installed by
// scripts/setup) through the real libspnav 1.0, with a pty playing a serial Magellan SpaceMouse.
// Issue #26: the daemon forwards only changes, so a puck held still sends nothing; the console
// must tell that steady hand from a daemon that froze (SIGSTOP) or died.
//
// The daemon runs from a temporary directory without root: Debian's binary binds the relative
// path run/spnav.sock. Its device probe takes about 2.3 s (a Spaceball reset first, 2 s), so one
// daemon serves the whole suite, started in initTestCase.
// SURGEON_SPACENAVD_HOLD_MS lengthens the steady hold (default 1000 ms), for measurements.
#include "magellan_pty.h"

#include "sc/drivers/spacemouse_input.h"

#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QProcess>
#include <QStandardPaths>
#include <QTemporaryDir>
#include <QTest>

#include <algorithm>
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
                QVERIFY2(msUntil([&] { return ageMs(*m_input) < 30.0; }, 1000) >= 0.0, "no recovery after SIGCONT");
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
