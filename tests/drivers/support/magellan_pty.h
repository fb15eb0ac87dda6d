#pragma once
/// \file magellan_pty.h
/// A pseudo-terminal that plays a serial Magellan SpaceMouse for the real spacenavd (which reads
/// a serial 3D mouse named by `serial = /dev/pts/N` in its configuration; see
/// /work/shared/reference/spacenavd-protocol.md). It answers the daemon's probe (`vQ\r` → a
/// version string with "MAGELLAN") and then reports the axes it is given as `d` packets: at once
/// on every change, and again every 20 ms, as a device that keeps reporting the same state (the
/// daemon forwards only changes, so a held value reaches no client). Its own thread: the daemon
/// wants the probe's answer within 250 ms, whatever the test's thread is doing.

#include <array>
#include <atomic>
#include <mutex>
#include <string>
#include <thread>

class MagellanPty final {
public:
    MagellanPty() = default;
    ~MagellanPty(); ///< stops the thread, closes the master side

    MagellanPty(const MagellanPty &) = delete;
    MagellanPty &operator=(const MagellanPty &) = delete;

    /// Opens the pty and starts serving. False (with errno) on failure.
    bool open();
    /// The device path to give spacenavd, e.g. "/dev/pts/3".
    const std::string &devicePath() const { return m_devicePath; }
    /// True once the daemon asked for the version and got the Magellan answer.
    bool probed() const { return m_probed.load(); }

    /// Raw device values x y z rx ry rz (about ±350 on real devices), sent at once and then
    /// repeated. The daemon negates z and rz.
    void setAxes(const std::array<int, 6> &axes);

    /// A Magellan data packet: "d", 24 characters (4 per axis, most significant nibble first, of
    /// value + 0x8000, each nibble as the device's character for it), CR.
    static std::string dataPacket(const std::array<int, 6> &axes);

private:
    void serve();
    void writePacket(); // with m_mutex held

    int m_master = -1;
    std::string m_devicePath;
    std::thread m_thread;
    std::atomic<bool> m_stop{false};
    std::atomic<bool> m_probed{false};
    std::mutex m_mutex; // guards m_axes and the writes to m_master
    std::array<int, 6> m_axes{};
};
