// The only translation unit that includes spnav.h (and through it Xlib.h). Keep it Qt-free.
#include "spnav_client.h"

#include <spnav.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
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

void SpnavClient::configure(const std::string &clientName)
{
    if (!m_open || spnav_protocol() < 1)
        return;
    spnav_client_name(clientName.c_str());
    // Device add/remove events are not in spacenavd's default mask for a new client.
    spnav_evmask(SPNAV_EVMASK_MOTION | SPNAV_EVMASK_BUTTON | SPNAV_EVMASK_DEV);
    // Deliberately no spnav_sensitivity(): over protocol v1, libspnav 1.0 sends 0 to the daemon.
}

std::string SpnavClient::deviceName()
{
    if (!m_open || spnav_protocol() < 1)
        return {};
    char buf[256] = {};
    const int n = spnav_dev_name(buf, static_cast<int>(sizeof buf));
    if (n <= 0)
        return {};
    return std::string(buf);
}

bool SpnavClient::pollEvent(SpnavEvent &event)
{
    if (!m_open)
        return false;
    spnav_event ev{};
    const int type = spnav_poll_event(&ev);
    if (type == 0)
        return false;
    event = SpnavEvent{};
    switch (type) {
    case SPNAV_EVENT_MOTION:
        event.type = SpnavEvent::Type::Motion;
        event.axes = {ev.motion.x, ev.motion.y, ev.motion.z, ev.motion.rx, ev.motion.ry, ev.motion.rz};
        event.periodMs = static_cast<int>(ev.motion.period);
        break;
    case SPNAV_EVENT_BUTTON:
        event.type = SpnavEvent::Type::Button;
        event.button = ev.button.bnum;
        event.pressed = ev.button.press != 0;
        break;
    case SPNAV_EVENT_DEV:
        event.type = ev.dev.op == SPNAV_DEV_RM ? SpnavEvent::Type::DeviceRemoved
                                               : SpnavEvent::Type::DeviceAdded;
        break;
    default:
        event.type = SpnavEvent::Type::Other;
        break;
    }
    return true;
}

} // namespace sc::drivers::detail
