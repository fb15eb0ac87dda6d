#include "sc/drivers/dds_bridge.h"

#include "sc/core/teleop.h"
#include "sc/drivers/control_loop.h"
#include "sc/drivers/event_log.h"

#include <dds/dds.h>

#include "crtk_msgs.h"
#include "geometry_msgs.h"
#include "sensor_msgs.h"
#include "std_msgs.h"

#include <QHostAddress>
#include <QJsonObject>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>

namespace sc::drivers {

namespace {

using Clock = std::chrono::steady_clock;
using WallClock = std::chrono::system_clock;

// CRTK joint names of the robot (docs/dds.md) and of the instrument's wrist.
char kQ1[] = "q1_rotation";
char kQ2[] = "q2_rail";
char kQ3[] = "q3_insertion";
char kRoll[] = "roll";
char kPitch[] = "pitch";
char kYaw[] = "yaw";
char kJaw[] = "jaw";
char kFrameBase[] = "rcm";
char kFrameNone[] = "";

/// A log line for a stream of remote commands: the first of a kind at once, then how many more
/// once a second (a 1 kHz stream of refusals must not flood the event log).
class RateLimitedLog {
public:
    RateLimitedLog(EventLog *log, EventKind kind, QString what) : m_log(log), m_kind(kind), m_what(std::move(what)) {}

    void note(const QString &reason, Clock::time_point now)
    {
        if (!m_log)
            return;
        if (!m_active || now - m_lastLine >= std::chrono::seconds(5)) {
            // The first one of a stream (or after a quiet spell): in full.
            flush(now);
            m_log->log(m_kind, QStringLiteral("dds"), m_what + QStringLiteral(": ") + reason,
                       QJsonObject{{QStringLiteral("origin"), QStringLiteral("dds")}});
            m_active = true;
            m_lastLine = now;
            m_windowStart = now;
            m_count = 0;
            return;
        }
        ++m_count;
        m_lastReason = reason;
        m_lastLine = now;
        tick(now);
    }
    /// Writes the count once a second.
    void tick(Clock::time_point now)
    {
        if (m_active && m_count > 0 && now - m_windowStart >= std::chrono::seconds(1))
            flush(now);
    }

private:
    void flush(Clock::time_point now)
    {
        if (m_count > 0 && m_log)
            m_log->log(m_kind, QStringLiteral("dds"),
                       QStringLiteral("%1: %2 more in the last %3 s (last: %4)")
                           .arg(m_what)
                           .arg(m_count)
                           .arg(std::chrono::duration<double>(now - m_windowStart).count(), 0, 'f', 1)
                           .arg(m_lastReason),
                       QJsonObject{{QStringLiteral("origin"), QStringLiteral("dds")}, {QStringLiteral("count"), static_cast<qint64>(m_count)}});
        m_count = 0;
        m_windowStart = now;
    }

    EventLog *m_log;
    EventKind m_kind;
    QString m_what;
    bool m_active = false;
    std::uint64_t m_count = 0;
    QString m_lastReason;
    Clock::time_point m_windowStart{}, m_lastLine{};
};

dds_qos_t *sensorDataQos()
{
    // ROS 2's rmw_qos_profile_sensor_data: best effort, volatile, keep last 5.
    dds_qos_t *q = dds_create_qos();
    dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 5);
    return q;
}

dds_qos_t *defaultQos()
{
    // ROS 2's rmw_qos_profile_default: reliable, volatile, keep last 10.
    dds_qos_t *q = dds_create_qos();
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
    dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 10);
    return q;
}

builtin_interfaces_msg_dds__Time_ rosTime(WallClock::time_point t)
{
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
    builtin_interfaces_msg_dds__Time_ out{};
    out.sec = static_cast<std::int32_t>(ns / 1'000'000'000);
    out.nanosec = static_cast<std::uint32_t>(ns % 1'000'000'000);
    return out;
}

const char *crtkState(core::SystemState s)
{
    switch (s) {
    case core::SystemState::Disconnected:
    case core::SystemState::Connected: return "DISABLED";
    case core::SystemState::Enabled:
    case core::SystemState::Homing:
    case core::SystemState::Ready:
    case core::SystemState::Teleoperation:
    case core::SystemState::Moving: return "ENABLED";
    case core::SystemState::Fault:
    case core::SystemState::EStop: return "FAULT";
    }
    return "FAULT";
}

QString trimmedString(const char *s, std::size_t max)
{
    if (!s)
        return {};
    return QString::fromUtf8(s, static_cast<qsizetype>(strnlen(s, max))).trimmed();
}

} // namespace

struct DdsBridge::Dds {
    dds_entity_t domain = 0;  ///< ours to delete (0: the process had made it already)
    dds_entity_t participant = 0;
    dds_entity_t waitset = 0;
    dds_entity_t stopGuard = 0;
    dds_entity_t measuredJs = 0, setpointJs = 0, measuredCp = 0, measuredCv = 0, operatingState = 0, linkHealth = 0,
                 jawJs = 0, wristJs = 0;
    dds_entity_t servoJp = 0, servoCp = 0, stateCommand = 0;

    std::atomic<std::uint64_t> statesPublished{0}, servoAccepted{0}, servoRefused{0}, commandsAccepted{0}, commandsRefused{0};
};

DdsBridge::DdsBridge(const Config &config, ControlLoop *loop, EventLog *log)
    : m_config(config), m_loop(loop), m_log(log), m_dds(std::make_unique<Dds>())
{
}

DdsBridge::~DdsBridge()
{
    stop();
}

std::string DdsBridge::topicName(const QString &ns, const char *topic)
{
    return "rt/" + ns.toStdString() + "/" + topic;
}

QByteArray DdsBridge::cycloneConfigXml(const QString &interface)
{
    QHostAddress address;
    const bool isAddress = address.setAddress(interface);
    const bool loopback = isAddress ? address.isLoopback() : interface == QLatin1String("lo");
    const QString nic = isAddress ? QStringLiteral("<NetworkInterface address=\"%1\"/>").arg(interface)
                                  : QStringLiteral("<NetworkInterface name=\"%1\"/>").arg(interface);
    // On loopback: no multicast (lo usually has none, and a container may have no route for it);
    // participants find each other by unicast to the ports of participant indices 0..31 on
    // 127.0.0.1. Elsewhere Cyclone's defaults (SPDP multicast), as ROS 2 machines expect.
    QString discovery;
    QString multicast;
    if (loopback) {
        multicast = QStringLiteral("<AllowMulticast>false</AllowMulticast>");
        discovery = QStringLiteral("<Discovery><ParticipantIndex>auto</ParticipantIndex>"
                                   "<MaxAutoParticipantIndex>31</MaxAutoParticipantIndex>"
                                   "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>");
    }
    return QStringLiteral("<CycloneDDS><Domain id=\"any\"><General><Interfaces>%1</Interfaces>%2</General>%3"
                          "</Domain></CycloneDDS>")
        .arg(nic, multicast, discovery)
        .toUtf8();
}

DdsBridgeStats DdsBridge::stats() const
{
    DdsBridgeStats s;
    s.statesPublished = m_dds->statesPublished.load();
    s.servoAccepted = m_dds->servoAccepted.load();
    s.servoRefused = m_dds->servoRefused.load();
    s.commandsAccepted = m_dds->commandsAccepted.load();
    s.commandsRefused = m_dds->commandsRefused.load();
    return s;
}

bool DdsBridge::start(QString *error)
{
    if (m_running.load())
        return true;
    Dds &d = *m_dds;
    auto fail = [&](const QString &what, dds_return_t rc) {
        const QString why = QStringLiteral("DDS: %1: %2").arg(what, QString::fromUtf8(dds_strretcode(rc)));
        if (error)
            *error = why;
        if (m_log)
            m_log->log(EventKind::Fault, QStringLiteral("dds"), why);
        if (d.participant > 0)
            dds_delete(d.participant);
        if (d.domain > 0)
            dds_delete(d.domain);
        d.participant = d.domain = 0;
        d.measuredJs = d.setpointJs = d.measuredCp = d.measuredCv = d.operatingState = d.linkHealth = d.jawJs = d.wristJs = 0;
        d.servoJp = d.servoCp = d.stateCommand = d.waitset = d.stopGuard = 0;
        return false;
    };
    const auto domainId = static_cast<dds_domainid_t>(m_config.dds.domainId);
    const QByteArray xml = cycloneConfigXml(m_config.dds.interface);
    const dds_entity_t domain = dds_create_domain(domainId, xml.constData());
    if (domain > 0)
        d.domain = domain;
    else if (domain != DDS_RETCODE_PRECONDITION_NOT_MET) // already made in this process: join it
        return fail(QStringLiteral("cannot create domain %1 on %2").arg(m_config.dds.domainId).arg(m_config.dds.interface), domain);
    d.participant = dds_create_participant(domainId, nullptr, nullptr);
    if (d.participant < 0)
        return fail(QStringLiteral("cannot create the participant"), d.participant);

    dds_qos_t *sensor = sensorDataQos();
    dds_qos_t *reliable = defaultQos();
    const QString &ns = m_config.dds.ns;
    auto writer = [&](const dds_topic_descriptor_t *desc, const char *name, dds_qos_t *qos) -> dds_entity_t {
        const dds_entity_t topic = dds_create_topic(d.participant, desc, topicName(ns, name).c_str(), nullptr, nullptr);
        if (topic < 0)
            return topic;
        return dds_create_writer(d.participant, topic, qos, nullptr);
    };
    auto reader = [&](const dds_topic_descriptor_t *desc, const char *name, dds_qos_t *qos) -> dds_entity_t {
        const dds_entity_t topic = dds_create_topic(d.participant, desc, topicName(ns, name).c_str(), nullptr, nullptr);
        if (topic < 0)
            return topic;
        return dds_create_reader(d.participant, topic, qos, nullptr);
    };
    const bool wrist = m_config.robot.activeTool == core::ToolKind::Instrument;
    struct Want {
        dds_entity_t *entity;
        dds_entity_t value;
        const char *name;
    };
    std::array<Want, 11> wants{{
        {&d.measuredJs, writer(&sensor_msgs_msg_dds__JointState__desc, "measured_js", sensor), "measured_js"},
        {&d.setpointJs, writer(&sensor_msgs_msg_dds__JointState__desc, "setpoint_js", sensor), "setpoint_js"},
        {&d.measuredCp, writer(&geometry_msgs_msg_dds__PoseStamped__desc, "measured_cp", sensor), "measured_cp"},
        {&d.measuredCv, writer(&geometry_msgs_msg_dds__TwistStamped__desc, "measured_cv", sensor), "measured_cv"},
        {&d.operatingState, writer(&crtk_msgs_msg_dds__OperatingState__desc, "operating_state", reliable), "operating_state"},
        {&d.linkHealth, writer(&std_msgs_msg_dds__String__desc, "link_health", reliable), "link_health"},
        {&d.jawJs, wrist ? writer(&sensor_msgs_msg_dds__JointState__desc, "jaw/measured_js", sensor) : 0, "jaw/measured_js"},
        {&d.wristJs, wrist ? writer(&sensor_msgs_msg_dds__JointState__desc, "wrist/measured_js", sensor) : 0, "wrist/measured_js"},
        // Servo streams: best effort, so that both a best-effort and a reliable writer match.
        {&d.servoJp, m_config.dds.acceptCommands ? reader(&sensor_msgs_msg_dds__JointState__desc, "servo_jp", sensor) : 0, "servo_jp"},
        {&d.servoCp, m_config.dds.acceptCommands ? reader(&geometry_msgs_msg_dds__PoseStamped__desc, "servo_cp", sensor) : 0, "servo_cp"},
        {&d.stateCommand, m_config.dds.acceptCommands ? reader(&std_msgs_msg_dds__String__desc, "state_command", reliable) : 0, "state_command"},
    }};
    dds_delete_qos(sensor);
    dds_delete_qos(reliable);
    for (const Want &w : wants) {
        if (w.value < 0)
            return fail(QStringLiteral("cannot create %1").arg(QString::fromLatin1(w.name)), w.value);
        *w.entity = w.value;
    }
    d.waitset = dds_create_waitset(d.participant);
    d.stopGuard = dds_create_guardcondition(d.participant);
    if (d.waitset < 0 || d.stopGuard < 0)
        return fail(QStringLiteral("cannot create the waitset"), d.waitset < 0 ? d.waitset : d.stopGuard);
    dds_waitset_attach(d.waitset, d.stopGuard, 0);
    for (dds_entity_t r : {d.servoJp, d.servoCp, d.stateCommand}) {
        if (r <= 0)
            continue;
        dds_set_status_mask(r, DDS_DATA_AVAILABLE_STATUS);
        dds_waitset_attach(d.waitset, r, r);
    }
    if (m_log)
        m_log->log(EventKind::Info, QStringLiteral("dds"),
                   QStringLiteral("DDS bridge on domain %1, interface %2, namespace /%3, %4 Hz; remote commands %5")
                       .arg(m_config.dds.domainId)
                       .arg(m_config.dds.interface, ns)
                       .arg(m_config.dds.rateHz)
                       .arg(m_config.dds.acceptCommands ? QStringLiteral("accepted with the operator's grant (unauthenticated: docs/dds.md)")
                                                        : QStringLiteral("not subscribed")),
                   QJsonObject{{QStringLiteral("domain_id"), m_config.dds.domainId},
                               {QStringLiteral("interface"), m_config.dds.interface},
                               {QStringLiteral("namespace"), ns},
                               {QStringLiteral("rate_hz"), m_config.dds.rateHz},
                               {QStringLiteral("accept_commands"), m_config.dds.acceptCommands}});
    m_running = true;
    m_thread = std::thread([this] { run(); });
    return true;
}

void DdsBridge::stop()
{
    if (m_running.exchange(false)) {
        dds_set_guardcondition(m_dds->stopGuard, true);
        if (m_thread.joinable())
            m_thread.join();
    }
    Dds &d = *m_dds;
    if (d.participant > 0)
        dds_delete(d.participant);
    if (d.domain > 0)
        dds_delete(d.domain);
    d.participant = d.domain = 0;
}

void DdsBridge::run()
{
    Dds &d = *m_dds;
    const core::Kinematics &kin = m_loop->kinematics();
    const core::TeleopMapper frames(kin, core::TeleopParams{});
    const bool wrist = m_config.robot.activeTool == core::ToolKind::Instrument;
    const auto period = std::chrono::nanoseconds(1'000'000'000LL / std::clamp(m_config.dds.rateHz, 1, 1000));
    RateLimitedLog servoRefusedLog(m_log, EventKind::Operator, QStringLiteral("remote servo command refused"));
    RateLimitedLog servoAcceptedLog(m_log, EventKind::Operator, QStringLiteral("remote servo command accepted"));
    RateLimitedLog commandRefusedLog(m_log, EventKind::Operator, QStringLiteral("remote state_command refused"));
    auto lastEngage = Clock::now() - std::chrono::seconds(10);
    std::uint64_t lastCycles = 0;
    core::SystemState lastState = core::SystemState::Disconnected;
    bool lastGrant = false;
    auto nextState = Clock::now();
    auto nextPublish = Clock::now();
    std::array<dds_attach_t, 4> triggered{};

    // --- commands -----------------------------------------------------------------------
    auto granted = [&] { return m_config.dds.acceptCommands && m_loop->remoteGranted(); };
    auto acceptTarget = [&](const Eigen::Vector3d &q, const char *topic, Clock::time_point now) {
        int joint = -1;
        if (!q.allFinite()) {
            ++d.servoRefused;
            servoRefusedLog.note(QStringLiteral("%1: a target is not finite").arg(QLatin1String(topic)), now);
            return;
        }
        if (!kin.withinLimits(q, core::LimitSet::Soft, &joint)) {
            ++d.servoRefused;
            servoRefusedLog.note(QStringLiteral("%1: q%2 target outside its soft limits").arg(QLatin1String(topic)).arg(joint + 1), now);
            return;
        }
        m_loop->setRemoteTarget(q);
        ++d.servoAccepted;
        servoAcceptedLog.note(QStringLiteral("%1 (q %2, %3, %4)").arg(QLatin1String(topic)).arg(q[0], 0, 'f', 4).arg(q[1], 0, 'f', 4).arg(q[2], 0, 'f', 4), now);
        // The stream starts teleoperation from Ready: a supervisor request like any other.
        if (now - lastEngage >= std::chrono::milliseconds(500) && m_loop->cycleSnapshot().state == core::SystemState::Ready) {
            lastEngage = now;
            m_loop->request(core::Request::EngageTeleop, QStringLiteral("dds"));
        }
    };
    auto takeServoJp = [&](Clock::time_point now) {
        void *samples[16] = {};
        dds_sample_info_t infos[16];
        const int n = dds_take(d.servoJp, samples, infos, 16, 16);
        for (int i = 0; i < n; ++i) {
            if (!infos[i].valid_data)
                continue;
            const auto *m = static_cast<const sensor_msgs_msg_dds__JointState_ *>(samples[i]);
            if (!granted()) {
                ++d.servoRefused;
                servoRefusedLog.note(QStringLiteral("servo_jp: the operator has not granted remote control"), now);
                continue;
            }
            // By name when names are given, else in the order q1, q2, q3.
            Eigen::Vector3d q = Eigen::Vector3d::Constant(std::nan(""));
            const char *names[3] = {kQ1, kQ2, kQ3};
            bool ok = m->position._length == 3;
            if (ok && m->name._length == 3) {
                for (std::uint32_t k = 0; k < 3; ++k) {
                    int slot = -1;
                    for (int j = 0; j < 3; ++j)
                        if (m->name._buffer[k] && std::strcmp(m->name._buffer[k], names[j]) == 0)
                            slot = j;
                    if (slot < 0)
                        ok = false;
                    else
                        q[slot] = m->position._buffer[k];
                }
            } else if (ok && m->name._length == 0) {
                for (int j = 0; j < 3; ++j)
                    q[j] = m->position._buffer[j];
            } else {
                ok = false;
            }
            if (!ok) {
                ++d.servoRefused;
                servoRefusedLog.note(QStringLiteral("servo_jp: expected 3 positions, named q1_rotation, q2_rail, q3_insertion or unnamed in that order"), now);
                continue;
            }
            acceptTarget(q, "servo_jp", now);
        }
        if (n > 0)
            dds_return_loan(d.servoJp, samples, n);
    };
    auto takeServoCp = [&](Clock::time_point now) {
        void *samples[16] = {};
        dds_sample_info_t infos[16];
        const int n = dds_take(d.servoCp, samples, infos, 16, 16);
        for (int i = 0; i < n; ++i) {
            if (!infos[i].valid_data)
                continue;
            const auto *m = static_cast<const geometry_msgs_msg_dds__PoseStamped_ *>(samples[i]);
            if (!granted()) {
                ++d.servoRefused;
                servoRefusedLog.note(QStringLiteral("servo_cp: the operator has not granted remote control"), now);
                continue;
            }
            // The tip position relative to the RCM, in the base frame's axes [m]; the orientation
            // follows from it (3 DOF through the RCM) and is ignored.
            const Eigen::Vector3d tip = kin.params().rcm + Eigen::Vector3d(m->pose.position.x, m->pose.position.y, m->pose.position.z);
            const core::IkResult ik = kin.inverse(tip, core::LimitSet::Soft);
            if (ik.status != core::KinematicsStatus::Ok) {
                ++d.servoRefused;
                servoRefusedLog.note(QStringLiteral("servo_cp: tip position not reachable inside the soft limits (%1)")
                                         .arg(QString::fromLatin1(core::describe(ik.status))),
                                     now);
                continue;
            }
            acceptTarget(ik.q, "servo_cp", now);
        }
        if (n > 0)
            dds_return_loan(d.servoCp, samples, n);
    };
    auto takeStateCommand = [&](Clock::time_point now) {
        void *samples[16] = {};
        dds_sample_info_t infos[16];
        const int n = dds_take(d.stateCommand, samples, infos, 16, 16);
        for (int i = 0; i < n; ++i) {
            if (!infos[i].valid_data)
                continue;
            const auto *m = static_cast<const std_msgs_msg_dds__String_ *>(samples[i]);
            const QString cmd = trimmedString(m->data, 64).toLower();
            if (cmd == QLatin1String("estop")) {
                // Always: stopping is never refused, grant or not.
                m_loop->emergencyStop(QStringLiteral("dds"));
                ++d.commandsAccepted;
                if (m_log)
                    m_log->log(EventKind::Operator, QStringLiteral("dds"), QStringLiteral("remote state_command accepted: estop"),
                               QJsonObject{{QStringLiteral("origin"), QStringLiteral("dds")}});
                continue;
            }
            const bool known = cmd == QLatin1String("enable") || cmd == QLatin1String("disable") || cmd == QLatin1String("home");
            if (!known) {
                ++d.commandsRefused;
                commandRefusedLog.note(QStringLiteral("'%1' is not one of enable, disable, home, estop").arg(cmd.left(32)), now);
                continue;
            }
            if (!granted()) {
                ++d.commandsRefused;
                commandRefusedLog.note(QStringLiteral("%1: the operator has not granted remote control").arg(cmd), now);
                continue;
            }
            std::uint32_t id = 0;
            if (cmd == QLatin1String("enable"))
                id = m_loop->request(core::Request::Enable, QStringLiteral("dds"));
            else if (cmd == QLatin1String("disable"))
                id = m_loop->request(core::Request::Disable, QStringLiteral("dds"));
            else
                id = m_loop->requestHome(core::kHomeAll, QStringLiteral("dds"));
            if (id == 0) { // the loop's request queue was full: the command never reached the supervisor
                ++d.commandsRefused;
                commandRefusedLog.note(QStringLiteral("%1: the control loop's request queue is full").arg(cmd), now);
                continue;
            }
            ++d.commandsAccepted;
            if (m_log) // the supervisor's decision follows in the log ("… by dds: accepted / refused, …")
                m_log->log(EventKind::Operator, QStringLiteral("dds"), QStringLiteral("remote state_command passed to the supervisor: %1").arg(cmd),
                           QJsonObject{{QStringLiteral("origin"), QStringLiteral("dds")}, {QStringLiteral("request_id"), static_cast<qint64>(id)}});
        }
        if (n > 0)
            dds_return_loan(d.stateCommand, samples, n);
    };

    // --- state --------------------------------------------------------------------------
    auto publish = [&](Clock::time_point now) {
        const core::CycleSnapshot s = m_loop->cycleSnapshot();
        const bool fresh = s.cycles != lastCycles;
        lastCycles = s.cycles;
        const WallClock::time_point wallNow = WallClock::now();
        // The PLC image's time: the cycle's, less the image's age at that cycle.
        const auto snapTime = m_loop->startTime() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s.t));
        const auto imageAge = std::chrono::duration_cast<WallClock::duration>(
            (now - snapTime) + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(std::max(0.0, s.robot.ageS))));
        std_msgs_msg_dds__Header_ header{};
        header.stamp = rosTime(wallNow - imageAge);
        header.frame_id = kFrameNone;

        if (fresh && s.robot.valid) {
            char *names[3] = {kQ1, kQ2, kQ3};
            auto joints = [&](dds_entity_t w, const Eigen::Vector3d &p, const Eigen::Vector3d &v) {
                double pos[3] = {p[0], p[1], p[2]};
                double vel[3] = {v[0], v[1], v[2]};
                sensor_msgs_msg_dds__JointState_ m{};
                m.header = header;
                m.name = {3, 3, names, false};
                m.position = {3, 3, pos, false};
                m.velocity = {3, 3, vel, false};
                m.effort = {0, 0, nullptr, false};
                return dds_write(w, &m);
            };
            if (joints(d.measuredJs, s.robot.actual, s.robot.actualVelocity) == DDS_RETCODE_OK)
                ++d.statesPublished;
            joints(d.setpointJs, s.robot.setpoint, s.robot.setpointVelocity);
            if (s.tipValid) {
                geometry_msgs_msg_dds__PoseStamped_ cp{};
                cp.header = header;
                cp.header.frame_id = kFrameBase;
                const Eigen::Vector3d p = s.tip - kin.params().rcm;
                cp.pose.position = {p.x(), p.y(), p.z()};
                const Eigen::Quaterniond o(frames.cameraFrame(s.robot.actual));
                cp.pose.orientation = {o.x(), o.y(), o.z(), o.w()};
                dds_write(d.measuredCp, &cp);
                geometry_msgs_msg_dds__TwistStamped_ cv{};
                cv.header = cp.header;
                const Eigen::Vector3d v = kin.jacobian(s.robot.actual) * s.robot.actualVelocity;
                if (v.allFinite()) {
                    cv.twist.linear = {v.x(), v.y(), v.z()};
                    dds_write(d.measuredCv, &cv);
                }
            }
            if (wrist && s.wrist.hasTelemetry) {
                char *wristNames[3] = {kRoll, kPitch, kYaw};
                double pos[3] = {s.wrist.position.roll, s.wrist.position.pitch, s.wrist.position.yaw};
                sensor_msgs_msg_dds__JointState_ m{};
                m.header = header;
                m.name = {3, 3, wristNames, false};
                m.position = {3, 3, pos, false};
                dds_write(d.wristJs, &m);
                char *jawNames[1] = {kJaw};
                double grip[1] = {s.wrist.position.grip};
                m.name = {1, 1, jawNames, false};
                m.position = {1, 1, grip, false};
                dds_write(d.jawJs, &m);
            }
        }
        // operating_state and link_health: at 1 Hz and at every change.
        const bool grant = m_loop->remoteGranted();
        if (now >= nextState || s.state != lastState || grant != lastGrant) {
            nextState = now + std::chrono::seconds(1);
            lastState = s.state;
            lastGrant = grant;
            crtk_msgs_msg_dds__OperatingState_ os{};
            os.header = header;
            os.header.stamp = rosTime(wallNow);
            char state[16];
            std::snprintf(state, sizeof state, "%s", crtkState(s.state));
            os.state = state;
            os.is_homed = s.robot.homed && (!wrist || s.wrist.homed);
            os.is_busy = s.state == core::SystemState::Homing || s.state == core::SystemState::Moving;
            dds_write(d.operatingState, &os);
            char json[512];
            std::snprintf(json, sizeof json,
                          "{\"state\":\"%s\",\"plc\":\"%s\",\"plc_image_age_ms\":%.1f,\"pico\":\"%s\",\"input\":\"%s\","
                          "\"remote_commands\":\"%s\",\"remote_granted\":%s,\"remote_driving\":%s,\"hold\":\"%s\"}",
                          core::describe(s.state), core::describe(s.robot.link), s.robot.ageS * 1e3, core::describe(s.wrist.link),
                          core::describe(s.input.link), m_config.dds.acceptCommands ? "subscribed" : "off", grant ? "true" : "false",
                          s.remoteDriving ? "true" : "false", s.holdReason);
            std_msgs_msg_dds__String_ lh{};
            lh.data = json;
            dds_write(d.linkHealth, &lh);
        }
    };

    while (m_running.load()) {
        const auto now = Clock::now();
        const dds_time_t waitNs = std::max<dds_time_t>(0, std::chrono::duration_cast<std::chrono::nanoseconds>(nextPublish - now).count());
        const dds_return_t nt = dds_waitset_wait(d.waitset, triggered.data(), triggered.size(), waitNs);
        if (!m_running.load())
            break;
        const auto t = Clock::now();
        for (int i = 0; i < nt; ++i) {
            const auto e = static_cast<dds_entity_t>(triggered[static_cast<std::size_t>(i)]);
            if (e == 0)
                continue;
            if (e == d.servoJp)
                takeServoJp(t);
            else if (e == d.servoCp)
                takeServoCp(t);
            else if (e == d.stateCommand)
                takeStateCommand(t);
        }
        servoRefusedLog.tick(t);
        servoAcceptedLog.tick(t);
        commandRefusedLog.tick(t);
        if (t >= nextPublish) {
            publish(t);
            nextPublish += period;
            if (t - nextPublish > 10 * period)
                nextPublish = t + period; // fell far behind: restart the schedule
        }
    }
}

} // namespace sc::drivers
