// PlcSimulator: Modbus TCP server thread (select loop) + motion task thread (1 ms), ICD-PLC v1.
#include "sc/drivers/plc_simulator.h"
#include "sc/drivers/realtime.h"

#include "sc/core/motion_law.h"

#include <modbus.h>

#include <QDebug>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <mutex>
#include <numbers>
#include <random>
#include <thread>
#include <vector>

namespace sc::drivers {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

std::array<PlcSimAxisLayout, 3> PlcSimOptions::defaultLayout()
{
    std::array<PlcSimAxisLayout, 3> a{};
    // q1: −180..180°, home −175°, 20°/s, 40°/s², 400°/s³, FERROR 0.5°.
    a[0] = {-3141593, 3141593, -3054326, 5000, 2000, 20000, 60000, 349066, 698132, 6981317, 8727};
    // q2: 0..471.24 mm along the rail, home 5 mm, 50 mm/s, 100 mm/s², 1000 mm/s³, FERROR 2 mm.
    a[1] = {0, 471240, 5000, 2000, 1000, 3000, 12000, 50000, 100000, 1000000, 2000};
    // q3: 0..300 mm insertion, home 5 mm, 30 mm/s, 60 mm/s², 600 mm/s³, FERROR 2 mm.
    a[2] = {0, 300000, 5000, 2000, 1000, 3000, 12000, 30000, 60000, 600000, 2000};
    // The home cam is active from its edge down past the negative limit switch, so the ICD's
    // rule (back off positive while on the sensor or the negative limit, then search negative)
    // finds the edge from any start position.
    for (PlcSimAxisLayout &l : a)
        l.homeSensorWidth = l.homeSensorEdge - l.travelMin + 2 * l.limitMargin;
    return a;
}

namespace {

constexpr std::uint16_t faultBit(icd::FaultCode c) { return static_cast<std::uint16_t>(1u << static_cast<unsigned>(c)); }

struct WriteEvent {
    std::array<std::uint16_t, icd::kHoldingCount> holding{};
    bool wroteCmd = false;
};

enum class Mode { Idle, Move, Homing, Stream, Stopping };
enum class HomePhase { Done, BackOff, Search, Decel };

struct Axis {
    // plant (physical units)
    double phys = 0.0;
    double physVel = 0.0;
    double encOffset = 0.0;  ///< encoder = phys + encOffset
    /// Where the travel (and its limit switches) lies relative to the home sensor: travel-frame
    /// position = phys + travelFrame. The homing that establishes the axis frame sets it to
    /// HOME_OFFSET − homeSensorEdge, at the same instant as encOffset, so that after homing the
    /// switches sit at travelMin − margin / travelMax + margin in axis coordinates whatever
    /// HOME_OFFSET is (the simulated robot is always exactly calibrated). 0 until the first homing.
    double travelFrame = 0.0;
    double encoder = 0.0;    ///< last reading (integer valued)
    // generator (logical = encoder frame)
    double sp = 0.0, spVel = 0.0, spAcc = 0.0;
    bool homed = false;
    // homing
    HomePhase home = HomePhase::Done;
    bool prevSensor = false;
    // sensors
    bool sensor = false;
    std::array<bool, 2> limit{};     ///< [negative, positive]
    std::array<bool, 2> prevLimit{};
    // injected
    bool driveFault = false, encoderLost = false, sensorStuck = false;
    std::array<bool, 2> limitForced{};
    double distOffset = 0.0, distAmp = 0.0, distHz = 0.0;
};

std::int32_t clampI32(double v)
{
    if (!std::isfinite(v))
        return 0;
    return static_cast<std::int32_t>(std::clamp(std::llround(v), static_cast<long long>(INT32_MIN), static_cast<long long>(INT32_MAX)));
}

} // namespace

struct PlcSimulator::Impl {
    PlcSimOptions opt;

    // ---- server-owned ----
    int listenFd = -1;
    std::uint16_t boundPort = 0;
    std::vector<int> clients;
    int masterFd = -1;
    Clock::time_point masterHbChange{};
    std::array<Clock::time_point, 16> cmdBitSetAt{};
    Clock::time_point targetsChangedAt{};
    modbus_t *ctx = nullptr;
    modbus_mapping_t *mapping = nullptr;

    // ---- shared ----
    mutable std::mutex mutex; ///< holding, events, image, injections
    std::array<std::uint16_t, icd::kHoldingCount> holding{};
    std::deque<WriteEvent> events;
    std::array<std::uint16_t, icd::kInputCount> image{};
    std::array<std::uint16_t, icd::kInputCount> staleCopy{};
    bool stale = false;
    std::atomic<bool> noWatchdog{false}; ///< PlcSimDefect::NoWatchdog
    std::atomic<bool> noSoftLimits{false}; ///< PlcSimDefect::NoSoftLimits
    std::atomic<bool> noSoftMin{false};    ///< PlcSimDefect::NoSoftMin
    std::atomic<bool> frozen{false};
    std::atomic<int> latencyMs{0};
    std::atomic<bool> dropRequested{false};
    std::atomic<bool> powered{false};
    std::atomic<bool> running{false};
    std::atomic<int> connections{0};
    std::atomic<std::uint64_t> cycleCount{0};
    std::array<Axis, 3> axes{};  ///< owned by the motion task; injections and inspection lock `mutex`

    std::thread serverThread, motionThread;

    // ---- motion-task-owned ----
    std::array<std::uint16_t, icd::kHoldingCount> applied{};
    std::uint16_t lastSeq = 0;
    std::uint16_t cmdAck = 0, cmdResult = 0;
    bool enableArmed = false, streamActive = false, stopLevel = false, estopLevel = false;
    bool powerDown = false;
    double decelFactor = 1.0;
    Mode mode = Mode::Idle;
    bool faultActive = false;
    std::uint16_t faultCode = 0, axisFault = 0, faultCauses = 0;
    bool watchdogFlag = false, estopFlag = false, limitClamp = false;
    core::MultiAxisMove move;
    double moveStart = 0.0;
    std::array<double, 3> moveTarget{};
    std::uint8_t moveMask = 0;
    bool lastMoveValid = false;
    std::array<core::AxisLimits, 3> latchedLimits{};
    std::array<std::int32_t, 3> latchedHomeOffset{};
    std::uint8_t homeMask = 0;
    std::uint16_t lastHeartbeat = 0;
    double lastHbChangeT = 0.0, armT = 0.0;
    double simT = 0.0;
    double cycleUs = 0.0;

    explicit Impl(PlcSimOptions o) : opt(std::move(o)) {}

    void log(const QString &text) const
    {
        if (opt.log)
            qInfo().noquote() << "plc-sim:" << text;
    }

    // ================================= setup =================================
    void initState()
    {
        std::mt19937_64 rng(opt.seed);
        holding.fill(0);
        holding[icd::hr::WatchdogMs] = icd::kWatchdogDefault;
        for (std::size_t i = 0; i < 3; ++i) {
            const PlcSimAxisLayout &L = opt.axes[i];
            const int o = static_cast<int>(2 * i);
            icd::putI32(&holding[static_cast<std::size_t>(icd::hr::Vmax + o)], L.vmax);
            icd::putI32(&holding[static_cast<std::size_t>(icd::hr::Amax + o)], L.amax);
            icd::putI32(&holding[static_cast<std::size_t>(icd::hr::Jmax + o)], L.jmax);
            icd::putI32(&holding[static_cast<std::size_t>(icd::hr::SoftMin + o)], L.travelMin);
            icd::putI32(&holding[static_cast<std::size_t>(icd::hr::SoftMax + o)], L.travelMax);
            icd::putI32(&holding[static_cast<std::size_t>(icd::hr::HomeOffset + o)], L.homeSensorEdge);
            icd::putI32(&holding[static_cast<std::size_t>(icd::hr::Ferror + o)], L.ferror);
            Axis &a = axes[i];
            a = Axis{};
            if (opt.startPosition)
                a.phys = (*opt.startPosition)[i];
            else
                a.phys = L.homeSensorEdge
                    + std::uniform_int_distribution<std::int32_t>(L.startAboveMin, std::max(L.startAboveMin, L.startAboveMax))(rng);
            a.encOffset = opt.encoderOffsetRange > 0
                ? std::uniform_int_distribution<std::int32_t>(-opt.encoderOffsetRange, opt.encoderOffsetRange)(rng)
                : 0;
            a.encoder = std::round(a.phys + a.encOffset);
            a.sp = a.encoder;
            updateSensors(i);
            a.prevLimit = a.limit;
            a.prevSensor = a.sensor;
        }
        applied = holding;
        lastSeq = holding[icd::hr::CmdSeq];
        cycleUs = opt.cyclePeriodUs == 2000 ? 2000.0 : 1000.0;
        buildImage();
    }

    bool openListener(QString *error)
    {
        listenFd = ::socket(AF_INET, SOCK_STREAM, 0);
        if (listenFd < 0) {
            if (error) *error = QStringLiteral("socket: %1").arg(QString::fromLocal8Bit(std::strerror(errno)));
            return false;
        }
        const int one = 1;
        ::setsockopt(listenFd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
        sockaddr_in addr{};
        addr.sin_family = AF_INET;
        addr.sin_port = htons(opt.port);
        if (::inet_pton(AF_INET, opt.bindAddress.toLatin1().constData(), &addr.sin_addr) != 1) {
            if (error) *error = QStringLiteral("bind address '%1' is not an IPv4 address").arg(opt.bindAddress);
            ::close(listenFd);
            listenFd = -1;
            return false;
        }
        if (::bind(listenFd, reinterpret_cast<sockaddr *>(&addr), sizeof addr) < 0
            || ::listen(listenFd, 16) < 0) {
            if (error) *error = QStringLiteral("bind/listen %1:%2: %3").arg(opt.bindAddress).arg(opt.port).arg(QString::fromLocal8Bit(std::strerror(errno)));
            ::close(listenFd);
            listenFd = -1;
            return false;
        }
        socklen_t len = sizeof addr;
        ::getsockname(listenFd, reinterpret_cast<sockaddr *>(&addr), &len);
        boundPort = ntohs(addr.sin_port);
        return true;
    }

    // ================================= server =================================
    void closeClient(int fd)
    {
        ::close(fd);
        clients.erase(std::remove(clients.begin(), clients.end(), fd), clients.end());
        connections = static_cast<int>(clients.size());
        if (fd == masterFd) {
            masterFd = -1;
            log(QStringLiteral("master connection closed: holding registers released"));
        }
    }

    void serverLoop()
    {
        std::vector<std::uint8_t> req(MODBUS_TCP_MAX_ADU_LENGTH);
        while (running) {
            if (dropRequested.exchange(false)) {
                log(QStringLiteral("dropping %1 connection(s)").arg(clients.size()));
                while (!clients.empty())
                    closeClient(clients.front());
            }
            fd_set rd;
            FD_ZERO(&rd);
            FD_SET(listenFd, &rd);
            int maxFd = listenFd;
            for (int fd : clients) {
                FD_SET(fd, &rd);
                maxFd = std::max(maxFd, fd);
            }
            timeval tv{0, 5000};
            const int n = ::select(maxFd + 1, &rd, nullptr, nullptr, &tv);
            if (n < 0) {
                if (errno == EINTR)
                    continue;
                qWarning().noquote() << "plc-sim: select:" << std::strerror(errno);
                break;
            }
            if (n == 0)
                continue;
            // Existing clients first, in accept order: a closing master is released before a
            // newly accepted connection's first write is looked at.
            const std::vector<int> ready = clients;
            for (int fd : ready) {
                if (!FD_ISSET(fd, &rd))
                    continue;
                modbus_set_socket(ctx, fd);
                const int rc = modbus_receive(ctx, req.data());
                if (rc == -1) {
                    if (errno == EMBBADCRC || errno == EMBBADDATA)
                        continue;
                    closeClient(fd);
                    continue;
                }
                if (rc == 0 || frozen)
                    continue;
                if (const int ms = latencyMs; ms > 0)
                    std::this_thread::sleep_for(std::chrono::milliseconds(ms));
                handle(fd, req.data(), rc);
            }
            if (FD_ISSET(listenFd, &rd)) {
                const int fd = ::accept(listenFd, nullptr, nullptr);
                if (fd >= 0) {
                    if (static_cast<int>(clients.size()) >= std::max(4, opt.maxConnections)) {
                        log(QStringLiteral("connection refused: %1 clients already").arg(clients.size()));
                        ::close(fd);
                    } else {
                        const int one = 1;
                        ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
                        clients.push_back(fd);
                        connections = static_cast<int>(clients.size());
                        log(QStringLiteral("client connected (%1 open)").arg(clients.size()));
                    }
                }
            }
        }
        while (!clients.empty())
            closeClient(clients.front());
    }

    void reply(const std::uint8_t *req, int len)
    {
        modbus_reply(ctx, req, len, mapping);
    }
    void exception(const std::uint8_t *req, int code)
    {
        modbus_reply_exception(ctx, req, static_cast<unsigned>(code));
    }

    void handle(int fd, const std::uint8_t *req, int len)
    {
        const int hl = modbus_get_header_length(ctx);
        if (len < hl + 5) {
            exception(req, MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
            return;
        }
        const int fc = req[hl];
        const int addr = (req[hl + 1] << 8) | req[hl + 2];
        const int word = (req[hl + 3] << 8) | req[hl + 4];
        switch (fc) {
        case MODBUS_FC_READ_HOLDING_REGISTERS: {
            if (word < 1 || word > MODBUS_MAX_READ_REGISTERS)
                return exception(req, MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
            if (addr + word > icd::kHoldingCount)
                return exception(req, MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS);
            {
                std::lock_guard lock(mutex);
                std::copy(holding.begin(), holding.end(), mapping->tab_registers);
            }
            return reply(req, len);
        }
        case MODBUS_FC_READ_INPUT_REGISTERS: {
            if (word < 1 || word > MODBUS_MAX_READ_REGISTERS)
                return exception(req, MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
            if (addr + word > icd::kInputCount)
                return exception(req, MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS);
            {
                std::lock_guard lock(mutex);
                const auto &src = stale ? staleCopy : image;
                std::copy(src.begin(), src.end(), mapping->tab_input_registers);
            }
            return reply(req, len);
        }
        case MODBUS_FC_WRITE_SINGLE_REGISTER: {
            if (addr >= icd::kHoldingCount)
                return exception(req, MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS);
            if (addr >= icd::hr::FirstInt32)
                return exception(req, MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS); // half an int32
            const std::uint16_t v = static_cast<std::uint16_t>(word);
            if (const int ex = write(fd, addr, &v, 1))
                return exception(req, ex);
            return reply(req, len);
        }
        case MODBUS_FC_WRITE_MULTIPLE_REGISTERS: {
            if (len < hl + 6)
                return exception(req, MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
            const int bytes = req[hl + 5];
            if (word < 1 || word > MODBUS_MAX_WRITE_REGISTERS || bytes != 2 * word || len < hl + 6 + bytes)
                return exception(req, MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
            if (addr + word > icd::kHoldingCount)
                return exception(req, MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS);
            const int end = addr + word; // exclusive
            const bool startsInside = addr > icd::hr::FirstInt32 && (addr - icd::hr::FirstInt32) % 2 == 1;
            const bool endsInside = end > icd::hr::FirstInt32 && (end - icd::hr::FirstInt32) % 2 == 1;
            if (startsInside || endsInside)
                return exception(req, MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS); // half an int32
            std::array<std::uint16_t, icd::kHoldingCount> values{};
            for (int i = 0; i < word; ++i)
                values[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>((req[hl + 6 + 2 * i] << 8) | req[hl + 7 + 2 * i]);
            if (const int ex = write(fd, addr, values.data(), word))
                return exception(req, ex);
            return reply(req, len);
        }
        default:
            return exception(req, MODBUS_EXCEPTION_ILLEGAL_FUNCTION);
        }
    }

    /// Checks the registers [from, to) of a candidate holding image. Returns an exception code.
    int validate(const std::array<std::uint16_t, icd::kHoldingCount> &h, int from, int to) const
    {
        auto in = [&](int a) { return a >= from && a < to; };
        if (in(icd::hr::Cmd) && (h[icd::hr::Cmd] & ~icd::cmd::ValidMask) != 0)
            return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
        if (in(icd::hr::WatchdogMs) && (h[icd::hr::WatchdogMs] < icd::kWatchdogMin || h[icd::hr::WatchdogMs] > icd::kWatchdogMax))
            return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
        if (in(icd::hr::AxisMask) && h[icd::hr::AxisMask] > 7)
            return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
        if (in(icd::hr::SyncMode) && h[icd::hr::SyncMode] > 1)
            return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
        if (in(icd::hr::Profile) && h[icd::hr::Profile] > 1)
            return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
        for (int r = icd::hr::Reserved7; r <= 9; ++r)
            if (in(r) && h[static_cast<std::size_t>(r)] != 0)
                return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
        for (std::size_t i = 0; i < 3; ++i) {
            const int o = static_cast<int>(2 * i);
            auto v = [&](int base) { return static_cast<std::int64_t>(icd::getI32(&h[static_cast<std::size_t>(base + o)])); };
            auto bad = [&](int base, std::int64_t lo, std::int64_t hi) { return in(base + o) && (v(base) < lo || v(base) > hi); };
            const PlcSimAxisLayout &L = opt.axes[i];
            if (bad(icd::hr::Vmax, icd::kVmaxMin, icd::kVmaxMax) || bad(icd::hr::Amax, icd::kAmaxMin, icd::kAmaxMax)
                || bad(icd::hr::Jmax, icd::kJmaxMin, icd::kJmaxMax) || bad(icd::hr::Ferror, icd::kFerrorMin, icd::kFerrorMax)
                || bad(icd::hr::SoftMin, L.travelMin, L.travelMax) || bad(icd::hr::SoftMax, L.travelMin, L.travelMax)
                || bad(icd::hr::HomeOffset, L.travelMin, L.travelMax))
                return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
            if ((in(icd::hr::SoftMin + o) || in(icd::hr::SoftMax + o)) && v(icd::hr::SoftMin) > v(icd::hr::SoftMax))
                return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
        }
        return 0;
    }

    /// Applies a validated write atomically and queues it for the motion task. Returns an
    /// exception code (0: done).
    int write(int fd, int addr, const std::uint16_t *values, int count)
    {
        const auto now = Clock::now();
        std::lock_guard lock(mutex);
        if (masterFd != fd) {
            const bool stale = masterFd >= 0
                && now - masterHbChange > std::chrono::milliseconds(holding[icd::hr::WatchdogMs]);
            if (masterFd >= 0 && !stale)
                return MODBUS_EXCEPTION_SLAVE_OR_SERVER_BUSY;
            log(masterFd >= 0 ? QStringLiteral("master heartbeat stale: a new master takes over")
                              : QStringLiteral("new master"));
            masterFd = fd;
            masterHbChange = now;
        }
        std::array<std::uint16_t, icd::kHoldingCount> next = holding;
        std::copy(values, values + count, next.begin() + addr);
        if (const int ex = validate(next, addr, addr + count))
            return ex;
        if (addr <= icd::hr::WatchdogMs && addr + count > icd::hr::WatchdogMs
            && next[icd::hr::WatchdogMs] != holding[icd::hr::WatchdogMs] && powered)
            return MODBUS_EXCEPTION_SLAVE_OR_SERVER_BUSY;
        if (next[icd::hr::Heartbeat] != holding[icd::hr::Heartbeat])
            masterHbChange = now;
        for (int b = 0; b < 16; ++b)
            if ((next[icd::hr::Cmd] & (1u << b)) && !(holding[icd::hr::Cmd] & (1u << b)))
                cmdBitSetAt[static_cast<std::size_t>(b)] = now;
        if (!std::equal(next.begin() + icd::hr::Target, next.begin() + icd::hr::Target + 6, holding.begin() + icd::hr::Target))
            targetsChangedAt = now;
        holding = next;
        events.push_back({next, addr == icd::hr::Cmd});
        return 0;
    }

    // ================================= motion task =================================
    core::AxisLimits liveLimits(std::size_t i) const
    {
        const int o = static_cast<int>(2 * i);
        return {static_cast<double>(icd::getI32(&applied[static_cast<std::size_t>(icd::hr::Vmax + o)])),
                static_cast<double>(icd::getI32(&applied[static_cast<std::size_t>(icd::hr::Amax + o)])),
                static_cast<double>(icd::getI32(&applied[static_cast<std::size_t>(icd::hr::Jmax + o)]))};
    }
    std::int32_t reg32(int base, std::size_t i) const
    {
        return icd::getI32(&applied[static_cast<std::size_t>(base) + 2 * i]);
    }

    void updateSensors(std::size_t i)
    {
        Axis &a = axes[i];
        const PlcSimAxisLayout &L = opt.axes[i];
        // The home cam is the physical reference; the limit switches are checked in the travel
        // frame, the same frame a homing gives the encoder (see Axis::travelFrame).
        a.sensor = a.sensorStuck
                || (a.phys <= L.homeSensorEdge && a.phys >= static_cast<double>(L.homeSensorEdge) - L.homeSensorWidth);
        const double travel = a.phys + a.travelFrame;
        a.limit[0] = a.limitForced[0] || travel < static_cast<double>(L.travelMin) - L.limitMargin;
        a.limit[1] = a.limitForced[1] || travel > static_cast<double>(L.travelMax) + L.limitMargin;
    }

    bool axisBusy(std::size_t i) const
    {
        const Axis &a = axes[i];
        if (mode == Mode::Homing && (homeMask & (1u << i)) && a.home != HomePhase::Done)
            return true;
        if (mode == Mode::Move && (moveMask & (1u << i)) && simT - moveStart < move.duration)
            return true;
        return a.spVel != 0.0;
    }
    bool anyBusy() const { return axisBusy(0) || axisBusy(1) || axisBusy(2); }

    void raiseFault(icd::FaultCode code, std::uint16_t axesMask)
    {
        const auto raw = static_cast<std::uint16_t>(code);
        const bool fresh = !faultActive;
        if (fresh) {
            faultActive = true;
            faultCode = raw;
            axisFault = axesMask;
        } else if (code == icd::FaultCode::EmergencyStop) {
            faultCode = raw; // 5 overrides
        }
        if (!(faultCauses & faultBit(code)) || fresh)
            log(QStringLiteral("FAULT %1 (%2) axes 0x%3").arg(raw).arg(icd::describe(code)).arg(axesMask, 0, 16));
        faultCauses |= faultBit(code);
        if (code == icd::FaultCode::Watchdog)
            watchdogFlag = true;
        if (code == icd::FaultCode::EmergencyStop) {
            estopFlag = true;
            decelFactor = 3.0;
        }
        if (code == icd::FaultCode::HardLimit || code == icd::FaultCode::DriveFault || code == icd::FaultCode::EncoderLoss)
            for (std::size_t i = 0; i < 3; ++i)
                if (axesMask & (1u << i))
                    axes[i].homed = false;
        enableArmed = false;
        streamActive = false;
        if (powered)
            powerDown = true;
        beginStopping(code == icd::FaultCode::EmergencyStop ? 3.0 : std::max(1.0, decelFactor));
    }

    void beginStopping(double factor)
    {
        if (mode == Mode::Homing)
            for (Axis &a : axes)
                a.home = HomePhase::Done;
        mode = Mode::Stopping;
        decelFactor = factor;
    }

    void applyLevels(std::uint16_t cmd)
    {
        estopLevel = (cmd & icd::cmd::Estop) != 0;
        if (estopLevel)
            raiseFault(icd::FaultCode::EmergencyStop, 0);
        const bool stop = (cmd & icd::cmd::Stop) != 0;
        if (stop && !stopLevel)
            log(QStringLiteral("STOP"));
        stopLevel = stop;
        if (stopLevel && (mode == Mode::Move || mode == Mode::Homing || mode == Mode::Stream)) {
            streamActive = false;
            beginStopping(std::max(1.0, decelFactor));
        }
        if (!(cmd & icd::cmd::Enable) && enableArmed) {
            log(QStringLiteral("ENABLE cleared: decelerate, brakes, power off"));
            enableArmed = false;
            streamActive = false;
            powerDown = true;
            beginStopping(std::max(1.0, decelFactor));
        }
        if (!(cmd & icd::cmd::Stream) && streamActive) {
            streamActive = false;
            beginStopping(std::max(1.0, decelFactor));
        }
    }

    bool faultCauseGone() const
    {
        if ((faultCauses & faultBit(icd::FaultCode::EmergencyStop)) && estopLevel)
            return false;
        for (std::size_t i = 0; i < 3; ++i) {
            if ((faultCauses & faultBit(icd::FaultCode::DriveFault)) && axes[i].driveFault)
                return false;
            if ((faultCauses & faultBit(icd::FaultCode::EncoderLoss)) && axes[i].encoderLost)
                return false;
        }
        return true;
    }

    icd::CmdResult evaluate(std::uint16_t cmd)
    {
        using R = icd::CmdResult;
        if (cmd & icd::cmd::Reset) {
            if (faultActive && !faultCauseGone())
                return R::InFault;
            if (faultActive)
                log(QStringLiteral("RESET: fault %1 cleared").arg(faultCode));
            faultActive = false;
            faultCode = axisFault = faultCauses = 0;
            watchdogFlag = estopFlag = limitClamp = false;
            if (!powered)
                decelFactor = 1.0;
            return R::Accepted;
        }
        const bool home = cmd & icd::cmd::Home;
        const bool mv = cmd & icd::cmd::Move;
        const bool armEnable = (cmd & icd::cmd::Enable) && !enableArmed;
        const bool armStream = (cmd & icd::cmd::Stream) && !streamActive;
        const std::uint16_t mask = applied[icd::hr::AxisMask];
        if ((home && mv) || ((home || mv) && armStream) || ((home || mv) && mask == 0))
            return R::InvalidCombination;
        if (!home && !mv && !armEnable && !armStream)
            return R::Accepted;
        if (faultActive)
            return R::InFault;
        const bool enabledAfter = (enableArmed && powered) || armEnable;
        if ((home || mv || armStream) && (!enabledAfter || stopLevel))
            return R::NotEnabled;
        const bool busy = anyBusy() || mode == Mode::Homing || mode == Mode::Move;
        if ((home || mv) && (busy || streamActive))
            return R::Busy;
        if (armStream && busy)
            return R::Busy;
        std::array<double, 3> target{};
        for (std::size_t i = 0; i < 3; ++i)
            target[i] = reg32(icd::hr::Target, i);
        if (mv) {
            for (std::size_t i = 0; i < 3; ++i)
                if ((mask & (1u << i)) && !axes[i].homed)
                    return R::NotHomed;
            for (std::size_t i = 0; i < 3; ++i)
                if ((mask & (1u << i)) && !noSoftLimits
                    && ((!noSoftMin && target[i] < reg32(icd::hr::SoftMin, i)) || target[i] > reg32(icd::hr::SoftMax, i)))
                    return R::OutOfRange;
        }
        if (armStream) {
            bool anyHomed = false;
            for (std::size_t i = 0; i < 3; ++i) {
                if (!axes[i].homed)
                    continue;
                anyHomed = true;
                if (std::abs(target[i] - axes[i].sp) > static_cast<double>(icd::kStreamEngageMax))
                    return R::OutOfRange;
            }
            if (!anyHomed)
                return R::NotHomed;
        }
        core::MultiAxisMove plan;
        std::array<core::AxisLimits, 3> limits{liveLimits(0), liveLimits(1), liveLimits(2)};
        if (mv) {
            const std::array<double, 3> start{axes[0].sp, axes[1].sp, axes[2].sp};
            const auto kind = applied[icd::hr::Profile] ? core::ProfileKind::SCurve : core::ProfileKind::Trapezoidal;
            if (core::MultiAxisMove::plan(start, target, limits, static_cast<std::uint8_t>(mask), kind,
                                          applied[icd::hr::SyncMode] == 1, plan) != core::PlanStatus::Ok)
                return R::InvalidCombination;
        }
        // Accepted: apply.
        if (armEnable) {
            enableArmed = true;
            powered = true;
            powerDown = false;
            armT = simT;
            lastHbChangeT = simT;
            log(QStringLiteral("ENABLE armed: brakes released, drives powered"));
        }
        if (home) {
            homeMask = static_cast<std::uint8_t>(mask);
            latchedLimits = limits;
            lastMoveValid = false;
            for (std::size_t i = 0; i < 3; ++i) {
                if (!(mask & (1u << i)))
                    continue;
                Axis &a = axes[i];
                latchedHomeOffset[i] = reg32(icd::hr::HomeOffset, i);
                a.homed = false;
                a.home = (a.sensor || a.limit[0]) ? HomePhase::BackOff : HomePhase::Search;
                a.prevSensor = a.sensor;
            }
            mode = Mode::Homing;
            log(QStringLiteral("HOME mask %1").arg(mask));
        }
        if (mv) {
            move = plan;
            moveStart = simT;
            moveMask = static_cast<std::uint8_t>(mask);
            moveTarget = target;
            lastMoveValid = true;
            mode = Mode::Move;
            log(QStringLiteral("MOVE mask %1 to %2 %3 %4, %5 s").arg(mask).arg(target[0]).arg(target[1]).arg(target[2]).arg(plan.duration));
        }
        if (armStream) {
            streamActive = true;
            mode = Mode::Stream;
            log(QStringLiteral("STREAM engaged"));
        }
        return R::Accepted;
    }

    void processEvent(const WriteEvent &ev)
    {
        applied = ev.holding;
        if (ev.wroteCmd)
            applyLevels(applied[icd::hr::Cmd]);
        const std::uint16_t seq = applied[icd::hr::CmdSeq];
        if (seq != lastSeq) {
            lastSeq = seq;
            cmdResult = static_cast<std::uint16_t>(evaluate(applied[icd::hr::Cmd]));
            cmdAck = seq;
        }
    }

    /// Ramps the setpoint velocity of axis i towards `vTarget` with acceleration `a`.
    static void rampVelocity(Axis &x, double vTarget, double a, double dt)
    {
        const double v0 = x.spVel;
        const double dv = vTarget - v0;
        const double step = a * dt;
        const double v1 = std::abs(dv) <= step ? vTarget : v0 + std::copysign(step, dv);
        x.spAcc = dt > 0 ? (v1 - v0) / dt : 0.0;
        x.spVel = v1;
        x.sp += 0.5 * (v0 + v1) * dt;
    }

    void stepMotion(double dt)
    {
        if (!powered) {
            for (Axis &a : axes) {
                a.sp = a.encoder;
                a.spVel = a.spAcc = 0.0;
                a.home = HomePhase::Done;
            }
            if (mode != Mode::Idle)
                mode = Mode::Idle;
            return;
        }
        switch (mode) {
        case Mode::Idle:
            for (Axis &a : axes)
                a.spVel = a.spAcc = 0.0;
            break;
        case Mode::Stopping: {
            bool still = true;
            for (std::size_t i = 0; i < 3; ++i) {
                rampVelocity(axes[i], 0.0, liveLimits(i).maxAcceleration * decelFactor, dt);
                still = still && axes[i].spVel == 0.0;
            }
            if (still) {
                for (Axis &a : axes)
                    a.spAcc = 0.0;
                mode = Mode::Idle;
            }
            break;
        }
        case Mode::Move: {
            const double t = simT - moveStart;
            const auto s = move.sample(t);
            for (std::size_t i = 0; i < 3; ++i) {
                if (!(moveMask & (1u << i))) {
                    axes[i].spVel = axes[i].spAcc = 0.0;
                    continue;
                }
                axes[i].sp = s[i].position;
                axes[i].spVel = s[i].velocity;
                axes[i].spAcc = s[i].acceleration;
            }
            if (t >= move.duration) {
                for (std::size_t i = 0; i < 3; ++i)
                    if (moveMask & (1u << i)) {
                        axes[i].sp = moveTarget[i];
                        axes[i].spVel = axes[i].spAcc = 0.0;
                    }
                mode = Mode::Idle;
            }
            break;
        }
        case Mode::Homing: {
            bool allDone = true;
            for (std::size_t i = 0; i < 3; ++i) {
                Axis &a = axes[i];
                const double v = 0.1 * latchedLimits[i].maxVelocity;
                const double acc = latchedLimits[i].maxAcceleration;
                switch (a.home) {
                case HomePhase::Done:
                    a.spVel = a.spAcc = 0.0;
                    break;
                case HomePhase::BackOff:
                    rampVelocity(a, +v, acc, dt);
                    break;
                case HomePhase::Search:
                    rampVelocity(a, -v, acc, dt);
                    break;
                case HomePhase::Decel:
                    rampVelocity(a, 0.0, acc, dt);
                    if (a.spVel == 0.0) {
                        a.spAcc = 0.0;
                        a.home = HomePhase::Done;
                        a.homed = true;
                        log(QStringLiteral("axis q%1 homed").arg(i + 1));
                    }
                    break;
                }
                allDone = allDone && a.home == HomePhase::Done;
            }
            if (allDone)
                mode = Mode::Idle;
            break;
        }
        case Mode::Stream:
            for (std::size_t i = 0; i < 3; ++i) {
                Axis &a = axes[i];
                if (!a.homed) {
                    a.spVel = a.spAcc = 0.0;
                    continue;
                }
                double target = reg32(icd::hr::Target, i);
                const double lo = reg32(icd::hr::SoftMin, i), hi = reg32(icd::hr::SoftMax, i);
                if (target < lo || target > hi) {
                    target = std::clamp(target, lo, hi);
                    if (!limitClamp)
                        log(QStringLiteral("LIMIT_CLAMP: q%1 streamed target clamped").arg(i + 1));
                    limitClamp = true;
                }
                const core::StreamState s = core::streamStep({a.sp, a.spVel, a.spAcc}, target, liveLimits(i), dt);
                a.sp = s.position;
                a.spVel = s.velocity;
                a.spAcc = s.acceleration;
            }
            break;
        }
    }

    void stepPlant(double dt)
    {
        const double alpha = opt.plantLagS > 0 ? 1.0 - std::exp(-dt / opt.plantLagS) : 1.0;
        for (std::size_t i = 0; i < 3; ++i) {
            Axis &a = axes[i];
            const double before = a.phys;
            if (powered && !a.driveFault)
                a.phys += ((a.sp - a.encOffset) - a.phys) * alpha;
            a.physVel = dt > 0 ? (a.phys - before) / dt : 0.0;
            updateSensors(i);
            // Homing: the sensor's rising edge while searching negative sets the position.
            if (mode == Mode::Homing && a.home == HomePhase::BackOff && !a.sensor && !a.limit[0]) {
                a.home = HomePhase::Search;
            } else if (mode == Mode::Homing && a.home == HomePhase::Search && a.sensor && !a.prevSensor) {
                // The encoder is latched at the edge itself (touch-probe capture): at that
                // instant encoder and setpoint read HOME_OFFSET. Shifting both by the same amount
                // keeps the drive command continuous. The travel and its limit switches move into
                // the same frame at the same instant: SOFT_MIN/SOFT_MAX (checked against the travel
                // in axis coordinates) then never lie beyond a switch. At the edge the axis is at
                // HOME_OFFSET, within the travel, so no switch changes state here.
                const double frame = latchedHomeOffset[i] - static_cast<double>(opt.axes[i].homeSensorEdge);
                const double shift = frame - a.encOffset;
                a.encOffset += shift;
                a.sp += shift;
                a.travelFrame = frame;
                updateSensors(i);
                a.home = HomePhase::Decel;
            }
            a.prevSensor = a.sensor;
            if (!a.encoderLost) {
                const double dist = a.distOffset + a.distAmp * std::sin(2.0 * std::numbers::pi * a.distHz * simT);
                a.encoder = std::round(a.phys + a.encOffset + dist);
            }
        }
    }

    void checkFaults()
    {
        for (std::size_t i = 0; i < 3; ++i) {
            Axis &a = axes[i];
            const auto bit = static_cast<std::uint16_t>(1u << i);
            for (int s = 0; s < 2; ++s) {
                if (a.limit[static_cast<std::size_t>(s)] && !a.prevLimit[static_cast<std::size_t>(s)])
                    raiseFault(icd::FaultCode::HardLimit, bit);
                a.prevLimit[static_cast<std::size_t>(s)] = a.limit[static_cast<std::size_t>(s)];
            }
            if (a.driveFault && !(faultCauses & faultBit(icd::FaultCode::DriveFault)))
                raiseFault(icd::FaultCode::DriveFault, bit);
            if (a.encoderLost && !(faultCauses & faultBit(icd::FaultCode::EncoderLoss)))
                raiseFault(icd::FaultCode::EncoderLoss, bit);
        }
        if (powered) {
            for (std::size_t i = 0; i < 3; ++i) {
                const Axis &a = axes[i];
                if (a.encoderLost)
                    continue;
                if (std::abs(a.sp - a.encoder) > reg32(icd::hr::Ferror, i)
                    && !(faultCauses & faultBit(icd::FaultCode::FollowingError)))
                    raiseFault(icd::FaultCode::FollowingError, static_cast<std::uint16_t>(1u << i));
            }
        }
        const std::uint16_t hb = applied[icd::hr::Heartbeat];
        if (hb != lastHeartbeat) {
            lastHeartbeat = hb;
            lastHbChangeT = simT;
        }
        if (powered && enableArmed && !noWatchdog
            && (simT - std::max(lastHbChangeT, armT)) * 1000.0 > applied[icd::hr::WatchdogMs])
            raiseFault(icd::FaultCode::Watchdog, 0);
    }

    void finishPowerDown()
    {
        if (powered && powerDown && mode == Mode::Idle) {
            bool still = true;
            for (const Axis &a : axes)
                still = still && a.spVel == 0.0;
            if (still) {
                powered = false;
                powerDown = false;
                log(QStringLiteral("standstill: brakes engaged, power removed"));
            }
        }
        if (!powered && !faultActive)
            decelFactor = 1.0;
    }

    void buildImage()
    {
        std::array<std::uint16_t, icd::kInputCount> r{};
        std::uint16_t st = 0;
        bool allHomed = true;
        std::uint16_t homedMask = 0, limits = 0, sensors = 0, busyMask = 0;
        for (std::size_t i = 0; i < 3; ++i) {
            const Axis &a = axes[i];
            if (a.homed)
                homedMask |= static_cast<std::uint16_t>(1u << i);
            allHomed = allHomed && a.homed;
            if (a.limit[0]) limits |= static_cast<std::uint16_t>(1u << (2 * i));
            if (a.limit[1]) limits |= static_cast<std::uint16_t>(1u << (2 * i + 1));
            if (a.sensor) sensors |= static_cast<std::uint16_t>(1u << i);
            if (axisBusy(i)) busyMask |= static_cast<std::uint16_t>(1u << i);
        }
        const bool busy = busyMask != 0;
        bool inPos = lastMoveValid && !busy && !streamActive && !faultActive;
        if (inPos)
            for (std::size_t i = 0; i < 3; ++i)
                if (moveMask & (1u << i))
                    inPos = inPos && std::abs(axes[i].encoder - moveTarget[i]) <= icd::kInPositionWindow
                        && axes[i].spVel == 0.0;
        if (powered) st |= icd::status::Enabled;
        if (allHomed) st |= icd::status::Homed;
        if (busy) st |= icd::status::Busy;
        if (inPos) st |= icd::status::InPosition;
        if (faultActive) st |= icd::status::Fault;
        if (estopFlag) st |= icd::status::Estop;
        if (watchdogFlag) st |= icd::status::Watchdog;
        if (streamActive) st |= icd::status::Streaming;
        if (mode == Mode::Homing) st |= icd::status::Homing;
        if (limitClamp) st |= icd::status::LimitClamp;
        if (!powered) st |= icd::status::Brakes;
        r[icd::ir::Status] = st;
        r[icd::ir::FaultCode] = faultCode;
        r[icd::ir::HeartbeatEcho] = applied[icd::hr::Heartbeat];
        r[icd::ir::AxisHomed] = homedMask;
        r[icd::ir::LimitSwitch] = limits;
        r[icd::ir::HomeSensor] = sensors;
        r[icd::ir::AxisBusy] = busyMask;
        r[icd::ir::AxisFault] = axisFault;
        icd::putU32(&r[icd::ir::PlcTimeMs], static_cast<std::uint32_t>(static_cast<std::uint64_t>(simT * 1000.0)));
        for (std::size_t i = 0; i < 3; ++i) {
            const Axis &a = axes[i];
            icd::putI32(&r[icd::ir::ActualPos + 2 * i], clampI32(a.encoder));
            icd::putI32(&r[icd::ir::ActualVel + 2 * i], clampI32(a.encoderLost ? 0.0 : a.physVel));
            icd::putI32(&r[icd::ir::SetpointPos + 2 * i], clampI32(a.sp));
            icd::putI32(&r[icd::ir::SetpointVel + 2 * i], clampI32(a.spVel));
            icd::putI32(&r[icd::ir::SetpointAcc + 2 * i], clampI32(a.spAcc));
        }
        r[icd::ir::PlcCycleUs] = static_cast<std::uint16_t>(std::clamp(cycleUs, 0.0, 65535.0));
        r[icd::ir::IcdVersion] = opt.icdVersion;
        r[icd::ir::CmdAck] = cmdAck;
        r[icd::ir::CmdResult] = cmdResult;
        image = r; // caller holds the mutex (or runs before the threads start)
    }

    void motionLoop()
    {
        const auto period = std::chrono::microseconds(opt.cyclePeriodUs == 2000 ? 2000 : 1000);
        const auto t0 = Clock::now();
        auto deadline = t0;
        auto prev = t0;
        while (running) {
            deadline += period;
            std::this_thread::sleep_until(deadline);
            const auto now = Clock::now();
            if (now - deadline > 50 * period)
                deadline = now; // fell far behind (machine suspended): do not burst
            const double dt = std::min(std::chrono::duration<double>(now - prev).count(), 0.02);
            // Measured period, smoothed over ~20 cycles (a late wake-up is followed by a short one).
            cycleUs += 0.05 * (std::chrono::duration<double, std::micro>(now - prev).count() - cycleUs);
            prev = now;
            std::lock_guard lock(mutex);
            simT = std::chrono::duration<double>(now - t0).count();
            while (!events.empty()) {
                processEvent(events.front());
                events.pop_front();
            }
            stepMotion(dt);
            stepPlant(dt);
            checkFaults();
            finishPowerDown();
            buildImage();
            ++cycleCount;
        }
    }
};

PlcSimulator::PlcSimulator(PlcSimOptions options) : d(std::make_unique<Impl>(std::move(options))) {}

PlcSimulator::~PlcSimulator()
{
    stop();
}

bool PlcSimulator::start(QString *error)
{
    if (d->running)
        return true;
    if (!d->openListener(error))
        return false;
    d->ctx = modbus_new_tcp(nullptr, 0);
    d->mapping = modbus_mapping_new_start_address(0, 0, 0, 0, 0, icd::kHoldingCount, 0, icd::kInputCount);
    if (!d->ctx || !d->mapping) {
        if (error) *error = QStringLiteral("libmodbus: %1").arg(QString::fromLocal8Bit(modbus_strerror(errno)));
        ::close(d->listenFd);
        d->listenFd = -1;
        return false;
    }
    modbus_set_slave(d->ctx, icd::kUnitId);
    d->initState();
    d->running = true;
    // The simulator stands for a PLC with a CPU of its own: where permitted its threads run
    // SCHED_FIFO below the console's loop and link, so that the console's other load (camera,
    // recording, GUI) on the same cores does not freeze the simulated PLC.
    d->motionThread = std::thread([this] {
        (void)makeThreadRealtime(kSimulatedPlcPriority);
        d->motionLoop();
    });
    d->serverThread = std::thread([this] {
        (void)makeThreadRealtime(kSimulatedPlcPriority);
        d->serverLoop();
    });
    d->log(QStringLiteral("listening on %1:%2 (ICD_VERSION %3)").arg(d->opt.bindAddress).arg(d->boundPort).arg(d->opt.icdVersion));
    return true;
}

void PlcSimulator::stop()
{
    if (!d->running.exchange(false))
        return;
    if (d->serverThread.joinable())
        d->serverThread.join();
    if (d->motionThread.joinable())
        d->motionThread.join();
    if (d->listenFd >= 0)
        ::close(d->listenFd);
    d->listenFd = -1;
    if (d->mapping)
        modbus_mapping_free(d->mapping);
    d->mapping = nullptr;
    if (d->ctx) {
        modbus_set_socket(d->ctx, -1);
        modbus_free(d->ctx);
    }
    d->ctx = nullptr;
}

bool PlcSimulator::isRunning() const { return d->running; }
std::uint16_t PlcSimulator::port() const { return d->boundPort; }

void PlcSimulator::setFault(PlcSimFault fault, int axis, bool active)
{
    if (axis < 0 || axis > 2)
        return;
    std::lock_guard lock(d->mutex);
    Axis &a = d->axes[static_cast<std::size_t>(axis)];
    switch (fault) {
    case PlcSimFault::DriveFault: a.driveFault = active; break;
    case PlcSimFault::LimitNegative: a.limitForced[0] = active; break;
    case PlcSimFault::LimitPositive: a.limitForced[1] = active; break;
    case PlcSimFault::EncoderLoss: a.encoderLost = active; break;
    case PlcSimFault::HomeSensorStuck:
        a.sensorStuck = active;
        d->updateSensors(static_cast<std::size_t>(axis));
        a.prevSensor = a.sensor; // a stuck sensor has no edge to find
        break;
    }
    d->log(QStringLiteral("injected fault %1 on q%2: %3").arg(static_cast<int>(fault)).arg(axis + 1).arg(active ? "on" : "off"));
}

void PlcSimulator::setEncoderDisturbance(int axis, double offsetUnits, double amplitudeUnits, double frequencyHz)
{
    if (axis < 0 || axis > 2)
        return;
    std::lock_guard lock(d->mutex);
    Axis &a = d->axes[static_cast<std::size_t>(axis)];
    a.distOffset = std::isfinite(offsetUnits) ? offsetUnits : 0.0;
    a.distAmp = std::isfinite(amplitudeUnits) ? amplitudeUnits : 0.0;
    a.distHz = std::isfinite(frequencyHz) ? frequencyHz : 0.0;
}

void PlcSimulator::setFrozen(bool frozen)
{
    d->frozen = frozen;
    d->log(frozen ? QStringLiteral("frozen: no answers") : QStringLiteral("answering again"));
}

void PlcSimulator::setStaleImage(bool stale)
{
    std::lock_guard lock(d->mutex);
    if (stale && !d->stale)
        d->staleCopy = d->image;
    d->stale = stale;
}

void PlcSimulator::setDefect(PlcSimDefect defect, bool active)
{
    std::lock_guard lock(d->mutex);
    switch (defect) {
    case PlcSimDefect::NoWatchdog: d->noWatchdog = active; break;
    case PlcSimDefect::NoSoftLimits: d->noSoftLimits = active; break;
    case PlcSimDefect::NoSoftMin: d->noSoftMin = active; break;
    }
}

void PlcSimulator::dropConnections() { d->dropRequested = true; }
void PlcSimulator::setLatencyMs(int ms) { d->latencyMs = std::max(0, ms); }

std::array<std::uint16_t, icd::kInputCount> PlcSimulator::inputImage() const
{
    std::lock_guard lock(d->mutex);
    return d->image;
}

Clock::time_point PlcSimulator::commandBitSetAt(int bit) const
{
    std::lock_guard lock(d->mutex);
    return bit >= 0 && bit < 16 ? d->cmdBitSetAt[static_cast<std::size_t>(bit)] : Clock::time_point{};
}

Clock::time_point PlcSimulator::targetsChangedAt() const
{
    std::lock_guard lock(d->mutex);
    return d->targetsChangedAt;
}

std::array<std::uint16_t, icd::kHoldingCount> PlcSimulator::holdingRegisters() const
{
    std::lock_guard lock(d->mutex);
    return d->holding;
}

std::array<double, 3> PlcSimulator::physicalPosition() const
{
    std::lock_guard lock(d->mutex);
    return {d->axes[0].phys, d->axes[1].phys, d->axes[2].phys};
}

int PlcSimulator::connectionCount() const { return d->connections; }
std::uint64_t PlcSimulator::cycles() const { return d->cycleCount; }

} // namespace sc::drivers
