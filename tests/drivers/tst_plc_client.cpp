// PlcClient against the simulated PLC on loopback: commands, homing, moves, refusals, streaming,
// watchdog, link-loss detection and reconnection, the stale-image rule, range checks, E-stop,
// single master, faults, a soak under CPU load.
#include "sc/core/motion_law.h"
#include "sc/drivers/config.h"
#include "sc/drivers/plc_client.h"
#include "sc/drivers/plc_simulator.h"

#include <modbus/modbus.h>

#include <QRegularExpression>
#include <QScopeGuard>
#include <QSignalSpy>
#include <QTest>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <pthread.h>
#include <sched.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

using namespace sc::drivers;
namespace core = sc::core;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

namespace {

constexpr auto kWait = 5000ms;

core::RobotParams robot() { return ConfigStore::defaults().robot; }

/// Physical start positions a little above the home sensors (fast homing).
std::array<std::int32_t, 3> nearHome()
{
    const auto L = PlcSimOptions::defaultLayout();
    return {L[0].homeSensorEdge + 8000, L[1].homeSensorEdge + 2000, L[2].homeSensorEdge + 2000};
}

struct Rig {
    std::unique_ptr<PlcSimulator> sim;
    std::unique_ptr<PlcClient> client;

    explicit Rig(PlcSimOptions opt = {}, int cycleHz = 200, int watchdogMs = 200)
    {
        if (!opt.startPosition)
            opt.startPosition = nearHome();
        sim = std::make_unique<PlcSimulator>(opt);
        QString error;
        if (!sim->start(&error))
            qFatal("simulator: %s", qPrintable(error));
        PlcSettings s;
        s.endpoint = {QStringLiteral("127.0.0.1"), sim->port()};
        s.cycleHz = cycleHz;
        s.responseTimeoutMs = 100;
        s.watchdogMs = watchdogMs;
        client = std::make_unique<PlcClient>(s, robot());
    }
    ~Rig()
    {
        client.reset();
        sim.reset();
    }
    bool connect()
    {
        if (!client->start().ok())
            return false;
        return client->waitForSnapshot([](const PlcSnapshot &s) { return s.link == PlcLinkState::Connected && s.valid; }, kWait);
    }
    bool waitFor(const std::function<bool(const PlcSnapshot &)> &p, std::chrono::milliseconds t = kWait)
    {
        return client->waitForSnapshot(p, t);
    }
    PlcError run(const PlcTicket &t) { return client->waitFor(t, kWait); }
    bool enableAndHome()
    {
        if (!run(client->enable()).ok())
            return false;
        if (!run(client->home(7)).ok())
            return false;
        return waitFor([](const PlcSnapshot &s) { return s.homed && !s.busy && !s.homing; }, 15000ms);
    }
};

std::int32_t u(double si) { return static_cast<std::int32_t>(std::llround(si * 1e6)); }

double msBetween(Clock::time_point a, Clock::time_point b)
{
    return std::chrono::duration<double, std::milli>(b - a).count();
}

/// Watches every image a client receives (on its worker thread) and every link change. It
/// measures how long PLC_TIME_MS stood still in two ways: as the client's rule bounds it (the send
/// time of the latest read that repeated the value minus the answer time of the read that brought
/// it) and answer to answer (what the rule used to measure, which counts a slow read against the
/// PLC). The slots share their state, so they stay valid if the watch goes first.
class LinkWatch {
public:
    struct Figures {
        std::uint64_t reads = 0;
        int losses = 0;
        QStringList lossReasons;
        std::vector<Clock::time_point> lossTimes;
        int worstRepeats = 0;           ///< consecutive reads that repeated PLC_TIME_MS
        double worstBoundMs = 0.0;      ///< longest proven stand-still (the client's rule)
        double worstAnswerSpanMs = 0.0; ///< longest answer-to-answer span (the former rule)
        double worstRttMs = 0.0;
        int standStillsOver50Ms = 0;    ///< proven stand-stills longer than 50 ms
        int formerRuleOnly = 0;         ///< stand-stills the former rule took for a lost link
    };

    explicit LinkWatch(PlcClient *client)
    {
        auto state = m_state;
        m_image = QObject::connect(client, &PlcClient::snapshotUpdated, client,
                                   [state](const PlcSnapshot &s) { state->onImage(s); }, Qt::DirectConnection);
        m_link = QObject::connect(client, &PlcClient::linkStateChanged, client,
                                  [state](PlcLinkState link, const QString &reason) { state->onLink(link, reason); },
                                  Qt::DirectConnection);
    }
    ~LinkWatch()
    {
        QObject::disconnect(m_image);
        QObject::disconnect(m_link);
    }
    Figures figures() const
    {
        std::lock_guard lock(m_state->mutex);
        return m_state->f;
    }

private:
    struct State {
        std::mutex mutex;
        Figures f;
        bool havePlcTime = false;
        std::uint32_t plcTime = 0;
        Clock::time_point broughtAt{};
        int repeats = 0;
        double boundMs = 0.0, spanMs = 0.0; ///< of the current stand-still

        void onImage(const PlcSnapshot &s)
        {
            const Clock::time_point answeredAt = s.receivedAt;
            const Clock::time_point sentAt = answeredAt
                - std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(s.stats.rttLastMs));
            std::lock_guard lock(mutex);
            ++f.reads;
            f.worstRttMs = std::max(f.worstRttMs, s.stats.rttLastMs);
            if (!havePlcTime || s.plcTimeMs != plcTime) {
                // A stand-still that ended without a loss: the client's rule let it pass.
                if (havePlcTime && spanMs > 100.0)
                    ++f.formerRuleOnly;
                if (havePlcTime && boundMs > 50.0)
                    ++f.standStillsOver50Ms;
                havePlcTime = true;
                plcTime = s.plcTimeMs;
                broughtAt = answeredAt;
                repeats = 0;
                boundMs = spanMs = 0.0;
                return;
            }
            ++repeats;
            boundMs = msBetween(broughtAt, sentAt);
            spanMs = msBetween(broughtAt, answeredAt);
            f.worstRepeats = std::max(f.worstRepeats, repeats);
            f.worstBoundMs = std::max(f.worstBoundMs, boundMs);
            f.worstAnswerSpanMs = std::max(f.worstAnswerSpanMs, spanMs);
        }
        void onLink(PlcLinkState link, const QString &reason)
        {
            std::lock_guard lock(mutex);
            havePlcTime = false; // a new session starts from a new image
            if (link == PlcLinkState::Lost) {
                ++f.losses;
                f.lossReasons << reason;
                f.lossTimes.push_back(Clock::now());
            }
        }
    };

    std::shared_ptr<State> m_state = std::make_shared<State>();
    QMetaObject::Connection m_image, m_link;
};

/// A bare ICD-PLC v1 Modbus server on loopback, standing in for an independent Modbus server: it
/// answers from one register mapping (writes read back as written) and, when a status read
/// arrives, builds the image: ICD_VERSION 1, HEARTBEAT_ECHO = HEARTBEAT, PLC_TIME_MS = ms since
/// start. hiccup(n, ms) makes the next n status reads answer the image of the read before them,
/// PLC_TIME_MS and HEARTBEAT_ECHO included (the PLC's image did not advance, as when its motion
/// task runs late), and sends the answer to the last of them ms late (it reaches the client late,
/// as when the client waits to be scheduled while the answer sits in its socket).
class ScriptedPlc {
public:
    ScriptedPlc()
    {
        m_listenFd = ::socket(AF_INET, SOCK_STREAM, 0);
        const int one = 1;
        ::setsockopt(m_listenFd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
        sockaddr_in addr{};
        addr.sin_family = AF_INET;
        addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        if (m_listenFd < 0 || ::bind(m_listenFd, reinterpret_cast<sockaddr *>(&addr), sizeof addr) != 0
            || ::listen(m_listenFd, 4) != 0)
            qFatal("scripted PLC: %s", std::strerror(errno));
        socklen_t len = sizeof addr;
        ::getsockname(m_listenFd, reinterpret_cast<sockaddr *>(&addr), &len);
        m_port = ntohs(addr.sin_port);
        m_ctx = modbus_new_tcp("127.0.0.1", m_port);
        m_mapping = modbus_mapping_new_start_address(0, 0, 0, 0, 0, icd::kHoldingCount, 0, icd::kInputCount);
        if (!m_ctx || !m_mapping)
            qFatal("scripted PLC: %s", modbus_strerror(errno));
        modbus_set_slave(m_ctx, icd::kUnitId);
        m_mapping->tab_input_registers[icd::ir::IcdVersion] = icd::kVersion;
        m_thread = std::thread([this] { serve(); });
    }
    ~ScriptedPlc()
    {
        m_running = false;
        m_thread.join();
        if (m_clientFd >= 0)
            ::close(m_clientFd);
        ::close(m_listenFd);
        modbus_set_socket(m_ctx, -1);
        modbus_mapping_free(m_mapping);
        modbus_free(m_ctx);
    }
    std::uint16_t port() const { return m_port; }
    void hiccup(int reads, int delayMs)
    {
        std::lock_guard lock(m_mutex);
        m_hiccupReads = reads;
        m_hiccupDelayMs = delayMs;
        m_hiccupDone = false;
    }
    bool hiccupDone() const
    {
        std::lock_guard lock(m_mutex);
        return m_hiccupDone;
    }

private:
    void serve()
    {
        std::vector<std::uint8_t> req(MODBUS_TCP_MAX_ADU_LENGTH);
        const auto start = Clock::now();
        while (m_running) {
            fd_set rd;
            FD_ZERO(&rd);
            FD_SET(m_listenFd, &rd);
            if (m_clientFd >= 0)
                FD_SET(m_clientFd, &rd);
            timeval tv{0, 5000};
            if (::select(std::max(m_listenFd, m_clientFd) + 1, &rd, nullptr, nullptr, &tv) <= 0)
                continue;
            if (FD_ISSET(m_listenFd, &rd)) {
                const int fd = ::accept(m_listenFd, nullptr, nullptr);
                if (fd >= 0) {
                    if (m_clientFd >= 0)
                        ::close(m_clientFd); // one client at a time: a reconnecting client replaces it
                    const int one = 1;
                    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
                    m_clientFd = fd;
                }
                continue;
            }
            if (m_clientFd < 0 || !FD_ISSET(m_clientFd, &rd))
                continue;
            modbus_set_socket(m_ctx, m_clientFd);
            const int rc = modbus_receive(m_ctx, req.data());
            if (rc == -1) {
                ::close(m_clientFd);
                m_clientFd = -1;
                continue;
            }
            if (rc == 0)
                continue;
            int delayMs = 0;
            if (req[static_cast<std::size_t>(modbus_get_header_length(m_ctx))] == MODBUS_FC_READ_INPUT_REGISTERS) {
                bool repeat = false;
                {
                    std::lock_guard lock(m_mutex);
                    if (m_hiccupReads > 0) {
                        repeat = true;
                        if (--m_hiccupReads == 0) {
                            delayMs = m_hiccupDelayMs;
                            m_hiccupDone = true;
                        }
                    }
                }
                if (!repeat) {
                    const auto plcTime = static_cast<std::uint32_t>(
                        std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - start).count());
                    icd::putU32(&m_mapping->tab_input_registers[icd::ir::PlcTimeMs], plcTime);
                    m_mapping->tab_input_registers[icd::ir::HeartbeatEcho] = m_mapping->tab_registers[icd::hr::Heartbeat];
                }
            }
            if (delayMs > 0)
                std::this_thread::sleep_for(std::chrono::milliseconds(delayMs));
            modbus_reply(m_ctx, req.data(), rc, m_mapping);
        }
    }

    int m_listenFd = -1;
    int m_clientFd = -1;
    std::uint16_t m_port = 0;
    modbus_t *m_ctx = nullptr;
    modbus_mapping_t *m_mapping = nullptr;
    mutable std::mutex m_mutex;
    int m_hiccupReads = 0;
    int m_hiccupDelayMs = 0;
    bool m_hiccupDone = false;
    std::atomic<bool> m_running{true};
    std::thread m_thread;
};

/// Samples the simulator's motion-cycle counter every millisecond from a thread of its own
/// (SCHED_FIFO where permitted, so that the watch itself keeps sampling) and keeps the intervals
/// during which the counter provably did not move: from just after the first read of a count to
/// just before the last read of the same count. That is the simulated PLC's own clock standing
/// still, measured independently of what the client saw.
class MotionWatch {
public:
    struct Stall {
        Clock::time_point from, to;
        double ms() const { return msBetween(from, to); }
    };

    explicit MotionWatch(const PlcSimulator &sim) : m_thread([this, &sim] { run(sim); }) {}
    ~MotionWatch()
    {
        m_run = false;
        m_thread.join();
    }
    double worstMs() const
    {
        std::lock_guard lock(m_mutex);
        return m_worstMs;
    }
    std::vector<Stall> stalls() const
    {
        std::lock_guard lock(m_mutex);
        return m_stalls;
    }
    /// True when the motion task stood still for more than 100 ms after `t` (the process's other
    /// threads at normal scheduling, the client's among them, were then most likely held up too).
    bool stalledSince(Clock::time_point t) const
    {
        std::lock_guard lock(m_mutex);
        for (const Stall &s : m_stalls)
            if (s.ms() > 100.0 && s.to >= t)
                return true;
        return false;
    }
    /// True when the motion task stood still for more than 100 ms around `t`: a stall that began
    /// before it and was seen ending no more than 200 ms after it (the watch runs late at times).
    bool explains(Clock::time_point t) const
    {
        std::lock_guard lock(m_mutex);
        for (const Stall &s : m_stalls)
            if (s.ms() > 100.0 && s.from <= t && t <= s.to + 200ms)
                return true;
        return false;
    }

private:
    void run(const PlcSimulator &sim)
    {
        sched_param p{};
        p.sched_priority = 80;
        (void)pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
        std::uint64_t count = sim.cycles();
        Clock::time_point first = Clock::now(), last = first;
        while (m_run) {
            std::this_thread::sleep_for(1ms);
            const auto before = Clock::now();
            const std::uint64_t c = sim.cycles();
            const auto after = Clock::now();
            std::lock_guard lock(m_mutex);
            if (c == count) {
                last = before;
                m_worstMs = std::max(m_worstMs, msBetween(first, last));
                continue;
            }
            if (last - first > 50ms)
                m_stalls.push_back({first, last});
            count = c;
            first = last = after;
        }
    }

    mutable std::mutex m_mutex;
    double m_worstMs = 0.0;
    std::vector<Stall> m_stalls;
    std::atomic<bool> m_run{true};
    std::thread m_thread;
};

/// Threads at normal priority that spin until destroyed.
class CpuHog {
public:
    explicit CpuHog(int threads)
    {
        for (int i = 0; i < threads; ++i)
            m_threads.emplace_back([this] {
                std::uint64_t n = 0;
                while (m_spin.load(std::memory_order_relaxed))
                    n = n * 6364136223846793005ULL + 1;
                m_sink += n;
            });
    }
    ~CpuHog()
    {
        m_spin = false;
        for (std::thread &t : m_threads)
            t.join();
    }

private:
    std::atomic<bool> m_spin{true};
    std::atomic<std::uint64_t> m_sink{0};
    std::vector<std::thread> m_threads;
};

} // namespace

class TstPlcClient : public QObject {
    Q_OBJECT
private slots:
    void connectsWritesAndVerifiesParameters();
    void homingFromUnknownOffset();
    void moves_data();
    void moves();
    void refusals();
    void streamingClampsToSoftLimits();
    void watchdogTripsWhenHeartbeatStops();
    void linkLossDetectedAndReconnects_data();
    void linkLossDetectedAndReconnects();
    void slowReadIsNotAStaleImage();
    void staleImageDetectedAcrossReads_data();
    void staleImageDetectedAcrossReads();
    void outOfRangeRefusedBeforeSending();
    void estopLatchAndResetRules();
    void stopLevelCancelsMove();
    void secondMasterIsRefused();
    void parameterWritesAndWatchdogChange();
    void injectedFaults();
    void versionMismatchIsReadOnly();
    void sustains500Hz();
    void soakUnderCpuLoadWithoutSpuriousLoss();
};

void TstPlcClient::connectsWritesAndVerifiesParameters()
{
    Rig rig;
    QSignalSpy linkSpy(rig.client.get(), &PlcClient::linkStateChanged);
    QVERIFY(rig.connect());
    const PlcSnapshot s = rig.client->latest();
    QVERIFY(s.parametersVerified);
    QCOMPARE(s.icdVersion, 1);
    QVERIFY(s.brakes);
    QVERIFY(!s.enabled);
    QVERIFY(!s.homed);
    QVERIFY2(s.plcCycleUs >= 200, qPrintable(QString::number(s.plcCycleUs)));
    QVERIFY(!linkSpy.isEmpty());
    // The PLC holds exactly the robot's limits in µrad / µm.
    const auto h = rig.sim->holdingRegisters();
    const core::RobotParams r = robot();
    QCOMPARE(h[icd::hr::WatchdogMs], 200);
    for (std::size_t i = 0; i < 3; ++i) {
        QCOMPARE(icd::getI32(&h[icd::hr::Vmax + 2 * i]), u(r.joints[i].maxVelocity));
        QCOMPARE(icd::getI32(&h[icd::hr::Amax + 2 * i]), u(r.joints[i].maxAcceleration));
        QCOMPARE(icd::getI32(&h[icd::hr::Jmax + 2 * i]), u(r.joints[i].maxJerk));
        QCOMPARE(icd::getI32(&h[icd::hr::SoftMin + 2 * i]), u(r.joints[i].softMin));
        QCOMPARE(icd::getI32(&h[icd::hr::SoftMax + 2 * i]), u(r.joints[i].softMax));
        QCOMPARE(icd::getI32(&h[icd::hr::HomeOffset + 2 * i]), u(r.joints[i].homeOffset));
        QCOMPARE(icd::getI32(&h[icd::hr::Ferror + 2 * i]), u(r.joints[i].maxFollowingError));
    }
    // Heartbeat increments every cycle and the PLC echoes it; the rate follows cycleHz.
    const auto c0 = rig.client->latest().stats.cycles;
    const auto hb0 = rig.sim->holdingRegisters()[icd::hr::Heartbeat];
    QTest::qWait(1000);
    const auto c1 = rig.client->latest().stats.cycles;
    const auto hb1 = rig.sim->holdingRegisters()[icd::hr::Heartbeat];
    QVERIFY2(c1 - c0 > 120 && c1 - c0 < 260, qPrintable(QString::number(c1 - c0)));
    QVERIFY(static_cast<std::uint16_t>(hb1 - hb0) >= c1 - c0 - 5);
    const int lag = static_cast<std::uint16_t>(rig.sim->holdingRegisters()[icd::hr::Heartbeat] - rig.client->latest().heartbeatEcho);
    QVERIFY2(lag >= 0 && lag < 20, qPrintable(QString::number(lag)));
    QVERIFY(rig.client->latest().stats.rttP99Ms > 0.0);
    QCOMPARE(rig.client->latest().stats.errors, 0u);
}

void TstPlcClient::homingFromUnknownOffset()
{
    PlcSimOptions opt;
    opt.seed = 42;
    opt.startPosition = std::nullopt;
    opt.axes = PlcSimOptions::defaultLayout();
    auto sim = std::make_unique<PlcSimulator>(opt); // random start, random encoder offset
    QVERIFY(sim->start());
    PlcSettings s;
    s.endpoint = {QStringLiteral("127.0.0.1"), sim->port()};
    PlcClient client(s, robot());
    QVERIFY(client.start().ok());
    QVERIFY(client.waitForSnapshot([](const PlcSnapshot &x) { return x.link == PlcLinkState::Connected && x.valid; }, kWait));
    // Before homing, the encoder means nothing: it differs from the physical position.
    const auto phys0 = sim->physicalPosition();
    const PlcSnapshot before = client.latest();
    double offsetSum = 0;
    for (int i = 0; i < 3; ++i)
        offsetSum += std::abs(before.actualPosition[i] * 1e6 - phys0[static_cast<std::size_t>(i)]);
    QVERIFY2(offsetSum > 10000, "the simulator should start with an unknown encoder offset");
    QVERIFY(client.waitFor(client.enable(), kWait).ok());
    QVERIFY(client.waitFor(client.home(7), kWait).ok());
    QVERIFY(client.waitForSnapshot([](const PlcSnapshot &x) { return x.homing && x.busy && !x.inPosition; }, kWait));
    QVERIFY(client.waitForSnapshot([](const PlcSnapshot &x) { return x.homed && !x.busy && !x.homing; }, 20000ms));
    const PlcSnapshot after = client.latest();
    QCOMPARE(after.axisHomed, 7);
    const auto phys = sim->physicalPosition();
    const core::RobotParams r = robot();
    for (int i = 0; i < 3; ++i) {
        // Positions are now meaningful: encoder = physical position, near the home offset.
        QVERIFY(std::abs(after.actualPosition[i] * 1e6 - phys[static_cast<std::size_t>(i)]) <= 2.0);
        QVERIFY(std::abs(after.actualPosition[i] - r.joints[static_cast<std::size_t>(i)].homeOffset) < 2e-3);
        QVERIFY(after.actualPosition[i] < r.joints[static_cast<std::size_t>(i)].homeOffset); // slightly past the sensor
    }
    client.stop();
}

void TstPlcClient::moves_data()
{
    QTest::addColumn<int>("profile");
    QTest::addColumn<bool>("sync");
    QTest::newRow("trapezoid-async") << 0 << false;
    QTest::newRow("trapezoid-sync") << 0 << true;
    QTest::newRow("scurve-async") << 1 << false;
    QTest::newRow("scurve-sync") << 1 << true;
}

void TstPlcClient::moves()
{
    QFETCH(int, profile);
    QFETCH(bool, sync);
    Rig rig;
    QVERIFY(rig.connect());
    QVERIFY(rig.enableAndHome());
    std::mutex m;
    std::vector<PlcSnapshot> images;
    connect(rig.client.get(), &PlcClient::snapshotUpdated, this, [&](const PlcSnapshot &s) {
        std::lock_guard lock(m);
        images.push_back(s);
    }, Qt::DirectConnection);
    const PlcSnapshot start = rig.client->latest();
    const Eigen::Vector3d target = start.setpointPosition + Eigen::Vector3d(0.05, 0.02, 0.012);
    const auto kind = static_cast<core::ProfileKind>(profile);
    QVERIFY(rig.run(rig.client->move(target, kind, sync, 7)).ok());
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.inPosition && !s.busy; }, 10000ms));
    QTest::qWait(50);
    disconnect(rig.client.get(), &PlcClient::snapshotUpdated, this, nullptr);
    const PlcSnapshot end = rig.client->latest();
    const auto par = rig.client->parameters();
    for (int i = 0; i < 3; ++i)
        QVERIFY2(std::abs(end.actualPosition[i] - target[i]) <= 10e-6, qPrintable(QString::number(end.actualPosition[i] - target[i])));

    // Reference: the same plan from sc::core in ICD units.
    std::array<double, 3> s0{}, t0{};
    std::array<core::AxisLimits, 3> lim{};
    for (std::size_t i = 0; i < 3; ++i) {
        s0[i] = icd::getI32(&start.raw[icd::ir::SetpointPos + 2 * i]);
        t0[i] = u(target[static_cast<int>(i)]);
        lim[i] = {double(u(par.axes[i].maxVelocity)), double(u(par.axes[i].maxAcceleration)), double(u(par.axes[i].maxJerk))};
    }
    core::MultiAxisMove plan;
    QCOMPARE(core::MultiAxisMove::plan(s0, t0, lim, 7, kind, sync, plan), core::PlanStatus::Ok);
    std::vector<PlcSnapshot> moving;
    {
        std::lock_guard lock(m);
        for (const PlcSnapshot &s : images)
            if (s.busy)
                moving.push_back(s);
    }
    QVERIFY(moving.size() > 20);
    // Fit the move's start time (PLC_TIME_MS is truncated to ms), then compare every image.
    const double firstMs = moving.front().plcTimeMs;
    double bestErr = 1e18, bestT0 = 0;
    for (double c = firstMs - 30.0; c <= firstMs; c += 0.1) {
        double err = 0;
        for (const PlcSnapshot &s : moving) {
            const auto ref = plan.sample((s.plcTimeMs - c) / 1000.0);
            for (std::size_t i = 0; i < 3; ++i)
                err = std::max(err, std::abs(icd::getI32(&s.raw[icd::ir::SetpointPos + 2 * i]) - ref[i].position));
        }
        if (err < bestErr) {
            bestErr = err;
            bestT0 = c;
        }
    }
    const double peakV = std::max({plan.axes[0].peakVelocity(), plan.axes[1].peakVelocity(), plan.axes[2].peakVelocity()});
    qInfo("setpoint vs core::MultiAxisMove: max error %.1f units (peak v %.0f units/s)", bestErr, peakV);
    QVERIFY2(bestErr <= 2.0 + 0.0015 * peakV, qPrintable(QString::number(bestErr)));
    for (const PlcSnapshot &s : moving) {
        const auto ref = plan.sample((s.plcTimeMs - bestT0) / 1000.0);
        for (std::size_t i = 0; i < 3; ++i) {
            const double vErr = std::abs(icd::getI32(&s.raw[icd::ir::SetpointVel + 2 * i]) - ref[i].velocity);
            QVERIFY2(vErr <= 2.0 + 0.0015 * lim[i].maxAcceleration, qPrintable(QString::number(vErr)));
            // The encoder stays within the following-error limit all along.
            const double fe = std::abs(s.setpointPosition[static_cast<int>(i)] - s.actualPosition[static_cast<int>(i)]);
            QVERIFY(fe <= par.axes[i].maxFollowingError);
        }
        QVERIFY(!s.fault);
    }
    // Synchronised: all axes end together; otherwise each keeps its own time-optimal duration.
    if (sync) {
        QVERIFY(std::abs(plan.axes[0].duration() - plan.axes[1].duration()) < 1e-6);
        QVERIFY(std::abs(plan.axes[0].duration() - plan.axes[2].duration()) < 1e-6);
    } else {
        QVERIFY(std::abs(plan.axes[0].duration() - plan.axes[1].duration()) > 1e-3);
    }
    const double observed = (moving.back().plcTimeMs - bestT0) / 1000.0;
    QVERIFY2(std::abs(observed - plan.duration) < 0.05, qPrintable(QString::number(observed - plan.duration)));
}

void TstPlcClient::refusals()
{
    Rig rig;
    QVERIFY(rig.connect());
    const Eigen::Vector3d somewhere(-3.0, 0.01, 0.01);
    auto refusedWith = [&](const PlcTicket &t, int code) {
        const PlcError e = rig.run(t);
        if (e.kind != PlcErrorKind::CommandRefused || e.code != code) {
            qWarning("expected refusal %d, got %s", code, qPrintable(e.describe()));
            return false;
        }
        return !e.describe().isEmpty();
    };
    QVERIFY(refusedWith(rig.client->move(somewhere, core::ProfileKind::Trapezoidal, false, 7), 2)); // not enabled
    QVERIFY(refusedWith(rig.client->home(7), 2));
    QVERIFY(rig.run(rig.client->enable()).ok());
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.enabled && !s.brakes; }));
    QVERIFY(refusedWith(rig.client->move(somewhere, core::ProfileKind::Trapezoidal, false, 7), 8)); // not homed
    QVERIFY(refusedWith(rig.client->home(0), 7));                                                  // empty mask
    QVERIFY(refusedWith(rig.client->startStreaming(), 8));                                         // nothing homed
    QVERIFY(rig.run(rig.client->home(7)).ok());
    QVERIFY(refusedWith(rig.client->home(1), 1));                                                  // BUSY
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.homed && !s.busy; }, 15000ms));
    const core::RobotParams r = robot();
    const Eigen::Vector3d outside(r.joints[0].softMax + 0.01, 0.1, 0.1);
    QVERIFY(refusedWith(rig.client->move(outside, core::ProfileKind::SCurve, true, 7), 4));
    // A refused command moves nothing and does not fault.
    QVERIFY(!rig.client->latest().fault);
    QVERIFY(!rig.client->latest().busy);
    const Eigen::Vector3d inside(-2.9, 0.05, 0.05);
    QVERIFY(rig.run(rig.client->move(inside, core::ProfileKind::Trapezoidal, false, 7)).ok());
    QVERIFY(refusedWith(rig.client->move(inside, core::ProfileKind::Trapezoidal, false, 7), 1)); // BUSY
    rig.sim->setFault(PlcSimFault::DriveFault, 1, true);
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.fault && s.faultCode == 6; }));
    QVERIFY(refusedWith(rig.client->move(inside, core::ProfileKind::Trapezoidal, false, 1), 3)); // in FAULT
    QVERIFY(refusedWith(rig.client->enable(), 3));
}

void TstPlcClient::streamingClampsToSoftLimits()
{
    Rig rig;
    QVERIFY(rig.connect());
    QVERIFY(rig.enableAndHome());
    const core::RobotParams r = robot();
    const PlcSnapshot s0 = rig.client->latest();
    // A stale target far from the setpoint is never chased: engage refused (4).
    QVERIFY(rig.client->setStreamTarget(s0.setpointPosition + Eigen::Vector3d(0.0, 0.010, 0.0)).ok());
    PlcError e = rig.run(rig.client->startStreaming());
    QCOMPARE(e.kind, PlcErrorKind::CommandRefused);
    QCOMPARE(e.code, 4);
    QVERIFY(!rig.client->latest().streaming);
    rig.client->stopStreaming();
    // Engage at the setpoint (seeded automatically), then follow.
    QVERIFY(rig.run(rig.client->startStreaming()).ok());
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.streaming; }));
    const PlcError moveWhileStreaming = rig.run(rig.client->move(s0.setpointPosition, core::ProfileKind::Trapezoidal, false, 7));
    QCOMPARE(moveWhileStreaming.code, 1);
    const Eigen::Vector3d goal = s0.setpointPosition + Eigen::Vector3d(0.02, 0.01, 0.005);
    QVERIFY(rig.client->setStreamTarget(goal).ok());
    QVERIFY(rig.waitFor([&](const PlcSnapshot &s) {
        return (s.setpointPosition - goal).cwiseAbs().maxCoeff() < 2e-6 && s.setpointVelocity.isZero();
    }));
    QVERIFY(!rig.client->latest().limitClamp);
    // Beyond the soft limit of q2: clamped to SOFT_MIN, LIMIT_CLAMP set, no fault.
    const Eigen::Vector3d beyond(goal[0], r.joints[1].softMin - 0.01, goal[2]);
    QVERIFY(rig.client->setStreamTarget(beyond).ok());
    QVERIFY(rig.waitFor([&](const PlcSnapshot &s) {
        return s.limitClamp && std::abs(s.setpointPosition[1] - r.joints[1].softMin) < 2e-6 && s.setpointVelocity.isZero();
    }));
    QVERIFY(!rig.client->latest().fault);
    QVERIFY(rig.client->latest().streaming);
    // Stopping the stream leaves the axes at rest; RESET then clears LIMIT_CLAMP.
    rig.client->stopStreaming();
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return !s.streaming && !s.busy; }));
    QVERIFY(rig.client->latest().limitClamp);
    QVERIFY(rig.run(rig.client->reset()).ok());
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return !s.limitClamp && !s.fault && s.enabled; }));
}

void TstPlcClient::watchdogTripsWhenHeartbeatStops()
{
    Rig rig;
    QVERIFY(rig.connect());
    QVERIFY(rig.run(rig.client->enable()).ok());
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.enabled; }));
    QTest::qWait(400); // heartbeat keeps it alive beyond WATCHDOG_MS
    QVERIFY(!(rig.sim->inputImage()[icd::ir::Status] & icd::status::Fault));
    rig.client->stop(); // heartbeat stops (the TCP close itself is not a fault)
    const auto stopped = Clock::now();
    QTest::qWait(100);
    QVERIFY(!(rig.sim->inputImage()[icd::ir::Status] & icd::status::Fault));
    QTRY_VERIFY_WITH_TIMEOUT(rig.sim->inputImage()[icd::ir::FaultCode] == 1, 3000);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - stopped).count();
    qInfo("watchdog fault seen %.0f ms after the client stopped (WATCHDOG_MS 200)", ms);
    const auto img = rig.sim->inputImage();
    QVERIFY(img[icd::ir::Status] & icd::status::Watchdog);
    QVERIFY(ms >= 190);
}

void TstPlcClient::linkLossDetectedAndReconnects_data()
{
    QTest::addColumn<QString>("kind");
    QTest::newRow("frozen") << QStringLiteral("frozen");
    QTest::newRow("stale-image") << QStringLiteral("stale");
    QTest::newRow("dropped") << QStringLiteral("drop");
    QTest::newRow("latency-under-timeout") << QStringLiteral("latency");
}

void TstPlcClient::linkLossDetectedAndReconnects()
{
    QFETCH(QString, kind);
    Rig rig;
    QVERIFY(rig.connect());
    QTest::qWait(200);
    const auto reconnects0 = rig.client->latest().stats.reconnects;
    const auto t0 = Clock::now();
    if (kind == QLatin1String("frozen"))
        rig.sim->setFrozen(true);
    else if (kind == QLatin1String("stale"))
        rig.sim->setStaleImage(true);
    else if (kind == QLatin1String("drop"))
        rig.sim->dropConnections();
    else
        rig.sim->setLatencyMs(30);
    if (kind == QLatin1String("latency")) {
        // 30 ms latency stays within the 100 ms limits: still connected, RTT reflects it.
        QTest::qWait(800);
        QCOMPARE(rig.client->linkState(), PlcLinkState::Connected);
        QVERIFY(rig.client->latest().stats.rttLastMs >= 25.0);
        return;
    }
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.link == PlcLinkState::Lost; }, 3000ms));
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    const QString reason = rig.client->latest().linkReason;
    qInfo("%s: link lost after %.0f ms: %s", qPrintable(kind), ms, qPrintable(reason));
    QVERIFY(!reason.isEmpty());
    // ICD: 100 ms (response timeout or PLC_TIME_MS frozen) + one 5 ms cycle; slack for a loaded host.
    QVERIFY2(ms < 100 + 5 + 250, qPrintable(QString::number(ms)));
    if (kind == QLatin1String("frozen"))
        QVERIFY(reason.contains(QLatin1String("no answer")));
    if (kind == QLatin1String("stale"))
        QVERIFY(reason.contains(QLatin1String("PLC_TIME_MS")));
    QCOMPARE(rig.client->home(7).error.kind, PlcErrorKind::NotConnected); // refused synchronously
    // Back: the client reconnects by itself.
    rig.sim->setFrozen(false);
    rig.sim->setStaleImage(false);
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.link == PlcLinkState::Connected && s.valid; }, 8000ms));
    QVERIFY(rig.client->latest().stats.reconnects > reconnects0);
}

void TstPlcClient::slowReadIsNotAStaleImage()
{
    // An independent Modbus server whose image (PLC_TIME_MS and HEARTBEAT_ECHO) stands still for
    // four reads (about 40 ms at 100 Hz, well inside the ICD's 100 ms) and whose answer to the
    // fourth reaches the client 70 ms late (inside the 100 ms response timeout). Answer to answer,
    // PLC_TIME_MS is then unchanged for about 110 ms, and the former rule declared the link lost
    // ("stale image") although the PLC never stood still for 100 ms; measured to the answer, the
    // echo lag (WATCHDOG_MS 200: limit 100 ms) would have done the same. What is proven is the time
    // from the answer that brought the image to the sending of the last read that repeated it:
    // about 40 ms.
    ScriptedPlc plc;
    PlcSettings s;
    s.endpoint = {QStringLiteral("127.0.0.1"), plc.port()};
    s.cycleHz = 100;
    s.responseTimeoutMs = 100;
    PlcClient client(s, robot());
    LinkWatch watch(&client);
    QVERIFY(client.start().ok());
    QVERIFY(client.waitForSnapshot([](const PlcSnapshot &x) { return x.link == PlcLinkState::Connected && x.valid; }, kWait));
    QTest::qWait(300);
    for (int i = 0; i < 3; ++i) {
        plc.hiccup(4, 70);
        QTRY_VERIFY_WITH_TIMEOUT(plc.hiccupDone(), 2000);
        QTest::qWait(300);
    }
    const PlcLinkState state = client.linkState();
    client.stop();
    const LinkWatch::Figures f = watch.figures();
    qInfo("slow reads: %llu reads, worst RTT %.1f ms, PLC_TIME_MS repeated by up to %d reads, "
          "answer to answer %.1f ms, proven stand-still %.1f ms, %d losses %s",
          static_cast<unsigned long long>(f.reads), f.worstRttMs, f.worstRepeats, f.worstAnswerSpanMs,
          f.worstBoundMs, f.losses, qPrintable(f.lossReasons.join(QStringLiteral("; "))));
    QCOMPARE(state, PlcLinkState::Connected);
    QVERIFY2(f.losses == 0, qPrintable(f.lossReasons.join(QStringLiteral("; "))));
    // The scenario is the one the former rule failed on, and the PLC never provably stood still
    // for 100 ms.
    QVERIFY(f.worstRepeats >= 4);
    QVERIFY2(f.worstRttMs >= 70.0, qPrintable(QString::number(f.worstRttMs)));
    QVERIFY2(f.worstAnswerSpanMs > 100.0, qPrintable(QString::number(f.worstAnswerSpanMs)));
    QVERIFY2(f.worstBoundMs < 100.0, qPrintable(QString::number(f.worstBoundMs)));
}

void TstPlcClient::staleImageDetectedAcrossReads_data()
{
    QTest::addColumn<int>("cycleHz");
    QTest::addColumn<int>("latencyMs");
    QTest::addColumn<int>("limitMs");
    QTest::newRow("100 Hz") << 100 << 0 << 300;
    QTest::newRow("200 Hz") << 200 << 0 << 300;
    // Every request takes 25 ms: a read and a write per cycle, about 20 reads a second.
    QTest::newRow("100 Hz, 25 ms per request") << 100 << 25 << 400;
}

void TstPlcClient::staleImageDetectedAcrossReads()
{
    QFETCH(int, cycleHz);
    QFETCH(int, latencyMs);
    QFETCH(int, limitMs);
    Rig rig(PlcSimOptions{}, cycleHz);
    QVERIFY(rig.connect());
    rig.sim->setLatencyMs(latencyMs);
    QTest::qWait(400); // slow requests alone are not a stale image
    QCOMPARE(rig.client->linkState(), PlcLinkState::Connected);
    const auto t0 = Clock::now();
    rig.sim->setStaleImage(true);
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.link == PlcLinkState::Lost; }, 3000ms));
    const double ms = msBetween(t0, Clock::now());
    const QString reason = rig.client->latest().linkReason;
    qInfo("stale image at %d Hz, %d ms per request: link lost after %.0f ms: %s", cycleHz, latencyMs, ms, qPrintable(reason));
    // The stale rule itself (more than 100 ms proven across at least 3 reads), or the echo rule
    // tripping first on the repeated image (WATCHDOG_MS 200: also 100 ms), named by its cause.
    const QRegularExpressionMatch m = QRegularExpression(QStringLiteral(
        "^PLC_TIME_MS has not advanced for (\\d+) ms across (\\d+) reads \\(stale image\\)(: HEARTBEAT_ECHO \\d+ lags .*)?$"))
                                          .match(reason);
    QVERIFY2(m.hasMatch(), qPrintable(reason));
    QVERIFY(m.captured(2).toInt() >= 1);
    if (m.captured(3).isEmpty()) {
        // The rule is "more than 100 ms"; the message rounds to whole ms (100.4 ms reads "100").
        QVERIFY(m.captured(1).toInt() >= 100);
        QVERIFY(m.captured(2).toInt() >= 3);
    }
    QVERIFY2(ms < limitMs, qPrintable(QString::number(ms)));
}

void TstPlcClient::outOfRangeRefusedBeforeSending()
{
    Rig rig;
    QVERIFY(rig.connect());
    QTest::qWait(50);
    const auto seq0 = rig.sim->holdingRegisters()[icd::hr::CmdSeq];
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double inf = std::numeric_limits<double>::infinity();
    QCOMPARE(rig.client->move(Eigen::Vector3d(nan, 0, 0), core::ProfileKind::Trapezoidal, false, 7).error.kind, PlcErrorKind::InvalidArgument);
    QCOMPARE(rig.client->move(Eigen::Vector3d(0, inf, 0), core::ProfileKind::Trapezoidal, false, 7).error.kind, PlcErrorKind::InvalidArgument);
    QCOMPARE(rig.client->move(Eigen::Vector3d(0, 0, 1e4), core::ProfileKind::Trapezoidal, false, 7).error.kind, PlcErrorKind::InvalidArgument);
    QCOMPARE(rig.client->move(Eigen::Vector3d(0, 0, 0), static_cast<core::ProfileKind>(2), false, 7).error.kind, PlcErrorKind::InvalidArgument);
    QCOMPARE(rig.client->home(8).error.kind, PlcErrorKind::InvalidArgument);
    QCOMPARE(rig.client->setStreamTarget(Eigen::Vector3d(0, nan, 0)).kind, PlcErrorKind::InvalidArgument);
    PlcParameters p = rig.client->parameters();
    auto refused = [&](PlcParameters bad) {
        const PlcTicket t = rig.client->writeParameters(bad);
        return t.error.kind == PlcErrorKind::InvalidArgument && !t.error.describe().isEmpty();
    };
    PlcParameters bad = p;
    bad.watchdogMs = 20;
    QVERIFY(refused(bad));
    bad = p;
    bad.axes[0].maxVelocity = 0.0;
    QVERIFY(refused(bad));
    bad = p;
    bad.axes[1].maxVelocity = 2.5; // 2,500,000 µm/s > 2,000,000
    QVERIFY(refused(bad));
    bad = p;
    bad.axes[2].maxFollowingError = 0.2; // 200,000 µm > 100,000
    QVERIFY(refused(bad));
    bad = p;
    bad.axes[1].softMin = 0.3;
    bad.axes[1].softMax = 0.2;
    QVERIFY(refused(bad));
    bad = p;
    bad.axes[0].homeOffset = 4.0; // outside the travel
    QVERIFY(refused(bad));
    bad = p;
    bad.axes[2].maxJerk = nan;
    QVERIFY(refused(bad));
    QTest::qWait(100);
    QCOMPARE(rig.sim->holdingRegisters()[icd::hr::CmdSeq], seq0); // nothing was sent
    QCOMPARE(rig.client->parameters(), p);
}

void TstPlcClient::estopLatchAndResetRules()
{
    Rig rig(PlcSimOptions{}, 100);
    QVERIFY(rig.connect());
    QVERIFY(rig.enableAndHome());
    std::mutex m;
    std::vector<PlcSnapshot> images;
    connect(rig.client.get(), &PlcClient::snapshotUpdated, this, [&](const PlcSnapshot &s) {
        std::lock_guard lock(m);
        images.push_back(s);
    }, Qt::DirectConnection);
    const Eigen::Vector3d far(-2.5, 0.2, 0.15);
    QVERIFY(rig.run(rig.client->move(far, core::ProfileKind::Trapezoidal, false, 7)).ok());
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return std::abs(s.setpointVelocity[0]) > 0.3; }));
    // ESTOP on the wire well before the next 10 ms cycle.
    double wireMs = 0;
    for (int attempt = 0; attempt < 3; ++attempt) {
        QTest::qWait(3);
        const auto t0 = Clock::now();
        rig.client->setEstop(true);
        while (!(rig.sim->holdingRegisters()[icd::hr::Cmd] & icd::cmd::Estop) && Clock::now() - t0 < 1s)
            std::this_thread::yield();
        wireMs = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        if (wireMs < 5.0)
            break;
        rig.client->setEstop(false);
        QTest::qWait(20);
    }
    qInfo("ESTOP reached the PLC's registers %.2f ms after setEstop(true)", wireMs);
    QVERIFY2(wireMs < 5.0, qPrintable(QString::number(wireMs)));
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.fault && s.faultCode == 5 && s.estop; }));
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return !s.enabled && s.brakes && !s.busy; }));
    disconnect(rig.client.get(), &PlcClient::snapshotUpdated, this, nullptr);
    // Deceleration at 3 × AMAX.
    const double amax = rig.client->parameters().axes[0].maxAcceleration;
    double peakDecel = 0;
    {
        std::lock_guard lock(m);
        for (const PlcSnapshot &s : images)
            if (s.estop)
                peakDecel = std::max(peakDecel, std::abs(s.setpointAcceleration[0]));
    }
    QVERIFY2(std::abs(peakDecel - 3 * amax) < 0.05 * amax, qPrintable(QString::number(peakDecel / amax)));
    // RESET with ESTOP still set: refused, the fault stays latched.
    PlcError e = rig.run(rig.client->reset());
    QCOMPARE(e.kind, PlcErrorKind::CommandRefused);
    QCOMPARE(e.code, 3);
    QVERIFY(rig.client->latest().fault);
    // ESTOP released alone: still latched.
    rig.client->setEstop(false);
    QTest::qWait(100);
    QVERIFY(rig.client->latest().fault);
    QCOMPARE(rig.client->latest().faultCode, 5);
    // RESET clears it, and never re-powers.
    QVERIFY(rig.run(rig.client->reset()).ok());
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return !s.fault && !s.estop && s.faultCode == 0; }));
    QTest::qWait(100);
    QVERIFY(!rig.client->latest().enabled);
    QVERIFY(rig.client->latest().brakes);
    QVERIFY(rig.run(rig.client->enable()).ok());
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.enabled && !s.brakes; }));
}

void TstPlcClient::stopLevelCancelsMove()
{
    Rig rig;
    QVERIFY(rig.connect());
    QVERIFY(rig.enableAndHome());
    QVERIFY(rig.run(rig.client->move(Eigen::Vector3d(-2.5, 0.2, 0.15), core::ProfileKind::SCurve, true, 7)).ok());
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.busy && std::abs(s.setpointVelocity[0]) > 0.1; }));
    rig.client->setStop(true);
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return !s.busy && s.setpointVelocity.isZero(); }));
    const PlcError e = rig.run(rig.client->move(Eigen::Vector3d(-2.5, 0.2, 0.15), core::ProfileKind::SCurve, true, 7));
    QCOMPARE(e.code, 2); // STOP set
    rig.client->setStop(false);
    QTest::qWait(100);
    QVERIFY(!rig.client->latest().busy); // cancelled, not resumed
    QVERIFY(!rig.client->latest().inPosition);
    QVERIFY(rig.client->latest().enabled);
    QVERIFY(rig.run(rig.client->move(Eigen::Vector3d(-3.0, 0.02, 0.02), core::ProfileKind::SCurve, true, 7)).ok());
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.inPosition; }, 15000ms));
    rig.client->disable();
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return !s.enabled && s.brakes; }));
}

void TstPlcClient::secondMasterIsRefused()
{
    Rig rig;
    QVERIFY(rig.connect());
    // A raw second master: reads are open, writes get exception 06.
    modbus_t *raw = modbus_new_tcp("127.0.0.1", rig.sim->port());
    QVERIFY(raw);
    QCOMPARE(modbus_connect(raw), 0);
    std::uint16_t regs[icd::kInputCount];
    QCOMPARE(modbus_read_input_registers(raw, 0, icd::kInputCount, regs), icd::kInputCount);
    QCOMPARE(modbus_write_register(raw, icd::hr::Heartbeat, 1234), -1);
    QCOMPARE(errno, EMBXSBUSY);
    modbus_close(raw);
    modbus_free(raw);
    // A second console: its parameter write is refused (06), it reports that and keeps retrying.
    PlcSettings s;
    s.endpoint = {QStringLiteral("127.0.0.1"), rig.sim->port()};
    PlcClient second(s, robot());
    QVERIFY(second.start().ok());
    QVERIFY(second.waitForSnapshot([](const PlcSnapshot &x) { return x.link == PlcLinkState::Lost; }, kWait));
    QVERIFY2(second.latest().linkReason.contains(QLatin1String("06")), qPrintable(second.latest().linkReason));
    QCOMPARE(rig.client->linkState(), PlcLinkState::Connected);
    // When the first closes, the second takes over.
    rig.client->stop();
    QVERIFY(second.waitForSnapshot([](const PlcSnapshot &x) { return x.link == PlcLinkState::Connected; }, 8000ms));
    second.stop();
}

void TstPlcClient::parameterWritesAndWatchdogChange()
{
    Rig rig;
    QVERIFY(rig.connect());
    // Counted on this thread (queued): a QSignalSpy would be appended to from the PLC worker while
    // this thread reads it — and destroyed under it at the end, since waitFor() returns before the
    // worker has finished emitting parametersFinished (Qt 6.4's QSignalSpy is not thread-safe).
    int finished = 0;
    QObject receiver;
    connect(rig.client.get(), &PlcClient::parametersFinished, &receiver, [&finished] { ++finished; }, Qt::QueuedConnection);
    PlcParameters p = rig.client->parameters();
    p.axes[1].maxVelocity = 0.040;
    p.axes[2].softMax = 0.250;
    p.watchdogMs = 300;
    const PlcTicket t = rig.client->writeParameters(p);
    QVERIFY(t.ok());
    QVERIFY(rig.run(t).ok());
    QCOMPARE(rig.client->parameters(), p);
    auto h = rig.sim->holdingRegisters();
    QCOMPARE(icd::getI32(&h[icd::hr::Vmax + 2]), 40000);
    QCOMPARE(icd::getI32(&h[icd::hr::SoftMax + 4]), 250000);
    QCOMPARE(h[icd::hr::WatchdogMs], 300);
    QTRY_VERIFY(finished > 0);
    // Changing WATCHDOG_MS while ENABLED: exception 06; the same value is accepted.
    QVERIFY(rig.run(rig.client->enable()).ok());
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.enabled; }));
    PlcParameters q = p;
    q.watchdogMs = 500;
    const PlcError e = rig.run(rig.client->writeParameters(q));
    QCOMPARE(e.kind, PlcErrorKind::ModbusException);
    QCOMPARE(e.code, 6);
    QCOMPARE(rig.sim->holdingRegisters()[icd::hr::WatchdogMs], 300);
    q.watchdogMs = 300;
    q.axes[0].maxFollowingError = 0.01;
    QVERIFY(rig.run(rig.client->writeParameters(q)).ok());
    QCOMPARE(rig.client->linkState(), PlcLinkState::Connected);
    QVERIFY(!rig.client->latest().fault);
}

void TstPlcClient::injectedFaults()
{
    Rig rig;
    QVERIFY(rig.connect());
    QVERIFY(rig.enableAndHome());
    // Drive fault on q2: FAULT 6, AXIS_FAULT b1, q2 loses its homed flag, power removed.
    rig.sim->setFault(PlcSimFault::DriveFault, 1, true);
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) {
        return s.fault && s.faultCode == 6 && s.axisFault == 2 && s.axisHomed == 5 && !s.enabled && s.brakes;
    }));
    QCOMPARE(rig.client->latest().describeFault(), QStringLiteral("drive fault"));
    QCOMPARE(rig.run(rig.client->reset()).code, 3); // cause still there
    rig.sim->setFault(PlcSimFault::DriveFault, 1, false);
    QVERIFY(rig.run(rig.client->reset()).ok());
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return !s.fault && !s.enabled; }));
    // Hard limit: FAULT 3; RESET clears it while the switch is still active; HOME recovers.
    QVERIFY(rig.run(rig.client->enable()).ok());
    rig.sim->setFault(PlcSimFault::LimitPositive, 2, true);
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.faultCode == 3 && s.axisFault == 4 && (s.limitSwitch & 0x20) && !(s.axisHomed & 4); }));
    QVERIFY(rig.run(rig.client->reset()).ok());
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return !s.fault && (s.limitSwitch & 0x20); }));
    rig.sim->setFault(PlcSimFault::LimitPositive, 2, false);
    QVERIFY(rig.run(rig.client->enable()).ok());
    QVERIFY(rig.run(rig.client->home(6)).ok()); // q2 lost its flag with the drive fault, q3 now
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.axisHomed == 7 && !s.busy; }, 15000ms));
    // Following error: a disturbance on the q1 encoder larger than FERROR → FAULT 2.
    rig.sim->setEncoderDisturbance(0, 20000.0);
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.faultCode == 2 && s.axisFault == 1; }));
    rig.sim->setEncoderDisturbance(0, 0.0);
    QVERIFY(rig.run(rig.client->reset()).ok());
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return !s.fault; }));
    // Encoder loss on q3 → FAULT 9, homed flag cleared.
    QVERIFY(rig.run(rig.client->enable()).ok());
    rig.sim->setFault(PlcSimFault::EncoderLoss, 2, true);
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.faultCode == 9 && s.axisFault == 4 && !(s.axisHomed & 4); }));
    QCOMPARE(PlcError::fault(9).describe(), QStringLiteral("PLC fault 9: encoder loss"));
    rig.sim->setFault(PlcSimFault::EncoderLoss, 2, false);
    QVERIFY(rig.run(rig.client->reset()).ok());
    // A home sensor that never switches (HomeSensorStuck, HZ-019): HOME backs q1 off without end —
    // HOMING and BUSY stay on with the sensor lit and no fault of the PLC's own; once the sensor
    // works again the homing ends normally.
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return !s.fault; }));
    QVERIFY(rig.run(rig.client->enable()).ok());
    rig.sim->setFault(PlcSimFault::HomeSensorStuck, 0, true);
    QVERIFY(rig.run(rig.client->home(1)).ok());
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return s.homing && (s.homeSensor & 1); }));
    QTest::qWait(1000); // a working q1 sensor is found within about 0.5 s
    {
        const PlcSnapshot s = rig.client->latest();
        QVERIFY(s.homing && s.busy && (s.axisBusy & 1) && (s.homeSensor & 1) && !(s.axisHomed & 1) && !s.fault);
    }
    rig.sim->setFault(PlcSimFault::HomeSensorStuck, 0, false);
    QVERIFY(rig.waitFor([](const PlcSnapshot &s) { return !s.homing && (s.axisHomed & 1) && !s.fault; }, 10000ms));
    // Watchdog etc. come out in words too.
    QVERIFY(PlcError::refused(4).describe().contains(QLatin1String("SOFT_MIN")));
    QVERIFY(PlcError::modbusException(6).describe().contains(QLatin1String("BUSY")));
}

void TstPlcClient::versionMismatchIsReadOnly()
{
    PlcSimOptions opt;
    opt.icdVersion = 2;
    Rig rig(opt);
    QVERIFY(rig.connect());
    QCOMPARE(rig.client->latest().icdVersion, 2);
    QVERIFY(rig.client->latest().linkReason.contains(QLatin1String("ICD_VERSION")));
    const PlcTicket t = rig.client->enable();
    QCOMPARE(t.error.kind, PlcErrorKind::VersionMismatch);
    QTest::qWait(100);
    const auto h = rig.sim->holdingRegisters();
    QCOMPARE(h[icd::hr::Cmd], 0); // nothing written to an unknown PLC
    QCOMPARE(h[icd::hr::Heartbeat], 0);
}

void TstPlcClient::sustains500Hz()
{
    Rig rig(PlcSimOptions{}, 500);
    QVERIFY(rig.connect());
    QTest::qWait(200);
    const auto c0 = rig.client->latest().stats.cycles;
    const auto t0 = Clock::now();
    QTest::qWait(2000);
    const auto s = rig.client->latest();
    const double hz = (s.stats.cycles - c0) / std::chrono::duration<double>(Clock::now() - t0).count();
    qInfo("500 Hz requested: %.1f Hz measured, cycle p50 %.3f ms p99 %.3f ms, jitter p99 %.0f us, overruns %llu",
          hz, s.stats.cycleP50Ms, s.stats.cycleP99Ms, s.stats.jitterP99Us, static_cast<unsigned long long>(s.stats.overruns));
    QVERIFY2(hz > 400 && hz < 520, qPrintable(QString::number(hz)));
    QCOMPARE(s.link, PlcLinkState::Connected);
}

void TstPlcClient::soakUnderCpuLoadWithoutSpuriousLoss()
{
    // Homing cycles at the console's 100 Hz while two threads at normal priority keep both cores of
    // the development machine busy. A loss by the stale-image or echo rule is spurious unless the
    // simulated PLC really stood still: its motion task, watched on a thread of its own, did not
    // run for more than 100 ms at that moment (on a loaded virtual machine that happens now and
    // then, and then losing the link is the right answer). Any other loss but a response timeout
    // is spurious too. A response timeout (no answer within 100 ms) is reported, not failed: the
    // ICD demands that loss, and no rule in the client can make it go away. After a real loss, or a
    // PLC fault that follows a measured stall (the PLC's watchdog when the client was held up for
    // longer than WATCHDOG_MS), the session resumes: RESET, ENABLE, home again.
    // SURGEON_SOAK_S sets the duration (default 20 s; for long runs raise QTEST_FUNCTION_TIMEOUT
    // [ms] above it).
    const int seconds = qEnvironmentVariableIsSet("SURGEON_SOAK_S") ? qEnvironmentVariableIntValue("SURGEON_SOAK_S") : 20;
    QVERIFY(seconds > 0);
    // The client and the simulator at normal scheduling, as where SCHED_FIFO is not permitted and
    // as in the sessions that failed: the busy threads then compete with them for real.
    const bool hadNoRealtime = qEnvironmentVariableIsSet("SURGEON_NO_REALTIME");
    const QByteArray noRealtime = qgetenv("SURGEON_NO_REALTIME");
    qputenv("SURGEON_NO_REALTIME", "1");
    const auto restoreRealtime = qScopeGuard([&] {
        if (hadNoRealtime)
            qputenv("SURGEON_NO_REALTIME", noRealtime);
        else
            qunsetenv("SURGEON_NO_REALTIME");
    });
    Rig rig(PlcSimOptions{}, 100, 200);
    LinkWatch watch(rig.client.get());
    MotionWatch motion(*rig.sim);
    QVERIFY(rig.connect());
    const auto cycles0 = rig.client->latest().stats.cycles;
    int homings = 0, recoveries = 0;
    QString failure;
    const auto start = Clock::now();
    {
        CpuHog hog(2);
        const auto end = start + std::chrono::seconds(seconds);
        const auto lost = [&rig] { return rig.client->linkState() != PlcLinkState::Connected; };
        bool enabled = false;
        while (failure.isEmpty() && Clock::now() < end) {
            if (!enabled) {
                if (!rig.waitFor([](const PlcSnapshot &s) { return s.link == PlcLinkState::Connected && s.valid; }, 10000ms)) {
                    failure = QStringLiteral("no reconnection: %1").arg(rig.client->latest().linkReason);
                    break;
                }
                if (rig.client->latest().fault) // the PLC's watchdog: the link was down or the client held up
                    (void)rig.run(rig.client->reset());
                if (const PlcError e = rig.run(rig.client->enable()); !e.ok()) {
                    if (!lost())
                        failure = QStringLiteral("ENABLE: %1").arg(e.describe());
                    continue;
                }
                enabled = true;
            }
            const auto attempt = Clock::now() - 1s;
            const auto recover = [&] {
                const bool stalled = motion.stalledSince(attempt);
                if (stalled) {
                    ++recoveries;
                    enabled = false;
                }
                return stalled;
            };
            const PlcTicket home = rig.client->home(7);
            if (const PlcError e = rig.run(home); !e.ok()) {
                if (lost() || e.kind == PlcErrorKind::LinkLost)
                    enabled = false;
                else if (!recover())
                    failure = QStringLiteral("HOME: %1").arg(e.describe());
                continue;
            }
            // The confirmation comes before the image that carries it is published: wait for that
            // image, then for the end of the homing.
            const auto seq = static_cast<std::uint16_t>(home.id);
            const auto settled = [seq](const PlcSnapshot &s) {
                return s.fault || s.link != PlcLinkState::Connected || (s.cmdAck == seq && s.homed && !s.busy && !s.homing);
            };
            const bool done = rig.waitFor(settled, 20000ms);
            if (lost()) {
                enabled = false;
                continue;
            }
            if (!done || !rig.client->latest().homed) {
                if (!recover())
                    failure = QStringLiteral("homing did not finish: %1").arg(rig.client->latest().describeFault());
                continue;
            }
            ++homings;
        }
    }
    const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
    const PlcSnapshot last = rig.client->latest();
    rig.client->stop();
    const LinkWatch::Figures f = watch.figures();
    QStringList spurious;
    int timeouts = 0;
    for (std::size_t i = 0; i < f.lossTimes.size(); ++i) {
        const QString &why = f.lossReasons[static_cast<int>(i)];
        if (why.contains(QLatin1String("no answer within")))
            ++timeouts;
        else if (!why.contains(QLatin1String("(stale image)")) || !motion.explains(f.lossTimes[i]))
            spurious << why;
    }
    QStringList stalls;
    for (const MotionWatch::Stall &st : motion.stalls())
        if (st.ms() > 100.0)
            stalls << QStringLiteral("%1 ms at %2 s").arg(std::llround(st.ms())).arg(msBetween(start, st.from) / 1000.0, 0, 'f', 1);
    qInfo("soak %.0f s, normal scheduling, 2 busy threads: %d homings (%d resumed after a stall), %llu reads, %d link losses (%d response timeouts, %lld spurious), worst RTT %.1f ms; "
          "PLC_TIME_MS repeated by up to %d reads, proven stand-still up to %.1f ms (%d over 50 ms), answer to answer "
          "up to %.1f ms (%d the former rule would have taken for a loss); simulator motion task stood still up to %.1f ms%s%s%s%s",
          elapsed, homings, recoveries, static_cast<unsigned long long>(last.stats.cycles - cycles0), f.losses, timeouts,
          static_cast<long long>(spurious.size()), f.worstRttMs, f.worstRepeats, f.worstBoundMs, f.standStillsOver50Ms,
          f.worstAnswerSpanMs, f.formerRuleOnly, motion.worstMs(), stalls.isEmpty() ? "" : ", over 100 ms: ",
          qPrintable(stalls.join(QStringLiteral(", "))), f.losses ? "; losses: " : "",
          qPrintable(f.lossReasons.join(QStringLiteral("; "))));
    QVERIFY2(failure.isEmpty(), qPrintable(failure));
    QVERIFY2(spurious.isEmpty(), qPrintable(spurious.join(QStringLiteral("; "))));
    QVERIFY(homings >= 1);
    if (f.losses == 0 && recoveries == 0) {
        QCOMPARE(last.link, PlcLinkState::Connected);
        QVERIFY2(!last.fault, qPrintable(last.describeFault()));
    }
}

QTEST_GUILESS_MAIN(TstPlcClient)
#include "tst_plc_client.moc"
