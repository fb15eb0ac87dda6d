// PicoClient against PicoSimulator on loopback (real sockets), and raw QTcpSocket sessions for the
// rules the client itself never provokes.
#include "sc/drivers/pico_client.h"
#include "sc/drivers/pico_simulator.h"

#include <QElapsedTimer>
#include <QSignalSpy>
#include <QTcpSocket>
#include <QTest>

#include <atomic>
#include <cmath>
#include <map>
#include <thread>

using namespace sc::drivers;
namespace pc = sc::drivers::pico;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

/// A raw console session: lines in, lines out (STAT lines kept apart).
class RawSession {
public:
    bool open(quint16 port)
    {
        m_socket.connectToHost(QStringLiteral("127.0.0.1"), port);
        return m_socket.waitForConnected(3000);
    }
    void send(const QByteArray &line)
    {
        m_socket.write(line);
        m_socket.flush();
    }
    /// Next non-STAT line within \a timeoutMs, or "" (timeout / closed).
    std::string answer(int timeoutMs = 2000)
    {
        QElapsedTimer t;
        t.start();
        while (true) {
            while (auto item = m_splitter.next()) {
                if (item->overlong)
                    return "<overlong>";
                if (item->line.rfind("STAT ", 0) == 0) {
                    m_lastStat = item->line;
                    continue;
                }
                return item->line;
            }
            const int left = timeoutMs - int(t.elapsed());
            if (left <= 0 || !pump(left))
                return std::string();
        }
    }
    /// The answer to \a seq (`OK seq` / `ERR seq ...`), skipping any other line; "" on timeout.
    std::string answerFor(std::uint32_t seq, int timeoutMs = 2000)
    {
        const std::string ok = "OK " + std::to_string(seq);
        const std::string err = "ERR " + std::to_string(seq) + ' ';
        QElapsedTimer t;
        t.start();
        while (t.elapsed() < timeoutMs) {
            const std::string line = answer(timeoutMs - int(t.elapsed()));
            if (line.empty())
                return line;
            if (line == ok || line.rfind(err, 0) == 0)
                return line;
        }
        return std::string();
    }
    /// Waits for a STAT satisfying \a pred; returns it, or nothing on timeout.
    template <class Pred>
    std::optional<pc::Stat> statWhere(Pred pred, int timeoutMs, std::vector<std::string> *answers = nullptr)
    {
        QElapsedTimer t;
        t.start();
        while (t.elapsed() < timeoutMs) {
            while (auto item = m_splitter.next()) {
                const auto parsed = pc::parsePicoLine(item->line);
                if (const auto *s = std::get_if<pc::Stat>(&parsed)) {
                    if (pred(*s))
                        return *s;
                } else if (answers) {
                    answers->push_back(item->line);
                }
            }
            pump(20);
        }
        return std::nullopt;
    }
    /// True when the peer closed the connection within \a timeoutMs.
    bool waitClosed(int timeoutMs)
    {
        QElapsedTimer t;
        t.start();
        while (t.elapsed() < timeoutMs) {
            if (m_socket.state() == QAbstractSocket::UnconnectedState)
                return true;
            pump(20);
        }
        return m_socket.state() == QAbstractSocket::UnconnectedState;
    }
    bool connected() const { return m_socket.state() == QAbstractSocket::ConnectedState; }
    /// Pumps up to \a ms; keeps the received bytes.
    bool pump(int ms)
    {
        if (m_socket.bytesAvailable() == 0 && !m_socket.waitForReadyRead(ms))
            return m_socket.state() == QAbstractSocket::ConnectedState && m_socket.bytesAvailable() > 0;
        const QByteArray b = m_socket.readAll();
        m_splitter.feed(std::string_view(b.constData(), std::size_t(b.size())));
        return true;
    }
    QTcpSocket &socket() { return m_socket; }

private:
    QTcpSocket m_socket;
    pc::LineSplitter m_splitter;
    std::string m_lastStat;
};

struct Outcome {
    pc::CommandType type;
    PicoResult result;
    QString text;
};

bool spyHas(const QSignalSpy &spy, PicoLinkState state, PicoLinkReason reason)
{
    for (const auto &args : spy) {
        if (args.at(0).value<PicoLinkState>() == state && args.at(1).value<PicoLinkReason>() == reason)
            return true;
    }
    return false;
}

PicoSettings settingsFor(quint16 port, const QString &token = QStringLiteral("test-token"))
{
    PicoSettings s;
    s.endpoint = Endpoint{QStringLiteral("127.0.0.1"), port};
    s.token = token;
    s.commandTimeoutMs = 100;
    s.pingHz = 25;
    return s;
}

PicoSimulatorOptions simOptions()
{
    PicoSimulatorOptions o;
    o.token = QStringLiteral("test-token");
    o.homingMs = 150;
    return o;
}

} // namespace

class TestPicoClient : public QObject {
    Q_OBJECT
private slots:
    void init();
    void cleanup();
    void everyCommand();
    void setOutOfRangeRefusedBeforeSending();
    void rawErrorCodes();
    void fifthUnansweredIsBusy();
    void secondConnectionGetsBusy();
    void wrongTokenGetsAuth();
    void watchdogStopsMotors();
    void silentSessionClosed();
    void telemetryAt50Hz();
    void reconnectAfterDrop();
    void overcurrentInjection();
    void gripForceLimit();
    void delayedAnswersTimeOut();
    void commandsFromOtherThreads();
    void stopHasItsOwnLane();

private:
    bool startClient(PicoClient &client);
    void record(PicoClient &client);
    std::optional<Outcome> waitOutcome(std::uint32_t seq, int timeoutMs = 2000);

    std::unique_ptr<PicoSimulator> m_sim;
    std::map<std::uint32_t, Outcome> m_outcomes;
};

void TestPicoClient::init()
{
    m_sim = std::make_unique<PicoSimulator>(simOptions());
    QString error;
    QVERIFY2(m_sim->start(&error), qPrintable(error));
    QVERIFY(m_sim->port() != 0);
    m_outcomes.clear();
}

void TestPicoClient::cleanup()
{
    m_sim.reset();
}

bool TestPicoClient::startClient(PicoClient &client)
{
    record(client);
    QString error;
    if (!client.start(&error)) {
        qWarning("start: %s", qPrintable(error));
        return false;
    }
    QElapsedTimer t;
    t.start();
    while (t.elapsed() < 5000 && !client.latest().authenticated)
        QTest::qWait(10);
    return client.latest().authenticated;
}

void TestPicoClient::record(PicoClient &client)
{
    connect(&client, &PicoClient::commandFinished, this,
            [this](quint32 seq, pc::CommandType type, PicoResult result, const QString &text) {
                m_outcomes[seq] = Outcome{type, result, text};
            });
}

std::optional<Outcome> TestPicoClient::waitOutcome(std::uint32_t seq, int timeoutMs)
{
    QElapsedTimer t;
    t.start();
    while (t.elapsed() < timeoutMs) {
        if (auto it = m_outcomes.find(seq); it != m_outcomes.end())
            return it->second;
        QTest::qWait(5);
    }
    return std::nullopt;
}

void TestPicoClient::everyCommand()
{
    PicoClient client(settingsFor(m_sim->port()));
    QSignalSpy states(&client, &PicoClient::linkStateChanged);
    QVERIFY(startClient(client));
    QCOMPARE(client.latest().linkState, PicoLinkState::Connected);
    QCOMPARE(client.latest().firmwareName, QStringLiteral("pico-sim"));
    QVERIFY(states.count() >= 2); // Connecting, Connected

    // Not enabled: HOME and SET are refused by the Pico with STATE.
    auto t = client.home();
    QVERIFY2(t, qPrintable(t.error));
    QCOMPARE(waitOutcome(t.seq)->result, PicoResult::State);
    t = client.set(sc::core::WristPose{0.1, 0, 0, 0});
    QVERIFY(t);
    QCOMPARE(waitOutcome(t.seq)->result, PicoResult::State);

    std::uint32_t lastSeq = t.seq;
    auto expectOk = [&](PicoCommandTicket ticket, pc::CommandType type) {
        QVERIFY2(ticket, qPrintable(ticket.error));
        QVERIFY(ticket.seq > lastSeq); // strictly increasing
        lastSeq = ticket.seq;
        const auto o = waitOutcome(ticket.seq);
        QVERIFY(o);
        QCOMPARE(int(o->type), int(type));
        QCOMPARE(o->result, PicoResult::Ok);
    };
    expectOk(client.enable(), pc::CommandType::Enable);
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().flags.enabled, 2000);
    // SET before homing: STATE.
    t = client.set(sc::core::WristPose{0.1, 0, 0, 0});
    QCOMPARE(waitOutcome(t.seq)->result, PicoResult::State);
    lastSeq = t.seq;
    expectOk(client.home(), pc::CommandType::Home);
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().flags.homed && !client.latest().flags.homing, 3000);

    const sc::core::WristPose target{20 * kDeg, -10 * kDeg, 5 * kDeg, 0.3};
    expectOk(client.set(target), pc::CommandType::Set);
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().positionCounts.rollMdeg == 20000 && !client.latest().flags.moving, 3000);
    const PicoSnapshot s = client.latest();
    QCOMPARE(s.positionCounts.pitchMdeg, -10000);
    QCOMPARE(s.positionCounts.yawMdeg, 5000);
    QCOMPARE(s.positionCounts.gripPermille, 300);
    QVERIFY(std::abs(s.position.roll - 20 * kDeg) < 1e-6);
    QVERIFY(std::abs(s.position.grip - 0.3) < 1e-9);
    QVERIFY(s.currentMa[0] > 0);
    QVERIFY(s.receivedAt.time_since_epoch().count() > 0);

    // STOP during a move holds the position short of the target.
    expectOk(client.set(sc::core::WristPose{-90 * kDeg, 0, 0, 0}), pc::CommandType::Set);
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().flags.moving, 2000);
    expectOk(client.stop(), pc::CommandType::Stop);
    QTRY_VERIFY_WITH_TIMEOUT(!client.latest().flags.moving, 2000);
    QTest::qWait(100);
    QVERIFY(client.latest().positionCounts.rollMdeg > -89000);

    expectOk(client.ping(), pc::CommandType::Ping);
    expectOk(client.disable(), pc::CommandType::Disable);
    QTRY_VERIFY_WITH_TIMEOUT(!client.latest().flags.enabled, 2000);
    QVERIFY(client.latest().flags.homed); // DISABLE keeps homing

    const PicoLinkStats st = client.latest().stats;
    QVERIFY(st.commandsOk >= 7);
    QVERIFY(st.commandsSent > st.commandsOk - 1);
    QVERIFY(st.rttLastMs > 0.0 && st.rttMeanMs > 0.0 && st.rttMaxMs >= st.rttMeanMs);
    QVERIFY(st.rttMaxMs < 100.0);
    QCOMPARE(st.timeouts, std::uint64_t(0));
    qInfo("RTT last %.3f mean %.3f max %.3f ms, %llu commands", st.rttLastMs, st.rttMeanMs, st.rttMaxMs,
          static_cast<unsigned long long>(st.commandsSent));

    client.shutdown();
    QCOMPARE(client.latest().linkState, PicoLinkState::Disconnected);
    QTRY_VERIFY_WITH_TIMEOUT(!m_sim->state().sessionOpen, 2000);
    QVERIFY(!(m_sim->state().flags & pc::kFlagEnabled));
    QVERIFY(!client.enable()); // refused at once: not connected
}

void TestPicoClient::setOutOfRangeRefusedBeforeSending()
{
    PicoClient client(settingsFor(m_sim->port()));
    QVERIFY(startClient(client));
    QVERIFY(client.enable());
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().flags.enabled, 2000);
    QTRY_COMPARE_WITH_TIMEOUT(m_outcomes.size(), std::size_t(1), 2000); // ENABLE answered

    const auto a = client.set(sc::core::WristPose{181 * kDeg, 0, 0, 0});
    const auto b = client.set(sc::core::WristPose{0, -91 * kDeg, 0, 0});
    const auto c = client.set(sc::core::WristPose{0, 0, 0, 1.01});
    const auto d = client.set(sc::core::WristPose{std::nan(""), 0, 0, 0});
    const auto e = client.setCounts(sc::core::WristCounts{0, 0, 90001, 0});
    const auto f = client.setCounts(sc::core::WristCounts{0, 0, 0, -1});
    for (const auto &r : {a, b, c, d, e, f}) {
        QVERIFY(!r.accepted());
        QCOMPARE(r.seq, 0u);
        QVERIFY(!r.error.isEmpty());
    }
    // Nothing was sent for them: no outcome besides ENABLE's ever arrives.
    QTest::qWait(200);
    QCOMPARE(m_outcomes.size(), std::size_t(1));
    // The edges are accepted.
    QVERIFY(client.setCounts(sc::core::WristCounts{180000, -90000, 90000, 1000}));
}

void TestPicoClient::rawErrorCodes()
{
    RawSession s;
    QVERIFY(s.open(m_sim->port()));
    s.send("PING 1\n");
    QCOMPARE(s.answer(), std::string("ERR 0 STATE hello first"));
    s.send("HELLO 1 raw bad+token\n");
    QCOMPARE(s.answer().rfind("ERR 0 SYNTAX", 0), 0u);
    s.send("HELLO 2 raw test-token\n");
    QCOMPARE(s.answer(), std::string("ERR 0 VERSION unsupported"));
    QVERIFY(s.waitClosed(2000));

    RawSession a;
    QVERIFY(a.open(m_sim->port()));
    a.send("HELLO 1 raw wrong-token\n");
    QCOMPARE(a.answer(), std::string("ERR 0 AUTH bad token"));
    QVERIFY(a.waitClosed(2000));

    RawSession r;
    QVERIFY(r.open(m_sim->port()));
    r.send("HELLO 1 raw test-token\n");
    QCOMPARE(r.answer(), std::string("HELLO 1 pico-sim 1.0.0 4"));
    r.send("PING 5\n");
    QCOMPARE(r.answer(), std::string("OK 5"));
    r.send("PING 5\n");
    QCOMPARE(r.answer().rfind("ERR 5 SEQ", 0), 0u);
    r.send("PING 4\n");
    QCOMPARE(r.answer().rfind("ERR 4 SEQ", 0), 0u);
    r.send("SET 6 180001 0 0 0\n");
    QCOMPARE(r.answer().rfind("ERR 6 RANGE", 0), 0u);
    r.send("SET 6 0 0 0 0\n"); // 6 became the last seen although answered ERR
    QCOMPARE(r.answer().rfind("ERR 6 SEQ", 0), 0u);
    r.send("SET 7 0 0 0\n");
    QCOMPARE(r.answer().rfind("ERR 7 SYNTAX", 0), 0u);
    r.send("FLY 8\n");
    QCOMPARE(r.answer().rfind("ERR 8 UNKNOWN", 0), 0u);
    r.send("SET 9 0 0 0 0\n");
    QCOMPARE(r.answer(), std::string("ERR 9 STATE not enabled"));
    r.send("PING 10\x01\n");
    QCOMPARE(r.answer().rfind("ERR 0 SYNTAX", 0), 0u);
    r.send(QByteArray(300, 'X') + "\n");
    QCOMPARE(r.answer().rfind("ERR 0 SYNTAX", 0), 0u);
    r.send("HELLO 1 raw test-token\n");
    QCOMPARE(r.answer().rfind("ERR 0 STATE", 0), 0u);
    r.send("PING 11\r\n"); // the session survived all of it; \r\n accepted
    QCOMPARE(r.answer(), std::string("OK 11"));
    r.send("ENABLE 12\nSET 13 0 0 0 0\nHOME 14\nDISABLE 15\nHOME 16\n");
    QCOMPARE(r.answer(), std::string("OK 12"));
    QCOMPARE(r.answer(), std::string("ERR 13 STATE not homed"));
    QCOMPARE(r.answer(), std::string("OK 14"));
    QCOMPARE(r.answer(), std::string("OK 15"));
    QCOMPARE(r.answer(), std::string("ERR 16 STATE not enabled"));
    r.send("STOP 4294967295\n");
    QCOMPARE(r.answer(), std::string("OK 4294967295"));
    QVERIFY(r.connected());
}

void TestPicoClient::fifthUnansweredIsBusy()
{
    RawSession r;
    QVERIFY(r.open(m_sim->port()));
    r.send("HELLO 1 raw test-token\n");
    QCOMPARE(r.answer(), std::string("HELLO 1 pico-sim 1.0.0 4"));
    m_sim->setAnswerDelay(200);
    QTest::qWait(50);
    QElapsedTimer t;
    t.start();
    r.send("PING 1\nPING 2\nPING 3\nPING 4\nPING 5\n");
    QCOMPARE(r.answer(3000), std::string("OK 1"));
    QVERIFY(t.elapsed() >= 150); // held by the delay fault
    QCOMPARE(r.answer(), std::string("OK 2"));
    QCOMPARE(r.answer(), std::string("OK 3"));
    QCOMPARE(r.answer(), std::string("OK 4"));
    QCOMPARE(r.answer(), std::string("ERR 5 BUSY too many unanswered commands"));
    m_sim->setAnswerDelay(0);
    r.send("PING 6\n");
    QCOMPARE(r.answer(), std::string("OK 6"));
}

void TestPicoClient::secondConnectionGetsBusy()
{
    PicoClient client(settingsFor(m_sim->port()));
    QVERIFY(startClient(client));
    RawSession second;
    QVERIFY(second.open(m_sim->port()));
    QCOMPARE(second.answer(), std::string("ERR 0 BUSY another console is connected"));
    QVERIFY(second.waitClosed(2000));

    PicoClient other(settingsFor(m_sim->port()));
    QSignalSpy lost(&other, &PicoClient::linkStateChanged);
    QVERIFY(other.start());
    QTRY_VERIFY_WITH_TIMEOUT(spyHas(lost, PicoLinkState::Lost, PicoLinkReason::Busy), 3000);
    QVERIFY(client.latest().authenticated); // the first session is untouched
    QVERIFY(m_sim->state().busyRejected >= 2);
}

void TestPicoClient::wrongTokenGetsAuth()
{
    PicoClient client(settingsFor(m_sim->port(), QStringLiteral("not-the-token")));
    QSignalSpy errors(&client, &PicoClient::errorOccurred);
    QVERIFY(client.start());
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().linkReason == PicoLinkReason::Auth, 3000);
    QCOMPARE(client.latest().linkState, PicoLinkState::Lost);
    QVERIFY(!client.latest().authenticated);
    QVERIFY(errors.count() >= 1);
    QVERIFY(!client.enable());

    PicoClient badSettings(settingsFor(m_sim->port(), QStringLiteral("has space")));
    QString why;
    QVERIFY(!badSettings.start(&why));
    QVERIFY(why.contains(QStringLiteral("token")));
}

void TestPicoClient::watchdogStopsMotors()
{
    RawSession r;
    QVERIFY(r.open(m_sim->port()));
    r.send("HELLO 1 raw test-token\n");
    QCOMPARE(r.answer(), std::string("HELLO 1 pico-sim 1.0.0 4"));
    std::uint32_t seq = 1;
    auto ok = [&](const QByteArray &cmd) {
        const std::uint32_t n = seq++;
        r.send(cmd + ' ' + QByteArray::number(n) + '\n');
        return r.answerFor(n) == "OK " + std::to_string(n);
    };
    QVERIFY(ok("ENABLE"));
    QVERIFY(ok("HOME"));
    // Keep the watchdog fed while homing.
    QElapsedTimer t;
    t.start();
    bool homed = false;
    while (!homed && t.elapsed() < 3000) {
        QVERIFY(ok("PING"));
        homed = r.statWhere([](const pc::Stat &s) { return (s.flags & pc::kFlagHomed) != 0; }, 50).has_value();
    }
    QVERIFY(homed);
    const std::uint32_t setSeq = seq++;
    r.send("SET " + QByteArray::number(setSeq) + " 170000 0 0 0\n");
    QCOMPARE(r.answerFor(setSeq), "OK " + std::to_string(setSeq));
    QElapsedTimer sinceOk;
    sinceOk.start();
    // From now on only lines answered ERR: the session stays open, the watchdog is not fed.
    std::optional<pc::Stat> tripped;
    while (!tripped && sinceOk.elapsed() < 900) {
        r.send("NOPE " + QByteArray::number(seq++) + '\n');
        tripped = r.statWhere([](const pc::Stat &s) { return (s.flags & pc::kFlagWatchdog) != 0; }, 50);
    }
    const qint64 elapsed = sinceOk.elapsed();
    QVERIFY2(tripped, "watchdog did not trip");
    QVERIFY2(elapsed >= 240, qPrintable(QStringLiteral("tripped after %1 ms").arg(elapsed)));
    QVERIFY(tripped->flags & pc::kFlagFault);
    qInfo("watchdog tripped %lld ms after the last OK", static_cast<long long>(elapsed));
    // Motors stopped short of the target and hold.
    const auto later = r.statWhere([](const pc::Stat &s) { return (s.flags & pc::kFlagMoving) == 0; }, 500);
    QVERIFY(later);
    QVERIFY(later->position.rollMdeg < 60000); // 90°/s for ~0.25 s ≈ 22500 mdeg
    QTest::qWait(100);
    const auto st = m_sim->state();
    QCOMPARE(st.target[0], st.position[0]);
    QVERIFY(st.watchdogTrips >= 1);
    // SET now refused (fault) until DISABLE clears it.
    const std::uint32_t s2 = seq++;
    r.send("SET " + QByteArray::number(s2) + " 0 0 0 0\n");
    QCOMPARE(r.answerFor(s2).rfind("ERR " + std::to_string(s2) + " STATE", 0), 0u);
    QVERIFY(ok("DISABLE"));
    QVERIFY(r.statWhere([](const pc::Stat &s) { return (s.flags & (pc::kFlagFault | pc::kFlagWatchdog)) == 0; }, 1000));
}

void TestPicoClient::silentSessionClosed()
{
    RawSession r;
    QVERIFY(r.open(m_sim->port()));
    r.send("HELLO 1 raw test-token\n");
    QCOMPARE(r.answer(), std::string("HELLO 1 pico-sim 1.0.0 4"));
    r.send("ENABLE 1\n");
    QCOMPARE(r.answer(), std::string("OK 1"));
    QElapsedTimer t;
    t.start();
    QVERIFY(r.waitClosed(4000));
    const qint64 elapsed = t.elapsed();
    QVERIFY2(elapsed >= 950, qPrintable(QStringLiteral("closed after %1 ms").arg(elapsed)));
    qInfo("silent session closed after %lld ms", static_cast<long long>(elapsed));
    QTRY_VERIFY_WITH_TIMEOUT(!m_sim->state().sessionOpen, 1000);
    QVERIFY(!(m_sim->state().flags & pc::kFlagEnabled)); // motors stopped and unpowered
    QVERIFY(m_sim->state().silentCloses >= 1);
    // The Pico is free again.
    RawSession next;
    QVERIFY(next.open(m_sim->port()));
    next.send("HELLO 1 raw test-token\n");
    QCOMPARE(next.answer(), std::string("HELLO 1 pico-sim 1.0.0 4"));
}

void TestPicoClient::telemetryAt50Hz()
{
    PicoClient client(settingsFor(m_sim->port()));
    QVERIFY(startClient(client));
    std::atomic<int> count{0};
    std::uint64_t lastT = 0;
    bool monotonic = true;
    connect(&client, &PicoClient::snapshotUpdated, this, [&](const PicoSnapshot &s) {
        ++count;
        monotonic = monotonic && s.tMs >= lastT;
        lastT = s.tMs;
    });
    QTest::qWait(300);
    const int start = count.load();
    QElapsedTimer t;
    t.start();
    QTest::qWait(2500);
    const double hz = (count.load() - start) / (t.elapsed() / 1000.0);
    qInfo("telemetry %.2f Hz measured by the test, %.2f Hz by the client", hz, client.latest().stats.telemetryHz);
    QVERIFY2(hz > 45.0 && hz < 55.0, qPrintable(QString::number(hz)));
    QVERIFY(client.latest().stats.telemetryHz > 45.0 && client.latest().stats.telemetryHz < 55.0);
    QVERIFY(monotonic);
    QVERIFY(!client.latest().telemetryStale);

    // Stalled telemetry is noticed (stale), the link itself stays up (PINGs answered).
    m_sim->setTelemetryStalled(true);
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().telemetryStale, 2000);
    QTest::qWait(300);
    QVERIFY(client.latest().authenticated);
    m_sim->setTelemetryStalled(false);
    QTRY_VERIFY_WITH_TIMEOUT(!client.latest().telemetryStale, 2000);
}

void TestPicoClient::reconnectAfterDrop()
{
    PicoClient client(settingsFor(m_sim->port()));
    QVERIFY(startClient(client));
    QSignalSpy states(&client, &PicoClient::linkStateChanged);
    QVERIFY(client.enable());
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().flags.enabled, 2000);
    m_sim->dropConnection();
    QTRY_VERIFY_WITH_TIMEOUT(spyHas(states, PicoLinkState::Lost, PicoLinkReason::Closed), 2000);
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().authenticated, 5000);
    const PicoSnapshot s = client.latest();
    QVERIFY(s.stats.reconnects >= 1);
    QCOMPARE(s.stats.sessions, std::uint64_t(2));
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().hasTelemetry, 1000);
    QVERIFY(!client.latest().flags.enabled); // the Pico stopped and unpowered on the drop

    // drop-after: scheduled drop, again followed by a reconnect.
    m_sim->dropConnectionAfter(100);
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().stats.sessions >= 3, 5000);
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().authenticated, 5000);
}

void TestPicoClient::overcurrentInjection()
{
    PicoClient client(settingsFor(m_sim->port()));
    QVERIFY(startClient(client));
    QVERIFY(client.enable());
    QVERIFY(client.home());
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().flags.homed, 3000);
    m_sim->injectOvercurrent(pc::kAxisPitch);
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().flags.overcurrent, 2000);
    PicoSnapshot s = client.latest();
    QVERIFY(s.flags.fault);
    QVERIFY(s.axisFaults.pitch);
    QVERIFY(!s.axisFaults.roll && !s.axisFaults.yaw && !s.axisFaults.grip);
    QCOMPARE(s.axisFaultBits, std::uint8_t(0x2));
    auto t = client.set(sc::core::WristPose{0.1, 0, 0, 0});
    QCOMPARE(waitOutcome(t.seq)->result, PicoResult::State);
    QVERIFY(client.disable());
    QTRY_VERIFY_WITH_TIMEOUT(!client.latest().flags.fault, 2000);
    QCOMPARE(client.latest().axisFaultBits, std::uint8_t(0));
    QVERIFY(client.latest().flags.homed);
    QVERIFY(client.enable());
    t = client.set(sc::core::WristPose{0.1, 0, 0, 0});
    QCOMPARE(waitOutcome(t.seq)->result, PicoResult::Ok);
}

void TestPicoClient::gripForceLimit()
{
    PicoClient client(settingsFor(m_sim->port()));
    QVERIFY(startClient(client));
    QVERIFY(client.enable());
    QVERIFY(client.home());
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().flags.homed && !client.latest().flags.homing, 3000);
    const int idle = client.latest().currentMa[3];
    QVERIFY(client.set(sc::core::WristPose{0, 0, 0, 1.0}));
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().flags.gripForceLimited, 3000);
    const PicoSnapshot s = client.latest();
    QVERIFY(!s.flags.fault);
    QVERIFY(s.positionCounts.gripPermille < 1000); // the jaws hold on the object
    QVERIFY(s.currentMa[3] > idle);
    QCOMPARE(s.currentMa[3], m_sim->options().gripForceLimitMa);
    QVERIFY(client.set(sc::core::WristPose{0, 0, 0, 0.0}));
    QTRY_VERIFY_WITH_TIMEOUT(!client.latest().flags.gripForceLimited && client.latest().positionCounts.gripPermille == 0, 3000);
}

void TestPicoClient::delayedAnswersTimeOut()
{
    PicoClient client(settingsFor(m_sim->port())); // commandTimeoutMs = 100
    QVERIFY(startClient(client));
    QSignalSpy errors(&client, &PicoClient::errorOccurred);
    QSignalSpy states(&client, &PicoClient::linkStateChanged);
    m_sim->setAnswerDelay(300);
    const auto t = client.enable();
    QVERIFY(t);
    QTRY_VERIFY_WITH_TIMEOUT(spyHas(states, PicoLinkState::Lost, PicoLinkReason::Timeout), 2000);
    const auto o = waitOutcome(t.seq);
    QVERIFY(o);
    QVERIFY(o->result == PicoResult::Timeout || o->result == PicoResult::LinkLost);
    QVERIFY(client.latest().stats.timeouts >= 1);
    QVERIFY(errors.count() >= 1);
    m_sim->setAnswerDelay(0);
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().authenticated, 8000);
}

void TestPicoClient::commandsFromOtherThreads()
{
    PicoClient client(settingsFor(m_sim->port()));
    QVERIFY(startClient(client));
    QVERIFY(client.enable());
    QVERIFY(client.home());
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().flags.homed && !client.latest().flags.homing, 3000);
    std::atomic<int> accepted{0};
    auto loop = [&](double sign) {
        for (int i = 0; i < 100; ++i) {
            if (client.set(sc::core::WristPose{sign * 0.001 * i, 0, 0, 0.5}))
                ++accepted;
            (void)client.latest();
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
    };
    std::thread a(loop, 1.0), b(loop, -1.0);
    a.join();
    b.join();
    QTRY_VERIFY_WITH_TIMEOUT(client.latest().stats.commandsOk + client.latest().stats.commandsErr >= std::uint64_t(accepted.load()), 3000);
    QTest::qWait(100);
    int seqErrors = 0;
    int oks = 0;
    for (const auto &[seq, o] : m_outcomes) {
        seqErrors += o.result == PicoResult::Seq;
        oks += o.result == PicoResult::Ok && o.type == pc::CommandType::Set;
    }
    qInfo("%d of 200 SETs from two threads accepted, %d answered OK", accepted.load(), oks);
    QCOMPARE(seqErrors, 0);
    QVERIFY(accepted.load() > 20);
    QCOMPARE(oks, accepted.load());
    QVERIFY(client.latest().authenticated);
}

// ICD-PICO allows 4 unanswered commands and answers a fifth ERR BUSY. The client keeps the
// fourth slot for STOP: with the window full of ordinary commands (the Pico answering slowly),
// a further command is refused by the client, and STOP is still sent and answered OK.
void TestPicoClient::stopHasItsOwnLane()
{
    PicoClient client(settingsFor(m_sim->port())); // commandTimeoutMs = 100
    QVERIFY(startClient(client));
    m_sim->setAnswerDelay(60);
    QTest::qWait(30);
    int accepted = 0;
    PicoCommandTicket refused;
    for (int i = 0; i < 10; ++i) {
        const PicoCommandTicket t = client.ping();
        if (!t) {
            refused = t;
            break;
        }
        ++accepted;
    }
    QVERIFY2(!refused.error.isEmpty(), "the window never filled");
    QVERIFY2(refused.error.contains(QStringLiteral("3 commands already unanswered")), qPrintable(refused.error));
    QVERIFY(accepted <= PicoClient::kMaxOutstandingNonStop);
    const PicoCommandTicket stop = client.stop();
    QVERIFY2(stop, qPrintable(stop.error));
    const auto o = waitOutcome(stop.seq);
    QVERIFY(o);
    QVERIFY(o->type == pc::CommandType::Stop);
    QCOMPARE(o->result, PicoResult::Ok);
    QVERIFY(client.latest().authenticated);
    m_sim->setAnswerDelay(0);
}

QTEST_GUILESS_MAIN(TestPicoClient)
#include "tst_pico_client.moc"
