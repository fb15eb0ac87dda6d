#include "fake_spnavd.h"

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

namespace {

constexpr std::int32_t kChangeProto = 0x5500;
constexpr std::int32_t kSetName = 0x1000;
constexpr std::int32_t kSetSens = 0x1001;
constexpr std::int32_t kGetSens = 0x1002;
constexpr std::int32_t kSetEvmask = 0x1003;
constexpr std::int32_t kGetEvmask = 0x1004;
constexpr std::int32_t kDevName = 0x2000;
constexpr std::int32_t kDevPath = 0x2001;
constexpr std::int32_t kDevNaxes = 0x2002;
constexpr std::int32_t kDevNbuttons = 0x2003;
constexpr std::int32_t kDevUsbid = 0x2004;
constexpr std::int32_t kDevType = 0x2005;
constexpr std::int32_t kStrContBit = 0x10000;
constexpr int kChunk = 24;

} // namespace

FakeSpnavd::FakeSpnavd(std::string socketPath) : m_path(std::move(socketPath)) {}

FakeSpnavd::~FakeSpnavd()
{
    stop();
}

void FakeSpnavd::setDeviceName(const std::string &name)
{
    std::lock_guard lock(m_mutex);
    m_deviceName = name;
}

void FakeSpnavd::setFrozen(bool frozen)
{
    m_frozen.store(frozen);
    if (m_running.load()) {
        const char c = 0;
        [[maybe_unused]] const ssize_t n = ::write(m_wakePipe[1], &c, 1); // re-evaluate at once
    }
}

void FakeSpnavd::setMotionBeforeReply(int code, const std::array<int, 6> &axes)
{
    std::lock_guard lock(m_mutex);
    m_motionBeforeReplyCode = code;
    m_motionBeforeReply = axes;
}

bool FakeSpnavd::start()
{
    if (m_running.load())
        return true;
    sockaddr_un addr{};
    if (m_path.size() >= sizeof addr.sun_path) {
        errno = ENAMETOOLONG;
        return false;
    }
    ::unlink(m_path.c_str());
    m_listenFd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (m_listenFd < 0)
        return false;
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, m_path.c_str(), m_path.size() + 1);
    if (::bind(m_listenFd, reinterpret_cast<sockaddr *>(&addr), sizeof addr) != 0 || ::listen(m_listenFd, 8) != 0
        || ::pipe2(m_wakePipe, O_CLOEXEC | O_NONBLOCK) != 0) {
        const int e = errno;
        ::close(m_listenFd);
        m_listenFd = -1;
        errno = e;
        return false;
    }
    m_stop.store(false);
    m_running.store(true);
    m_thread = std::thread([this] { serve(); });
    return true;
}

void FakeSpnavd::stop()
{
    if (!m_running.load())
        return;
    m_stop.store(true);
    const char c = 1;
    [[maybe_unused]] const ssize_t n = ::write(m_wakePipe[1], &c, 1);
    m_thread.join();
    // Listener first, so nobody connects to a daemon that is going away; then the clients.
    ::unlink(m_path.c_str());
    ::close(m_listenFd);
    {
        std::lock_guard lock(m_mutex);
        for (Client &cl : m_clients)
            ::close(cl.fd);
        m_clients.clear();
    }
    ::close(m_wakePipe[0]);
    ::close(m_wakePipe[1]);
    m_listenFd = m_wakePipe[0] = m_wakePipe[1] = -1;
    m_running.store(false);
}

int FakeSpnavd::clientCount() const
{
    std::lock_guard lock(m_mutex);
    return static_cast<int>(m_clients.size());
}

int FakeSpnavd::requestCount(int code) const
{
    std::lock_guard lock(m_mutex);
    if (code < 0) {
        int total = 0;
        for (const auto &[k, v] : m_requests)
            total += v;
        return total;
    }
    const auto it = m_requests.find(code);
    return it == m_requests.end() ? 0 : it->second;
}

std::string FakeSpnavd::clientName() const
{
    std::lock_guard lock(m_mutex);
    return m_clientName;
}

std::uint32_t FakeSpnavd::lastEventMask() const
{
    std::lock_guard lock(m_mutex);
    return m_lastEvmask;
}

int FakeSpnavd::sensitivityRequests() const
{
    std::lock_guard lock(m_mutex);
    return m_sensRequests;
}

bool FakeSpnavd::writeAll(int fd, const void *data, std::size_t size)
{
    // One send per message: libspnav reads each 32-byte event with a single read().
    const ssize_t n = ::send(fd, data, size, MSG_NOSIGNAL);
    return n == static_cast<ssize_t>(size);
}

int FakeSpnavd::broadcast(const std::int32_t (&ev)[8], std::uint32_t needMask)
{
    std::lock_guard lock(m_mutex);
    if (m_frozen.load())
        return 0; // a stopped daemon sends nothing
    int sent = 0;
    for (Client &c : m_clients) {
        if (c.handshaken && (c.evmask & needMask) == needMask && writeAll(c.fd, ev, sizeof ev))
            ++sent;
    }
    return sent;
}

int FakeSpnavd::sendMotion(const std::array<int, 6> &a, int periodMs)
{
    const std::int32_t ev[8] = {0, a[0], a[1], a[2], a[3], a[4], a[5], periodMs};
    return broadcast(ev, 0x01);
}

int FakeSpnavd::sendButton(int button, bool pressed)
{
    const std::int32_t ev[8] = {pressed ? 1 : 2, button, pressed ? 1 : 0, 0, 0, 0, 0, 0};
    return broadcast(ev, 0x02);
}

int FakeSpnavd::sendDevice(bool added)
{
    m_devicePresent.store(added);
    const std::int32_t ev[8] = {3, added ? 0 : 1, 0, 0x206, 0x046d, 0xc626, 0, 0};
    return broadcast(ev, 0x04);
}

void FakeSpnavd::serve()
{
    while (!m_stop.load()) {
        // Frozen: wait only for the wake pipe (thaw, stop); sockets are left unread.
        const bool frozen = m_frozen.load();
        std::vector<pollfd> fds{{m_wakePipe[0], POLLIN, 0}, {frozen ? -1 : m_listenFd, POLLIN, 0}};
        if (!frozen) {
            std::lock_guard lock(m_mutex);
            for (const Client &c : m_clients)
                fds.push_back({c.fd, POLLIN, 0});
        }
        const int ready = ::poll(fds.data(), fds.size(), 500);
        if (fds[0].revents & POLLIN) {
            char drain[64];
            while (::read(m_wakePipe[0], drain, sizeof drain) > 0) {
            }
        }
        if (ready <= 0 || m_stop.load() || m_frozen.load())
            continue;
        if (fds[1].revents & POLLIN) {
            const int fd = ::accept4(m_listenFd, nullptr, nullptr, SOCK_CLOEXEC);
            if (fd >= 0) {
                std::lock_guard lock(m_mutex);
                m_clients.push_back(Client{fd, {}, false, 0, 0x03, {}});
                m_connections.fetch_add(1);
            }
        }
        std::lock_guard lock(m_mutex);
        for (std::size_t i = 2; i < fds.size(); ++i) {
            if (!(fds[i].revents & (POLLIN | POLLHUP | POLLERR)))
                continue;
            auto it = std::find_if(m_clients.begin(), m_clients.end(), [&](const Client &c) { return c.fd == fds[i].fd; });
            if (it == m_clients.end())
                continue;
            unsigned char tmp[512];
            const ssize_t n = ::recv(it->fd, tmp, sizeof tmp, MSG_DONTWAIT);
            if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
                ::close(it->fd);
                m_clients.erase(it);
                continue;
            }
            if (n > 0) {
                it->buf.insert(it->buf.end(), tmp, tmp + n);
                handleBytes(*it);
            }
        }
    }
}

// Called with m_mutex held.
void FakeSpnavd::handleBytes(Client &c)
{
    for (;;) {
        if (!c.handshaken || c.protocol == 0) {
            if (c.buf.size() < 4)
                return;
            std::int32_t word = 0;
            std::memcpy(&word, c.buf.data(), 4);
            c.buf.erase(c.buf.begin(), c.buf.begin() + 4);
            if (!c.handshaken) {
                c.handshaken = true;
                if (word == (kReqTag | kChangeProto | 1))
                    m_handshakes.fetch_add(1);
                if (word == (kReqTag | kChangeProto | 1) && m_protocolVersion.load() >= 1) {
                    c.protocol = 1;
                    const std::int32_t reply = kReqTag | kChangeProto | 1;
                    writeAll(c.fd, &reply, sizeof reply);
                } else if (word != (kReqTag | kChangeProto | 1)) {
                    ++m_sensRequests; // a v0 client's first word is its sensitivity
                }
            } else {
                ++m_sensRequests; // v0: every 4-byte word is a float sensitivity
            }
            continue;
        }
        if (c.buf.size() < 32)
            return;
        std::int32_t rr[8];
        std::memcpy(rr, c.buf.data(), 32);
        c.buf.erase(c.buf.begin(), c.buf.begin() + 32);
        handleRequest(c, rr);
    }
}

// Called with m_mutex held.
void FakeSpnavd::handleRequest(Client &c, const std::int32_t (&rr)[8])
{
    const std::int32_t code = rr[0] & 0xffff;
    ++m_requests[code];
    if (code == kSetName) {
        // libspnav 1.0 sends SET_NAME untagged, in 24-byte chunks, and expects no reply.
        const std::int32_t rem = rr[7] & 0xffff;
        if (!(rr[7] & kStrContBit))
            c.nameInProgress.clear();
        c.nameInProgress.append(reinterpret_cast<const char *>(&rr[1]), static_cast<std::size_t>(std::min(rem, kChunk)));
        if (rem <= kChunk)
            m_clientName = c.nameInProgress;
        return;
    }
    if ((rr[0] & 0xffff0000) != kReqTag)
        return; // not a request: ignored, as spacenavd does
    if (code == m_motionBeforeReplyCode) {
        m_motionBeforeReplyCode = -1;
        const auto &a = m_motionBeforeReply;
        const std::int32_t ev[8] = {0, a[0], a[1], a[2], a[3], a[4], a[5], 16};
        if (c.handshaken && (c.evmask & 0x01))
            writeAll(c.fd, ev, sizeof ev);
    }
    std::int32_t reply[8] = {rr[0], 0, 0, 0, 0, 0, 0, 0};
    switch (code) {
    case kDevName:
    case kDevPath:
        if (m_devicePresent.load()) {
            sendString(c, rr[0], code == kDevName ? m_deviceName : std::string("/dev/input/event-fake"));
            return;
        }
        reply[7] = -1;
        break;
    case kDevNaxes: reply[1] = 6; break;
    case kDevNbuttons: reply[1] = 2; break;
    case kDevUsbid: reply[1] = 0x046d; reply[2] = 0xc626; break;
    case kDevType: reply[1] = 0x206; break;
    case kSetEvmask:
        c.evmask = static_cast<std::uint32_t>(rr[1]);
        m_lastEvmask = c.evmask;
        break;
    case kGetEvmask: reply[1] = static_cast<std::int32_t>(c.evmask); break;
    case kSetSens: ++m_sensRequests; break;
    case kGetSens: {
        const float one = 1.0f;
        std::memcpy(&reply[1], &one, sizeof one);
        break;
    }
    default: reply[7] = -1; break;
    }
    writeAll(c.fd, reply, sizeof reply);
}

// As spacenavd's proto_send_str: data[6] = length in the first chunk, remaining | 0x10000 after.
void FakeSpnavd::sendString(Client &c, std::int32_t type, const std::string &s)
{
    int len = static_cast<int>(s.size());
    std::int32_t rr[8] = {type, 0, 0, 0, 0, 0, 0, len};
    const char *p = s.data();
    while (len > 0) {
        std::memset(&rr[1], 0, kChunk);
        std::memcpy(&rr[1], p, static_cast<std::size_t>(std::min(len, kChunk)));
        writeAll(c.fd, rr, sizeof rr);
        p += kChunk;
        len -= kChunk;
        rr[7] = len | kStrContBit;
    }
}
