#include "sc/core/motion_law.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sc::core {

namespace {

/// Relative slack accepted on a requested duration shorter than the time-optimal one.
constexpr double kDurationSlack = 1e-12;
/// Iteration bound of the synchronised S-curve root finder (Newton inside a bisection bracket:
/// converges in a handful of steps; the bound only guarantees termination).
constexpr int kMaxBisection = 200;
/// Fraction of AMAX the streaming tracker keeps in reserve when it plans to brake.
constexpr double kBrakingMargin = 1e-6;

bool positiveFinite(double x) { return std::isfinite(x) && x > 0.0; }

bool validKind(ProfileKind kind)
{
    return kind == ProfileKind::Trapezoidal || kind == ProfileKind::SCurve;
}

/// Jerk-limited acceleration phase from rest to vp (and its mirror image for braking).
struct AccelPhase {
    double jerkTime = 0.0;  ///< duration of each constant-jerk part [s]
    double constTime = 0.0; ///< duration of the constant-acceleration part [s]
    double peakAcc = 0.0;   ///< [unit/s²]
    double total() const { return 2.0 * jerkTime + constTime; }
};

AccelPhase sCurvePhase(double vp, double a, double j)
{
    AccelPhase p;
    if (vp * j >= a * a) { // reaches a
        p.jerkTime = a / j;
        p.constTime = std::max(0.0, vp / a - a / j);
        p.peakAcc = a;
    } else { // acceleration peaks at √(vp·j)
        p.jerkTime = std::sqrt(vp / j);
        p.constTime = 0.0;
        p.peakAcc = p.jerkTime * j;
    }
    return p;
}

double accelTime(double vp, const AxisLimits &l, ProfileKind kind)
{
    return kind == ProfileKind::Trapezoidal ? vp / l.maxAcceleration
                                            : sCurvePhase(vp, l.maxAcceleration, l.maxJerk).total();
}

/// Time-optimal peak velocity for a distance D > 0.
double optimalPeak(double D, const AxisLimits &l, ProfileKind kind)
{
    const double v = l.maxVelocity, a = l.maxAcceleration;
    if (kind == ProfileKind::Trapezoidal)
        return D < v * v / a ? std::min(v, std::sqrt(D * a)) : v;
    const double j = l.maxJerk;
    if (v * sCurvePhase(v, a, j).total() <= D)
        return v;
    double vp;
    if (D < 2.0 * a * a * a / (j * j)) {
        vp = std::cbrt(D * std::sqrt(j) / 2.0);
        vp *= vp;
    } else {
        const double b = a * a / j;
        vp = (-b + std::sqrt(b * b + 4.0 * a * D)) / 2.0;
    }
    return std::min(vp, v);
}


/// S-curve cruise velocity vp ≤ vOpt whose profile lasts exactly T ≥ T(vOpt), for D > 0.
/// T(vp) = Tacc(vp) + D/vp decreases strictly on (0, vOpt]. When a is reached (vp ≥ a²/j) it is
/// the smaller root of vp²/a + (a/j − T)·vp + D = 0; otherwise, with s = √vp, the smaller positive
/// root of 2s³/√j − T·s² + D = 0, found by Newton's method kept inside a bisection bracket.
double sCurveCruiseForDuration(double D, const AxisLimits &l, double T, double vOpt)
{
    const double a = l.maxAcceleration, j = l.maxJerk;
    const double aj = a / j;
    const double b = T - aj;
    const double disc = b * b - 4.0 * D / a;
    if (b > 0.0 && disc >= 0.0) {
        const double vp = 2.0 * D / (b + std::sqrt(disc)); // = a(b − √disc)/2 without cancellation
        if (vp * j >= a * a)
            return std::min(vp, vOpt);
    }
    const double sj = std::sqrt(j);
    auto g = [&](double x) { return 2.0 * x * x * x / sj - T * x * x + D; };
    double lo = std::sqrt(D / T);                          // g(lo) = 2 lo³/√j > 0
    double hi = std::min(std::sqrt(vOpt), std::sqrt(a * a / j)); // g(hi) ≤ 0 here
    double x = hi;
    for (int i = 0; i < kMaxBisection; ++i) {
        const double gx = g(x);
        if (gx > 0.0)
            lo = x;
        else
            hi = x;
        if (gx == 0.0 || hi - lo <= 4.0 * std::numeric_limits<double>::epsilon() * hi)
            break;
        const double dg = 6.0 * x * x / sj - 2.0 * T * x;
        double next = dg != 0.0 ? x - gx / dg : 0.5 * (lo + hi);
        if (!(next > lo && next < hi))
            next = 0.5 * (lo + hi);
        if (std::abs(next - x) <= 2.0 * std::numeric_limits<double>::epsilon() * x)
            return std::min(next * next, vOpt); // Newton converged (from one side: the bracket need not close)
        x = next;
    }
    return std::min(hi * hi, vOpt); // bracket closed on the root
}

} // namespace

const char *describe(PlanStatus s)
{
    switch (s) {
    case PlanStatus::Ok: return "ok";
    case PlanStatus::InvalidLimits: return "invalid limits (velocity, acceleration or jerk not positive and finite)";
    case PlanStatus::InvalidInput: return "invalid input (non-finite position, unknown profile or empty axis mask)";
    case PlanStatus::InvalidDuration: return "invalid duration (non-finite, or shorter than the time-optimal profile)";
    }
    return "unknown plan status";
}

bool validLimits(const AxisLimits &limits, ProfileKind kind)
{
    return positiveFinite(limits.maxVelocity) && positiveFinite(limits.maxAcceleration)
        && (kind != ProfileKind::SCurve || positiveFinite(limits.maxJerk));
}

void AxisProfile::build(double start, double target, const AxisLimits &limits, ProfileKind kind,
                        double vp, double duration)
{
    *this = AxisProfile{};
    m_start = start;
    m_target = target;
    m_kind = kind;
    m_duration = duration;
    if (start == target || vp <= 0.0)
        return;
    const double s = target > start ? 1.0 : -1.0;
    m_peakVelocity = vp;

    // Segment start times, jerks and start accelerations in the positive direction; the braking
    // half is laid out from the end so that the last segment ends exactly at `duration`.
    std::array<double, kMaxSegments> acc{};
    if (kind == ProfileKind::Trapezoidal) {
        const double a = limits.maxAcceleration;
        const double ta = vp / a;
        m_segmentCount = 3;
        m_t0 = {0.0, ta, std::max(ta, duration - ta)};
        acc = {a, 0.0, -a};
        m_peakAcceleration = a;
    } else {
        const double j = limits.maxJerk;
        const AccelPhase ph = sCurvePhase(vp, limits.maxAcceleration, j);
        const double tacc = ph.total();
        const double t4 = std::max(tacc, duration - tacc);
        m_segmentCount = 7;
        m_t0 = {0.0, ph.jerkTime, ph.jerkTime + ph.constTime, tacc, t4, t4 + ph.jerkTime,
                t4 + ph.jerkTime + ph.constTime};
        m_jerk = {j, 0.0, -j, 0.0, -j, 0.0, j};
        acc = {0.0, ph.peakAcc, ph.peakAcc, 0.0, 0.0, -ph.peakAcc, -ph.peakAcc};
        m_peakAcceleration = ph.peakAcc;
    }
    double p = 0.0, v = 0.0;
    for (int i = 0; i < m_segmentCount; ++i) {
        const auto k = static_cast<std::size_t>(i);
        m_p0[k] = start + s * p;
        m_v0[k] = s * v;
        m_a0[k] = s * acc[k];
        const double end = i + 1 < m_segmentCount ? m_t0[k + 1] : duration;
        const double dt = end - m_t0[k];
        const double jk = m_jerk[k];
        p += v * dt + acc[k] * dt * dt / 2.0 + jk * dt * dt * dt / 6.0;
        v += acc[k] * dt + jk * dt * dt / 2.0;
        m_jerk[k] = s * jk;
    }
}

PlanStatus AxisProfile::plan(double start, double target, const AxisLimits &limits, ProfileKind kind,
                             AxisProfile &out)
{
    if (!validKind(kind) || !std::isfinite(start) || !std::isfinite(target))
        return PlanStatus::InvalidInput;
    if (!validLimits(limits, kind))
        return PlanStatus::InvalidLimits;
    const double D = std::abs(target - start);
    if (D == 0.0) {
        out.build(start, target, limits, kind, 0.0, 0.0);
        return PlanStatus::Ok;
    }
    const double vp = optimalPeak(D, limits, kind);
    const double tacc = accelTime(vp, limits, kind);
    const double cruise = std::max(0.0, D / vp - tacc);
    out.build(start, target, limits, kind, vp, 2.0 * tacc + cruise);
    return PlanStatus::Ok;
}

PlanStatus AxisProfile::planWithDuration(double start, double target, const AxisLimits &limits,
                                         ProfileKind kind, double duration, AxisProfile &out)
{
    if (!validKind(kind) || !std::isfinite(start) || !std::isfinite(target))
        return PlanStatus::InvalidInput;
    if (!validLimits(limits, kind))
        return PlanStatus::InvalidLimits;
    if (!std::isfinite(duration) || duration < 0.0)
        return PlanStatus::InvalidDuration;
    const double D = std::abs(target - start);
    if (D == 0.0) {
        out.build(start, target, limits, kind, 0.0, duration);
        return PlanStatus::Ok;
    }
    const double vOpt = optimalPeak(D, limits, kind);
    const double tAcc = accelTime(vOpt, limits, kind);
    const double tOpt = 2.0 * tAcc + std::max(0.0, D / vOpt - tAcc);
    if (duration < tOpt * (1.0 - kDurationSlack))
        return PlanStatus::InvalidDuration;

    double vp = vOpt;
    if (duration > tOpt) {
        if (kind == ProfileKind::Trapezoidal) {
            // ICD: v' = (aT − √(a²T² − 4a|d|)) / 2, written as aD / ((aT + √…)/2) to avoid
            // cancellation when T is long.
            const double a = limits.maxAcceleration;
            const double disc = std::max(0.0, a * a * duration * duration - 4.0 * a * D);
            vp = 2.0 * a * D / (a * duration + std::sqrt(disc));
        } else {
            vp = sCurveCruiseForDuration(D, limits, duration, vOpt);
        }
        vp = std::min(vp, vOpt);
    }
    out.build(start, target, limits, kind, vp, duration);
    return PlanStatus::Ok;
}

MotionSample AxisProfile::sample(double t) const
{
    if (m_segmentCount == 0 || !(t > 0.0)) // at rest (a rest profile has start == target)
        return {m_start, 0.0, 0.0};
    if (t >= m_duration)
        return {m_target, 0.0, 0.0};
    int i = m_segmentCount - 1;
    while (i > 0 && m_t0[static_cast<std::size_t>(i)] > t)
        --i;
    const auto k = static_cast<std::size_t>(i);
    const double dt = t - m_t0[k];
    const double j = m_jerk[k];
    return {m_p0[k] + m_v0[k] * dt + m_a0[k] * dt * dt / 2.0 + j * dt * dt * dt / 6.0,
            m_v0[k] + m_a0[k] * dt + j * dt * dt / 2.0, m_a0[k] + j * dt};
}

PlanStatus MultiAxisMove::plan(const std::array<double, 3> &start, const std::array<double, 3> &target,
                               const std::array<AxisLimits, 3> &limits, std::uint8_t mask,
                               ProfileKind kind, bool synchronised, MultiAxisMove &out)
{
    if (mask == 0 || mask > 7 || !validKind(kind))
        return PlanStatus::InvalidInput;
    for (std::size_t i = 0; i < 3; ++i) {
        const bool moves = (mask >> i) & 1U;
        if (!std::isfinite(start[i]) || (moves && !std::isfinite(target[i])))
            return PlanStatus::InvalidInput;
        if (moves && !validLimits(limits[i], kind))
            return PlanStatus::InvalidLimits;
    }
    MultiAxisMove m;
    m.mask = mask;
    for (std::size_t i = 0; i < 3; ++i) {
        const bool moves = (mask >> i) & 1U;
        // An axis outside the mask rests; its limits may be anything, so plan it with dummy ones.
        const PlanStatus s = moves ? AxisProfile::plan(start[i], target[i], limits[i], kind, m.axes[i])
                                   : AxisProfile::plan(start[i], start[i], AxisLimits{1.0, 1.0, 1.0}, kind, m.axes[i]);
        if (s != PlanStatus::Ok)
            return s;
        m.duration = std::max(m.duration, m.axes[i].duration());
    }
    if (synchronised) {
        for (std::size_t i = 0; i < 3; ++i) {
            if (!((mask >> i) & 1U) || m.axes[i].duration() == m.duration)
                continue;
            const PlanStatus s = AxisProfile::planWithDuration(start[i], target[i], limits[i], kind,
                                                               m.duration, m.axes[i]);
            if (s != PlanStatus::Ok)
                return s;
        }
    }
    out = m;
    return PlanStatus::Ok;
}

std::array<MotionSample, 3> MultiAxisMove::sample(double t) const
{
    return {axes[0].sample(t), axes[1].sample(t), axes[2].sample(t)};
}

namespace {

/// Largest velocity w at the end of a step of dt (constant acceleration over the step) such that
/// the axis can still stop, in whole steps with |a| ≤ acc, at or before a target that lies `e`
/// ahead; v is the velocity now. Exact in discrete time: stopping from w = (k + f)·acc·dt covers
/// dt·(k·w − acc·dt·k²/2) + f·acc·dt²/2, so the step plus the stop covers
/// g(w) = dt·((k + 1)·w − acc·dt·k(k + 1)/2), linear in w on each [k, k + 1]·acc·dt.
/// `cap` bounds the answer (no need to look further).
double maxEndVelocity(double e, double v, double acc, double dt, double cap)
{
    const double c = e - v * dt / 2.0; // distance left for the rest of the step and the stop
    if (c < 0.0)
        return 2.0 * c / dt;           // overshoot already unavoidable: end this step at the target
    const double h = acc * dt;
    auto g = [&](double w) {
        const double k = std::floor(w / h);
        return dt * ((k + 1.0) * w - h * k * (k + 1.0) / 2.0);
    };
    if (g(cap) <= c)
        return cap;
    double k = std::floor((-1.0 + std::sqrt(1.0 + 8.0 * c / (h * dt))) / 2.0);
    // Rounding guard: k must satisfy h·dt·k(k+1)/2 ≤ c < h·dt·(k+1)(k+2)/2.
    if (h * dt * k * (k + 1.0) / 2.0 > c)
        k -= 1.0;
    else if (h * dt * (k + 1.0) * (k + 2.0) / 2.0 <= c)
        k += 1.0;
    k = std::max(k, 0.0);
    const double w = (c / dt + h * k * (k + 1.0) / 2.0) / (k + 1.0);
    return std::clamp(w, k * h, (k + 1.0) * h);
}

double finiteOrZero(double x) { return std::isfinite(x) ? x : 0.0; }

} // namespace

PlanStatus streamStep(const StreamState &state, double target, const AxisLimits &limits, double dt,
                      StreamState &out)
{
    const StreamState held{finiteOrZero(state.position), finiteOrZero(state.velocity), 0.0};
    if (!positiveFinite(limits.maxVelocity) || !positiveFinite(limits.maxAcceleration)) {
        out = held;
        return PlanStatus::InvalidLimits;
    }
    if (!positiveFinite(dt)) {
        out = held;
        return PlanStatus::InvalidDuration;
    }
    if (!std::isfinite(state.position) || !std::isfinite(state.velocity)) {
        out = held;
        return PlanStatus::InvalidInput;
    }
    const double v = state.velocity;
    const double vmax = limits.maxVelocity;
    const double dv = limits.maxAcceleration * dt;
    double w;
    if (!std::isfinite(target)) {
        w = v > 0.0 ? std::max(0.0, v - dv) : std::min(0.0, v + dv);
    } else {
        const double e = target - state.position;
        const double cap = std::max(vmax, std::abs(v)) + dv;
        // Braking is planned at slightly less than AMAX: the spare (1e-6·AMAX) absorbs the
        // rounding of p += v·dt, which would otherwise pile up over a long braking phase and
        // end in a 1e-13 overshoot.
        const double brake = limits.maxAcceleration * (1.0 - kBrakingMargin);
        w = e >= 0.0 ? maxEndVelocity(e, v, brake, dt, cap) : -maxEndVelocity(-e, -v, brake, dt, cap);
        w = std::clamp(w, -vmax, vmax);
        // Arriving this step (to rounding): land exactly on the target at rest, so that the
        // residue of the last step does not leave a creeping 1e-16 velocity behind.
        const double c = e - v * dt / 2.0;
        // Rounding of p += v·dt over a long braking phase drifts by a few ulp per step: accept a
        // billionth of this step's scale on top of the ulps of the positions.
        const double tol = 64.0 * std::numeric_limits<double>::epsilon() * (std::abs(target) + std::abs(state.position))
                         + 1e-9 * (std::abs(v) * dt + dv * dt);
        if (std::abs(c) <= tol && std::abs(v) <= dv) {
            out = StreamState{target, 0.0, -v / dt};
            return PlanStatus::Ok;
        }
    }
    w = std::clamp(w, v - dv, v + dv);
    out.position = state.position + (v + w) * dt / 2.0;
    out.velocity = w;
    out.acceleration = (w - v) / dt;
    return std::isfinite(target) ? PlanStatus::Ok : PlanStatus::InvalidInput;
}

StreamState streamStep(const StreamState &state, double target, const AxisLimits &limits, double dt)
{
    StreamState out;
    streamStep(state, target, limits, dt, out);
    return out;
}

} // namespace sc::core
