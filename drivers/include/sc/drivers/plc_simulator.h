#pragma once
/// \file plc_simulator.h
/// The simulated robot-structure PLC: a real Modbus TCP server implementing ICD-PLC v1 (every
/// register, bit, command rule, refusal and fault), a 1 ms motion task using sc::core's motion law,
/// a plant model (first-order lag, 1-unit encoder), home sensors at fixed physical positions,
/// limit switches just beyond the travel in the frame the homing establishes, an unknown encoder
/// offset at start, and fault injection. See docs/plc-link.md. Plain C++ (no event loop needed):
/// embed it with start()/port()/stop().

#include "sc/drivers/plc_icd.h"

#include <QString>

#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>

namespace sc::drivers {

/// Layout of one simulated axis, in ICD units (µrad, µm). The home sensor is the physical
/// reference: `homeSensorEdge`, the cam and the start positions are *physical* positions. The
/// travel and its limit switches are in axis coordinates: once homed (with any HOME_OFFSET) the
/// switches are active beyond travelMin − limitMargin and travelMax + limitMargin of the encoder
/// position, so a target within [SOFT_MIN, SOFT_MAX] never reaches one. Before the first homing
/// they sit where a homing with HOME_OFFSET = homeSensorEdge puts them (physical = encoder frame).
struct PlcSimAxisLayout {
    std::int32_t travelMin = 0;      ///< mechanical travel, also the SOFT/HOME range checked
    std::int32_t travelMax = 0;
    std::int32_t homeSensorEdge = 0; ///< searching negative, the sensor rises here (physical)
    std::int32_t homeSensorWidth = 2000; ///< active for [edge − width, edge] (default: down past the − limit)
    std::int32_t limitMargin = 1000; ///< limit switches active beyond travel ± margin (axis coordinates)
    /// Seeded random start: physical position = edge + uniform[startAboveMin, startAboveMax].
    std::int32_t startAboveMin = 3000;
    std::int32_t startAboveMax = 12000;
    /// PLC defaults at power-up (the console must not rely on them).
    std::int32_t vmax = 0, amax = 0, jmax = 0, ferror = 0;
};

struct PlcSimOptions {
    QString bindAddress = QStringLiteral("127.0.0.1");
    std::uint16_t port = 0;            ///< 0: any free port (see PlcSimulator::port())
    std::uint64_t seed = 1;            ///< start positions and encoder offsets
    int cyclePeriodUs = 1000;          ///< motion task period: 1000 or 2000
    double plantLagS = 0.003;          ///< first-order lag between setpoint and axis [s]
    std::int32_t encoderOffsetRange = 400000; ///< unknown offset uniform in ±range before homing
    int maxConnections = 8;            ///< ≥ 4 simultaneous clients
    std::uint16_t icdVersion = icd::kVersion; ///< reported ICD_VERSION (tests of the refusal)
    bool log = false;                  ///< log connections, commands and faults (qInfo, stderr)
    /// Explicit physical start positions [units] instead of the seeded random ones.
    std::optional<std::array<std::int32_t, 3>> startPosition;
    /// Defaults match resources/config/default-config.json (q1 −180..180°, home −175°; q2 0..471.24
    /// mm, home 5 mm; q3 0..300 mm, home 5 mm).
    std::array<PlcSimAxisLayout, 3> axes = defaultLayout();

    static std::array<PlcSimAxisLayout, 3> defaultLayout();
};

/// Faults that can be injected (test API and plc-sim --fault).
enum class PlcSimFault {
    DriveFault,     ///< drive of `axis` faults (FAULT 6) while set
    LimitNegative,  ///< negative limit switch of `axis` forced active while set (FAULT 3 on the edge)
    LimitPositive,  ///< positive limit switch forced active
    EncoderLoss,    ///< encoder of `axis` lost (frozen) while set (FAULT 9)
    /// The home sensor of `axis` never switches: it reads active wherever the axis is, while set
    /// (HZ-019). A HOME then backs the axis off the "sensor" without end — no fault of its own;
    /// only the positive limit switch, the whole travel away, would stop it.
    HomeSensorStuck,
};

/// Defects of a faulty PLC program, for the self-test to catch (not faults of the plant).
enum class PlcSimDefect {
    NoWatchdog,   ///< HEARTBEAT unchanged never trips WATCHDOG
    NoSoftLimits, ///< a MOVE outside [SOFT_MIN, SOFT_MAX] is accepted (no CMD_RESULT 4)
    NoSoftMin,    ///< only SOFT_MAX is checked: a MOVE below SOFT_MIN is accepted
};

class PlcSimulator final {
public:
    explicit PlcSimulator(PlcSimOptions options = {});
    ~PlcSimulator();
    PlcSimulator(const PlcSimulator &) = delete;
    PlcSimulator &operator=(const PlcSimulator &) = delete;

    /// Binds, listens and starts the server and motion threads. false + message on failure.
    bool start(QString *error = nullptr);
    /// Stops both threads and closes every connection. Idempotent.
    void stop();
    bool isRunning() const;
    /// The port actually listened on (valid after start()).
    std::uint16_t port() const;

    // --- fault injection (thread-safe, effective within one motion cycle) ---------------------
    void setFault(PlcSimFault fault, int axis, bool active);
    /// Adds offset + amplitude·sin(2π·frequency·t) [units, Hz] to the encoder of `axis`
    /// (0, 0 turns it off).
    void setEncoderDisturbance(int axis, double offsetUnits, double amplitudeUnits = 0.0,
                               double frequencyHz = 0.0);
    /// The server keeps reading but answers nothing.
    void setFrozen(bool frozen);
    /// Answers, but the input image stops changing (motion continues inside).
    void setStaleImage(bool stale);
    /// Gives the simulated PLC program a defect (PlcSimDefect) while \a active.
    void setDefect(PlcSimDefect defect, bool active);
    /// Closes every client connection now.
    void dropConnections();
    /// Delays every answer by `ms` [ms].
    void setLatencyMs(int ms);

    // --- inspection (thread-safe copies) -------------------------------------------------------
    std::array<std::uint16_t, icd::kInputCount> inputImage() const;
    std::array<std::uint16_t, icd::kHoldingCount> holdingRegisters() const;
    /// When a write of the master last set CMD bit \a bit (0 → 1), as the server received it
    /// (steady clock; epoch when never): where latency is measured, not by polling.
    std::chrono::steady_clock::time_point commandBitSetAt(int bit) const;
    /// When a write of the master last changed the TARGET registers (steady clock).
    std::chrono::steady_clock::time_point targetsChangedAt() const;
    /// Physical axis positions [units] (what the encoder shows once homed with HOME_OFFSET =
    /// homeSensorEdge; with another HOME_OFFSET the encoder reads physical + HOME_OFFSET − edge).
    std::array<double, 3> physicalPosition() const;
    int connectionCount() const;
    std::uint64_t cycles() const;

private:
    struct Impl;
    std::unique_ptr<Impl> d;
};

} // namespace sc::drivers
