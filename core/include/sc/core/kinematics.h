#pragma once
/// \file kinematics.h
/// Geometric model of the spherical RCM robot (seed paper, eq. 1 and 2).
///
/// Frames: the base frame B has its origin anywhere; the remote centre of motion (RCM) is the
/// point `params.rcm` of B. The tool axis direction is
///   u(θ, ψ) = (cos ψ sin θ, sin ψ, cos ψ cos θ)
/// and the tool tip E lies `ins` behind the RCM along u:
///   E = RCM − ins · u,   ins = q3 − R + m,
/// with the joints q1 = θ [rad], q2 = R (ψ + π/2) [m, arc length on the rail],
/// q3 = (R − m) + ins [m, position on the insertion rail], R the rail radius and m the offset of
/// the active tool. See docs/kinematics.md.
///
/// \note Everything here is allocation-free, exception-free and deterministic; no output is ever
///       NaN: invalid or singular inputs yield a status and a zero vector.

#include "sc/core/robot_params.h"

#include <Eigen/Core>

namespace sc::core {

/// Outcome of a kinematic computation.
enum class KinematicsStatus {
    Ok,
    InvalidInput,         ///< a NaN or infinite component
    AtRcm,                ///< insertion ≤ kRcmTolerance: the tool axis orientation is undefined
    OrientationUndefined, ///< cos ψ ≤ kCosPsiTolerance: tool axis vertical, θ undefined
    OutsideTravel,        ///< a joint outside its travel (or its soft limits, when asked); see IkResult::joint
    Unreachable,          ///< ψ outside the range the rail covers (q2 outside its travel)
};

/// Plain-words description of a status ("tip at the remote centre of motion", …). Never null.
const char *describe(KinematicsStatus s);

/// Insertion below which the tip is considered to be at the RCM [m] (1 µm).
inline constexpr double kRcmTolerance = 1e-6;
/// |cos ψ| below which θ is considered undefined (tool axis within 1 µrad of vertical).
inline constexpr double kCosPsiTolerance = 1e-6;
/// Slack allowed when checking joints against limits [rad | m]: absorbs rounding at the bounds.
inline constexpr double kLimitTolerance = 1e-9;

/// Result of an inverse computation. `q` is zero unless status is Ok, except for OutsideTravel and
/// Unreachable (then q holds the computed, unreachable joint vector for diagnostics).
struct IkResult {
    KinematicsStatus status = KinematicsStatus::Ok;
    Eigen::Vector3d q = Eigen::Vector3d::Zero(); ///< (q1 [rad], q2 [m], q3 [m]), or q̇ for jointVelocity
    int joint = -1;                              ///< offending joint 0..2, or −1
};

/// Result of the forward model. `tip` is zero unless status is Ok.
struct FkResult {
    KinematicsStatus status = KinematicsStatus::Ok;
    Eigen::Vector3d tip = Eigen::Vector3d::Zero(); ///< tool tip in the base frame [m]
};

/// Which limits a check uses: the mechanical travel or the (narrower) soft limits.
enum class LimitSet { Travel, Soft };

/// Immutable kinematic model: R, m of the chosen tool, RCM and the joint limits.
class Kinematics {
public:
    /// Model of the robot carrying its active tool (uses params.tool().offsetM).
    explicit Kinematics(const RobotParams &params);
    /// Model of the robot carrying `tool`.
    Kinematics(const RobotParams &params, ToolKind tool);

    /// Inverse model (paper eq. 1): joints that put the tip at `tip` [m, base frame].
    /// Branch: cos ψ ≥ 0, ψ = asin(u_y) ∈ [−π/2, π/2], θ = atan2(u_x, u_z) wrapped to (−π, π].
    /// Status order: InvalidInput, AtRcm, OrientationUndefined, Unreachable (q2 outside travel,
    /// joint 1), OutsideTravel (q1 or q3 outside travel; with LimitSet::Soft any joint outside
    /// its soft limits).
    IkResult inverse(const Eigen::Vector3d &tip, LimitSet limits = LimitSet::Travel) const;

    /// Forward model (paper eq. 2): tip [m, base frame] for joints q. Any finite q is accepted
    /// (limits are not checked: use withinLimits); non-finite q → InvalidInput.
    FkResult forward(const Eigen::Vector3d &q) const;

    /// Analytic Jacobian d tip / d q (3×3; columns for q1 [m/rad], q2 [m/m], q3 [m/m]).
    /// Zero matrix for non-finite q.
    Eigen::Matrix3d jacobian(const Eigen::Vector3d &q) const;

    /// Joint velocity q̇ = J⁻¹ v for a tip velocity v [m/s] at joints q; result in IkResult::q
    /// (rad/s, m/s, m/s). Uses the orthogonality of J's columns (no matrix inversion).
    /// AtRcm / OrientationUndefined near the singularities, InvalidInput for non-finite input.
    IkResult jointVelocity(const Eigen::Vector3d &q, const Eigen::Vector3d &tipVelocity) const;

    /// Insertion beyond the RCM, ins = q3 − R + m [m].
    double insertion(const Eigen::Vector3d &q) const;

    /// True when every joint lies within `limits` (± kLimitTolerance). When false and `joint` is
    /// given, it receives the first offending joint (0..2); NaN counts as outside.
    bool withinLimits(const Eigen::Vector3d &q, LimitSet limits, int *joint = nullptr) const;

    const RobotParams &params() const { return m_params; }
    /// The m of the tool this model was built for [m].
    double toolOffset() const { return m_toolOffset; }

private:
    RobotParams m_params;
    double m_toolOffset = 0.0;
};

/// Wraps an angle to (−π, π] [rad]. Non-finite input is returned unchanged.
double wrapAngle(double angle);

/// The robot of the validation case (reference/validation-case.md): R = 0.3 m, m = 0.45 m,
/// RCM = 0, travel q1 ±π, q2 0..0.47124 m, q3 0..0.3 m (soft limits = travel), velocity,
/// acceleration and jerk limits of the table. Following error 5 mrad / 0.5 mm.
RobotParams referenceRobotParams();

} // namespace sc::core
