// SpaceMouseInput against a fake spacenavd on a real AF_UNIX socket, through the real libspnav 1.0.
// libspnav keeps one connection per process, so every SpaceMouseInput test lives in this one
// executable and the tests run one after the other, each with its own fake daemon.
#include "fake_spnavd.h"

#include "sc/drivers/spacemouse_input.h"

#include <QElapsedTimer>
#include <QTemporaryDir>
#include <QTest>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <memory>
#include <thread>
#include <vector>

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

namespace sc::drivers {
// QCOMPARE prints the enum through this (found by argument-dependent lookup).
char *toString(const InputLinkState &state)
{
    return qstrdup(qPrintable(sc::drivers::linkStateName(state)));
}
} // namespace sc::drivers

using sc::drivers::InputLinkState;
using sc::drivers::InputSample;
using sc::drivers::SpaceMouseInput;

namespace {

constexpr int kTimeoutMs = 5000;
constexpr int kDevName = 0x2000;  // spacenavd request codes
constexpr int kDevNaxes = 0x2002; // the liveness probe's question
constexpr double kStaleMs = 100.0; // teleop.stale_input_ms by default

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t)
{
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

/// How old the input's sample is now, ms.
double ageMs(const SpaceMouseInput &in)
{
    return msSince(in.latest().time);
}

/// The oldest the sample gets while watched every ~2 ms for \a ms (the test's thread does nothing
/// else meanwhile; signals wait in its queue).
double worstAgeMs(const SpaceMouseInput &in, int ms)
{
    const Clock::time_point end = Clock::now() + std::chrono::milliseconds(ms);
    double worst = 0.0;
    while (Clock::now() < end) {
        worst = std::max(worst, ageMs(in));
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return worst;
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

/// Records what an input emits, received queued in the test's thread.
struct Recorder {
    std::vector<InputSample> samples;
    std::vector<std::pair<int, bool>> buttons;
    std::vector<std::pair<InputLinkState, QString>> states;

    void attach(SpaceMouseInput *in, QObject *context)
    {
        QObject::connect(in, &SpaceMouseInput::sampleReceived, context, [this](const InputSample &s) { samples.push_back(s); });
        QObject::connect(in, &SpaceMouseInput::buttonChanged, context, [this](int b, bool p) { buttons.emplace_back(b, p); });
        QObject::connect(in, &SpaceMouseInput::stateChanged, context,
                         [this](InputLinkState st, const QString &d) { states.emplace_back(st, d); });
    }
};

bool axesNear(const std::array<double, 6> &a, const std::array<double, 6> &b)
{
    for (int i = 0; i < 6; ++i) {
        if (std::abs(a[i] - b[i]) > 1e-12)
            return false;
    }
    return true;
}

} // namespace

class TestSpaceMouse : public QObject {
    Q_OBJECT

private:
    QTemporaryDir m_dir;
    int m_serial = 0;
    std::unique_ptr<FakeSpnavd> m_fake;
    std::unique_ptr<SpaceMouseInput> m_input;
    Recorder m_rec;

    std::string nextPath() { return m_dir.filePath(QStringLiteral("spnav-%1.sock").arg(++m_serial)).toStdString(); }

    /// A fake daemon at a fresh path (not started) and an input pointed at it (not started).
    void prepare(std::chrono::milliseconds retry = std::chrono::milliseconds(200))
    {
        m_fake = std::make_unique<FakeSpnavd>(nextPath());
        qputenv("SPNAV_SOCKET", QByteArray::fromStdString(m_fake->path()));
        m_input = std::make_unique<SpaceMouseInput>(350.0);
        m_input->setRetryInterval(retry);
        m_rec = Recorder{};
        m_rec.attach(m_input.get(), this);
    }

    /// prepare(), start both, wait until connected.
    bool connectPair()
    {
        prepare();
        if (!m_fake->start())
            return false;
        m_input->start();
        QElapsedTimer t;
        t.start();
        while (m_input->state() != InputLinkState::Connected && t.elapsed() < kTimeoutMs)
            QTest::qWait(10);
        return m_input->state() == InputLinkState::Connected;
    }

private slots:
    void initTestCase() { QVERIFY(m_dir.isValid()); }

    void cleanup()
    {
        m_input.reset(); // stop the worker before the daemon goes
        m_fake.reset();
    }

    void connectsThroughTheFakeAndReadsTheDeviceName()
    {
        QVERIFY(connectPair());
        QVERIFY2(m_fake->connectionCount() >= 1, "the fake daemon did not see the connection");
        QCOMPARE(m_fake->handshakeCount(), 1);
        QCOMPARE(m_input->protocol(), 1);
        QCOMPARE(m_input->connectionCount(), 1);
        QCOMPARE(m_input->name(), QStringLiteral("3Dconnexion SpaceNavigator (fake)"));
        QVERIFY(m_fake->requestCount(0x2000) >= 1);          // DEV_NAME
        QCOMPARE(m_fake->clientName(), std::string("surgeon-console"));
        QVERIFY(m_fake->lastEventMask() & 0x04);             // device events requested
        QCOMPARE(m_fake->sensitivityRequests(), 0);          // the libspnav 1.0 trap avoided
        QTRY_VERIFY(!m_rec.states.empty() && m_rec.states.back().first == InputLinkState::Connected);
        QVERIFY(m_rec.states.back().second.contains(QStringLiteral("SpaceNavigator")));
    }

    void motionIsNormalisedAndClamped_data()
    {
        QTest::addColumn<double>("fullScale");
        QTest::addColumn<QList<int>>("raw");
        QTest::addColumn<QList<double>>("expected");
        QTest::newRow("half and full") << 350.0 << QList<int>{175, -350, 0, 35, -70, 350}
                                       << QList<double>{0.5, -1.0, 0.0, 0.1, -0.2, 1.0};
        QTest::newRow("clamped beyond full scale") << 350.0 << QList<int>{500, -700, 351, -351, 10000, -10000}
                                                   << QList<double>{1.0, -1.0, 1.0, -1.0, 1.0, -1.0};
        QTest::newRow("full scale 500") << 500.0 << QList<int>{250, -125, 500, -500, 5, 0}
                                        << QList<double>{0.5, -0.25, 1.0, -1.0, 0.01, 0.0};
    }

    void motionIsNormalisedAndClamped()
    {
        QFETCH(double, fullScale);
        QFETCH(QList<int>, raw);
        QFETCH(QList<double>, expected);
        QVERIFY(connectPair());
        m_input->setFullScale(fullScale);
        const std::uint64_t before = m_input->latest().sequence;
        QCOMPARE(m_fake->sendMotion({raw[0], raw[1], raw[2], raw[3], raw[4], raw[5]}), 1);
        QTRY_VERIFY_WITH_TIMEOUT(m_input->latest().sequence > before, kTimeoutMs);
        const InputSample s = m_input->latest();
        for (int i = 0; i < 6; ++i)
            QVERIFY2(std::abs(s.axes[i] - expected[i]) < 1e-12, qPrintable(QStringLiteral("axis %1: %2").arg(i).arg(s.axes[i])));
        QTRY_VERIFY(!m_rec.samples.empty() && axesNear(m_rec.samples.back().axes, s.axes));
    }

    void lastMotionValueStands()
    {
        QVERIFY(connectPair());
        QCOMPARE(m_fake->sendMotion({70, 0, 0, 0, 0, -35}), 1);
        QTRY_VERIFY_WITH_TIMEOUT(m_input->latest().axes[0] > 0.0, kTimeoutMs);
        const InputSample held = m_input->latest();
        QTest::qWait(400); // no events: the puck is held still
        const InputSample later = m_input->latest();
        QCOMPARE(later.sequence, held.sequence);
        QVERIFY(axesNear(later.axes, {0.2, 0, 0, 0, 0, -0.1}));
        QCOMPARE(m_fake->sendMotion({0, 0, 0, 0, 0, 0}), 1); // released: the daemon sends zero
        QTRY_VERIFY_WITH_TIMEOUT(m_input->latest().isNeutral(), kTimeoutMs);
    }

    // Issue #26: spacenavd forwards only changes, so a puck held perfectly still sends nothing.
    // The console asks the daemon whether it is alive instead, and the sample stays fresh.
    void steadyDeflectionStaysFresh()
    {
        QVERIFY(connectPair());
        QCOMPARE(m_fake->sendMotion({175, 0, 0, 0, 0, -70}), 1);
        QTRY_VERIFY_WITH_TIMEOUT(m_input->latest().axes[0] > 0.0, kTimeoutMs);
        const std::uint64_t sequence = m_input->latest().sequence;
        const int asked = m_fake->requestCount(kDevNaxes);
        const double worst = worstAgeMs(*m_input, 1200); // no event at all for 1.2 s
        qInfo("held still 1.2 s: oldest sample %.1f ms, %d questions", worst, m_fake->requestCount(kDevNaxes) - asked);
        QVERIFY2(worst < kStaleMs, qPrintable(QStringLiteral("a steady hand went stale: %1 ms old").arg(worst)));
        QCOMPARE(m_input->latest().sequence, sequence); // nothing changed: it is only known to still stand
        QVERIFY(axesNear(m_input->latest().axes, {0.5, 0, 0, 0, 0, -0.2}));
        QVERIFY(m_fake->requestCount(kDevNaxes) - asked >= 20); // about every 20 ms
        // Released: no more questions once the sample is neutral.
        QCOMPARE(m_fake->sendMotion({0, 0, 0, 0, 0, 0}), 1);
        QTRY_VERIFY_WITH_TIMEOUT(m_input->latest().isNeutral(), kTimeoutMs);
        QTest::qWait(50);
        const int atRest = m_fake->requestCount(kDevNaxes);
        QTest::qWait(300);
        QCOMPARE(m_fake->requestCount(kDevNaxes), atRest);
    }

    // A frozen daemon (SIGSTOP, a deadlock) answers nothing: the sample ages past the stale time
    // within stale_input_ms of the freeze, comes back when the daemon does, and a daemon killed
    // while frozen neutralises at once.
    void frozenDaemonAgesWithinTheStaleTime()
    {
        QVERIFY(connectPair());
        QCOMPARE(m_fake->sendMotion({0, -175, 0, 0, 0, 0}), 1);
        QTRY_VERIFY_WITH_TIMEOUT(m_input->latest().axes[1] < 0.0, kTimeoutMs);
        QVERIFY2(worstAgeMs(*m_input, 300) < kStaleMs, "not fresh while the daemon answers");
        for (int round = 0; round < 3; ++round) {
            m_fake->setFrozen(true);
            const double staleAfter = msUntil([&] { return ageMs(*m_input) > kStaleMs; }, 1000);
            qInfo("frozen: stale after %.1f ms", staleAfter);
            QVERIFY2(staleAfter >= 0.0, "a frozen daemon was taken for a steady hand");
            QVERIFY2(staleAfter <= kStaleMs + 50.0, qPrintable(QStringLiteral("stale only %1 ms after the freeze").arg(staleAfter)));
            QVERIFY2(staleAfter >= kStaleMs - 70.0, qPrintable(QStringLiteral("stale already %1 ms after the freeze").arg(staleAfter)));
            QCOMPARE(m_input->state(), InputLinkState::Connected); // a hold, not a disconnection
            QVERIFY(!m_input->latest().isNeutral());
            m_fake->setFrozen(false);
            // Thawed, the daemon answers again, but what the device sent meanwhile may still be
            // on its way: the standing deflection is not revived by an answer (DaemonProbe::
            // answered), only by the next event.
            QVERIFY2(msUntil([&] { return ageMs(*m_input) <= kStaleMs; }, 100) < 0.0,
                     "an answer after a freeze revived the standing deflection");
            QCOMPARE(m_fake->sendMotion({0, -175, 0, 0, 0, 0}), 1); // the hand, still there
            const double freshAfter = msUntil([&] { return ageMs(*m_input) < 30.0; }, 1000);
            qInfo("thawed: fresh %.1f ms after the next event", freshAfter);
            QVERIFY2(freshAfter >= 0.0, "the sample did not recover after the daemon did");
            QVERIFY(axesNear(m_input->latest().axes, {0, -0.5, 0, 0, 0, 0}));
            QVERIFY2(worstAgeMs(*m_input, 200) < kStaleMs, "answers did not keep it fresh after the event");
        }
        m_fake->setFrozen(true);
        QTest::qWait(150);
        m_fake->stop(); // killed while frozen: its sockets close
        const double neutralAfter = msUntil([&] { return m_input->latest().isNeutral(); }, 1000);
        QVERIFY2(neutralAfter >= 0.0 && neutralAfter < kStaleMs, qPrintable(QStringLiteral("neutral after %1 ms").arg(neutralAfter)));
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Disconnected, kTimeoutMs);
    }

    // libspnav 1.0's request calls discard unread socket data and read the first 32 bytes as the
    // answer: an event that arrives while the console waits for an answer was lost. The "back to
    // zero" must never be (HZ-003).
    void eventDuringARequestIsNotLost_data()
    {
        QTest::addColumn<int>("code");
        QTest::newRow("the device name asked after a device-add") << kDevName;
        QTest::newRow("the liveness question") << kDevNaxes;
    }

    void eventDuringARequestIsNotLost()
    {
        QFETCH(int, code);
        QVERIFY(connectPair());
        QCOMPARE(m_fake->sendMotion({0, 0, 175, 0, 0, 0}), 1);
        QTRY_VERIFY_WITH_TIMEOUT(m_input->latest().axes[2] > 0.0, kTimeoutMs);
        const int asked = m_fake->requestCount(code);
        m_fake->setMotionBeforeReply(code, {0, 0, 0, 0, 0, 0}); // released just then
        if (code == kDevName)
            QCOMPARE(m_fake->sendDevice(true), 1);
        QTRY_VERIFY_WITH_TIMEOUT(m_fake->requestCount(code) > asked, kTimeoutMs);
        QTRY_VERIFY_WITH_TIMEOUT(m_input->latest().isNeutral(), kTimeoutMs);
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Connected, kTimeoutMs);
        QCOMPARE(m_input->name(), QStringLiteral("3Dconnexion SpaceNavigator (fake)"));
        QCOMPARE(m_fake->sendMotion({35, 0, 0, 0, 0, 0}), 1); // and the stream is still in step
        QTRY_COMPARE_WITH_TIMEOUT(m_input->latest().axes[0], 0.1, kTimeoutMs);
    }

    void buttonsPressAndRelease()
    {
        QVERIFY(connectPair());
        QCOMPARE(m_fake->sendButton(0, true), 1);
        QTRY_VERIFY_WITH_TIMEOUT(m_input->latest().button(0), kTimeoutMs);
        QCOMPARE(m_fake->sendButton(3, true), 1);
        QTRY_COMPARE_WITH_TIMEOUT(m_input->latest().buttons, 0b1001U, kTimeoutMs);
        QCOMPARE(m_fake->sendButton(0, false), 1);
        QTRY_COMPARE_WITH_TIMEOUT(m_input->latest().buttons, 0b1000U, kTimeoutMs);
        QTRY_COMPARE(m_rec.buttons.size(), std::size_t(3));
        QCOMPARE(m_rec.buttons[0], std::make_pair(0, true));
        QCOMPARE(m_rec.buttons[1], std::make_pair(3, true));
        QCOMPARE(m_rec.buttons[2], std::make_pair(0, false));
    }

    void daemonNotRunningAtStartThenAppears()
    {
        prepare(std::chrono::milliseconds(1000)); // the production retry interval
        m_input->start();
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Disconnected, kTimeoutMs);
        QTRY_VERIFY_WITH_TIMEOUT(m_input->detail().contains(QStringLiteral("not running")), kTimeoutMs);
        QVERIFY(m_input->detail().contains(QString::fromStdString(m_fake->path())));
        QTest::qWait(1500);
        QCOMPARE(m_input->state(), InputLinkState::Disconnected);
        QCOMPARE(m_input->connectionCount(), 0);
        QVERIFY(m_input->latest().isNeutral());

        QVERIFY(m_fake->start());
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Connected, kTimeoutMs);
        QVERIFY(m_fake->connectionCount() >= 1);
        QCOMPARE(m_fake->sendMotion({0, 350, 0, 0, 0, 0}), 1);
        QTRY_COMPARE_WITH_TIMEOUT(m_input->latest().axes[1], 1.0, kTimeoutMs);
    }

    void daemonRestartZeroesThenReconnects()
    {
        QVERIFY(connectPair());
        QCOMPARE(m_fake->sendMotion({100, 200, -300, 10, 20, 30}), 1);
        QCOMPARE(m_fake->sendButton(1, true), 1);
        QTRY_VERIFY_WITH_TIMEOUT(m_input->latest().button(1) && !m_input->latest().isNeutral(), kTimeoutMs);
        const int connectionsBefore = m_fake->connectionCount();

        m_fake->stop(); // the daemon goes away: closes the socket and unlinks it
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Disconnected, kTimeoutMs);
        const InputSample lost = m_input->latest();
        QVERIFY2(lost.isNeutral(), "a lost daemon left a motion value standing");
        QCOMPARE(lost.buttons, 0U);
        QTRY_VERIFY(std::find(m_rec.buttons.begin(), m_rec.buttons.end(), std::make_pair(1, false)) != m_rec.buttons.end());
        QTest::qWait(500);
        QCOMPARE(m_input->state(), InputLinkState::Disconnected);

        QVERIFY(m_fake->start()); // back, same path
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Connected, kTimeoutMs);
        QVERIFY(m_fake->connectionCount() > connectionsBefore);
        QVERIFY(m_input->connectionCount() >= 2);
        QCOMPARE(m_fake->sendMotion({-175, 0, 0, 0, 0, 0}), 1);
        QTRY_COMPARE_WITH_TIMEOUT(m_input->latest().axes[0], -0.5, kTimeoutMs);
    }

    void deviceUnpluggedAndReplugged()
    {
        QVERIFY(connectPair());
        QCOMPARE(m_fake->sendMotion({0, 0, 350, 0, 0, 0}), 1);
        QTRY_COMPARE_WITH_TIMEOUT(m_input->latest().axes[2], 1.0, kTimeoutMs);

        QCOMPARE(m_fake->sendDevice(false), 1);
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Disconnected, kTimeoutMs);
        QVERIFY(m_input->detail().contains(QStringLiteral("unplugged")));
        QVERIFY(m_input->latest().isNeutral());

        m_fake->setDeviceName("SpaceMouse Compact (fake)");
        QCOMPARE(m_fake->sendDevice(true), 1);
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Connected, kTimeoutMs);
        QCOMPARE(m_input->name(), QStringLiteral("SpaceMouse Compact (fake)"));
        QCOMPARE(m_input->connectionCount(), 1); // the daemon connection survived
        QCOMPARE(m_fake->sendMotion({0, 0, -35, 0, 0, 0}), 1);
        QTRY_COMPARE_WITH_TIMEOUT(m_input->latest().axes[2], -0.1, kTimeoutMs);
    }

    void noDeviceAtConnect()
    {
        prepare();
        m_fake->setDevicePresent(false);
        QVERIFY(m_fake->start());
        m_input->start();
        QTRY_VERIFY_WITH_TIMEOUT(m_fake->requestCount(0x2000) >= 1, kTimeoutMs);
        QTRY_VERIFY_WITH_TIMEOUT(m_input->detail().contains(QStringLiteral("no 3D mouse")), kTimeoutMs);
        QCOMPARE(m_input->state(), InputLinkState::Disconnected);
        QCOMPARE(m_fake->sendDevice(true), 1);
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Connected, kTimeoutMs);
    }

    void protocolV0Daemon()
    {
        prepare();
        m_fake->setProtocolVersion(0); // an old daemon: no handshake answer, libspnav falls back
        QVERIFY(m_fake->start());
        m_input->start();
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Connected, kTimeoutMs);
        QCOMPARE(m_input->protocol(), 0);
        QVERIFY(m_input->name().contains(QStringLiteral("v0")));
        QCOMPARE(m_fake->sendMotion({0, 0, 0, 0, 175, 0}), 1);
        QTRY_COMPARE_WITH_TIMEOUT(m_input->latest().axes[4], 0.5, kTimeoutMs);
        // Protocol v0 has no requests: nothing is asked, and a steady deflection keeps its event's
        // time, so it goes stale (the loop holds) as it always did.
        QTest::qWait(300);
        QVERIFY2(ageMs(*m_input) > 250.0, qPrintable(QStringLiteral("%1 ms").arg(ageMs(*m_input))));
        QCOMPARE(m_fake->requestCount(), 0);
    }

    void onlyOneConnectionPerProcess()
    {
        QVERIFY(connectPair());
        SpaceMouseInput second;
        const int connections = m_fake->connectionCount();
        second.start();
        QTRY_VERIFY_WITH_TIMEOUT(second.detail().contains(QStringLiteral("one per process")), kTimeoutMs);
        QCOMPARE(second.state(), InputLinkState::Disconnected);
        QCOMPARE(m_fake->connectionCount(), connections);
        second.stop();
        // The first one still works.
        QCOMPARE(m_fake->sendMotion({35, 0, 0, 0, 0, 0}), 1);
        QTRY_COMPARE_WITH_TIMEOUT(m_input->latest().axes[0], 0.1, kTimeoutMs);
    }

    void daemonDiesDuringHandshake()
    {
        // A listener that never accepts: libspnav connects (the kernel queues it), writes the
        // handshake and waits 300 ms. Closing the listener then resets the connection and
        // libspnav's v0 fallback writes to a dead socket: that must not raise SIGPIPE in the
        // process, nor leave a "connected" input behind.
        prepare();
        const int listener = ::socket(AF_UNIX, SOCK_STREAM, 0);
        QVERIFY(listener >= 0);
        sockaddr_un addr{};
        addr.sun_family = AF_UNIX;
        std::strncpy(addr.sun_path, m_fake->path().c_str(), sizeof addr.sun_path - 1);
        QCOMPARE(::bind(listener, reinterpret_cast<sockaddr *>(&addr), sizeof addr), 0);
        QCOMPARE(::listen(listener, 4), 0);
        m_input->start();
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Connecting, kTimeoutMs);
        QTest::qWait(100);
        ::unlink(m_fake->path().c_str());
        ::close(listener);
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Disconnected, kTimeoutMs);
        QTest::qWait(600);
        QCOMPARE(m_input->state(), InputLinkState::Disconnected);
        QCOMPARE(m_input->connectionCount(), 0);
        QVERIFY(m_input->latest().isNeutral());
        // And the real daemon appearing afterwards is still picked up.
        QVERIFY(m_fake->start());
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Connected, kTimeoutMs);
    }

    void stopNeutralisesAndRestartReconnects()
    {
        QVERIFY(connectPair());
        QCOMPARE(m_fake->sendMotion({350, 0, 0, 0, 0, 0}), 1);
        QCOMPARE(m_fake->sendButton(2, true), 1);
        QTRY_VERIFY_WITH_TIMEOUT(m_input->latest().button(2), kTimeoutMs);
        m_input->stop();
        QCOMPARE(m_input->state(), InputLinkState::Disconnected);
        QCOMPARE(m_input->detail(), QStringLiteral("stopped"));
        QVERIFY(m_input->latest().isNeutral());
        QCOMPARE(m_input->latest().buttons, 0U);
        QTRY_COMPARE_WITH_TIMEOUT(m_fake->clientCount(), 0, kTimeoutMs);
        m_input->start();
        QTRY_COMPARE_WITH_TIMEOUT(m_input->state(), InputLinkState::Connected, kTimeoutMs);
        QCOMPARE(m_input->connectionCount(), 2);
    }
};

QTEST_GUILESS_MAIN(TestSpaceMouse)
#include "tst_spacemouse.moc"
