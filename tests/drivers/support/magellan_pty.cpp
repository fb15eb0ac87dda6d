#include "magellan_pty.h"

#include <cerrno>
#include <chrono>
#include <cstdlib>

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

namespace {

// The Magellan's character for each nibble: its low four bits are the nibble.
constexpr char kNibbles[] = "0AB3D56GH9:K<MN?";
constexpr char kVersion[] = "vMAGELLAN  Version 6.60  3Dconnexion GmbH 05/11/01\r";
constexpr auto kRepeat = std::chrono::milliseconds(20);

} // namespace

MagellanPty::~MagellanPty()
{
    m_stop.store(true);
    if (m_thread.joinable())
        m_thread.join();
    if (m_master >= 0)
        ::close(m_master);
}

bool MagellanPty::open()
{
    m_master = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (m_master < 0)
        return false;
    if (::grantpt(m_master) != 0 || ::unlockpt(m_master) != 0)
        return false;
    const char *name = ::ptsname(m_master);
    if (!name)
        return false;
    m_devicePath = name;
    // Never block: while the daemon is stopped, the pty's buffer fills and packets are dropped,
    // as a real serial line would overrun.
    ::fcntl(m_master, F_SETFL, ::fcntl(m_master, F_GETFL) | O_NONBLOCK);
    m_thread = std::thread([this] { serve(); });
    return true;
}

std::string MagellanPty::dataPacket(const std::array<int, 6> &axes)
{
    std::string p = "d";
    for (const int v : axes) {
        const unsigned u = static_cast<unsigned>(v + 0x8000) & 0xffffU;
        for (int shift = 12; shift >= 0; shift -= 4)
            p += kNibbles[(u >> shift) & 0xfU];
    }
    p += '\r';
    return p;
}

void MagellanPty::setAxes(const std::array<int, 6> &axes)
{
    std::lock_guard lock(m_mutex);
    m_axes = axes;
    if (m_probed.load())
        writePacket();
}

void MagellanPty::writePacket()
{
    const std::string p = dataPacket(m_axes);
    [[maybe_unused]] const ssize_t n = ::write(m_master, p.data(), p.size());
}

void MagellanPty::serve()
{
    std::string heard;
    auto nextRepeat = std::chrono::steady_clock::now();
    while (!m_stop.load()) {
        pollfd p{m_master, POLLIN, 0};
        const int ready = ::poll(&p, 1, 5);
        if (ready > 0 && (p.revents & POLLIN)) {
            char buf[256];
            const ssize_t n = ::read(m_master, buf, sizeof buf);
            if (n > 0) {
                heard.append(buf, static_cast<std::size_t>(n));
                // The daemon first tries a Spaceball ("@RESET", 2 s), then asks a Magellan for its
                // version: answer only that one.
                if (heard.find("vQ\r") != std::string::npos) {
                    std::lock_guard lock(m_mutex);
                    [[maybe_unused]] const ssize_t w = ::write(m_master, kVersion, sizeof kVersion - 1);
                    m_probed.store(true);
                    heard.clear();
                }
                if (heard.size() > 4096)
                    heard.erase(0, heard.size() - 16);
            }
        } else if (ready > 0 && (p.revents & (POLLHUP | POLLERR))) {
            // No process holds the device side (before the daemon opens it, after it died).
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
        const auto now = std::chrono::steady_clock::now();
        if (m_probed.load() && now >= nextRepeat) {
            std::lock_guard lock(m_mutex);
            writePacket();
            nextRepeat = now + kRepeat;
        }
    }
}
