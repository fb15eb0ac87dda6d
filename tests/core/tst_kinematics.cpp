// Kinematics: the reference case of the validation run against hand-derived joints, fixed-seed
// round trips over the whole workspace, the analytic Jacobian against finite differences, and
// every singular or invalid status.
#include "sc/core/kinematics.h"

#include <Eigen/LU>
#include <QTest>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

using namespace sc::core;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

const Eigen::Vector3d kTipA(0.2431147, 0.1723870, 0.1058209);
const Eigen::Vector3d kTipB(0.2636415, 0.0576293, -0.0215508);

double uniform(std::mt19937_64 &rng, double lo, double hi)
{
    return std::uniform_real_distribution<double>(lo, hi)(rng);
}

Eigen::Vector3d randomJoints(std::mt19937_64 &rng, const RobotParams &p)
{
    Eigen::Vector3d q;
    for (int i = 0; i < 3; ++i)
        q[i] = uniform(rng, p.joints[static_cast<std::size_t>(i)].travelMin,
                       p.joints[static_cast<std::size_t>(i)].travelMax);
    return q;
}

} // namespace

Q_DECLARE_METATYPE(Eigen::Vector3d)
Q_DECLARE_METATYPE(sc::core::KinematicsStatus)
Q_DECLARE_METATYPE(sc::core::LimitSet)

class TestKinematics : public QObject {
    Q_OBJECT
private slots:
    void referenceCase_data()
    {
        QTest::addColumn<Eigen::Vector3d>("tip");
        QTest::addColumn<Eigen::Vector3d>("expected");
        // Derived by hand (and checked with a calculator), independently of the code:
        // ins = |E − RCM|, ψ = asin(−y/ins), θ = atan2(−x, −z), q2 = R(ψ + π/2), q3 = R − m + ins.
        // A: ins = 316.2595421515 mm, ψ = −33.0301845°, θ = −113.5221195°.
        QTest::newRow("A") << kTipA << Eigen::Vector3d(-1.9813347594720254, 0.2982932565425771, 0.1662595421515373);
        // B: ins = 270.7257167714 mm, ψ = −12.2905768°, θ = −85.3268713°.
        QTest::newRow("B") << kTipB << Eigen::Vector3d(-1.4892348445995136, 0.4068855885676648, 0.1207257167713847);
    }
    void referenceCase()
    {
        QFETCH(Eigen::Vector3d, tip);
        QFETCH(Eigen::Vector3d, expected);
        const Kinematics k(referenceRobotParams());
        const IkResult ik = k.inverse(tip);
        QCOMPARE(ik.status, KinematicsStatus::Ok);
        QCOMPARE(ik.joint, -1);
        qInfo("q = (%.9f rad = %.6f deg, %.6f mm, %.6f mm)", ik.q.x(), ik.q.x() * 180.0 / kPi,
              ik.q.y() * 1e3, ik.q.z() * 1e3);
        QVERIFY2((ik.q - expected).cwiseAbs().maxCoeff() < 1e-12, "IGM differs from the hand-derived joints");
        const FkResult fk = k.forward(ik.q);
        QCOMPARE(fk.status, KinematicsStatus::Ok);
        QVERIFY2((fk.tip - tip).norm() < 1e-12, "FGM(IGM(tip)) off by 1e-9 mm or more");
        QVERIFY(k.withinLimits(ik.q, LimitSet::Travel));
        QVERIFY(std::abs(k.insertion(ik.q) - tip.norm()) < 1e-15);
    }

    void roundTripJointsTipJoints()
    {
        const RobotParams p = referenceRobotParams();
        const Kinematics k(p);
        std::mt19937_64 rng(20240611);
        int singular = 0;
        for (int n = 0; n < 20000; ++n) {
            const Eigen::Vector3d q = randomJoints(rng, p);
            const FkResult fk = k.forward(q);
            QCOMPARE(fk.status, KinematicsStatus::Ok);
            const IkResult ik = k.inverse(fk.tip);
            const double cosPsi = std::cos(q.y() / p.railRadius - kPi / 2.0);
            if (cosPsi <= 2.0 * kCosPsiTolerance) {
                // Within the documented tolerance of vertical: either status is acceptable.
                QVERIFY(ik.status == KinematicsStatus::OrientationUndefined || ik.status == KinematicsStatus::Ok);
                ++singular;
                continue;
            }
            QCOMPARE(ik.status, KinematicsStatus::Ok);
            // θ is ill-conditioned as cos ψ → 0: compare the arc it sweeps, not the angle.
            QVERIFY2(std::abs(sc::core::wrapAngle(ik.q.x() - q.x())) * cosPsi < 1e-13, qPrintable(QString::number(n)));
            QVERIFY2(std::abs(ik.q.y() - q.y()) < 1e-12, qPrintable(QString::number(n)));
            QVERIFY2(std::abs(ik.q.z() - q.z()) < 1e-12, qPrintable(QString::number(n)));
        }
        QVERIFY(singular < 10);
    }

    void roundTripTipJointsTip()
    {
        // Tips drawn around the whole workspace (a shell of insertion 0.1..0.5 m, every direction);
        // those the IGM accepts must come back exactly, those it refuses for a true reason.
        const RobotParams p = referenceRobotParams();
        const Kinematics k(p);
        std::mt19937_64 rng(7);
        int ok = 0;
        for (int n = 0; n < 20000; ++n) {
            Eigen::Vector3d dir(std::normal_distribution<double>()(rng), std::normal_distribution<double>()(rng),
                                std::normal_distribution<double>()(rng));
            const Eigen::Vector3d tip = dir.normalized() * uniform(rng, 0.1, 0.5);
            const IkResult ik = k.inverse(tip);
            const double ins = tip.norm();
            const double q3 = p.railRadius - p.endoscope.offsetM + ins;
            switch (ik.status) {
            case KinematicsStatus::Ok: {
                ++ok;
                QVERIFY(ik.q.x() > -kPi && ik.q.x() <= kPi);
                QVERIFY(k.withinLimits(ik.q, LimitSet::Travel));
                QVERIFY2((k.forward(ik.q).tip - tip).norm() < 1e-12, qPrintable(QString::number(n)));
                break;
            }
            case KinematicsStatus::Unreachable:
                QCOMPARE(ik.joint, 1);
                QVERIFY(-tip.y() / ins > 1e-5); // ψ > 0: above the rail's end
                break;
            case KinematicsStatus::OutsideTravel:
                QCOMPARE(ik.joint, 2);
                QVERIFY(q3 < 0.0 || q3 > 0.300);
                break;
            default:
                QFAIL(describe(ik.status));
            }
        }
        QVERIFY2(ok > 5000, qPrintable(QString::number(ok)));
    }

    void otherToolAndRcm()
    {
        RobotParams p = referenceRobotParams();
        p.rcm = Eigen::Vector3d(0.01, -0.02, 0.5);
        const Kinematics instrument(p, ToolKind::Instrument);
        QCOMPARE(instrument.toolOffset(), 0.550);
        const Eigen::Vector3d q(0.3, 0.2, 0.1);
        const FkResult fk = instrument.forward(q);
        QVERIFY(std::abs((fk.tip - p.rcm).norm() - (0.1 - 0.3 + 0.55)) < 1e-15);
        const IkResult ik = instrument.inverse(fk.tip);
        QCOMPARE(ik.status, KinematicsStatus::Ok);
        QVERIFY((ik.q - q).norm() < 1e-12);
        p.activeTool = ToolKind::Instrument;
        QCOMPARE(Kinematics(p).toolOffset(), 0.550);
    }

    void wrapsAngles_data()
    {
        QTest::addColumn<double>("in");
        QTest::addColumn<double>("out");
        QTest::newRow("0") << 0.0 << 0.0;
        QTest::newRow("pi") << kPi << kPi;
        QTest::newRow("-pi") << -kPi << kPi;
        QTest::newRow("3pi") << 3.0 * kPi << kPi;
        QTest::newRow("-3pi/2") << -1.5 * kPi << 0.5 * kPi;
        QTest::newRow("4pi+0.1") << 4.0 * kPi + 0.1 << 0.1;
        QTest::newRow("-0.1") << -0.1 << -0.1;
    }
    void wrapsAngles()
    {
        QFETCH(double, in);
        QFETCH(double, out);
        const double w = sc::core::wrapAngle(in);
        QVERIFY(w > -kPi && w <= kPi);
        QVERIFY2(std::abs(w - out) < 1e-12, qPrintable(QString::number(w, 'g', 17)));
    }
    void q1WrapsToPlusPi()
    {
        // d = RCM − tip = (−0, ·, negative): atan2 gives −π, the IGM must give +π.
        RobotParams p = referenceRobotParams();
        p.rcm = Eigen::Vector3d(-0.0, 0.0, 0.0);
        const IkResult ik = Kinematics(p).inverse(Eigen::Vector3d(0.0, 0.1, 0.2));
        QCOMPARE(ik.status, KinematicsStatus::Ok);
        QCOMPARE(ik.q.x(), kPi);
    }

    void jacobianMatchesFiniteDifferences()
    {
        const RobotParams p = referenceRobotParams();
        const Kinematics k(p);
        std::mt19937_64 rng(99);
        constexpr double h = 1e-6;
        for (int n = 0; n < 2000; ++n) {
            const Eigen::Vector3d q = randomJoints(rng, p);
            const Eigen::Matrix3d J = k.jacobian(q);
            for (int c = 0; c < 3; ++c) {
                Eigen::Vector3d dq = Eigen::Vector3d::Zero();
                dq[c] = h;
                const Eigen::Vector3d fd = (k.forward(q + dq).tip - k.forward(q - dq).tip) / (2.0 * h);
                QVERIFY2((J.col(c) - fd).norm() < 1e-8, qPrintable(QStringLiteral("n %1 col %2").arg(n).arg(c)));
            }
        }
    }
    void jointVelocityInvertsJacobian()
    {
        const RobotParams p = referenceRobotParams();
        const Kinematics k(p);
        std::mt19937_64 rng(5);
        for (int n = 0; n < 5000; ++n) {
            Eigen::Vector3d q = randomJoints(rng, p);
            q.y() = std::max(q.y(), 0.01); // away from the vertical singularity
            const Eigen::Vector3d v(uniform(rng, -0.1, 0.1), uniform(rng, -0.1, 0.1), uniform(rng, -0.1, 0.1));
            const IkResult r = k.jointVelocity(q, v);
            QCOMPARE(r.status, KinematicsStatus::Ok);
            const Eigen::Matrix3d J = k.jacobian(q);
            QVERIFY2((J * r.q - v).norm() < 1e-12 * (1.0 + v.norm()), qPrintable(QString::number(n)));
            QVERIFY((r.q - J.inverse() * v).norm() < 1e-9 * (1.0 + r.q.norm()));
        }
    }

    void inverseStatus_data()
    {
        QTest::addColumn<Eigen::Vector3d>("tip");
        QTest::addColumn<int>("limitSet");
        QTest::addColumn<int>("travelQ1Deg"); // q1 travel ± this
        QTest::addColumn<double>("softQ3Max");
        QTest::addColumn<KinematicsStatus>("status");
        QTest::addColumn<int>("joint");
        const auto T = int(LimitSet::Travel), S = int(LimitSet::Soft);
        QTest::newRow("at RCM") << Eigen::Vector3d(0, 0, 0) << T << 180 << 0.3 << KinematicsStatus::AtRcm << -1;
        QTest::newRow("within 1 um of RCM") << Eigen::Vector3d(5e-7, -5e-7, 5e-7) << T << 180 << 0.3 << KinematicsStatus::AtRcm << -1;
        QTest::newRow("vertical below RCM") << Eigen::Vector3d(0, 0.2, 0) << T << 180 << 0.3 << KinematicsStatus::OrientationUndefined << -1;
        QTest::newRow("cos psi 1e-7") << Eigen::Vector3d(2e-8, 0.2, 0) << T << 180 << 0.3 << KinematicsStatus::OrientationUndefined << -1;
        QTest::newRow("cos psi 1e-5 is fine") << Eigen::Vector3d(2e-6, 0.2, 0) << T << 180 << 0.3 << KinematicsStatus::Ok << -1;
        QTest::newRow("NaN") << Eigen::Vector3d(kNaN, 0.1, 0.1) << T << 180 << 0.3 << KinematicsStatus::InvalidInput << -1;
        QTest::newRow("inf") << Eigen::Vector3d(0.1, -kInf, 0.1) << T << 180 << 0.3 << KinematicsStatus::InvalidInput << -1;
        QTest::newRow("psi > 0 (above the rail)") << Eigen::Vector3d(0.1, -0.1, 0.2) << T << 180 << 0.3 << KinematicsStatus::Unreachable << 1;
        QTest::newRow("too deep: q3 > travel") << Eigen::Vector3d(0.3, 0.3, 0.3) << T << 180 << 0.3 << KinematicsStatus::OutsideTravel << 2;
        QTest::newRow("too shallow: q3 < 0") << Eigen::Vector3d(0.05, 0.05, 0.05) << T << 180 << 0.3 << KinematicsStatus::OutsideTravel << 2;
        QTest::newRow("q1 outside a narrow travel") << kTipA << T << 90 << 0.3 << KinematicsStatus::OutsideTravel << 0;
        QTest::newRow("soft q3 ignored for Travel") << kTipA << T << 180 << 0.15 << KinematicsStatus::Ok << -1;
        QTest::newRow("soft q3 enforced for Soft") << kTipA << S << 180 << 0.15 << KinematicsStatus::OutsideTravel << 2;
        QTest::newRow("B inside soft limits") << kTipB << S << 180 << 0.15 << KinematicsStatus::Ok << -1;
    }
    void inverseStatus()
    {
        QFETCH(Eigen::Vector3d, tip);
        QFETCH(int, limitSet);
        QFETCH(int, travelQ1Deg);
        QFETCH(double, softQ3Max);
        QFETCH(KinematicsStatus, status);
        QFETCH(int, joint);
        RobotParams p = referenceRobotParams();
        p.joints[0].travelMin = p.joints[0].softMin = -travelQ1Deg * kPi / 180.0;
        p.joints[0].travelMax = p.joints[0].softMax = travelQ1Deg * kPi / 180.0;
        p.joints[2].softMax = softQ3Max;
        const IkResult r = Kinematics(p).inverse(tip, static_cast<LimitSet>(limitSet));
        QCOMPARE(r.status, status);
        QCOMPARE(r.joint, joint);
        QVERIFY(r.q.allFinite());
        if (status != KinematicsStatus::Ok && status != KinematicsStatus::OutsideTravel
            && status != KinematicsStatus::Unreachable)
            QCOMPARE(r.q, Eigen::Vector3d::Zero().eval());
    }

    void jointVelocityStatus_data()
    {
        QTest::addColumn<Eigen::Vector3d>("q");
        QTest::addColumn<Eigen::Vector3d>("v");
        QTest::addColumn<KinematicsStatus>("status");
        const Eigen::Vector3d v(0.01, 0.02, -0.01);
        QTest::newRow("ok") << Eigen::Vector3d(0.1, 0.2, 0.1) << v << KinematicsStatus::Ok;
        QTest::newRow("vertical: q2 = 0") << Eigen::Vector3d(0.1, 0.0, 0.1) << v << KinematicsStatus::OrientationUndefined;
        QTest::newRow("vertical: q2 = pi R") << Eigen::Vector3d(0.1, kPi * 0.3, 0.1) << v << KinematicsStatus::OrientationUndefined;
        QTest::newRow("at RCM: ins = 0") << Eigen::Vector3d(0.1, 0.2, -0.15) << v << KinematicsStatus::AtRcm;
        QTest::newRow("NaN q") << Eigen::Vector3d(kNaN, 0.2, 0.1) << v << KinematicsStatus::InvalidInput;
        QTest::newRow("inf v") << Eigen::Vector3d(0.1, 0.2, 0.1) << Eigen::Vector3d(0, kInf, 0) << KinematicsStatus::InvalidInput;
    }
    void jointVelocityStatus()
    {
        QFETCH(Eigen::Vector3d, q);
        QFETCH(Eigen::Vector3d, v);
        QFETCH(KinematicsStatus, status);
        const IkResult r = Kinematics(referenceRobotParams()).jointVelocity(q, v);
        QCOMPARE(r.status, status);
        QVERIFY(r.q.allFinite());
        if (status != KinematicsStatus::Ok)
            QCOMPARE(r.q, Eigen::Vector3d::Zero().eval());
    }

    void forwardAndJacobianRefuseNonFinite()
    {
        const Kinematics k(referenceRobotParams());
        const FkResult fk = k.forward(Eigen::Vector3d(0.0, kNaN, 0.0));
        QCOMPARE(fk.status, KinematicsStatus::InvalidInput);
        QCOMPARE(fk.tip, Eigen::Vector3d::Zero().eval());
        QCOMPARE(k.jacobian(Eigen::Vector3d(kInf, 0, 0)), Eigen::Matrix3d::Zero().eval());
    }

    void withinLimitsReportsJoint()
    {
        RobotParams p = referenceRobotParams();
        p.joints[1].softMin = 0.1;
        const Kinematics k(p);
        int joint = 42;
        QVERIFY(k.withinLimits(Eigen::Vector3d(0.0, 0.2, 0.1), LimitSet::Soft, &joint));
        QCOMPARE(joint, -1);
        QVERIFY(!k.withinLimits(Eigen::Vector3d(0.0, 0.05, 0.1), LimitSet::Soft, &joint));
        QCOMPARE(joint, 1);
        QVERIFY(k.withinLimits(Eigen::Vector3d(0.0, 0.05, 0.1), LimitSet::Travel, &joint));
        QVERIFY(!k.withinLimits(Eigen::Vector3d(0.0, 0.2, 0.31), LimitSet::Travel, &joint));
        QCOMPARE(joint, 2);
        QVERIFY(!k.withinLimits(Eigen::Vector3d(kNaN, 0.2, 0.1), LimitSet::Travel, &joint));
        QCOMPARE(joint, 0);
        QVERIFY(k.withinLimits(Eigen::Vector3d(kPi, 0.47124, 0.3), LimitSet::Travel)); // bounds included
    }

    void describeIsPlainWords()
    {
        QStringList seen;
        for (KinematicsStatus s : {KinematicsStatus::Ok, KinematicsStatus::InvalidInput, KinematicsStatus::AtRcm,
                                   KinematicsStatus::OrientationUndefined, KinematicsStatus::OutsideTravel,
                                   KinematicsStatus::Unreachable}) {
            const QString d = QString::fromUtf8(describe(s));
            QVERIFY(!d.isEmpty());
            QVERIFY(!seen.contains(d));
            seen << d;
        }
    }
};

QTEST_APPLESS_MAIN(TestKinematics)
#include "tst_kinematics.moc"
