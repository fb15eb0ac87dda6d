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
#include <atomic>
#include <functional>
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

/// Where the run reports progress and problems (the headless streams, or the GUI's log).
using Say = std::function<void(const QString &line, bool error)>;

/// The running console the validation moves the robot through: its loop (the one supervised
/// path), its PLC link (observed: every status image is recorded) and, on the simulated robot,
/// the simulator (for fault injection).
struct ValidationContext {
    drivers::ControlLoop *loop = nullptr;
    drivers::PlcClient *plc = nullptr;
    drivers::PlcSimulator *sim = nullptr;
    QString plcDescription;
    const std::atomic<bool> *cancel = nullptr;
};

/// Exit codes.
constexpr int kPass = 0, kFail = 1, kError = 2;

class Validation {
public:
    Validation(const ConsoleOptions &options, const drivers::Config &config, const ValidationOverrides &overrides, Say say)
        : m_options(options), m_config(config), m_overrides(overrides), m_say(std::move(say)), m_kin(config.robot)
    {
    }

    /// Parses the arguments, plans every run and creates the output directory: kPass or kError.
    int prepare();
    /// Moves the robot through \a ctx's loop, analyses, writes the outputs.
    int run(const ValidationContext &ctx);
    QString lastMessage() const { return m_message; }

private:
    int fail(const QString &message)
    {
        m_message = m_estop ? QStringLiteral("aborted by the E-stop (%1)").arg(message) : message;
        m_say(QStringLiteral("validation: ") + message, true);
        return kError;
    }
    /// Waits until \a done holds for the loop's snapshot. False (with the reason) on timeout, on
    /// cancel, or when the supervisor stops the robot (Fault, E-stop): nothing is waited out.
    bool waitFor(const std::function<bool(const drivers::ControlSnapshot &)> &done, std::chrono::milliseconds timeout,
                 const QString &what, QString *error);
    /// A planned MOVE through the loop: accepted by the supervisor, sent, completed (Moving →
    /// Ready). Returns true when completed (reason in \a error otherwise); \a sentSeq is its
    /// CMD_SEQ once this move is on the wire (0 when it never was), also when it was then stopped.
    bool moveTo(const std::array<double, 3> &q, std::uint8_t mask, core::ProfileKind kind, bool sync,
                std::chrono::milliseconds timeout, QString *error, std::uint16_t *sentSeq = nullptr);
    Execution execute(const core::JointPlan &plan, core::ProfileKind kind);
    RunResult analyse(const QString &name, const core::JointPlan &plan, core::ProfileKind kind, Execution &exec);
    bool writeOutputs(const RunResult &result, const ValidationSeries &series, const std::vector<double> &t,
                      const std::array<std::array<std::vector<double>, 3>, 3> &planned,
                      const std::array<std::array<std::vector<double>, 3>, 3> &measured,
                      const std::vector<Eigen::Vector3d> &tips, QString *error);

    struct RunSpec {
        QString name;
        core::PlanMode mode;
        core::ProfileKind kind;
    };

    const ConsoleOptions &m_options;
    const drivers::Config &m_config;
    ValidationOverrides m_overrides;
    Say m_say;
    core::Kinematics m_kin;
    Eigen::Vector3d m_from, m_to;
    std::array<double, 3> m_qFrom{}, m_qTo{};
    std::vector<RunSpec> m_modes;
    std::vector<core::JointPlan> m_plans;
    Recorder m_recorder; // outlives the connection through which the PLC worker feeds it
    const ValidationContext *m_ctx = nullptr;
    QDir m_dir;
    std::optional<SimulatedFault> m_fault;
    QString m_message;
    bool m_stopped = false;     ///< the supervisor stopped the robot (Fault or E-stop) during the run
    bool m_estop = false;       ///< … by an E-stop
    bool m_cancelled = false;
    std::uint8_t m_faultAxes = 0;
};

bool Validation::waitFor(const std::function<bool(const drivers::ControlSnapshot &)> &done, std::chrono::milliseconds timeout,
                         const QString &what, QString *error)
{
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (true) {
        const drivers::ControlSnapshot s = m_ctx->loop->latest();
        if (s.state == core::SystemState::Fault || s.state == core::SystemState::EStop) {
            m_stopped = true;
            m_estop = s.state == core::SystemState::EStop;
            m_faultAxes = s.fault.axes;
            *error = QStringLiteral("%1: the supervisor stopped the robot (%2: %3)")
                         .arg(what, QString::fromLatin1(core::describe(s.state)), s.faultText);
            return false;
        }
        if (done(s))
            return true;
        if (m_ctx->cancel && m_ctx->cancel->load()) {
            m_cancelled = true;
            *error = QStringLiteral("%1: aborted by the technician").arg(what);
            return false;
        }
        if (std::chrono::steady_clock::now() > end) {
            *error = QStringLiteral("%1 did not finish within %2 s (state %3%4)")
                         .arg(what)
                         .arg(timeout.count() / 1000.0)
                         .arg(QString::fromLatin1(core::describe(s.state)),
                              s.lastRefusal.isEmpty() ? QString() : QStringLiteral("; last refusal: ") + s.lastRefusal);
            return false;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(4));
    }
}

bool Validation::moveTo(const std::array<double, 3> &q, std::uint8_t mask, core::ProfileKind kind, bool sync,
                        std::chrono::milliseconds timeout, QString *error, std::uint16_t *sentSeq)
{
    if (sentSeq)
        *sentSeq = 0;
    drivers::MoveRequest move;
    move.target = Eigen::Vector3d(q[0], q[1], q[2]);
    move.mask = mask;
    move.profile = kind;
    move.synchronised = sync;
    QString why;
    const std::uint32_t id = m_ctx->loop->requestMove(move, &why, QStringLiteral("validation"));
    if (!id) {
        *error = QStringLiteral("MOVE refused: %1").arg(why);
        return false;
    }
    const bool done = waitFor([id](const drivers::ControlSnapshot &s) { return s.lastMoveRequestId == id; },
                              std::chrono::seconds(2), QStringLiteral("MOVE"), error)
                   && waitFor([id](const drivers::ControlSnapshot &s) {
                          return s.lastMoveWireRequestId == id && s.state == core::SystemState::Ready;
                      },
                      timeout, QStringLiteral("MOVE"), error);
    // This move's CMD_SEQ, if it reached the wire (matched by its request id, never a previous move's).
    const drivers::ControlSnapshot s = m_ctx->loop->latest();
    if (sentSeq && s.lastMoveWireRequestId == id)
        *sentSeq = static_cast<std::uint16_t>(s.lastMoveWireId);
    return done;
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
        const auto timeout = std::chrono::milliseconds(static_cast<int>(step.move.duration * 2000.0) + 5000);
        QString error;
        std::uint16_t seq = 0;
        const bool done = moveTo(step.to, step.move.mask, kind, sync, timeout, &error, &seq);
        x.sent = seq != 0; // sent, then possibly stopped: the step is on the record up to the stop
        x.seq = seq;
        if (!done) {
            exec.abortReason = QStringLiteral("step %1 (%2): %3").arg(exec.steps.size() + 1).arg(maskJoints(step.move.mask), error);
            for (int j = 0; j < 3; ++j)
                if (m_faultAxes & (1u << j))
                    exec.abortJoints << QLatin1String(kJointNames[static_cast<std::size_t>(j)]);
            exec.steps.push_back(x);
            break;
        }
        exec.steps.push_back(x);
        // Let the plant settle before the next step, as an operator would; the settle time is part
        // of the measured duration, the gap is rest in both curves.
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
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

int Validation::prepare()
{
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

    const QString mode = m_options.validateMode.toLower();
    if (mode == QLatin1String("sequential") || mode == QLatin1String("both"))
        m_modes.push_back({QStringLiteral("sequential"), core::PlanMode::Sequential, core::ProfileKind::Trapezoidal});
    if (mode == QLatin1String("simultaneous") || mode == QLatin1String("both"))
        m_modes.push_back({QStringLiteral("simultaneous"), core::PlanMode::Simultaneous, core::ProfileKind::Trapezoidal});
    if (m_modes.empty())
        return fail(QStringLiteral("--mode '%1': expected sequential, simultaneous or both").arg(m_options.validateMode));
    // The optional third run: the simultaneous plan with the jerk-limited S-curve.
    if (m_options.validateSCurve)
        m_modes.push_back({QStringLiteral("scurve"), core::PlanMode::Simultaneous, core::ProfileKind::SCurve});

    m_plans.resize(m_modes.size());
    for (std::size_t i = 0; i < m_modes.size(); ++i) {
        const core::PlanStatus st = core::makeJointPlan(m_qFrom, m_qTo, core::axisLimits(m_config.robot), m_modes[i].mode,
                                                        m_modes[i].kind, m_plans[i]);
        if (st != core::PlanStatus::Ok)
            return fail(QStringLiteral("cannot plan the %1 run: %2").arg(m_modes[i].name, QString::fromUtf8(core::describe(st))));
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
    return kPass;
}

int Validation::run(const ValidationContext &ctx)
{
    m_ctx = &ctx;
    QString error;
    using S = core::SystemState;
    m_say(QStringLiteral("validation: PLC %1, A %2, B %3").arg(ctx.plcDescription, mm(m_from), mm(m_to)), false);

    // --- through the loop: links up, drives on, homed, at A ---
    if (!waitFor([](const drivers::ControlSnapshot &s) { return s.state != S::Disconnected; }, std::chrono::seconds(10),
                 QStringLiteral("connecting to the PLC"), &error))
        return fail(error);
    const S initial = ctx.loop->latest().state;
    if (initial == S::Teleoperation || initial == S::Moving || initial == S::Homing)
        return fail(QStringLiteral("the robot is busy (%1): disengage it first").arg(QString::fromLatin1(core::describe(initial))));
    if (initial == S::Connected) {
        ctx.loop->request(core::Request::Enable, QStringLiteral("validation"));
        if (!waitFor([](const drivers::ControlSnapshot &s) { return s.state == S::Enabled || s.state == S::Ready; },
                     std::chrono::seconds(3), QStringLiteral("ENABLE"), &error))
            return fail(QStringLiteral("the PLC did not enable: %1").arg(error));
    }

    // Observation only: every status image the PLC link receives is recorded while armed.
    struct Observer {
        QMetaObject::Connection connection;
        ~Observer() { QObject::disconnect(connection); }
    } observer{QObject::connect(ctx.plc, &drivers::PlcClient::snapshotUpdated, ctx.plc,
                                [this](const drivers::PlcSnapshot &s) { m_recorder.push(s); }, Qt::DirectConnection)};

    m_say(QStringLiteral("validation: homing"), false);
    ctx.loop->requestHome(7, QStringLiteral("validation"));
    if (!waitFor([](const drivers::ControlSnapshot &s) { return s.state == S::Homing; }, std::chrono::seconds(3),
                 QStringLiteral("HOME"), &error)
        || !waitFor([](const drivers::ControlSnapshot &s) { return s.state == S::Ready; }, std::chrono::seconds(180),
                    QStringLiteral("homing"), &error))
        return fail(QStringLiteral("homing: %1").arg(error));

    auto goToA = [&]() -> bool {
        if (!moveTo(m_qFrom, 7, core::ProfileKind::Trapezoidal, true, std::chrono::seconds(120), &error))
            return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
        return true;
    };
    m_say(QStringLiteral("validation: moving to A"), false);
    if (!goToA())
        return fail(QStringLiteral("moving to A: %1").arg(error));

    if (m_fault && ctx.sim) {
        ctx.sim->setEncoderDisturbance(m_fault->axis, m_fault->amplitude * drivers::icd::kUnitsPerSi);
        m_say(QStringLiteral("validation: injected a following-error disturbance of %1 %2 on %3")
                  .arg(m_fault->amplitude * displayScale(m_fault->axis))
                  .arg(displayUnit(m_fault->axis), QLatin1String(kJointNames[static_cast<std::size_t>(m_fault->axis)])),
              false);
    }

    // --- runs ---
    QJsonArray runs;
    QStringList failures, failingJoints;
    bool allPass = true;
    for (std::size_t i = 0; i < m_modes.size(); ++i) {
        if (i > 0) {
            m_say(QStringLiteral("validation: back to A"), false);
            if (!goToA()) {
                failures << QStringLiteral("%1: not run, going back to A failed: %2").arg(m_modes[i].name, error);
                allPass = false;
                break;
            }
        }
        m_say(QStringLiteral("validation: %1 run (%2), planned %3 s")
                  .arg(m_modes[i].name, profileName(m_modes[i].kind), QString::number(m_plans[i].duration, 'f', 3)),
              false);
        Execution exec = execute(m_plans[i], m_modes[i].kind);
        const RunResult r = analyse(m_modes[i].name, m_plans[i], m_modes[i].kind, exec);
        runs.append(r.json);
        allPass = allPass && r.pass;
        for (const QString &f : r.failures)
            failures << QStringLiteral("%1: %2").arg(r.name, f);
        for (const QString &j : r.failingJoints)
            if (!failingJoints.contains(j))
                failingJoints << j;
        m_say(QStringLiteral("validation: %1%2").arg(r.name, r.pass ? QStringLiteral(" PASS") : QStringLiteral(" FAIL")), false);
        if (!exec.abortReason.isEmpty())
            break; // stopped by the supervisor or the technician: no further run
    }
    if (runs.size() < static_cast<qsizetype>(m_modes.size()))
        allPass = false;
    if (m_fault && ctx.sim)
        ctx.sim->setEncoderDisturbance(m_fault->axis, 0.0);

    const drivers::ValidationSettings &vs = m_config.validation;
    QJsonObject summary;
    summary[QStringLiteral("pass")] = allPass;
    summary[QStringLiteral("failures")] = QJsonArray::fromStringList(failures);
    summary[QStringLiteral("failing_joints")] = QJsonArray::fromStringList(failingJoints);
    summary[QStringLiteral("plc")] = ctx.plcDescription;
    summary[QStringLiteral("motion_path")] = QStringLiteral("requests to the console's control loop and supervisor (one path for every motion)");
    if (m_stopped)
        summary[QStringLiteral("stopped_by")] = m_estop ? QStringLiteral("E-stop") : QStringLiteral("supervisor fault");
    if (m_cancelled)
        summary[QStringLiteral("stopped_by")] = QStringLiteral("technician");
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
                                                        .arg(displayUnit(m_fault->axis), QLatin1String(kJointNames[static_cast<std::size_t>(m_fault->axis)]));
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

    // Drives off at the end, through the loop like everything else (not after an E-stop: the
    // E-stop latches and needs its own reset).
    if (!m_stopped)
        ctx.loop->request(core::Request::Disable, QStringLiteral("validation"));

    QSaveFile file(m_dir.filePath(QStringLiteral("summary.json")));
    if (!file.open(QIODevice::WriteOnly) || file.write(QJsonDocument(summary).toJson()) < 0 || !file.commit())
        return fail(QStringLiteral("cannot write %1: %2").arg(file.fileName(), file.errorString()));
    m_say(QStringLiteral("validation: results in %1").arg(m_dir.absolutePath()), false);
    if (m_estop || m_cancelled) {
        m_message = m_estop ? QStringLiteral("aborted by the E-stop") : QStringLiteral("aborted by the technician");
        m_say(QStringLiteral("validation: ") + m_message, true);
        return kError;
    }
    if (!allPass) {
        for (const QString &f : failures)
            m_say(QStringLiteral("validation: FAIL ") + f, true);
        m_message = m_stopped ? QStringLiteral("stopped by the supervisor: %1").arg(failures.value(0))
                              : QStringLiteral("at least one figure outside its tolerance");
        return kFail;
    }
    m_message = QStringLiteral("every figure within tolerance");
    m_say(QStringLiteral("validation: every figure within tolerance"), false);
    return kPass;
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
    Say say = [&](const QString &line, bool error) { (error ? err : out) << line << Qt::endl; };
    Validation v(options, config, overrides, say);
    if (const int rc = v.prepare(); rc != kPass)
        return rc;

    // The same path as the console: a PLC link driven by a control loop and its supervisor.
    // The validation exercises the robot structure: the loop runs it with the endoscope profile.
    drivers::Config loopConfig = config;
    loopConfig.robot.activeTool = core::ToolKind::Endoscope;
    std::unique_ptr<drivers::PlcSimulator> sim;
    QString error;
    if (options.simulate) {
        sim = std::make_unique<drivers::PlcSimulator>();
        if (!sim->start(&error)) {
            err << "validation: cannot start the simulated PLC: " << error << Qt::endl;
            return kError;
        }
        loopConfig.plc.endpoint = {QStringLiteral("127.0.0.1"), sim->port()};
    }
    drivers::PlcClient plc(loopConfig.plc, loopConfig.robot);
    if (const drivers::LinkResult r = plc.configure(); !r.ok) {
        err << "validation: cannot start the PLC link: " << r.reason.c_str() << Qt::endl;
        return kError;
    }
    if (const drivers::LinkResult r = plc.activate(); !r.ok) {
        err << "validation: cannot start the PLC link: " << r.reason.c_str() << Qt::endl;
        return kError;
    }
    drivers::EventLog log; // in memory: the headless run reports on its streams
    drivers::ControlLoop loop(loopConfig, &plc, nullptr, &log);
    loop.start();

    ValidationContext ctx;
    ctx.loop = &loop;
    ctx.plc = &plc;
    ctx.sim = sim.get();
    ctx.plcDescription = loopConfig.plc.endpoint.toString() + (sim ? QStringLiteral(" (simulated)") : QString());
    const int rc = v.run(ctx);
    loop.stop();
    plc.disable();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    plc.deactivate();
    if (sim)
        sim->stop();
    return rc;
}

ValidationLauncher::ValidationLauncher(ConsoleSystem &system, QObject *parent) : QObject(parent), m_system(system)
{
}

ValidationLauncher::~ValidationLauncher()
{
    abort();
    if (m_thread.joinable())
        m_thread.join();
    m_system.setMotionBusy(false);
}

bool ValidationLauncher::start(const QString &mode, bool scurve, QString *error)
{
    auto refuse = [&](const QString &why) {
        if (error)
            *error = why;
        return false;
    };
    if (m_running)
        return refuse(QStringLiteral("a validation is already running"));
    if (mode != QLatin1String("sequential") && mode != QLatin1String("simultaneous") && mode != QLatin1String("both"))
        return refuse(QStringLiteral("mode '%1': expected sequential, simultaneous or both").arg(mode));
    drivers::ControlLoop *loop = m_system.loop();
    if (!loop || !m_system.plc())
        return refuse(QStringLiteral("the console is not running"));
    using S = core::SystemState;
    const S state = loop->latest().state;
    if (state == S::Teleoperation || state == S::Moving || state == S::Homing)
        return refuse(QStringLiteral("the robot is busy (%1): disengage it first").arg(QString::fromLatin1(core::describe(state))));
    if (state == S::Fault || state == S::EStop)
        return refuse(QStringLiteral("the console is in %1: reset it first").arg(QString::fromLatin1(core::describe(state))));
    if (state == S::Disconnected)
        return refuse(QStringLiteral("the PLC is not connected"));
    const QString dir = QDir(dataDirectory()).filePath(
        QStringLiteral("validation/validation-%1").arg(QDateTime::currentDateTime().toString(QStringLiteral("yyyyMMdd-HHmmss"))));
    if (!QDir().mkpath(dir))
        return refuse(QStringLiteral("cannot create %1").arg(dir));
    if (m_thread.joinable())
        m_thread.join(); // the previous run's thread, already finished

    m_options = ConsoleOptions{};
    m_options.validateDir = dir;
    m_options.validateMode = mode;
    m_options.validateSCurve = scurve;
    m_options.simulate = m_system.options().simulate;
    m_dir = dir;
    m_arguments = QStringList{QStringLiteral("--mode"), mode};
    if (scurve)
        m_arguments << QStringLiteral("--scurve");
    m_cancel = false;
    m_running = true;
    m_system.setMotionBusy(true);
    m_system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("technician"),
                             QStringLiteral("validation started (%1%2) into %3, through the control loop")
                                 .arg(mode, scurve ? QStringLiteral(" + S-curve") : QString(), dir));
    emit started(dir, m_arguments);

    const drivers::Config config = m_system.config();
    ValidationContext ctx;
    ctx.loop = loop;
    ctx.plc = m_system.plc();
    ctx.sim = m_system.plcSimulator();
    ctx.plcDescription = config.plc.endpoint.toString() + (ctx.sim ? QStringLiteral(" (simulated)") : QString());
    ctx.cancel = &m_cancel;
    // The run waits on the loop's snapshots and sleeps between steps: its own thread, so the GUI
    // stays live (E-stop, status, video) and acts on the robot through the same loop meanwhile.
    m_thread = std::thread([this, ctx, config, overrides = m_overrides] {
        Say say = [this](const QString &line, bool error) {
            QMetaObject::invokeMethod(this, [this, line, error] { emit outputLine(line, error); }, Qt::QueuedConnection);
        };
        Validation v(m_options, config, overrides, say);
        int rc = v.prepare();
        if (rc == kPass)
            rc = v.run(ctx);
        const QString message = v.lastMessage();
        QMetaObject::invokeMethod(this, [this, rc, message] { onFinished(rc, message); }, Qt::QueuedConnection);
    });
    return true;
}

void ValidationLauncher::abort()
{
    if (m_running)
        m_cancel = true;
}

void ValidationLauncher::onFinished(int code, const QString &message)
{
    if (m_thread.joinable())
        m_thread.join();
    m_running = false;
    m_system.setMotionBusy(false);
    m_system.eventLog()->log(drivers::EventKind::Info, QStringLiteral("technician"),
                             QStringLiteral("validation finished (exit %1): %2").arg(code).arg(message),
                             QJsonObject{{QStringLiteral("directory"), m_dir}, {QStringLiteral("exit_code"), code}});
    emit finished(code, message, m_dir);
}

} // namespace sc::app
