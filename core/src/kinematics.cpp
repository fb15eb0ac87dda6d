#include "sc/core/kinematics.h"

#include <cmath>
#include <numbers>

namespace sc::core {

namespace {

constexpr double kPi = std::numbers::pi;

bool finite(const Eigen::Vector3d &v)
{
    return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

double deg(double d) { return d * kPi / 180.0; }

} // namespace

const char *describe(KinematicsStatus s)
{
    switch (s) {
    case KinematicsStatus::Ok: return "ok";
    case KinematicsStatus::InvalidInput: return "invalid input (NaN or infinite value)";
    case KinematicsStatus::AtRcm:
        return "tip at the remote centre of motion: insertion too small, orientation undefined";
    case KinematicsStatus::OrientationUndefined:
        return "tool axis vertical (cos psi near 0): rotation q1 undefined";
    case KinematicsStatus::OutsideTravel: return "a joint would be outside its limits";
    case KinematicsStatus::Unreachable: return "unreachable: the rail does not cover that tool inclination";
    }
    return "unknown kinematics status";
}

double wrapAngle(double angle)
{
    if (!std::isfinite(angle))
        return angle;
    if (angle > -kPi && angle <= kPi)
        return angle;
    double r = std::remainder(angle, 2.0 * kPi); // [−π, π]
    if (r <= -kPi)
        r += 2.0 * kPi;
    return r;
}

Kinematics::Kinematics(const RobotParams &params)
    : Kinematics(params, params.activeTool)
{
}

Kinematics::Kinematics(const RobotParams &params, ToolKind tool)
    : m_params(params)
    , m_toolOffset(tool == ToolKind::Endoscope ? params.endoscope.offsetM : params.instrument.offsetM)
{
}

double Kinematics::insertion(const Eigen::Vector3d &q) const
{
    return q.z() - m_params.railRadius + m_toolOffset;
}

bool Kinematics::withinLimits(const Eigen::Vector3d &q, LimitSet limits, int *joint) const
{
    for (int i = 0; i < kJointCount; ++i) {
        const JointLimits &l = m_params.joints[static_cast<std::size_t>(i)];
        const double lo = limits == LimitSet::Travel ? l.travelMin : l.softMin;
        const double hi = limits == LimitSet::Travel ? l.travelMax : l.softMax;
        const double v = q[i];
        // Written so that NaN fails.
        if (!(v >= lo - kLimitTolerance && v <= hi + kLimitTolerance)) {
            if (joint)
                *joint = i;
            return false;
        }
    }
    if (joint)
        *joint = -1;
    return true;
}

IkResult Kinematics::inverse(const Eigen::Vector3d &tip, LimitSet limits) const
{
    IkResult r;
    if (!finite(tip)) {
        r.status = KinematicsStatus::InvalidInput;
        return r;
    }
    const Eigen::Vector3d d = m_params.rcm - tip; // = ins · u
    const double ins = d.norm();
    if (!(ins > kRcmTolerance)) {
        r.status = KinematicsStatus::AtRcm;
        return r;
    }
    const double horizontal = std::sqrt(d.x() * d.x() + d.z() * d.z()); // ins · cos ψ (no overflow at robot scales)
    if (!(horizontal > kCosPsiTolerance * ins)) {
        r.status = KinematicsStatus::OrientationUndefined;
        return r;
    }
    // atan2 of both components is better conditioned than asin near ±π/2.
    const double psi = std::atan2(d.y(), horizontal);
    double theta = std::atan2(d.x(), d.z());
    if (theta <= -kPi)
        theta = kPi; // atan2 gives −π for (−0, negative): wrap to (−π, π]
    const double R = m_params.railRadius;
    r.q = Eigen::Vector3d(theta, R * (psi + kPi / 2.0), (R - m_toolOffset) + ins);

    const JointLimits &l2 = m_params.joints[1];
    if (!(r.q.y() >= l2.travelMin - kLimitTolerance && r.q.y() <= l2.travelMax + kLimitTolerance)) {
        r.status = KinematicsStatus::Unreachable;
        r.joint = 1;
        return r;
    }
    int joint = -1;
    if (!withinLimits(r.q, LimitSet::Travel, &joint)
        || (limits == LimitSet::Soft && !withinLimits(r.q, LimitSet::Soft, &joint))) {
        r.status = KinematicsStatus::OutsideTravel;
        r.joint = joint;
        return r;
    }
    r.status = KinematicsStatus::Ok;
    return r;
}

FkResult Kinematics::forward(const Eigen::Vector3d &q) const
{
    FkResult r;
    if (!finite(q)) {
        r.status = KinematicsStatus::InvalidInput;
        return r;
    }
    const double psi = q.y() / m_params.railRadius - kPi / 2.0;
    const double ins = insertion(q);
    const double cp = std::cos(psi), sp = std::sin(psi);
    const double ct = std::cos(q.x()), st = std::sin(q.x());
    r.tip = m_params.rcm - ins * Eigen::Vector3d(cp * st, sp, cp * ct);
    r.status = KinematicsStatus::Ok;
    return r;
}

Eigen::Matrix3d Kinematics::jacobian(const Eigen::Vector3d &q) const
{
    if (!finite(q))
        return Eigen::Matrix3d::Zero();
    const double R = m_params.railRadius;
    const double psi = q.y() / R - kPi / 2.0;
    const double ins = insertion(q);
    const double cp = std::cos(psi), sp = std::sin(psi);
    const double ct = std::cos(q.x()), st = std::sin(q.x());
    Eigen::Matrix3d J;
    // E = RCM − ins·u(θ, ψ), ψ = q2/R − π/2, ins = q3 − R + m.
    J.col(0) = -ins * Eigen::Vector3d(cp * ct, 0.0, -cp * st);
    J.col(1) = -(ins / R) * Eigen::Vector3d(-sp * st, cp, -sp * ct);
    J.col(2) = -Eigen::Vector3d(cp * st, sp, cp * ct);
    return J;
}

IkResult Kinematics::jointVelocity(const Eigen::Vector3d &q, const Eigen::Vector3d &tipVelocity) const
{
    IkResult r;
    if (!finite(q) || !finite(tipVelocity)) {
        r.status = KinematicsStatus::InvalidInput;
        return r;
    }
    const double R = m_params.railRadius;
    const double psi = q.y() / R - kPi / 2.0;
    const double ins = insertion(q);
    const double cp = std::cos(psi), sp = std::sin(psi);
    const double ct = std::cos(q.x()), st = std::sin(q.x());
    if (!(std::abs(ins) > kRcmTolerance)) {
        r.status = KinematicsStatus::AtRcm;
        return r;
    }
    if (!(std::abs(cp) > kCosPsiTolerance)) {
        r.status = KinematicsStatus::OrientationUndefined;
        return r;
    }
    // The columns of J are orthogonal: e_θ·ins·cos ψ, e_ψ·ins/R and u (unit vectors, up to sign),
    // so J⁻¹ v is three dot products.
    const Eigen::Vector3d eTheta(ct, 0.0, -st);
    const Eigen::Vector3d ePsi(-sp * st, cp, -sp * ct);
    const Eigen::Vector3d u(cp * st, sp, cp * ct);
    r.q = Eigen::Vector3d(-eTheta.dot(tipVelocity) / (ins * cp), -R * ePsi.dot(tipVelocity) / ins,
                          -u.dot(tipVelocity));
    r.status = KinematicsStatus::Ok;
    return r;
}

RobotParams referenceRobotParams()
{
    RobotParams p;
    p.railRadius = 0.300;
    p.rcm = Eigen::Vector3d::Zero();
    p.endoscope = ToolProfile{0.450, 0.010, false};
    p.instrument = ToolProfile{0.550, 0.010, true};
    p.activeTool = ToolKind::Endoscope;
    JointLimits &q1 = p.joints[0];
    q1.travelMin = -kPi;
    q1.travelMax = kPi;
    q1.maxVelocity = deg(20.0);
    q1.maxAcceleration = deg(40.0);
    q1.maxJerk = deg(400.0);
    q1.maxFollowingError = 0.005;
    JointLimits &q2 = p.joints[1];
    q2.travelMin = 0.0;
    q2.travelMax = 0.47124;
    q2.maxVelocity = 0.050;
    q2.maxAcceleration = 0.100;
    q2.maxJerk = 1.000;
    q2.maxFollowingError = 0.0005;
    JointLimits &q3 = p.joints[2];
    q3.travelMin = 0.0;
    q3.travelMax = 0.300;
    q3.maxVelocity = 0.030;
    q3.maxAcceleration = 0.060;
    q3.maxJerk = 0.600;
    q3.maxFollowingError = 0.0005;
    for (JointLimits &l : p.joints) {
        l.softMin = l.travelMin;
        l.softMax = l.travelMax;
        l.homeOffset = l.travelMin;
    }
    return p;
}

} // namespace sc::core
