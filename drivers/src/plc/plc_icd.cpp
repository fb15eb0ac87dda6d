#include "sc/drivers/plc_icd.h"
#include "sc/drivers/plc_parameters.h"

#include <cmath>
#include <limits>

namespace sc::drivers {

namespace icd {

QString describe(CmdResult r)
{
    switch (r) {
    case CmdResult::Accepted: return QStringLiteral("accepted");
    case CmdResult::Busy: return QStringLiteral("refused because BUSY or STREAMING");
    case CmdResult::NotEnabled: return QStringLiteral("refused because not enabled or STOP is set");
    case CmdResult::InFault: return QStringLiteral("refused because in FAULT");
    case CmdResult::OutOfRange:
        return QStringLiteral("refused: a target outside [SOFT_MIN, SOFT_MAX] (or, for STREAM, too far from the setpoint)");
    case CmdResult::InvalidCombination:
        return QStringLiteral("refused: invalid combination (e.g. HOME and MOVE together, an empty AXIS_MASK)");
    case CmdResult::NotHomed: return QStringLiteral("refused: axis not homed");
    }
    return QStringLiteral("unknown CMD_RESULT %1").arg(static_cast<int>(r));
}

QString describe(FaultCode f)
{
    switch (f) {
    case FaultCode::None: return QStringLiteral("none");
    case FaultCode::Watchdog: return QStringLiteral("watchdog: HEARTBEAT unchanged for longer than WATCHDOG_MS");
    case FaultCode::FollowingError: return QStringLiteral("following error: |SETPOINT_POS - ACTUAL_POS| > FERROR");
    case FaultCode::HardLimit: return QStringLiteral("hard limit switch");
    case FaultCode::EmergencyStop: return QStringLiteral("emergency stop");
    case FaultCode::DriveFault: return QStringLiteral("drive fault");
    case FaultCode::EncoderLoss: return QStringLiteral("encoder loss");
    }
    return QStringLiteral("unknown FAULT_CODE %1").arg(static_cast<int>(f));
}

QString describe(ModbusException e)
{
    switch (e) {
    case ModbusException::IllegalFunction: return QStringLiteral("exception 01 ILLEGAL FUNCTION");
    case ModbusException::IllegalDataAddress:
        return QStringLiteral("exception 02 ILLEGAL DATA ADDRESS (address outside the tables, or half an int32)");
    case ModbusException::IllegalDataValue:
        return QStringLiteral("exception 03 ILLEGAL DATA VALUE (a value outside its range; nothing changed)");
    case ModbusException::ServerDeviceBusy:
        return QStringLiteral("exception 06 SERVER DEVICE BUSY (another master owns the holding registers, or WATCHDOG_MS changed while ENABLED)");
    }
    return QStringLiteral("Modbus exception %1").arg(static_cast<int>(e));
}

std::optional<CmdResult> toCmdResult(std::uint16_t raw)
{
    switch (raw) {
    case 0: case 1: case 2: case 3: case 4: case 7: case 8: return static_cast<CmdResult>(raw);
    default: return std::nullopt;
    }
}

std::optional<FaultCode> toFaultCode(std::uint16_t raw)
{
    switch (raw) {
    case 0: case 1: case 2: case 3: case 5: case 6: case 9: return static_cast<FaultCode>(raw);
    default: return std::nullopt;
    }
}

} // namespace icd

std::optional<std::int32_t> siToUnits(double si)
{
    if (!std::isfinite(si))
        return std::nullopt;
    const double units = std::round(si * icd::kUnitsPerSi);
    if (units < static_cast<double>(std::numeric_limits<std::int32_t>::min())
        || units > static_cast<double>(std::numeric_limits<std::int32_t>::max()))
        return std::nullopt;
    return static_cast<std::int32_t>(units);
}

PlcParameters PlcParameters::fromRobot(const core::RobotParams &robot, int watchdogMs)
{
    PlcParameters p;
    p.watchdogMs = watchdogMs;
    for (int i = 0; i < icd::kAxisCount; ++i) {
        const core::JointLimits &j = robot.joints[static_cast<std::size_t>(i)];
        p.axes[static_cast<std::size_t>(i)] = {j.maxVelocity, j.maxAcceleration, j.maxJerk, j.softMin,
                                               j.softMax, j.homeOffset, j.maxFollowingError};
    }
    return p;
}

void PlcParameterImage::store(std::array<std::uint16_t, icd::kHoldingCount> &h) const
{
    h[icd::hr::WatchdogMs] = watchdogMs;
    for (std::size_t i = 0; i < 3; ++i) {
        const int o = static_cast<int>(2 * i);
        icd::putI32(&h[static_cast<std::size_t>(icd::hr::Vmax + o)], vmax[i]);
        icd::putI32(&h[static_cast<std::size_t>(icd::hr::Amax + o)], amax[i]);
        icd::putI32(&h[static_cast<std::size_t>(icd::hr::Jmax + o)], jmax[i]);
        icd::putI32(&h[static_cast<std::size_t>(icd::hr::SoftMin + o)], softMin[i]);
        icd::putI32(&h[static_cast<std::size_t>(icd::hr::SoftMax + o)], softMax[i]);
        icd::putI32(&h[static_cast<std::size_t>(icd::hr::HomeOffset + o)], homeOffset[i]);
        icd::putI32(&h[static_cast<std::size_t>(icd::hr::Ferror + o)], ferror[i]);
    }
}

PlcParameterImage PlcParameterImage::load(const std::array<std::uint16_t, icd::kHoldingCount> &h)
{
    PlcParameterImage p;
    p.watchdogMs = h[icd::hr::WatchdogMs];
    for (std::size_t i = 0; i < 3; ++i) {
        const int o = static_cast<int>(2 * i);
        p.vmax[i] = icd::getI32(&h[static_cast<std::size_t>(icd::hr::Vmax + o)]);
        p.amax[i] = icd::getI32(&h[static_cast<std::size_t>(icd::hr::Amax + o)]);
        p.jmax[i] = icd::getI32(&h[static_cast<std::size_t>(icd::hr::Jmax + o)]);
        p.softMin[i] = icd::getI32(&h[static_cast<std::size_t>(icd::hr::SoftMin + o)]);
        p.softMax[i] = icd::getI32(&h[static_cast<std::size_t>(icd::hr::SoftMax + o)]);
        p.homeOffset[i] = icd::getI32(&h[static_cast<std::size_t>(icd::hr::HomeOffset + o)]);
        p.ferror[i] = icd::getI32(&h[static_cast<std::size_t>(icd::hr::Ferror + o)]);
    }
    return p;
}

PlcParameters PlcParameterImage::toSi() const
{
    PlcParameters p;
    p.watchdogMs = watchdogMs;
    for (std::size_t i = 0; i < 3; ++i)
        p.axes[i] = {unitsToSi(vmax[i]), unitsToSi(amax[i]), unitsToSi(jmax[i]), unitsToSi(softMin[i]),
                     unitsToSi(softMax[i]), unitsToSi(homeOffset[i]), unitsToSi(ferror[i])};
    return p;
}

std::variant<PlcParameterImage, QString> toParameterImage(const PlcParameters &p,
                                                          const core::RobotParams &robot)
{
    PlcParameterImage img;
    if (p.watchdogMs < icd::kWatchdogMin || p.watchdogMs > icd::kWatchdogMax)
        return QStringLiteral("WATCHDOG_MS %1 outside 50..1000").arg(p.watchdogMs);
    img.watchdogMs = static_cast<std::uint16_t>(p.watchdogMs);
    static const char *const kAxis[3] = {"Q1", "Q2", "Q3"};
    for (std::size_t i = 0; i < 3; ++i) {
        const PlcAxisParameters &a = p.axes[i];
        auto conv = [&](const char *name, double si, std::int64_t lo, std::int64_t hi,
                        std::int32_t &out) -> QString {
            const auto u = siToUnits(si);
            if (!u || *u < lo || *u > hi)
                return QStringLiteral("%1_%2 = %3 (SI) outside %4..%5 ICD units")
                    .arg(QLatin1String(name), QLatin1String(kAxis[i])).arg(si).arg(lo).arg(hi);
            out = *u;
            return {};
        };
        const core::JointLimits &j = robot.joints[i];
        const auto tmin = siToUnits(j.travelMin), tmax = siToUnits(j.travelMax);
        if (!tmin || !tmax || *tmin > *tmax)
            return QStringLiteral("axis %1 travel invalid").arg(QLatin1String(kAxis[i]));
        QString e;
        if (!(e = conv("VMAX", a.maxVelocity, icd::kVmaxMin, icd::kVmaxMax, img.vmax[i])).isEmpty()) return e;
        if (!(e = conv("AMAX", a.maxAcceleration, icd::kAmaxMin, icd::kAmaxMax, img.amax[i])).isEmpty()) return e;
        if (!(e = conv("JMAX", a.maxJerk, icd::kJmaxMin, icd::kJmaxMax, img.jmax[i])).isEmpty()) return e;
        if (!(e = conv("SOFT_MIN", a.softMin, *tmin, *tmax, img.softMin[i])).isEmpty()) return e;
        if (!(e = conv("SOFT_MAX", a.softMax, *tmin, *tmax, img.softMax[i])).isEmpty()) return e;
        if (!(e = conv("HOME_OFFSET", a.homeOffset, *tmin, *tmax, img.homeOffset[i])).isEmpty()) return e;
        if (!(e = conv("FERROR", a.maxFollowingError, icd::kFerrorMin, icd::kFerrorMax, img.ferror[i])).isEmpty()) return e;
        if (img.softMin[i] > img.softMax[i])
            return QStringLiteral("SOFT_MIN_%1 > SOFT_MAX_%1").arg(QLatin1String(kAxis[i]));
    }
    return img;
}

} // namespace sc::drivers
