// PlcClient: one libmodbus TCP context on one worker thread, absolute-deadline cycle.
#include "sc/drivers/plc_client.h"

#include "sc/core/stats.h"
#include "sc/drivers/realtime.h"

#include <modbus.h>

#include <QDebug>

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

namespace sc::drivers {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

namespace {

constexpr std::size_t kMaxQueuedCommands = 32;
constexpr auto kCommandAckTimeout = 1000ms;
constexpr auto kPlcTimeFrozenLimit = 100ms;
constexpr int kPlcTimeFrozenMinReads = 3; ///< answered reads that must repeat PLC_TIME_MS
constexpr int kMaxResponseTimeoutMs = 100;
constexpr std::size_t kStatsWindow = 1024;
constexpr std::size_t kHeartbeatRing = 4096;
constexpr std::uint32_t kParameterIdBase = 0x10000;

double msBetween(Clock::time_point a, Clock::time_point b)
{
    return std::chrono::duration<double, std::milli>(b - a).count();
}

/// Modbus exception code carried by errno after a failed libmodbus call, or 0.
int exceptionFromErrno(int err)
{
    const int code = err - MODBUS_ENOBASE;
    return (code >= 1 && code <= 11) ? code : 0;
}

QString errnoText(int err, int timeoutMs)
{
    if (err == ETIMEDOUT)
        return QStringLiteral("no answer within %1 ms").arg(timeoutMs);
    if (err == ECONNRESET || err == EPIPE)
        return QStringLiteral("connection closed by the PLC (%1)").arg(QString::fromLocal8Bit(modbus_strerror(err)));
    if (const int ex = exceptionFromErrno(err))
        return icd::describe(static_cast<icd::ModbusException>(ex));
    return QString::fromLocal8Bit(modbus_strerror(err));
}

struct Window {
    std::vector<double> values;
    std::size_t next = 0;
    void add(double x)
    {
        if (values.size() < kStatsWindow)
            values.push_back(x);
        else
            values[next] = x;
        next = (next + 1) % kStatsWindow;
    }
};

} // namespace

QString describe(PlcLinkState state)
{
    switch (state) {
    case PlcLinkState::Stopped: return QStringLiteral("stopped");
    case PlcLinkState::Connecting: return QStringLiteral("connecting");
    case PlcLinkState::Connected: return QStringLiteral("connected");
    case PlcLinkState::Lost: return QStringLiteral("lost");
    }
    return QStringLiteral("?");
}

QString PlcError::describe() const
{
    QString text;
    switch (kind) {
    case PlcErrorKind::None: text = QStringLiteral("ok"); break;
    case PlcErrorKind::InvalidArgument: text = QStringLiteral("refused before sending: invalid value"); break;
    case PlcErrorKind::NotConnected: text = QStringLiteral("not connected to the PLC"); break;
    case PlcErrorKind::VersionMismatch: text = QStringLiteral("the PLC's ICD_VERSION is not 1: the console refuses to drive it"); break;
    case PlcErrorKind::QueueFull: text = QStringLiteral("too many commands waiting"); break;
    case PlcErrorKind::ModbusException: text = icd::describe(static_cast<icd::ModbusException>(code)); break;
    case PlcErrorKind::CommandRefused:
        text = QStringLiteral("command %1 (CMD_RESULT %2)").arg(icd::describe(static_cast<icd::CmdResult>(code))).arg(code);
        break;
    case PlcErrorKind::PlcFault:
        text = QStringLiteral("PLC fault %1: %2").arg(code).arg(icd::describe(static_cast<icd::FaultCode>(code)));
        break;
    case PlcErrorKind::Timeout: text = QStringLiteral("no CMD_ACK from the PLC in time"); break;
    case PlcErrorKind::LinkLost: text = QStringLiteral("link to the PLC lost before confirmation"); break;
    case PlcErrorKind::VerifyFailed: text = QStringLiteral("parameter read-back differs from what was written"); break;
    }
    if (!detail.isEmpty())
        text += QStringLiteral(": ") + detail;
    return text;
}

QString PlcSnapshot::describeFault() const
{
    return icd::describe(static_cast<icd::FaultCode>(faultCode));
}

PlcSnapshot PlcSnapshot::decode(const std::array<std::uint16_t, icd::kInputCount> &r)
{
    PlcSnapshot s;
    s.raw = r;
    s.status = r[icd::ir::Status];
    auto bit = [&](std::uint16_t m) { return (s.status & m) != 0; };
    s.enabled = bit(icd::status::Enabled);
    s.homed = bit(icd::status::Homed);
    s.busy = bit(icd::status::Busy);
    s.inPosition = bit(icd::status::InPosition);
    s.fault = bit(icd::status::Fault);
    s.estop = bit(icd::status::Estop);
    s.watchdog = bit(icd::status::Watchdog);
    s.streaming = bit(icd::status::Streaming);
    s.homing = bit(icd::status::Homing);
    s.limitClamp = bit(icd::status::LimitClamp);
    s.brakes = bit(icd::status::Brakes);
    s.faultCode = r[icd::ir::FaultCode];
    s.heartbeatEcho = r[icd::ir::HeartbeatEcho];
    s.axisHomed = static_cast<std::uint8_t>(r[icd::ir::AxisHomed] & 0x7);
    s.limitSwitch = static_cast<std::uint8_t>(r[icd::ir::LimitSwitch] & 0x3F);
    s.homeSensor = static_cast<std::uint8_t>(r[icd::ir::HomeSensor] & 0x7);
    s.axisBusy = static_cast<std::uint8_t>(r[icd::ir::AxisBusy] & 0x7);
    s.axisFault = static_cast<std::uint8_t>(r[icd::ir::AxisFault] & 0x7);
    s.plcTimeMs = icd::getU32(&r[icd::ir::PlcTimeMs]);
    for (int i = 0; i < 3; ++i) {
        const auto at = [&](int base) { return unitsToSi(icd::getI32(&r[static_cast<std::size_t>(base + 2 * i)])); };
        s.actualPosition[i] = at(icd::ir::ActualPos);
        s.actualVelocity[i] = at(icd::ir::ActualVel);
        s.setpointPosition[i] = at(icd::ir::SetpointPos);
        s.setpointVelocity[i] = at(icd::ir::SetpointVel);
        s.setpointAcceleration[i] = at(icd::ir::SetpointAcc);
    }
    s.plcCycleUs = r[icd::ir::PlcCycleUs];
    s.icdVersion = r[icd::ir::IcdVersion];
    s.cmdAck = r[icd::ir::CmdAck];
    s.cmdResult = r[icd::ir::CmdResult];
    return s;
}

// ---------------------------------------------------------------------------------------------

struct PlcClient::Impl {
    struct Command {
        std::uint16_t seq = 0;
        std::uint16_t bits = 0; ///< HOME / MOVE / RESET / ENABLE / STREAM carried once
        bool hasTargets = false;
        std::array<std::int32_t, 3> targets{};
        std::uint16_t mask = 0, sync = 0, profile = 0;
        bool setsAxisFields = false;
    };
    struct ParameterRequest {
        std::uint32_t id = 0;
        PlcParameterImage image;
    };

    PlcClient *q;
    PlcSettings settings;
    core::RobotParams robot;
    int responseTimeoutMs = kMaxResponseTimeoutMs;

    // Parameters: desired (written at every connect) and the request queue.
    mutable std::mutex paramMutex;
    PlcParameterImage paramImage;
    bool paramsValid = false;
    std::deque<ParameterRequest> paramQueue;
    std::uint32_t nextParamId = kParameterIdBase;

    // Commands.
    std::mutex cmdMutex;
    std::deque<Command> queue;
    std::uint16_t nextSeq = 0;
    bool acceptCommands = false; ///< connected and ICD_VERSION == 1
    bool versionMismatch = false;
    RealtimeResult realtime; ///< SCHED_FIFO on the worker (where permitted)

    // Levels (any thread).
    std::atomic<bool> enableLevel{false}, streamLevel{false}, stopLevel{false}, estopLevel{false};
    std::atomic<bool> heartbeatHeld{false}; ///< self-test watchdog probe: HEARTBEAT repeated
    std::atomic<std::int64_t> supervisedNs{0};  ///< last control-loop cycle that read the status (0: never)
    std::atomic<std::uint64_t> supervisionLapses{0};
    bool lapsed = false;                        ///< worker: the heartbeat is withheld for a silent loop

    // Stream target [units].
    std::mutex streamMutex;
    std::array<std::int32_t, 3> streamTarget{};
    bool streamTargetSet = false;

    // Wake-up for E-stop / stop requests.
    std::mutex wakeMutex;
    std::condition_variable wakeCv;
    bool urgent = false;
    bool stopRequested = false;

    // Published snapshot.
    mutable std::mutex snapMutex;
    mutable std::condition_variable snapCv;
    PlcSnapshot snap;

    // Completions for waitFor().
    std::mutex doneMutex;
    std::condition_variable doneCv;
    std::unordered_map<std::uint32_t, PlcError> done;

    std::thread worker;
    std::atomic<bool> running{false};

    // ---- worker-only state ----
    modbus_t *ctx = nullptr;
    std::array<std::uint16_t, icd::kInputCount> image{};
    std::uint16_t heartbeat = 0;
    std::uint16_t plcSeq = 0;            ///< CMD_SEQ as last written
    std::uint16_t watchdogOnPlc = icd::kWatchdogDefault;
    std::uint16_t axisMask = 0, syncMode = 0, profile = 0;
    std::array<std::int32_t, 3> targets{};
    std::optional<Command> inFlight;
    Clock::time_point inFlightSentAt{};
    std::array<Clock::time_point, kHeartbeatRing> hbWriteTime{};
    bool hbWritten = false;
    std::uint32_t lastPlcTime = 0;
    Clock::time_point lastPlcTimeAdvance{}; ///< answer time of the read that brought lastPlcTime
    int plcTimeRepeats = 0;                 ///< answered reads since then that repeated it
    bool enableSeen = false, streamSeen = false;
    Window rtt, cycleDur, jitter;
    PlcLinkStats stats;
    bool everConnected = false;

    explicit Impl(PlcClient *owner) : q(owner) {}

    // ---------------- helpers callable from any thread ----------------
    void complete(std::uint32_t id, const PlcError &e, bool isCommand)
    {
        {
            std::lock_guard lock(doneMutex);
            if (done.size() > 1024) // nobody waits on these (signals are used): keep it bounded
                done.clear();
            done[id] = e;
        }
        doneCv.notify_all();
        if (isCommand)
            emit q->commandFinished(static_cast<quint16>(id), e);
        else
            emit q->parametersFinished(id, e);
    }

    PlcTicket submit(Command c)
    {
        PlcTicket t;
        {
            std::lock_guard lock(cmdMutex);
            if (!acceptCommands) {
                t.error = versionMismatch ? PlcError{PlcErrorKind::VersionMismatch, 0, {}}
                                          : PlcError{PlcErrorKind::NotConnected, 0, {}};
                return t;
            }
            if (queue.size() >= kMaxQueuedCommands) {
                t.error = {PlcErrorKind::QueueFull, 0, {}};
                return t;
            }
            c.seq = nextSeq++;
            t.id = c.seq;
            {
                std::lock_guard dl(doneMutex);
                done.erase(t.id);
            }
            queue.push_back(c);
        }
        return t;
    }

    void wakeWorker()
    {
        {
            std::lock_guard lock(wakeMutex);
            urgent = true;
        }
        wakeCv.notify_all();
    }

    // ---------------- worker ----------------
    void setLink(PlcLinkState state, const QString &reason)
    {
        bool changed = false;
        {
            std::lock_guard lock(snapMutex);
            changed = snap.link != state || snap.linkReason != reason;
            snap.link = state;
            snap.linkReason = reason;
            if (state != PlcLinkState::Connected) {
                snap.valid = false;
                snap.parametersVerified = false;
            }
        }
        snapCv.notify_all();
        if (changed) {
            if (state == PlcLinkState::Lost)
                qWarning().noquote() << "plc-client: link lost:" << reason;
            emit q->linkStateChanged(state, reason);
        }
    }

    bool sleepUntil(Clock::time_point t)
    {
        std::unique_lock lock(wakeMutex);
        wakeCv.wait_until(lock, t, [&] { return stopRequested; });
        return !stopRequested;
    }

    void run()
    {
        // Just below the control loop: the link's reads and writes are the loop's timing too.
        realtime = makeThreadRealtime(kPlcLinkPriority);
        auto backoff = 100ms;
        while (true) {
            {
                std::lock_guard lock(wakeMutex);
                if (stopRequested)
                    break;
            }
            setLink(PlcLinkState::Connecting, {});
            bool reachedConnected = false;
            const QString reason = session(reachedConnected);
            closeContext();
            failPending(PlcError{PlcErrorKind::LinkLost, 0, reason});
            enableLevel = false;
            streamLevel = false;
            {
                std::lock_guard lock(wakeMutex);
                if (stopRequested)
                    break;
            }
            if (reachedConnected)
                backoff = 100ms;
            setLink(PlcLinkState::Lost, reason);
            if (!sleepUntil(Clock::now() + backoff))
                break;
            backoff = std::min<std::chrono::milliseconds>(backoff * 2, 2000ms);
        }
        closeContext();
        failPending(PlcError{PlcErrorKind::LinkLost, 0, QStringLiteral("client stopped")});
        setLink(PlcLinkState::Stopped, {});
    }

    void closeContext()
    {
        if (ctx) {
            modbus_close(ctx);
            modbus_free(ctx);
            ctx = nullptr;
        }
        std::lock_guard lock(cmdMutex);
        acceptCommands = false;
    }

    void failPending(const PlcError &e)
    {
        std::deque<Command> pending;
        {
            std::lock_guard lock(cmdMutex);
            pending.swap(queue);
            acceptCommands = false;
        }
        if (inFlight) {
            complete(inFlight->seq, e, true);
            inFlight.reset();
        }
        for (const Command &c : pending)
            complete(c.seq, e, true);
        std::deque<ParameterRequest> params;
        {
            std::lock_guard lock(paramMutex);
            params.swap(paramQueue);
        }
        for (const ParameterRequest &p : params)
            complete(p.id, e, false);
    }

    /// One connection, from connect to loss. Returns the reason it ended.
    QString session(bool &reachedConnected)
    {
        const QByteArray host = settings.endpoint.host.toUtf8();
        const QByteArray port = QByteArray::number(settings.endpoint.port);
        ctx = modbus_new_tcp_pi(host.constData(), port.constData());
        if (!ctx)
            return QStringLiteral("cannot create Modbus context: %1").arg(QString::fromLocal8Bit(modbus_strerror(errno)));
        modbus_set_slave(ctx, icd::kUnitId);
        const auto toUs = static_cast<std::uint32_t>(responseTimeoutMs) * 1000u;
        modbus_set_response_timeout(ctx, toUs / 1000000u, toUs % 1000000u);
        modbus_set_byte_timeout(ctx, toUs / 1000000u, toUs % 1000000u);
        if (modbus_connect(ctx) == -1)
            return QStringLiteral("connect to %1 failed: %2").arg(settings.endpoint.toString(), QString::fromLocal8Bit(modbus_strerror(errno)));
        const int one = 1;
        ::setsockopt(modbus_get_socket(ctx), IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);

        // First image and the holding registers as the PLC has them.
        if (modbus_read_input_registers(ctx, 0, icd::kInputCount, image.data()) != icd::kInputCount)
            return QStringLiteral("status read: %1").arg(errnoText(errno, responseTimeoutMs));
        std::array<std::uint16_t, icd::kHoldingCount> holding{};
        if (modbus_read_registers(ctx, 0, icd::kHoldingCount, holding.data()) != icd::kHoldingCount)
            return QStringLiteral("holding read: %1").arg(errnoText(errno, responseTimeoutMs));
        heartbeat = holding[icd::hr::Heartbeat];
        plcSeq = holding[icd::hr::CmdSeq];
        axisMask = holding[icd::hr::AxisMask];
        syncMode = holding[icd::hr::SyncMode];
        profile = holding[icd::hr::Profile];
        for (std::size_t i = 0; i < 3; ++i)
            targets[i] = icd::getI32(&holding[icd::hr::Target + 2 * i]);
        hbWritten = false;
        enableSeen = streamSeen = false;
        inFlight.reset();
        lastPlcTime = icd::getU32(&image[icd::ir::PlcTimeMs]);
        lastPlcTimeAdvance = Clock::now();
        plcTimeRepeats = 0;
        {
            std::lock_guard lock(streamMutex);
            streamTargetSet = false;
        }

        const std::uint16_t version = image[icd::ir::IcdVersion];
        if (version != icd::kVersion) {
            {
                std::lock_guard lock(cmdMutex);
                versionMismatch = true;
                acceptCommands = false;
            }
            const QString why = QStringLiteral("ICD_VERSION %1 ≠ 1: read only, ENABLE refused").arg(version);
            reachedConnected = true;
            setLink(PlcLinkState::Connected, why);
            return readOnlyLoop(why);
        }
        {
            std::lock_guard lock(cmdMutex);
            versionMismatch = false;
        }

        PlcParameterImage desired;
        {
            std::lock_guard lock(paramMutex);
            desired = paramImage;
        }
        if (const PlcError e = writeAndVerify(desired); !e.ok()) {
            if (e.kind == PlcErrorKind::LinkLost)
                return e.detail;
            return QStringLiteral("parameter write at connect: %1").arg(e.describe());
        }
        {
            std::lock_guard lock(snapMutex);
            snap.parametersVerified = true;
        }
        {
            std::lock_guard lock(cmdMutex);
            nextSeq = static_cast<std::uint16_t>(plcSeq + 1);
            acceptCommands = true;
        }
        if (everConnected)
            ++stats.reconnects;
        everConnected = true;
        reachedConnected = true;
        setLink(PlcLinkState::Connected, {});
        return cycleLoop();
    }

    /// Writes registers 2..57 (WATCHDOG_MS, AXIS_MASK, SYNC_MODE, PROFILE, CMD_SEQ unchanged,
    /// reserved 0, TARGETs unchanged, parameters) in one request and reads them back.
    PlcError writeAndVerify(const PlcParameterImage &p)
    {
        std::array<std::uint16_t, icd::kHoldingCount> h{};
        h[icd::hr::AxisMask] = axisMask;
        h[icd::hr::SyncMode] = syncMode;
        h[icd::hr::Profile] = profile;
        h[icd::hr::CmdSeq] = plcSeq;
        for (std::size_t i = 0; i < 3; ++i)
            icd::putI32(&h[icd::hr::Target + 2 * i], targets[i]);
        p.store(h);
        const int n = icd::kHoldingCount - 2;
        if (modbus_write_registers(ctx, 2, n, &h[2]) != n) {
            const int err = errno;
            ++stats.errors;
            if (const int ex = exceptionFromErrno(err))
                return PlcError::modbusException(static_cast<std::uint16_t>(ex));
            return {PlcErrorKind::LinkLost, 0, QStringLiteral("parameter write: %1").arg(errnoText(err, responseTimeoutMs))};
        }
        std::array<std::uint16_t, icd::kHoldingCount> back{};
        if (modbus_read_registers(ctx, 2, n, &back[2]) != n) {
            const int err = errno;
            ++stats.errors;
            if (const int ex = exceptionFromErrno(err))
                return PlcError::modbusException(static_cast<std::uint16_t>(ex));
            return {PlcErrorKind::LinkLost, 0, QStringLiteral("parameter read-back: %1").arg(errnoText(err, responseTimeoutMs))};
        }
        if (!(PlcParameterImage::load(back) == p))
            return {PlcErrorKind::VerifyFailed, 0, {}};
        watchdogOnPlc = p.watchdogMs;
        return {};
    }

    QString readOnlyLoop(const QString &why)
    {
        const auto period = std::chrono::nanoseconds(1'000'000'000LL / std::max(1, settings.cycleHz));
        auto next = Clock::now();
        while (true) {
            next += period;
            if (!sleepUntil(next))
                return QStringLiteral("client stopped");
            if (modbus_read_input_registers(ctx, 0, icd::kInputCount, image.data()) != icd::kInputCount) {
                ++stats.errors;
                return QStringLiteral("status read: %1").arg(errnoText(errno, responseTimeoutMs));
            }
            ++stats.cycles;
            publish(Clock::now(), why);
        }
    }

    QString cycleLoop()
    {
        const auto period = std::chrono::nanoseconds(1'000'000'000LL / std::max(1, settings.cycleHz));
        auto deadline = Clock::now();
        while (true) {
            // Wait for the deadline; an E-stop/stop request wakes us for an immediate write.
            while (true) {
                std::unique_lock lock(wakeMutex);
                wakeCv.wait_until(lock, deadline, [&] { return stopRequested || urgent; });
                if (stopRequested)
                    return QStringLiteral("client stopped");
                if (urgent) {
                    urgent = false;
                    lock.unlock();
                    if (const QString e = writeCycle(false); !e.isEmpty())
                        return e;
                    continue;
                }
                break;
            }
            const auto start = Clock::now();
            jitter.add(std::chrono::duration<double, std::micro>(start - deadline).count());
            deadline += period;
            while (deadline <= Clock::now()) {
                deadline += period;
                ++stats.overruns;
            }

            const auto t0 = Clock::now();
            if (modbus_read_input_registers(ctx, 0, icd::kInputCount, image.data()) != icd::kInputCount) {
                ++stats.errors;
                return QStringLiteral("status read: %1").arg(errnoText(errno, responseTimeoutMs));
            }
            const auto t1 = Clock::now();
            rtt.add(msBetween(t0, t1));
            stats.rttLastMs = msBetween(t0, t1);
            if (const QString e = checkImage(t0, t1); !e.isEmpty())
                return e;
            if (const QString e = serviceParameters(); !e.isEmpty())
                return e;
            if (const QString e = writeCycle(true); !e.isEmpty())
                return e;
            const auto t2 = Clock::now();
            cycleDur.add(msBetween(t0, t2));
            stats.cycleLastMs = msBetween(t0, t2);
            ++stats.cycles;
            if (stats.cycles % 32 == 0) {
                stats.rttP50Ms = core::percentile(rtt.values, 0.50);
                stats.rttP99Ms = core::percentile(rtt.values, 0.99);
                stats.cycleP50Ms = core::percentile(cycleDur.values, 0.50);
                stats.cycleP99Ms = core::percentile(cycleDur.values, 0.99);
                stats.jitterP99Us = core::percentile(jitter.values, 0.99);
                stats.jitterMaxUs = jitter.values.empty() ? 0.0 : *std::max_element(jitter.values.begin(), jitter.values.end());
            }
            publish(t1, {});
        }
    }

    /// Dead-PLC detection and command confirmation on a fresh image (the read was sent at
    /// `sentAt`, its answer arrived at `now`). Returns a loss reason.
    QString checkImage(Clock::time_point sentAt, Clock::time_point now)
    {
        // Stale image: PLC_TIME_MS repeated by several consecutive answered reads while the PLC
        // provably stood still for longer than the limit. The value was in the PLC's image no later
        // than the answer of the read that brought it (lastPlcTimeAdvance), and still there after
        // the latest read was sent (the PLC cannot look at its image for a request it has not
        // received), so the send time of the latest read minus that answer time is a lower bound of
        // the time the PLC did not advance. The time a read spends on the wire, in the PLC or
        // waiting for this thread to run again is not part of it: a slow read is a slow read, not a
        // frozen PLC, and a read that takes too long is the response timeout's business.
        const std::uint32_t plcTime = icd::getU32(&image[icd::ir::PlcTimeMs]);
        if (plcTime != lastPlcTime) {
            lastPlcTime = plcTime;
            lastPlcTimeAdvance = now;
            plcTimeRepeats = 0;
        } else {
            ++plcTimeRepeats;
        }
        const auto staleImage = [&] {
            return QStringLiteral("PLC_TIME_MS has not advanced for %1 ms across %2 reads (stale image)")
                .arg(std::llround(msBetween(lastPlcTimeAdvance, sentAt)))
                .arg(plcTimeRepeats);
        };
        if (plcTimeRepeats >= kPlcTimeFrozenMinReads && sentAt - lastPlcTimeAdvance > kPlcTimeFrozenLimit)
            return staleImage();
        if (hbWritten) {
            // The echo lag is measured to the send time of this read as well: the PLC looked at
            // its image after that, and how long the answer took to arrive is not the PLC's lag.
            const std::uint16_t echo = image[icd::ir::HeartbeatEcho];
            const std::uint16_t missing = static_cast<std::uint16_t>(heartbeat - echo);
            if (missing != 0) {
                const double lagMs = missing >= kHeartbeatRing
                    ? 1e9
                    : msBetween(hbWriteTime[static_cast<std::uint16_t>(echo + 1) % kHeartbeatRing], sentAt);
                if (lagMs > watchdogOnPlc / 2.0) {
                    const QString lag = QStringLiteral("HEARTBEAT_ECHO %1 lags the heartbeat written (%2) by %3 ms > WATCHDOG_MS/2")
                        .arg(echo).arg(heartbeat).arg(std::llround(std::min(lagMs, 1e6)));
                    // An image that repeats PLC_TIME_MS repeats its echo too: the image is the cause.
                    return plcTimeRepeats > 0 ? staleImage() + QStringLiteral(": ") + lag : lag;
                }
            }
        }
        const PlcSnapshot s = PlcSnapshot::decode(image);
        if (inFlight && s.cmdAck == inFlight->seq) {
            const Command c = *inFlight;
            inFlight.reset();
            if (s.cmdResult != 0) {
                if (c.bits & icd::cmd::Enable)
                    enableLevel = false;
                if (c.bits & icd::cmd::Stream)
                    streamLevel = false;
            }
            complete(c.seq, s.cmdResult == 0 ? PlcError{} : PlcError::refused(s.cmdResult), true);
        } else if (inFlight && now - inFlightSentAt > kCommandAckTimeout) {
            const Command c = *inFlight;
            inFlight.reset();
            complete(c.seq, PlcError{PlcErrorKind::Timeout, 0, {}}, true);
        }
        // A level the PLC dropped (fault, power-off, STOP) must be armed again by a command:
        // clear ours so that a later command does not re-arm it implicitly.
        if (enableLevel) {
            if (s.enabled)
                enableSeen = true;
            else if (enableSeen && !(inFlight && (inFlight->bits & icd::cmd::Enable)))
                enableLevel = false;
        }
        if (!enableLevel)
            enableSeen = false;
        if (streamLevel) {
            if (s.streaming)
                streamSeen = true;
            else if (streamSeen && !(inFlight && (inFlight->bits & icd::cmd::Stream)))
                streamLevel = false;
        }
        if (!streamLevel)
            streamSeen = false;
        return {};
    }

    QString serviceParameters()
    {
        ParameterRequest req;
        {
            std::lock_guard lock(paramMutex);
            if (paramQueue.empty())
                return {};
            req = paramQueue.front();
            paramQueue.pop_front();
        }
        const PlcError e = writeAndVerify(req.image);
        if (e.kind == PlcErrorKind::LinkLost) {
            complete(req.id, e, false);
            return e.detail;
        }
        if (e.ok()) {
            std::lock_guard lock(paramMutex);
            paramImage = req.image;
        }
        complete(req.id, e, false);
        return {};
    }

    /// Writes registers 0..15: levels, heartbeat, the pending command if any, targets.
    QString writeCycle(bool mayIssueCommand)
    {
        std::optional<Command> cmd;
        if (mayIssueCommand && !inFlight) {
            std::lock_guard lock(cmdMutex);
            if (!queue.empty()) {
                cmd = queue.front();
                queue.pop_front();
            }
        }
        std::uint16_t bits = 0;
        if (estopLevel)
            bits |= icd::cmd::Estop;
        if (stopLevel)
            bits |= icd::cmd::Stop;
        if (enableLevel)
            bits |= icd::cmd::Enable;
        if (streamLevel)
            bits |= icd::cmd::Stream;
        std::uint16_t seq = plcSeq;
        if (cmd) {
            bits |= cmd->bits;
            seq = cmd->seq;
            if (cmd->setsAxisFields) {
                axisMask = cmd->mask;
                syncMode = cmd->sync;
                profile = cmd->profile;
            }
            if (cmd->hasTargets)
                targets = cmd->targets;
        }
        if ((bits & icd::cmd::Stream) != 0) {
            std::lock_guard lock(streamMutex);
            if (!streamTargetSet) {
                for (std::size_t i = 0; i < 3; ++i)
                    streamTarget[i] = icd::getI32(&image[icd::ir::SetpointPos + 2 * i]);
                streamTargetSet = true;
            }
            targets = streamTarget;
        }
        std::array<std::uint16_t, 16> regs{};
        const std::int64_t seen = supervisedNs.load();
        const bool loopSilent = seen != 0
            && Clock::now().time_since_epoch().count() - seen > std::chrono::nanoseconds(kSupervisionTimeout).count();
        if (loopSilent && !lapsed)
            ++supervisionLapses;
        lapsed = loopSilent;
        const bool hold = (heartbeatHeld.load() || loopSilent) && hbWritten;
        const std::uint16_t hb = hold ? heartbeat : static_cast<std::uint16_t>(heartbeat + 1);
        regs[icd::hr::Cmd] = bits;
        regs[icd::hr::Heartbeat] = hb;
        regs[icd::hr::WatchdogMs] = watchdogOnPlc;
        regs[icd::hr::AxisMask] = axisMask;
        regs[icd::hr::SyncMode] = syncMode;
        regs[icd::hr::Profile] = profile;
        regs[icd::hr::CmdSeq] = seq;
        for (std::size_t i = 0; i < 3; ++i)
            icd::putI32(&regs[icd::hr::Target + 2 * i], targets[i]);
        const auto sentAt = Clock::now();
        if (modbus_write_registers(ctx, 0, 16, regs.data()) != 16) {
            const int err = errno;
            ++stats.errors;
            const int ex = exceptionFromErrno(err);
            if (cmd) {
                plcSeq = seq; // the PLC may not have seen it, but never reuse a sequence number
                complete(cmd->seq, ex ? PlcError::modbusException(static_cast<std::uint16_t>(ex))
                                      : PlcError{PlcErrorKind::LinkLost, 0, errnoText(err, responseTimeoutMs)},
                         true);
            }
            if (ex == static_cast<int>(icd::ModbusException::ServerDeviceBusy))
                return QStringLiteral("cycle write: %1").arg(errnoText(err, responseTimeoutMs));
            if (ex)
                return {}; // a refused value (cannot happen for validated commands): keep cycling
            return QStringLiteral("cycle write: %1").arg(errnoText(err, responseTimeoutMs));
        }
        heartbeat = hb;
        hbWriteTime[hb % kHeartbeatRing] = sentAt;
        hbWritten = true;
        plcSeq = seq;
        if (cmd) {
            inFlight = cmd;
            inFlightSentAt = sentAt;
        }
        return {};
    }

    void publish(Clock::time_point receivedAt, const QString &reason)
    {
        PlcSnapshot s = PlcSnapshot::decode(image);
        s.receivedAt = receivedAt;
        s.valid = true;
        s.stats = stats;
        {
            std::lock_guard lock(snapMutex);
            s.link = snap.link;
            s.linkReason = reason.isEmpty() ? snap.linkReason : reason;
            s.parametersVerified = snap.parametersVerified;
            snap = s;
        }
        snapCv.notify_all();
        emit q->snapshotUpdated(s);
    }
};

// ---------------------------------------------------------------------------------------------

PlcClient::PlcClient(PlcSettings settings, core::RobotParams robot, QObject *parent)
    : QObject(parent), d(std::make_unique<Impl>(this))
{
    static const int registered = [] {
        qRegisterMetaType<sc::drivers::PlcSnapshot>();
        qRegisterMetaType<sc::drivers::PlcError>();
        qRegisterMetaType<sc::drivers::PlcLinkState>();
        return 0;
    }();
    (void)registered;
    d->settings = std::move(settings);
    d->robot = std::move(robot);
    d->responseTimeoutMs = std::clamp(d->settings.responseTimeoutMs, 10, kMaxResponseTimeoutMs);
    const auto img = toParameterImage(PlcParameters::fromRobot(d->robot, d->settings.watchdogMs), d->robot);
    if (const auto *p = std::get_if<PlcParameterImage>(&img)) {
        d->paramImage = *p;
        d->paramsValid = true;
    }
}

PlcClient::~PlcClient()
{
    stop();
}

PlcError PlcClient::start()
{
    if (d->running)
        return {};
    const PlcSettings &s = d->settings;
    if (s.cycleHz < 10 || s.cycleHz > 1000)
        return PlcError::invalid(QStringLiteral("plc.cycle_hz %1 outside 10..1000").arg(s.cycleHz));
    if (s.responseTimeoutMs < 10 || s.responseTimeoutMs > 1000)
        return PlcError::invalid(QStringLiteral("plc.response_timeout_ms %1 outside 10..1000").arg(s.responseTimeoutMs));
    if (s.endpoint.host.isEmpty() || s.endpoint.port == 0)
        return PlcError::invalid(QStringLiteral("plc endpoint '%1' invalid").arg(s.endpoint.toString()));
    const auto img = toParameterImage(PlcParameters::fromRobot(d->robot, s.watchdogMs), d->robot);
    if (const auto *e = std::get_if<QString>(&img))
        return PlcError::invalid(*e);
    {
        std::lock_guard lock(d->wakeMutex);
        d->stopRequested = false;
        d->urgent = false;
    }
    d->running = true;
    d->worker = std::thread([this] { d->run(); });
    return {};
}

void PlcClient::stop()
{
    if (!d->worker.joinable())
        return;
    {
        std::lock_guard lock(d->wakeMutex);
        d->stopRequested = true;
    }
    d->wakeCv.notify_all();
    d->worker.join();
    d->running = false;
}

bool PlcClient::isRunning() const
{
    return d->running;
}

PlcSnapshot PlcClient::latest() const
{
    std::lock_guard lock(d->snapMutex);
    return d->snap;
}

PlcLinkState PlcClient::linkState() const
{
    std::lock_guard lock(d->snapMutex);
    return d->snap.link;
}

PlcTicket PlcClient::enable()
{
    d->enableLevel = true;
    Impl::Command c;
    c.bits = icd::cmd::Enable;
    PlcTicket t = d->submit(c);
    if (!t.ok())
        d->enableLevel = false;
    return t;
}

void PlcClient::holdHeartbeat(bool hold)
{
    d->heartbeatHeld = hold;
}

bool PlcClient::heartbeatHeld() const
{
    return d->heartbeatHeld.load();
}

void PlcClient::markSupervised(std::chrono::steady_clock::time_point now) const
{
    d->supervisedNs = now.time_since_epoch().count();
}

std::uint64_t PlcClient::supervisionLapses() const
{
    return d->supervisionLapses.load();
}

void PlcClient::disable()
{
    d->enableLevel = false;
    d->streamLevel = false;
    std::lock_guard lock(d->cmdMutex);
    for (Impl::Command &c : d->queue)
        c.bits &= static_cast<std::uint16_t>(~(icd::cmd::Enable | icd::cmd::Stream));
}

PlcTicket PlcClient::home(std::uint8_t mask)
{
    if (mask > 7)
        return {0, PlcError::invalid(QStringLiteral("AXIS_MASK %1 outside 0..7").arg(mask))};
    Impl::Command c;
    c.bits = icd::cmd::Home;
    c.setsAxisFields = true;
    c.mask = mask;
    return d->submit(c);
}

PlcTicket PlcClient::move(const std::array<double, 3> &targetSi, core::ProfileKind profile,
                          bool synchronised, std::uint8_t mask)
{
    if (mask > 7)
        return {0, PlcError::invalid(QStringLiteral("AXIS_MASK %1 outside 0..7").arg(mask))};
    if (profile != core::ProfileKind::Trapezoidal && profile != core::ProfileKind::SCurve)
        return {0, PlcError::invalid(QStringLiteral("PROFILE %1 outside 0..1").arg(static_cast<int>(profile)))};
    Impl::Command c;
    c.bits = icd::cmd::Move;
    c.setsAxisFields = true;
    c.mask = mask;
    c.sync = synchronised ? 1 : 0;
    c.profile = static_cast<std::uint16_t>(profile);
    c.hasTargets = true;
    for (std::size_t i = 0; i < 3; ++i) {
        const auto u = siToUnits(targetSi[i]);
        if (!u)
            return {0, PlcError::invalid(QStringLiteral("TARGET_Q%1 = %2 is not a finite int32 in ICD units").arg(i + 1).arg(targetSi[i]))};
        c.targets[i] = *u;
    }
    return d->submit(c);
}

PlcTicket PlcClient::move(const Eigen::Vector3d &targetSi, core::ProfileKind profile,
                          bool synchronised, std::uint8_t mask)
{
    return move(std::array<double, 3>{targetSi[0], targetSi[1], targetSi[2]}, profile, synchronised, mask);
}

PlcTicket PlcClient::startStreaming()
{
    d->streamLevel = true;
    Impl::Command c;
    c.bits = icd::cmd::Stream;
    PlcTicket t = d->submit(c);
    if (!t.ok())
        d->streamLevel = false;
    return t;
}

void PlcClient::stopStreaming()
{
    d->streamLevel = false;
    {
        std::lock_guard lock(d->cmdMutex);
        for (Impl::Command &c : d->queue)
            c.bits &= static_cast<std::uint16_t>(~icd::cmd::Stream);
    }
    std::lock_guard lock(d->streamMutex);
    d->streamTargetSet = false;
}

PlcError PlcClient::setStreamTarget(const Eigen::Vector3d &targetSi)
{
    std::array<std::int32_t, 3> u{};
    for (int i = 0; i < 3; ++i) {
        const auto v = siToUnits(targetSi[i]);
        if (!v)
            return PlcError::invalid(QStringLiteral("stream target q%1 = %2 is not a finite int32 in ICD units").arg(i + 1).arg(targetSi[i]));
        u[static_cast<std::size_t>(i)] = *v;
    }
    {
        std::lock_guard lock(d->streamMutex);
        d->streamTarget = u;
        d->streamTargetSet = true;
    }
    // While streaming, a new target goes on the wire at once (a write without the read), so the
    // input→wire latency is the control loop's, not the loop's plus up to one PLC cycle.
    if (d->streamLevel)
        d->wakeWorker();
    return {};
}

void PlcClient::setStop(bool on)
{
    if (d->stopLevel.exchange(on) != on)
        d->wakeWorker();
}

void PlcClient::setEstop(bool on)
{
    if (on) {
        d->enableLevel = false;
        d->streamLevel = false;
    }
    if (d->estopLevel.exchange(on) != on)
        d->wakeWorker();
}

PlcTicket PlcClient::reset()
{
    Impl::Command c;
    c.bits = icd::cmd::Reset;
    return d->submit(c);
}

PlcTicket PlcClient::writeParameters(const PlcParameters &parameters)
{
    const auto img = toParameterImage(parameters, d->robot);
    if (const auto *e = std::get_if<QString>(&img))
        return {0, PlcError::invalid(*e)};
    {
        std::lock_guard lock(d->cmdMutex);
        if (!d->acceptCommands)
            return {0, d->versionMismatch ? PlcError{PlcErrorKind::VersionMismatch, 0, {}}
                                          : PlcError{PlcErrorKind::NotConnected, 0, {}}};
    }
    std::lock_guard lock(d->paramMutex);
    const std::uint32_t id = d->nextParamId++;
    {
        std::lock_guard dl(d->doneMutex);
        d->done.erase(id);
    }
    d->paramQueue.push_back({id, std::get<PlcParameterImage>(img)});
    return {id, {}};
}

PlcParameters PlcClient::parameters() const
{
    std::lock_guard lock(d->paramMutex);
    return d->paramImage.toSi();
}

PlcError PlcClient::waitFor(const PlcTicket &ticket, std::chrono::milliseconds timeout)
{
    if (!ticket.ok())
        return ticket.error;
    std::unique_lock lock(d->doneMutex);
    if (!d->doneCv.wait_for(lock, timeout, [&] { return d->done.count(ticket.id) != 0; }))
        return {PlcErrorKind::Timeout, 0, QStringLiteral("waitFor timed out")};
    PlcError e = d->done[ticket.id];
    d->done.erase(ticket.id);
    return e;
}

bool PlcClient::waitForSnapshot(const std::function<bool(const PlcSnapshot &)> &predicate,
                                std::chrono::milliseconds timeout) const
{
    std::unique_lock lock(d->snapMutex);
    return d->snapCv.wait_for(lock, timeout, [&] { return predicate(d->snap); });
}

} // namespace sc::drivers
