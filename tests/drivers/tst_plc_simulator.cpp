// PlcSimulator at the protocol level, with raw libmodbus contexts: function codes, addresses,
// values, half int32 writes, reserved registers, single master, command rules, watchdog timing,
// several clients, the image.
#include "sc/drivers/config.h"
#include "sc/drivers/plc_icd.h"
#include "sc/drivers/plc_simulator.h"

#include <modbus/modbus.h>

#include <QTest>

#include <chrono>
#include <functional>
#include <memory>
#include <thread>
#include <vector>

using namespace sc::drivers;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

namespace {

struct Raw {
    modbus_t *ctx = nullptr;
    explicit Raw(std::uint16_t port)
    {
        ctx = modbus_new_tcp("127.0.0.1", port);
        modbus_set_slave(ctx, 1);
        modbus_set_response_timeout(ctx, 1, 0);
        if (modbus_connect(ctx) != 0)
            qFatal("connect: %s", modbus_strerror(errno));
    }
    ~Raw()
    {
        modbus_close(ctx);
        modbus_free(ctx);
    }
    std::array<std::uint16_t, icd::kInputCount> image()
    {
        std::array<std::uint16_t, icd::kInputCount> r{};
        if (modbus_read_input_registers(ctx, 0, icd::kInputCount, r.data()) != icd::kInputCount)
            qWarning("read: %s", modbus_strerror(errno));
        return r;
    }
    std::array<std::uint16_t, icd::kHoldingCount> holding()
    {
        std::array<std::uint16_t, icd::kHoldingCount> r{};
        modbus_read_registers(ctx, 0, icd::kHoldingCount, r.data());
        return r;
    }
    /// Writes and returns 0 or the Modbus exception code (-1 for other errors).
    int write(int addr, std::vector<std::uint16_t> v)
    {
        const int rc = modbus_write_registers(ctx, addr, static_cast<int>(v.size()), v.data());
        if (rc == static_cast<int>(v.size()))
            return 0;
        const int ex = errno - MODBUS_ENOBASE;
        return ex >= 1 && ex <= 11 ? ex : -1;
    }
    int write1(int addr, std::uint16_t v)
    {
        if (modbus_write_register(ctx, addr, v) == 1)
            return 0;
        const int ex = errno - MODBUS_ENOBASE;
        return ex >= 1 && ex <= 11 ? ex : -1;
    }
};

std::unique_ptr<PlcSimulator> makeSim(PlcSimOptions opt = {})
{
    auto sim = std::make_unique<PlcSimulator>(opt);
    QString error;
    if (!sim->start(&error))
        qFatal("sim: %s", qPrintable(error));
    return sim;
}

bool waitImage(Raw &raw, const std::function<bool(const std::array<std::uint16_t, icd::kInputCount> &)> &p,
               std::chrono::milliseconds timeout = 5000ms)
{
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
        if (p(raw.image()))
            return true;
        std::this_thread::sleep_for(2ms);
    }
    return false;
}

/// The master's side of a session on a Raw connection: commands with a fresh CMD_SEQ, their
/// results, and waits that keep the heartbeat alive (WATCHDOG_MS 1000). Every image read in a
/// wait is folded into `seenLimitSwitch` / `seenFaultCode`, so that a switch that was active for a
/// moment between two checks is not missed.
struct Master {
    Raw &raw;
    std::uint16_t hb = 0, seq = 0;
    std::uint16_t seenLimitSwitch = 0, seenFaultCode = 0;

    int cmd(std::uint16_t bits, std::uint16_t mask)
    {
        return raw.write(0, {bits, ++hb, 1000, mask, 0, 0, ++seq});
    }
    /// CMD_RESULT of the last command (-1: not acknowledged within 2 s).
    int result()
    {
        if (!wait([&](const auto &r) { return r[icd::ir::CmdAck] == seq; }, 2000ms))
            return -1;
        return raw.image()[icd::ir::CmdResult];
    }
    int writeI32(int addr, std::int32_t v)
    {
        std::uint16_t w[2];
        icd::putI32(w, v);
        return raw.write(addr, {w[0], w[1]});
    }
    bool wait(const std::function<bool(const std::array<std::uint16_t, icd::kInputCount> &)> &p,
              std::chrono::milliseconds timeout = 10000ms)
    {
        return waitImage(raw, [&](const auto &r) {
            seenLimitSwitch |= r[icd::ir::LimitSwitch];
            seenFaultCode = seenFaultCode ? seenFaultCode : r[icd::ir::FaultCode];
            raw.write1(icd::hr::Heartbeat, ++hb);
            return p(r);
        }, timeout);
    }
};

std::int32_t pos(const std::array<std::uint16_t, icd::kInputCount> &r, int base, int axis)
{
    return icd::getI32(&r[static_cast<std::size_t>(base + 2 * axis)]);
}

/// Fast limits for the limit tests (the whole travel in a few seconds at most): VMAX, AMAX,
/// JMAX, FERROR per axis [units/s, /s², /s³, units]. Homing at 10 % VMAX still ends well within
/// the limit margin past the sensor.
constexpr std::array<std::array<std::int32_t, 4>, 3> kFastLimits{{
    {2'000'000, 20'000'000, 2'000'000'000, 100'000},
    {500'000, 10'000'000, 2'000'000'000, 100'000},
    {500'000, 10'000'000, 2'000'000'000, 100'000},
}};

} // namespace

class TstPlcSimulator : public QObject {
    Q_OBJECT
private slots:
    void layoutMatchesDefaultConfig();
    void imageAtStart();
    void illegalFunction();
    void illegalAddressAndHalfInt32();
    void illegalValueChangesNothing_data();
    void illegalValueChangesNothing();
    void singleMaster();
    void fourClients();
    void commandRules();
    void watchdogTiming();
    void watchdogChangeWhileEnabled();
    void staleFrozenAndDrop();
    void softLimitsStopShortOfSwitches_data();
    void softLimitsStopShortOfSwitches();
    void limitSwitchTripsBeyondTravel();
};

void TstPlcSimulator::layoutMatchesDefaultConfig()
{
    const auto robot = ConfigStore::defaults().robot;
    const auto L = PlcSimOptions::defaultLayout();
    for (std::size_t i = 0; i < 3; ++i) {
        QCOMPARE(L[i].homeSensorEdge, static_cast<std::int32_t>(std::llround(robot.joints[i].homeOffset * 1e6)));
        QVERIFY(std::abs(L[i].travelMin - robot.joints[i].travelMin * 1e6) <= 1.0);
        QVERIFY(std::abs(L[i].travelMax - robot.joints[i].travelMax * 1e6) <= 1.0);
    }
}

void TstPlcSimulator::imageAtStart()
{
    auto sim = makeSim();
    QVERIFY(sim->port() != 0);
    Raw raw(sim->port());
    std::this_thread::sleep_for(20ms);
    const auto a = raw.image();
    QCOMPARE(a[icd::ir::IcdVersion], 1);
    QVERIFY(a[icd::ir::Status] & icd::status::Brakes);
    QVERIFY(!(a[icd::ir::Status] & (icd::status::Enabled | icd::status::Homed | icd::status::InPosition)));
    QVERIFY2(a[icd::ir::PlcCycleUs] >= 200 && a[icd::ir::PlcCycleUs] < 30000, qPrintable(QString::number(a[icd::ir::PlcCycleUs])));
    std::this_thread::sleep_for(50ms);
    const auto b = raw.image();
    const std::uint32_t dt = icd::getU32(&b[icd::ir::PlcTimeMs]) - icd::getU32(&a[icd::ir::PlcTimeMs]);
    QVERIFY2(dt >= 40 && dt < 500, qPrintable(QString::number(dt)));
    // Unknown encoder offset: encoder and setpoint agree, but not with the physical position.
    const auto phys = sim->physicalPosition();
    double diff = 0;
    for (std::size_t i = 0; i < 3; ++i) {
        QCOMPARE(icd::getI32(&b[icd::ir::SetpointPos + 2 * i]), icd::getI32(&b[icd::ir::ActualPos + 2 * i]));
        diff += std::abs(icd::getI32(&b[icd::ir::ActualPos + 2 * i]) - phys[i]);
    }
    QVERIFY(diff > 1000);
    // Defaults: WATCHDOG_MS 200.
    QCOMPARE(raw.holding()[icd::hr::WatchdogMs], 200);
}

void TstPlcSimulator::illegalFunction()
{
    auto sim = makeSim();
    Raw raw(sim->port());
    std::uint8_t bits[8];
    QCOMPARE(modbus_read_bits(raw.ctx, 0, 8, bits), -1);
    QCOMPARE(errno, EMBXILFUN);
    QCOMPARE(modbus_read_input_bits(raw.ctx, 0, 8, bits), -1);
    QCOMPARE(errno, EMBXILFUN);
    QCOMPARE(modbus_write_bit(raw.ctx, 0, 1), -1);
    QCOMPARE(errno, EMBXILFUN);
    std::uint16_t r[4] = {0, 0, 0, 0};
    QCOMPARE(modbus_write_and_read_registers(raw.ctx, 1, 1, r, 0, 4, r), -1); // FC23
    QCOMPARE(errno, EMBXILFUN);
    QCOMPARE(raw.image()[icd::ir::IcdVersion], 1); // still served
}

void TstPlcSimulator::illegalAddressAndHalfInt32()
{
    auto sim = makeSim();
    Raw raw(sim->port());
    std::uint16_t buf[128];
    QCOMPARE(modbus_read_input_registers(raw.ctx, 40, 5, buf), -1);
    QCOMPARE(errno, EMBXILADD);
    QCOMPARE(modbus_read_registers(raw.ctx, 58, 1, buf), -1);
    QCOMPARE(errno, EMBXILADD);
    QCOMPARE(modbus_read_registers(raw.ctx, 0, 58, buf), 58);
    QCOMPARE(raw.write1(58, 0), 2);
    QCOMPARE(raw.write(56, {0, 0, 0, 0}), 2);
    // Half an int32: FC06 into the int32 area, FC16 starting or ending inside a pair.
    QCOMPARE(raw.write1(10, 0), 2);
    QCOMPARE(raw.write1(17, 5), 2);
    QCOMPARE(raw.write(11, {0, 0}), 2);
    QCOMPARE(raw.write(10, {0, 0, 0}), 2);
    QCOMPARE(raw.write(0, std::vector<std::uint16_t>(11, 0)), 2);
    // Whole pairs are fine.
    QCOMPARE(raw.write(10, {0xFFFF, 0xFFF0}), 0); // TARGET_Q1 = −16
    QCOMPARE(icd::getI32(&raw.holding()[10]), -16);
}

void TstPlcSimulator::illegalValueChangesNothing_data()
{
    QTest::addColumn<int>("addr");
    QTest::addColumn<QList<int>>("values");
    QTest::newRow("cmd-reserved-bit") << 0 << QList<int>{0x80, 1};
    QTest::newRow("watchdog-low") << 1 << QList<int>{5, 49};
    QTest::newRow("watchdog-high") << 2 << QList<int>{1001};
    QTest::newRow("axis-mask") << 2 << QList<int>{300, 8};
    QTest::newRow("sync-mode") << 4 << QList<int>{2};
    QTest::newRow("profile") << 5 << QList<int>{2};
    QTest::newRow("reserved-7") << 6 << QList<int>{9, 1};
    QTest::newRow("reserved-9") << 9 << QList<int>{1, 0, 0};
    QTest::newRow("vmax-zero") << 16 << QList<int>{0, 0};
    QTest::newRow("vmax-high") << 18 << QList<int>{0x001E, 0x8481}; // 2,000,001
    QTest::newRow("amax-negative") << 22 << QList<int>{0xFFFF, 0xFFFF};
    QTest::newRow("jmax-zero") << 28 << QList<int>{0, 0};
    QTest::newRow("ferror-high") << 52 << QList<int>{0x0001, 0x86A1}; // 100,001
    QTest::newRow("softmin-outside-travel") << 36 << QList<int>{0xFFFF, 0x0000}; // q2 −65536 µm
    QTest::newRow("softmin-above-softmax") << 38 << QList<int>{0x0004, 0x93E0}; // q3 300,000 > SOFT_MAX q3? (travel)
    QTest::newRow("home-offset-outside") << 46 << QList<int>{0x7FFF, 0xFFFF};
}

void TstPlcSimulator::illegalValueChangesNothing()
{
    QFETCH(int, addr);
    QFETCH(QList<int>, values);
    auto sim = makeSim();
    Raw raw(sim->port());
    if (QByteArray(QTest::currentDataTag()) == "softmin-above-softmax")
        QCOMPARE(raw.write(44, {0x0002, 0x0000}), 0); // SOFT_MAX_Q3 = 131072 first
    const auto before = raw.holding();
    std::vector<std::uint16_t> v;
    for (int x : values)
        v.push_back(static_cast<std::uint16_t>(x));
    QCOMPARE(raw.write(addr, v), 3);
    QCOMPARE(raw.holding(), before); // the whole request changed nothing
}

void TstPlcSimulator::singleMaster()
{
    auto sim = makeSim();
    auto a = std::make_unique<Raw>(sim->port());
    auto b = std::make_unique<Raw>(sim->port());
    QCOMPARE(a->write(2, {1000}), 0); // a owns the holding registers (WATCHDOG_MS 1000)
    QCOMPARE(b->write1(1, 7), 6);
    QCOMPARE(b->write(0, {0, 7}), 6);
    QCOMPARE(b->image()[icd::ir::IcdVersion], 1); // reads stay open
    QCOMPARE(a->write1(1, 1), 0);
    // a's heartbeat unchanged for longer than WATCHDOG_MS: released, whether or not ENABLE is set.
    QCOMPARE(a->write(2, {100}), 0);
    std::this_thread::sleep_for(150ms);
    QCOMPARE(b->write1(1, 9), 0); // b takes over
    QCOMPARE(a->write1(1, 2), 6);
    QCOMPARE(b->write(2, {1000}), 0);
    // Closing the master's connection releases the holding registers.
    auto c = std::make_unique<Raw>(sim->port());
    QCOMPARE(c->write1(1, 3), 6);
    b.reset();
    std::this_thread::sleep_for(30ms);
    QCOMPARE(c->write1(1, 4), 0);
    QCOMPARE(a->write1(1, 5), 6);
}

void TstPlcSimulator::fourClients()
{
    auto sim = makeSim();
    std::vector<std::unique_ptr<Raw>> clients;
    for (int i = 0; i < 6; ++i)
        clients.push_back(std::make_unique<Raw>(sim->port()));
    QTRY_COMPARE(sim->connectionCount(), 6);
    for (auto &c : clients)
        QCOMPARE(c->image()[icd::ir::IcdVersion], 1);
    clients.clear();
    QTRY_COMPARE(sim->connectionCount(), 0);
}

void TstPlcSimulator::commandRules()
{
    PlcSimOptions opt;
    const auto L = PlcSimOptions::defaultLayout();
    opt.startPosition = std::array<std::int32_t, 3>{L[0].homeSensorEdge + 5000, L[1].homeSensorEdge - 500, L[2].travelMin - 1500};
    auto sim = makeSim(opt);
    Raw raw(sim->port());
    std::uint16_t hb = 0, seq = 0;
    auto cmd = [&](std::uint16_t bits, std::uint16_t mask = 7) {
        return raw.write(0, {bits, ++hb, 1000, mask, 0, 0, ++seq});
    };
    auto result = [&]() -> int {
        if (!waitImage(raw, [&](const auto &r) { return r[icd::ir::CmdAck] == seq; }, 2000ms))
            return -1;
        return raw.image()[icd::ir::CmdResult];
    };
    // q3 starts on its negative limit switch, q2 on its home sensor.
    const auto img0 = raw.image();
    QVERIFY(img0[icd::ir::LimitSwitch] & 0x10);
    QVERIFY(img0[icd::ir::HomeSensor] & 0x2);
    QCOMPARE(img0[icd::ir::FaultCode], 0); // resting on a switch at start is not an edge
    QCOMPARE(cmd(icd::cmd::Enable), 0);
    QCOMPARE(result(), 0);
    QCOMPARE(cmd(icd::cmd::Enable | icd::cmd::Home | icd::cmd::Move), 0);
    QCOMPARE(result(), 7); // HOME and MOVE together
    QVERIFY(!(raw.image()[icd::ir::Status] & icd::status::Busy));
    // Same CMD_SEQ: not a command, nothing happens.
    QCOMPARE(raw.write(0, {icd::cmd::Enable | icd::cmd::Home, ++hb, 1000, 7, 0, 0, seq}), 0);
    std::this_thread::sleep_for(20ms);
    QVERIFY(!(raw.image()[icd::ir::Status] & icd::status::Homing));
    // A write of CMD_SEQ alone is a command: it issues the bits already in CMD (HOME).
    QCOMPARE(raw.write1(icd::hr::CmdSeq, ++seq), 0);
    QCOMPARE(result(), 0);
    QVERIFY(raw.image()[icd::ir::Status] & icd::status::Homing);
    // Keep the heartbeat alive while homing (backs off the sensor and the limit switch first).
    const bool homed = waitImage(raw, [&](const auto &r) {
        raw.write1(1, ++hb);
        return (r[icd::ir::Status] & icd::status::Homed) && !(r[icd::ir::Status] & icd::status::Busy);
    }, 15000ms);
    QVERIFY(homed);
    auto img = raw.image();
    QCOMPARE(img[icd::ir::FaultCode], 0);
    for (std::size_t i = 0; i < 3; ++i) {
        const double pos = icd::getI32(&img[icd::ir::ActualPos + 2 * i]);
        QVERIFY2(pos < L[i].homeSensorEdge && pos > L[i].homeSensorEdge - 3000, qPrintable(QString::number(pos)));
        QVERIFY(std::abs(pos - sim->physicalPosition()[i]) <= 1.0);
    }
    // RESET does nothing else: a RESET+MOVE command moves nothing.
    QCOMPARE(raw.write(10, {0, 0, 0, 20000, 0, 20000}), 0);
    QCOMPARE(cmd(icd::cmd::Enable | icd::cmd::Reset | icd::cmd::Move, 6), 0);
    QCOMPARE(result(), 0);
    std::this_thread::sleep_for(20ms);
    QVERIFY(!(raw.image()[icd::ir::Status] & icd::status::Busy));
    // TARGET and CMD in one request: moves to the new target; IN_POSITION at the end.
    QCOMPARE(raw.write(0, {icd::cmd::Enable | icd::cmd::Move, ++hb, 1000, 6, 1, 1, ++seq, 0, 0, 0, 0, 0, 0, 15000, 0, 9000}), 0);
    QCOMPARE(result(), 0);
    QVERIFY(waitImage(raw, [&](const auto &r) {
        raw.write1(1, ++hb);
        return (r[icd::ir::Status] & icd::status::InPosition) != 0;
    }, 10000ms));
    img = raw.image();
    QVERIFY(std::abs(icd::getI32(&img[icd::ir::ActualPos + 2]) - 15000) <= 10);
    QVERIFY(std::abs(icd::getI32(&img[icd::ir::ActualPos + 4]) - 9000) <= 10);
    // Clearing ENABLE without a command: decelerate, brakes, power off.
    QCOMPARE(raw.write1(0, 0), 0);
    QVERIFY(waitImage(raw, [](const auto &r) { return (r[icd::ir::Status] & icd::status::Brakes) && !(r[icd::ir::Status] & icd::status::Enabled); }));
    // Writing ENABLE again without a new CMD_SEQ does not arm it.
    QCOMPARE(raw.write(0, {icd::cmd::Enable, ++hb}), 0);
    std::this_thread::sleep_for(30ms);
    QVERIFY(!(raw.image()[icd::ir::Status] & icd::status::Enabled));
}

void TstPlcSimulator::watchdogTiming()
{
    auto sim = makeSim();
    Raw raw(sim->port());
    const std::uint16_t wd = 100;
    QCOMPARE(raw.write(0, {icd::cmd::Enable, 1, wd, 0, 0, 0, 1}), 0);
    QVERIFY(waitImage(raw, [](const auto &r) { return (r[icd::ir::Status] & icd::status::Enabled) != 0; }));
    std::uint16_t hb = 1;
    for (int i = 0; i < 20; ++i) { // alive for 4 × WATCHDOG_MS
        QCOMPARE(raw.write1(1, ++hb), 0);
        std::this_thread::sleep_for(20ms);
    }
    QVERIFY(!(raw.image()[icd::ir::Status] & icd::status::Fault));
    // Last heartbeat: find the PLC time it was seen, then the PLC time of the fault.
    QCOMPARE(raw.write1(1, ++hb), 0);
    std::uint32_t seenAt = 0, faultAt = 0;
    double maxGapMs = 0;
    auto last = Clock::now();
    const auto end = last + 3s;
    while (Clock::now() < end) {
        const auto r = raw.image();
        const auto now = Clock::now();
        maxGapMs = std::max(maxGapMs, std::chrono::duration<double, std::milli>(now - last).count());
        last = now;
        if (!seenAt && r[icd::ir::HeartbeatEcho] == hb)
            seenAt = icd::getU32(&r[icd::ir::PlcTimeMs]);
        if (r[icd::ir::Status] & icd::status::Fault) {
            faultAt = icd::getU32(&r[icd::ir::PlcTimeMs]);
            QCOMPARE(r[icd::ir::FaultCode], 1);
            QVERIFY(r[icd::ir::Status] & icd::status::Watchdog);
            break;
        }
    }
    QVERIFY(seenAt && faultAt);
    const double elapsed = faultAt - seenAt;
    qInfo("watchdog: FAULT 1 at %.0f ms after the last heartbeat (WATCHDOG_MS %d, poll gap ≤ %.1f ms)", elapsed, wd, maxGapMs);
    // The echo shows in the image of the PLC cycle after the one that took the heartbeat (the
    // watchdog counts from that one), and PLC_TIME_MS is truncated to the ms: the fault may read
    // one cycle early here (99 ms once on a loaded CI machine), never more.
    QVERIFY2(elapsed >= wd - 1, qPrintable(QString::number(elapsed)));
    QVERIFY2(elapsed <= wd + 1 + 1 + maxGapMs, qPrintable(QString::number(elapsed))); // + one cycle + ms truncation
    // Power removed after deceleration; ENABLE must be armed again.
    QVERIFY(waitImage(raw, [](const auto &r) { return !(r[icd::ir::Status] & icd::status::Enabled); }));
}

void TstPlcSimulator::watchdogChangeWhileEnabled()
{
    auto sim = makeSim();
    Raw raw(sim->port());
    QCOMPARE(raw.write(0, {icd::cmd::Enable, 1, 500, 0, 0, 0, 1}), 0);
    QVERIFY(waitImage(raw, [](const auto &r) { return (r[icd::ir::Status] & icd::status::Enabled) != 0; }));
    QCOMPARE(raw.write1(2, 600), 6);
    QCOMPARE(raw.write1(2, 500), 0); // same value accepted
    QCOMPARE(raw.write(1, {2, 700}), 6);
    QCOMPARE(raw.holding()[1], 1); // the refused request changed nothing (heartbeat still 1)
    QCOMPARE(raw.holding()[2], 500);
}

void TstPlcSimulator::staleFrozenAndDrop()
{
    auto sim = makeSim();
    Raw raw(sim->port());
    sim->setStaleImage(true);
    const auto a = raw.image();
    std::this_thread::sleep_for(30ms);
    QCOMPARE(raw.image(), a);
    sim->setStaleImage(false);
    std::this_thread::sleep_for(5ms);
    QVERIFY(raw.image() != a);
    sim->setFrozen(true);
    modbus_set_response_timeout(raw.ctx, 0, 100000);
    std::uint16_t r[44];
    QCOMPARE(modbus_read_input_registers(raw.ctx, 0, 44, r), -1);
    QCOMPARE(errno, ETIMEDOUT);
    sim->setFrozen(false);
    modbus_flush(raw.ctx);
    Raw fresh(sim->port());
    QCOMPARE(modbus_read_input_registers(fresh.ctx, 0, 44, r), 44);
    sim->setLatencyMs(40);
    const auto t0 = Clock::now();
    QCOMPARE(modbus_read_input_registers(fresh.ctx, 0, 44, r), 44);
    QVERIFY(Clock::now() - t0 >= 39ms);
    sim->setLatencyMs(0);
    sim->dropConnections();
    QTRY_COMPARE(sim->connectionCount(), 0);
    QCOMPARE(modbus_read_input_registers(fresh.ctx, 0, 44, r), -1);
}

void TstPlcSimulator::softLimitsStopShortOfSwitches_data()
{
    QTest::addColumn<int>("axis");
    QTest::addColumn<int>("end");        // −1: SOFT_MIN, +1: SOFT_MAX
    QTest::addColumn<int>("homeShift");  // HOME_OFFSET − sensor edge [units]
    QTest::addColumn<bool>("rehome");    // first homed with HOME_OFFSET = sensor edge
    const auto L = PlcSimOptions::defaultLayout();
    for (int axis = 0; axis < 3; ++axis) {
        // A HOME_OFFSET just over one limit margin away from the sensor edge, towards the other
        // end: with the switches fixed in the sensor's frame, the switch at this end would lie
        // 41 units inside the travel (for q2+: at 471,199 µm with HOME_OFFSET 3,959 µm).
        const int shift = L[static_cast<std::size_t>(axis)].limitMargin + 41;
        for (int end : {-1, +1}) {
            const QByteArray name = "q" + QByteArray::number(axis + 1) + (end < 0 ? "-min" : "-max");
            QTest::newRow(name.constData()) << axis << end << 0 << false;
            QTest::newRow((name + "-home-offset").constData()) << axis << end << -end * shift << false;
            if (axis == 1)
                QTest::newRow((name + "-rehome-offset").constData()) << axis << end << -end * shift << true;
        }
    }
}

// SOFT_MIN/SOFT_MAX at the ends of the travel (the widest the ICD allows): a MOVE beyond is
// refused (4) and moves nothing, a MOVE to the soft limit and a STREAM clamped to it (LIMIT_CLAMP)
// stop there, and no limit switch is ever active: FAULT_CODE stays 0.
void TstPlcSimulator::softLimitsStopShortOfSwitches()
{
    QFETCH(int, axis);
    QFETCH(int, end);
    QFETCH(int, homeShift);
    QFETCH(bool, rehome);
    const auto L = PlcSimOptions::defaultLayout();
    const PlcSimAxisLayout &A = L[static_cast<std::size_t>(axis)];
    PlcSimOptions opt;
    opt.startPosition = std::array<std::int32_t, 3>{L[0].homeSensorEdge + 8000, L[1].homeSensorEdge + 2000, L[2].homeSensorEdge + 2000};
    auto sim = makeSim(opt);
    Raw raw(sim->port());
    Master m{raw};
    const auto bit = static_cast<std::uint16_t>(1u << axis);
    // Parameters 16..57 in one request: fast limits, soft limits = travel, HOME_OFFSET.
    auto writeParameters = [&](int shift) {
        std::vector<std::uint16_t> p(42, 0);
        auto put = [&](int reg, std::size_t i, std::int32_t v) {
            icd::putI32(&p[static_cast<std::size_t>(reg - icd::hr::Vmax) + 2 * i], v);
        };
        for (std::size_t i = 0; i < 3; ++i) {
            put(icd::hr::Vmax, i, kFastLimits[i][0]);
            put(icd::hr::Amax, i, kFastLimits[i][1]);
            put(icd::hr::Jmax, i, kFastLimits[i][2]);
            put(icd::hr::Ferror, i, kFastLimits[i][3]);
            put(icd::hr::SoftMin, i, L[i].travelMin);
            put(icd::hr::SoftMax, i, L[i].travelMax);
            put(icd::hr::HomeOffset, i, L[i].homeSensorEdge + (static_cast<int>(i) == axis ? shift : 0));
        }
        return raw.write(icd::hr::Vmax, p);
    };
    auto home = [&] {
        QCOMPARE(m.cmd(icd::cmd::Enable | icd::cmd::Home, bit), 0);
        QCOMPARE(m.result(), 0);
        QVERIFY(m.wait([&](const auto &r) { return (r[icd::ir::AxisHomed] & bit) && !(r[icd::ir::Status] & icd::status::Busy); }));
    };
    QCOMPARE(writeParameters(rehome ? 0 : homeShift), 0);
    QCOMPARE(m.cmd(icd::cmd::Enable, bit), 0);
    QCOMPARE(m.result(), 0);
    home();
    if (QTest::currentTestFailed())
        return;
    if (rehome) {
        QCOMPARE(writeParameters(homeShift), 0);
        home();
        if (QTest::currentTestFailed())
            return;
    }
    auto img = raw.image();
    QCOMPARE(img[icd::ir::FaultCode], 0);
    // Homed in the frame HOME_OFFSET defines: a little past the sensor, which reads HOME_OFFSET.
    const std::int32_t homedAt = pos(img, icd::ir::SetpointPos, axis);
    QVERIFY2(homedAt < A.homeSensorEdge + homeShift && homedAt > A.homeSensorEdge + homeShift - 3000, qPrintable(QString::number(homedAt)));

    const std::int32_t limit = end > 0 ? A.travelMax : A.travelMin;
    const std::int32_t beyond = limit + end * 50000;
    const int targetReg = icd::hr::Target + 2 * axis;
    // MOVE beyond the soft limit: refused (4), nothing moves.
    QCOMPARE(m.writeI32(targetReg, beyond), 0);
    QCOMPARE(m.cmd(icd::cmd::Enable | icd::cmd::Move, bit), 0);
    QCOMPARE(m.result(), 4);
    std::this_thread::sleep_for(20ms);
    img = raw.image();
    QCOMPARE(img[icd::ir::AxisBusy], 0);
    QCOMPARE(pos(img, icd::ir::SetpointPos, axis), homedAt);
    // MOVE to the soft limit itself: in position there, no switch on the way.
    QCOMPARE(m.writeI32(targetReg, limit), 0);
    QCOMPARE(m.cmd(icd::cmd::Enable | icd::cmd::Move, bit), 0);
    QCOMPARE(m.result(), 0);
    QVERIFY(m.wait([&](const auto &r) {
        return (r[icd::ir::Status] & icd::status::Fault)
            || ((r[icd::ir::Status] & icd::status::InPosition) && std::abs(pos(r, icd::ir::ActualPos, axis) - limit) <= 1);
    }));
    QCOMPARE(m.seenFaultCode, 0);
    QCOMPARE(m.seenLimitSwitch, 0);
    QCOMPARE(pos(raw.image(), icd::ir::SetpointPos, axis), limit);
    // Back inside by more than the braking distance at VMAX, then STREAM towards a target beyond
    // the soft limit: clamped to it (LIMIT_CLAMP), at rest there, still streaming, no fault.
    QCOMPARE(m.writeI32(targetReg, limit - end * 100000), 0);
    QCOMPARE(m.cmd(icd::cmd::Enable | icd::cmd::Move, bit), 0);
    QCOMPARE(m.result(), 0);
    QVERIFY(m.wait([](const auto &r) { return (r[icd::ir::Status] & (icd::status::InPosition | icd::status::Fault)) != 0; }));
    QCOMPARE(m.seenFaultCode, 0);
    img = raw.image();
    QCOMPARE(m.writeI32(targetReg, pos(img, icd::ir::SetpointPos, axis)), 0);
    QCOMPARE(m.cmd(icd::cmd::Enable | icd::cmd::Stream, bit), 0);
    QCOMPARE(m.result(), 0);
    QVERIFY(raw.image()[icd::ir::Status] & icd::status::Streaming);
    QVERIFY(!(raw.image()[icd::ir::Status] & icd::status::LimitClamp));
    QCOMPARE(m.writeI32(targetReg, beyond), 0);
    QVERIFY(m.wait([&](const auto &r) {
        return (r[icd::ir::Status] & icd::status::Fault)
            || ((r[icd::ir::Status] & icd::status::LimitClamp) && pos(r, icd::ir::SetpointPos, axis) == limit
                && pos(r, icd::ir::SetpointVel, axis) == 0 && std::abs(pos(r, icd::ir::ActualPos, axis) - limit) <= 1);
    }));
    // Held there: the target stays beyond the limit.
    m.wait([](const auto &) { return false; }, 100ms);
    img = raw.image();
    QCOMPARE(m.seenFaultCode, 0);
    QCOMPARE(m.seenLimitSwitch, 0);
    QCOMPARE(img[icd::ir::LimitSwitch], 0);
    QVERIFY(img[icd::ir::Status] & icd::status::Streaming);
    QVERIFY(img[icd::ir::Status] & icd::status::LimitClamp);
    QVERIFY(!(img[icd::ir::Status] & icd::status::Fault));
    QCOMPARE(pos(img, icd::ir::SetpointPos, axis), limit);
    QVERIFY2(std::abs(pos(img, icd::ir::ActualPos, axis) - limit) <= 1, qPrintable(QString::number(pos(img, icd::ir::ActualPos, axis))));
}

// The switches still stop an axis that really leaves the travel, at travel − margin in the frame
// the homing established: q2 homed with HOME_OFFSET = SOFT_MIN = the travel's lower end, and a
// homing speed whose deceleration past the sensor (v²/2a = 2 mm) is longer than the margin (1 mm).
void TstPlcSimulator::limitSwitchTripsBeyondTravel()
{
    const auto L = PlcSimOptions::defaultLayout();
    const PlcSimAxisLayout &A = L[1];
    PlcSimOptions opt;
    opt.startPosition = std::array<std::int32_t, 3>{L[0].homeSensorEdge + 8000, L[1].homeSensorEdge + 2000, L[2].homeSensorEdge + 2000};
    opt.encoderOffsetRange = 0; // before the edge the encoder reads the physical position (≥ the edge)
    auto sim = makeSim(opt);
    Raw raw(sim->port());
    Master m{raw};
    QCOMPARE(m.writeI32(icd::hr::Vmax + 2, 200000), 0);  // homing at 20 mm/s
    QCOMPARE(m.writeI32(icd::hr::Amax + 2, 100000), 0);  // 100 mm/s²
    QCOMPARE(m.writeI32(icd::hr::Ferror + 2, 100000), 0);
    QCOMPARE(m.writeI32(icd::hr::HomeOffset + 2, A.travelMin), 0);
    QCOMPARE(m.cmd(icd::cmd::Enable, 2), 0);
    QCOMPARE(m.result(), 0);
    QCOMPARE(m.cmd(icd::cmd::Enable | icd::cmd::Home, 2), 0);
    QCOMPARE(m.result(), 0);
    const double switchAt = A.travelMin - A.limitMargin;
    bool wrongSide = false;
    QString detail;
    QVERIFY(m.wait([&](const auto &r) {
        // The switch is active exactly beyond travelMin − margin of the encoder (± its 1-unit resolution).
        const std::int32_t p = pos(r, icd::ir::ActualPos, 1);
        const bool on = (r[icd::ir::LimitSwitch] & 0x4) != 0;
        if ((on && p > switchAt + 1) || (!on && p < switchAt - 1)) {
            wrongSide = true;
            detail = QStringLiteral("switch %1 at %2").arg(on).arg(p);
        }
        return (r[icd::ir::Status] & icd::status::Fault) && !(r[icd::ir::Status] & icd::status::Busy);
    }));
    QVERIFY2(!wrongSide, qPrintable(detail));
    const auto img = raw.image();
    QCOMPARE(img[icd::ir::FaultCode], 3);
    QCOMPARE(img[icd::ir::AxisFault], 2);
    QCOMPARE(img[icd::ir::LimitSwitch], 0x4); // q2−
    QCOMPARE(img[icd::ir::AxisHomed] & 2, 0);
    const std::int32_t stoppedAt = pos(img, icd::ir::ActualPos, 1);
    QVERIFY2(stoppedAt < switchAt && stoppedAt > A.travelMin - 2200, qPrintable(QString::number(stoppedAt)));
}

QTEST_GUILESS_MAIN(TstPlcSimulator)
#include "tst_plc_simulator.moc"
