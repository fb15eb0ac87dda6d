// Suite "loop": the master loop on the simulated PLC — input sample → Modbus write received by
// the PLC, loop period and jitter, E-stop request → ESTOP received by the PLC, allocations per
// cycle; at 500 and 1000 Hz, quiet and under the camera load (1080p30 captured, recorded and
// drawn in the same process). Each figure: median and worst of SURGEON_BENCH_REPS (5)
// repetitions.
#include "bench.h"

#include "sc/core/stats.h"
#include "sc/drivers/control_loop.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/pico_client.h"
#include "sc/drivers/pico_simulator.h"
#include "sc/drivers/plc_client.h"
#include "sc/drivers/plc_icd.h"
#include "sc/drivers/plc_simulator.h"
#include "sc/drivers/camera_source.h"
#include "sc/drivers/realtime.h"
#include "sc/drivers/recorder.h"

#include <QImage>
#include <QPainter>
#include <QTemporaryDir>

#include <opencv2/core.hpp>

#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <cstdlib>
#include <memory>
#include <new>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace {
thread_local std::uint64_t t_allocations = 0;
std::uint64_t threadAllocations() { return t_allocations; }
} // namespace

// Counts heap allocations per thread (the loop reads its own count around each cycle).
void *operator new(std::size_t n)
{
    ++t_allocations;
    if (void *p = std::malloc(n ? n : 1))
        return p;
    throw std::bad_alloc();
}
void *operator new[](std::size_t n)
{
    ++t_allocations;
    if (void *p = std::malloc(n ? n : 1))
        return p;
    throw std::bad_alloc();
}
void operator delete(void *p) noexcept { std::free(p); }
void operator delete[](void *p) noexcept { std::free(p); }
void operator delete(void *p, std::size_t) noexcept { std::free(p); }
void operator delete[](void *p, std::size_t) noexcept { std::free(p); }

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

double us(Clock::duration d)
{
    return std::chrono::duration<double, std::micro>(d).count();
}

/// The operating room's load in the same process: the synthetic 1080p30 camera captured,
/// recorded (MJPG into MKV) and drawn for display at 30 Hz, as the console does.
class CameraLoad {
public:
    bool start()
    {
        sc::drivers::CameraSettings cs;
        cs.source = QStringLiteral("synthetic");
        cs.width = 1920;
        cs.height = 1080;
        m_source = std::make_unique<sc::drivers::CameraSource>(cs);
        if (!m_source->start())
            return false;
        sc::drivers::RecordingSettings rs = sc::drivers::ConfigStore::defaults().recording;
        rs.directory = m_dir.path();
        m_recorder = std::make_unique<sc::drivers::Recorder>(rs);
        m_recorder->attach(m_source.get());
        if (!m_recorder->start(m_dir.path()))
            return false;
        m_running = true;
        m_display = std::thread([this] {
            QImage target(1280, 720, QImage::Format_RGB32);
            while (m_running) {
                if (const auto frame = m_source->latestFrame()) {
                    const cv::Mat &m = frame->display.empty() ? frame->image : frame->display;
                    const QImage image(m.data, m.cols, m.rows, int(m.step),
                                       frame->display.empty() ? QImage::Format_BGR888 : QImage::Format_RGB32);
                    QPainter p(&target);
                    p.setRenderHint(QPainter::SmoothPixmapTransform);
                    p.drawImage(target.rect(), image);
                    ++m_drawn;
                }
                std::this_thread::sleep_for(33ms);
            }
        });
        return true;
    }
    void stop()
    {
        m_running = false;
        if (m_display.joinable())
            m_display.join();
        if (m_recorder)
            m_recorder->stop();
        if (m_source)
            m_source->stop();
    }
    ~CameraLoad() { stop(); }
    double fps() const { return m_source ? m_source->stats().measuredFps : 0.0; }
    std::uint64_t drawn() const { return m_drawn.load(); }

private:
    QTemporaryDir m_dir;
    std::unique_ptr<sc::drivers::CameraSource> m_source;
    std::unique_ptr<sc::drivers::Recorder> m_recorder;
    std::thread m_display;
    std::atomic<bool> m_running{false};
    std::atomic<std::uint64_t> m_drawn{0};
};

struct Figures {
    double inputP50 = 0, inputP99 = 0, periodP99 = 0, jitterP99 = 0, estopP50 = 0, estopP99 = 0, allocPerCycle = 0;
    bool realtime = false;
};

/// One repetition at \a hz: homed and at A, teleoperation engaged, then 200 input steps, the
/// loop's own period figures, 20 E-stops. Latencies end where the simulated PLC receives the
/// write (its own timestamp), so the bench's polling does not enter the figure. \a instrument:
/// the instrument profile with the real PicoClient against pico-sim over TCP, the input steps
/// turning the wrist too (a SET per STAT period).
bool measure(int hz, bool instrument, Figures &f)
{
    using S = sc::core::SystemState;
    sc::drivers::Config config = sc::drivers::ConfigStore::defaults();
    config.plc.cycleHz = std::min(hz, 1000);
    config.teleop.loopHz = hz;
    sc::drivers::PlcSimulator sim;
    if (!sim.start()) {
        std::fprintf(stderr, "loop: simulator did not start\n");
        return false;
    }
    config.plc.endpoint = {QStringLiteral("127.0.0.1"), sim.port()};
    sc::drivers::PicoSimulator picoSim;
    if (instrument) {
        config.robot.activeTool = sc::core::ToolKind::Instrument;
        if (!picoSim.start()) {
            std::fprintf(stderr, "loop: Pico simulator did not start\n");
            return false;
        }
        config.pico.endpoint = {QStringLiteral("127.0.0.1"), picoSim.port()};
        config.pico.token = picoSim.options().token;
    }
    sc::drivers::PlcClient plc(config.plc, config.robot);
    if (!plc.configure().ok || !plc.activate().ok) {
        std::fprintf(stderr, "loop: PLC link did not start\n");
        return false;
    }
    sc::drivers::PicoClient pico(config.pico);
    if (instrument && (!pico.configure().ok || !pico.activate().ok)) {
        std::fprintf(stderr, "loop: Pico link did not start\n");
        return false;
    }
    sc::drivers::EventLog log;
    BenchInput input;
    input.set({}, 0, Clock::now());
    sc::drivers::ControlLoop loop(config, &plc, instrument ? &pico : nullptr, &log);
    loop.setInput(&input);
    loop.start();
    auto state = [&] { return loop.latest().state; };
    if (!waitUntil([&] { return state() == S::Connected; }, 10s)) {
        std::fprintf(stderr, "loop: PLC link did not come up\n");
        return false;
    }
    loop.request(sc::core::Request::Enable);
    waitUntil([&] { return state() == S::Enabled || state() == S::Ready; }, 5s);
    loop.request(sc::core::Request::Home);
    waitUntil([&] { return state() == S::Homing; }, 3s);
    waitUntil([&] { return state() == S::Ready; }, 60s);
    sc::drivers::MoveRequest a;
    a.target = loop.kinematics().inverse(config.validation.from).q;
    const std::uint32_t id = loop.requestMove(a);
    waitUntil([&] { return loop.latest().lastMoveWireRequestId == id && state() == S::Ready; }, 60s);
    loop.request(sc::core::Request::EngageTeleop);
    if (!waitUntil([&] { return state() == S::Teleoperation; }, 5s)) {
        std::fprintf(stderr, "loop: teleoperation did not engage (%s)\n", sc::core::describe(state()));
        return false;
    }
    // This thread stands for the 3D mouse's reader (SpaceMouseInput runs it SCHED_FIFO 38), for
    // this measurement only: threads it creates later would inherit the policy.
    (void)sc::drivers::makeThreadRealtime(sc::drivers::kInputPriority);
    struct Normal {
        ~Normal()
        {
            sched_param p{};
            pthread_setschedparam(pthread_self(), SCHED_OTHER, &p);
        }
    } normalAfterwards;
    input.set({}, 1, Clock::now()); // clutch held, at rest
    // Full speed (50 mm/s): a target crosses the 1 µm/µrad wire resolution within 20 µs of
    // loop time; at low speed the first visible change waits for enough integrated motion.
    loop.setMotionScale(1.0);
    std::this_thread::sleep_for(300ms);

    const sc::drivers::LoopStats before = loop.stats();
    std::vector<double> latency;
    for (int i = 0; i < 200; ++i) {
        const double dir = (i % 2) ? 1.0 : -1.0;
        const auto t0 = Clock::now();
        input.set({0, dir, 0, instrument ? 0.5 * dir : 0.0, 0, 0}, 1, t0);
        while (sim.targetsChangedAt() < t0 && Clock::now() - t0 < 200ms)
            std::this_thread::sleep_for(200us);
        latency.push_back(us(sim.targetsChangedAt() - t0));
        input.set({}, 1, Clock::now());
        std::this_thread::sleep_for(std::chrono::milliseconds(15 + (i % 7)));
    }
    std::this_thread::sleep_for(1200ms);
    const sc::drivers::LoopStats after = loop.stats();
    f.inputP50 = sc::core::percentile(latency, 0.5);
    f.inputP99 = sc::core::percentile(latency, 0.99);
    f.periodP99 = after.periodP99Us;
    f.jitterP99 = after.jitterP99Us;
    f.realtime = after.realtime;
    f.allocPerCycle = after.cycles > before.cycles
        ? double(after.allocations - before.allocations) / double(after.cycles - before.cycles) : -1.0;

    std::vector<double> estop;
    for (int i = 0; i < 20; ++i) {
        const auto t0 = Clock::now();
        loop.emergencyStop(QStringLiteral("bench"));
        while (sim.commandBitSetAt(6) < t0 && Clock::now() - t0 < 500ms)
            std::this_thread::sleep_for(200us);
        estop.push_back(us(sim.commandBitSetAt(6) - t0));
        waitUntil([&] { return state() == S::EStop; }, 2s);
        std::this_thread::sleep_for(30ms);
        loop.request(sc::core::Request::ResetEStop);
        waitUntil([&] { return state() == S::Connected; }, 3s);
    }
    f.estopP50 = sc::core::percentile(estop, 0.5);
    f.estopP99 = sc::core::percentile(estop, 0.99);
    loop.stop();
    plc.deactivate();
    sim.stop();
    if (instrument) {
        pico.deactivate();
        picoSim.stop();
    }
    return true;
}

double median(std::vector<double> v)
{
    return sc::core::percentile(std::move(v), 0.5);
}

double worst(const std::vector<double> &v)
{
    return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
}

void benchLoop(sc::bench::Reporter &r)
{
    sc::drivers::ControlLoop::setAllocationCounter(&threadAllocations);
    const int reps = qEnvironmentVariableIsSet("SURGEON_BENCH_REPS") ? std::max(1, qEnvironmentVariableIntValue("SURGEON_BENCH_REPS")) : 5;
    for (const bool camera : {false, true}) {
        CameraLoad load;
        if (camera && !load.start()) {
            std::fprintf(stderr, "loop: the camera load did not start\n");
            return;
        }
        for (const auto &[hz, instrument] : {std::pair{500, false}, std::pair{1000, false}, std::pair{500, true}, std::pair{1000, true}}) {
            std::vector<double> in50, in99, per99, jit99, es50, es99, alloc;
            bool realtime = true;
            for (int i = 0; i < reps; ++i) {
                Figures f;
                if (!measure(hz, instrument, f))
                    return;
                in50.push_back(f.inputP50);
                in99.push_back(f.inputP99);
                per99.push_back(f.periodP99);
                jit99.push_back(f.jitterP99);
                es50.push_back(f.estopP50);
                es99.push_back(f.estopP99);
                alloc.push_back(f.allocPerCycle);
                realtime = realtime && f.realtime;
            }
            const std::string sfx = "_" + std::to_string(hz) + "hz" + (camera ? "_camera" : "_quiet") + (instrument ? "_instrument" : "");
            auto both = [&](const std::string &name, const std::vector<double> &v) {
                r.figure(name + sfx + "_median", median(v), "us");
                r.figure(name + sfx + "_worst", worst(v), "us");
            };
            both("input_to_wire_p50_us", in50);
            both("input_to_wire_p99_us", in99);
            both("period_p99_us", per99);
            both("period_minus_nominal_p99_us", jit99);
            both("estop_to_wire_p50_us", es50);
            both("estop_to_wire_p99_us", es99);
            r.figure("loop_allocations_per_cycle" + sfx, worst(alloc), "allocations");
            r.figure("sched_fifo" + sfx, realtime ? 1.0 : 0.0, "bool");
        }
        if (camera) {
            r.figure("camera_load_fps", load.fps(), "fps");
            r.figure("camera_load_frames_drawn", double(load.drawn()), "frames");
        }
    }
    sc::drivers::ControlLoop::setAllocationCounter(nullptr);
}

} // namespace

SC_BENCH_SUITE("loop", benchLoop);
