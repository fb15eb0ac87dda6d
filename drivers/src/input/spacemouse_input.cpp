#include "sc/drivers/spacemouse_input.h"
#include "sc/drivers/realtime.h"

#include "spnav_client.h"

#include <QStringList>

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>

namespace sc::drivers {

namespace {

constexpr int kMaxEventsPerWake = 256; // bounded work per wake-up, then re-check stop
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

void SpaceMouseInput::onMotion(const std::array<int, 6> &raw)
{
    const double fs = m_fullScale.load();
    InputSample s = m_latest.get();
    s.time = std::chrono::steady_clock::now();
    for (int i = 0; i < InputAxisCount; ++i)
        s.axes[i] = clampUnit(raw[i] / fs);
    emit sampleReceived(m_latest.publish(s));
}

void SpaceMouseInput::onButton(int button, bool pressed)
{
    if (button < 0 || button > 31)
        return; // the mask has 32 bits; higher buttons cannot be assigned anyway
    InputSample s = m_latest.get();
    const std::uint32_t bit = 1U << button;
    const bool was = (s.buttons & bit) != 0;
    s.buttons = pressed ? (s.buttons | bit) : (s.buttons & ~bit);
    s.time = std::chrono::steady_clock::now();
    s = m_latest.publish(s);
    if (was != pressed)
        emit buttonChanged(button, pressed);
    emit sampleReceived(s);
}

void SpaceMouseInput::run()
{
    // The 3D mouse's samples start the loop's extra cycle: their reader is part of input → wire.
    (void)makeThreadRealtime(kInputPriority);
    using detail::SpnavClient;
    using detail::SpnavEvent;

    const int retryMs = static_cast<int>(m_retryInterval.count());
    const QString retryText = QStringLiteral("retrying every %1 s").arg(retryMs / 1000.0, 0, 'g', 3);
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

    bool devicePresent = false;
    QString connectedDetail;
    auto lookUpDevice = [&] {
        const std::string devName = client->deviceName();
        const int proto = client->protocol();
        if (proto >= 1 && devName.empty()) {
            devicePresent = false;
            setLink(InputLinkState::Disconnected,
                    QStringLiteral("spacenavd running (protocol %1), no 3D mouse connected").arg(proto));
            return;
        }
        setDeviceName(devName.empty() ? QStringLiteral("3D mouse (spacenavd protocol v%1)").arg(proto)
                                      : QString::fromStdString(devName));
        devicePresent = true;
        connectedDetail = QStringLiteral("%1 via spacenavd protocol %2").arg(name()).arg(proto);
        setLink(InputLinkState::Connected, connectedDetail);
    };
    auto lose = [&](const QString &why) {
        neutralise();
        client->close();
        m_protocol.store(-1);
        devicePresent = false;
        setLink(InputLinkState::Disconnected, why);
    };

    while (!m_stop.load()) {
        if (!client->isOpen()) {
            if (!SpnavClient::anySocketPresent()) {
                setLink(InputLinkState::Disconnected,
                        QStringLiteral("spacenavd not running (no socket at %1); %2").arg(pathList(), retryText));
                if (pause(retryMs))
                    break;
                continue;
            }
            setLink(InputLinkState::Connecting, QStringLiteral("connecting to spacenavd"));
            // A daemon that died during the handshake can leave libspnav "open" on a dead
            // socket (it falls back to v0 after the 300 ms timeout): check before trusting it.
            if (!client->open() || client->peerClosed()) {
                client->close();
                setLink(InputLinkState::Disconnected,
                        QStringLiteral("spacenavd socket found but connecting failed (%1); %2")
                            .arg(pathList(), retryText));
                if (pause(retryMs))
                    break;
                continue;
            }
            m_connections.fetch_add(1);
            m_protocol.store(client->protocol());
            client->configure("surgeon-console");
            lookUpDevice();
            continue;
        }

        pollfd fds[2] = {{client->fd(), POLLIN, 0}, {m_wakeFd, POLLIN, 0}};
        const int ready = ::poll(fds, 2, kPollTimeoutMs);
        if (m_stop.load())
            break;
        if (ready <= 0 || !(fds[0].revents & (POLLIN | POLLHUP | POLLERR)))
            continue;
        // libspnav 1.0 reports a closed daemon socket as "no event" forever: look for EOF ourselves.
        if (client->peerClosed()) {
            lose(QStringLiteral("spacenavd closed the connection; reconnecting (%1)").arg(retryText));
            continue;
        }
        bool deviceAdded = false;
        SpnavEvent ev;
        for (int n = 0; n < kMaxEventsPerWake && client->pollEvent(ev); ++n) {
            switch (ev.type) {
            case SpnavEvent::Type::Motion:
            case SpnavEvent::Type::Button:
                if (!devicePresent) { // an event proves a device is there (e.g. v0, missed add)
                    devicePresent = true;
                    setLink(InputLinkState::Connected,
                            connectedDetail.isEmpty() ? QStringLiteral("%1 via spacenavd").arg(name()) : connectedDetail);
                }
                if (ev.type == SpnavEvent::Type::Motion)
                    onMotion(ev.axes);
                else
                    onButton(ev.button, ev.pressed);
                break;
            case SpnavEvent::Type::DeviceRemoved:
                neutralise();
                devicePresent = false;
                deviceAdded = false;
                setLink(InputLinkState::Disconnected,
                        QStringLiteral("3D mouse unplugged (spacenavd still running); waiting for it"));
                break;
            case SpnavEvent::Type::DeviceAdded:
                deviceAdded = true;
                break;
            case SpnavEvent::Type::Other:
                break;
            }
        }
        // Ask for the new device's name only once the queue is drained: libspnav discards unread
        // socket data before every request.
        if (deviceAdded)
            lookUpDevice();
    }

    neutralise();
    client->close();
    m_protocol.store(-1);
    setLink(InputLinkState::Disconnected, QStringLiteral("stopped"));
}

} // namespace sc::drivers
