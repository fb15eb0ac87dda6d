// The loop thread allocates nothing per cycle: a counting operator new in this binary counts the
// heap allocations made on the loop thread inside its cycles, while the loop runs at 500 Hz
// against links the test implements (RobotLink, WristLink) through every phase of a session:
// idle, enable, refused requests, a planned move, teleoperation with the clutch held and the wrist
// streamed, the remote (DDS) servo with the operator's grant, refused stream targets, a fault, an E-stop.
#include "test_input.h"
#include "sc/drivers/control_loop.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/pico_client.h"
#include "sc/drivers/pico_simulator.h"

#include <QTest>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <mutex>
#include <new>
#include <thread>

namespace {

thread_local std::uint64_t t_allocations = 0;

std::uint64_t threadAllocations()
{
    return t_allocations;
}

} // namespace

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
void *operator new(std::size_t n, const std::nothrow_t &) noexcept
{
    ++t_allocations;
    return std::malloc(n ? n : 1);
}
void operator delete(void *p) noexcept { std::free(p); }
void operator delete[](void *p) noexcept { std::free(p); }
void operator delete(void *p, std::size_t) noexcept { std::free(p); }
void operator delete[](void *p, std::size_t) noexcept { std::free(p); }

using namespace sc;
using namespace std::chrono_literals;

namespace {

/// A PLC as the ICD describes it, reduced to what the loop needs, behind RobotLink.
class TestRobot final : public drivers::RobotLink {
public:
    drivers::LinkResult configure() override { return drivers::LinkResult::accepted(); }
    drivers::LinkResult activate() override { return drivers::LinkResult::accepted(); }
    void deactivate() override {}
    drivers::LinkLifecycle lifecycle() const override { return drivers::LinkLifecycle::Active; }

    core::RobotLinkStatus status(std::chrono::steady_clock::time_point) const override
    {
        std::lock_guard lock(m_mutex);
        core::RobotLinkStatus s = m_status;
        if (m_busyCycles > 0) {
            s.busy = true;
            --m_busyCycles;
            if (m_busyCycles == 0) {
                m_status.actual = m_status.setpoint = m_moveTarget;
                m_status.inPosition = true;
            }
        }
        return s;
    }
    drivers::LinkResult execute(const core::RobotOp &op) override
    {
        std::lock_guard lock(m_mutex);
        switch (op.kind) {
        case core::RobotOpKind::Enable: m_status.enabled = true; break;
        case core::RobotOpKind::Disable: m_status.enabled = m_status.streaming = false; break;
        case core::RobotOpKind::Home: m_status.homed = true; m_busyCycles = 0; break;
        case core::RobotOpKind::StartStreaming: m_status.streaming = true; break;
        case core::RobotOpKind::StopStreaming: m_status.streaming = false; break;
        case core::RobotOpKind::SetEstop: m_status.estop = op.level; if (op.level) m_status.enabled = m_status.streaming = false; break;
        case core::RobotOpKind::SetStop: break;
        case core::RobotOpKind::Reset: m_status.fault = false; m_status.faultCode = 0; break;
        case core::RobotOpKind::Move:
            m_moveTarget = op.move.target;
            m_busyCycles = 20;
            m_status.inPosition = false;
            break;
        case core::RobotOpKind::StreamTarget:
            if (m_refuseTargets)
                return drivers::LinkResult::refused("target refused by the test");
            m_status.actual = m_status.setpoint = op.target;
            ++m_targets;
            break;
        }
        return drivers::LinkResult::accepted(++m_seq);
    }
    bool nextOutcome(core::CommandOutcome &) override { return false; }
    drivers::LinkDetail detail() const override { return {}; }

    void setLinkUp(const Eigen::Vector3d &q)
    {
        std::lock_guard lock(m_mutex);
        m_status.link = core::LinkState::Up;
        m_status.valid = true;
        m_status.homed = true; // homed before (the PLC keeps its homing while powered)
        m_status.actual = m_status.setpoint = q;
    }
    void setRefuseTargets(bool on)
    {
        std::lock_guard lock(m_mutex);
        m_refuseTargets = on;
    }
    std::uint64_t targets() const
    {
        std::lock_guard lock(m_mutex);
        return m_targets;
    }

private:
    mutable std::mutex m_mutex;
    mutable core::RobotLinkStatus m_status;
    mutable int m_busyCycles = 0;
    Eigen::Vector3d m_moveTarget = Eigen::Vector3d::Zero();
    bool m_refuseTargets = false;
    std::uint64_t m_targets = 0;
    std::uint32_t m_seq = 0;
};

class TestWrist final : public drivers::WristLink {
public:
    drivers::LinkResult configure() override { return drivers::LinkResult::accepted(); }
    drivers::LinkResult activate() override { return drivers::LinkResult::accepted(); }
    void deactivate() override {}
    drivers::LinkLifecycle lifecycle() const override { return drivers::LinkLifecycle::Active; }
    core::WristLinkStatus status(std::chrono::steady_clock::time_point) const override
    {
        core::WristLinkStatus s;
        s.link = core::LinkState::Up;
        s.hasTelemetry = true;
        s.enabled = s.homed = true;
        return s;
    }
    drivers::LinkResult execute(const core::WristOp &op) override
    {
        if (op.kind == core::WristOpKind::Set)
            m_sets.fetch_add(1);
        return drivers::LinkResult::accepted(1);
    }
    bool nextOutcome(core::CommandOutcome &) override { return false; }
    drivers::LinkDetail detail() const override { return {}; }
    std::uint64_t sets() const { return m_sets.load(); }

private:
    std::atomic<std::uint64_t> m_sets{0};
};

} // namespace

class TestLoopAllocations : public QObject {
    Q_OBJECT

    /// Cycles and loop-thread allocations over \a duration of the current phase.
    struct Phase {
        std::uint64_t cycles = 0, allocations = 0;
    };
    Phase measure(drivers::ControlLoop &loop, std::chrono::milliseconds duration)
    {
        const drivers::LoopStats a = loop.stats();
        QTest::qWait(static_cast<int>(duration.count()));
        const drivers::LoopStats b = loop.stats();
        return {b.cycles - a.cycles, b.allocations - a.allocations};
    }

private slots:
    void noAllocationPerCycle()
    {
        drivers::ControlLoop::setAllocationCounter(&threadAllocations);
        drivers::Config config = drivers::ConfigStore::defaults();
        config.teleop.loopHz = 500;
        config.robot.activeTool = core::ToolKind::Instrument; // the wrist is streamed too
        config.dds.acceptCommands = true;                      // the remote servo phase (docs/dds.md)
        TestRobot robot;
        TestWrist wrist;
        testing::TestInput input;
        input.setHeld(true); // held on purpose, like the keyboard jog
        drivers::EventLog log;
        drivers::ControlLoop loop(config, &robot, &wrist, &log);
        loop.setInput(&input);
        const core::Kinematics kin(config.robot);
        robot.setLinkUp(kin.inverse(config.validation.from, core::LimitSet::Soft).q);
        loop.start();
        using S = core::SystemState;
        auto state = [&] { return loop.latest().state; };
        QTRY_COMPARE(state(), S::Connected);

        struct Row {
            const char *phase;
            Phase p;
        };
        std::vector<Row> rows;
        rows.push_back({"idle (Connected)", measure(loop, 400ms)});

        loop.request(core::Request::Enable, QStringLiteral("test"));
        QTRY_COMPARE(state(), S::Ready);
        // Requests every 20 ms: each one decided, logged as an event, refused (already Ready).
        {
            const drivers::LoopStats a = loop.stats();
            for (int i = 0; i < 20; ++i) {
                loop.request(core::Request::Enable, QStringLiteral("test"));
                QTest::qWait(20);
            }
            const drivers::LoopStats b = loop.stats();
            rows.push_back({"Ready, a refused request every 20 ms", {b.cycles - a.cycles, b.allocations - a.allocations}});
        }

        drivers::MoveRequest move;
        move.target = kin.inverse(config.validation.to, core::LimitSet::Soft).q;
        const std::uint32_t moveId = loop.requestMove(move);
        QVERIFY(moveId);
        QTRY_COMPARE(loop.latest().lastMoveWireRequestId, moveId); // accepted and sent as a MOVE
        QTRY_COMPARE(state(), S::Ready);

        loop.request(core::Request::EngageTeleop, QStringLiteral("test"));
        QTRY_COMPARE(state(), S::Teleoperation);
        input.set({0.0, 0.5, 0.2, 0.3, 0.0, 0.0}, 1u << config.input.clutchButton);
        const std::uint64_t targetsBefore = robot.targets();
        const std::uint64_t setsBefore = wrist.sets();
        rows.push_back({"teleoperation, clutch held, deflected", measure(loop, 1000ms)});
        QVERIFY2(robot.targets() - targetsBefore > 300, "the loop did not stream");
        QVERIFY2(wrist.sets() - setsBefore > 20, "the loop did not send wrist targets");

        // Remote servo (the DDS bridge's path): the grant, a joint target every 5 ms from another
        // thread through the sequence lock, streamed by the cycle's remote step.
        input.set({}, 0);
        QVERIFY(loop.setRemoteGrant(true, QStringLiteral("test")));
        {
            const Eigen::Vector3d q0 = loop.latest().targetQ;
            std::atomic<bool> feeding{true};
            std::thread feeder([&] {
                for (int i = 0; feeding.load(); ++i) {
                    loop.setRemoteTarget(q0 + Eigen::Vector3d(0.02 * std::sin(i * 0.01), 0.0, 0.002 * std::sin(i * 0.02)));
                    std::this_thread::sleep_for(5ms);
                }
            });
            const std::uint64_t before = robot.targets();
            rows.push_back({"remote servo granted, target every 5 ms", measure(loop, 600ms)});
            feeding = false;
            feeder.join();
            QVERIFY2(loop.latest().remoteDriving, "the remote target did not drive");
            QVERIFY2(robot.targets() - before > 200, "the loop did not stream the remote target");
        }
        QVERIFY(loop.setRemoteGrant(false, QStringLiteral("test")));
        QTRY_COMPARE(state(), S::Ready); // remote teleoperation ends with the grant
        loop.request(core::Request::EngageTeleop, QStringLiteral("test"));
        QTRY_COMPARE(state(), S::Teleoperation);

        robot.setRefuseTargets(true); // refused targets: outcomes, events, then a fault
        QTRY_COMPARE(state(), S::Fault);
        rows.push_back({"Fault", measure(loop, 400ms)});
        loop.emergencyStop(QStringLiteral("test"));
        QTRY_COMPARE(state(), S::EStop);
        rows.push_back({"E-stop", measure(loop, 400ms)});
        loop.stop();
        drivers::ControlLoop::setAllocationCounter(nullptr);

        for (const Row &r : rows) {
            qInfo("%-40s %6llu cycles, %llu allocations on the loop thread", r.phase,
                  static_cast<unsigned long long>(r.p.cycles), static_cast<unsigned long long>(r.p.allocations));
            QVERIFY2(r.p.cycles > 100, r.phase);
            QCOMPARE(r.p.allocations, std::uint64_t{0});
        }
        expectTheCounterCounts();
    }

    void noAllocationPerCycleWithTheRealPicoClient()
    {
        // The instrument profile with the real PicoClient against pico-sim over TCP: its SETs
        // (≈ 50 Hz) go through the client's fixed command queue and its eventfd wake. Before,
        // each SET queued a QMetaObject::invokeMethod from the loop thread (2 allocations).
        drivers::ControlLoop::setAllocationCounter(&threadAllocations);
        drivers::Config config = drivers::ConfigStore::defaults();
        config.teleop.loopHz = 500;
        config.robot.activeTool = core::ToolKind::Instrument;
        drivers::PicoSimulator sim;
        QString error;
        QVERIFY2(sim.start(&error), qPrintable(error));
        drivers::PicoSettings ps = config.pico;
        ps.endpoint = {QStringLiteral("127.0.0.1"), sim.port()};
        ps.token = sim.options().token;
        config.pico = ps;
        drivers::PicoClient pico(ps);
        TestRobot robot;
        testing::TestInput input;
        input.setHeld(true);
        drivers::EventLog log;
        drivers::ControlLoop loop(config, &robot, &pico, &log);
        loop.setInput(&input);
        const core::Kinematics kin(config.robot);
        robot.setLinkUp(kin.inverse(config.validation.from, core::LimitSet::Soft).q);
        QVERIFY(pico.configure().ok);
        QVERIFY(pico.activate().ok);
        QTRY_VERIFY_WITH_TIMEOUT(pico.latest().authenticated, 5000);
        loop.start();
        using S = core::SystemState;
        auto state = [&] { return loop.latest().state; };
        QTRY_COMPARE_WITH_TIMEOUT(state(), S::Connected, 5000);

        struct Row {
            const char *phase;
            Phase p;
        };
        std::vector<Row> rows;
        rows.push_back({"instrument: idle (Connected)", measure(loop, 400ms)});
        loop.request(core::Request::Enable, QStringLiteral("test"));
        QTRY_COMPARE_WITH_TIMEOUT(state(), S::Enabled, 5000); // the wrist is not homed yet
        QVERIFY(loop.requestHome(0, QStringLiteral("test")));
        QTRY_COMPARE_WITH_TIMEOUT(state(), S::Ready, 10000);
        QVERIFY(pico.latest().flags.homed && pico.latest().flags.enabled);
        loop.request(core::Request::EngageTeleop, QStringLiteral("test"));
        QTRY_COMPARE_WITH_TIMEOUT(state(), S::Teleoperation, 5000);
        // Translation and the wrist's rotations, clutch held: arm targets and wrist SETs.
        input.set({0.0, 0.3, 0.1, 0.4, 0.3, 0.2}, 1u << config.input.clutchButton);
        const std::uint64_t sentBefore = pico.latest().stats.commandsOk;
        const std::uint64_t targetsBefore = robot.targets();
        rows.push_back({"instrument: teleoperation, wrist streamed", measure(loop, 1000ms)});
        QVERIFY2(robot.targets() - targetsBefore > 300, "the loop did not stream");
        const std::uint64_t answered = pico.latest().stats.commandsOk - sentBefore;
        QVERIFY2(answered > 40, qPrintable(QStringLiteral("only %1 commands answered in 1 s").arg(answered)));
        QVERIFY2(pico.latest().flags.moving || std::abs(pico.latest().position.roll) > 0.01, "the wrist did not move");
        input.set({}, 0);
        loop.emergencyStop(QStringLiteral("test"));
        QTRY_COMPARE(state(), S::EStop);
        rows.push_back({"instrument: E-stop", measure(loop, 400ms)});
        loop.stop();
        pico.deactivate();
        sim.stop();
        drivers::ControlLoop::setAllocationCounter(nullptr);
        for (const Row &r : rows) {
            qInfo("%-45s %6llu cycles, %llu allocations on the loop thread", r.phase,
                  static_cast<unsigned long long>(r.p.cycles), static_cast<unsigned long long>(r.p.allocations));
            QVERIFY2(r.p.cycles > 100, r.phase);
            QCOMPARE(r.p.allocations, std::uint64_t{0});
        }
        expectTheCounterCounts();
    }

private:
    void expectTheCounterCounts()
    {
        // The counter counts: the same hook sees an allocation made on this thread.
        const std::uint64_t before = threadAllocations();
        auto *p = new int(7);
        QCOMPARE(threadAllocations(), before + 1);
        delete p;
    }
};

QTEST_GUILESS_MAIN(TestLoopAllocations)
#include "tst_loop_allocations.moc"
