#pragma once
/// \file teleop.h
/// Teleoperation mapping: 3D-mouse deflections → tip velocity in the camera/RCM frame → joint
/// targets, with the motion scale, the tip speed limit, per-joint velocity limits and a smooth
/// slow-down near the soft limits and the minimum insertion depth. Pure and allocation-free.

#include "sc/core/kinematics.h"
#include "sc/core/wrist.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdint>

namespace sc::core {

/// Smallest approach-speed cap near a limit, as a fraction of the joint's max velocity. A joint
/// moving towards its limit more slowly than this (a rounding remnant) never slows the motion;
/// the per-joint clamp keeps it inside (it moves at most this × max velocity × dt sideways).
inline constexpr double kApproachSpeedFloor = 1e-6;

struct TeleopParams {
    double motionScale = 0.2;          ///< 0.05..1.0
    double fullDeflectionSpeed = 0.25; ///< tip speed at full deflection and scale 1 [m/s]
    double maxTipSpeed = 0.050;        ///< [m/s]
    double maxWristRate = 1.5707963;   ///< roll/pitch/yaw rate at full deflection [rad/s]
    double gripRate = 1.0;             ///< grip closing/opening rate [1/s]
    double slowdownZoneAngle = 0.0872665; ///< q1 [rad]
    double slowdownZoneLength = 0.010;    ///< q2, q3 and insertion [m]
};

/// Which limits are near (within the slow-down zone), as bits.
enum NearLimit : std::uint32_t {
    NearQ1Min = 1u << 0, NearQ1Max = 1u << 1, NearQ2Min = 1u << 2, NearQ2Max = 1u << 3,
    NearQ3Min = 1u << 4, NearQ3Max = 1u << 5, NearMinInsertion = 1u << 6,
    NearRollLimit = 1u << 7, NearPitchLimit = 1u << 8, NearYawLimit = 1u << 9,
};
/// Plain words for the first limit set in \a bits ("" when none).
const char *describeNearLimit(std::uint32_t bits);

/// The operator's hand this cycle, after the input settings (dead band, axis map) were applied.
struct TeleopInput {
    std::array<double, 6> axes{}; ///< x right, y up (image), z deeper along the tool; roll, pitch, yaw rates; each −1..1
    bool clutch = false;          ///< dead-man: motion only while held
    bool grip = false;            ///< held: close the grip; released: open
};

struct TeleopOutput {
    KinematicsStatus status = KinematicsStatus::Ok; ///< not Ok: no motion this cycle (reason)
    Eigen::Vector3d targetQ = Eigen::Vector3d::Zero(); ///< joint targets [rad, m, m], inside the soft limits
    Eigen::Vector3d jointVelocity = Eigen::Vector3d::Zero(); ///< applied q̇
    Eigen::Vector3d tipVelocity = Eigen::Vector3d::Zero();   ///< applied tip velocity, base frame [m/s]
    WristPose wrist;                  ///< wrist targets
    std::uint32_t nearLimits = 0;     ///< NearLimit bits
    double slowdown = 1.0;            ///< factor the approach caps applied to q̇ (after the velocity limits), 0..1; 1: no limit slowed the motion
    bool moving = false;
};

class TeleopMapper {
public:
    TeleopMapper(const Kinematics &kinematics, const TeleopParams &params);

    /// Starts from where the robot is (commanded joint setpoints and wrist pose).
    void engage(const Eigen::Vector3d &q, const WristPose &wrist);
    /// One control period of \a dt seconds. q̇ = J⁻¹ v is scaled as a whole, first to the
    /// velocity limits, then by f = min_j min(1, cap_j / |q̇_j|), where cap_j is the approach
    /// cap of the limit joint j's velocity approaches: max velocity × min(1, room / zone), at most
    /// room / dt, at least kApproachSpeedFloor × max velocity (docs/kinematics.md, Teleoperation).
    /// f is continuous in the hand and in q; the targets never leave the limits.
    /// \note Allocation-free; call from the control thread only.
    TeleopOutput step(const TeleopInput &input, double dt);

    void setMotionScale(double scale); ///< clamped to 0.05..1.0
    const TeleopParams &params() const { return m_params; }
    const Eigen::Vector3d &targetQ() const { return m_q; }

    /// Camera/RCM frame at \a q: columns x (image right), y (image up), z (along the tool, deeper).
    Eigen::Matrix3d cameraFrame(const Eigen::Vector3d &q) const;

    /// Lowest and highest q3 allowed: soft limits and the tool's minimum insertion.
    double q3Lower() const;
    double q3Upper() const;

private:
    const Kinematics &m_kin;
    TeleopParams m_params;
    Eigen::Vector3d m_q = Eigen::Vector3d::Zero();
    WristPose m_wrist;
};

} // namespace sc::core
