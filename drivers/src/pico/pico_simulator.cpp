// PicoSimulator: the simulated instrument controller, a real TCP server speaking ICD-PICO v1.
#include "sc/drivers/pico_simulator.h"

#include <QHostAddress>
#include <QMutex>
#include <QMutexLocker>
#include <QPointer>
#include <QTcpServer>
#include <QTcpSocket>
#include <QThread>
#include <QTimer>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <optional>
#include <thread>
#include <utility>

namespace sc::drivers {

namespace {

using Clock = std::chrono::steady_clock;
using Ms = std::chrono::milliseconds;

constexpr int kTickMs = 5; // motor model, watchdog, STAT and delayed-answer resolution

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

} // namespace

struct PicoSimulator::Shared {
    mutable QMutex mutex;
    PicoSimulatorOptions options;
    PicoSimulatorState state;
    quint16 port = 0;
    bool running = false;
};

/// Lives on the simulator's thread: the server, the session and the motor model.
class PicoSimulator::Server final : public QObject {
public:
    Server(PicoSimulator *owner, std::shared_ptr<Shared> shared)
        : m_owner(owner), m_shared(std::move(shared)), m_bootTime(Clock::now())
    {
        m_opt = m_shared->options;
    }

    bool listen(QString *error);
    void close();
    void destroyObjects();

    // Fault injection (called on this thread).
    void injectOvercurrent(int axis) { m_overcurrentArmed[std::size_t(axis)] = true; log(QStringLiteral("fault injected: overcurrent on axis %1").arg(axis)); }
    void setTelemetryStalled(bool on) { m_statStalled = on; log(on ? QStringLiteral("fault injected: telemetry stalled") : QStringLiteral("telemetry resumed")); }
    void dropNow() { if (m_session) closeSession(QStringLiteral("connection dropped (fault injection)"), true); }
    /// A power loss: the session ends, the drivers are unpowered and homing is lost (ICD: homing
    /// is lost only when the Pico itself loses power); the next session starts unhomed.
    void powerCycle()
    {
        if (m_session)
            closeSession(QStringLiteral("power lost (fault injection)"), true);
        m_enabled = m_homed = m_homing = false;
        m_fault = m_watchdog = m_overcurrent = m_gripLimited = false;
        m_axisFaults = 0;
        m_target = {};
        log(QStringLiteral("fault injected: power cycle, homing lost"));
    }
    void dropAfter(int ms)
    {
        m_dropAfterMs = ms;
        if (m_authenticated)
            m_dropAt = Clock::now() + Ms(ms);
        log(QStringLiteral("fault injected: drop the connection %1 ms into the session").arg(ms));
    }
    void setWatchdogEnabled(bool on) { m_watchdogEnabled = on; log(QStringLiteral("defect injected: watchdog %1").arg(on ? "on" : "off")); }
    void setRefuseSets(bool on) { m_refuseSets = on; log(QStringLiteral("fault injected: SET answered ERR STATE: %1").arg(on ? "on" : "off")); }
    void setDelay(int ms) { m_answerDelayMs = std::max(0, ms); log(QStringLiteral("answer delay %1 ms").arg(m_answerDelayMs)); }
    void stallOnce(int ms) { m_stallNextMs = std::clamp(ms, 0, 1000); log(QStringLiteral("fault injected: one %1 ms stall at the next command").arg(m_stallNextMs)); }
    void clearInjections()
    {
        m_overcurrentArmed = {};
        m_refuseSets = false;
        m_statStalled = false;
        m_dropAfterMs.reset();
        m_dropAt.reset();
        m_answerDelayMs = 0;
        m_stallNextMs = 0;
        log(QStringLiteral("injected faults cleared"));
    }

private:
    struct Pending {
        Clock::time_point release;
        std::string line;
        bool ok = false;          // an OK (feeds the watchdog when sent)
        bool closeAfter = false;  // AUTH / VERSION: close once sent
    };

    void onNewConnection();
    void onReadyRead();
    void handleLine(const pico::LineSplitter::Item &item, Clock::time_point now);
    void handleBeforeHello(const std::string &line, Clock::time_point now);
    void handleCommand(const pico::Command &cmd, Clock::time_point now);
    std::optional<pico::Err> execute(const pico::Command &cmd, Clock::time_point now);
    void answer(std::string line, bool ok, bool closeAfter, Clock::time_point now);
    void sendAnswer(const Pending &p);
    void tick();
    void stepMotors(Clock::time_point now, double dt);
    void stopMotors();
    void latchFault(std::uint8_t extraFlags, std::uint8_t axisBits);
    void closeSession(const QString &reason, bool abort);
    std::uint8_t flags() const;
    void publish();
    void log(const QString &text) { emit m_owner->logMessage(text); }

    PicoSimulator *m_owner;
    std::shared_ptr<Shared> m_shared;
    PicoSimulatorOptions m_opt;
    QTcpServer *m_server = nullptr;
    QTimer *m_tick = nullptr;
    QPointer<QTcpSocket> m_session;
    pico::LineSplitter m_splitter;
    Clock::time_point m_bootTime;
    Clock::time_point m_lastTick{};

    // Session
    bool m_authenticated = false;
    std::uint32_t m_lastSeq = 0;
    Clock::time_point m_lastLine{};
    Clock::time_point m_lastOk{};
    Clock::time_point m_nextStat{};
    std::deque<Pending> m_pending;

    // Instrument
    bool m_enabled = false;
    bool m_homed = false;
    bool m_homing = false;
    bool m_moving = false;
    bool m_fault = false;
    bool m_watchdog = false;
    bool m_overcurrent = false;
    bool m_gripLimited = false;
    std::uint8_t m_axisFaults = 0;
    Clock::time_point m_homingEnd{};
    std::array<double, 4> m_pos{};
    std::array<double, 4> m_target{};
    std::array<double, 4> m_current{};
    std::array<std::optional<Clock::time_point>, 4> m_overSince{};

    // Injections
    std::array<bool, 4> m_overcurrentArmed{};
    bool m_refuseSets = false;
    bool m_watchdogEnabled = true; ///< false: a defective firmware (self-test fault injection)
    bool m_statStalled = false;
    std::optional<int> m_dropAfterMs;
    std::optional<Clock::time_point> m_dropAt;
    int m_answerDelayMs = 0;
    int m_stallNextMs = 0;

    // Counters
    std::uint64_t m_sessions = 0, m_busyRejected = 0, m_commands = 0, m_statSent = 0, m_statDropped = 0,
                  m_watchdogTrips = 0, m_silentCloses = 0, m_stops = 0;
    Clock::time_point m_lastStopAt{};
};

bool PicoSimulator::Server::listen(QString *error)
{
    QHostAddress address;
    if (!address.setAddress(m_opt.bindAddress)) {
        if (error)
            *error = QStringLiteral("bad bind address '%1'").arg(m_opt.bindAddress);
        return false;
    }
    if (!m_server) {
        m_server = new QTcpServer(this);
        connect(m_server, &QTcpServer::newConnection, this, &Server::onNewConnection);
        m_tick = new QTimer(this);
        m_tick->setTimerType(Qt::PreciseTimer);
        m_tick->setInterval(kTickMs);
        connect(m_tick, &QTimer::timeout, this, &Server::tick);
    }
    m_server->setMaxPendingConnections(4);
    if (!m_server->listen(address, m_opt.port)) {
        if (error)
            *error = QStringLiteral("cannot listen on %1:%2: %3").arg(m_opt.bindAddress).arg(m_opt.port).arg(m_server->errorString());
        return false;
    }
    m_lastTick = Clock::now();
    m_tick->start();
    {
        QMutexLocker lock(&m_shared->mutex);
        m_shared->port = m_server->serverPort();
        m_shared->running = true;
    }
    log(QStringLiteral("simulated Pico listening on %1:%2").arg(m_opt.bindAddress).arg(m_server->serverPort()));
    publish();
    return true;
}

void PicoSimulator::Server::close()
{
    if (m_session)
        closeSession(QStringLiteral("simulator stopped"), false);
    if (m_server && m_server->isListening()) {
        m_server->close();
        log(QStringLiteral("simulated Pico stopped"));
    }
    if (m_tick)
        m_tick->stop();
    {
        QMutexLocker lock(&m_shared->mutex);
        m_shared->port = 0;
        m_shared->running = false;
    }
    publish();
}

void PicoSimulator::Server::destroyObjects()
{
    if (m_session)
        delete m_session.data();
    delete m_server;
    m_server = nullptr;
    delete m_tick;
    m_tick = nullptr;
}

void PicoSimulator::Server::onNewConnection()
{
    while (QTcpSocket *socket = m_server->nextPendingConnection()) {
        socket->setSocketOption(QAbstractSocket::LowDelayOption, 1);
        const QString peer = QStringLiteral("%1:%2").arg(socket->peerAddress().toString()).arg(socket->peerPort());
        if (m_session) {
            ++m_busyRejected;
            log(QStringLiteral("connection from %1 refused: BUSY").arg(peer));
            connect(socket, &QTcpSocket::disconnected, socket, &QObject::deleteLater);
            socket->write(pico::format(pico::Err{0, pico::ErrorCode::Busy, "another console is connected"}).c_str());
            socket->disconnectFromHost();
            continue;
        }
        m_session = socket;
        m_splitter.reset();
        m_authenticated = false;
        m_lastSeq = 0;
        m_pending.clear();
        m_lastLine = Clock::now();
        ++m_sessions;
        connect(socket, &QTcpSocket::readyRead, this, &Server::onReadyRead);
        connect(socket, &QTcpSocket::disconnected, this, [this, socket] {
            if (m_session == socket)
                closeSession(QStringLiteral("console disconnected"), false);
            socket->deleteLater();
        });
        log(QStringLiteral("session opened by %1").arg(peer));
        emit m_owner->sessionOpened(peer);
        publish();
    }
}

void PicoSimulator::Server::onReadyRead()
{
    if (!m_session)
        return;
    QPointer<QTcpSocket> session = m_session;
    const QByteArray bytes = session->readAll();
    if (m_authenticated && m_stallNextMs > 0) {
        // The host takes this thread's CPU away with a command waiting: nothing runs meanwhile,
        // neither the answer nor STAT (a sleep of the thread, not a delayed answer).
        std::this_thread::sleep_for(Ms(std::exchange(m_stallNextMs, 0)));
    }
    m_splitter.feed(std::string_view(bytes.constData(), static_cast<std::size_t>(bytes.size())));
    const auto now = Clock::now();
    while (auto item = m_splitter.next()) {
        handleLine(*item, now);
        if (m_session != session)
            return; // closed while answering (AUTH, VERSION)
    }
    publish();
}

void PicoSimulator::Server::handleLine(const pico::LineSplitter::Item &item, Clock::time_point now)
{
    m_lastLine = now;
    if (item.overlong) {
        answer(pico::format(pico::Err{0, pico::ErrorCode::Syntax, "line longer than 160 bytes"}), false, false, now);
        return;
    }
    if (!m_authenticated) {
        handleBeforeHello(item.line, now);
        return;
    }
    const pico::ConsoleLine parsed = pico::parseConsoleLine(item.line);
    if (std::holds_alternative<pico::ConsoleHello>(parsed)) {
        answer(pico::format(pico::Err{0, pico::ErrorCode::State, "session already open"}), false, false, now);
        return;
    }
    if (const auto *e = std::get_if<pico::ParseError>(&parsed)) {
        ++m_commands;
        if (e->seq != 0) {
            // A readable seq: checked and remembered like any command's (ICD: "any command with
            // a well-formed, greater seq becomes the last one seen").
            if (e->seq <= m_lastSeq) {
                answer(pico::format(pico::Err{e->seq, pico::ErrorCode::Seq, "sequence number not increasing"}), false, false, now);
                return;
            }
            m_lastSeq = e->seq;
        }
        answer(pico::format(pico::Err{e->seq, e->code, e->text}), false, false, now);
        return;
    }
    handleCommand(std::get<pico::Command>(parsed), now);
}

void PicoSimulator::Server::handleBeforeHello(const std::string &line, Clock::time_point now)
{
    const bool isHello = line.rfind("HELLO", 0) == 0 && (line.size() == 5 || line[5] == ' ' || line[5] == '\r');
    const pico::ConsoleLine parsed = pico::parseConsoleLine(line);
    const auto *e = std::get_if<pico::ParseError>(&parsed);
    if (!isHello) {
        const bool unreadable = e && e->code == pico::ErrorCode::Syntax && e->text == "byte outside printable ASCII";
        answer(pico::format(pico::Err{0, unreadable ? pico::ErrorCode::Syntax : pico::ErrorCode::State,
                                      unreadable ? "byte outside printable ASCII" : "hello first"}),
               false, false, now);
        return;
    }
    if (e) {
        if (e->code == pico::ErrorCode::Version) {
            log(QStringLiteral("HELLO refused: unsupported version"));
            answer(pico::format(pico::Err{0, pico::ErrorCode::Version, "unsupported"}), false, true, now);
        } else {
            answer(pico::format(pico::Err{0, e->code, e->text}), false, false, now);
        }
        return;
    }
    const auto &hello = std::get<pico::ConsoleHello>(parsed);
    if (QString::fromStdString(hello.token) != m_opt.token) {
        log(QStringLiteral("HELLO from '%1' refused: bad token").arg(QString::fromStdString(hello.clientName)));
        answer(pico::format(pico::Err{0, pico::ErrorCode::Auth, "bad token"}), false, true, now);
        return;
    }
    m_authenticated = true;
    m_nextStat = now;
    if (m_dropAfterMs)
        m_dropAt = now + Ms(*m_dropAfterMs);
    log(QStringLiteral("HELLO from '%1' accepted").arg(QString::fromStdString(hello.clientName)));
    answer(pico::format(pico::PicoHello{pico::kProtocolVersion, m_opt.firmwareName.toStdString(),
                                        m_opt.firmwareVersion.toStdString(), pico::kAxisCount}),
           false, false, now);
}

void PicoSimulator::Server::handleCommand(const pico::Command &cmd, Clock::time_point now)
{
    ++m_commands;
    if (cmd.seq <= m_lastSeq) {
        answer(pico::format(pico::Err{cmd.seq, pico::ErrorCode::Seq,
                                      "sequence number not increasing (last " + std::to_string(m_lastSeq) + ")"}),
               false, false, now);
        return;
    }
    m_lastSeq = cmd.seq;
    // "Unanswered" = received, answer not yet sent. Answers go out at once unless the delay fault
    // holds them, so a fifth command finds 4 held answers only while that fault is active.
    if (m_pending.size() >= 4) {
        answer(pico::format(pico::Err{cmd.seq, pico::ErrorCode::Busy, "too many unanswered commands"}), false, false, now);
        return;
    }
    if (auto err = execute(cmd, now))
        answer(pico::format(*err), false, false, now);
    else
        answer(pico::format(pico::Ok{cmd.seq}), true, false, now);
}

std::optional<pico::Err> PicoSimulator::Server::execute(const pico::Command &cmd, Clock::time_point now)
{
    auto refuse = [&](const char *why) {
        log(QStringLiteral("%1 %2 refused: %3").arg(QString::fromLatin1(pico::toString(cmd.type))).arg(cmd.seq).arg(QString::fromLatin1(why)));
        return std::optional<pico::Err>(pico::Err{cmd.seq, pico::ErrorCode::State, why});
    };
    switch (cmd.type) {
    case pico::CommandType::Enable:
        if (!m_enabled) {
            log(QStringLiteral("motor drivers powered"));
            m_lastOk = now; // the watchdog counts from here
        }
        m_enabled = true;
        return std::nullopt;
    case pico::CommandType::Disable:
        stopMotors();
        m_enabled = false;
        m_fault = m_watchdog = m_overcurrent = m_gripLimited = false;
        m_axisFaults = 0;
        m_overSince = {};
        log(QStringLiteral("motor drivers unpowered, faults cleared"));
        return std::nullopt;
    case pico::CommandType::Home:
        if (!m_enabled)
            return refuse("not enabled");
        if (m_fault)
            return refuse("fault: DISABLE then ENABLE");
        m_homing = true;
        m_homed = false;
        m_homingEnd = now + Ms(m_opt.homingMs);
        m_target = {};
        return std::nullopt;
    case pico::CommandType::Set:
        if (!m_enabled)
            return refuse("not enabled");
        if (m_fault)
            return refuse("fault: DISABLE then ENABLE");
        if (!m_homed || m_homing)
            return refuse("not homed");
        if (m_refuseSets)
            return refuse("targets refused (fault injection)");
        m_target = {double(cmd.target.rollMdeg), double(cmd.target.pitchMdeg), double(cmd.target.yawMdeg),
                    double(cmd.target.gripPermille)};
        return std::nullopt;
    case pico::CommandType::Stop:
        stopMotors();
        ++m_stops;
        m_lastStopAt = now;
        return std::nullopt;
    case pico::CommandType::Ping:
        return std::nullopt;
    }
    return std::nullopt;
}

void PicoSimulator::Server::answer(std::string line, bool ok, bool closeAfter, Clock::time_point now)
{
    Pending p{now + Ms(m_answerDelayMs), std::move(line), ok, closeAfter};
    if (!m_pending.empty())
        p.release = std::max(p.release, m_pending.back().release); // answers stay in order
    if (m_answerDelayMs == 0 && m_pending.empty())
        sendAnswer(p);
    else
        m_pending.push_back(std::move(p));
}

void PicoSimulator::Server::sendAnswer(const Pending &p)
{
    if (!m_session)
        return;
    m_session->write(p.line.data(), static_cast<qint64>(p.line.size()));
    m_session->flush();
    if (p.ok)
        m_lastOk = Clock::now();
    if (p.closeAfter)
        closeSession(QStringLiteral("HELLO refused"), false);
}

void PicoSimulator::Server::stopMotors()
{
    m_target = m_pos;
    m_homing = false;
}

void PicoSimulator::Server::latchFault(std::uint8_t extraFlags, std::uint8_t axisBits)
{
    stopMotors();
    m_fault = true;
    if (extraFlags & pico::kFlagWatchdog)
        m_watchdog = true;
    if (extraFlags & pico::kFlagOvercurrent)
        m_overcurrent = true;
    m_axisFaults |= axisBits;
}

void PicoSimulator::Server::stepMotors(Clock::time_point now, double dt)
{
    if (m_homing && now >= m_homingEnd) {
        m_homing = false;
        m_homed = true;
        m_pos = {};
        m_target = {};
        log(QStringLiteral("homing done"));
    }
    const double gripHold = m_opt.gripContactPermille +
                            (m_opt.gripForceLimitMa - m_opt.idleCurrentMa) / std::max(1e-6, m_opt.gripCurrentPerPermilleMa);
    bool moving = false;
    m_gripLimited = false;
    for (std::size_t i = 0; i < 4; ++i) {
        double speed = 0.0;
        if (m_enabled && !m_fault) {
            const double maxSpeed = i == pico::kAxisGrip ? m_opt.gripSpeedPermillePerS : m_opt.wristSpeedMdegPerS;
            double goal = m_target[i];
            if (i == pico::kAxisGrip && goal > gripHold && m_opt.gripContactPermille <= 1000) {
                goal = std::max(gripHold, std::min(m_pos[i], goal)); // force limit: the jaws stop on the object
                m_gripLimited = m_pos[i] >= gripHold - 0.5;
            }
            const double step = std::clamp(goal - m_pos[i], -maxSpeed * dt, maxSpeed * dt);
            m_pos[i] += step;
            speed = dt > 0 ? std::abs(step) / dt : 0.0;
            if (std::abs(m_target[i] - m_pos[i]) > 0.5 && std::abs(step) > 1e-9)
                moving = true;
        }
        double current = 0.0;
        if (m_enabled) {
            current = m_opt.idleCurrentMa + m_opt.currentPerSpeedMa * speed;
            if (i == pico::kAxisGrip && m_opt.gripContactPermille <= 1000)
                current = std::min<double>(m_opt.gripForceLimitMa,
                                           current + std::max(0.0, m_pos[i] - m_opt.gripContactPermille) * m_opt.gripCurrentPerPermilleMa);
            if (m_overcurrentArmed[i])
                current = m_opt.overcurrentLimitMa + 500.0;
        }
        m_current[i] = current;
        if (current > m_opt.overcurrentLimitMa) {
            if (!m_overSince[i])
                m_overSince[i] = now;
            else if (now - *m_overSince[i] >= Ms(m_opt.overcurrentTripMs) && !(m_axisFaults & (1u << i))) {
                latchFault(pico::kFlagOvercurrent, static_cast<std::uint8_t>(1u << i));
                m_overcurrentArmed[i] = false;
                m_overSince[i].reset();
                m_current[i] = m_opt.idleCurrentMa;
                log(QStringLiteral("overcurrent on axis %1: motors stopped").arg(i));
            }
        } else {
            m_overSince[i].reset();
        }
    }
    m_moving = moving && !m_fault;
    if (m_homing)
        m_moving = true;
}

std::uint8_t PicoSimulator::Server::flags() const
{
    std::uint8_t f = 0;
    if (m_enabled) f |= pico::kFlagEnabled;
    if (m_homed) f |= pico::kFlagHomed;
    if (m_moving) f |= pico::kFlagMoving;
    if (m_fault) f |= pico::kFlagFault;
    if (m_watchdog) f |= pico::kFlagWatchdog;
    if (m_overcurrent) f |= pico::kFlagOvercurrent;
    if (m_homing) f |= pico::kFlagHoming;
    if (m_gripLimited) f |= pico::kFlagGripForceLimited;
    return f;
}

void PicoSimulator::Server::tick()
{
    const auto now = Clock::now();
    const double dt = std::min(0.1, seconds(now - m_lastTick));
    m_lastTick = now;
    stepMotors(now, dt);

    if (m_watchdogEnabled && m_enabled && !m_watchdog && now - m_lastOk > Ms(m_opt.watchdogMs)) {
        latchFault(pico::kFlagWatchdog, 0);
        ++m_watchdogTrips;
        log(QStringLiteral("watchdog: no OK for %1 ms, motors stopped").arg(m_opt.watchdogMs));
    }

    while (!m_pending.empty() && m_pending.front().release <= now && m_session) {
        const Pending p = m_pending.front();
        m_pending.pop_front();
        sendAnswer(p);
    }

    if (m_session && now - m_lastLine > Ms(m_opt.silenceMs)) {
        ++m_silentCloses;
        closeSession(QStringLiteral("no line for %1 ms").arg(m_opt.silenceMs), false);
    }
    if (m_session && m_dropAt && now >= *m_dropAt)
        closeSession(QStringLiteral("connection dropped (fault injection drop-after)"), true);

    if (m_session && m_authenticated && now >= m_nextStat) {
        const auto period = Ms(m_opt.statPeriodMs);
        m_nextStat = (now - m_nextStat > period) ? now + period : m_nextStat + period;
        if (!m_statStalled) {
            if (m_session->bytesToWrite() > m_opt.maxPendingWriteBytes) {
                ++m_statDropped;
            } else {
                pico::Stat s;
                s.tMs = static_cast<std::uint64_t>(std::chrono::duration_cast<Ms>(now - m_bootTime).count());
                s.flags = flags();
                s.position = pico::Counts{static_cast<std::int32_t>(std::lround(m_pos[0])), static_cast<std::int32_t>(std::lround(m_pos[1])),
                                          static_cast<std::int32_t>(std::lround(m_pos[2])), static_cast<std::int32_t>(std::lround(m_pos[3]))};
                for (std::size_t i = 0; i < 4; ++i)
                    s.currentMa[i] = static_cast<std::int32_t>(std::lround(m_current[i]));
                s.axisFaults = m_axisFaults;
                const std::string line = pico::format(s);
                m_session->write(line.data(), static_cast<qint64>(line.size()));
                m_session->flush();
                ++m_statSent;
            }
        }
    }
    publish();
}

void PicoSimulator::Server::closeSession(const QString &reason, bool abort)
{
    // Motors first: stop, hold, remove power (faults stay latched for the next session to see).
    stopMotors();
    if (m_enabled)
        log(QStringLiteral("motors stopped and unpowered: session ends"));
    m_enabled = false;
    QTcpSocket *s = m_session;
    m_session.clear();
    m_authenticated = false;
    m_pending.clear();
    m_splitter.reset();
    m_dropAt.reset();
    if (m_dropAfterMs)
        m_dropAfterMs.reset(); // drop-after fires once
    if (s) {
        if (abort)
            s->abort();
        else
            s->disconnectFromHost();
    }
    log(QStringLiteral("session closed: %1").arg(reason));
    emit m_owner->sessionClosed(reason);
    publish();
}

void PicoSimulator::Server::publish()
{
    PicoSimulatorState st;
    st.listening = m_server && m_server->isListening();
    st.sessionOpen = !m_session.isNull();
    st.authenticated = m_authenticated;
    st.flags = flags();
    st.axisFaults = m_axisFaults;
    st.position = m_pos;
    st.target = m_target;
    for (std::size_t i = 0; i < 4; ++i)
        st.currentMa[i] = static_cast<int>(std::lround(m_current[i]));
    st.lastSeq = m_lastSeq;
    st.pendingAnswers = static_cast<int>(m_pending.size());
    st.sessions = m_sessions;
    st.busyRejected = m_busyRejected;
    st.commands = m_commands;
    st.stops = m_stops;
    st.lastStopAt = m_lastStopAt;
    st.statSent = m_statSent;
    st.statDropped = m_statDropped;
    st.watchdogTrips = m_watchdogTrips;
    st.silentCloses = m_silentCloses;
    QMutexLocker lock(&m_shared->mutex);
    m_shared->state = st;
}

// ---------------------------------------------------------------------------------------------

PicoSimulator::PicoSimulator(const PicoSimulatorOptions &options, QObject *parent)
    : QObject(parent), m_shared(std::make_shared<Shared>())
{
    m_shared->options = options;
    m_thread = new QThread;
    m_thread->setObjectName(QStringLiteral("pico-sim"));
    m_server = new Server(this, m_shared);
    m_server->moveToThread(m_thread);
    m_thread->start();
}

PicoSimulator::~PicoSimulator()
{
    Server *s = m_server;
    QMetaObject::invokeMethod(s, [s] { s->close(); s->destroyObjects(); }, Qt::BlockingQueuedConnection);
    m_thread->quit();
    m_thread->wait();
    delete m_server;
    delete m_thread;
}

bool PicoSimulator::start(QString *error)
{
    bool ok = false;
    Server *s = m_server;
    QMetaObject::invokeMethod(s, [s, &ok, error] { ok = s->listen(error); }, Qt::BlockingQueuedConnection);
    return ok;
}

void PicoSimulator::stop()
{
    Server *s = m_server;
    QMetaObject::invokeMethod(s, [s] { s->close(); }, Qt::BlockingQueuedConnection);
}

bool PicoSimulator::isRunning() const
{
    QMutexLocker lock(&m_shared->mutex);
    return m_shared->running;
}

quint16 PicoSimulator::port() const
{
    QMutexLocker lock(&m_shared->mutex);
    return m_shared->port;
}

PicoSimulatorOptions PicoSimulator::options() const
{
    QMutexLocker lock(&m_shared->mutex);
    return m_shared->options;
}

void PicoSimulator::injectOvercurrent(pico::Axis axis)
{
    Server *s = m_server;
    const int a = std::clamp(int(axis), 0, 3);
    QMetaObject::invokeMethod(s, [s, a] { s->injectOvercurrent(a); }, Qt::QueuedConnection);
}

void PicoSimulator::setTelemetryStalled(bool stalled)
{
    Server *s = m_server;
    QMetaObject::invokeMethod(s, [s, stalled] { s->setTelemetryStalled(stalled); }, Qt::QueuedConnection);
}

void PicoSimulator::dropConnection()
{
    Server *s = m_server;
    QMetaObject::invokeMethod(s, [s] { s->dropNow(); }, Qt::QueuedConnection);
}

void PicoSimulator::powerCycle()
{
    Server *s = m_server;
    QMetaObject::invokeMethod(s, [s] { s->powerCycle(); }, Qt::BlockingQueuedConnection);
}

void PicoSimulator::setWatchdogEnabled(bool enabled)
{
    Server *s = m_server;
    QMetaObject::invokeMethod(s, [s, enabled] { s->setWatchdogEnabled(enabled); }, Qt::QueuedConnection);
}

void PicoSimulator::setRefuseSets(bool refuse)
{
    Server *s = m_server;
    QMetaObject::invokeMethod(s, [s, refuse] { s->setRefuseSets(refuse); }, Qt::QueuedConnection);
}

void PicoSimulator::dropConnectionAfter(int ms)
{
    Server *s = m_server;
    QMetaObject::invokeMethod(s, [s, ms] { s->dropAfter(std::max(0, ms)); }, Qt::QueuedConnection);
}

void PicoSimulator::setAnswerDelay(int ms)
{
    Server *s = m_server;
    QMetaObject::invokeMethod(s, [s, ms] { s->setDelay(ms); }, Qt::QueuedConnection);
}

void PicoSimulator::stallOnce(int ms)
{
    Server *s = m_server;
    QMetaObject::invokeMethod(s, [s, ms] { s->stallOnce(ms); }, Qt::QueuedConnection);
}

void PicoSimulator::clearInjections()
{
    Server *s = m_server;
    QMetaObject::invokeMethod(s, [s] { s->clearInjections(); }, Qt::QueuedConnection);
}

PicoSimulatorState PicoSimulator::state() const
{
    QMutexLocker lock(&m_shared->mutex);
    return m_shared->state;
}

} // namespace sc::drivers
