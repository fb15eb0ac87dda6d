// Suite "core": cost of the kinematic model and of the motion-law planner, per call.
// Each figure is the best (least disturbed) of 41 short timed repetitions over fixed-seed inputs: on a
// shared, loaded machine preemption only ever adds time, so the minimum estimates the cost.
#include "bench.h"

#include "sc/core/kinematics.h"
#include "sc/core/motion_law.h"

#include <algorithm>
#include <chrono>
#include <random>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

/// Best over repetitions of the time per call [ns] of fn(i) for i in 0..calls-1.
template <typename Fn> double bestNsPerCall(int calls, Fn &&fn)
{
    std::vector<double> runs;
    for (int rep = 0; rep < 41; ++rep) {
        const auto t0 = Clock::now();
        for (int i = 0; i < calls; ++i)
            fn(i);
        runs.push_back(std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / calls);
    }
    return *std::min_element(runs.begin(), runs.end());
}

void benchCore(sc::bench::Reporter &r)
{
    using namespace sc::core;
    const RobotParams params = referenceRobotParams();
    const Kinematics k(params);
    std::mt19937_64 rng(1);
    auto uni = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };

    constexpr int kInputs = 1024; // fits in L1/L2: measures the maths, not the memory
    std::vector<Eigen::Vector3d> qs(kInputs), tips(kInputs), vels(kInputs);
    for (int i = 0; i < kInputs; ++i) {
        qs[i] = Eigen::Vector3d(uni(-3.1, 3.1), uni(0.01, 0.47), uni(0.0, 0.3));
        tips[i] = k.forward(qs[i]).tip;
        vels[i] = Eigen::Vector3d(uni(-0.05, 0.05), uni(-0.05, 0.05), uni(-0.05, 0.05));
    }
    constexpr int kCalls = 20000;
    r.figure("igm_ns", bestNsPerCall(kCalls, [&](int i) {
        sc::bench::doNotOptimize(k.inverse(tips[static_cast<std::size_t>(i % kInputs)]));
    }), "ns");
    r.figure("fgm_ns", bestNsPerCall(kCalls, [&](int i) {
        sc::bench::doNotOptimize(k.forward(qs[static_cast<std::size_t>(i % kInputs)]));
    }), "ns");
    r.figure("jacobian_ns", bestNsPerCall(kCalls, [&](int i) {
        sc::bench::doNotOptimize(k.jacobian(qs[static_cast<std::size_t>(i % kInputs)]));
    }), "ns");
    r.figure("joint_velocity_ns", bestNsPerCall(kCalls, [&](int i) {
        const auto n = static_cast<std::size_t>(i % kInputs);
        sc::bench::doNotOptimize(k.jointVelocity(qs[n], vels[n]));
    }), "ns");

    // Three-axis synchronised MOVEs between random joint vectors, reference limits.
    std::array<AxisLimits, 3> limits{};
    for (std::size_t i = 0; i < 3; ++i)
        limits[i] = {params.joints[i].maxVelocity, params.joints[i].maxAcceleration, params.joints[i].maxJerk};
    std::vector<std::array<double, 3>> from(kInputs), to(kInputs);
    for (int i = 0; i < kInputs; ++i) {
        const auto n = static_cast<std::size_t>(i);
        from[n] = {qs[n].x(), qs[n].y(), qs[n].z()};
        const auto &q = qs[static_cast<std::size_t>((i + 1) % kInputs)];
        to[n] = {q.x(), q.y(), q.z()};
    }
    constexpr int kPlans = 2000;
    for (ProfileKind kind : {ProfileKind::Trapezoidal, ProfileKind::SCurve}) {
        const double ns = bestNsPerCall(kPlans, [&](int i) {
            const auto n = static_cast<std::size_t>(i % kInputs);
            MultiAxisMove m;
            sc::bench::doNotOptimize(MultiAxisMove::plan(from[n], to[n], limits, 7, kind, true, m));
            sc::bench::doNotOptimize(m.duration);
        });
        r.figure(kind == ProfileKind::Trapezoidal ? "sync_plan_trapezoidal_us" : "sync_plan_scurve_us", ns / 1000.0, "us");
    }
    MultiAxisMove move;
    MultiAxisMove::plan(from[0], to[0], limits, 7, ProfileKind::SCurve, true, move);
    r.figure("profile_sample_ns", bestNsPerCall(kCalls, [&](int i) {
        sc::bench::doNotOptimize(move.sample(move.duration * (i % 1000) / 1000.0));
    }), "ns");
    r.figure("stream_step_ns", bestNsPerCall(kCalls, [&](int i) {
        const StreamState s{0.01 * (i % 100), 0.0, 0.0};
        sc::bench::doNotOptimize(streamStep(s, 0.5, limits[1], 0.001));
    }), "ns");
}

} // namespace

SC_BENCH_SUITE("core", benchCore);
