#pragma once
/// \file plc_client.h
/// The console's Modbus TCP client for the robot-structure PLC, per ICD-PLC v1 (docs/plc-link.md).
///
/// One libmodbus context lives on one worker thread (std::thread) that, every cycle (absolute
/// deadlines, PlcSettings::cycleHz), reads the 44 input registers with one FC04 request and writes
/// registers 0..15 (CMD, HEARTBEAT, WATCHDOG_MS, AXIS_MASK, SYNC_MODE, PROFILE, CMD_SEQ, reserved,
/// TARGETs) with one FC16 request. The public API is thread-safe and never blocks on the network:
/// commands are validated synchronously and queued; their outcome comes back through
/// commandFinished(). Status comes back as timestamped PlcSnapshot copies.

#include "sc/core/motion_law.h"
#include "sc/core/robot_params.h"
#include "sc/drivers/config.h"
#include "sc/drivers/plc_icd.h"
#include "sc/drivers/plc_parameters.h"
#include "sc/drivers/robot_link.h"

#include <QMetaType>
#include <QObject>
#include <QString>

#include <Eigen/Core>

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>

namespace sc::drivers {

/// What went wrong, in types. The code is the raw Modbus exception, CMD_RESULT or FAULT_CODE.
enum class PlcErrorKind {
    None,             ///< success
    InvalidArgument,  ///< refused before sending: NaN/inf, outside an ICD range, bad mask
    NotConnected,     ///< no link to the PLC (or not yet connected)
    VersionMismatch,  ///< ICD_VERSION ≠ 1: the console refuses to drive this PLC
    QueueFull,        ///< too many commands waiting
    ModbusException,  ///< the PLC answered with Modbus exception `code` (01/02/03/06)
    CommandRefused,   ///< CMD_RESULT `code` (1, 2, 3, 4, 7, 8)
    PlcFault,         ///< the PLC is in FAULT_CODE `code`
    Timeout,          ///< no CMD_ACK for the command in time
    LinkLost,         ///< the link was lost before the command was confirmed
    VerifyFailed,     ///< parameter read-back differs from what was written
};

/// A typed error with the ICD's meaning in words.
struct [[nodiscard]] PlcError {
    PlcErrorKind kind = PlcErrorKind::None;
    std::uint16_t code = 0; ///< Modbus exception / CMD_RESULT / FAULT_CODE, by kind
    QString detail;         ///< extra context (field name, value, errno text)

    bool ok() const { return kind == PlcErrorKind::None; }
    /// One line for the operator, e.g. "command refused (4): a target outside [SOFT_MIN, SOFT_MAX]".
    QString describe() const;

    static PlcError invalid(QString detail) { return {PlcErrorKind::InvalidArgument, 0, std::move(detail)}; }
    static PlcError modbusException(std::uint16_t code, QString detail = {})
    {
        return {PlcErrorKind::ModbusException, code, std::move(detail)};
    }
    static PlcError refused(std::uint16_t cmdResult) { return {PlcErrorKind::CommandRefused, cmdResult, {}}; }
    static PlcError fault(std::uint16_t faultCode) { return {PlcErrorKind::PlcFault, faultCode, {}}; }
};

/// Result of a non-blocking call: an id to match with commandFinished()/parametersFinished()
/// (the CMD_SEQ for commands, ≥ 0x10000 for parameter writes) or the synchronous refusal.
struct [[nodiscard]] PlcTicket {
    std::uint32_t id = 0;
    PlcError error;
    bool ok() const { return error.ok(); }
};

enum class PlcLinkState {
    Stopped,    ///< start() not called, or stop()ped
    Connecting, ///< TCP connect, first read, parameter write + read-back in progress
    Connected,  ///< cycling; commands possible (unless ICD_VERSION ≠ 1: read only)
    Lost,       ///< the link failed (reason in PlcSnapshot::linkReason); reconnecting with back-off
};
QString describe(PlcLinkState state);

/// Link statistics over a sliding window of the last cycles.
struct PlcLinkStats {
    double rttLastMs = 0.0;       ///< last FC04 read round trip [ms]
    double rttP50Ms = 0.0;        ///< [ms]
    double rttP99Ms = 0.0;        ///< [ms]
    double cycleLastMs = 0.0;     ///< last read + write [ms]
    double cycleP50Ms = 0.0;      ///< [ms]
    double cycleP99Ms = 0.0;      ///< [ms]
    double jitterP99Us = 0.0;     ///< cycle start minus its deadline, 99th percentile [µs]
    double jitterMaxUs = 0.0;     ///< [µs]
    std::uint64_t cycles = 0;     ///< cycles completed since start()
    std::uint64_t errors = 0;     ///< failed requests since start()
    std::uint64_t reconnects = 0; ///< connections established after the first
    std::uint64_t overruns = 0;   ///< cycles skipped because the worker fell behind
};

/// One decoded status image (input registers 0..43) in SI units, with the link state.
struct PlcSnapshot {
    PlcLinkState link = PlcLinkState::Stopped;
    QString linkReason;            ///< why Lost / read only; empty when fine
    bool valid = false;            ///< an image was received on the current connection
    bool parametersVerified = false; ///< the parameters were written and read back
    std::chrono::steady_clock::time_point receivedAt{}; ///< when the FC04 answer arrived

    std::uint16_t status = 0;      ///< raw STATUS
    bool enabled = false, homed = false, busy = false, inPosition = false, fault = false,
         estop = false, watchdog = false, streaming = false, homing = false, limitClamp = false,
         brakes = false;
    std::uint16_t faultCode = 0;   ///< raw FAULT_CODE (see icd::FaultCode, describeFault())
    std::uint8_t axisHomed = 0, limitSwitch = 0, homeSensor = 0, axisBusy = 0, axisFault = 0;
    std::uint16_t heartbeatEcho = 0;
    std::uint32_t plcTimeMs = 0;   ///< [ms] since PLC start (wraps)
    Eigen::Vector3d actualPosition = Eigen::Vector3d::Zero();      ///< encoder [rad, m, m]
    Eigen::Vector3d actualVelocity = Eigen::Vector3d::Zero();      ///< [rad/s, m/s, m/s]
    Eigen::Vector3d setpointPosition = Eigen::Vector3d::Zero();    ///< [rad, m, m]
    Eigen::Vector3d setpointVelocity = Eigen::Vector3d::Zero();    ///< [rad/s, m/s, m/s]
    Eigen::Vector3d setpointAcceleration = Eigen::Vector3d::Zero();///< [rad/s², m/s², m/s²]
    std::uint16_t plcCycleUs = 0;  ///< [µs]
    std::uint16_t icdVersion = 0;
    std::uint16_t cmdAck = 0;
    std::uint16_t cmdResult = 0;
    std::array<std::uint16_t, icd::kInputCount> raw{}; ///< the 44 registers as read
    PlcLinkStats stats;

    /// FAULT_CODE in words ("none" when 0).
    QString describeFault() const;
    /// Decodes a raw image (fills the status fields, not link/stats/time).
    static PlcSnapshot decode(const std::array<std::uint16_t, icd::kInputCount> &raw);
};

/// The PLC link. Create, connect the signals, start(). Destruction stops the worker.
///
/// \note Every public method is thread-safe and non-blocking (short mutex at most), except
/// waitFor()/waitForSnapshot(), which are meant for tests and the validation run. Signals are
/// emitted from the worker thread; connect them queued (the default across threads).
class PlcClient final : public QObject, public RobotLink {
    Q_OBJECT
public:
    /// `robot` gives the joint limits written as parameters and the travel used for range checks.
    PlcClient(PlcSettings settings, core::RobotParams robot, QObject *parent = nullptr);
    ~PlcClient() override;
    PlcClient(const PlcClient &) = delete;
    PlcClient &operator=(const PlcClient &) = delete;

    /// Starts the worker (connect, write parameters, cycle). Refuses settings outside their ranges
    /// (cycleHz 10..1000, responseTimeoutMs 10..1000, watchdogMs 50..1000) and parameters outside
    /// the ICD ranges. The response timeout used is min(responseTimeoutMs, 100): the ICD's
    /// dead-PLC detection requires ≤ 100 ms.
    PlcError start();
    /// Stops the worker, closes the connection. Pending commands finish with LinkLost.
    void stop();
    bool isRunning() const;

    /// Thread-safe copy of the latest decoded image, link state and statistics.
    PlcSnapshot latest() const;
    PlcLinkState linkState() const;

    // --- commands: each gets a new CMD_SEQ and is confirmed by CMD_ACK / CMD_RESULT ---------
    /// Arms ENABLE (drives powered). Refused when not connected or ICD_VERSION ≠ 1.
    PlcTicket enable();
    /// Clears the ENABLE level (decelerate, brakes, power off) on the next write. Never refused.
    void disable();
    /// HOME for the axes in `mask` (b0 q1, b1 q2, b2 q3; 0..7 — 0 is sent and refused by the PLC).
    PlcTicket home(std::uint8_t mask);
    /// MOVE to `targetSi` [rad, m, m]: targets must be finite and fit the ICD's int32 units.
    PlcTicket move(const Eigen::Vector3d &targetSi, core::ProfileKind profile, bool synchronised,
                   std::uint8_t mask);
    PlcTicket move(const std::array<double, 3> &targetSi, core::ProfileKind profile,
                   bool synchronised, std::uint8_t mask);
    /// Arms STREAM with the current stream target (seeded from the setpoint when none was set).
    PlcTicket startStreaming();
    /// Clears the STREAM level on the next write.
    void stopStreaming();
    /// Latest streaming target [rad, m, m], written every cycle. Cheap (short mutex).
    PlcError setStreamTarget(const Eigen::Vector3d &targetSi);
    /// STOP level: decelerate and hold while true.
    void setStop(bool on);
    /// ESTOP level: wakes the worker so the bit is on the wire within ~1 ms. true also drops the
    /// ENABLE and STREAM levels (the PLC disarms them anyway).
    void setEstop(bool on);
    /// RESET command (clears a fault whose cause is gone, and LIMIT_CLAMP).
    PlcTicket reset();
    /// The pre-operative self-test's watchdog probe (docs/self-test.md): while held, every write
    /// repeats the last HEARTBEAT instead of incrementing it, so a PLC with drives ENABLED must
    /// trip WATCHDOG within WATCHDOG_MS. The console's own echo-lag rule stays quiet meanwhile
    /// (the echo equals what was written). Nothing else uses it.
    void holdHeartbeat(bool hold);
    bool heartbeatHeld() const;
    /// The heartbeat follows the supervisor, not only this client's thread: once a control loop
    /// has read status() (each cycle), the HEARTBEAT stops advancing when no loop cycle has read
    /// it for kSupervisionTimeout, so a stalled or deadlocked loop makes an ENABLED PLC trip its
    /// watchdog (drives off) instead of holding the last target unsupervised. A client no loop
    /// ever read (tests, tools) keeps its heartbeat going.
    static constexpr std::chrono::milliseconds kSupervisionTimeout{100};
    /// Times the heartbeat was withheld because the loop went silent (since start()).
    std::uint64_t supervisionLapses() const;
    /// Writes WATCHDOG_MS and registers 16..57 and reads them back; outcome via
    /// parametersFinished(). A WATCHDOG_MS change while ENABLED gets exception 06 from the PLC.
    PlcTicket writeParameters(const PlcParameters &parameters);
    /// Parameters last verified on the PLC (or the ones to be written at connect).
    PlcParameters parameters() const;

    // --- synchronous helpers for tests and the validation run (block the caller) ------------
    /// Waits for the outcome of a ticket (command or parameter write).
    PlcError waitFor(const PlcTicket &ticket, std::chrono::milliseconds timeout);
    /// Waits until `predicate(latest())` holds. Returns false on timeout.
    bool waitForSnapshot(const std::function<bool(const PlcSnapshot &)> &predicate,
                         std::chrono::milliseconds timeout) const;

    /// Marks \a now as a cycle of the supervising loop (status() does it).
    void markSupervised(std::chrono::steady_clock::time_point now) const;

    // --- RobotLink (drivers/src/plc/plc_robot_link.cpp) --------------------------------------
    /// Checks the settings and parameters (the same checks as start()) without connecting.
    LinkResult configure() override;
    /// start(): connect, write the parameters, cycle.
    LinkResult activate() override;
    /// stop().
    void deactivate() override;
    LinkLifecycle lifecycle() const override;
    core::RobotLinkStatus status(std::chrono::steady_clock::time_point now) const override;
    LinkResult execute(const core::RobotOp &op) override;
    bool nextOutcome(core::CommandOutcome &out) override;
    LinkDetail detail() const override;

signals:
    /// Every received image (worker thread; rate = cycleHz).
    void snapshotUpdated(const sc::drivers::PlcSnapshot &snapshot);
    void linkStateChanged(sc::drivers::PlcLinkState state, const QString &reason);
    /// A command's outcome: ok, CommandRefused(CMD_RESULT), ModbusException, Timeout or LinkLost.
    void commandFinished(quint16 seq, const sc::drivers::PlcError &result);
    void parametersFinished(quint32 id, const sc::drivers::PlcError &result);

private:
    struct Impl;
    std::unique_ptr<Impl> d;
    struct LinkSide;
    static std::shared_ptr<LinkSide> makeLinkSide();
    std::shared_ptr<LinkSide> m_link = makeLinkSide();
};

} // namespace sc::drivers

Q_DECLARE_METATYPE(sc::drivers::PlcSnapshot)
Q_DECLARE_METATYPE(sc::drivers::PlcError)
Q_DECLARE_METATYPE(sc::drivers::PlcLinkState)
