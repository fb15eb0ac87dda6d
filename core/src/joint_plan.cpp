#include "sc/core/joint_plan.h"

namespace sc::core {

PlanStatus makeJointPlan(const std::array<double, 3> &from, const std::array<double, 3> &to,
                         const std::array<AxisLimits, 3> &limits, PlanMode mode, ProfileKind kind,
                         JointPlan &out)
{
    if (mode != PlanMode::Sequential && mode != PlanMode::Simultaneous)
        return PlanStatus::InvalidInput;
    const std::array<std::uint8_t, 3> sequential{1, 2, 4};
    const std::array<std::uint8_t, 2> simultaneous{3, 4};
    const std::uint8_t *masks = mode == PlanMode::Sequential ? sequential.data() : simultaneous.data();
    const std::size_t count = mode == PlanMode::Sequential ? sequential.size() : simultaneous.size();

    JointPlan plan;
    plan.steps.reserve(count);
    std::array<double, 3> at = from;
    double time = 0.0;
    for (std::size_t s = 0; s < count; ++s) {
        PlanStep step;
        step.startTime = time;
        step.from = at;
        step.to = at;
        for (std::size_t i = 0; i < 3; ++i)
            if ((masks[s] >> i) & 1U)
                step.to[i] = to[i];
        const PlanStatus st = MultiAxisMove::plan(step.from, step.to, limits, masks[s], kind,
                                                  /*synchronised=*/true, step.move);
        if (st != PlanStatus::Ok)
            return st;
        time += step.move.duration;
        at = step.to;
        plan.steps.push_back(step);
    }
    plan.duration = time;
    out = std::move(plan);
    return PlanStatus::Ok;
}

std::array<MotionSample, 3> JointPlan::sample(double t) const
{
    if (steps.empty())
        return {};
    // The last step that has started; before the first one its t < 0 gives the start at rest.
    std::size_t k = 0;
    for (std::size_t s = 1; s < steps.size(); ++s)
        if (t >= steps[s].startTime)
            k = s;
    return steps[k].move.sample(t - steps[k].startTime);
}

std::array<AxisLimits, 3> axisLimits(const RobotParams &params)
{
    std::array<AxisLimits, 3> l{};
    for (std::size_t i = 0; i < 3; ++i)
        l[i] = AxisLimits{params.joints[i].maxVelocity, params.joints[i].maxAcceleration,
                          params.joints[i].maxJerk};
    return l;
}

} // namespace sc::core
