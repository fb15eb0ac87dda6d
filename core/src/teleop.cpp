#include "sc/core/teleop.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace sc::core {

const char *describeNearLimit(std::uint32_t bits)
{
    if (bits & NearMinInsertion) return "near the minimum insertion depth";
    if (bits & NearQ1Min) return "q1 near its lower limit";
    if (bits & NearQ1Max) return "q1 near its upper limit";
    if (bits & NearQ2Min) return "q2 near its lower limit";
    if (bits & NearQ2Max) return "q2 near its upper limit";
    if (bits & NearQ3Min) return "q3 near its lower limit (retracted)";
    if (bits & NearQ3Max) return "q3 near its upper limit (fully inserted)";
    if (bits & NearRollLimit) return "wrist roll at its limit";
    if (bits & NearPitchLimit) return "wrist pitch at its limit";
    if (bits & NearYawLimit) return "wrist yaw at its limit";
    return "";
}

namespace {

/// Fastest a joint may move towards the limit \a room away [rad | m] this period of \a dt [s]:
/// its max velocity at the zone edge and beyond, falling linearly to zero at the limit, and never
/// further than the limit in one period (the last step shortened); never below the floor, so
/// that a remnant of a joint that does not move never stops the motion. [rad/s | m/s]
double approachCap(double room, double zone, double maxVelocity, double dt)
{
    const double r = std::max(room, 0.0);
    const double ramp = zone > 0.0 ? maxVelocity * std::min(1.0, r / zone) : (r > 0.0 ? maxVelocity : 0.0);
    return std::max(kApproachSpeedFloor * maxVelocity, std::min(ramp, r / dt));
}

} // namespace

TeleopMapper::TeleopMapper(const Kinematics &kinematics, const TeleopParams &params)
    : m_kin(kinematics), m_params(params)
{
    setMotionScale(params.motionScale);
}

void TeleopMapper::setMotionScale(double scale)
{
    m_params.motionScale = std::isfinite(scale) ? std::clamp(scale, 0.05, 1.0) : 0.2;
}

void TeleopMapper::engage(const Eigen::Vector3d &q, const WristPose &wrist)
{
    m_q = q;
    m_wrist = wrist;
}

Eigen::Matrix3d TeleopMapper::cameraFrame(const Eigen::Vector3d &q) const
{
    // z: the tool axis from the RCM towards the tip, u = −(cos ψ sin θ, sin ψ, cos ψ cos θ).
    // x: ∂u/∂θ normalised, (−cos θ, 0, sin θ) whatever ψ, so the frame never degenerates.
    const double theta = q[0];
    const double psi = q[1] / m_kin.params().railRadius - std::numbers::pi / 2.0;
    const Eigen::Vector3d z(-std::cos(psi) * std::sin(theta), -std::sin(psi), -std::cos(psi) * std::cos(theta));
    const Eigen::Vector3d x(-std::cos(theta), 0.0, std::sin(theta));
    Eigen::Matrix3d f;
    f.col(0) = x;
    f.col(1) = x.cross(z); // image up (x right, y up, z forward)
    f.col(2) = z;
    return f;
}

double TeleopMapper::q3Lower() const
{
    const RobotParams &p = m_kin.params();
    const double insertionFloor = p.railRadius - m_kin.toolOffset() + p.tool().minInsertion;
    return std::max(p.joints[2].softMin, insertionFloor);
}

double TeleopMapper::q3Upper() const
{
    return m_kin.params().joints[2].softMax;
}

TeleopOutput TeleopMapper::step(const TeleopInput &input, double dt)
{
    TeleopOutput out;
    out.targetQ = m_q;
    out.wrist = m_wrist;
    bool finite = std::isfinite(dt) && dt > 0.0;
    for (double a : input.axes)
        finite = finite && std::isfinite(a);
    if (!finite) {
        out.status = KinematicsStatus::InvalidInput;
        return out;
    }
    const RobotParams &p = m_kin.params();
    std::array<double, 3> lo{p.joints[0].softMin, p.joints[1].softMin, q3Lower()};
    std::array<double, 3> hi{p.joints[0].softMax, p.joints[1].softMax, q3Upper()};
    const std::array<double, 3> zone{m_params.slowdownZoneAngle, m_params.slowdownZoneLength, m_params.slowdownZoneLength};
    for (int j = 0; j < 3; ++j) {
        if (m_q[j] - lo[j] < zone[j])
            out.nearLimits |= (j == 2 && lo[2] > p.joints[2].softMin) ? NearMinInsertion : (NearQ1Min << (2 * j));
        if (hi[j] - m_q[j] < zone[j])
            out.nearLimits |= NearQ1Max << (2 * j);
    }

    // Wrist and grip follow the rotations only while the clutch is held; grip follows its button.
    if (input.clutch) {
        const double rate = m_params.maxWristRate * dt;
        WristPose w = m_wrist;
        w.roll += std::clamp(input.axes[3], -1.0, 1.0) * rate;
        w.pitch += std::clamp(input.axes[4], -1.0, 1.0) * rate;
        w.yaw += std::clamp(input.axes[5], -1.0, 1.0) * rate;
        w.grip += (input.grip ? 1.0 : -1.0) * m_params.gripRate * dt;
        const WristPose c = clampToRange(w);
        if (c.roll != w.roll) out.nearLimits |= NearRollLimit;
        if (c.pitch != w.pitch) out.nearLimits |= NearPitchLimit;
        if (c.yaw != w.yaw) out.nearLimits |= NearYawLimit;
        m_wrist = c;
        out.wrist = c;
    }
    if (!input.clutch)
        return out;

    // Tip velocity in the camera frame, scaled, then limited to the tip speed limit.
    Eigen::Vector3d vCam(std::clamp(input.axes[0], -1.0, 1.0), std::clamp(input.axes[1], -1.0, 1.0),
                         std::clamp(input.axes[2], -1.0, 1.0));
    vCam *= m_params.fullDeflectionSpeed * m_params.motionScale;
    if (const double n = vCam.norm(); n > m_params.maxTipSpeed)
        vCam *= m_params.maxTipSpeed / n;
    const Eigen::Vector3d v = cameraFrame(m_q) * vCam;
    if (v.squaredNorm() == 0.0)
        return out;

    const IkResult qd = m_kin.jointVelocity(m_q, v);
    if (qd.status != KinematicsStatus::Ok) {
        out.status = qd.status;
        return out;
    }
    Eigen::Vector3d qdot = qd.q;
    // Per-joint velocity limits: scale the whole vector so the direction is kept.
    double scale = 1.0;
    for (int j = 0; j < 3; ++j)
        if (std::abs(qdot[j]) > p.joints[j].maxVelocity)
            scale = std::min(scale, p.joints[j].maxVelocity / std::abs(qdot[j]));
    qdot *= scale;
    // Near a limit: the whole vector is scaled so that no joint exceeds its approach cap. Each
    // ratio cap/|q̇_j| is ≥ 1 for a joint that barely moves, so a rounding remnant never slows
    // the motion, and the factor is continuous in q̇ and in q (docs/kinematics.md).
    double slow = 1.0;
    for (int j = 0; j < 3; ++j) {
        if (qdot[j] == 0.0)
            continue;
        const double cap = approachCap(qdot[j] < 0.0 ? m_q[j] - lo[j] : hi[j] - m_q[j], zone[j], p.joints[j].maxVelocity, dt);
        slow = std::min(slow, cap / std::abs(qdot[j]));
    }
    qdot *= slow;
    // The cap keeps every joint faster than its floor inside its limits; a slower one (a remnant)
    // or a rounding at the limit is clamped on its own, by at most the floor × dt.
    Eigen::Vector3d next = m_q + qdot * dt;
    for (int j = 0; j < 3; ++j) {
        const double c = std::clamp(next[j], std::min(lo[j], m_q[j]), std::max(hi[j], m_q[j]));
        if (c != next[j]) {
            next[j] = c;
            qdot[j] = (c - m_q[j]) / dt;
        }
    }
    out.slowdown = slow;
    out.jointVelocity = qdot;
    out.tipVelocity = m_kin.jacobian(m_q) * qdot;
    out.targetQ = next;
    out.moving = qdot.squaredNorm() > 0.0;
    m_q = next;
    return out;
}

} // namespace sc::core
