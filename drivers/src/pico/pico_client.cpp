// PicoClient: ICD-PICO v1 over QTcpSocket on the client's own thread.
#include "sc/drivers/pico_client.h"

#include <QHostAddress>
#include <QMutex>
#include <QMutexLocker>
#include <QSocketNotifier>
#include <QTcpSocket>
#include <QThread>
#include <QTimer>

#include <algorithm>
#include <cstdio>
#include <atomic>
#include <deque>
#include <optional>
#include <vector>

#include <sys/eventfd.h>
#include <unistd.h>

namespace sc::drivers {

namespace {

using Clock = std::chrono::steady_clock;
using Ms = std::chrono::milliseconds;

constexpr int kTickMs = 5;              // timeout, ping and reconnect resolution
constexpr int kConnectTimeoutMs = 2000; // TCP connect
constexpr int kBackoffMinMs = 100;
constexpr int kBackoffMaxMs = 2000;
constexpr int kBackoffRejectedMs = 5000; // after AUTH or VERSION: retrying soon cannot help

double toMs(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

core::WristCounts toWrist(const pico::Counts &c) { return {c.rollMdeg, c.pitchMdeg, c.yawMdeg, c.gripPermille}; }

} // namespace

const char *toString(PicoLinkState state)
{
    switch (state) {
    case PicoLinkState::Disconnected: return "disconnected";
    case PicoLinkState::Connecting: return "connecting";
    case PicoLinkState::Connected: return "connected";
    case PicoLinkState::Lost: return "lost";
    }
    return "?";
}

const char *toString(PicoLinkReason reason)
{
    switch (reason) {
    case PicoLinkReason::None: return "none";
    case PicoLinkReason::Refused: return "refused";
    case PicoLinkReason::Auth: return "AUTH";
    case PicoLinkReason::Busy: return "BUSY";
    case PicoLinkReason::Version: return "VERSION";
    case PicoLinkReason::Timeout: return "timeout";
    case PicoLinkReason::Closed: return "closed";
    case PicoLinkReason::Protocol: return "protocol";
    }
    return "?";
}

const char *toString(PicoResult result)
{
    switch (result) {
    case PicoResult::Ok: return "OK";
    case PicoResult::Syntax: return "SYNTAX";
    case PicoResult::Range: return "RANGE";
    case PicoResult::State: return "STATE";
    case PicoResult::Seq: return "SEQ";
    case PicoResult::Busy: return "BUSY";
    case PicoResult::Auth: return "AUTH";
    case PicoResult::Version: return "VERSION";
    case PicoResult::Unknown: return "UNKNOWN";
    case PicoResult::Timeout: return "timeout";
    case PicoResult::LinkLost: return "link lost";
    case PicoResult::Cancelled: return "cancelled by STOP";
    }
    return "?";
}

PicoResult toResult(pico::ErrorCode code)
{
    switch (code) {
    case pico::ErrorCode::Syntax: return PicoResult::Syntax;
    case pico::ErrorCode::Range: return PicoResult::Range;
    case pico::ErrorCode::State: return PicoResult::State;
    case pico::ErrorCode::Seq: return PicoResult::Seq;
    case pico::ErrorCode::Busy: return PicoResult::Busy;
    case pico::ErrorCode::Auth: return PicoResult::Auth;
    case pico::ErrorCode::Version: return PicoResult::Version;
    case pico::ErrorCode::Unknown: return PicoResult::Unknown;
    }
    return PicoResult::Unknown;
}

PicoFlags PicoFlags::fromBits(std::uint8_t b)
{
    PicoFlags f;
    f.enabled = b & pico::kFlagEnabled;
    f.homed = b & pico::kFlagHomed;
    f.moving = b & pico::kFlagMoving;
    f.fault = b & pico::kFlagFault;
    f.watchdog = b & pico::kFlagWatchdog;
    f.overcurrent = b & pico::kFlagOvercurrent;
    f.homing = b & pico::kFlagHoming;
    f.gripForceLimited = b & pico::kFlagGripForceLimited;
    return f;
}

PicoAxisFaults PicoAxisFaults::fromBits(std::uint8_t b)
{
    return PicoAxisFaults{bool(b & 1u), bool(b & 2u), bool(b & 4u), bool(b & 8u)};
}

/// State shared between the caller threads and the client's thread (guarded by mutex).
namespace {

/// Commands accepted and not yet written, in sequence order, in fixed storage: the window counts
/// them (outstanding ≤ kMaxOutstanding), so they never exceed it, and a push never allocates.
class CommandQueue {
public:
    struct Item {
        pico::Command command;
        bool internal = false; ///< a PING of the client itself
    };
    static constexpr std::size_t kCapacity = PicoClient::kMaxOutstanding;
    bool push(const pico::Command &command, bool internal)
    {
        if (m_size == kCapacity)
            return false;
        m_items[m_size++] = Item{command, internal};
        return true;
    }
    void removeAt(std::size_t i)
    {
        for (std::size_t j = i; j + 1 < m_size; ++j)
            m_items[j] = m_items[j + 1];
        --m_size;
    }
    /// Moves every item out into \a out (emptying this queue).
    void takeAll(CommandQueue &out)
    {
        out = *this;
        m_size = 0;
    }
    std::size_t size() const { return m_size; }
    bool empty() const { return m_size == 0; }
    const Item &operator[](std::size_t i) const { return m_items[i]; }

private:
    std::array<Item, kCapacity> m_items{};
    std::size_t m_size = 0;
};

} // namespace

struct PicoClient::Shared {
    mutable QMutex mutex;
    std::atomic<std::int64_t> keepAliveHeldUntilNs{0}; ///< self-test watchdog probe: no PING before this
    std::atomic<std::int64_t> supervisedNs{0};          ///< last control-loop cycle that read status() (0: never)
    PicoSettings settings;
    QString clientName = QStringLiteral("surgeon-console");
    PicoSnapshot snapshot;
    std::uint32_t lastSeq = 0;          // last sequence number handed out
    int outstanding = 0;                // queued + in flight, ≤ kMaxOutstanding
    CommandQueue queue;                 // accepted, not yet written (in seq order)
    /// Wakes the worker from any thread without allocating (an eventfd the worker's
    /// QSocketNotifier watches; a QMetaObject::invokeMethod per SET allocated twice on the loop
    /// thread). wakePending: a wake is written and not yet taken, so at most one is in the fd.
    int wakeFd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    std::atomic<bool> wakePending{false};
    void wake()
    {
        if (wakeFd >= 0 && !wakePending.exchange(true)) {
            const std::uint64_t one = 1;
            [[maybe_unused]] const ssize_t n = ::write(wakeFd, &one, sizeof one);
        }
    }
    ~Shared()
    {
        if (wakeFd >= 0)
            ::close(wakeFd);
    }
};

/// Lives on the client's thread and owns the socket.
class PicoClient::Worker final : public QObject {
public:
    Worker(PicoClient *client, std::shared_ptr<Shared> shared) : m_client(client), m_shared(std::move(shared)) {}

    void startLink();
    void shutdownLink();
    void destroyObjects();
    void drainQueue();

private:
    enum class Phase { Idle, Connecting, Hello, Session, Backoff };
    struct InFlight {
        pico::Command command;
        bool internal = false;
        Clock::time_point sentAt;
    };

    void ensureObjects();
    void attempt();
    void onConnected();
    void onReadyRead();
    void onSocketGone(const QString &why);
    void handleLine(const pico::LineSplitter::Item &item);
    void handleAnswer(std::uint32_t seq, std::optional<pico::Err> err);
    void handleStat(const pico::Stat &stat);
    void tick();
    void fail(PicoLinkReason reason, const QString &detail);
    void failOutstanding(PicoResult result, const QString &text);
    void setLinkState(PicoLinkState state, PicoLinkReason reason, const QString &detail);
    void protocolError(const QString &text);
    void reportError(const QString &text);
    bool enqueuePing();
    void updateRate(Clock::time_point now);

    PicoClient *m_client;
    std::shared_ptr<Shared> m_shared;
    QTcpSocket *m_socket = nullptr;
    QTimer *m_tick = nullptr;
    QSocketNotifier *m_wake = nullptr; ///< Shared::wakeFd readable: commands were queued
    pico::LineSplitter m_splitter;
    Phase m_phase = Phase::Idle;
    bool m_running = false;
    int m_attempts = 0;
    int m_backoffMs = kBackoffMinMs;
    Clock::time_point m_deadline{};     // connect or HELLO deadline, or next attempt
    Clock::time_point m_nextPing{};
    Clock::time_point m_sessionStart{};
    Clock::time_point m_lastStat{};
    bool m_staleReported = false;
    std::deque<InFlight> m_inFlight;
    std::deque<Clock::time_point> m_statTimes; // last second of STAT arrivals
    double m_rttSumMs = 0.0;
    std::uint64_t m_rttCount = 0;
    Ms m_commandTimeout{100};
    Ms m_pingPeriod{40};
};

void PicoClient::Worker::ensureObjects()
{
    if (m_socket)
        return;
    m_socket = new QTcpSocket(this);
    m_tick = new QTimer(this);
    m_tick->setTimerType(Qt::PreciseTimer);
    m_tick->setInterval(kTickMs);
    connect(m_tick, &QTimer::timeout, this, &Worker::tick);
    if (m_shared->wakeFd >= 0) {
        m_wake = new QSocketNotifier(m_shared->wakeFd, QSocketNotifier::Read, this);
        connect(m_wake, &QSocketNotifier::activated, this, [this] {
            std::uint64_t n = 0;
            [[maybe_unused]] const ssize_t r = ::read(m_shared->wakeFd, &n, sizeof n);
            m_shared->wakePending.store(false); // before draining: a command queued after this wakes again
            drainQueue();
        });
    }
    connect(m_socket, &QTcpSocket::connected, this, &Worker::onConnected);
    connect(m_socket, &QTcpSocket::readyRead, this, &Worker::onReadyRead);
    connect(m_socket, &QTcpSocket::disconnected, this, [this] { onSocketGone(QStringLiteral("connection closed by the Pico")); });
    connect(m_socket, &QTcpSocket::errorOccurred, this, [this](QAbstractSocket::SocketError) {
        onSocketGone(m_socket->errorString());
    });
}

void PicoClient::Worker::startLink()
{
    ensureObjects();
    {
        QMutexLocker lock(&m_shared->mutex);
        m_commandTimeout = Ms(m_shared->settings.commandTimeoutMs);
        m_pingPeriod = Ms(1000 / std::max(kMinPingHz, m_shared->settings.pingHz));
    }
    m_running = true;
    m_backoffMs = kBackoffMinMs;
    m_tick->start();
    attempt();
}

void PicoClient::Worker::shutdownLink()
{
    m_running = false;
    if (m_tick)
        m_tick->stop();
    if (m_socket) {
        m_socket->blockSignals(true);
        m_socket->abort();
        m_socket->blockSignals(false);
    }
    failOutstanding(PicoResult::LinkLost, QStringLiteral("client shut down"));
    {
        QMutexLocker lock(&m_shared->mutex);
        m_shared->snapshot.connected = false;
        m_shared->snapshot.authenticated = false;
    }
    m_phase = Phase::Idle;
    setLinkState(PicoLinkState::Disconnected, PicoLinkReason::None, QStringLiteral("shut down"));
}

void PicoClient::Worker::destroyObjects()
{
    delete m_socket;
    m_socket = nullptr;
    delete m_tick;
    m_tick = nullptr;
    delete m_wake;
    m_wake = nullptr;
}

void PicoClient::Worker::attempt()
{
    PicoSettings s;
    {
        QMutexLocker lock(&m_shared->mutex);
        s = m_shared->settings;
        if (m_attempts > 0)
            ++m_shared->snapshot.stats.reconnects;
    }
    ++m_attempts;
    m_socket->blockSignals(true);
    m_socket->abort();
    m_socket->blockSignals(false);
    m_splitter.reset();
    m_phase = Phase::Connecting;
    m_deadline = Clock::now() + Ms(kConnectTimeoutMs);
    setLinkState(PicoLinkState::Connecting, PicoLinkReason::None, s.endpoint.toString());
    m_socket->connectToHost(s.endpoint.host, s.endpoint.port);
}

void PicoClient::Worker::onConnected()
{
    m_socket->setSocketOption(QAbstractSocket::LowDelayOption, 1);
    pico::ConsoleHello hello;
    {
        QMutexLocker lock(&m_shared->mutex);
        hello.clientName = m_shared->clientName.toStdString();
        hello.token = m_shared->settings.token.toStdString();
        m_shared->snapshot.connected = true;
    }
    const std::string line = pico::format(hello);
    m_socket->write(line.data(), static_cast<qint64>(line.size()));
    m_socket->flush();
    m_phase = Phase::Hello;
    m_deadline = Clock::now() + m_commandTimeout;
}

void PicoClient::Worker::onReadyRead()
{
    while (m_socket && m_socket->bytesAvailable() > 0) {
        const QByteArray bytes = m_socket->readAll();
        m_splitter.feed(std::string_view(bytes.constData(), static_cast<std::size_t>(bytes.size())));
        while (auto item = m_splitter.next()) {
            handleLine(*item);
            if (m_phase != Phase::Hello && m_phase != Phase::Session)
                return; // the link was dropped while handling the line
        }
    }
}

void PicoClient::Worker::onSocketGone(const QString &why)
{
    if (!m_running)
        return;
    if ((m_phase == Phase::Hello || m_phase == Phase::Session) && m_socket->bytesAvailable() > 0) {
        onReadyRead(); // the last lines (e.g. ERR 0 AUTH) before the close say why
        if (m_phase != Phase::Hello && m_phase != Phase::Session)
            return;
    }
    if (m_phase == Phase::Connecting)
        fail(PicoLinkReason::Refused, why);
    else if (m_phase == Phase::Hello || m_phase == Phase::Session)
        fail(PicoLinkReason::Closed, why);
}

void PicoClient::Worker::handleLine(const pico::LineSplitter::Item &item)
{
    if (item.overlong) {
        protocolError(QStringLiteral("line longer than 160 bytes from the Pico"));
        return;
    }
    const pico::PicoLine parsed = pico::parsePicoLine(item.line);
    if (const auto *e = std::get_if<pico::ParseError>(&parsed)) {
        protocolError(QStringLiteral("bad line from the Pico (%1 %2): %3")
                          .arg(QString::fromLatin1(pico::toString(e->code)), QString::fromStdString(e->text),
                               QString::fromLatin1(item.line.substr(0, 60).c_str())));
        return;
    }
    if (m_phase == Phase::Hello) {
        if (const auto *h = std::get_if<pico::PicoHello>(&parsed)) {
            if (h->version != pico::kProtocolVersion || h->axes != pico::kAxisCount) {
                fail(PicoLinkReason::Version, QStringLiteral("the Pico speaks version %1 with %2 axes (expected 1 and 4)")
                                                  .arg(h->version).arg(h->axes));
                return;
            }
            const auto now = Clock::now();
            {
                QMutexLocker lock(&m_shared->mutex);
                auto &snap = m_shared->snapshot;
                snap.authenticated = true;
                snap.firmwareName = QString::fromStdString(h->firmwareName);
                snap.firmwareVersion = QString::fromStdString(h->firmwareVersion);
                snap.hasTelemetry = false;
                snap.telemetryStale = false;
                ++snap.stats.sessions;
            }
            m_phase = Phase::Session;
            m_backoffMs = kBackoffMinMs;
            m_sessionStart = now;
            m_lastStat = now;
            m_staleReported = false;
            m_statTimes.clear();
            m_nextPing = now;
            setLinkState(PicoLinkState::Connected, PicoLinkReason::None,
                         QStringLiteral("%1 %2").arg(QString::fromStdString(h->firmwareName), QString::fromStdString(h->firmwareVersion)));
            return;
        }
        if (const auto *e = std::get_if<pico::Err>(&parsed)) {
            const QString text = QStringLiteral("HELLO refused: %1 %2").arg(QString::fromLatin1(pico::toString(e->code)), QString::fromStdString(e->text));
            switch (e->code) {
            case pico::ErrorCode::Auth: fail(PicoLinkReason::Auth, text); return;
            case pico::ErrorCode::Busy: fail(PicoLinkReason::Busy, text); return;
            case pico::ErrorCode::Version: fail(PicoLinkReason::Version, text); return;
            default: fail(PicoLinkReason::Protocol, text); return;
            }
        }
        protocolError(QStringLiteral("unexpected line before the Pico's HELLO"));
        return;
    }
    // Session
    if (const auto *ok = std::get_if<pico::Ok>(&parsed)) {
        handleAnswer(ok->seq, std::nullopt);
    } else if (const auto *err = std::get_if<pico::Err>(&parsed)) {
        if (err->seq == 0) {
            protocolError(QStringLiteral("ERR 0 %1 %2").arg(QString::fromLatin1(pico::toString(err->code)), QString::fromStdString(err->text)));
            return;
        }
        handleAnswer(err->seq, *err);
    } else if (const auto *stat = std::get_if<pico::Stat>(&parsed)) {
        handleStat(*stat);
    } else {
        protocolError(QStringLiteral("unexpected HELLO during the session"));
    }
}

void PicoClient::Worker::handleAnswer(std::uint32_t seq, std::optional<pico::Err> err)
{
    if (m_inFlight.empty() || m_inFlight.front().command.seq != seq) {
        {
            QMutexLocker lock(&m_shared->mutex);
            ++m_shared->snapshot.stats.protocolErrors;
        }
        fail(PicoLinkReason::Protocol, QStringLiteral("answer for seq %1 matches no outstanding command").arg(seq));
        return;
    }
    const InFlight done = m_inFlight.front();
    m_inFlight.pop_front();
    const double rtt = toMs(Clock::now() - done.sentAt);
    m_rttSumMs += rtt;
    ++m_rttCount;
    {
        QMutexLocker lock(&m_shared->mutex);
        auto &st = m_shared->snapshot.stats;
        st.rttLastMs = rtt;
        st.rttMaxMs = std::max(st.rttMaxMs, rtt);
        st.rttMeanMs = m_rttSumMs / static_cast<double>(m_rttCount);
        st.rttRecentMs[(m_rttCount - 1) % PicoLinkStats::kRecentRtts] = rtt;
        st.rttCount = m_rttCount;
        if (err) {
            ++st.commandsErr;
            ++st.errors;
        } else {
            ++st.commandsOk;
        }
        --m_shared->outstanding;
    }
    const QString text = err ? QString::fromStdString(err->text) : QString();
    if (err)
        emit m_client->errorOccurred(QStringLiteral("Pico: %1 %2 answered %3 %4")
                                         .arg(QString::fromLatin1(pico::toString(done.command.type)))
                                         .arg(seq)
                                         .arg(QString::fromLatin1(pico::toString(err->code)), text));
    if (!done.internal)
        emit m_client->commandFinished(seq, done.command.type, err ? toResult(err->code) : PicoResult::Ok, text);
    drainQueue();
}

void PicoClient::Worker::handleStat(const pico::Stat &stat)
{
    const auto now = Clock::now();
    m_lastStat = now;
    m_statTimes.push_back(now);
    updateRate(now);
    PicoSnapshot copy;
    {
        QMutexLocker lock(&m_shared->mutex);
        auto &snap = m_shared->snapshot;
        snap.hasTelemetry = true;
        snap.telemetryStale = false;
        snap.flagBits = stat.flags;
        snap.flags = PicoFlags::fromBits(stat.flags);
        snap.positionCounts = toWrist(stat.position);
        snap.position = core::fromCounts(snap.positionCounts);
        snap.currentMa = stat.currentMa;
        snap.axisFaultBits = stat.axisFaults;
        snap.axisFaults = PicoAxisFaults::fromBits(stat.axisFaults);
        snap.tMs = stat.tMs;
        snap.receivedAt = now;
        ++snap.stats.telemetryLines;
        copy = snap;
    }
    if (m_staleReported)
        m_staleReported = false;
    emit m_client->snapshotUpdated(copy);
}

void PicoClient::Worker::updateRate(Clock::time_point now)
{
    while (!m_statTimes.empty() && now - m_statTimes.front() > std::chrono::seconds(1))
        m_statTimes.pop_front();
    const double windowS = std::min(1.0, toMs(now - m_sessionStart) / 1000.0);
    const double hz = windowS > 0.2 ? static_cast<double>(m_statTimes.size()) / windowS : 0.0;
    QMutexLocker lock(&m_shared->mutex);
    m_shared->snapshot.stats.telemetryHz = hz;
}

bool PicoClient::Worker::enqueuePing()
{
    QMutexLocker lock(&m_shared->mutex);
    if (m_shared->outstanding >= kMaxOutstandingNonStop)
        return false;
    ++m_shared->outstanding;
    m_shared->queue.push(pico::Command{pico::CommandType::Ping, ++m_shared->lastSeq, {}}, true);
    return true;
}

void PicoClient::Worker::drainQueue()
{
    if (m_phase != Phase::Session)
        return;
    CommandQueue commands;
    {
        QMutexLocker lock(&m_shared->mutex);
        m_shared->queue.takeAll(commands);
        m_shared->snapshot.stats.commandsSent += commands.size();
    }
    if (commands.empty())
        return;
    std::string bytes;
    const auto now = Clock::now();
    for (std::size_t i = 0; i < commands.size(); ++i) {
        bytes += pico::format(commands[i].command);
        m_inFlight.push_back(InFlight{commands[i].command, commands[i].internal, now});
    }
    m_socket->write(bytes.data(), static_cast<qint64>(bytes.size()));
    m_socket->flush();
}

void PicoClient::Worker::tick()
{
    if (!m_running)
        return;
    const auto now = Clock::now();
    switch (m_phase) {
    case Phase::Idle:
        return;
    case Phase::Connecting:
        if (now > m_deadline)
            fail(PicoLinkReason::Refused, QStringLiteral("TCP connect timed out"));
        return;
    case Phase::Hello:
        if (now > m_deadline) {
            {
                QMutexLocker lock(&m_shared->mutex);
                ++m_shared->snapshot.stats.timeouts;
            }
            fail(PicoLinkReason::Timeout, QStringLiteral("no answer to HELLO within %1 ms").arg(m_commandTimeout.count()));
        }
        return;
    case Phase::Backoff:
        if (now >= m_deadline)
            attempt();
        return;
    case Phase::Session:
        break;
    }

    if (!m_inFlight.empty() && now - m_inFlight.front().sentAt > m_commandTimeout) {
        const InFlight late = m_inFlight.front();
        m_inFlight.pop_front();
        const QString text = QStringLiteral("%1 %2 not answered within %3 ms")
                                 .arg(QString::fromLatin1(pico::toString(late.command.type)))
                                 .arg(late.command.seq)
                                 .arg(m_commandTimeout.count());
        {
            QMutexLocker lock(&m_shared->mutex);
            ++m_shared->snapshot.stats.timeouts;
            --m_shared->outstanding;
        }
        if (!late.internal)
            emit m_client->commandFinished(late.command.seq, late.command.type, PicoResult::Timeout, text);
        fail(PicoLinkReason::Timeout, text);
        return;
    }

    // The keep-alive follows the supervisor: once a control loop reads this link, a loop that has
    // not read it for kSupervisionTimeout gets no PING from here, so an enabled Pico trips its
    // 250 ms watchdog instead of holding the wrist with nobody watching.
    const std::int64_t seen = m_shared->supervisedNs.load();
    const bool loopSilent = seen != 0
        && now.time_since_epoch().count() - seen > std::chrono::nanoseconds(PicoClient::kSupervisionTimeout).count();
    const bool held = loopSilent || now.time_since_epoch().count() < m_shared->keepAliveHeldUntilNs.load();
    if (now >= m_nextPing && !held) {
        enqueuePing(); // skipped when 4 are unanswered: those time out first
        m_nextPing += m_pingPeriod;
        if (m_nextPing < now)
            m_nextPing = now + m_pingPeriod;
    }
    drainQueue();

    updateRate(now);
    const bool stale = now - m_lastStat > Ms(kStaleTelemetryMs);
    {
        QMutexLocker lock(&m_shared->mutex);
        m_shared->snapshot.telemetryStale = stale;
    }
    if (stale && !m_staleReported) {
        m_staleReported = true;
        reportError(QStringLiteral("Pico telemetry stalled: no STAT for more than %1 ms").arg(kStaleTelemetryMs));
    }
}

void PicoClient::Worker::failOutstanding(PicoResult result, const QString &text)
{
    CommandQueue queued;
    {
        QMutexLocker lock(&m_shared->mutex);
        m_shared->queue.takeAll(queued);
        m_shared->outstanding = 0;
    }
    std::deque<InFlight> inFlight;
    inFlight.swap(m_inFlight);
    for (const InFlight &f : inFlight) {
        if (!f.internal)
            emit m_client->commandFinished(f.command.seq, f.command.type, result, text);
    }
    for (std::size_t i = 0; i < queued.size(); ++i) {
        if (!queued[i].internal)
            emit m_client->commandFinished(queued[i].command.seq, queued[i].command.type, result, text);
    }
}

void PicoClient::Worker::fail(PicoLinkReason reason, const QString &detail)
{
    m_socket->blockSignals(true);
    m_socket->abort();
    m_socket->blockSignals(false);
    m_splitter.reset();
    {
        QMutexLocker lock(&m_shared->mutex);
        m_shared->snapshot.connected = false;
        m_shared->snapshot.authenticated = false;
        m_shared->snapshot.telemetryStale = false;
        m_shared->snapshot.stats.telemetryHz = 0.0;
        ++m_shared->snapshot.stats.errors;
    }
    failOutstanding(PicoResult::LinkLost, QStringLiteral("link lost: ") + detail);
    int delay = m_backoffMs;
    if (reason == PicoLinkReason::Auth || reason == PicoLinkReason::Version)
        delay = kBackoffRejectedMs;
    m_backoffMs = std::min(kBackoffMaxMs, m_backoffMs * 2);
    m_phase = Phase::Backoff;
    m_deadline = Clock::now() + Ms(delay);
    setLinkState(PicoLinkState::Lost, reason, detail);
    emit m_client->errorOccurred(QStringLiteral("Pico link lost (%1): %2; retrying in %3 ms")
                                     .arg(QString::fromLatin1(toString(reason)), detail)
                                     .arg(delay));
}

void PicoClient::Worker::setLinkState(PicoLinkState state, PicoLinkReason reason, const QString &detail)
{
    {
        QMutexLocker lock(&m_shared->mutex);
        auto &snap = m_shared->snapshot;
        if (snap.linkState == state && snap.linkReason == reason)
            return;
        snap.linkState = state;
        snap.linkReason = reason;
    }
    emit m_client->linkStateChanged(state, reason, detail);
}

void PicoClient::Worker::protocolError(const QString &text)
{
    {
        QMutexLocker lock(&m_shared->mutex);
        ++m_shared->snapshot.stats.protocolErrors;
    }
    reportError(text);
}

void PicoClient::Worker::reportError(const QString &text)
{
    {
        QMutexLocker lock(&m_shared->mutex);
        ++m_shared->snapshot.stats.errors;
    }
    emit m_client->errorOccurred(text);
}

// ---------------------------------------------------------------------------------------------

PicoClient::PicoClient(const PicoSettings &settings, QObject *parent)
    : QObject(parent), m_shared(std::make_shared<Shared>())
{
    qRegisterMetaType<PicoLinkState>();
    qRegisterMetaType<PicoLinkReason>();
    qRegisterMetaType<PicoResult>();
    qRegisterMetaType<PicoSnapshot>();
    qRegisterMetaType<pico::CommandType>();
    m_shared->settings = settings;
    m_thread = new QThread;
    m_thread->setObjectName(QStringLiteral("pico-client"));
    m_worker = new Worker(this, m_shared);
    m_worker->moveToThread(m_thread);
    m_thread->start();
}

PicoClient::~PicoClient()
{
    Worker *w = m_worker;
    QMetaObject::invokeMethod(w, [w] { w->shutdownLink(); w->destroyObjects(); }, Qt::BlockingQueuedConnection);
    m_thread->quit();
    m_thread->wait();
    delete m_worker;
    delete m_thread;
}

bool PicoClient::start(QString *error)
{
    PicoSettings s;
    {
        QMutexLocker lock(&m_shared->mutex);
        s = m_shared->settings;
    }
    QString why;
    if (!pico::isValidToken(s.token.toStdString()))
        why = QStringLiteral("Pico token must be 1..64 characters of [A-Za-z0-9_-]");
    else if (s.endpoint.host.isEmpty() || s.endpoint.port == 0)
        why = QStringLiteral("Pico endpoint %1 is not HOST:PORT").arg(s.endpoint.toString());
    else if (s.pingHz < kMinPingHz || s.pingHz > 100)
        why = QStringLiteral("Pico ping rate %1 Hz outside 20..100").arg(s.pingHz);
    else if (s.commandTimeoutMs < 20 || s.commandTimeoutMs > 2000)
        why = QStringLiteral("Pico command timeout %1 ms outside 20..2000").arg(s.commandTimeoutMs);
    if (!why.isEmpty()) {
        if (error)
            *error = why;
        return false;
    }
    Worker *w = m_worker;
    QMetaObject::invokeMethod(w, [w] { w->startLink(); }, Qt::QueuedConnection);
    return true;
}

void PicoClient::shutdown()
{
    Worker *w = m_worker;
    if (QThread::currentThread() == m_thread)
        w->shutdownLink();
    else
        QMetaObject::invokeMethod(w, [w] { w->shutdownLink(); }, Qt::BlockingQueuedConnection);
}

void PicoClient::setClientName(const QString &name)
{
    if (!pico::isValidWord(name.toStdString()))
        return;
    QMutexLocker lock(&m_shared->mutex);
    m_shared->clientName = name;
}

PicoClient::Admission PicoClient::admit(pico::CommandType type, const pico::Counts &target)
{
    // No allocation on this path (the control loop's SET, at ≈ 50 Hz): fixed-size text, the fixed
    // queue, the eventfd wake. The reasons are short and built in place.
    Admission a;
    char why[sizeof a.why.chars];
    const std::string_view typeName = pico::toString(type);
    const int nameLen = static_cast<int>(typeName.size());
    const char *name = typeName.data();
    if (type == pico::CommandType::Set) {
        if (auto e = pico::checkTargets(target)) {
            std::snprintf(why, sizeof why, "SET refused: %s", e->text.c_str());
            a.why.assign(why);
            return a;
        }
    }
    QMutexLocker lock(&m_shared->mutex);
    if (!m_shared->snapshot.authenticated) {
        std::snprintf(why, sizeof why, "%.*s refused: not connected to the Pico", nameLen, name);
        a.why.assign(why);
        return a;
    }
    if (type == pico::CommandType::Stop) {
        // STOP's lane: queued SETs never go out after it.
        for (std::size_t i = 0; i < m_shared->queue.size();) {
            if (m_shared->queue[i].command.type == pico::CommandType::Set && !m_shared->queue[i].internal) {
                a.cancelled[a.cancelledCount++] = m_shared->queue[i].command.seq;
                m_shared->queue.removeAt(i);
                --m_shared->outstanding;
            } else {
                ++i;
            }
        }
    }
    const int limit = type == pico::CommandType::Stop ? kMaxOutstanding : kMaxOutstandingNonStop;
    if (m_shared->outstanding >= limit) {
        std::snprintf(why, sizeof why, "%.*s refused: %d commands already unanswered", nameLen, name, m_shared->outstanding);
        a.why.assign(why);
        return a;
    }
    if (m_shared->lastSeq == 0xFFFFFFFFu) {
        a.why.assign("sequence numbers exhausted");
        return a;
    }
    ++m_shared->outstanding;
    a.seq = ++m_shared->lastSeq;
    m_shared->queue.push(pico::Command{type, a.seq, type == pico::CommandType::Set ? target : pico::Counts{}}, false);
    lock.unlock();
    m_shared->wake();
    return a;
}

void PicoClient::reportCancelled(const Admission &a)
{
    for (std::size_t i = 0; i < a.cancelledCount; ++i)
        emit commandFinished(a.cancelled[i], pico::CommandType::Set, PicoResult::Cancelled,
                             QStringLiteral("superseded by STOP before it was sent"));
}

PicoCommandTicket PicoClient::submit(pico::CommandType type, const pico::Counts &target)
{
    const Admission a = admit(type, target);
    reportCancelled(a);
    PicoCommandTicket ticket;
    ticket.seq = a.seq;
    if (!a.seq)
        ticket.error = QString::fromUtf8(a.why.c_str());
    return ticket;
}

PicoCommandTicket PicoClient::enable() { return submit(pico::CommandType::Enable, {}); }
PicoCommandTicket PicoClient::disable() { return submit(pico::CommandType::Disable, {}); }
PicoCommandTicket PicoClient::home() { return submit(pico::CommandType::Home, {}); }
PicoCommandTicket PicoClient::stop() { return submit(pico::CommandType::Stop, {}); }
PicoCommandTicket PicoClient::ping() { return submit(pico::CommandType::Ping, {}); }

void PicoClient::markSupervised(std::chrono::steady_clock::time_point now) const
{
    m_shared->supervisedNs = now.time_since_epoch().count();
}

void PicoClient::holdKeepAlive(std::chrono::milliseconds duration)
{
    const auto until = std::chrono::steady_clock::now() + std::min(duration, std::chrono::milliseconds(kMaxKeepAliveHoldMs));
    m_shared->keepAliveHeldUntilNs = duration.count() > 0 ? until.time_since_epoch().count() : 0;
}

PicoCommandTicket PicoClient::set(const core::WristPose &target)
{
    core::WristCounts counts;
    const core::WristStatus status = core::toCounts(target, counts);
    if (status != core::WristStatus::Ok) {
        PicoCommandTicket ticket;
        ticket.error = QStringLiteral("SET refused: %1").arg(QString::fromLatin1(core::describe(status)));
        return ticket;
    }
    return setCounts(counts);
}

PicoCommandTicket PicoClient::setCounts(const core::WristCounts &t)
{
    return submit(pico::CommandType::Set, pico::Counts{t.rollMdeg, t.pitchMdeg, t.yawMdeg, t.gripPermille});
}

PicoSnapshot PicoClient::latest() const
{
    QMutexLocker lock(&m_shared->mutex);
    return m_shared->snapshot;
}

PicoLinkState PicoClient::linkState() const
{
    QMutexLocker lock(&m_shared->mutex);
    return m_shared->snapshot.linkState;
}

PicoSettings PicoClient::settings() const
{
    QMutexLocker lock(&m_shared->mutex);
    return m_shared->settings;
}

} // namespace sc::drivers
