#pragma once
/// \file spnav_client.h
/// A Qt-free C++ wrapper around libspnav 1.0 and the spacenavd socket. spnav.h pulls in Xlib.h
/// (Debian builds libspnav with X11), whose macros (Bool, None, Status, …) break Qt headers (and
/// any C++ name they spell: hence ReadResult::Empty and Outcome, not None and Status), so
/// spnav.h is included only in spnav_client.cpp, and this header includes nothing from libspnav
/// or Qt.
///
/// libspnav opens and closes the connection (socket lookup, protocol handshake, v0 fallback). The
/// stream itself is read and written here, not through spnav_poll_event() and libspnav's request
/// calls: those discard unread socket data before each request (flush_resp, which can lose a
/// motion event such as the "back to zero"), block up to 400 ms for the answer, and
/// spnav_poll_event() swallows an answer that arrives in the stream (it returns 0, "no event", for
/// any message whose type is not an event). Reading the stream ourselves, every message is
/// seen once, in order: events, and the answers to our requests (docs/input.md).
/// libspnav keeps one connection in global state: at most one SpnavClient may exist at a time
/// (acquire()), and all its calls must come from one thread.

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace sc::drivers::detail {

/// spacenavd protocol v1 request codes (the low 16 bits of a request's type).
namespace spnav_request {
inline constexpr int SetName = 0x1000;   ///< client name, 24-byte chunks, no answer
inline constexpr int SetEvmask = 0x1003; ///< data[0] = event mask; answered
inline constexpr int DevName = 0x2000;   ///< answered with the name in chunks, or data[6] < 0 (no device)
inline constexpr int DevNaxes = 0x2002;  ///< answered with data[0] = axes, data[6] < 0 without a device
} // namespace spnav_request

/// Event mask bits for SetEvmask.
inline constexpr std::int32_t kSpnavEvmaskMotion = 0x01;
inline constexpr std::int32_t kSpnavEvmaskButton = 0x02;
inline constexpr std::int32_t kSpnavEvmaskDevice = 0x04;

/// One 32-byte message read from spacenavd: an event, or the answer to a request.
struct SpnavMessage {
    enum class Type { Motion, Button, DeviceAdded, DeviceRemoved, Reply, Other };
    Type type = Type::Other;
    std::array<int, 6> axes{}; ///< raw x y z rx ry rz (Motion)
    int periodMs = 0;          ///< ms since the previous motion event (Motion)
    int button = -1;           ///< button number (Button)
    bool pressed = false;      ///< press (true) or release (Button)
    int request = 0;           ///< the request code answered, e.g. spnav_request::DevNaxes (Reply)
    /// The answer's data[0..6] (Reply): results from data[0]; data[6] is the status (< 0: failed)
    /// or, for a string, its length (first chunk) or the remaining length | 0x10000.
    std::array<std::int32_t, 7> data{};
};

/// Reassembles a string answer (DevName) from its 24-byte chunks.
class SpnavStringReply final {
public:
    enum class Outcome { More, Done, Failed };
    /// Adds the next chunk (a Reply to the string request). Failed: the daemon refused
    /// (data[6] < 0) or the chunks do not fit together.
    Outcome add(const SpnavMessage &chunk);
    const std::string &text() const { return m_text; }

private:
    std::string m_text;
    int m_remaining = -1; // bytes still expected; -1 before the first chunk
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

    /// Right after open(): true when the daemon already closed the connection (recv MSG_PEEK
    /// returns 0) or the socket failed.
    bool peerClosed() const;

    enum class ReadResult {
        Message, ///< \a out holds the next message
        Empty,   ///< no complete message has arrived yet
        Closed   ///< end of file or a socket error; every message received before it came first
    };
    /// The next message from the daemon, without blocking.
    ReadResult read(SpnavMessage &out);

    /// Writes a protocol v1 request (tagged, 32 bytes) without blocking and without waiting for
    /// the answer, which read() delivers in the stream. False when it could not be written whole:
    /// the connection is then unusable (close it). Only when protocol() >= 1.
    bool request(int code, const std::array<std::int32_t, 7> &data = {});
    /// SET_NAME as libspnav 1.0 sends it (untagged 24-byte chunks; spacenavd does not answer).
    bool setClientName(const std::string &name);

private:
    SpnavClient() = default;
    bool sendWhole(const std::int32_t (&msg)[8]);

    bool m_open = false;
    // Bytes read and not yet delivered: whole messages from m_begin, a partial one at the end.
    std::array<unsigned char, 32 * 64> m_buf{};
    std::size_t m_begin = 0;
    std::size_t m_end = 0;
    bool m_closed = false; // end of file or error seen; delivered after the buffered messages
};

} // namespace sc::drivers::detail
