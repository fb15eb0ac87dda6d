// Teleoperation mapping: direction, speed, limits, dead-man and invalid input; the slow-down near
// a limit is continuous in the hand (issue #26) and ramps to zero for a joint driving into it.
#include "sc/core/teleop.h"

#include <QFile>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QTest>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <random>
#include <string>

using namespace sc::core;

namespace {

RobotParams params()
{
    RobotParams p = referenceRobotParams();
    return p;
}

Eigen::Vector3d tipA() { return {0.2431147, 0.1723870, 0.1058209}; }

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kMm = 1e-3;

/// What the console runs with out of the box: resources/config/default-config.json, converted as
/// drivers/src/config does (degrees and mm to SI), and the code's defaults for what it leaves out
/// (TeleopParams::fullDeflectionSpeed). Read here because core tests do not link the drivers.
struct Shipped {
    RobotParams robot;
    TeleopParams teleop;
    Eigen::Vector3d home = Eigen::Vector3d::Zero(); ///< homed position, the joints' home_offset [rad, m, m]
    double fullScale = 0.0;                         ///< raw 3D-mouse value of a full deflection
    double deadBand = 0.0;                          ///< fraction of full scale
    double dt = 0.0;                                ///< one control period, 1 / loop_hz [s]
};

std::optional<Shipped> loadShipped()
{
    QFile f(QStringLiteral(SURGEON_SOURCE_DIR "/resources/config/default-config.json"));
    if (!f.open(QIODevice::ReadOnly))
        return std::nullopt;
    const QJsonObject root = QJsonDocument::fromJson(f.readAll()).object();
    const QJsonObject robot = root.value(QStringLiteral("robot")).toObject();
    const QJsonObject teleop = root.value(QStringLiteral("teleop")).toObject();
    const QJsonObject input = root.value(QStringLiteral("input")).toObject();
    Shipped s;
    s.robot = referenceRobotParams();
    s.robot.railRadius = robot.value(QStringLiteral("rail_radius_mm")).toDouble() * kMm;
    const QJsonArray rcm = robot.value(QStringLiteral("rcm_mm")).toArray();
    for (int i = 0; i < 3; ++i)
        s.robot.rcm[i] = rcm.at(i).toDouble() * kMm;
    const QJsonObject tools = robot.value(QStringLiteral("tools")).toObject();
    for (auto [name, tool] : {std::pair{"endoscope", &s.robot.endoscope}, std::pair{"instrument", &s.robot.instrument}}) {
        const QJsonObject t = tools.value(QLatin1String(name)).toObject();
        tool->offsetM = t.value(QStringLiteral("offset_m_mm")).toDouble() * kMm;
        tool->minInsertion = t.value(QStringLiteral("min_insertion_mm")).toDouble() * kMm;
    }
    s.robot.activeTool = robot.value(QStringLiteral("active_tool")).toString() == QStringLiteral("instrument")
                             ? ToolKind::Instrument : ToolKind::Endoscope;
    const QJsonObject joints = robot.value(QStringLiteral("joints")).toObject();
    for (int j = 0; j < 3; ++j) {
        const QJsonObject o = joints.value(QStringLiteral("q%1").arg(j + 1)).toObject();
        const QString unit = j == 0 ? QStringLiteral("_deg") : QStringLiteral("_mm");
        const double k = j == 0 ? kDeg : kMm;
        const auto value = [&](const char *key) { return o.value(QLatin1String(key) + unit).toDouble() * k; };
        JointLimits &l = s.robot.joints[static_cast<std::size_t>(j)];
        l.travelMin = value("travel_min");
        l.travelMax = value("travel_max");
        l.softMin = value("soft_min");
        l.softMax = value("soft_max");
        l.homeOffset = value("home_offset");
        l.maxVelocity = o.value(QStringLiteral("max_velocity") + unit + QStringLiteral("_s")).toDouble() * k;
        s.home[j] = l.homeOffset;
    }
    s.teleop.motionScale = teleop.value(QStringLiteral("motion_scale")).toDouble();
    s.teleop.maxTipSpeed = teleop.value(QStringLiteral("max_tip_speed_mm_s")).toDouble() * kMm;
    s.teleop.maxWristRate = teleop.value(QStringLiteral("max_wrist_rate_deg_s")).toDouble() * kDeg;
    s.teleop.slowdownZoneAngle = teleop.value(QStringLiteral("slowdown_zone_deg")).toDouble() * kDeg;
    s.teleop.slowdownZoneLength = teleop.value(QStringLiteral("slowdown_zone_mm")).toDouble() * kMm;
    s.dt = 1.0 / teleop.value(QStringLiteral("loop_hz")).toDouble();
    s.fullScale = input.value(QStringLiteral("full_scale")).toDouble();
    s.deadBand = input.value(QStringLiteral("dead_band")).toDouble();
    if (!(s.robot.railRadius > 0.0 && s.dt > 0.0 && s.fullScale > 0.0 && s.teleop.slowdownZoneLength > 0.0))
        return std::nullopt;
    return s;
}

/// One axis of the 3D mouse after the input settings (drivers/src/input: raw / full_scale, then
/// the dead band rescaled to 0..1, drivers::applyInputSettings).
double deflection(int raw, const Shipped &s)
{
    const double v = std::clamp(raw / s.fullScale, -1.0, 1.0);
    const double mag = std::abs(v);
    return mag <= s.deadBand ? 0.0 : std::copysign((mag - s.deadBand) / (1.0 - s.deadBand), v);
}

/// The tip velocity the hand asks for in the camera frame, before any joint limit: deflection ×
/// full-deflection speed × motion scale, limited to the tip speed limit (docs/control-loop.md).
Eigen::Vector3d commandedCameraVelocity(const std::array<int, 3> &raw, const Shipped &s, const TeleopParams &tp)
{
    Eigen::Vector3d v(deflection(raw[0], s), deflection(raw[1], s), deflection(raw[2], s));
    v *= tp.fullDeflectionSpeed * tp.motionScale;
    if (v.norm() > tp.maxTipSpeed)
        v *= tp.maxTipSpeed / v.norm();
    return v;
}

/// Tip speed of the first step from \a q with the clutch held [m/s].
double firstStepSpeed(const Kinematics &kin, const TeleopParams &tp, const Eigen::Vector3d &q,
                      const std::array<int, 3> &raw, const Shipped &s)
{
    TeleopMapper m(kin, tp);
    m.engage(q, WristPose{});
    TeleopInput in;
    in.clutch = true;
    for (int i = 0; i < 3; ++i)
        in.axes[static_cast<std::size_t>(i)] = deflection(raw[static_cast<std::size_t>(i)], s);
    return m.step(in, s.dt).tipVelocity.norm();
}

/// Lowest and highest value joint \a j may take in teleoperation [rad | m].
double lowerOf(const TeleopMapper &m, const RobotParams &p, int j)
{
    return j == 2 ? m.q3Lower() : p.joints[static_cast<std::size_t>(j)].softMin;
}
double upperOf(const TeleopMapper &m, const RobotParams &p, int j)
{
    return j == 2 ? m.q3Upper() : p.joints[static_cast<std::size_t>(j)].softMax;
}
/// Slow-down zone of joint \a j [rad | m].
double zoneOf(const TeleopParams &tp, int j) { return j == 0 ? tp.slowdownZoneAngle : tp.slowdownZoneLength; }

/// The shipped robot, or (\a floor) one whose insertion floor lies above q3's soft minimum: with
/// the shipped endoscope (m = 450 mm, R = 300 mm) the floor of 20 mm lies at q3 = −130 mm, below
/// soft_min; 200 mm puts it at q3 = 50 mm.
RobotParams withInsertionFloor(const Shipped &s, bool floor)
{
    RobotParams p = s.robot;
    if (floor)
        p.endoscope.minInsertion = 0.200;
    return p;
}

/// The limits a row approaches: joint, side (−1 lower, +1 upper), the insertion floor in force.
struct LimitRow {
    const char *name;
    int joint;
    int side;
    bool insertionFloor;
};
constexpr std::array<LimitRow, 7> kLimitRows{{{"q1 min", 0, -1, false}, {"q1 max", 0, +1, false},
                                             {"q2 min", 1, -1, false}, {"q2 max", 1, +1, false},
                                             {"q3 min", 2, -1, false}, {"q3 max", 2, +1, false},
                                             {"insertion floor", 2, -1, true}}};

void addLimitColumns()
{
    QTest::addColumn<int>("joint");
    QTest::addColumn<int>("side");
    QTest::addColumn<bool>("insertionFloor");
}

} // namespace

class TestTeleop : public QObject {
    Q_OBJECT
    Shipped m_cfg;

private slots:
    void initTestCase()
    {
        const std::optional<Shipped> s = loadShipped();
        QVERIFY2(s, "resources/config/default-config.json not readable");
        m_cfg = *s;
    }

    void cameraFrameIsOrthonormalAndAlongTheTool()
    {
        const RobotParams p = params();
        const Kinematics kin(p);
        const TeleopMapper m(kin, TeleopParams{});
        const IkResult ik = kin.inverse(tipA());
        QCOMPARE(ik.status, KinematicsStatus::Ok);
        const Eigen::Matrix3d f = m.cameraFrame(ik.q);
        QVERIFY((f.transpose() * f - Eigen::Matrix3d::Identity()).norm() < 1e-12);
        const Eigen::Vector3d along = (tipA() - p.rcm).normalized();
        QVERIFY((f.col(2) - along).norm() < 1e-9);
    }

    void clutchReleasedMeansNoMotion()
    {
        const Kinematics kin(params());
        TeleopMapper m(kin, TeleopParams{});
        const Eigen::Vector3d q = kin.inverse(tipA()).q;
        m.engage(q, WristPose{});
        TeleopInput in;
        in.axes = {1, 1, 1, 1, 1, 1};
        in.clutch = false;
        for (int i = 0; i < 100; ++i) {
            const TeleopOutput out = m.step(in, 0.01);
            QVERIFY(!out.moving);
            QCOMPARE(out.targetQ, q);
            QCOMPARE(out.wrist.roll, 0.0);
        }
    }

    void movesInTheCameraFrameAtTheScaledSpeed_data()
    {
        QTest::addColumn<int>("axis");
        QTest::addColumn<double>("deflection");
        QTest::addColumn<double>("scale");
        QTest::addColumn<double>("expectedSpeed"); // m/s
        QTest::newRow("x half, scale 0.2") << 0 << 0.5 << 0.2 << 0.025;
        QTest::newRow("y full, scale 0.2") << 1 << 1.0 << 0.2 << 0.050;
        QTest::newRow("z full, scale 0.1") << 2 << 1.0 << 0.1 << 0.025;
        QTest::newRow("x full, scale 1 capped") << 0 << -1.0 << 1.0 << 0.050;
    }
    void movesInTheCameraFrameAtTheScaledSpeed()
    {
        QFETCH(int, axis);
        QFETCH(double, deflection);
        QFETCH(double, scale);
        QFETCH(double, expectedSpeed);
        const Kinematics kin(params());
        TeleopParams tp;
        tp.motionScale = scale;
        TeleopMapper m(kin, tp);
        const Eigen::Vector3d q0 = kin.inverse(tipA()).q;
        m.engage(q0, WristPose{});
        const Eigen::Vector3d expectedDir = (deflection > 0 ? 1.0 : -1.0) * m.cameraFrame(q0).col(axis);
        TeleopInput in;
        in.clutch = true;
        in.axes[axis] = deflection;
        const double dt = 0.002;
        for (int i = 0; i < 50; ++i)
            m.step(in, dt);
        const Eigen::Vector3d moved = kin.forward(m.targetQ()).tip - tipA();
        const double speed = moved.norm() / (50 * dt);
        QVERIFY2(std::abs(speed - expectedSpeed) < 0.02 * expectedSpeed, qPrintable(QString::number(speed)));
        QVERIFY2(moved.normalized().dot(expectedDir) > 0.999, "tip moved off the commanded direction");
    }

    void randomInputNeverLeavesTheLimits()
    {
        const RobotParams p = params();
        const Kinematics kin(p);
        TeleopParams tp;
        tp.motionScale = 1.0;
        tp.maxTipSpeed = 0.2;
        TeleopMapper m(kin, tp);
        m.engage(kin.inverse(tipA()).q, WristPose{});
        std::mt19937 rng(1234);
        std::uniform_real_distribution<double> u(-1.0, 1.0);
        std::array<double, 6> hold{};
        for (int i = 0; i < 20000; ++i) {
            if (i % 50 == 0)
                for (double &a : hold)
                    a = u(rng) > 0 ? (u(rng) > 0 ? 1.0 : -1.0) : u(rng); // lots of full deflections
            TeleopInput in;
            in.axes = hold;
            in.clutch = true;
            in.grip = hold[0] > 0;
            const TeleopOutput out = m.step(in, 0.01);
            for (int j = 0; j < 3; ++j) {
                QVERIFY(out.targetQ[j] >= p.joints[j].softMin - 1e-12);
                QVERIFY(out.targetQ[j] <= p.joints[j].softMax + 1e-12);
                QVERIFY(std::abs(out.jointVelocity[j]) <= p.joints[j].maxVelocity * (1 + 1e-9));
            }
            QVERIFY(kin.insertion(out.targetQ) >= p.tool().minInsertion - 1e-12);
            QVERIFY(out.targetQ[2] >= m.q3Lower() - 1e-12);
            QVERIFY(validate(out.wrist) == WristStatus::Ok);
            QVERIFY(kin.forward(out.targetQ).status == KinematicsStatus::Ok);
        }
    }

    void slowsDownBeforeTheInsertionFloor()
    {
        const Kinematics kin(params());
        TeleopParams tp;
        tp.motionScale = 1.0;
        TeleopMapper m(kin, tp);
        m.engage(kin.inverse(tipA()).q, WristPose{});
        TeleopInput in;
        in.clutch = true;
        in.axes[2] = -1.0; // retract
        double lastSpeed = 1e9;
        bool sawNear = false;
        for (int i = 0; i < 2000; ++i) {
            const TeleopOutput out = m.step(in, 0.01);
            const double speed = std::abs(out.jointVelocity[2]);
            if (out.nearLimits) {
                sawNear = true;
                QVERIFY(speed <= lastSpeed + 1e-12); // decreasing, no jump
                QVERIFY(std::string(describeNearLimit(out.nearLimits)).size() > 0);
            }
            lastSpeed = speed;
            QVERIFY(out.targetQ[2] >= m.q3Lower() - 1e-12);
        }
        QVERIFY(sawNear);
        QVERIFY(std::abs(m.targetQ()[2] - m.q3Lower()) < 1e-3);
    }

    // Issue #26: for random positions in the slow-down zone of every limit and random hands, one
    // count more or less on any translation axis changes the applied tip speed by at most
    //   |Δv| + |v| · max_j |Δq̇_j| / c_j
    // (docs/kinematics.md, Teleoperation mapping): v the commanded tip velocity, q̇ = J⁻¹v the
    // joint velocity it asks for, c_j = min(vmax_j · min(1, d_j/zone_j), d_j/dt) the smaller of
    // joint j's two approach caps (d_j its distance to the nearer limit). A joint whose velocity
    // is a rounding remnant or changes sign adds next to nothing; the old law jumped to d/zone.
    void speedIsContinuousInTheHand_data()
    {
        addLimitColumns();
        QTest::addColumn<double>("scale");
        QTest::addColumn<unsigned>("seed");
        // Each limit at the shipped motion scale and at 1 (the tip speed limit in force).
        unsigned seed = 2600;
        for (const LimitRow &r : kLimitRows)
            for (double scale : {0.2, 1.0})
                QTest::addRow("%s, scale %.1f", r.name, scale) << r.joint << r.side << r.insertionFloor << scale << seed++;
    }
    void speedIsContinuousInTheHand()
    {
        QFETCH(int, joint);
        QFETCH(int, side);
        QFETCH(bool, insertionFloor);
        QFETCH(double, scale);
        QFETCH(unsigned, seed);
        const RobotParams p = withInsertionFloor(m_cfg, insertionFloor);
        const Kinematics kin(p);
        TeleopParams tp = m_cfg.teleop;
        tp.motionScale = scale;
        const TeleopMapper probe(kin, tp);
        QVERIFY(!insertionFloor || probe.q3Lower() > p.joints[2].softMin + 0.01);
        std::mt19937 rng(seed);
        std::uniform_real_distribution<double> u(0.0, 1.0);
        std::uniform_int_distribution<int> rawAll(-350, 350);
        const double zone = zoneOf(tp, joint);
        const double count = tp.fullDeflectionSpeed * scale / m_cfg.fullScale / (1.0 - m_cfg.deadBand); // one count [m/s]
        int samples = 0, violations = 0, signChanges = 0;
        double worstRatio = 0.0, worstJump = 0.0, worstGain = 0.0;
        QString worst;
        while (samples < 1500) {
            // A position: the joint in the zone of its limit (2 %..120 % of the zone), the others anywhere.
            Eigen::Vector3d q;
            for (int j = 0; j < 3; ++j)
                q[j] = lowerOf(probe, p, j) + u(rng) * (upperOf(probe, p, j) - lowerOf(probe, p, j));
            const double d = zone * (0.02 + 1.18 * u(rng));
            q[joint] = side < 0 ? lowerOf(probe, p, joint) + d : upperOf(probe, p, joint) - d;
            if (kin.forward(q).status != KinematicsStatus::Ok)
                continue;
            const Eigen::Matrix3d toJoints = [&] { // camera-frame tip velocity → q̇
                Eigen::Matrix3d m;
                for (int c = 0; c < 3; ++c)
                    m.col(c) = kin.jointVelocity(q, probe.cameraFrame(q).col(c)).q;
                return m;
            }();
            // A hand: random (mode 0), random with the near joint's velocity taken out so that it
            // changes sign within a count or two (mode 1), or one axis alone (mode 2, the issue).
            std::array<int, 3> raw{};
            const int mode = samples % 3;
            if (mode == 0) {
                raw = {rawAll(rng), rawAll(rng), rawAll(rng)};
            } else if (mode == 1) {
                Eigen::Vector3d w(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5); // deflections
                const Eigen::Vector3d row = toJoints.row(joint).transpose();
                w -= row * (w.dot(row) / row.squaredNorm());
                w *= (0.05 + 0.95 * u(rng)) / w.cwiseAbs().maxCoeff();
                for (int i = 0; i < 3; ++i) // the raw value nearest to that deflection
                    raw[static_cast<std::size_t>(i)] = static_cast<int>(std::lround(
                        std::copysign(std::abs(w[i]) * (1.0 - m_cfg.deadBand) + m_cfg.deadBand, w[i]) * m_cfg.fullScale));
            } else {
                raw[static_cast<std::size_t>(samples / 3 % 3)] = (u(rng) < 0.5 ? -1 : 1) * (20 + static_cast<int>(330 * u(rng)));
            }
            ++samples;
            const double speed0 = firstStepSpeed(kin, tp, q, raw, m_cfg);
            const Eigen::Vector3d v0 = commandedCameraVelocity(raw, m_cfg, tp);
            Eigen::Vector3d capLow;
            for (int j = 0; j < 3; ++j) {
                const double dj = std::min(q[j] - lowerOf(probe, p, j), upperOf(probe, p, j) - q[j]);
                const double vmax = p.joints[static_cast<std::size_t>(j)].maxVelocity;
                capLow[j] = std::min(vmax * std::min(1.0, dj / zoneOf(tp, j)), dj / m_cfg.dt);
            }
            for (int axis = 0; axis < 3; ++axis)
                for (int step : {-1, 1}) {
                    std::array<int, 3> raw1 = raw;
                    raw1[static_cast<std::size_t>(axis)] = std::clamp(raw1[static_cast<std::size_t>(axis)] + step, -350, 350);
                    const Eigen::Vector3d v1 = commandedCameraVelocity(raw1, m_cfg, tp);
                    const Eigen::Vector3d dq = toJoints * (v1 - v0);
                    const Eigen::Vector3d qd0 = toJoints * v0, qd1 = toJoints * v1;
                    signChanges += (qd0[joint] < 0) != (qd1[joint] < 0);
                    const double bound = (v1 - v0).norm() + std::max(v0.norm(), v1.norm()) * dq.cwiseAbs().cwiseQuotient(capLow).maxCoeff();
                    const double speed1 = firstStepSpeed(kin, tp, q, raw1, m_cfg);
                    const double jump = std::abs(speed1 - speed0);
                    const double ratio = jump / (bound + 1e-12);
                    worstJump = std::max(worstJump, jump);
                    worstGain = std::max(worstGain, jump / count);
                    if (ratio > worstRatio) {
                        worstRatio = ratio;
                        worst = QStringLiteral("raw (%1, %2, %3) → axis %4 %5: %6 → %7 mm/s, bound %8 mm/s, q = (%9°, %10 mm, %11 mm)")
                                    .arg(raw[0]).arg(raw[1]).arg(raw[2]).arg(axis).arg(step > 0 ? "+1" : "−1")
                                    .arg(speed0 * 1e3, 0, 'f', 3).arg(speed1 * 1e3, 0, 'f', 3)
                                    .arg(bound * 1e3, 0, 'g', 3).arg(q[0] / kDeg, 0, 'f', 3).arg(q[1] / kMm, 0, 'f', 3).arg(q[2] / kMm, 0, 'f', 3);
                    }
                    if (jump > bound * (1.0 + 1e-9) + 1e-12)
                        ++violations;
                }
        }
        qInfo("%d samples × 6 one-count changes (%d sign changes of q%d's velocity): largest change %.3f mm/s "
              "(%.1f counts' worth, one count = %.4f mm/s), largest change / bound %.3g (%s), %d above the bound",
              samples, signChanges, joint + 1, worstJump * 1e3, worstGain, count * 1e3, worstRatio, qPrintable(worst), violations);
        QVERIFY2(violations == 0, qPrintable(QStringLiteral("%1 one-count changes above the bound; worst: %2").arg(violations).arg(worst)));
        QVERIFY(signChanges > 100); // the case of the issue was tried
    }

    // Issue #26: a pure push along the tool at the homed position of the shipped configuration
    // runs at deflection × full-deflection speed × motion scale whatever the raw value, although
    // q1, q2 and q3 lie inside their slow-down zones (3°, 3 mm and 3 mm above their soft minimums),
    // and q1 and q2 do not move. The table before and after the fix is printed by qInfo. The
    // second set puts q2 on its soft minimum itself, where its remnant must not stop the motion.
    void insertionAtHomeRunsAtTheDocumentedSpeed_data()
    {
        QTest::addColumn<int>("raw");
        QTest::addColumn<bool>("q2OnItsLimit");
        for (int raw = 160; raw <= 190; ++raw)
            QTest::addRow("raw %d", raw) << raw << false;
        for (int raw = 160; raw <= 190; ++raw)
            QTest::addRow("raw %d, q2 on its soft minimum", raw) << raw << true;
    }
    void insertionAtHomeRunsAtTheDocumentedSpeed()
    {
        QFETCH(int, raw);
        QFETCH(bool, q2OnItsLimit);
        const Kinematics kin(m_cfg.robot);
        TeleopMapper m(kin, m_cfg.teleop);
        Eigen::Vector3d home = m_cfg.home;
        if (q2OnItsLimit)
            home[1] = m_cfg.robot.joints[1].softMin;
        QCOMPARE(kin.forward(home).status, KinematicsStatus::Ok);
        m.engage(home, WristPose{});
        const double documented = deflection(raw, m_cfg) * m_cfg.teleop.fullDeflectionSpeed * m_cfg.teleop.motionScale;
        TeleopInput in;
        in.clutch = true;
        in.axes[2] = deflection(raw, m_cfg);
        const TeleopOutput first = m.step(in, m_cfg.dt);
        const int steps = 250; // 0.5 s at loop_hz
        for (int i = 1; i < steps; ++i)
            m.step(in, m_cfg.dt);
        const Eigen::Vector3d moved = kin.forward(m.targetQ()).tip - kin.forward(home).tip;
        const double mean = moved.norm() / (steps * m_cfg.dt);
        qInfo("raw %d, q2 = %.3f mm: first step %.3f mm/s, mean over 0.5 s %.3f mm/s, documented %.3f mm/s, slowdown %.3f",
              raw, home[1] / kMm, first.tipVelocity.norm() * 1e3, mean * 1e3, documented * 1e3, first.slowdown);
        QVERIFY2(std::abs(first.tipVelocity.norm() - documented) <= 0.02 * documented, "first step off the documented speed");
        QVERIFY2(std::abs(mean - documented) <= 0.02 * documented, "mean speed off the documented speed");
        QVERIFY(moved.normalized().dot(m.cameraFrame(home).col(2)) > 0.999999);
        QVERIFY(std::abs(m.targetQ()[0] - home[0]) < 1e-9);
        QVERIFY(std::abs(m.targetQ()[1] - home[1]) < 1e-9);
        QVERIFY(first.nearLimits & NearQ2Min); // the slow-down zone is in force, yet nothing slows
    }

    // A hand that really drives one joint into each limit (with another joint moving along at
    // 30 % of its max velocity): the joint's speed stays under the ramp vmax · d / zone, the
    // direction is kept, the joint ends exactly on the limit and the slow-down reaches zero.
    void slowDownRampsToZeroIntoEveryLimit_data()
    {
        addLimitColumns();
        for (const LimitRow &r : kLimitRows)
            QTest::newRow(r.name) << r.joint << r.side << r.insertionFloor;
    }
    void slowDownRampsToZeroIntoEveryLimit()
    {
        QFETCH(int, joint);
        QFETCH(int, side);
        QFETCH(bool, insertionFloor);
        const RobotParams p = withInsertionFloor(m_cfg, insertionFloor);
        const Kinematics kin(p);
        TeleopMapper m(kin, m_cfg.teleop);
        QVERIFY(!insertionFloor || m.q3Lower() > p.joints[2].softMin + 0.01);
        const double zone = zoneOf(m_cfg.teleop, joint);
        const double vmax = p.joints[static_cast<std::size_t>(joint)].maxVelocity;
        const double limit = side < 0 ? lowerOf(m, p, joint) : upperOf(m, p, joint);
        Eigen::Vector3d q(0.0, 0.235, 0.150);
        q[joint] = limit - side * 1.5 * zone;
        m.engage(q, WristPose{});
        const int other = (joint + 1) % 3;
        Eigen::Vector3d dir = Eigen::Vector3d::Zero(); // wanted q̇: the joint at its max velocity, the other at 30 %
        dir[joint] = side * vmax;
        dir[other] = 0.3 * p.joints[static_cast<std::size_t>(other)].maxVelocity;
        const std::uint32_t bit = insertionFloor ? NearMinInsertion : (NearQ1Min << (2 * joint + (side > 0 ? 1 : 0)));
        double lastSlowdown = 1.0;
        TeleopOutput out;
        for (int i = 0; i < 6000; ++i) { // 12 s at 500 Hz: > 16 zone / vmax for every joint
            const Eigen::Vector3d before = m.targetQ();
            // The hand that asks for dir here: camera-frame components of J·dir, largest 0.8.
            Eigen::Vector3d a = m.cameraFrame(before).transpose() * (kin.jacobian(before) * dir);
            a *= 0.8 / a.cwiseAbs().maxCoeff();
            TeleopInput in;
            in.clutch = true;
            in.axes = {a[0], a[1], a[2], 0, 0, 0};
            out = m.step(in, m_cfg.dt);
            QCOMPARE(out.status, KinematicsStatus::Ok);
            const double d = side * (limit - before[joint]);
            for (int j = 0; j < 3; ++j) {
                QVERIFY(out.targetQ[j] >= lowerOf(m, p, j));
                QVERIFY(out.targetQ[j] <= upperOf(m, p, j));
            }
            QVERIFY2(std::abs(out.jointVelocity[joint]) <= std::max(kApproachSpeedFloor, std::min(1.0, d / zone)) * vmax * (1 + 1e-12),
                     qPrintable(QStringLiteral("step %1: %2 above the ramp at %3").arg(i).arg(out.jointVelocity[joint]).arg(d)));
            if (d < zone) {
                QVERIFY(out.nearLimits & bit);
                QVERIFY(out.slowdown <= lastSlowdown + 1e-9); // falls towards the limit, no jump
                lastSlowdown = out.slowdown;
            }
            if (out.targetQ[joint] != limit && out.moving) { // kept the hand's direction
                const double kJoint = out.jointVelocity[joint] / dir[joint], kOther = out.jointVelocity[other] / dir[other];
                QVERIFY2(kJoint > 0.0 && std::abs(kJoint - kOther) <= 1e-6 * kJoint, qPrintable(QStringLiteral("step %1: direction changed").arg(i)));
            }
        }
        QCOMPARE(m.targetQ()[joint], limit);
        QVERIFY(std::abs(out.jointVelocity[joint]) < 1e-9);
        QVERIFY(out.slowdown < 1e-3);
    }

    void invalidInputHolds()
    {
        const Kinematics kin(params());
        TeleopMapper m(kin, TeleopParams{});
        const Eigen::Vector3d q0 = kin.inverse(tipA()).q;
        m.engage(q0, WristPose{});
        TeleopInput in;
        in.clutch = true;
        in.axes[1] = std::numeric_limits<double>::quiet_NaN();
        const TeleopOutput out = m.step(in, 0.01);
        QCOMPARE(out.status, KinematicsStatus::InvalidInput);
        QCOMPARE(out.targetQ, q0);
        QVERIFY(!out.moving);
        in.axes[1] = 0.5;
        QCOMPARE(m.step(in, std::numeric_limits<double>::infinity()).status, KinematicsStatus::InvalidInput);
    }

    void wristAndGripFollowTheHand()
    {
        const Kinematics kin(params());
        TeleopMapper m(kin, TeleopParams{});
        m.engage(kin.inverse(tipA()).q, WristPose{});
        TeleopInput in;
        in.clutch = true;
        in.axes[3] = 1.0;
        in.grip = true;
        for (int i = 0; i < 100; ++i)
            m.step(in, 0.01);
        const TeleopOutput out = m.step(in, 0.01);
        QVERIFY(std::abs(out.wrist.roll - 101 * 0.01 * TeleopParams{}.maxWristRate) < 1e-9);
        QCOMPARE(out.wrist.grip, 1.0); // closed, clamped at 1
        in.grip = false;
        for (int i = 0; i < 30; ++i)
            m.step(in, 0.01);
        QVERIFY(m.step(in, 0.01).wrist.grip < 0.7);
    }
};

QTEST_APPLESS_MAIN(TestTeleop)
#include "tst_teleop.moc"
