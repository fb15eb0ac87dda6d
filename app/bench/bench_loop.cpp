// Suite "loop": the master loop on the simulated PLC — input sample → Modbus write on the wire,
// loop period and jitter at 100 and 500 Hz, E-stop request → ESTOP in the PLC's registers.
#include "bench.h"

#include "sc/core/stats.h"
#include "sc/drivers/control_loop.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/plc_client.h"
#include "sc/drivers/plc_icd.h"
#include "sc/drivers/plc_simulator.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

class BenchInput final : public sc::drivers::InputSource {
public:
    void set(const std::array<double, 6> &axes, std::uint32_t buttons, Clock::time_point t)
    {
        sc::drivers::InputSample s;
        {
            std::lock_guard lock(m_mutex);
            m_s.axes = axes;
            m_s.buttons = buttons;
            m_s.time = t;
            ++m_s.sequence;
            s = m_s;
        }
        emit sampleReceived(s); // as a real 3D mouse does for every event
    }
    sc::drivers::InputSample latest() const override
    {
        std::lock_guard lock(m_mutex);
        return m_s;
    }
    QString name() const override { return QStringLiteral("bench input"); }
    sc::drivers::InputLinkState state() const override { return sc::drivers::InputLinkState::Connected; }

private:
    mutable std::mutex m_mutex;
    sc::drivers::InputSample m_s;
};

bool waitUntil(const std::function<bool()> &pred, std::chrono::milliseconds timeout)
{
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
        if (pred())
            return true;
        std::this_thread::sleep_for(2ms);
    }
    return pred();
}

std::array<std::int32_t, 3> targets(const sc::drivers::PlcSimulator &sim)
{
    const auto h = sim.holdingRegisters();
    return {sc::drivers::icd::getI32(&h[10]), sc::drivers::icd::getI32(&h[12]), sc::drivers::icd::getI32(&h[14])};
}

void benchLoop(sc::bench::Reporter &r)
{
    using S = sc::core::SystemState;
    sc::drivers::Config config = sc::drivers::ConfigStore::defaults();
    config.plc.cycleHz = 500;
    sc::drivers::PlcSimulator sim;
    if (!sim.start()) {
        std::fprintf(stderr, "loop: simulator did not start\n");
        return;
    }
    config.plc.endpoint = {QStringLiteral("127.0.0.1"), sim.port()};
    sc::drivers::PlcClient plc(config.plc, config.robot);
    if (const sc::drivers::PlcError e = plc.start(); !e.ok()) {
        std::fprintf(stderr, "loop: PLC link did not start: %s\n", qPrintable(e.describe()));
        return;
    }
    sc::drivers::EventLog log;
    BenchInput input;
    input.set({}, 0, Clock::now());
    bool homed = false;

    for (int hz : {100, 500}) {
        config.teleop.loopHz = hz;
        sc::drivers::ControlLoop loop(config, &plc, nullptr, &log);
        loop.setInput(&input);
        loop.start();
        auto state = [&] { return loop.latest().state; };
        if (!waitUntil([&] { return state() == S::Connected; }, 10s)) {
            std::fprintf(stderr, "loop: PLC link did not come up\n");
            return;
        }
        loop.request(sc::core::Request::Enable);
        waitUntil([&] { return state() == S::Enabled || state() == S::Ready; }, 5s);
        if (!homed) {
            loop.request(sc::core::Request::Home);
            waitUntil([&] { return state() == S::Ready; }, 30s);
            sc::drivers::MoveRequest a;
            a.target = loop.kinematics().inverse(config.validation.from).q;
            loop.requestMove(a);
            waitUntil([&] { return state() == S::Moving; }, 5s);
            waitUntil([&] { return state() == S::Ready; }, 60s);
            homed = true;
        }
        loop.request(sc::core::Request::EngageTeleop);
        if (!waitUntil([&] { return state() == S::Teleoperation; }, 5s)) {
            std::fprintf(stderr, "loop: teleoperation did not engage (%s)\n", sc::core::describe(state()));
            return;
        }
        input.set({}, 1, Clock::now()); // clutch held, at rest
        // Full speed (50 mm/s): a target crosses the 1 µm/µrad wire resolution within 20 µs of
        // loop time; at low speed the first visible change waits for enough integrated motion.
        loop.setMotionScale(1.0);
        std::this_thread::sleep_for(300ms);

        // Input sample → new TARGET in the PLC's holding registers.
        std::vector<double> latency;
        for (int i = 0; i < 200; ++i) {
            const auto before = targets(sim);
            const double dir = (i % 2) ? 1.0 : -1.0;
            const auto t0 = Clock::now();
            input.set({0, dir, 0, 0, 0, 0}, 1, t0);
            while (targets(sim) == before && Clock::now() - t0 < 200ms)
                std::this_thread::sleep_for(10us);
            latency.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
            input.set({}, 1, Clock::now());
            std::this_thread::sleep_for(std::chrono::milliseconds(15 + (i % 7)));
        }
        const std::string suffix = "_" + std::to_string(hz) + "hz";
        r.figure("input_to_wire_p50_us" + suffix, sc::core::percentile(latency, 0.5), "us");
        r.figure("input_to_wire_p99_us" + suffix, sc::core::percentile(latency, 0.99), "us");
        std::this_thread::sleep_for(1500ms);
        const sc::drivers::ControlSnapshot s = loop.latest();
        r.figure("period_p50_us" + suffix, s.periodP50Us, "us");
        r.figure("period_p99_us" + suffix, s.periodP99Us, "us");
        r.figure("jitter_p99_us" + suffix, s.jitterP99Us, "us");

        // E-stop request → ESTOP bit in the PLC's registers (then reset and enable again).
        if (hz == 500) {
            std::vector<double> estop;
            for (int i = 0; i < 30; ++i) {
                const auto t0 = Clock::now();
                loop.emergencyStop(QStringLiteral("bench"));
                while (!(sim.holdingRegisters()[0] & (1u << 6)) && Clock::now() - t0 < 500ms)
                    std::this_thread::sleep_for(10us);
                estop.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
                waitUntil([&] { return state() == S::EStop; }, 2s);
                std::this_thread::sleep_for(50ms);
                loop.request(sc::core::Request::ResetEStop);
                waitUntil([&] { return state() == S::Connected; }, 3s);
            }
            r.figure("estop_to_wire_p50_us", sc::core::percentile(estop, 0.5), "us");
            r.figure("estop_to_wire_p99_us", sc::core::percentile(estop, 0.99), "us");
        } else {
            loop.request(sc::core::Request::DisengageTeleop);
            waitUntil([&] { return state() == S::Ready; }, 2s);
        }
        loop.stop();
    }
    plc.stop();
    sim.stop();
}

} // namespace

SC_BENCH_SUITE("loop", benchLoop);
