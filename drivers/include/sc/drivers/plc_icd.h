#pragma once
/// \file plc_icd.h
/// ICD-PLC v1 (/work/shared/icd/plc-modbus.md, docs/plc-link.md): register map, bits, result and
/// fault codes with their meaning in words, 32-bit helpers (high word first) and the SI ↔ ICD unit
/// conversion. Shared by sc::drivers::PlcClient and sc::drivers::PlcSimulator so that both sides
/// use one definition of the contract.

#include <QString>

#include <array>
#include <cstdint>
#include <optional>

namespace sc::drivers::icd {

inline constexpr int kVersion = 1;
inline constexpr int kUnitId = 1;
inline constexpr int kDefaultSimPort = 1502;
inline constexpr int kHoldingCount = 58; ///< holding registers 0..57
inline constexpr int kInputCount = 44;   ///< input registers 0..43
inline constexpr int kAxisCount = 3;

/// Holding register addresses (0-based protocol addresses).
namespace hr {
inline constexpr int Cmd = 0;
inline constexpr int Heartbeat = 1;
inline constexpr int WatchdogMs = 2;
inline constexpr int AxisMask = 3;
inline constexpr int SyncMode = 4;
inline constexpr int Profile = 5;
inline constexpr int CmdSeq = 6;
inline constexpr int Reserved7 = 7;   ///< 7..9 must be 0
inline constexpr int Target = 10;     ///< int32 ×3
inline constexpr int Vmax = 16;       ///< int32 ×3
inline constexpr int Amax = 22;       ///< int32 ×3
inline constexpr int Jmax = 28;       ///< int32 ×3
inline constexpr int SoftMin = 34;    ///< int32 ×3
inline constexpr int SoftMax = 40;    ///< int32 ×3
inline constexpr int HomeOffset = 46; ///< int32 ×3
inline constexpr int Ferror = 52;     ///< int32 ×3
inline constexpr int FirstInt32 = 10; ///< registers ≥ this are int32 pairs starting at even offsets
} // namespace hr

/// Input register addresses.
namespace ir {
inline constexpr int Status = 0;
inline constexpr int FaultCode = 1;
inline constexpr int HeartbeatEcho = 2;
inline constexpr int AxisHomed = 3;
inline constexpr int LimitSwitch = 4;
inline constexpr int HomeSensor = 5;
inline constexpr int AxisBusy = 6;
inline constexpr int AxisFault = 7;
inline constexpr int PlcTimeMs = 8;   ///< uint32
inline constexpr int ActualPos = 10;  ///< int32 ×3
inline constexpr int ActualVel = 16;
inline constexpr int SetpointPos = 22;
inline constexpr int SetpointVel = 28;
inline constexpr int SetpointAcc = 34;
inline constexpr int PlcCycleUs = 40;
inline constexpr int IcdVersion = 41;
inline constexpr int CmdAck = 42;
inline constexpr int CmdResult = 43;
} // namespace ir

/// CMD bits (holding register 0).
namespace cmd {
inline constexpr std::uint16_t Enable = 1u << 0;
inline constexpr std::uint16_t Home = 1u << 1;
inline constexpr std::uint16_t Move = 1u << 2;
inline constexpr std::uint16_t Stop = 1u << 3;
inline constexpr std::uint16_t Reset = 1u << 4;
inline constexpr std::uint16_t Stream = 1u << 5;
inline constexpr std::uint16_t Estop = 1u << 6;
inline constexpr std::uint16_t ValidMask = 0x7F;
} // namespace cmd

/// STATUS bits (input register 0).
namespace status {
inline constexpr std::uint16_t Enabled = 1u << 0;
inline constexpr std::uint16_t Homed = 1u << 1;
inline constexpr std::uint16_t Busy = 1u << 2;
inline constexpr std::uint16_t InPosition = 1u << 3;
inline constexpr std::uint16_t Fault = 1u << 4;
inline constexpr std::uint16_t Estop = 1u << 5;
inline constexpr std::uint16_t Watchdog = 1u << 6;
inline constexpr std::uint16_t Streaming = 1u << 7;
inline constexpr std::uint16_t Homing = 1u << 8;
inline constexpr std::uint16_t LimitClamp = 1u << 9;
inline constexpr std::uint16_t Brakes = 1u << 10;
} // namespace status

/// Register ranges.
inline constexpr int kWatchdogMin = 50, kWatchdogMax = 1000, kWatchdogDefault = 200;
inline constexpr std::int64_t kVmaxMin = 1, kVmaxMax = 2'000'000;
inline constexpr std::int64_t kAmaxMin = 1, kAmaxMax = 20'000'000;
inline constexpr std::int64_t kJmaxMin = 1, kJmaxMax = 2'000'000'000;
inline constexpr std::int64_t kFerrorMin = 1, kFerrorMax = 100'000;
inline constexpr std::int64_t kStreamEngageMax = 5'000; ///< |TARGET − SETPOINT| to engage STREAM
inline constexpr std::int64_t kInPositionWindow = 10;   ///< units

/// CMD_RESULT (input register 43).
enum class CmdResult : std::uint16_t {
    Accepted = 0,
    Busy = 1,               ///< refused: BUSY or STREAMING
    NotEnabled = 2,         ///< refused: not enabled, or STOP set
    InFault = 3,            ///< refused: in FAULT
    OutOfRange = 4,         ///< refused: target outside the soft limits / too far for STREAM
    InvalidCombination = 7, ///< refused: e.g. HOME and MOVE together, empty AXIS_MASK
    NotHomed = 8,           ///< refused: axis not homed
};

/// FAULT_CODE (input register 1).
enum class FaultCode : std::uint16_t {
    None = 0,
    Watchdog = 1,
    FollowingError = 2,
    HardLimit = 3,
    EmergencyStop = 5,
    DriveFault = 6,
    EncoderLoss = 9,
};

/// Modbus exception codes the PLC answers with.
enum class ModbusException : std::uint16_t {
    IllegalFunction = 1,
    IllegalDataAddress = 2,
    IllegalDataValue = 3,
    ServerDeviceBusy = 6,
};

/// The ICD's meaning in words. Unknown codes say so with the number.
QString describe(CmdResult r);
QString describe(FaultCode f);
QString describe(ModbusException e);
/// Known code → enum, unknown → nothing.
std::optional<CmdResult> toCmdResult(std::uint16_t raw);
std::optional<FaultCode> toFaultCode(std::uint16_t raw);

/// int32 / uint32 in two registers, high word first (ABCD).
inline std::uint32_t getU32(const std::uint16_t *regs)
{
    return (static_cast<std::uint32_t>(regs[0]) << 16) | static_cast<std::uint32_t>(regs[1]);
}
inline std::int32_t getI32(const std::uint16_t *regs)
{
    return static_cast<std::int32_t>(getU32(regs));
}
inline void putU32(std::uint16_t *regs, std::uint32_t v)
{
    regs[0] = static_cast<std::uint16_t>(v >> 16);
    regs[1] = static_cast<std::uint16_t>(v & 0xFFFFu);
}
inline void putI32(std::uint16_t *regs, std::int32_t v) { putU32(regs, static_cast<std::uint32_t>(v)); }

/// SI (rad, m and their derivatives) per ICD unit (µrad, µm, ...): all three axes use 1e-6.
inline constexpr double kSiPerUnit = 1e-6;
inline constexpr double kUnitsPerSi = 1e6;

/// Axis travel of the default robot in ICD units (the simulator's mechanical travel).
struct AxisTravel {
    std::int32_t min = 0;
    std::int32_t max = 0;
};

} // namespace sc::drivers::icd
