#include "validation_run.h"

#include "validation_plot.h"

#include "console_system.h"

#include "sc/core/joint_plan.h"
#include "sc/core/kinematics.h"
#include "sc/drivers/plc_client.h"
#include "sc/drivers/control_loop.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/plc_simulator.h"

#include <QCoreApplication>
#include <QDateTime>
#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QSaveFile>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <numbers>
#include <thread>
#include <vector>

namespace sc::app {
namespace {

using namespace std::chrono_literals;

constexpr std::array<const char *, 3> kJointNames{"q1", "q2", "q3"};
constexpr std::array<const char *, 3> kQuantityNames{"position", "velocity", "acceleration"};
/// Measured velocity: central difference of ACTUAL_POS over ±kDifferenceHalfWidth samples; measured
/// acceleration: the same central difference of that velocity, then a centred moving average over
/// kAccelerationWindow samples (odd). The ±2-sample baseline (40 ms at 100 Hz) keeps the 1 ms
/// resolution of PLC_TIME_MS from showing as velocity noise.
constexpr int kDifferenceHalfWidth = 2;
constexpr int kAccelerationWindow = 5;
/// Rest recorded before the first and after the last MOVE of a run [s].
constexpr double kLeadInS = 0.3;
constexpr double kLeadOutS = 0.5;

/// SI → display unit factor of a joint: deg for q1, mm for q2/q3.
double displayScale(int joint) { return joint == 0 ? 180.0 / std::numbers::pi : 1000.0; }
QString displayUnit(int joint) { return joint == 0 ? QStringLiteral("deg") : QStringLiteral("mm"); }

/// One PLC image as recorded.
struct Sample {
    std::uint32_t plcTimeMs = 0;
    Eigen::Vector3d actualPosition = Eigen::Vector3d::Zero();
    Eigen::Vector3d actualVelocity = Eigen::Vector3d::Zero();
    Eigen::Vector3d setpointPosition = Eigen::Vector3d::Zero();
    std::uint16_t cmdAck = 0, cmdResult = 0, faultCode = 0;
    std::uint8_t axisBusy = 0, axisFault = 0;
    bool fault = false;
};

/// Collects every distinct PLC image (deduplicated by PLC_TIME_MS) while armed. Fed from the
/// PlcClient worker thread through a direct connection.
class Recorder {
public:
    void push(const drivers::PlcSnapshot &s)
    {
        if (!s.valid)
            return;
        std::lock_guard lock(m_mutex);
        if (!m_armed || (!m_samples.empty() && m_samples.back().plcTimeMs == s.plcTimeMs))
            return;
        Sample x;
        x.plcTimeMs = s.plcTimeMs;
        x.actualPosition = s.actualPosition;
        x.actualVelocity = s.actualVelocity;
        x.setpointPosition = s.setpointPosition;
        x.cmdAck = s.cmdAck;
        x.cmdResult = s.cmdResult;
        x.faultCode = s.faultCode;
        x.axisBusy = s.axisBusy;
        x.axisFault = s.axisFault;
        x.fault = s.fault;
        m_samples.push_back(x);
    }
    void arm()
    {
        std::lock_guard lock(m_mutex);
        m_samples.clear();
        m_armed = true;
    }
    std::vector<Sample> disarm()
    {
        std::lock_guard lock(m_mutex);
        m_armed = false;
        return std::move(m_samples);
    }

private:
    std::mutex m_mutex;
    bool m_armed = false;
    std::vector<Sample> m_samples;
};

std::optional<Eigen::Vector3d> parsePointMm(const QString &text, QString *error)
{
    const QStringList parts = text.split(QLatin1Char(','));
    if (parts.size() != 3) {
        *error = QStringLiteral("'%1' is not X,Y,Z (three numbers in mm separated by commas)").arg(text);
        return std::nullopt;
    }
    Eigen::Vector3d p;
    for (int i = 0; i < 3; ++i) {
        bool ok = false;
        const double v = parts[i].trimmed().toDouble(&ok);
        if (!ok || !std::isfinite(v)) {
            *error = QStringLiteral("'%1': component %2 ('%3') is not a number").arg(text).arg(i + 1).arg(parts[i]);
            return std::nullopt;
        }
        p[i] = v / 1000.0;
    }
    return p;
}

QString mm(const Eigen::Vector3d &p)
{
    return QStringLiteral("(%1, %2, %3) mm")
        .arg(p.x() * 1000.0, 0, 'f', 4)
        .arg(p.y() * 1000.0, 0, 'f', 4)
        .arg(p.z() * 1000.0, 0, 'f', 4);
}

QJsonArray jsonMm(const Eigen::Vector3d &p)
{
    return QJsonArray{p.x() * 1000.0, p.y() * 1000.0, p.z() * 1000.0};
}

/// Resolves a tip point to joints, with the reason when it cannot be reached.
std::optional<std::array<double, 3>> jointsFor(const core::Kinematics &kin, const Eigen::Vector3d &tip,
                                               const char *name, QString *error)
{
    const core::IkResult ik = kin.inverse(tip, core::LimitSet::Soft);
    if (ik.status != core::KinematicsStatus::Ok) {
        QString what = QString::fromUtf8(core::describe(ik.status));
        if (ik.joint >= 0)
            what += QStringLiteral(" (joint %1)").arg(QLatin1String(kJointNames[ik.joint]));
        *error = QStringLiteral("%1 %2 cannot be reached: %3").arg(QLatin1String(name), mm(tip), what);
        return std::nullopt;
    }
    return std::array<double, 3>{ik.q[0], ik.q[1], ik.q[2]};
}

QString maskJoints(std::uint8_t mask)
{
    QStringList names;
    for (int j = 0; j < 3; ++j)
        if (mask & (1u << j))
            names << QLatin1String(kJointNames[j]);
    return names.join(QLatin1Char('+'));
}

/// A step as executed: its CMD_SEQ and where it sits in PLC time.
struct ExecutedStep {
    const core::PlanStep *plan = nullptr;
    bool sent = false;        ///< false for a zero-length step (no MOVE needed)
    std::uint16_t seq = 0;
    double startS = NAN;      ///< aligned start [s, run time base]
    double ackS = NAN;        ///< first image with CMD_ACK = seq [s]
    double measuredS = NAN;   ///< measured duration [s] (NaN: never settled)
    std::array<double, 3> jointS{NAN, NAN, NAN}; ///< when each moved joint settled [s from start]
};

struct RunResult {
    QString name;
    bool pass = false;
    QStringList failures;     ///< "q2 position", "step 2 (q2) duration", "tip", ...
    QStringList failingJoints;
    QJsonObject json;
};

/// Outcome of executing one run on the PLC.
struct Execution {
    std::vector<Sample> samples;
    std::vector<ExecutedStep> steps;
    QString abortReason;      ///< empty when every step completed
    QStringList abortJoints;  ///< the joints the PLC named (AXIS_FAULT)
};

QString profileName(core::ProfileKind kind)
{
    return kind == core::ProfileKind::SCurve ? QStringLiteral("jerk-limited S-curve (PROFILE 1)")
                                             : QStringLiteral("trapezoidal (PROFILE 0)");
}

double elapsedS(std::uint32_t t, std::uint32_t t0)
{
    return static_cast<std::int32_t>(t - t0) / 1000.0;
}

class Validation {
public:
    Validation(const ConsoleOptions &options, const drivers::Config &config, QTextStream &out,
               QTextStream &err, const ValidationOverrides &overrides)
        : m_options(options), m_config(config), m_out(out), m_err(err), m_overrides(overrides),
          m_kin(config.robot)
    {
    }

    int run();

private:
    int fail(const QString &message)
    {
        m_err << "validation: " << message << Qt::endl;
        return 2;
    }
    bool waitCommand(const drivers::PlcTicket &ticket, const char *what, QString *error);
    bool waitIdle(std::uint16_t seq, std::uint8_t mask, std::chrono::milliseconds timeout, QString *error,
                  QStringList *faultJoints = nullptr);
    Execution execute(const core::JointPlan &plan, core::ProfileKind kind);
    RunResult analyse(const QString &name, const core::JointPlan &plan, core::ProfileKind kind, Execution &exec);
    bool writeOutputs(const RunResult &result, const ValidationSeries &series, const std::vector<double> &t,
                      const std::array<std::array<std::vector<double>, 3>, 3> &planned,
                      const std::array<std::array<std::vector<double>, 3>, 3> &measured,
                      const std::vector<Eigen::Vector3d> &tips, QString *error);

    const ConsoleOptions &m_options;
    const drivers::Config &m_config;
    QTextStream &m_out;
    QTextStream &m_err;
    ValidationOverrides m_overrides;
    core::Kinematics m_kin;
    Eigen::Vector3d m_from, m_to;
    std::array<double, 3> m_qFrom{}, m_qTo{};
    Recorder m_recorder; // outlives the client, whose worker feeds it
    std::unique_ptr<drivers::PlcSimulator> m_sim;
    std::unique_ptr<drivers::PlcClient> m_client;
    QDir m_dir;
    std::optional<SimulatedFault> m_fault;
};

bool Validation::waitCommand(const drivers::PlcTicket &ticket, const char *what, QString *error)
{
    const drivers::PlcError e = m_client->waitFor(ticket, 3000ms);
    if (!e.ok()) {
        *error = QStringLiteral("%1 failed: %2").arg(QLatin1String(what), e.describe());
        return false;
    }
    return true;
}

bool Validation::waitIdle(std::uint16_t seq, std::uint8_t mask, std::chrono::milliseconds timeout,
                          QString *error, QStringList *faultJoints)
{
    drivers::PlcSnapshot last;
    const bool ok = m_client->waitForSnapshot(
        [&](const drivers::PlcSnapshot &s) {
            last = s;
            return s.fault || s.link != drivers::PlcLinkState::Connected
                || (s.cmdAck == seq && (s.axisBusy & mask) == 0 && !s.busy);
        },
        timeout);
    if (!ok) {
        *error = QStringLiteral("the PLC did not finish within %1 s").arg(timeout.count() / 1000.0);
        return false;
    }
    if (last.fault) {
        QStringList joints;
        for (int j = 0; j < 3; ++j)
            if (last.axisFault & (1u << j))
                joints << QLatin1String(kJointNames[j]);
        if (faultJoints)
            *faultJoints = joints;
        *error = QStringLiteral("PLC fault %1 (%2) on %3")
                     .arg(last.faultCode)
                     .arg(last.describeFault(), joints.isEmpty() ? QStringLiteral("no axis named") : joints.join(QStringLiteral(", ")));
        return false;
    }
    if (last.link != drivers::PlcLinkState::Connected) {
        *error = QStringLiteral("PLC link lost: %1").arg(last.linkReason);
        return false;
    }
    return true;
}

Execution Validation::execute(const core::JointPlan &plan, core::ProfileKind kind)
{
    Execution exec;
    m_recorder.arm();
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(kLeadInS * 1000)));
    for (const core::PlanStep &step : plan.steps) {
        ExecutedStep x;
        x.plan = &step;
        if (step.move.duration <= 0.0) {
            exec.steps.push_back(x);
            continue;
        }
        const bool sync = std::popcount(step.move.mask) > 1;
        const drivers::PlcTicket ticket =
            m_client->move(step.to, kind, sync, step.move.mask);
        QString error;
        if (!waitCommand(ticket, "MOVE", &error)) {
            exec.abortReason = QStringLiteral("step %1 (%2): %3").arg(exec.steps.size() + 1).arg(maskJoints(step.move.mask), error);
            exec.steps.push_back(x);
            break;
        }
        x.sent = true;
        x.seq = static_cast<std::uint16_t>(ticket.id);
        exec.steps.push_back(x);
        const auto timeout = std::chrono::milliseconds(static_cast<int>(step.move.duration * 2000.0) + 5000);
        if (!waitIdle(x.seq, step.move.mask, timeout, &error, &exec.abortJoints)) {
            exec.abortReason = QStringLiteral("step %1 (%2): %3").arg(exec.steps.size()).arg(maskJoints(step.move.mask), error);
            break;
        }
        // Let the plant settle before the next step, as an operator would; the settle time is part
        // of the measured duration, the gap is rest in both curves.
        std::this_thread::sleep_for(100ms);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(kLeadOutS * 1000)));
    exec.samples = m_recorder.disarm();
    return exec;
}

/// d/dt by central differences between samples k − h and k + h over their own PLC times
/// (narrower at the ends).
std::vector<double> centralDifference(const std::vector<double> &t, const std::vector<double> &x,
                                      std::size_t h = kDifferenceHalfWidth)
{
    const std::size_t n = t.size();
    std::vector<double> out(n, 0.0);
    for (std::size_t k = 0; k < n; ++k) {
        const std::size_t a = k >= h ? k - h : 0;
        const std::size_t b = k + h < n ? k + h : n - 1;
        const double dt = t[b] - t[a];
        out[k] = dt > 0.0 ? (x[b] - x[a]) / dt : 0.0;
    }
    return out;
}

/// Centred moving average over `window` samples (odd), truncated at the ends.
std::vector<double> movingAverage(const std::vector<double> &x, int window)
{
    const auto n = static_cast<std::ptrdiff_t>(x.size());
    const int h = window / 2;
    std::vector<double> out(x.size(), 0.0);
    for (std::ptrdiff_t k = 0; k < n; ++k) {
        double sum = 0.0;
        int count = 0;
        for (std::ptrdiff_t i = std::max<std::ptrdiff_t>(0, k - h); i <= std::min<std::ptrdiff_t>(n - 1, k + h); ++i) {
            sum += x[static_cast<std::size_t>(i)];
            ++count;
        }
        out[static_cast<std::size_t>(k)] = count ? sum / count : 0.0;
    }
    return out;
}

RunResult Validation::analyse(const QString &name, const core::JointPlan &plan, core::ProfileKind kind,
                              Execution &exec)
{
    RunResult r;
    r.name = name;
    const auto &vs = m_config.validation;
    const std::vector<Sample> &s = exec.samples;
    const std::array<core::AxisLimits, 3> limits = core::axisLimits(m_config.robot);
    const std::uint32_t t0 = s.empty() ? 0 : s.front().plcTimeMs;
    std::vector<double> t(s.size());
    for (std::size_t k = 0; k < s.size(); ++k)
        t[k] = elapsedS(s[k].plcTimeMs, t0);

    // --- align every sent step: CMD_ACK, then the sub-cycle start that best fits the setpoint ---
    const double readPeriod = 1.0 / std::max(1, m_config.plc.cycleHz);
    double cursor = t.empty() ? 0.0 : kLeadInS;
    for (ExecutedStep &x : exec.steps) {
        if (!x.sent) {
            x.startS = cursor;
            x.measuredS = 0.0;
            continue;
        }
        std::size_t ack = s.size();
        for (std::size_t k = 0; k < s.size(); ++k)
            if (s[k].cmdAck == x.seq) {
                ack = k;
                break;
            }
        if (ack == s.size())
            continue;
        x.ackS = t[ack];
        const core::MultiAxisMove &mv = x.plan->move;
        double best = x.ackS, bestCost = INFINITY;
        for (double delta = -0.005; delta <= 3.0 * readPeriod + 1e-9; delta += 0.00025) {
            const double start = x.ackS - delta;
            double cost = 0.0;
            for (std::size_t k = ack; k < s.size() && t[k] <= start + mv.duration; ++k) {
                const auto p = mv.sample(t[k] - start);
                for (int j = 0; j < 3; ++j)
                    if (mv.mask & (1u << j)) {
                        const double e = (s[k].setpointPosition[j] - p[j].position) / limits[j].maxVelocity;
                        cost += e * e;
                    }
            }
            if (cost < bestCost) {
                bestCost = cost;
                best = start;
            }
        }
        x.startS = best;
        // Measured end of each moved joint: its axis no longer busy and its measured position within
        // its position tolerance of the target; the step ends when the last joint does.
        x.measuredS = 0.0;
        for (int j = 0; j < 3; ++j) {
            if (!(mv.mask & (1u << j)))
                continue;
            for (std::size_t k = ack; k < s.size(); ++k)
                if ((s[k].axisBusy & (1u << j)) == 0
                    && std::abs(s[k].actualPosition[j] - x.plan->to[j]) <= vs.positionTolerance[j]) {
                    x.jointS[j] = t[k] - x.startS;
                    break;
                }
            x.measuredS = std::max(x.measuredS, x.jointS[j]); // NaN propagates: never settled
            if (std::isnan(x.jointS[j]))
                x.measuredS = NAN;
        }
        cursor = std::isfinite(x.measuredS) ? x.startS + x.measuredS : x.startS + mv.duration;
    }

    // --- planned at the sample times: the current step's move, from its aligned start ---
    const std::size_t n = s.size();
    std::array<std::array<std::vector<double>, 3>, 3> planned, measured;
    for (int j = 0; j < 3; ++j)
        for (int q = 0; q < 3; ++q) {
            planned[j][q].assign(n, 0.0);
            measured[j][q].assign(n, 0.0);
        }
    for (std::size_t k = 0; k < n; ++k) {
        const ExecutedStep *current = nullptr;
        for (const ExecutedStep &x : exec.steps)
            if (x.sent && std::isfinite(x.startS) && t[k] >= x.startS)
                current = &x;
        const std::array<core::MotionSample, 3> p =
            current ? current->plan->move.sample(t[k] - current->startS) : plan.sample(-1.0);
        for (int j = 0; j < 3; ++j) {
            planned[j][0][k] = p[j].position;
            planned[j][1][k] = p[j].velocity;
            planned[j][2][k] = p[j].acceleration;
            measured[j][0][k] = s[k].actualPosition[j];
        }
    }
    for (int j = 0; j < 3; ++j) {
        measured[j][1] = centralDifference(t, measured[j][0]);
        measured[j][2] = movingAverage(centralDifference(t, measured[j][1]), kAccelerationWindow);
    }

    // --- figures ---
    QJsonArray joints;
    for (int j = 0; j < 3; ++j) {
        const double scale = displayScale(j);
        double peakV = 0.0;
        for (const core::PlanStep &step : plan.steps)
            peakV = std::max(peakV, step.move.axes[j].peakVelocity());
        const double vRef = peakV > 0.0 ? peakV : limits[j].maxVelocity;
        const std::array<double, 3> tolerance{vs.positionTolerance[j], vs.velocityRmsFraction * vRef,
                                              vs.accelerationRmsFraction * limits[j].maxAcceleration};
        QJsonObject jo;
        jo[QStringLiteral("joint")] = QLatin1String(kJointNames[j]);
        jo[QStringLiteral("unit")] = displayUnit(j);
        jo[QStringLiteral("peak_planned_velocity")] = peakV * scale;
        jo[QStringLiteral("acceleration_limit")] = limits[j].maxAcceleration * scale;
        for (int q = 0; q < 3; ++q) {
            double sum = 0.0, maxAbs = 0.0;
            for (std::size_t k = 0; k < n; ++k) {
                const double d = std::abs(planned[j][q][k] - measured[j][q][k]);
                sum += d * d;
                maxAbs = std::max(maxAbs, d);
            }
            const double rms = n ? std::sqrt(sum / n) : NAN;
            const double figure = q == 0 ? maxAbs : rms;
            const bool pass = n > 0 && figure <= tolerance[q];
            QJsonObject f;
            f[QStringLiteral("rms")] = n ? rms * scale : QJsonValue();
            f[QStringLiteral("max")] = n ? maxAbs * scale : QJsonValue();
            f[QStringLiteral("criterion")] = q == 0 ? QStringLiteral("max") : QStringLiteral("rms");
            f[QStringLiteral("tolerance")] = tolerance[q] * scale;
            f[QStringLiteral("pass")] = pass;
            jo[QLatin1String(kQuantityNames[q])] = f;
            if (!pass) {
                const QString unit = displayUnit(j) + (q == 1 ? QStringLiteral("/s") : q == 2 ? QStringLiteral("/s²") : QString());
                r.failures << QStringLiteral("%1 %2 %3 %4 %5 > %6 %5")
                                  .arg(QLatin1String(kJointNames[j]), QLatin1String(kQuantityNames[q]),
                                       q == 0 ? QStringLiteral("max") : QStringLiteral("rms"))
                                  .arg(figure * scale, 0, 'g', 4)
                                  .arg(unit)
                                  .arg(tolerance[q] * scale, 0, 'g', 4);
                if (!r.failingJoints.contains(QLatin1String(kJointNames[j])))
                    r.failingJoints << QLatin1String(kJointNames[j]);
            }
        }
        {
            // Diagnostic only: the PLC's own ACTUAL_VEL against the plan (not a pass criterion).
            double sum = 0.0, maxAbs = 0.0;
            for (std::size_t k = 0; k < n; ++k) {
                const double d = std::abs(planned[j][1][k] - s[k].actualVelocity[j]);
                sum += d * d;
                maxAbs = std::max(maxAbs, d);
            }
            jo[QStringLiteral("plc_actual_velocity")] =
                QJsonObject{{QStringLiteral("rms"), n ? QJsonValue(std::sqrt(sum / n) * scale) : QJsonValue()},
                            {QStringLiteral("max"), n ? QJsonValue(maxAbs * scale) : QJsonValue()}};
        }
        joints.append(jo);
    }

    QJsonArray steps;
    for (std::size_t i = 0; i < exec.steps.size(); ++i) {
        const ExecutedStep &x = exec.steps[i];
        const double plannedS = x.plan->move.duration;
        const double tol = vs.durationFraction * plannedS + vs.durationSlackS;
        const bool pass = std::isfinite(x.measuredS) && std::abs(x.measuredS - plannedS) <= tol;
        QJsonObject so;
        so[QStringLiteral("step")] = static_cast<int>(i + 1);
        so[QStringLiteral("joints")] = maskJoints(x.plan->move.mask);
        so[QStringLiteral("mask")] = x.plan->move.mask;
        so[QStringLiteral("synchronised")] = std::popcount(x.plan->move.mask) > 1;
        so[QStringLiteral("planned_s")] = plannedS;
        so[QStringLiteral("measured_s")] = std::isfinite(x.measuredS) ? QJsonValue(x.measuredS) : QJsonValue();
        so[QStringLiteral("start_s")] = std::isfinite(x.startS) ? QJsonValue(x.startS) : QJsonValue();
        so[QStringLiteral("cmd_ack_s")] = std::isfinite(x.ackS) ? QJsonValue(x.ackS) : QJsonValue();
        QJsonObject settled;
        for (int j = 0; j < 3; ++j)
            if (x.plan->move.mask & (1u << j))
                settled[QLatin1String(kJointNames[j])] = std::isfinite(x.jointS[j]) ? QJsonValue(x.jointS[j]) : QJsonValue();
        so[QStringLiteral("joint_settled_s")] = settled;
        so[QStringLiteral("tolerance_s")] = tol;
        so[QStringLiteral("pass")] = pass;
        steps.append(so);
        if (!pass) {
            r.failures << QStringLiteral("step %1 (%2) duration %3 s vs planned %4 s (tolerance %5 s)")
                              .arg(i + 1)
                              .arg(maskJoints(x.plan->move.mask),
                                   std::isfinite(x.measuredS) ? QString::number(x.measuredS, 'f', 3) : QStringLiteral("never settled"))
                              .arg(plannedS, 0, 'f', 3)
                              .arg(tol, 0, 'f', 3);
            // Name the joints that were late or never settled (all of the step's when not executed).
            for (int j = 0; j < 3; ++j) {
                if (!(x.plan->move.mask & (1u << j)) || r.failingJoints.contains(QLatin1String(kJointNames[j])))
                    continue;
                const bool late = !x.sent || !(std::abs(x.jointS[j] - plannedS) <= tol);
                if (late)
                    r.failingJoints << QLatin1String(kJointNames[j]);
            }
        }
    }
    // Skipped steps (never reached, after an abort) count as failures too.
    for (std::size_t i = exec.steps.size(); i < plan.steps.size(); ++i)
        r.failures << QStringLiteral("step %1 (%2) not executed").arg(i + 1).arg(maskJoints(plan.steps[i].move.mask));

    std::vector<Eigen::Vector3d> tips(n, Eigen::Vector3d::Constant(NAN));
    for (std::size_t k = 0; k < n; ++k) {
        const core::FkResult fk = m_kin.forward(s[k].actualPosition);
        if (fk.status == core::KinematicsStatus::Ok)
            tips[k] = fk.tip;
    }
    QJsonObject tip;
    const Eigen::Vector3d reached = n ? tips.back() : Eigen::Vector3d::Constant(NAN);
    const double distance = (reached - m_to).norm();
    const bool tipPass = std::isfinite(distance) && distance <= vs.tipTolerance;
    tip[QStringLiteral("reached_mm")] = jsonMm(reached);
    tip[QStringLiteral("target_mm")] = jsonMm(m_to);
    tip[QStringLiteral("distance_mm")] = std::isfinite(distance) ? QJsonValue(distance * 1000.0) : QJsonValue();
    tip[QStringLiteral("tolerance_mm")] = vs.tipTolerance * 1000.0;
    tip[QStringLiteral("pass")] = tipPass;
    if (!tipPass)
        r.failures << QStringLiteral("tip reached %1, %2 mm from B (tolerance %3 mm)")
                          .arg(mm(reached))
                          .arg(distance * 1000.0, 0, 'f', 4)
                          .arg(vs.tipTolerance * 1000.0, 0, 'f', 4);

    if (!exec.abortReason.isEmpty()) {
        r.failures.prepend(QStringLiteral("run aborted: %1").arg(exec.abortReason));
        for (const QString &j : exec.abortJoints)
            if (!r.failingJoints.contains(j))
                r.failingJoints << j;
    }
    r.pass = r.failures.isEmpty();

    QJsonObject o;
    o[QStringLiteral("name")] = name;
    o[QStringLiteral("pass")] = r.pass;
    o[QStringLiteral("samples")] = static_cast<int>(n);
    o[QStringLiteral("recorded_s")] = n ? t.back() : 0.0;
    double rate = NAN;
    if (n > 1 && t.back() > 0.0)
        rate = (n - 1) / t.back();
    o[QStringLiteral("sample_rate_hz")] = std::isfinite(rate) ? QJsonValue(rate) : QJsonValue();
    o[QStringLiteral("planned_duration_s")] = plan.duration;
    o[QStringLiteral("profile")] = profileName(kind);
    o[QStringLiteral("joints")] = joints;
    o[QStringLiteral("steps")] = steps;
    o[QStringLiteral("tip")] = tip;
    o[QStringLiteral("failures")] = QJsonArray::fromStringList(r.failures);
    o[QStringLiteral("failing_joints")] = QJsonArray::fromStringList(r.failingJoints);
    if (!exec.abortReason.isEmpty())
        o[QStringLiteral("aborted")] = exec.abortReason;
    r.json = o;

    // --- CSV and plot ---
    ValidationSeries series;
    series.title = QStringLiteral("Validation, %1 run: planned (solid) vs measured (dotted) — %2\nA %3 → B %4, "
                                  "%5, PLC images at %6 Hz")
                       .arg(name, r.pass ? QStringLiteral("PASS") : QStringLiteral("FAIL"), mm(m_from), mm(m_to), profileName(kind))
                       .arg(std::isfinite(rate) ? QString::number(rate, 'f', 0) : QStringLiteral("?"));
    series.time = t;
    for (int j = 0; j < 3; ++j)
        for (int q = 0; q < 3; ++q) {
            series.planned[j][q] = planned[j][q];
            series.measured[j][q] = measured[j][q];
            for (double &v : series.planned[j][q])
                v *= displayScale(j);
            for (double &v : series.measured[j][q])
                v *= displayScale(j);
        }
    QString error;
    if (!writeOutputs(r, series, t, series.planned, series.measured, tips, &error)) {
        r.pass = false;
        r.failures << error;
        r.json[QStringLiteral("output_error")] = error;
    }
    return r;
}

bool Validation::writeOutputs(const RunResult &result, const ValidationSeries &series, const std::vector<double> &t,
                              const std::array<std::array<std::vector<double>, 3>, 3> &planned,
                              const std::array<std::array<std::vector<double>, 3>, 3> &measured,
                              const std::vector<Eigen::Vector3d> &tips, QString *error)
{
    QSaveFile csv(m_dir.filePath(result.name + QStringLiteral(".csv")));
    if (!csv.open(QIODevice::WriteOnly | QIODevice::Text)) {
        *error = QStringLiteral("cannot write %1: %2").arg(csv.fileName(), csv.errorString());
        return false;
    }
    QTextStream ts(&csv);
    ts << "t_s";
    for (int j = 0; j < 3; ++j) {
        const QString u = j == 0 ? QStringLiteral("deg") : QStringLiteral("mm");
        const QString jn = QLatin1String(kJointNames[j]);
        ts << ',' << jn << "_planned_pos_" << u << ',' << jn << "_measured_pos_" << u;
        ts << ',' << jn << "_planned_vel_" << u << "_s," << jn << "_measured_vel_" << u << "_s";
        ts << ',' << jn << "_planned_acc_" << u << "_s2," << jn << "_measured_acc_" << u << "_s2";
    }
    ts << ",tip_x_mm,tip_y_mm,tip_z_mm\n";
    ts.setRealNumberNotation(QTextStream::FixedNotation);
    for (std::size_t k = 0; k < t.size(); ++k) {
        ts.setRealNumberPrecision(3);
        ts << t[k];
        ts.setRealNumberPrecision(6);
        for (int j = 0; j < 3; ++j)
            for (int q = 0; q < 3; ++q)
                ts << ',' << planned[j][q][k] << ',' << measured[j][q][k];
        ts.setRealNumberPrecision(4);
        ts << ',' << tips[k].x() * 1000.0 << ',' << tips[k].y() * 1000.0 << ',' << tips[k].z() * 1000.0 << '\n';
    }
    ts.flush();
    if (!csv.commit()) {
        *error = QStringLiteral("cannot write %1: %2").arg(csv.fileName(), csv.errorString());
        return false;
    }
    return saveValidationPlot(series, m_dir.filePath(result.name + QStringLiteral(".png")), error);
}

int Validation::run()
{
    // --- arguments ---
    QString error;
    const drivers::ValidationSettings &vs = m_config.validation;
    m_from = vs.from;
    m_to = vs.to;
    if (!m_options.validateFrom.isEmpty()) {
        const auto p = parsePointMm(m_options.validateFrom, &error);
        if (!p)
            return fail(QStringLiteral("--from %1").arg(error));
        m_from = *p;
    }
    if (!m_options.validateTo.isEmpty()) {
        const auto p = parsePointMm(m_options.validateTo, &error);
        if (!p)
            return fail(QStringLiteral("--to %1").arg(error));
        m_to = *p;
    }
    const auto qFrom = jointsFor(m_kin, m_from, "A (--from)", &error);
    if (!qFrom)
        return fail(error);
    const auto qTo = jointsFor(m_kin, m_to, "B (--to)", &error);
    if (!qTo)
        return fail(error);
    m_qFrom = *qFrom;
    m_qTo = *qTo;

    struct RunSpec {
        QString name;
        core::PlanMode mode;
        core::ProfileKind kind;
    };
    std::vector<RunSpec> modes;
    const QString mode = m_options.validateMode.toLower();
    if (mode == QLatin1String("sequential") || mode == QLatin1String("both"))
        modes.push_back({QStringLiteral("sequential"), core::PlanMode::Sequential, core::ProfileKind::Trapezoidal});
    if (mode == QLatin1String("simultaneous") || mode == QLatin1String("both"))
        modes.push_back({QStringLiteral("simultaneous"), core::PlanMode::Simultaneous, core::ProfileKind::Trapezoidal});
    if (modes.empty())
        return fail(QStringLiteral("--mode '%1': expected sequential, simultaneous or both").arg(m_options.validateMode));
    // The optional third run: the simultaneous plan with the jerk-limited S-curve.
    if (m_options.validateSCurve)
        modes.push_back({QStringLiteral("scurve"), core::PlanMode::Simultaneous, core::ProfileKind::SCurve});

    std::vector<core::JointPlan> plans(modes.size());
    for (std::size_t i = 0; i < modes.size(); ++i) {
        const core::PlanStatus st = core::makeJointPlan(m_qFrom, m_qTo, core::axisLimits(m_config.robot), modes[i].mode,
                                                        modes[i].kind, plans[i]);
        if (st != core::PlanStatus::Ok)
            return fail(QStringLiteral("cannot plan the %1 run: %2").arg(modes[i].name, QString::fromUtf8(core::describe(st))));
    }

    if (m_options.validateDir.isEmpty())
        return fail(QStringLiteral("no output directory (--validate OUTDIR)"));
    m_dir = QDir(m_options.validateDir);
    if (!m_dir.mkpath(QStringLiteral(".")))
        return fail(QStringLiteral("cannot create the output directory %1").arg(m_options.validateDir));

    if (m_overrides.simulatedFault) {
        m_fault = m_overrides.simulatedFault;
    } else if (qEnvironmentVariableIsSet("SURGEON_SIM_FAULT")) {
        const QString spec = qEnvironmentVariable("SURGEON_SIM_FAULT");
        m_fault = parseSimulatedFault(spec, &error);
        if (!m_fault)
            return fail(QStringLiteral("SURGEON_SIM_FAULT: %1").arg(error));
    }
    if (m_fault && !m_options.simulate)
        return fail(QStringLiteral("a simulated fault needs --simulate"));

    // --- PLC ---
    drivers::PlcSettings plc = m_config.plc;
    if (m_options.simulate) {
        m_sim = std::make_unique<drivers::PlcSimulator>();
        if (!m_sim->start(&error))
            return fail(QStringLiteral("cannot start the simulated PLC: %1").arg(error));
        plc.endpoint = {QStringLiteral("127.0.0.1"), m_sim->port()};
    }
    m_out << "validation: PLC " << plc.endpoint.toString() << (m_sim ? " (simulated)" : "") << ", A " << mm(m_from)
          << ", B " << mm(m_to) << Qt::endl;
    m_client = std::make_unique<drivers::PlcClient>(plc, m_config.robot);
    QObject::connect(m_client.get(), &drivers::PlcClient::snapshotUpdated, m_client.get(),
                     [this](const drivers::PlcSnapshot &s) { m_recorder.push(s); }, Qt::DirectConnection);
    if (const drivers::PlcError e = m_client->start(); !e.ok())
        return fail(QStringLiteral("cannot start the PLC link: %1").arg(e.describe()));
    if (!m_client->waitForSnapshot(
            [](const drivers::PlcSnapshot &s) { return s.link == drivers::PlcLinkState::Connected && s.parametersVerified; },
            10s)) {
        const drivers::PlcSnapshot s = m_client->latest();
        return fail(QStringLiteral("no connection to the PLC at %1 within 10 s: %2 %3")
                        .arg(plc.endpoint.toString(), describe(s.link), s.linkReason));
    }
    if (!waitCommand(m_client->enable(), "ENABLE", &error))
        return fail(error);
    if (!m_client->waitForSnapshot([](const drivers::PlcSnapshot &s) { return s.enabled || s.fault; }, 3s)
        || !m_client->latest().enabled)
        return fail(QStringLiteral("the PLC did not enable: %1").arg(m_client->latest().describeFault()));
    m_out << "validation: homing" << Qt::endl;
    const drivers::PlcTicket home = m_client->home(7);
    if (!waitCommand(home, "HOME", &error))
        return fail(error);
    if (!waitIdle(static_cast<std::uint16_t>(home.id), 7, 180s, &error) || !m_client->latest().homed)
        return fail(QStringLiteral("homing: %1").arg(error.isEmpty() ? QStringLiteral("not homed") : error));

    auto goToA = [&]() -> bool {
        const drivers::PlcTicket t = m_client->move(m_qFrom, core::ProfileKind::Trapezoidal, true, 7);
        if (!waitCommand(t, "MOVE to A", &error))
            return false;
        if (!waitIdle(static_cast<std::uint16_t>(t.id), 7, 120s, &error))
            return false;
        std::this_thread::sleep_for(200ms);
        return true;
    };
    m_out << "validation: moving to A" << Qt::endl;
    if (!goToA())
        return fail(QStringLiteral("moving to A: %1").arg(error));

    if (m_fault) {
        m_sim->setEncoderDisturbance(m_fault->axis, m_fault->amplitude * drivers::icd::kUnitsPerSi);
        m_out << "validation: injected a following-error disturbance of " << m_fault->amplitude * displayScale(m_fault->axis)
              << ' ' << displayUnit(m_fault->axis) << " on " << kJointNames[m_fault->axis] << Qt::endl;
    }

    // --- runs ---
    QJsonArray runs;
    QStringList failures, failingJoints;
    bool allPass = true;
    for (std::size_t i = 0; i < modes.size(); ++i) {
        if (i > 0) {
            m_out << "validation: back to A" << Qt::endl;
            if (!goToA()) {
                failures << QStringLiteral("%1: not run, going back to A failed: %2").arg(modes[i].name, error);
                allPass = false;
                break;
            }
        }
        m_out << "validation: " << modes[i].name << " run (" << profileName(modes[i].kind) << "), planned "
              << QString::number(plans[i].duration, 'f', 3) << " s" << Qt::endl;
        Execution exec = execute(plans[i], modes[i].kind);
        const RunResult r = analyse(modes[i].name, plans[i], modes[i].kind, exec);
        runs.append(r.json);
        allPass = allPass && r.pass;
        for (const QString &f : r.failures)
            failures << QStringLiteral("%1: %2").arg(r.name, f);
        for (const QString &j : r.failingJoints)
            if (!failingJoints.contains(j))
                failingJoints << j;
        m_out << "validation: " << r.name << (r.pass ? " PASS" : " FAIL") << Qt::endl;
        if (!exec.abortReason.isEmpty())
            break; // the PLC is in FAULT: no further run
    }
    if (runs.size() < static_cast<qsizetype>(modes.size()))
        allPass = false;

    QJsonObject summary;
    summary[QStringLiteral("pass")] = allPass;
    summary[QStringLiteral("failures")] = QJsonArray::fromStringList(failures);
    summary[QStringLiteral("failing_joints")] = QJsonArray::fromStringList(failingJoints);
    summary[QStringLiteral("plc")] = plc.endpoint.toString() + (m_sim ? QStringLiteral(" (simulated)") : QString());
    summary[QStringLiteral("from_mm")] = jsonMm(m_from);
    summary[QStringLiteral("to_mm")] = jsonMm(m_to);
    summary[QStringLiteral("from_joints")] = QJsonArray{m_qFrom[0] * displayScale(0), m_qFrom[1] * 1000.0, m_qFrom[2] * 1000.0};
    summary[QStringLiteral("to_joints")] = QJsonArray{m_qTo[0] * displayScale(0), m_qTo[1] * 1000.0, m_qTo[2] * 1000.0};
    summary[QStringLiteral("joint_units")] = QJsonArray{QStringLiteral("deg"), QStringLiteral("mm"), QStringLiteral("mm")};
    summary[QStringLiteral("profile")] = m_options.validateSCurve
        ? QStringLiteral("trapezoidal (PROFILE 0); the scurve run: jerk-limited S-curve (PROFILE 1)")
        : QStringLiteral("trapezoidal (PROFILE 0)");
    summary[QStringLiteral("plc_read_hz")] = m_config.plc.cycleHz;
    if (m_fault)
        summary[QStringLiteral("injected_fault")] = QStringLiteral("following-error disturbance %1 %2 on %3")
                                                        .arg(m_fault->amplitude * displayScale(m_fault->axis))
                                                        .arg(displayUnit(m_fault->axis), QLatin1String(kJointNames[m_fault->axis]));
    summary[QStringLiteral("acceleration_filter")] = QJsonObject{
        {QStringLiteral("velocity"), QStringLiteral("central difference of ACTUAL_POS over PLC_TIME_MS, samples k-2 and k+2")},
        {QStringLiteral("method"), QStringLiteral("central difference of that velocity (k-2, k+2), then a centred moving average")},
        {QStringLiteral("difference_half_width_samples"), kDifferenceHalfWidth},
        {QStringLiteral("window_samples"), kAccelerationWindow},
        {QStringLiteral("window_s"), kAccelerationWindow / static_cast<double>(std::max(1, m_config.plc.cycleHz))}};
    summary[QStringLiteral("alignment")] = QStringLiteral(
        "each MOVE starts at the PLC_TIME_MS of the first image with CMD_ACK = its CMD_SEQ, moved back by the "
        "offset in [-5 ms, 3 read periods] (0.25 ms grid) that best fits SETPOINT_POS to the planned position");
    summary[QStringLiteral("tolerances")] = QJsonObject{
        {QStringLiteral("position_max"), QJsonArray{vs.positionTolerance[0] * 1000.0, vs.positionTolerance[1] * 1000.0,
                                                    vs.positionTolerance[2] * 1000.0}},
        {QStringLiteral("position_max_units"), QStringLiteral("mrad, mm, mm")},
        {QStringLiteral("velocity_rms_fraction_of_peak_planned"), vs.velocityRmsFraction},
        {QStringLiteral("acceleration_rms_fraction_of_limit"), vs.accelerationRmsFraction},
        {QStringLiteral("duration_fraction"), vs.durationFraction},
        {QStringLiteral("duration_slack_s"), vs.durationSlackS},
        {QStringLiteral("tip_mm"), vs.tipTolerance * 1000.0}};
    summary[QStringLiteral("runs")] = runs;

    m_client->disable();
    std::this_thread::sleep_for(50ms);
    m_client->stop();
    if (m_sim)
        m_sim->stop();

    QSaveFile file(m_dir.filePath(QStringLiteral("summary.json")));
    if (!file.open(QIODevice::WriteOnly) || file.write(QJsonDocument(summary).toJson()) < 0 || !file.commit())
        return fail(QStringLiteral("cannot write %1: %2").arg(file.fileName(), file.errorString()));
    m_out << "validation: results in " << m_dir.absolutePath() << Qt::endl;
    if (!allPass) {
        for (const QString &f : failures)
            m_err << "validation: FAIL " << f << Qt::endl;
        return 1;
    }
    m_out << "validation: every figure within tolerance" << Qt::endl;
    return 0;
}

} // namespace

std::optional<SimulatedFault> parseSimulatedFault(const QString &spec, QString *error)
{
    const QStringList parts = spec.split(QLatin1Char(':'));
    auto bad = [&](const QString &why) -> std::optional<SimulatedFault> {
        if (error)
            *error = QStringLiteral("'%1': %2 (expected following-error:q1|q2|q3:AMOUNT, mrad for q1, mm for q2/q3)")
                         .arg(spec, why);
        return std::nullopt;
    };
    if (parts.size() != 3 || parts[0] != QLatin1String("following-error"))
        return bad(QStringLiteral("unknown fault"));
    SimulatedFault f;
    const QString axis = parts[1].trimmed().toLower();
    if (axis == QLatin1String("q1") || axis == QLatin1String("0"))
        f.axis = 0;
    else if (axis == QLatin1String("q2") || axis == QLatin1String("1"))
        f.axis = 1;
    else if (axis == QLatin1String("q3") || axis == QLatin1String("2"))
        f.axis = 2;
    else
        return bad(QStringLiteral("unknown axis '%1'").arg(parts[1]));
    bool ok = false;
    const double amount = parts[2].trimmed().toDouble(&ok);
    if (!ok || !std::isfinite(amount) || std::abs(amount) > 100.0)
        return bad(QStringLiteral("amount '%1' is not a number in -100..100").arg(parts[2]));
    f.amplitude = amount / 1000.0; // mrad → rad, mm → m
    return f;
}

int runValidation(const ConsoleOptions &options, const drivers::Config &config, QTextStream &out, QTextStream &err,
                  const ValidationOverrides &overrides)
{
    Validation v(options, config, out, err, overrides);
    return v.run();
}

ValidationLauncher::ValidationLauncher(ConsoleSystem &system, QObject *parent) : QObject(parent), m_system(system)
{
    const QFileInfo self(QCoreApplication::applicationFilePath());
    m_program = self.fileName() == QLatin1String("surgeon-console")
        ? self.absoluteFilePath()
        : QDir(self.absolutePath()).filePath(QStringLiteral("surgeon-console"));
}

ValidationLauncher::~ValidationLauncher()
{
    if (m_process) {
        m_process->disconnect(this);
        m_process->kill();
        m_process->waitForFinished(3000);
        delete m_process;
        m_process = nullptr;
        m_system.resumePlc();
    }
}

bool ValidationLauncher::start(const QString &mode, bool scurve, QString *error)
{
    auto refuse = [&](const QString &why) {
        if (error)
            *error = why;
        return false;
    };
    if (m_process)
        return refuse(QStringLiteral("a validation is already running"));
    if (mode != QLatin1String("sequential") && mode != QLatin1String("simultaneous") && mode != QLatin1String("both"))
        return refuse(QStringLiteral("mode '%1': expected sequential, simultaneous or both").arg(mode));
    const QFileInfo program(m_program);
    if (!program.isFile() || !program.isExecutable())
        return refuse(QStringLiteral("%1 is not an executable").arg(m_program));
    const QString dir = QDir(dataDirectory()).filePath(
        QStringLiteral("validation/validation-%1").arg(QDateTime::currentDateTime().toString(QStringLiteral("yyyyMMdd-HHmmss"))));
    if (!QDir().mkpath(dir))
        return refuse(QStringLiteral("cannot create %1").arg(dir));

    // The endpoint the console talks to: with --simulate its own simulator on loopback.
    const drivers::Endpoint plc = m_system.config().plc.endpoint;
    QStringList args{QStringLiteral("--validate"), dir, QStringLiteral("--mode"), mode};
    if (scurve)
        args << QStringLiteral("--scurve");
    args << QStringLiteral("--plc") << plc.toString();
    if (!m_system.configPath().isEmpty())
        args << QStringLiteral("--config") << m_system.configPath();

    QString why;
    if (!m_system.suspendPlc(&why))
        return refuse(why);

    m_dir = dir;
    m_arguments = args;
    m_outBuffer.clear();
    m_errBuffer.clear();
    m_lastError.clear();
    m_aborted = false;
    m_estop = false;
    m_process = new QProcess(this);
    QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
    env.insert(QStringLiteral("QT_QPA_PLATFORM"), QStringLiteral("offscreen"));
    env.remove(QStringLiteral("SURGEON_SIM_FAULT")); // only meaningful with an own simulator
    m_process->setProcessEnvironment(env);
    connect(m_process, &QProcess::readyReadStandardOutput, this, [this] { drain(false, false); });
    connect(m_process, &QProcess::readyReadStandardError, this, [this] { drain(true, false); });
    connect(m_process, &QProcess::finished, this, &ValidationLauncher::onFinished);
    connect(m_process, &QProcess::errorOccurred, this, [this](QProcess::ProcessError e) {
        if (e == QProcess::FailedToStart) {
            m_lastError = QStringLiteral("%1 did not start: %2").arg(m_program, m_process->errorString());
            onFinished(2, QProcess::CrashExit);
        }
    });
    m_system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("technician"),
                             QStringLiteral("validation started (%1%2) into %3")
                                 .arg(mode, scurve ? QStringLiteral(" + S-curve") : QString(), dir),
                             QJsonObject{{QStringLiteral("arguments"), QJsonArray::fromStringList(args)}});
    emit started(dir, args);
    m_process->start(m_program, args);
    return true;
}

void ValidationLauncher::abort()
{
    if (!m_process)
        return;
    m_aborted = true;
    m_process->kill();
}

void ValidationLauncher::emergencyStop()
{
    if (!m_process)
        return;
    m_estop = true;
    abort();
}

void ValidationLauncher::drain(bool error, bool flush)
{
    if (!m_process)
        return;
    QByteArray &buffer = error ? m_errBuffer : m_outBuffer;
    buffer += error ? m_process->readAllStandardError() : m_process->readAllStandardOutput();
    qsizetype nl;
    while ((nl = buffer.indexOf('\n')) >= 0) {
        const QString line = QString::fromLocal8Bit(buffer.left(nl)).trimmed();
        buffer.remove(0, nl + 1);
        if (line.isEmpty())
            continue;
        if (error)
            m_lastError = line;
        emit outputLine(line, error);
    }
    if (flush && !buffer.trimmed().isEmpty()) {
        const QString line = QString::fromLocal8Bit(buffer).trimmed();
        if (error)
            m_lastError = line;
        emit outputLine(line, error);
        buffer.clear();
    }
}

void ValidationLauncher::onFinished(int code, QProcess::ExitStatus status)
{
    if (!m_process)
        return;
    drain(false, true);
    drain(true, true);
    QProcess *process = m_process;
    m_process = nullptr;
    process->disconnect(this);
    process->deleteLater();

    int result = code;
    QString message;
    if (m_aborted) {
        result = 2;
        message = m_estop ? QStringLiteral("aborted by the E-stop") : QStringLiteral("aborted by the technician");
    } else if (status == QProcess::CrashExit) {
        result = 2;
        message = m_lastError.isEmpty() ? QStringLiteral("the validation process crashed") : m_lastError;
    } else if (code == 0) {
        message = QStringLiteral("every figure within tolerance");
    } else if (code == 1) {
        message = QStringLiteral("at least one figure outside its tolerance");
    } else {
        result = 2;
        message = m_lastError.isEmpty() ? QStringLiteral("error (exit code %1)").arg(code) : m_lastError;
    }
    QString why;
    if (!m_system.resumePlc(&why))
        message += QStringLiteral("; the PLC link did not restart: %1").arg(why);
    else if (m_estop)
        m_system.loop()->emergencyStop(QStringLiteral("E-stop button during the validation"));
    m_system.eventLog()->log(drivers::EventKind::Info, QStringLiteral("technician"),
                             QStringLiteral("validation finished (exit %1): %2").arg(result).arg(message),
                             QJsonObject{{QStringLiteral("directory"), m_dir}, {QStringLiteral("exit_code"), result}});
    emit finished(result, message, m_dir);
}

} // namespace sc::app
