#pragma once
/// \file spnav_client.h
/// A Qt-free C++ wrapper around libspnav 1.0. spnav.h pulls in Xlib.h (Debian builds libspnav
/// with X11), whose macros (Bool, None, Status, …) break Qt headers, so spnav.h is included only
/// in spnav_client.cpp, and this header includes nothing from libspnav or Qt.
/// libspnav keeps one connection in global state: at most one SpnavClient may exist at a time
/// (acquire()), and all its calls must come from one thread.

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace sc::drivers::detail {

/// One event read from spacenavd.
struct SpnavEvent {
    enum class Type { Motion, Button, DeviceAdded, DeviceRemoved, Other };
    Type type = Type::Other;
    std::array<int, 6> axes{}; ///< raw x y z rx ry rz (Motion)
    int periodMs = 0;          ///< ms since the previous motion event (Motion)
    int button = -1;           ///< button number (Button)
    bool pressed = false;      ///< press (true) or release (Button)
};

class SpnavClient final {
public:
    /// Takes the process-wide libspnav connection; nullptr when another SpnavClient holds it.
    static std::unique_ptr<SpnavClient> acquire();
    ~SpnavClient(); ///< closes the connection and releases the process-wide slot

    SpnavClient(const SpnavClient &) = delete;
    SpnavClient &operator=(const SpnavClient &) = delete;

    /// The socket paths libspnav tries, in its order: $SPNAV_SOCKET, "socket = …" from
    /// /etc/spnavrc, /var/run/spnav.sock.
    static std::vector<std::string> candidatePaths();
    /// True when one of candidatePaths() exists and is a socket. libspnav 1.0 leaks a small
    /// allocation on every failed spnav_open(), so the retry loop only calls open() when this
    /// says a daemon may be listening.
    static bool anySocketPresent();

    /// Blocks SIGPIPE in the calling thread. libspnav writes to its socket without MSG_NOSIGNAL
    /// (e.g. the v0 fallback after a handshake timeout), and a daemon that dies mid-handshake
    /// would otherwise kill the whole process. Call once on the thread that uses the client.
    static void blockSigpipeInThisThread();
    /// Discards a SIGPIPE left pending on this thread by a failed libspnav write.
    static void discardPendingSigpipe();

    /// spnav_open(): connect and negotiate the protocol (up to 300 ms). False on failure.
    bool open();
    void close();
    bool isOpen() const { return m_open; }
    int fd() const;
    int protocol() const;

    /// After the fd polled readable: true when the daemon closed the connection (recv MSG_PEEK
    /// returns 0) or the socket failed. libspnav 1.0 itself keeps reporting "no event".
    bool peerClosed() const;

    /// Protocol v1 set-up: client name and event mask (motion, buttons, device add/remove).
    void configure(const std::string &clientName);
    /// Device name (protocol v1). Empty when unavailable (v0, no device, or timeout).
    /// \note libspnav discards unread socket data before each request: drain events first.
    std::string deviceName();

    /// spnav_poll_event(): one pending event, without blocking. False when none.
    bool pollEvent(SpnavEvent &event);

private:
    SpnavClient() = default;
    bool m_open = false;
};

} // namespace sc::drivers::detail
