// The ICD motion law: limits respected at every sample, continuity, integrals, the ICD duration
// formulas, synchronisation, every refusal, and the streaming tracker.
#include "sc/core/motion_law.h"

#include <QTest>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

using namespace sc::core;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

double uniform(std::mt19937_64 &rng, double lo, double hi)
{
    return std::uniform_real_distribution<double>(lo, hi)(rng);
}
double logUniform(std::mt19937_64 &rng, double lo, double hi)
{
    return std::exp(uniform(rng, std::log(lo), std::log(hi)));
}

AxisLimits randomLimits(std::mt19937_64 &rng)
{
    return {logUniform(rng, 0.01, 2.0), logUniform(rng, 0.02, 20.0), logUniform(rng, 0.1, 2000.0)};
}

/// Checks one profile by dense sampling; returns an empty string or what went wrong.
QString checkProfile(const AxisProfile &p, double start, double target, const AxisLimits &l, ProfileKind kind)
{
    constexpr double eps = 1e-9;
    const double T = p.duration();
    const double d = target - start;
    if (!std::isfinite(T) || T < 0.0)
        return QStringLiteral("bad duration %1").arg(T);
    if (p.sample(-1.0).position != start || p.sample(T + 1.0).position != target)
        return QStringLiteral("ends not at rest at start/target");
    if (d == 0.0)
        return T == 0.0 || p.peakVelocity() == 0.0 ? QString() : QStringLiteral("zero-length move moves");
    const int n = 4000;
    const double dt = T / n;
    MotionSample prev = p.sample(0.0);
    if (std::abs(prev.position - start) > 1e-12 || prev.velocity != 0.0)
        return QStringLiteral("does not start at rest");
    double integral = 0.0;
    const double sign = d > 0 ? 1.0 : -1.0;
    for (int i = 1; i <= n; ++i) {
        const double t = i == n ? T * (1.0 - 1e-15) : i * dt;
        const MotionSample s = p.sample(t);
        if (!std::isfinite(s.position) || !std::isfinite(s.velocity) || !std::isfinite(s.acceleration))
            return QStringLiteral("non-finite sample at t=%1").arg(t);
        if (std::abs(s.velocity) > l.maxVelocity * (1 + eps))
            return QStringLiteral("|v| %1 > %2 at t=%3").arg(s.velocity).arg(l.maxVelocity).arg(t);
        if (std::abs(s.acceleration) > l.maxAcceleration * (1 + eps))
            return QStringLiteral("|a| %1 > %2 at t=%3").arg(s.acceleration).arg(l.maxAcceleration).arg(t);
        if (sign * s.velocity < -1e-12 * l.maxVelocity)
            return QStringLiteral("moves backwards at t=%1").arg(t);
        const double h = t - (i - 1) * dt;
        // Continuity: no sample may jump more than the limits allow over one step.
        if (std::abs(s.position - prev.position) > l.maxVelocity * h * (1 + eps) + 1e-15)
            return QStringLiteral("position jumps at t=%1").arg(t);
        if (std::abs(s.velocity - prev.velocity) > l.maxAcceleration * h * (1 + eps) + 1e-15)
            return QStringLiteral("velocity jumps at t=%1").arg(t);
        if (kind == ProfileKind::SCurve && std::abs(s.acceleration - prev.acceleration) > l.maxJerk * h * (1 + eps) + 1e-15)
            return QStringLiteral("|jerk| %1 > %2 at t=%3").arg((s.acceleration - prev.acceleration) / h).arg(l.maxJerk).arg(t);
        integral += (s.velocity + prev.velocity) / 2.0 * h;
        prev = s;
    }
    if (std::abs(prev.position - target) > 1e-9 * std::max(1.0, std::abs(d)) || std::abs(prev.velocity) > 1e-6 * l.maxVelocity)
        return QStringLiteral("does not arrive at rest: p %1 v %2").arg(prev.position - target).arg(prev.velocity);
    // Velocity integrates to the displacement (trapezoid rule: error O(a·dt²) at the kinks).
    if (std::abs(integral - d) > 1e-6 * std::abs(d) + 4.0 * l.maxAcceleration * dt * dt)
        return QStringLiteral("integral of v %1 != displacement %2").arg(integral, 0, 'g', 12).arg(d, 0, 'g', 12);
    return {};
}

double icdTrapezoidDuration(double D, const AxisLimits &l)
{
    const double v = l.maxVelocity, a = l.maxAcceleration;
    return D < v * v / a ? 2.0 * std::sqrt(D / a) : D / v + v / a;
}

} // namespace

Q_DECLARE_METATYPE(sc::core::ProfileKind)
Q_DECLARE_METATYPE(sc::core::PlanStatus)

class TestMotionLaw : public QObject {
    Q_OBJECT
private slots:
    void fixedCases_data()
    {
        QTest::addColumn<ProfileKind>("kind");
        QTest::addColumn<double>("start");
        QTest::addColumn<double>("target");
        QTest::addColumn<double>("v");
        QTest::addColumn<double>("a");
        QTest::addColumn<double>("j");
        for (ProfileKind k : {ProfileKind::Trapezoidal, ProfileKind::SCurve}) {
            const char *n = k == ProfileKind::Trapezoidal ? "trap" : "scurve";
            QTest::addRow("%s long", n) << k << 0.0 << 1.0 << 0.05 << 0.1 << 1.0;
            QTest::addRow("%s negative", n) << k << 0.3 << -0.2 << 0.05 << 0.1 << 1.0;
            QTest::addRow("%s triangular", n) << k << 0.0 << 0.01 << 0.05 << 0.1 << 1.0;
            QTest::addRow("%s tiny", n) << k << 0.1 << 0.1 + 1e-9 << 0.05 << 0.1 << 1.0;
            QTest::addRow("%s zero length", n) << k << 0.2 << 0.2 << 0.05 << 0.1 << 1.0;
            QTest::addRow("%s v < a2/j", n) << k << 0.0 << 1.0 << 0.005 << 0.1 << 1.0;
            QTest::addRow("%s short, a reached", n) << k << 0.0 << 0.03 << 0.2 << 0.1 << 10.0;
            QTest::addRow("%s short, a not reached", n) << k << 0.0 << -0.002 << 0.2 << 0.1 << 1.0;
            QTest::addRow("%s q1 reference", n) << k << -1.9813347594720254 << -1.4892348445995136
                                                << 0.3490658503988659 << 0.6981317007977318 << 6.981317007977318;
        }
    }
    void fixedCases()
    {
        QFETCH(ProfileKind, kind);
        QFETCH(double, start);
        QFETCH(double, target);
        QFETCH(double, v);
        QFETCH(double, a);
        QFETCH(double, j);
        const AxisLimits l{v, a, j};
        AxisProfile p;
        QCOMPARE(AxisProfile::plan(start, target, l, kind, p), PlanStatus::Ok);
        const QString err = checkProfile(p, start, target, l, kind);
        QVERIFY2(err.isEmpty(), qPrintable(err));
        QCOMPARE(p.start(), start);
        QCOMPARE(p.target(), target);
        const double D = std::abs(target - start);
        if (D == 0.0)
            QCOMPARE(p.duration(), 0.0);
        if (kind == ProfileKind::Trapezoidal)
            QVERIFY(std::abs(p.duration() - icdTrapezoidDuration(D, l)) <= 1e-12 * std::max(1.0, p.duration()));
    }

    void sCurveClosedForms_data()
    {
        // Durations derived independently for the cases of the ICD's S-curve.
        QTest::addColumn<double>("D");
        QTest::addColumn<double>("v");
        QTest::addColumn<double>("a");
        QTest::addColumn<double>("j");
        QTest::addColumn<double>("T");
        QTest::addColumn<double>("peakAcc");
        QTest::addColumn<double>("peakVel");
        // v ≥ a²/j, long: T = D/v + v/a + a/j.
        QTest::newRow("long, reaches a and v") << 1.0 << 0.05 << 0.1 << 1.0 << 1.0 / 0.05 + 0.5 + 0.1 << 0.1 << 0.05;
        // v < a²/j, long: a peaks at √(v j); T = D/v + 2√(v/j).
        QTest::newRow("long, a peaks at sqrt(vj)") << 1.0 << 0.005 << 0.1 << 1.0
                                                    << 1.0 / 0.005 + 2.0 * std::sqrt(0.005) << std::sqrt(0.005) << 0.005;
        // Short, neither v nor a reached: T = 4 (D / 2j)^(1/3).
        QTest::newRow("short, pure jerk") << 0.002 << 0.2 << 0.1 << 1.0 << 4.0 * std::cbrt(0.001) << 1.0 * std::cbrt(0.001)
                                          << 1.0 * std::pow(0.001, 2.0 / 3.0);
        // Short, a reached, v not: vp² + (a²/j) vp − aD = 0, T = 2(vp/a + a/j).
        {
            const double D = 0.03, a = 0.1, j = 10.0;
            const double vp = (-a * a / j + std::sqrt(std::pow(a * a / j, 2) + 4 * a * D)) / 2;
            QTest::newRow("short, a reached") << D << 0.2 << a << j << 2 * (vp / a + a / j) << a << vp;
        }
    }
    void sCurveClosedForms()
    {
        QFETCH(double, D);
        QFETCH(double, v);
        QFETCH(double, a);
        QFETCH(double, j);
        QFETCH(double, T);
        QFETCH(double, peakAcc);
        QFETCH(double, peakVel);
        AxisProfile p;
        QCOMPARE(AxisProfile::plan(0.0, D, {v, a, j}, ProfileKind::SCurve, p), PlanStatus::Ok);
        QVERIFY2(std::abs(p.duration() - T) < 1e-12 * T, qPrintable(QStringLiteral("%1 vs %2").arg(p.duration(), 0, 'g', 15).arg(T, 0, 'g', 15)));
        QVERIFY(std::abs(p.peakAcceleration() - peakAcc) < 1e-12 * peakAcc);
        QVERIFY(std::abs(p.peakVelocity() - peakVel) < 1e-12 * peakVel);
        // The peak acceleration is actually reached in the samples.
        double maxA = 0.0;
        for (int i = 0; i <= 20000; ++i) // the peaks all come within the first second here
            maxA = std::max({maxA, std::abs(p.sample(T * i / 20000.0).acceleration), std::abs(p.sample(i / 20000.0).acceleration)});
        QVERIFY(maxA > peakAcc * 0.999 && maxA <= peakAcc * (1 + 1e-12));
    }

    void randomProfiles_data()
    {
        QTest::addColumn<ProfileKind>("kind");
        QTest::newRow("trapezoidal") << ProfileKind::Trapezoidal;
        QTest::newRow("scurve") << ProfileKind::SCurve;
    }
    void randomProfiles()
    {
        QFETCH(ProfileKind, kind);
        std::mt19937_64 rng(kind == ProfileKind::Trapezoidal ? 11 : 12);
        for (int n = 0; n < 300; ++n) {
            const AxisLimits l = randomLimits(rng);
            const double start = uniform(rng, -1.0, 1.0);
            const double d = (n % 2 ? -1.0 : 1.0) * logUniform(rng, 1e-7, 2.0);
            AxisProfile p;
            QCOMPARE(AxisProfile::plan(start, start + d, l, kind, p), PlanStatus::Ok);
            const QString err = checkProfile(p, start, start + d, l, kind);
            QVERIFY2(err.isEmpty(), qPrintable(QStringLiteral("case %1: %2").arg(n).arg(err)));
            if (kind == ProfileKind::Trapezoidal) // the distance actually planned: start + d rounds
                QVERIFY(std::abs(p.duration() - icdTrapezoidDuration(std::abs(start + d - start), l)) <= 1e-12 * p.duration());
            else {
                // Jerk limiting can only lengthen a move, and by at most 2a/j.
                AxisProfile trap;
                QCOMPARE(AxisProfile::plan(start, start + d, l, ProfileKind::Trapezoidal, trap), PlanStatus::Ok);
                QVERIFY(p.duration() >= trap.duration() * (1 - 1e-12));
            }
            // Stretched to a longer duration, still valid and exactly that long.
            const double T = p.duration() * uniform(rng, 1.0, 3.0);
            AxisProfile s;
            QCOMPARE(AxisProfile::planWithDuration(start, start + d, l, kind, T, s), PlanStatus::Ok);
            QCOMPARE(s.duration(), T);
            QVERIFY(s.peakVelocity() <= p.peakVelocity() * (1 + 1e-12));
            const QString err2 = checkProfile(s, start, start + d, l, kind);
            QVERIFY2(err2.isEmpty(), qPrintable(QStringLiteral("stretched case %1: %2").arg(n).arg(err2)));
        }
    }

    void stretchedProfilesStillArrive_data() { randomProfiles_data(); }
    void stretchedProfilesStillArrive()
    {
        // Many cheap cases over wide ranges (stretch up to 1000×): the cruise velocity found for
        // the requested duration must make the segments end on the target, within the limits.
        QFETCH(ProfileKind, kind);
        std::mt19937_64 rng(kind == ProfileKind::Trapezoidal ? 41 : 42);
        for (int n = 0; n < 20000; ++n) {
            const AxisLimits l{logUniform(rng, 1e-3, 10), logUniform(rng, 1e-3, 100), logUniform(rng, 1e-2, 1e5)};
            const double D = logUniform(rng, 1e-9, 10);
            AxisProfile opt, p;
            QCOMPARE(AxisProfile::plan(0.0, D, l, kind, opt), PlanStatus::Ok);
            const double T = opt.duration() * logUniform(rng, 1.0, 1000.0);
            QCOMPARE(AxisProfile::planWithDuration(0.0, D, l, kind, T, p), PlanStatus::Ok);
            QCOMPARE(p.duration(), T);
            const MotionSample end = p.sample(T * (1.0 - 1e-13));
            QVERIFY2(std::abs(end.position - D) <= 1e-9 * D,
                     qPrintable(QStringLiteral("case %1: ends %2 off").arg(n).arg((end.position - D) / D)));
            QVERIFY(p.peakVelocity() <= std::min(l.maxVelocity, opt.peakVelocity()) * (1 + 1e-12));
            QVERIFY(p.peakAcceleration() <= l.maxAcceleration * (1 + 1e-12));
        }
    }

    void trapezoidSyncVelocityIsTheIcdFormula()
    {
        std::mt19937_64 rng(3);
        for (int n = 0; n < 500; ++n) {
            const AxisLimits l = randomLimits(rng);
            const double D = logUniform(rng, 1e-5, 2.0);
            const double T = icdTrapezoidDuration(D, l) * uniform(rng, 1.0, 5.0);
            AxisProfile s;
            QCOMPARE(AxisProfile::planWithDuration(0.0, D, l, ProfileKind::Trapezoidal, T, s), PlanStatus::Ok);
            const double a = l.maxAcceleration;
            const double vIcd = (a * T - std::sqrt(std::max(0.0, a * a * T * T - 4 * a * D))) / 2;
            QVERIFY2(std::abs(s.peakVelocity() - vIcd) < 1e-9 * vIcd, qPrintable(QString::number(n)));
        }
    }

    void synchronisedAxesEndTogether_data()
    {
        QTest::addColumn<ProfileKind>("kind");
        QTest::newRow("trapezoidal") << ProfileKind::Trapezoidal;
        QTest::newRow("scurve") << ProfileKind::SCurve;
    }
    void synchronisedAxesEndTogether()
    {
        QFETCH(ProfileKind, kind);
        std::mt19937_64 rng(kind == ProfileKind::Trapezoidal ? 21 : 22);
        for (int n = 0; n < 100; ++n) {
            std::array<double, 3> start{}, target{};
            std::array<AxisLimits, 3> l{};
            for (std::size_t i = 0; i < 3; ++i) {
                start[i] = uniform(rng, -1, 1);
                target[i] = start[i] + (static_cast<std::size_t>(n % 7) == i ? 0.0 : uniform(rng, -1, 1)); // sometimes a zero-length axis
                l[i] = randomLimits(rng);
            }
            const auto mask = static_cast<std::uint8_t>(1 + n % 7);
            MultiAxisMove free, sync;
            QCOMPARE(MultiAxisMove::plan(start, target, l, mask, kind, false, free), PlanStatus::Ok);
            QCOMPARE(MultiAxisMove::plan(start, target, l, mask, kind, true, sync), PlanStatus::Ok);
            QCOMPARE(sync.duration, free.duration);
            QCOMPARE(sync.mask, mask);
            for (std::size_t i = 0; i < 3; ++i) {
                const bool moves = (mask >> i) & 1U;
                const double goal = moves ? target[i] : start[i];
                if (moves && start[i] != target[i])
                    QVERIFY(std::abs(sync.axes[i].duration() - sync.duration) <= 1e-12 * sync.duration);
                if (!moves)
                    QCOMPARE(sync.axes[i].duration(), 0.0);
                const QString err = checkProfile(sync.axes[i], start[i], goal, l[i], kind);
                QVERIFY2(err.isEmpty(), qPrintable(QStringLiteral("case %1 axis %2: %3").arg(n).arg(i).arg(err)));
                QCOMPARE(sync.sample(sync.duration + 1)[i].position, goal);
            }
        }
    }

    void axesOutsideMaskStayAtStart()
    {
        const std::array<double, 3> start{0.1, 0.2, 0.3}, target{1.0, 2.0, 3.0};
        std::array<AxisLimits, 3> l{AxisLimits{0.1, 0.1, 1}, AxisLimits{0, 0, 0}, AxisLimits{0.1, 0.1, 1}};
        MultiAxisMove m;
        QCOMPARE(MultiAxisMove::plan(start, target, l, 0b101, ProfileKind::Trapezoidal, true, m), PlanStatus::Ok);
        for (double t : {0.0, 1.0, 5.0, 100.0})
            QCOMPARE(m.sample(t)[1].position, 0.2);
        QCOMPARE(m.sample(1000.0)[0].position, 1.0);
        QCOMPARE(m.sample(1000.0)[2].position, 3.0);
        QCOMPARE(MultiAxisMove::plan(start, target, l, 0b010, ProfileKind::Trapezoidal, true, m), PlanStatus::InvalidLimits);
    }

    void planWithDurationRefusals_data()
    {
        QTest::addColumn<ProfileKind>("kind");
        QTest::newRow("trapezoidal") << ProfileKind::Trapezoidal;
        QTest::newRow("scurve") << ProfileKind::SCurve;
    }
    void planWithDurationRefusals()
    {
        QFETCH(ProfileKind, kind);
        const AxisLimits l{0.05, 0.1, 1.0};
        AxisProfile opt, p;
        QCOMPARE(AxisProfile::plan(0.0, 0.4, l, kind, opt), PlanStatus::Ok);
        QCOMPARE(AxisProfile::planWithDuration(0.0, 0.4, l, kind, opt.duration() * 0.999, p), PlanStatus::InvalidDuration);
        QCOMPARE(AxisProfile::planWithDuration(0.0, 0.4, l, kind, kNaN, p), PlanStatus::InvalidDuration);
        QCOMPARE(AxisProfile::planWithDuration(0.0, 0.4, l, kind, kInf, p), PlanStatus::InvalidDuration);
        QCOMPARE(AxisProfile::planWithDuration(0.0, 0.4, l, kind, -1.0, p), PlanStatus::InvalidDuration);
        QCOMPARE(p.duration(), 0.0); // untouched on error
        QCOMPARE(AxisProfile::planWithDuration(0.0, 0.4, l, kind, opt.duration(), p), PlanStatus::Ok);
        QCOMPARE(p.duration(), opt.duration());
        QCOMPARE(AxisProfile::planWithDuration(0.5, 0.5, l, kind, 3.0, p), PlanStatus::Ok);
        QCOMPARE(p.duration(), 3.0);
        QCOMPARE(p.sample(1.0).position, 0.5);
    }

    void invalidLimits_data()
    {
        QTest::addColumn<ProfileKind>("kind");
        QTest::addColumn<double>("v");
        QTest::addColumn<double>("a");
        QTest::addColumn<double>("j");
        QTest::addColumn<PlanStatus>("status");
        for (ProfileKind k : {ProfileKind::Trapezoidal, ProfileKind::SCurve}) {
            const char *n = k == ProfileKind::Trapezoidal ? "trap" : "scurve";
            for (double bad : {0.0, -1.0, kNaN, kInf}) {
                QTest::addRow("%s v=%g", n, bad) << k << bad << 1.0 << 1.0 << PlanStatus::InvalidLimits;
                QTest::addRow("%s a=%g", n, bad) << k << 1.0 << bad << 1.0 << PlanStatus::InvalidLimits;
                QTest::addRow("%s j=%g", n, bad) << k << 1.0 << 1.0 << bad
                                                 << (k == ProfileKind::SCurve ? PlanStatus::InvalidLimits : PlanStatus::Ok);
            }
        }
    }
    void invalidLimits()
    {
        QFETCH(ProfileKind, kind);
        QFETCH(double, v);
        QFETCH(double, a);
        QFETCH(double, j);
        QFETCH(PlanStatus, status);
        AxisProfile p;
        QCOMPARE(AxisProfile::plan(0.0, 1.0, {v, a, j}, kind, p), status);
        QCOMPARE(AxisProfile::planWithDuration(0.0, 1.0, {v, a, j}, kind, 1e6, p), status);
        MultiAxisMove m;
        const std::array<AxisLimits, 3> l{AxisLimits{v, a, j}, AxisLimits{v, a, j}, AxisLimits{v, a, j}};
        QCOMPARE(MultiAxisMove::plan({0, 0, 0}, {1, 1, 1}, l, 7, kind, true, m), status);
    }

    void invalidInput()
    {
        const AxisLimits l{1, 1, 1};
        AxisProfile p;
        QCOMPARE(AxisProfile::plan(kNaN, 1.0, l, ProfileKind::Trapezoidal, p), PlanStatus::InvalidInput);
        QCOMPARE(AxisProfile::plan(0.0, kInf, l, ProfileKind::SCurve, p), PlanStatus::InvalidInput);
        QCOMPARE(AxisProfile::plan(0.0, 1.0, l, static_cast<ProfileKind>(2), p), PlanStatus::InvalidInput);
        QCOMPARE(AxisProfile::planWithDuration(0.0, kNaN, l, ProfileKind::SCurve, 5.0, p), PlanStatus::InvalidInput);
        MultiAxisMove m;
        const std::array<AxisLimits, 3> ls{l, l, l};
        QCOMPARE(MultiAxisMove::plan({0, 0, 0}, {1, 1, 1}, ls, 0, ProfileKind::Trapezoidal, false, m), PlanStatus::InvalidInput);
        QCOMPARE(MultiAxisMove::plan({0, 0, 0}, {1, 1, 1}, ls, 8, ProfileKind::Trapezoidal, false, m), PlanStatus::InvalidInput);
        QCOMPARE(MultiAxisMove::plan({0, 0, 0}, {1, kNaN, 1}, ls, 2, ProfileKind::Trapezoidal, false, m), PlanStatus::InvalidInput);
        QCOMPARE(MultiAxisMove::plan({0, 0, 0}, {1, kNaN, 1}, ls, 5, ProfileKind::Trapezoidal, false, m), PlanStatus::Ok);
        QCOMPARE(m.mask, std::uint8_t(5));
        // sample() outside the move, and NaN time.
        QCOMPARE(AxisProfile::plan(0.0, 1.0, l, ProfileKind::SCurve, p), PlanStatus::Ok);
        QCOMPARE(p.sample(-1.0).position, 0.0);
        QCOMPARE(p.sample(kNaN).position, 0.0);
        QCOMPARE(p.sample(kInf).position, 1.0);
        QCOMPARE(p.sample(kInf).velocity, 0.0);
        for (PlanStatus s : {PlanStatus::Ok, PlanStatus::InvalidLimits, PlanStatus::InvalidInput, PlanStatus::InvalidDuration})
            QVERIFY(std::string(describe(s)).size() > 1);
    }

    void streamReachesConstantTargetWithoutOvershoot()
    {
        std::mt19937_64 rng(31);
        for (int n = 0; n < 200; ++n) {
            const AxisLimits l = randomLimits(rng);
            const double dt = n % 2 ? 0.001 : 0.004;
            StreamState s{uniform(rng, -1, 1), 0.0, 0.0};
            const double target = s.position + (n % 3 ? 1.0 : -1.0) * logUniform(rng, 1e-6, 1.0);
            const double sign = target > s.position ? 1.0 : -1.0;
            const double tOpt = icdTrapezoidDuration(std::abs(target - s.position), l);
            const int maxSteps = static_cast<int>(tOpt / dt) + 3;
            int steps = 0;
            while (!(s.position == target && s.velocity == 0.0) && steps < maxSteps + 10) {
                const StreamState next = streamStep(s, target, l, dt);
                QVERIFY(std::abs(next.velocity) <= l.maxVelocity * (1 + 1e-12));
                QVERIFY(std::abs(next.acceleration) <= l.maxAcceleration * (1 + 1e-9));
                QVERIFY(std::abs(next.velocity - s.velocity - next.acceleration * dt) <= 1e-12 * (1 + std::abs(s.velocity)));
                QVERIFY2(sign * (next.position - target) <= 1e-15 * std::max(1.0, std::abs(target)),
                         qPrintable(QStringLiteral("case %1 overshoots by %2").arg(n).arg(sign * (next.position - target))));
                QVERIFY2(sign * next.velocity >= -1e-15 * l.maxVelocity, qPrintable(QStringLiteral("case %1 reverses").arg(n)));
                s = next;
                ++steps;
            }
            QVERIFY2(s.position == target && s.velocity == 0.0,
                     qPrintable(QStringLiteral("case %1 not at rest on target after %2 steps: e %3 v %4")
                                    .arg(n).arg(steps).arg(target - s.position).arg(s.velocity)));
            // Time-optimal up to the discretisation: within two cycles of the continuous optimum.
            QVERIFY2(steps * dt <= tOpt + 2.0 * dt, qPrintable(QStringLiteral("case %1: %2 s vs %3 s").arg(n).arg(steps * dt).arg(tOpt)));
            // And it stays there.
            for (int i = 0; i < 5; ++i)
                s = streamStep(s, target, l, dt);
            QCOMPARE(s.position, target);
            QCOMPARE(s.velocity, 0.0);
        }
    }

    void streamFollowsMovingTarget()
    {
        const AxisLimits l{0.05, 0.1, 1.0};
        const double dt = 0.002, A = 0.02, w = 1.0; // A·w = 0.4 vmax, A·w² = 0.2 amax
        StreamState s{0.0, 0.0, 0.0};
        double maxErrLate = 0.0;
        for (int i = 1; i <= 10000; ++i) {
            const double t = i * dt;
            const StreamState next = streamStep(s, A * std::sin(w * t), l, dt);
            QVERIFY(std::abs(next.velocity) <= l.maxVelocity * (1 + 1e-12));
            QVERIFY(std::abs(next.acceleration) <= l.maxAcceleration * (1 + 1e-9));
            s = next;
            if (t > 5.0)
                maxErrLate = std::max(maxErrLate, std::abs(s.position - A * std::sin(w * t)));
        }
        // Aiming to arrive at rest, the tracker lags a ramp of speed u by its braking distance
        // u²/2a (ICD: it follows a constant target time-optimally; it is told no target velocity).
        const double lagBound = (A * w) * (A * w) / (2.0 * l.maxAcceleration);
        qInfo("tracking a %.0f mm sine: max error after 5 s %.3g mm (u^2/2a = %.3g mm)", A * 1e3,
              maxErrLate * 1e3, lagBound * 1e3);
        QVERIFY(maxErrLate < 1.1 * lagBound);
        // A target that jumps back while moving fast: brakes within the limits, then arrives.
        s = {0.0, 0.05, 0.0};
        for (int i = 0; i < 5000; ++i) {
            const StreamState next = streamStep(s, -0.01, l, dt);
            QVERIFY(std::abs(next.acceleration) <= l.maxAcceleration * (1 + 1e-9));
            s = next;
        }
        QCOMPARE(s.position, -0.01);
        QCOMPARE(s.velocity, 0.0);
    }

    void streamLowersLiveVelocityAtMaxAcceleration()
    {
        const AxisLimits l{0.01, 0.1, 1.0};
        StreamState s{0.0, 0.05, 0.0};
        const double dt = 0.001;
        int steps = 0;
        while (s.velocity > l.maxVelocity) {
            s = streamStep(s, 10.0, l, dt);
            QVERIFY(std::abs(s.acceleration) <= l.maxAcceleration * (1 + 1e-9));
            ++steps;
        }
        QVERIFY(std::abs(steps - 400) <= 1); // (0.05 − 0.01) / 0.1 = 0.4 s
        QVERIFY(std::abs(s.velocity - l.maxVelocity) < 1e-12);
    }

    void streamRefusals()
    {
        const AxisLimits l{0.05, 0.1, 1.0};
        const StreamState s{0.1, 0.02, 0.0};
        StreamState out;
        QCOMPARE(streamStep(s, 0.2, l, 0.0, out), PlanStatus::InvalidDuration);
        QCOMPARE(out.position, 0.1);
        QCOMPARE(out.velocity, 0.02);
        QCOMPARE(out.acceleration, 0.0);
        QCOMPARE(streamStep(s, 0.2, l, kNaN, out), PlanStatus::InvalidDuration);
        QCOMPARE(streamStep(s, 0.2, AxisLimits{0.0, 0.1, 1.0}, 0.001, out), PlanStatus::InvalidLimits);
        QCOMPARE(streamStep(s, 0.2, AxisLimits{0.05, kNaN, 1.0}, 0.001, out), PlanStatus::InvalidLimits);
        QCOMPARE(streamStep(StreamState{kNaN, kInf, 0.0}, 0.2, l, 0.001, out), PlanStatus::InvalidInput);
        QCOMPARE(out.position, 0.0);
        QCOMPARE(out.velocity, 0.0);
        // A NaN target stops the axis as fast as the limits allow.
        QCOMPARE(streamStep(s, kNaN, l, 0.001, out), PlanStatus::InvalidInput);
        QVERIFY(std::abs(out.velocity - (0.02 - 0.1 * 0.001)) < 1e-15);
        QVERIFY(std::isfinite(out.position));
        StreamState b = s;
        for (int i = 0; i < 1000; ++i)
            b = streamStep(b, kNaN, l, 0.001);
        QCOMPARE(b.velocity, 0.0);
        QVERIFY(std::abs(b.position - (0.1 + 0.02 * 0.02 / (2 * 0.1))) < 1e-9);
    }
};

QTEST_APPLESS_MAIN(TestMotionLaw)
#include "tst_motion_law.moc"
