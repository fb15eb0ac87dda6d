#pragma once
/// \file joint_plan.h
/// The validation case's multi-step joint plans (reference/validation-case.md) as data that can be
/// sampled and drawn: a sequence of ICD MOVEs, each starting when the previous one has ended.

#include "sc/core/motion_law.h"
#include "sc/core/robot_params.h"

#include <array>
#include <vector>

namespace sc::core {

enum class PlanMode {
    Sequential,   ///< q1, then q2, then q3 (three single-axis MOVEs)
    Simultaneous, ///< q1 with q2 synchronised, then q3 (two MOVEs)
};

/// One MOVE of a plan.
struct PlanStep {
    MultiAxisMove move;
    double startTime = 0.0;          ///< [s] from the start of the plan
    std::array<double, 3> from{};    ///< joints at the start of the step (rad, m, m)
    std::array<double, 3> to{};      ///< joints at its end
};

/// A whole plan. Not for the control path (allocates in makeJointPlan).
struct JointPlan {
    std::vector<PlanStep> steps;
    double duration = 0.0; ///< [s]

    /// All joints at time t [s] from the start; joints rest between steps, t < 0 → start,
    /// t ≥ duration → end. An empty plan samples as zeros.
    std::array<MotionSample, 3> sample(double t) const;
};

/// Builds the plan from `from` to `to`. Sequential always has 3 steps (masks 1, 2, 4), a joint that
/// does not move giving a step of duration 0; Simultaneous has 2 (mask 3 synchronised, mask 4).
/// On error `out` is left unchanged.
PlanStatus makeJointPlan(const std::array<double, 3> &from, const std::array<double, 3> &to,
                         const std::array<AxisLimits, 3> &limits, PlanMode mode, ProfileKind kind,
                         JointPlan &out);

/// The per-axis limits of `params.joints` (velocity, acceleration, jerk).
std::array<AxisLimits, 3> axisLimits(const RobotParams &params);

} // namespace sc::core
