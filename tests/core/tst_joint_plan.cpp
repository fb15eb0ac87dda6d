// The validation case's joint plans: step structure, which joint each step moves, synchronisation,
// continuity across steps and the end point.
#include "sc/core/joint_plan.h"
#include "sc/core/kinematics.h"

#include <QTest>

#include <cmath>
#include <limits>

using namespace sc::core;

namespace {

std::array<double, 3> joints(const Eigen::Vector3d &tip)
{
    const IkResult r = Kinematics(referenceRobotParams()).inverse(tip);
    return {r.q.x(), r.q.y(), r.q.z()};
}

const std::array<double, 3> kFromA = joints(Eigen::Vector3d(0.2431147, 0.1723870, 0.1058209));
const std::array<double, 3> kToB = joints(Eigen::Vector3d(0.2636415, 0.0576293, -0.0215508));

} // namespace

Q_DECLARE_METATYPE(sc::core::ProfileKind)

class TestJointPlan : public QObject {
    Q_OBJECT
private slots:
    void kinds_data()
    {
        QTest::addColumn<ProfileKind>("kind");
        QTest::newRow("trapezoidal") << ProfileKind::Trapezoidal;
        QTest::newRow("scurve") << ProfileKind::SCurve;
    }

    void sequential_data() { kinds_data(); }
    void sequential()
    {
        QFETCH(ProfileKind, kind);
        const auto limits = axisLimits(referenceRobotParams());
        JointPlan plan;
        QCOMPARE(makeJointPlan(kFromA, kToB, limits, PlanMode::Sequential, kind, plan), PlanStatus::Ok);
        QCOMPARE(plan.steps.size(), std::size_t(3));
        double t = 0.0;
        std::array<double, 3> at = kFromA;
        for (std::size_t s = 0; s < 3; ++s) {
            const PlanStep &step = plan.steps[s];
            QCOMPARE(step.move.mask, std::uint8_t(1U << s));
            QCOMPARE(step.startTime, t);
            QCOMPARE(step.from, at);
            for (std::size_t i = 0; i < 3; ++i)
                QCOMPARE(step.to[i], i == s ? kToB[i] : at[i]);
            // Only its joint moves, and with its own time-optimal profile.
            AxisProfile alone;
            QCOMPARE(AxisProfile::plan(at[s], kToB[s], limits[s], kind, alone), PlanStatus::Ok);
            QCOMPARE(step.move.duration, alone.duration());
            for (int k = 0; k <= 100; ++k) {
                const auto smp = plan.sample(t + step.move.duration * k / 100.0);
                for (std::size_t i = 0; i < 3; ++i)
                    if (i != s) {
                        QCOMPARE(smp[i].position, at[i]);
                        QCOMPARE(smp[i].velocity, 0.0);
                    }
            }
            t += step.move.duration;
            at = step.to;
        }
        QCOMPARE(plan.duration, t);
        qInfo("sequential plan: %.4f s + %.4f s + %.4f s = %.4f s", plan.steps[0].move.duration,
              plan.steps[1].move.duration, plan.steps[2].move.duration, plan.duration);
        checkEnds(plan);
    }

    void simultaneous_data() { kinds_data(); }
    void simultaneous()
    {
        QFETCH(ProfileKind, kind);
        const auto limits = axisLimits(referenceRobotParams());
        JointPlan plan;
        QCOMPARE(makeJointPlan(kFromA, kToB, limits, PlanMode::Simultaneous, kind, plan), PlanStatus::Ok);
        QCOMPARE(plan.steps.size(), std::size_t(2));
        const PlanStep &first = plan.steps[0];
        QCOMPARE(first.move.mask, std::uint8_t(3));
        QCOMPARE(first.startTime, 0.0);
        QCOMPARE(first.to[0], kToB[0]);
        QCOMPARE(first.to[1], kToB[1]);
        QCOMPARE(first.to[2], kFromA[2]);
        // q1 and q2 start and end together.
        QVERIFY(std::abs(first.move.axes[0].duration() - first.move.duration) < 1e-12);
        QVERIFY(std::abs(first.move.axes[1].duration() - first.move.duration) < 1e-12);
        AxisProfile q1, q2;
        QCOMPARE(AxisProfile::plan(kFromA[0], kToB[0], limits[0], kind, q1), PlanStatus::Ok);
        QCOMPARE(AxisProfile::plan(kFromA[1], kToB[1], limits[1], kind, q2), PlanStatus::Ok);
        QCOMPARE(first.move.duration, std::max(q1.duration(), q2.duration()));
        for (int k = 1; k < 100; ++k) {
            const auto smp = plan.sample(first.move.duration * k / 100.0);
            QVERIFY(smp[0].velocity != 0.0);
            QVERIFY(smp[1].velocity != 0.0);
            QCOMPARE(smp[2].position, kFromA[2]);
        }
        const PlanStep &second = plan.steps[1];
        QCOMPARE(second.move.mask, std::uint8_t(4));
        QCOMPARE(second.startTime, first.move.duration);
        QCOMPARE(second.from, first.to);
        QCOMPARE(second.to, kToB);
        QCOMPARE(plan.duration, first.move.duration + second.move.duration);
        qInfo("simultaneous plan: %.4f s + %.4f s = %.4f s", first.move.duration, second.move.duration, plan.duration);
        checkEnds(plan);
    }

    void jointThatDoesNotMoveGivesAnEmptyStep()
    {
        std::array<double, 3> to = kToB;
        to[1] = kFromA[1];
        JointPlan plan;
        QCOMPARE(makeJointPlan(kFromA, to, axisLimits(referenceRobotParams()), PlanMode::Sequential,
                               ProfileKind::Trapezoidal, plan), PlanStatus::Ok);
        QCOMPARE(plan.steps.size(), std::size_t(3));
        QCOMPARE(plan.steps[1].move.duration, 0.0);
        QCOMPARE(plan.steps[2].startTime, plan.steps[1].startTime);
        checkEnds(plan);
    }

    void refusals()
    {
        auto limits = axisLimits(referenceRobotParams());
        JointPlan plan;
        plan.duration = 42.0;
        limits[2].maxVelocity = 0.0;
        QCOMPARE(makeJointPlan(kFromA, kToB, limits, PlanMode::Simultaneous, ProfileKind::Trapezoidal, plan),
                 PlanStatus::InvalidLimits);
        QCOMPARE(plan.duration, 42.0); // untouched
        limits = axisLimits(referenceRobotParams());
        std::array<double, 3> bad = kToB;
        bad[0] = std::numeric_limits<double>::quiet_NaN();
        QCOMPARE(makeJointPlan(kFromA, bad, limits, PlanMode::Sequential, ProfileKind::SCurve, plan), PlanStatus::InvalidInput);
        QCOMPARE(makeJointPlan(kFromA, kToB, limits, static_cast<PlanMode>(9), ProfileKind::SCurve, plan), PlanStatus::InvalidInput);
        QCOMPARE(JointPlan{}.sample(1.0)[0].position, 0.0);
    }

    void axisLimitsFromParams()
    {
        const RobotParams p = referenceRobotParams();
        const auto l = axisLimits(p);
        for (std::size_t i = 0; i < 3; ++i) {
            QCOMPARE(l[i].maxVelocity, p.joints[i].maxVelocity);
            QCOMPARE(l[i].maxAcceleration, p.joints[i].maxAcceleration);
            QCOMPARE(l[i].maxJerk, p.joints[i].maxJerk);
        }
        QVERIFY(std::abs(l[0].maxVelocity - 20.0 * M_PI / 180.0) < 1e-15);
        QCOMPARE(l[2].maxJerk, 0.600);
    }

private:
    /// Start and end at rest on from/to, and no jump anywhere in between.
    static void checkEnds(const JointPlan &plan)
    {
        const auto before = plan.sample(-1.0);
        const auto after = plan.sample(plan.duration + 1.0);
        const auto end = plan.sample(plan.duration);
        for (std::size_t i = 0; i < 3; ++i) {
            QCOMPARE(before[i].position, plan.steps.front().from[i]);
            QCOMPARE(after[i].position, plan.steps.back().to[i]);
            QCOMPARE(end[i].position, plan.steps.back().to[i]);
            QCOMPARE(end[i].velocity, 0.0);
        }
        const int n = 20000;
        auto prev = plan.sample(0.0);
        const double dt = plan.duration / n;
        for (int k = 1; k <= n; ++k) {
            const auto s = plan.sample(k * dt);
            for (std::size_t i = 0; i < 3; ++i) {
                QVERIFY(std::abs(s[i].position - prev[i].position) <= 0.35 * dt * 1.000001); // ≤ fastest vmax
                QVERIFY(std::abs(s[i].velocity - prev[i].velocity) <= 0.7 * dt * 1.000001);  // ≤ largest amax
            }
            prev = s;
        }
    }
};

QTEST_APPLESS_MAIN(TestJointPlan)
#include "tst_joint_plan.moc"
