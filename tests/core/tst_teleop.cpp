// Teleoperation mapping: direction, speed, limits, dead-man and invalid input.
#include "sc/core/teleop.h"

#include <QTest>

#include <numbers>
#include <random>

using namespace sc::core;

namespace {

RobotParams params()
{
    RobotParams p = referenceRobotParams();
    return p;
}

Eigen::Vector3d tipA() { return {0.2431147, 0.1723870, 0.1058209}; }

} // namespace

class TestTeleop : public QObject {
    Q_OBJECT
private slots:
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
