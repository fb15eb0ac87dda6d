// The only translation unit that includes spnav.h (and through it Xlib.h). Keep it Qt-free.
#include "spnav_client.h"

#include <spnav.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include <csignal>
#include <ctime>

#include <pthread.h>
#include <sys/socket.h>
#include <sys/stat.h>

namespace sc::drivers::detail {

namespace {

std::atomic<bool> g_taken{false};

std::string trimmed(const std::string &s)
{
    const auto b = s.find_first_not_of(" \t\r\n");
    if (b == std::string::npos)
        return {};
    const auto e = s.find_last_not_of(" \t\r\n");
    return s.substr(b, e - b + 1);
}

} // namespace

std::unique_ptr<SpnavClient> SpnavClient::acquire()
{
    bool expected = false;
    if (!g_taken.compare_exchange_strong(expected, true))
        return nullptr;
    return std::unique_ptr<SpnavClient>(new SpnavClient);
}

SpnavClient::~SpnavClient()
{
    close();
    g_taken.store(false);
}

std::vector<std::string> SpnavClient::candidatePaths()
{
    std::vector<std::string> paths;
    if (const char *env = std::getenv("SPNAV_SOCKET"); env && *env)
        paths.emplace_back(env);
    // The same "socket = PATH" lookup as libspnav's spnav_open().
    std::ifstream rc("/etc/spnavrc");
    std::string line;
    while (rc && std::getline(rc, line)) {
        const std::string t = trimmed(line);
        if (t.empty() || t.front() == '#' || t.compare(0, 6, "socket") != 0)
            continue;
        const auto eq = t.find('=');
        if (eq == std::string::npos)
            continue;
        const std::string path = trimmed(t.substr(eq + 1));
        if (!path.empty()) {
            paths.push_back(path);
            break;
        }
    }
    paths.emplace_back("/var/run/spnav.sock");
    return paths;
}

bool SpnavClient::anySocketPresent()
{
    for (const std::string &p : candidatePaths()) {
        struct stat st {};
        if (::stat(p.c_str(), &st) == 0 && S_ISSOCK(st.st_mode))
            return true;
    }
    return false;
}

void SpnavClient::blockSigpipeInThisThread()
{
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

void SpnavClient::discardPendingSigpipe()
{
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGPIPE);
    const timespec zero{0, 0};
    while (sigtimedwait(&set, nullptr, &zero) == SIGPIPE) {
    }
}

bool SpnavClient::open()
{
    if (m_open)
        return true;
    m_begin = m_end = 0;
    m_closed = false;
    m_open = spnav_open() == 0;
    discardPendingSigpipe();
    return m_open;
}

void SpnavClient::close()
{
    if (!m_open)
        return;
    spnav_close();
    m_open = false;
    m_begin = m_end = 0;
    m_closed = false;
    discardPendingSigpipe();
}

int SpnavClient::fd() const
{
    return m_open ? spnav_fd() : -1;
}

int SpnavClient::protocol() const
{
    return m_open ? spnav_protocol() : -1;
}

bool SpnavClient::peerClosed() const
{
    if (!m_open)
        return true;
    char c = 0;
    const ssize_t n = ::recv(spnav_fd(), &c, 1, MSG_PEEK | MSG_DONTWAIT);
    if (n > 0)
        return false;
    if (n == 0)
        return true;
    return errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR;
}

namespace {

constexpr std::int32_t kReqTag = 0x7faa0000;
constexpr std::int32_t kStrContinued = 0x10000;
constexpr int kStrChunk = 24;
constexpr int kMaxStringLength = 4096; // longer "strings" are garbage, not a device name

// spacenavd's event types (proto.h UEV_*), the same in protocol v0 and v1.
enum : std::int32_t { kEvMotion = 0, kEvPress = 1, kEvRelease = 2, kEvDevice = 3 };

SpnavMessage decode(const std::int32_t (&m)[8])
{
    SpnavMessage out;
    if ((m[0] & static_cast<std::int32_t>(0xffff0000)) == kReqTag) {
        out.type = SpnavMessage::Type::Reply;
        out.request = m[0] & 0xffff;
        std::memcpy(out.data.data(), &m[1], sizeof(std::int32_t) * 7);
        return out;
    }
    switch (m[0]) {
    case kEvMotion:
        out.type = SpnavMessage::Type::Motion;
        out.axes = {m[1], m[2], m[3], m[4], m[5], m[6]};
        out.periodMs = m[7];
        break;
    case kEvPress:
    case kEvRelease:
        out.type = SpnavMessage::Type::Button;
        out.button = m[1];
        out.pressed = m[0] == kEvPress;
        break;
    case kEvDevice:
        out.type = m[1] == SPNAV_DEV_RM ? SpnavMessage::Type::DeviceRemoved : SpnavMessage::Type::DeviceAdded;
        break;
    default:
        break; // configuration events and anything newer: Other
    }
    return out;
}

} // namespace

SpnavClient::ReadResult SpnavClient::read(SpnavMessage &out)
{
    if (!m_open)
        return ReadResult::Closed;
    constexpr std::size_t kMsg = 32;
    for (;;) {
        if (m_end - m_begin >= kMsg) {
            std::int32_t m[8];
            std::memcpy(m, m_buf.data() + m_begin, kMsg);
            m_begin += kMsg;
            out = decode(m);
            return ReadResult::Message;
        }
        if (m_closed)
            return ReadResult::Closed; // a partial message before the end is dropped with it
        // Keep the partial message at the front, then read as much as fits.
        if (m_begin > 0) {
            std::memmove(m_buf.data(), m_buf.data() + m_begin, m_end - m_begin);
            m_end -= m_begin;
            m_begin = 0;
        }
        const ssize_t n = ::recv(spnav_fd(), m_buf.data() + m_end, m_buf.size() - m_end, MSG_DONTWAIT);
        if (n > 0) {
            m_end += static_cast<std::size_t>(n);
            continue;
        }
        if (n < 0 && errno == EINTR)
            continue;
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
            return ReadResult::Empty;
        m_closed = true; // 0: end of file; other errors: the connection is gone
    }
}

bool SpnavClient::sendWhole(const std::int32_t (&msg)[8])
{
    if (!m_open)
        return false;
    // One send of 32 bytes: spacenavd reads requests in 32-byte units. Never blocks, never raises
    // SIGPIPE; a short write would leave the daemon out of step, so it counts as a failure.
    ssize_t n = -1;
    do {
        n = ::send(spnav_fd(), msg, sizeof msg, MSG_DONTWAIT | MSG_NOSIGNAL);
    } while (n < 0 && errno == EINTR);
    return n == static_cast<ssize_t>(sizeof msg);
}

bool SpnavClient::request(int code, const std::array<std::int32_t, 7> &data)
{
    if (!m_open || spnav_protocol() < 1)
        return false;
    std::int32_t msg[8] = {kReqTag | (code & 0xffff)};
    std::memcpy(&msg[1], data.data(), sizeof(std::int32_t) * 7);
    return sendWhole(msg);
}

bool SpnavClient::setClientName(const std::string &name)
{
    if (!m_open || spnav_protocol() < 1)
        return false;
    // As libspnav 1.0's spnav_client_name(): the type without the tag, data[0..5] the next 24
    // bytes, data[6] the length (first chunk) or the remaining length | 0x10000.
    int remaining = static_cast<int>(std::min<std::size_t>(name.size(), 0xffff));
    const char *p = name.data();
    std::int32_t msg[8] = {spnav_request::SetName, 0, 0, 0, 0, 0, 0, remaining};
    do {
        std::memset(&msg[1], 0, kStrChunk);
        std::memcpy(&msg[1], p, static_cast<std::size_t>(std::min(remaining, kStrChunk)));
        if (!sendWhole(msg))
            return false;
        p += kStrChunk;
        remaining -= kStrChunk;
        msg[7] = remaining | kStrContinued;
    } while (remaining > 0);
    return true;
}

SpnavStringReply::Outcome SpnavStringReply::add(const SpnavMessage &chunk)
{
    const std::int32_t lenField = chunk.data[6];
    if (lenField < 0)
        return Outcome::Failed;
    const bool first = (lenField & kStrContinued) == 0;
    const int len = lenField & 0xffff;
    if (first) {
        m_text.clear();
        m_remaining = len;
    } else if (m_remaining < 0 || len != m_remaining) {
        m_remaining = -1;
        return Outcome::Failed; // a continuation without its start, or out of step
    }
    if (m_remaining > kMaxStringLength) {
        m_remaining = -1;
        return Outcome::Failed;
    }
    const int take = std::min(m_remaining, kStrChunk);
    const char *bytes = reinterpret_cast<const char *>(chunk.data.data());
    m_text.append(bytes, static_cast<std::size_t>(take));
    m_remaining -= take;
    if (m_remaining > 0)
        return Outcome::More;
    // spacenavd pads the last chunk with zeros and may count a terminating zero.
    m_text.resize(std::strlen(m_text.c_str()));
    m_remaining = -1;
    return Outcome::Done;
}

} // namespace sc::drivers::detail
