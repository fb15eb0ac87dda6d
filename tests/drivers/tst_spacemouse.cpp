// SpaceMouseInput against a fake spacenavd on a real AF_UNIX socket, through the real libspnav 1.0.
// libspnav keeps one connection per process, so every SpaceMouseInput test lives in this one
// executable and the tests run one after the other, each with its own fake daemon.
#include "fake_spnavd.h"

#include "sc/drivers/spacemouse_input.h"

#include <QElapsedTimer>
#include <QTemporaryDir>
#include <QTest>

#include <cstring>

#include <memory>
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
