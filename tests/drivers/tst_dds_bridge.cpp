// The DDS bridge (docs/dds.md) against the simulated PLC on loopback, seen by a Cyclone DDS
// participant of the test (C API, the ROS 2 types and topic names): measured_js compared with the
// PLC's image while the robot moves, servo_jp refused without the operator's grant, followed with
// it, held when the stream goes stale, the grant revoked by the clutch, estop always accepted.
// measured_js is also read by a second process (dds_probe, tests/drivers/dds.cmake) over loopback.
// Loopback only: the bridge's Cyclone configuration pins 127.0.0.1 without multicast (works with
// only lo, e.g. a chroot); the domain id comes from the pid so parallel runs do not cross-talk.
#include "sc/drivers/control_loop.h"
#include "loop_rig.h"
#include "sc/drivers/dds_bridge.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/plc_client.h"
#include "sc/drivers/plc_icd.h"
#include "sc/drivers/plc_simulator.h"

#include <dds/dds.h>

#include "crtk_msgs.h"
#include "geometry_msgs.h"
#include "sensor_msgs.h"
#include "std_msgs.h"

#include <QElapsedTimer>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QTest>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>
#include <memory>
#include <mutex>

#include <unistd.h>

using namespace sc;
using namespace std::chrono_literals;

namespace {

using testing::kClutch;

Eigen::Vector3d imageActual(const drivers::PlcSimulator &sim)
{
    const auto in = sim.inputImage();
    Eigen::Vector3d q;
    for (int j = 0; j < 3; ++j)
        q[j] = drivers::icd::getI32(&in[static_cast<std::size_t>(drivers::icd::ir::ActualPos + 2 * j)]) * 1e-6;
    return q;
}

Eigen::Vector3d wireTargets(const drivers::PlcSimulator &sim)
{
    const auto h = sim.holdingRegisters();
    Eigen::Vector3d q;
    for (int j = 0; j < 3; ++j)
        q[j] = drivers::icd::getI32(&h[static_cast<std::size_t>(drivers::icd::hr::Target + 2 * j)]) * 1e-6;
    return q;
}

int countEvents(const drivers::EventLog &log, const QString &text)
{
    int n = 0;
    for (const drivers::Event &e : log.recent())
        n += e.message.contains(text) ? 1 : 0;
    return n;
}

char kQ1[] = "q1_rotation";
char kQ2[] = "q2_rail";
char kQ3[] = "q3_insertion";

} // namespace

class TestDdsBridge : public QObject {
    Q_OBJECT

    std::unique_ptr<testing::LoopRig> m_rig; ///< simulated PLC, client and loop (no Pico)
    std::unique_ptr<drivers::DdsBridge> m_bridge;
    int m_domain = 0;
    dds_entity_t m_participant = 0;
    dds_entity_t m_measuredJs = 0, m_servoJp = 0, m_stateCommand = 0, m_operatingState = 0, m_reliableJs = 0, m_linkHealth = 0,
                 m_measuredCp = 0;

    core::SystemState state() const { return m_rig->state(); }
    bool waitState(core::SystemState s, int ms) { return m_rig->waitState(s, ms); }

    dds_entity_t topic(const dds_topic_descriptor_t *desc, const char *name)
    {
        return dds_create_topic(m_participant, desc, drivers::DdsBridge::topicName(m_rig->config.dds.ns, name).c_str(), nullptr, nullptr);
    }

    /// Writes one servo_jp (named joints).
    void sendServoJp(const Eigen::Vector3d &q)
    {
        char *names[3] = {kQ1, kQ2, kQ3};
        double pos[3] = {q[0], q[1], q[2]};
        char frame[] = "";
        sensor_msgs_msg_dds__JointState_ m{};
        m.header.frame_id = frame;
        m.name = {3, 3, names, false};
        m.position = {3, 3, pos, false};
        QCOMPARE(dds_write(m_servoJp, &m), DDS_RETCODE_OK);
    }
    void sendStateCommand(const char *text)
    {
        std::string s(text);
        std_msgs_msg_dds__String_ m{};
        m.data = s.data();
        QCOMPARE(dds_write(m_stateCommand, &m), DDS_RETCODE_OK);
    }
    /// Streams \a q at 100 Hz for \a ms.
    void streamServoJp(const Eigen::Vector3d &q, int ms)
    {
        QElapsedTimer t;
        t.start();
        while (t.elapsed() < ms) {
            sendServoJp(q);
            QTest::qWait(10);
        }
    }
    /// The newest measured_js the test received (waits up to 1 s for one).
    bool latestMeasured(Eigen::Vector3d &q, Eigen::Vector3d *imageAfter = nullptr)
    {
        QElapsedTimer t;
        t.start();
        bool got = false;
        while (t.elapsed() < 1000 && !got) {
            void *samples[8] = {};
            dds_sample_info_t infos[8];
            const int n = dds_take(m_measuredJs, samples, infos, 8, 8);
            for (int i = 0; i < n; ++i) {
                if (!infos[i].valid_data)
                    continue;
                const auto *m = static_cast<const sensor_msgs_msg_dds__JointState_ *>(samples[i]);
                if (m->position._length != 3 || m->name._length != 3)
                    continue;
                for (int j = 0; j < 3; ++j)
                    q[j] = m->position._buffer[j];
                got = true;
            }
            if (n > 0)
                dds_return_loan(m_measuredJs, samples, n);
            if (!got)
                QTest::qWait(2);
        }
        if (imageAfter)
            *imageAfter = imageActual(*m_rig->plcSim);
        return got;
    }

private slots:
    void initTestCase()
    {
        m_domain = 1 + static_cast<int>(::getpid() % 200);
        testing::LoopRigOptions o;
        o.pico = false;
        o.loopHz = 250;
        o.configure = [this](drivers::Config &c) {
            c.dds.enabled = true;
            c.dds.domainId = m_domain;
            c.dds.acceptCommands = true;
            c.dds.rateHz = 100;
        };
        QString error;
        m_rig = testing::LoopRig::start(o, &error);
        QVERIFY2(m_rig, qPrintable(error));
        m_rig->input.setHeld(true); // a live device at rest
        m_bridge = std::make_unique<drivers::DdsBridge>(m_rig->config, m_rig->loop.get(), &m_rig->log);
        QVERIFY2(m_bridge->start(&error), qPrintable(error));

        // The test's own participant in the bridge's domain, with ROS 2's names and QoS.
        m_participant = dds_create_participant(static_cast<dds_domainid_t>(m_domain), nullptr, nullptr);
        QVERIFY(m_participant > 0);
        dds_qos_t *best = dds_create_qos();
        dds_qset_reliability(best, DDS_RELIABILITY_BEST_EFFORT, 0);
        dds_qset_history(best, DDS_HISTORY_KEEP_LAST, 5);
        dds_qos_t *reliable = dds_create_qos();
        dds_qset_reliability(reliable, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
        dds_qset_history(reliable, DDS_HISTORY_KEEP_LAST, 10);
        const dds_entity_t js = topic(&sensor_msgs_msg_dds__JointState__desc, "measured_js");
        m_measuredJs = dds_create_reader(m_participant, js, best, nullptr);
        m_reliableJs = dds_create_reader(m_participant, js, reliable, nullptr);
        m_operatingState = dds_create_reader(m_participant, topic(&crtk_msgs_msg_dds__OperatingState__desc, "operating_state"), reliable, nullptr);
        m_linkHealth = dds_create_reader(m_participant, topic(&std_msgs_msg_dds__String__desc, "link_health"), reliable, nullptr);
        m_measuredCp = dds_create_reader(m_participant, topic(&geometry_msgs_msg_dds__PoseStamped__desc, "measured_cp"), best, nullptr);
        m_servoJp = dds_create_writer(m_participant, topic(&sensor_msgs_msg_dds__JointState__desc, "servo_jp"), reliable, nullptr);
        m_stateCommand = dds_create_writer(m_participant, topic(&std_msgs_msg_dds__String__desc, "state_command"), reliable, nullptr);
        dds_delete_qos(best);
        dds_delete_qos(reliable);
        QVERIFY(m_measuredJs > 0 && m_reliableJs > 0 && m_operatingState > 0 && m_servoJp > 0 && m_stateCommand > 0 && m_linkHealth > 0
                && m_measuredCp > 0);

        // Drives on and homed through the loop, as the operator would.
        QVERIFY(m_rig->enableAndHome());
    }

    void cleanupTestCase()
    {
        if (m_participant > 0)
            dds_delete(m_participant);
        if (m_bridge)
            m_bridge->stop();
        m_rig.reset();
    }

    void topicsAndQosAsRos2()
    {
        // measured_js is best effort (the sensor-data profile): a reliable reader does not match
        // it, a best-effort one does; operating_state is reliable and matches a reliable reader.
        dds_subscription_matched_status_t st{};
        QTRY_VERIFY_WITH_TIMEOUT(dds_get_subscription_matched_status(m_measuredJs, &st) == DDS_RETCODE_OK && st.current_count == 1, 5000);
        QTRY_VERIFY_WITH_TIMEOUT(dds_get_subscription_matched_status(m_operatingState, &st) == DDS_RETCODE_OK && st.current_count == 1, 5000);
        QTest::qWait(200);
        QCOMPARE(dds_get_subscription_matched_status(m_reliableJs, &st), DDS_RETCODE_OK);
        QCOMPARE(st.current_count, 0u);
        // What the bridge announces (DCPSPublication): ROS 2's topic and type names, ROS 2's QoS.
        struct Expect {
            const char *topic, *type;
            dds_reliability_kind_t reliability;
            int32_t depth;
        };
        const Expect expected[] = {
            {"rt/surgeon_console/measured_js", "sensor_msgs::msg::dds_::JointState_", DDS_RELIABILITY_BEST_EFFORT, 5},
            {"rt/surgeon_console/setpoint_js", "sensor_msgs::msg::dds_::JointState_", DDS_RELIABILITY_BEST_EFFORT, 5},
            {"rt/surgeon_console/measured_cp", "geometry_msgs::msg::dds_::PoseStamped_", DDS_RELIABILITY_BEST_EFFORT, 5},
            {"rt/surgeon_console/measured_cv", "geometry_msgs::msg::dds_::TwistStamped_", DDS_RELIABILITY_BEST_EFFORT, 5},
            {"rt/surgeon_console/operating_state", "crtk_msgs::msg::dds_::OperatingState_", DDS_RELIABILITY_RELIABLE, 10},
            {"rt/surgeon_console/link_health", "std_msgs::msg::dds_::String_", DDS_RELIABILITY_RELIABLE, 10},
        };
        const dds_entity_t pubs = dds_create_reader(m_participant, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);
        QVERIFY(pubs > 0);
        int found = 0;
        QElapsedTimer t0;
        t0.start();
        while (found < 6 && t0.elapsed() < 3000) {
            void *samples[32] = {};
            dds_sample_info_t infos[32];
            const int n = dds_take(pubs, samples, infos, 32, 32);
            for (int i = 0; i < n; ++i) {
                if (!infos[i].valid_data)
                    continue;
                const auto *e = static_cast<const dds_builtintopic_endpoint_t *>(samples[i]);
                for (const Expect &x : expected) {
                    if (std::strcmp(e->topic_name, x.topic) != 0)
                        continue;
                    QCOMPARE(QByteArray(e->type_name), QByteArray(x.type));
                    dds_reliability_kind_t rel{};
                    dds_duration_t blocking = 0;
                    dds_history_kind_t hist{};
                    int32_t depth = 0;
                    QVERIFY(dds_qget_reliability(e->qos, &rel, &blocking));
                    QVERIFY(dds_qget_history(e->qos, &hist, &depth));
                    QCOMPARE(rel, x.reliability);
                    QCOMPARE(hist, DDS_HISTORY_KEEP_LAST);
                    QCOMPARE(depth, x.depth);
                    ++found;
                }
            }
            if (n > 0)
                dds_return_loan(pubs, samples, n);
            QTest::qWait(20);
        }
        dds_delete(pubs);
        QCOMPARE(found, 6);
        // operating_state says Ready in CRTK's words (the newest sample: the reader also holds
        // those of the homing before).
        QByteArray lastState;
        bool homed = false, busy = true;
        QElapsedTimer t;
        t.start();
        while (t.elapsed() < 1500) {
            void *samples[10] = {};
            dds_sample_info_t infos[10];
            const int n = dds_take(m_operatingState, samples, infos, 10, 10);
            for (int i = 0; i < n; ++i)
                if (infos[i].valid_data) {
                    const auto *m = static_cast<const crtk_msgs_msg_dds__OperatingState_ *>(samples[i]);
                    lastState = QByteArray(m->state);
                    homed = m->is_homed;
                    busy = m->is_busy;
                }
            if (n > 0)
                dds_return_loan(m_operatingState, samples, n);
            QTest::qWait(20);
        }
        QCOMPARE(lastState, QByteArray("ENABLED"));
        QVERIFY(homed);
        QVERIFY(!busy);
        // link_health: JSON with the state and the links in words.
        QByteArray health;
        {
            void *samples[10] = {};
            dds_sample_info_t infos[10];
            const int n = dds_take(m_linkHealth, samples, infos, 10, 10);
            for (int i = 0; i < n; ++i)
                if (infos[i].valid_data)
                    health = QByteArray(static_cast<const std_msgs_msg_dds__String_ *>(samples[i])->data);
            if (n > 0)
                dds_return_loan(m_linkHealth, samples, n);
        }
        QJsonParseError err{};
        const QJsonObject h = QJsonDocument::fromJson(health, &err).object();
        QVERIFY2(err.error == QJsonParseError::NoError, health.constData());
        QCOMPARE(h.value(QStringLiteral("state")).toString(), QStringLiteral("Ready"));
        QCOMPARE(h.value(QStringLiteral("plc")).toString(), QStringLiteral("up"));
        QCOMPARE(h.value(QStringLiteral("remote_commands")).toString(), QStringLiteral("subscribed"));
        QCOMPARE(h.value(QStringLiteral("remote_granted")).toBool(true), false);
    }

    void instrumentProfileAnnouncesTheWrist()
    {
        // With the instrument, the wrist and the jaw are published too (here a second bridge in
        // the same domain under another namespace, on a loop without links: announcements only).
        drivers::Config c = m_rig->config;
        c.robot.activeTool = core::ToolKind::Instrument;
        c.dds.ns = QStringLiteral("instrument_console");
        c.dds.acceptCommands = false;
        drivers::ControlLoop loop(c, nullptr, nullptr, nullptr);
        drivers::DdsBridge bridge(c, &loop, nullptr);
        QString error;
        QVERIFY2(bridge.start(&error), qPrintable(error));
        const dds_entity_t pubs = dds_create_reader(m_participant, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);
        const dds_entity_t subs = dds_create_reader(m_participant, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr);
        QVERIFY(pubs > 0 && subs > 0);
        QStringList published, subscribed;
        QElapsedTimer t;
        t.start();
        while (t.elapsed() < 1500) {
            for (auto [reader, list] : {std::pair{pubs, &published}, std::pair{subs, &subscribed}}) {
                void *samples[32] = {};
                dds_sample_info_t infos[32];
                const int n = dds_take(reader, samples, infos, 32, 32);
                for (int i = 0; i < n; ++i) {
                    const auto *e = static_cast<const dds_builtintopic_endpoint_t *>(samples[i]);
                    if (infos[i].valid_data && QByteArray(e->topic_name).startsWith("rt/instrument_console/"))
                        *list << QStringLiteral("%1 %2").arg(QLatin1String(e->topic_name), QLatin1String(e->type_name));
                }
                if (n > 0)
                    dds_return_loan(reader, samples, n);
            }
            QTest::qWait(20);
        }
        dds_delete(pubs);
        dds_delete(subs);
        bridge.stop();
        QVERIFY2(published.contains(QStringLiteral("rt/instrument_console/jaw/measured_js sensor_msgs::msg::dds_::JointState_")),
                 qPrintable(published.join(QLatin1Char(','))));
        QVERIFY2(published.contains(QStringLiteral("rt/instrument_console/wrist/measured_js sensor_msgs::msg::dds_::JointState_")),
                 qPrintable(published.join(QLatin1Char(','))));
        QCOMPARE(published.size(), 8);
        // Without dds.accept_commands the bridge subscribes to nothing.
        QVERIFY2(subscribed.isEmpty(), qPrintable(subscribed.join(QLatin1Char(','))));
    }

    void measuredJsFollowsThePlcImage()
    {
        // A planned move. Every PLC image the client receives is recorded (on the PLC worker, as
        // it arrives); every measured_js received meanwhile must be one of them exactly
        // (µrad / µm → rad / m; q2 the arc on the rail in m) — whatever the delay, no timing here.
        std::mutex imagesMutex;
        std::vector<Eigen::Vector3d> images;
        images.reserve(20000);
        const auto watch = connect(m_rig->plc.get(), &drivers::PlcClient::snapshotUpdated, m_rig->plc.get(),
                                   [&](const drivers::PlcSnapshot &snap) {
                                       std::lock_guard lock(imagesMutex);
                                       if (snap.valid && images.size() < 20000)
                                           images.push_back(snap.actualPosition);
                                   }, Qt::DirectConnection);
        // A second process reads measured_js too, over loopback with the bridge's configuration.
        QProcess probe;
        QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
        env.insert(QStringLiteral("CYCLONEDDS_URI"), QString::fromUtf8(drivers::DdsBridge::cycloneConfigXml(m_rig->config.dds.interface)));
        probe.setProcessEnvironment(env);
        probe.start(QStringLiteral(SURGEON_DDS_PROBE),
                    {QString::number(m_domain), QString::fromStdString(drivers::DdsBridge::topicName(m_rig->config.dds.ns, "measured_js")),
                     QStringLiteral("150"), QStringLiteral("20000")});
        QVERIFY(probe.waitForStarted());
        QTest::qWait(500); // let it discover the bridge before the robot moves
        const core::Kinematics &kin = m_rig->loop->kinematics();
        const core::IkResult a = kin.inverse(m_rig->config.validation.from, core::LimitSet::Soft);
        QCOMPARE(a.status, core::KinematicsStatus::Ok);
        drivers::MoveRequest move;
        move.target = a.q;
        QVERIFY(m_rig->loop->requestMove(move));
        QVERIFY(waitState(core::SystemState::Moving, 5000));
        std::vector<Eigen::Vector3d> received;
        while (state() == core::SystemState::Moving && received.size() < 5000) {
            Eigen::Vector3d q;
            if (latestMeasured(q))
                received.push_back(q);
        }
        const bool ready = waitState(core::SystemState::Ready, 60000);
        QTest::qWait(100);
        Eigen::Vector3d atRest, imageAtRest;
        QVERIFY(latestMeasured(atRest, &imageAtRest));
        disconnect(watch);
        QVERIFY(ready);
        QVERIFY2(probe.state() == QProcess::NotRunning || probe.waitForFinished(20000), "dds_probe did not finish");
        const QString probeErr = QString::fromLocal8Bit(probe.readAllStandardError());
        QVERIFY2(probe.exitStatus() == QProcess::NormalExit && probe.exitCode() == 0, qPrintable(probeErr));
        std::vector<Eigen::Vector3d> fromProbe;
        for (const QByteArray &line : probe.readAllStandardOutput().split('\n')) {
            const QList<QByteArray> f = line.split(' ');
            if (f.size() == 3)
                fromProbe.emplace_back(f[0].toDouble(), f[1].toDouble(), f[2].toDouble());
        }
        QCOMPARE(fromProbe.size(), std::size_t{150});
        std::lock_guard lock(imagesMutex);
        for (const Eigen::Vector3d &q : fromProbe)
            QVERIFY2(std::any_of(images.begin(), images.end(), [&](const Eigen::Vector3d &im) { return (q - im).cwiseAbs().maxCoeff() <= 1.5e-6; }),
                     qPrintable(QStringLiteral("dds_probe: %1 %2 %3 is no PLC image").arg(q[0]).arg(q[1]).arg(q[2])));
        QVERIFY2((fromProbe.back() - fromProbe.front()).norm() > 0.005, "the other process did not see the robot move");
        int matched = 0;
        for (const Eigen::Vector3d &q : received) {
            const bool found = std::any_of(images.begin(), images.end(),
                                           [&](const Eigen::Vector3d &im) { return (q - im).cwiseAbs().maxCoeff() <= 1.5e-6; });
            matched += found ? 1 : 0;
            QVERIFY2(found, qPrintable(QStringLiteral("measured_js %1 %2 %3 is no PLC image of the move").arg(q[0]).arg(q[1]).arg(q[2])));
        }
        qInfo("%zu measured_js samples during the move, each one of the %zu PLC images", received.size(), images.size());
        QVERIFY2(received.size() >= 20, qPrintable(QString::number(received.size())));
        QVERIFY2((received.back() - received.front()).norm() > 0.01, "measured_js did not follow the motion");
        // At rest: the image itself, at the move's target.
        QVERIFY2((atRest - imageAtRest).cwiseAbs().maxCoeff() <= 1.5e-6,
                 qPrintable(QStringLiteral("%1 %2 %3 vs %4 %5 %6").arg(atRest[0]).arg(atRest[1]).arg(atRest[2])
                                .arg(imageAtRest[0]).arg(imageAtRest[1]).arg(imageAtRest[2])));
        QVERIFY((atRest - a.q).norm() < 1e-3);
        // measured_cp at rest: the forward model of the image, relative to the RCM [m], frame "rcm".
        Eigen::Vector3d p = Eigen::Vector3d::Constant(std::nan(""));
        QByteArray frame;
        QElapsedTimer t;
        t.start();
        while (t.elapsed() < 1000 && !p.allFinite()) {
            void *samples[8] = {};
            dds_sample_info_t infos[8];
            const int n = dds_take(m_measuredCp, samples, infos, 8, 8);
            for (int i = 0; i < n; ++i)
                if (infos[i].valid_data) {
                    const auto *m = static_cast<const geometry_msgs_msg_dds__PoseStamped_ *>(samples[i]);
                    p = Eigen::Vector3d(m->pose.position.x, m->pose.position.y, m->pose.position.z);
                    frame = QByteArray(m->header.frame_id);
                }
            if (n > 0)
                dds_return_loan(m_measuredCp, samples, n);
            QTest::qWait(10);
        }
        const Eigen::Vector3d tip = kin.forward(imageAtRest).tip - m_rig->config.robot.rcm;
        QVERIFY2((p - tip).norm() < 1e-5, qPrintable(QStringLiteral("measured_cp %1 %2 %3").arg(p[0]).arg(p[1]).arg(p[2])));
        QCOMPARE(frame, QByteArray("rcm"));
    }

    void servoJpRefusedWithoutTheGrant()
    {
        QCOMPARE(state(), core::SystemState::Ready);
        QVERIFY(!m_rig->loop->remoteGranted());
        const Eigen::Vector3d target0 = wireTargets(*m_rig->plcSim);
        const Eigen::Vector3d q0 = m_rig->loop->latest().measuredQ;
        const Eigen::Vector3d goal = q0 + Eigen::Vector3d(0.05, 0.0, 0.005);
        const auto refusedBefore = m_bridge->stats().servoRefused;
        streamServoJp(goal, 1300);
        QTRY_VERIFY(m_bridge->stats().servoRefused - refusedBefore >= 100);
        QCOMPARE(state(), core::SystemState::Ready);
        QVERIFY((wireTargets(*m_rig->plcSim) - target0).norm() < 1e-9);
        QVERIFY((m_rig->loop->latest().measuredQ - q0).norm() < 1e-4);
        // Logged: the first refusal in full, then a count once a second (not one line each).
        const int lines = countEvents(m_rig->log, QStringLiteral("remote servo command refused"));
        QVERIFY2(lines >= 2 && lines <= 3, qPrintable(QString::number(lines)));
        QCOMPARE(countEvents(m_rig->log, QStringLiteral("servo_jp: the operator has not granted remote control")), lines);
        QVERIFY(countEvents(m_rig->log, QStringLiteral("more in the last")) >= 1);
        // And the Remote grant itself needs dds.accept_commands (it is on here).
        drivers::Config off = m_rig->config;
        off.dds.acceptCommands = false;
        drivers::ControlLoop other(off, nullptr, nullptr, nullptr);
        QVERIFY(!other.setRemoteGrant(true));
        QVERIFY(!other.remoteGranted());
    }

    void servoJpFollowedWithTheGrant()
    {
        QCOMPARE(state(), core::SystemState::Ready);
        QVERIFY(m_rig->loop->setRemoteGrant(true));
        const Eigen::Vector3d q0 = m_rig->loop->latest().measuredQ;
        const Eigen::Vector3d goal = q0 + Eigen::Vector3d(0.03, -0.004, 0.004);
        // The stream engages teleoperation through the supervisor (origin dds), then the robot follows.
        QElapsedTimer t;
        t.start();
        bool reached = false;
        while (t.elapsed() < 5000 && !reached) {
            sendServoJp(goal);
            QTest::qWait(10);
            reached = state() == core::SystemState::Teleoperation && (m_rig->loop->latest().measuredQ - goal).cwiseAbs().maxCoeff() < 2e-4;
        }
        QVERIFY2(reached, qPrintable(QStringLiteral("state %1, measured %2 %3 %4")
                                         .arg(QLatin1String(core::describe(state())))
                                         .arg(m_rig->loop->latest().measuredQ[0]).arg(m_rig->loop->latest().measuredQ[1]).arg(m_rig->loop->latest().measuredQ[2])));
        QTRY_VERIFY(countEvents(m_rig->log, QStringLiteral("engage teleoperation by dds: accepted")) >= 1);
        QVERIFY(m_rig->loop->latest().remoteDriving);
        // A target outside the soft limits is refused: the robot stays where it is.
        const auto refused = m_bridge->stats().servoRefused;
        Eigen::Vector3d outside = goal;
        outside[2] = m_rig->config.robot.joints[2].softMax + 0.01;
        streamServoJp(outside, 200);
        QVERIFY(m_bridge->stats().servoRefused > refused);
        QVERIFY((wireTargets(*m_rig->plcSim) - goal).norm() < 1e-5);
    }

    void staleServoStreamHolds()
    {
        QCOMPARE(state(), core::SystemState::Teleoperation);
        const Eigen::Vector3d q0 = m_rig->loop->latest().measuredQ;
        const Eigen::Vector3d goal = q0 + Eigen::Vector3d(0.0, 0.0, -0.02);
        // One target far away, then silence: the robot starts towards it and stops once the
        // stream is 100 ms old, well short of the 20 mm (at most 3 mm/s · … of travel).
        sendServoJp(goal);
        QTest::qWait(250);
        const drivers::ControlSnapshot held = m_rig->loop->latest();
        QCOMPARE(held.holdReason, QStringLiteral("remote servo stream stale: holding"));
        const Eigen::Vector3d targetHeld = wireTargets(*m_rig->plcSim);
        QTest::qWait(300);
        QVERIFY((wireTargets(*m_rig->plcSim) - targetHeld).norm() < 1e-9);
        QVERIFY2(std::abs(targetHeld[2] - q0[2]) < 0.015, qPrintable(QString::number(targetHeld[2] - q0[2])));
        QCOMPARE(state(), core::SystemState::Teleoperation);
        // Fresh again: it moves again.
        streamServoJp(q0, 300);
        QVERIFY((wireTargets(*m_rig->plcSim) - targetHeld).norm() > 1e-5);
    }

    void clutchRevokesTheGrant()
    {
        QCOMPARE(state(), core::SystemState::Teleoperation);
        QVERIFY(m_rig->loop->remoteGranted());
        m_rig->input.setButtons(kClutch);
        QVERIFY(waitState(core::SystemState::Ready, 1000));
        QVERIFY(!m_rig->loop->remoteGranted());
        QTRY_VERIFY(countEvents(m_rig->log, QStringLiteral("remote control revoked: the operator pressed the clutch")) >= 1);
        m_rig->input.setButtons(0);
        // Without the grant the stream is refused again; nothing re-engages.
        const auto refused = m_bridge->stats().servoRefused;
        streamServoJp(m_rig->loop->latest().measuredQ, 300);
        QVERIFY(m_bridge->stats().servoRefused > refused);
        QCOMPARE(state(), core::SystemState::Ready);
    }

    void estopAlwaysAccepted()
    {
        QCOMPARE(state(), core::SystemState::Ready);
        QVERIFY(!m_rig->loop->remoteGranted());
        // Without the grant: enable refused, estop accepted.
        const auto refused = m_bridge->stats().commandsRefused;
        sendStateCommand("disable");
        QTRY_VERIFY(m_bridge->stats().commandsRefused > refused);
        QCOMPARE(state(), core::SystemState::Ready);
        sendStateCommand("estop");
        QVERIFY(waitState(core::SystemState::EStop, 1000));
        QVERIFY(m_rig->plcSim->holdingRegisters()[drivers::icd::hr::Cmd] & drivers::icd::cmd::Estop);
        QTRY_COMPARE(countEvents(m_rig->log, QStringLiteral("remote state_command accepted: estop")), 1);
        QTRY_VERIFY(countEvents(m_rig->log, QStringLiteral("E-stop by dds: accepted")) >= 1); // the reporter thread writes it
        // The grant cannot outlive an E-stop.
        QVERIFY(m_rig->loop->setRemoteGrant(true));
        QTRY_VERIFY_WITH_TIMEOUT(!m_rig->loop->remoteGranted(), 500);
    }
};

QTEST_GUILESS_MAIN(TestDdsBridge)
#include "tst_dds_bridge.moc"
