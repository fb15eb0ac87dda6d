#pragma once
/// \file robot_params.h
/// The robot's physical parameters and limits, as used by the kinematics, the planner and the
/// supervisor. Plain data, SI units throughout (m, rad, s); loaded and validated by
/// sc::drivers::ConfigStore.

#include <Eigen/Core>

#include <array>

namespace sc::core {

/// Number of robot joints (q1 rotation, q2 arc along the rail, q3 insertion).
inline constexpr int kJointCount = 3;

enum class ToolKind { Endoscope = 0, Instrument = 1 };

/// Limits of one joint. q1 in rad, rad/s, rad/s², rad/s³; q2 and q3 in m, m/s, m/s², m/s³.
struct JointLimits {
    double travelMin = 0.0;        ///< mechanical travel, lowest [rad|m]
    double travelMax = 0.0;        ///< mechanical travel, highest [rad|m]
    double softMin = 0.0;          ///< lowest target the console commands [rad|m]
    double softMax = 0.0;          ///< highest target the console commands [rad|m]
    double maxVelocity = 0.0;      ///< [rad/s | m/s]
    double maxAcceleration = 0.0;  ///< [rad/s² | m/s²]
    double maxJerk = 0.0;          ///< S-curve jerk limit [rad/s³ | m/s³]
    double maxFollowingError = 0.0;///< largest |setpoint − actual| [rad|m]
    double homeOffset = 0.0;       ///< position the axis takes at its home sensor [rad|m]
};

/// A tool mounted on the insertion rail.
struct ToolProfile {
    double offsetM = 0.0;       ///< the paper's m: q3 = (R − m) + insertion [m]
    double minInsertion = 0.0;  ///< smallest insertion allowed during teleoperation [m]
    bool usesPico = false;      ///< an active instrument driven by the Pico
};

/// Everything the kinematics and motion law need to know about the robot.
struct RobotParams {
    double railRadius = 0.300;                   ///< R [m]
    Eigen::Vector3d rcm = Eigen::Vector3d::Zero(); ///< RCM in the base frame [m]
    std::array<JointLimits, kJointCount> joints{};
    ToolProfile endoscope{0.450, 0.010, false};
    ToolProfile instrument{0.550, 0.010, true};
    ToolKind activeTool = ToolKind::Endoscope;

    const ToolProfile &tool() const
    {
        return activeTool == ToolKind::Endoscope ? endoscope : instrument;
    }
};

} // namespace sc::core
