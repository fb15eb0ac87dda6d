#pragma once
/// \file dds_bridge.h
/// The console as a ROS 2-compatible DDS participant (Eclipse Cyclone DDS, C API): it publishes
/// the robot's state under CRTK names (measured_js, setpoint_js, measured_cp, operating_state, …)
/// on ROS 2's topic names and types, and — only with dds.accept_commands on and the operator's
/// grant — takes servo_jp, servo_cp and state_command as supervisor requests with origin "dds".
/// ROS 2 is not needed on the console. See docs/dds.md for the topics, types, QoS and units.
///
/// Threads: one bridge thread waits on a DDS waitset (commands) with the publication deadline as
/// its timeout; it reads the loop's cycle snapshot (ControlLoop::cycleSnapshot, which the loop
/// fills with try-lock) and never makes the loop wait. Commands go through the loop's request
/// queue, its remote-target slot (lock-free for the loop) and ControlLoop::emergencyStop, the
/// one supervised motion path.

#include "sc/drivers/config.h"

#include <QByteArray>
#include <QString>

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

namespace sc::drivers {

class ControlLoop;
class EventLog;

/// What the bridge did since it started (thread-safe counters).
struct DdsBridgeStats {
    std::uint64_t statesPublished = 0;   ///< measured_js samples written
    std::uint64_t servoAccepted = 0;     ///< servo_jp / servo_cp targets passed to the loop
    std::uint64_t servoRefused = 0;      ///< servo targets refused (no grant, malformed, outside the limits)
    std::uint64_t commandsAccepted = 0;  ///< state_command requests passed to the loop (estop included)
    std::uint64_t commandsRefused = 0;   ///< state_command refused (no grant, unknown)
};

class DdsBridge final {
public:
    /// \a loop and \a log must outlive the bridge (\a log may be null).
    DdsBridge(const Config &config, ControlLoop *loop, EventLog *log);
    ~DdsBridge();
    DdsBridge(const DdsBridge &) = delete;
    DdsBridge &operator=(const DdsBridge &) = delete;

    /// Creates the DDS domain (from cycloneConfigXml(), unless this process already made that
    /// domain), the participant, topics, writers and — with dds.accept_commands — the readers,
    /// then starts the bridge thread. False with a reason when DDS refuses.
    bool start(QString *error = nullptr);
    /// Stops the thread and deletes the participant (and the domain, when the bridge made it).
    void stop();
    bool isRunning() const { return m_running.load(); }
    DdsBridgeStats stats() const;

    /// The Cyclone DDS configuration the bridge uses: one network interface (\a interface: an
    /// address such as 127.0.0.1, or an interface name), and on loopback no multicast, with
    /// unicast discovery of the participants on 127.0.0.1 (works where lo has no multicast route,
    /// e.g. a container). The same text works as CYCLONEDDS_URI for other Cyclone programs.
    static QByteArray cycloneConfigXml(const QString &interface);
    /// "rt/<ns>/<topic>": the DDS name ROS 2 gives the topic /<ns>/<topic>.
    static std::string topicName(const QString &ns, const char *topic);

private:
    struct Dds;
    void run();

    Config m_config;
    ControlLoop *m_loop;
    EventLog *m_log;
    std::unique_ptr<Dds> m_dds;
    std::atomic<bool> m_running{false};
    std::thread m_thread;
};

} // namespace sc::drivers
