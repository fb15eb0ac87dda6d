#pragma once
/// \file fake_spnavd.h
/// A fake spacenavd for tests: an AF_UNIX stream server at a path of the test's choosing that
/// speaks the libspnav 1.0 protocol (see /work/shared/reference/spacenavd-protocol.md):
/// the v1 handshake, DEV_NAME and the other v1 requests, 32-byte motion/button/device events.
/// It can disappear (close everything, unlink the socket) and come back, and freeze (as a daemon
/// stopped with SIGSTOP: it reads, answers and sends nothing, its connections stay open).
/// Plain POSIX sockets on a thread of its own: it answers within the client's 300/400 ms
/// timeouts even while the test's thread is busy.

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

class FakeSpnavd final {
public:
    explicit FakeSpnavd(std::string socketPath);
    ~FakeSpnavd(); ///< stop()

    FakeSpnavd(const FakeSpnavd &) = delete;
    FakeSpnavd &operator=(const FakeSpnavd &) = delete;

    /// Unlinks a stale socket, binds, listens and starts serving. False (with errno) on failure.
    bool start();
    /// Closes every client and the listener, unlinks the socket path, joins the thread.
    void stop();
    bool isRunning() const { return m_running.load(); }
    const std::string &path() const { return m_path; }

    // ---- behaviour (set before clients connect) ----
    /// 1 (default): answer the handshake (protocol v1). 0: stay silent like an old v0 daemon.
    void setProtocolVersion(int version) { m_protocolVersion.store(version); }
    void setDeviceName(const std::string &name);
    /// Without a device, DEV_NAME and DEV_PATH fail (status -1), like spacenavd.
    void setDevicePresent(bool present) { m_devicePresent.store(present); }

    /// Frozen: reads no request, answers nothing, accepts no connection and sends no event (the
    /// send* calls return 0), like a daemon under SIGSTOP; the requests wait in the sockets and
    /// are answered once thawed, as after SIGCONT. Takes effect within a few ms.
    void setFrozen(bool frozen);
    bool isFrozen() const { return m_frozen.load(); }
    /// The next request with \a code is answered only after a motion event \a axes, written
    /// first: the event that arrives while a client waits for an answer (one shot).
    void setMotionBeforeReply(int code, const std::array<int, 6> &axes);

    // ---- events, to every client that completed the handshake; return the clients written ----
    int sendMotion(const std::array<int, 6> &axes, int periodMs = 16);
    int sendButton(int button, bool pressed);
    /// Device add/remove; only to clients whose event mask has the device bit (0x04), as
    /// spacenavd does. Also sets devicePresent.
    int sendDevice(bool added);

    // ---- what happened ----
    int connectionCount() const { return m_connections.load(); } ///< accepted connections
    int handshakeCount() const { return m_handshakes.load(); }   ///< 0x7faa5501 received
    int clientCount() const;                                       ///< currently connected
    /// Requests received, by code (e.g. 0x2000 DEV_NAME); -1: all.
    int requestCount(int code = -1) const;
    std::string clientName() const;      ///< last name from SET_NAME
    std::uint32_t lastEventMask() const; ///< last SET_EVMASK value (0 if none)
    int sensitivityRequests() const;     ///< SET_SENS (v1) or v0 float writes received

    static constexpr std::int32_t kReqTag = 0x7faa0000;

private:
    struct Client {
        int fd = -1;
        std::vector<unsigned char> buf;
        bool handshaken = false;
        int protocol = 0;
        std::uint32_t evmask = 0x03; // spacenavd's default: motion and buttons
        std::string nameInProgress;
    };

    void serve();
    void handleBytes(Client &c);
    void handleRequest(Client &c, const std::int32_t (&rr)[8]);
    void sendString(Client &c, std::int32_t type, const std::string &s);
    static bool writeAll(int fd, const void *data, std::size_t size);
    int broadcast(const std::int32_t (&ev)[8], std::uint32_t needMask);

    std::string m_path;
    int m_listenFd = -1;
    int m_wakePipe[2] = {-1, -1};
    std::thread m_thread;
    std::atomic<bool> m_running{false};
    std::atomic<bool> m_stop{false};

    std::atomic<int> m_protocolVersion{1};
    std::atomic<bool> m_devicePresent{true};
    std::atomic<bool> m_frozen{false};
    std::atomic<int> m_connections{0};
    std::atomic<int> m_handshakes{0};

    mutable std::mutex m_mutex; // guards everything below
    std::vector<Client> m_clients;
    std::string m_deviceName = "3Dconnexion SpaceNavigator (fake)";
    std::map<int, int> m_requests;
    std::string m_clientName;
    std::uint32_t m_lastEvmask = 0;
    int m_sensRequests = 0;
    int m_motionBeforeReplyCode = -1;
    std::array<int, 6> m_motionBeforeReply{};
};
