#include "sc/drivers/spacemouse_input.h"
#include "sc/drivers/realtime.h"

#include "daemon_probe.h"
#include "spnav_client.h"

#include <QStringList>

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>

namespace sc::drivers {

namespace {

using Clock = std::chrono::steady_clock;
using detail::SpnavClient;
using detail::SpnavMessage;
namespace request = detail::spnav_request;

constexpr int kMaxMessagesPerWake = 256; // bounded work per wake-up, then re-check stop
constexpr int kPollTimeoutMs = 250;

QString pathList()
{
    QStringList paths;
    for (const std::string &p : detail::SpnavClient::candidatePaths())
        paths << QString::fromStdString(p);
    return paths.join(QStringLiteral(", "));
}

} // namespace

SpaceMouseInput::SpaceMouseInput(double fullScale, QObject *parent)
    : InputSource(parent), m_fullScale(fullScale > 0.0 ? fullScale : 350.0)
{
    m_wakeFd = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    m_detail = QStringLiteral("not started");
}

SpaceMouseInput::~SpaceMouseInput()
{
    stop();
    if (m_wakeFd >= 0)
        ::close(m_wakeFd);
}

void SpaceMouseInput::start()
{
    if (m_thread.joinable())
        return;
    m_stop.store(false);
    std::uint64_t drained = 0;
    while (::read(m_wakeFd, &drained, sizeof drained) > 0) {
    }
    m_thread = std::thread([this] { run(); });
}

void SpaceMouseInput::stop()
{
    if (!m_thread.joinable())
        return;
    m_stop.store(true);
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(m_wakeFd, &one, sizeof one);
    m_thread.join();
}

bool SpaceMouseInput::isRunning() const
{
    return m_thread.joinable();
}

void SpaceMouseInput::setFullScale(double fullScale)
{
    if (fullScale > 0.0)
        m_fullScale.store(fullScale);
}

double SpaceMouseInput::fullScale() const
{
    return m_fullScale.load();
}

void SpaceMouseInput::setRetryInterval(std::chrono::milliseconds interval)
{
    m_retryInterval = std::clamp(interval, std::chrono::milliseconds(50), std::chrono::milliseconds(10000));
}

void SpaceMouseInput::setProbePeriod(std::chrono::milliseconds period)
{
    m_probePeriodMs.store(static_cast<int>(std::clamp(period, std::chrono::milliseconds(2), std::chrono::milliseconds(1000)).count()));
}

InputSample SpaceMouseInput::latest() const
{
    return m_latest.get();
}

QString SpaceMouseInput::name() const
{
    std::lock_guard lock(m_infoMutex);
    return m_deviceName.isEmpty() ? QStringLiteral("3D mouse (spacenavd)") : m_deviceName;
}

InputLinkState SpaceMouseInput::state() const
{
    std::lock_guard lock(m_infoMutex);
    return m_state;
}

QString SpaceMouseInput::detail() const
{
    std::lock_guard lock(m_infoMutex);
    return m_detail;
}

int SpaceMouseInput::protocol() const
{
    return m_protocol.load();
}

int SpaceMouseInput::connectionCount() const
{
    return m_connections.load();
}

void SpaceMouseInput::setLink(InputLinkState state, const QString &detail)
{
    {
        std::lock_guard lock(m_infoMutex);
        if (m_state == state && m_detail == detail)
            return;
        m_state = state;
        m_detail = detail;
    }
    emit stateChanged(state, detail);
}

void SpaceMouseInput::setDeviceName(const QString &name)
{
    std::lock_guard lock(m_infoMutex);
    m_deviceName = name;
}

void SpaceMouseInput::neutralise()
{
    InputSample s;
    std::uint32_t released = 0;
    if (!m_latest.neutralise(&s, &released))
        return;
    for (int b = 0; b < 32; ++b) {
        if ((released >> b) & 1U)
            emit buttonChanged(b, false);
    }
    emit sampleReceived(s);
}

void SpaceMouseInput::onMotion(const std::array<int, 6> &raw, Clock::time_point now)
{
    const double fs = m_fullScale.load();
    InputSample s = m_latest.get();
    s.time = now;
    for (int i = 0; i < InputAxisCount; ++i)
        s.axes[i] = clampUnit(raw[i] / fs);
    emit sampleReceived(m_latest.publish(s));
}

void SpaceMouseInput::onButton(int button, bool pressed, Clock::time_point now)
{
    if (button < 0 || button > 31)
        return; // the mask has 32 bits; higher buttons cannot be assigned anyway
    InputSample s = m_latest.get();
    const std::uint32_t bit = 1U << button;
    const bool was = (s.buttons & bit) != 0;
    s.buttons = pressed ? (s.buttons | bit) : (s.buttons & ~bit);
    s.time = now;
    s = m_latest.publish(s);
    if (was != pressed)
        emit buttonChanged(button, pressed);
    emit sampleReceived(s);
}

/// The worker's view of its connection to spacenavd, reset by connectToDaemon() on every new one.
struct SpaceMouseInput::Session {
    SpnavClient &client;
    detail::DaemonProbe probe;
    detail::SpnavStringReply name; // the DEV_NAME answer being reassembled
    int namesAsked = 0;            // DEV_NAME requests not answered yet
    bool devicePresent = false;
    QString connectedDetail;
    QString retryText;
};

void SpaceMouseInput::lose(Session &session, const QString &why)
{
    neutralise();
    session.client.close();
    m_protocol.store(-1);
    session.devicePresent = false;
    setLink(InputLinkState::Disconnected, why);
}

bool SpaceMouseInput::askDeviceName(Session &session)
{
    if (!session.client.request(request::DevName))
        return false;
    ++session.namesAsked;
    return true;
}

// A DEV_NAME answer, one chunk at a time. Answers come in the order asked; a failure means the
// daemon has no device.
void SpaceMouseInput::onDeviceName(Session &session, const SpnavMessage &chunk)
{
    if (session.namesAsked <= 0)
        return; // not ours
    const auto status = session.name.add(chunk);
    if (status == detail::SpnavStringReply::Outcome::More)
        return;
    --session.namesAsked;
    const int proto = session.client.protocol();
    if (status == detail::SpnavStringReply::Outcome::Failed || session.name.text().empty()) {
        session.devicePresent = false;
        setLink(InputLinkState::Disconnected,
                QStringLiteral("spacenavd running (protocol %1), no 3D mouse connected").arg(proto));
        return;
    }
    setDeviceName(QString::fromStdString(session.name.text()));
    session.devicePresent = true;
    session.connectedDetail = QStringLiteral("%1 via spacenavd protocol %2").arg(name()).arg(proto);
    setLink(InputLinkState::Connected, session.connectedDetail);
}

// Connects once. True when connected (or stopped); false when the caller should wait and retry.
bool SpaceMouseInput::connectToDaemon(Session &session)
{
    const QString &retryText = session.retryText;
    if (!SpnavClient::anySocketPresent()) {
        setLink(InputLinkState::Disconnected,
                QStringLiteral("spacenavd not running (no socket at %1); %2").arg(pathList(), retryText));
        return false;
    }
    setLink(InputLinkState::Connecting, QStringLiteral("connecting to spacenavd"));
    // A daemon that died during the handshake can leave libspnav "open" on a dead socket (it
    // falls back to v0 after the 300 ms timeout): check before trusting it.
    SpnavClient &client = session.client;
    if (!client.open() || client.peerClosed()) {
        client.close();
        setLink(InputLinkState::Disconnected,
                QStringLiteral("spacenavd socket found but connecting failed (%1); %2").arg(pathList(), retryText));
        return false;
    }
    m_connections.fetch_add(1);
    const int proto = client.protocol();
    m_protocol.store(proto);
    session.probe.reset();
    session.namesAsked = 0;
    session.devicePresent = false;
    session.connectedDetail.clear();
    if (proto < 1) { // v0: no requests, no name, no device events; the first event proves a device
        setDeviceName(QStringLiteral("3D mouse (spacenavd protocol v%1)").arg(proto));
        session.devicePresent = true;
        session.connectedDetail = QStringLiteral("%1 via spacenavd protocol %2").arg(name()).arg(proto);
        setLink(InputLinkState::Connected, session.connectedDetail);
        return true;
    }
    // Device add/remove events are not in every spacenavd's default mask for a new client.
    // Deliberately no sensitivity: over protocol v1, libspnav 1.0's spnav_sensitivity() sends 0.
    // Nothing here waits: the answers arrive in the stream and serve() reads them.
    const std::array<std::int32_t, 7> mask{detail::kSpnavEvmaskMotion | detail::kSpnavEvmaskButton
                                           | detail::kSpnavEvmaskDevice};
    if (!client.setClientName("surgeon-console") || !client.request(request::SetEvmask, mask) || !askDeviceName(session)) {
        lose(session, QStringLiteral("spacenavd did not take our requests; reconnecting (%1)").arg(retryText));
        return false;
    }
    setLink(InputLinkState::Connecting, QStringLiteral("connected to spacenavd protocol %1, asking for its device").arg(proto));
    return true;
}

void SpaceMouseInput::handle(Session &session, const SpnavMessage &m)
{
    const Clock::time_point now = Clock::now();
    switch (m.type) {
    case SpnavMessage::Type::Motion:
    case SpnavMessage::Type::Button:
        session.probe.heardAt(now);
        if (!session.devicePresent) { // an event proves a device is there (e.g. v0, missed add)
            session.devicePresent = true;
            setLink(InputLinkState::Connected, session.connectedDetail.isEmpty()
                                                   ? QStringLiteral("%1 via spacenavd").arg(name())
                                                   : session.connectedDetail);
        }
        if (m.type == SpnavMessage::Type::Motion)
            onMotion(m.axes, now);
        else
            onButton(m.button, m.pressed, now);
        break;
    case SpnavMessage::Type::DeviceRemoved:
        neutralise();
        session.devicePresent = false;
        setLink(InputLinkState::Disconnected, QStringLiteral("3D mouse unplugged (spacenavd still running); waiting for it"));
        break;
    case SpnavMessage::Type::DeviceAdded:
        // No need to drain first: nothing here discards unread events.
        if (!askDeviceName(session))
            lose(session, QStringLiteral("spacenavd did not take our requests; reconnecting (%1)").arg(session.retryText));
        break;
    case SpnavMessage::Type::Reply:
        if (m.request == request::DevNaxes) {
            // The daemon answered our question: alive when we asked, with everything it had
            // forwarded before read. A failed status (no device) is an answer too.
            if (const auto askedAt = session.probe.answered())
                m_latest.refresh(*askedAt);
        } else if (m.request == request::DevName) {
            onDeviceName(session, m);
        }
        break; // SET_EVMASK's answer and anything else: nothing to do
    case SpnavMessage::Type::Other:
        break;
    }
}

// Asks the daemon whether it is alive when a deflection stands and nothing proved it for a
// probe period. Never waits for the answer.
void SpaceMouseInput::probeIfDue(Session &session)
{
    if (!session.client.isOpen() || session.client.protocol() < 1)
        return;
    const Clock::time_point now = Clock::now();
    if (!session.probe.due(now, !m_latest.get().isNeutral()))
        return;
    if (!session.client.request(request::DevNaxes)) {
        lose(session, QStringLiteral("spacenavd stopped taking requests; reconnecting (%1)").arg(session.retryText));
        return;
    }
    session.probe.sent(now);
}

void SpaceMouseInput::serve(Session &session)
{
    SpnavClient &client = session.client;
    session.probe.setPeriod(probePeriod()); // follows teleop.stale_input_ms (ConsoleSystem)
    const bool probing = client.protocol() >= 1 && !m_latest.get().isNeutral();
    const int timeoutMs = session.probe.waitMs(Clock::now(), probing, kPollTimeoutMs);
    pollfd fds[2] = {{client.fd(), POLLIN, 0}, {m_wakeFd, POLLIN, 0}};
    const int ready = ::poll(fds, 2, timeoutMs);
    if (m_stop.load())
        return;
    if (ready == 0)
        session.probe.silentAt(Clock::now()); // awake, and the daemon said nothing
    if (ready > 0 && (fds[0].revents & (POLLIN | POLLHUP | POLLERR))) {
        SpnavMessage m;
        for (int n = 0; n < kMaxMessagesPerWake && client.isOpen(); ++n) {
            const SpnavClient::ReadResult r = client.read(m);
            if (r == SpnavClient::ReadResult::Empty)
                break;
            if (r == SpnavClient::ReadResult::Closed) {
                lose(session, QStringLiteral("spacenavd closed the connection; reconnecting (%1)").arg(session.retryText));
                return;
            }
            handle(session, m);
        }
    }
    probeIfDue(session);
}

void SpaceMouseInput::run()
{
    // The 3D mouse's samples start the loop's extra cycle: their reader is part of input → wire.
    (void)makeThreadRealtime(kInputPriority);

    const int retryMs = static_cast<int>(m_retryInterval.count());
    // Sleeps up to ms, returns true when stop() was requested.
    auto pause = [this](int ms) {
        pollfd p{m_wakeFd, POLLIN, 0};
        ::poll(&p, 1, ms);
        return m_stop.load();
    };

    SpnavClient::blockSigpipeInThisThread(); // a daemon dying mid-write must not kill the process
    std::unique_ptr<SpnavClient> client = SpnavClient::acquire();
    if (!client) {
        setLink(InputLinkState::Disconnected,
                QStringLiteral("another SpaceMouseInput in this process holds the libspnav connection "
                               "(libspnav allows one per process)"));
        while (!pause(60 * 1000)) {
        }
        return;
    }

    Session session{*client, detail::DaemonProbe(probePeriod()), {}, 0, false, {},
                    QStringLiteral("retrying every %1 s").arg(retryMs / 1000.0, 0, 'g', 3)};
    while (!m_stop.load()) {
        if (!client->isOpen()) {
            if (!connectToDaemon(session) && pause(retryMs))
                break;
            continue;
        }
        serve(session);
    }

    neutralise();
    client->close();
    m_protocol.store(-1);
    setLink(InputLinkState::Disconnected, QStringLiteral("stopped"));
}

} // namespace sc::drivers
