#include "self_test.h"

#include "console_options.h"
#include "console_system.h"

#include "sc/core/motion_law.h"
#include "sc/core/stats.h"
#include "sc/drivers/camera_source.h"
#include "sc/drivers/config.h"
#include "sc/drivers/control_loop.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/pico_client.h"
#include "sc/drivers/pico_simulator.h"
#include "sc/drivers/plc_client.h"
#include "sc/drivers/plc_parameters.h"
#include "sc/drivers/plc_simulator.h"
#include "sc/drivers/recorder.h"
#include "sc/drivers/scripted_input.h"
#include "sc/drivers/spacemouse_input.h"

#include <QCoreApplication>
#include <QCryptographicHash>
#include <QDateTime>
#include <QDir>
#include <QDirIterator>
#include <QFile>
#include <QFileInfo>
#include <QJsonArray>
#include <QJsonDocument>
#include <QPointer>
#include <QSaveFile>
#include <QTemporaryDir>
#include <QTimer>

#include <opencv2/core.hpp>

#include <sys/statvfs.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <initializer_list>
#include <numbers>
#include <thread>
#include <utility>

namespace sc::app {

namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;
using S = core::SystemState;

constexpr const char *kLinks = "Links and devices";
constexpr const char *kSafety = "Safety chain";
constexpr const char *kMotion = "Motion";
constexpr std::size_t kRttReads = 200;  ///< status reads per set (plc.rtt)
constexpr std::size_t kRttSets = 3;     ///< sets measured at most when one is over the limit
constexpr double kRttLimitMs = 5.0;     ///< p99 round trip limit
constexpr double kPicoRttLimitMs = 20.0;      ///< pico.rtt: max round trip of a set
constexpr double kEStopLimitMs = 50.0;        ///< estop.latency: worst of a set of 5
constexpr double kPicoWatchdogLimitMs = 310.0; ///< pico.watchdog: 250 ms + 60 ms

double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

QString ms(double v, int decimals = 1) { return QStringLiteral("%1 ms").arg(v, 0, 'f', decimals); }

/// Polls \a done every millisecond until it holds or \a timeout passes. True when it held.
bool pollUntil(const std::function<bool()> &done, std::chrono::milliseconds timeout)
{
    const auto end = Clock::now() + timeout;
    while (!done()) {
        if (Clock::now() > end)
            return false;
        std::this_thread::sleep_for(1ms);
    }
    return true;
}

QString expandHome(QString path)
{
    if (path.startsWith(QLatin1Char('~')))
        path = QDir::homePath() + path.mid(1);
    return path;
}

/// Free bytes for an unprivileged writer at \a path, or at its nearest existing parent; −1 unknown.
qint64 freeBytes(QString path)
{
    path = QFileInfo(expandHome(path)).absoluteFilePath();
    while (!path.isEmpty() && !QFileInfo::exists(path))
        path = QFileInfo(path).absolutePath() == path ? QString() : QFileInfo(path).absolutePath();
    struct statvfs st {};
    if (path.isEmpty() || ::statvfs(path.toLocal8Bit().constData(), &st) != 0)
        return -1;
    return static_cast<qint64>(st.f_bavail) * static_cast<qint64>(st.f_frsize);
}

S stateOf(const drivers::ControlLoop &loop) { return loop.latest().state; }

bool waitState(const drivers::ControlLoop &loop, std::initializer_list<S> states, std::chrono::milliseconds timeout)
{
    return pollUntil([&] { const S s = stateOf(loop); return std::find(states.begin(), states.end(), s) != states.end(); }, timeout);
}

/// Brings the loop back to Connected with the drives off (after an E-stop or a fault).
bool recover(drivers::ControlLoop &loop)
{
    const QString origin = QStringLiteral("self-test");
    const S s = stateOf(loop);
    if (s == S::EStop)
        loop.request(core::Request::ResetEStop, origin);
    else if (s == S::Fault)
        loop.request(core::Request::ResetFault, origin);
    else if (s != S::Connected && s != S::Disconnected)
        loop.request(core::Request::Disable, origin);
    return waitState(loop, {S::Connected}, 3s);
}

QString jointName(int j) { return QStringLiteral("q%1").arg(j + 1); }
double displayScale(int j) { return j == 0 ? 180.0 / std::numbers::pi : 1000.0; }
QString displayUnit(int j) { return j == 0 ? QStringLiteral("°") : QStringLiteral(" mm"); }

QByteArray configBytes(const ConsoleSystem &system)
{
    if (system.configPath().isEmpty())
        return drivers::ConfigStore::defaultsJson();
    QFile f(system.configPath());
    return f.open(QIODevice::ReadOnly) ? f.read(drivers::ConfigStore::kMaxFileBytes) : QByteArray();
}

} // namespace

const char *toString(CheckVerdict verdict)
{
    switch (verdict) {
    case CheckVerdict::Pending: return "pending";
    case CheckVerdict::Running: return "running";
    case CheckVerdict::Passed: return "passed";
    case CheckVerdict::Failed: return "failed";
    case CheckVerdict::Skipped: return "skipped";
    }
    return "?";
}

std::vector<SelfTestCheck> SelfTest::plan(const drivers::Config &config)
{
    const bool wrist = config.robot.activeTool == core::ToolKind::Instrument;
    const int wd = config.plc.watchdogMs;
    std::vector<SelfTestCheck> c;
    auto add = [&](const char *id, const char *group, const QString &title, const QString &limit, const QString &remedy) {
        SelfTestCheck k;
        k.id = QLatin1String(id);
        k.group = QLatin1String(group);
        k.title = title;
        k.limit = limit;
        k.remedy = remedy;
        c.push_back(k);
    };
    add("plc.connect", kLinks, QStringLiteral("PLC connects as the one master and takes the parameters"),
        QStringLiteral("connected, parameters read back within 10 s"),
        QStringLiteral("Check the PLC's power, network cable and address (plc.host/port); make sure no other program talks to it."));
    add("plc.version", kLinks, QStringLiteral("PLC speaks this console's ICD"), QStringLiteral("ICD_VERSION = 1"),
        QStringLiteral("Install the PLC program matching ICD-PLC v1."));
    add("plc.rtt", kLinks, QStringLiteral("200 status reads: round trip"), QStringLiteral("p99 < 5 ms, no failed read"),
        QStringLiteral("Use a direct cable or a quiet switch; check for network load between console and PLC."));
    add("plc.clock", kLinks, QStringLiteral("PLC_TIME_MS advances with time"), QStringLiteral("within ±20 % of the wall clock"),
        QStringLiteral("The PLC's motion task is not running: restart the PLC and check its program."));
    add("pico.hello", kLinks, QStringLiteral("Instrument controller (Pico) accepts the console"),
        QStringLiteral("HELLO answered within 5 s"), QStringLiteral("Check the Pico's power, address (pico.host/port) and that pico.token matches."));
    add("pico.rtt", kLinks, QStringLiteral("Pico command round trip"), QStringLiteral("max < 20 ms over ≥ 20 commands"),
        QStringLiteral("Check the network between console and Pico."));
    add("pico.telemetry", kLinks, QStringLiteral("Pico telemetry rate"), QStringLiteral("STAT at 50 Hz ± 10 %"),
        QStringLiteral("The Pico firmware is overloaded or outdated: update it."));
    add("camera.rate", kLinks, QStringLiteral("Camera delivers frames at its rate"),
        QStringLiteral("%1 frames/s ± 10 % over 2 s").arg(config.camera.fps, 0, 'f', 1),
        QStringLiteral("Check the camera cable and camera.source; a frozen picture must never be shown as live."));
    add("camera.changes", kLinks, QStringLiteral("The picture changes (not frozen)"), QStringLiteral("consecutive frames differ"),
        QStringLiteral("The video pipeline repeats one picture: restart the camera or its grabber."));
    add("input.rest", kLinks, QStringLiteral("3D mouse connected and at rest"),
        QStringLiteral("for 2 s no axis beyond the dead band (%1)").arg(config.input.deadBand, 0, 'f', 2),
        QStringLiteral("Do not touch the 3D mouse during the test; if it drifts, recalibrate or replace it."));
    add("input.clutch", kLinks, QStringLiteral("Clutch button seen when pressed"), QStringLiteral("pressed within 10 s of the prompt"),
        QStringLiteral("Check the clutch button assignment (input.clutch_button) and the device."));
    add("recording.space", kLinks, QStringLiteral("Free space for the case's recording"),
        QStringLiteral("free ≥ %1 min at the measured bit rate + the %2 MB reserve")
            .arg(config.recording.caseMinutes).arg(config.recording.minFreeBytes / 1000000),
        QStringLiteral("Free disk space or point recording.directory to a larger disk."));
    add("estop.latency", kSafety, QStringLiteral("E-stop reaches the PLC; reset clears it without power"),
        QStringLiteral("PLC reports ESTOP: worst of 5 < 50 ms; drives off after the reset"),
        QStringLiteral("Do not operate: the software E-stop path is broken. Check the PLC program and the link."));
    add("plc.watchdog", kSafety, QStringLiteral("PLC watchdog trips when the heartbeat stops (drives on, no motion)"),
        QStringLiteral("WATCHDOG within %1 ms; RESET does not re-power the drives").arg(wd + 100),
        QStringLiteral("Do not operate: a console crash would not stop the robot. Check WATCHDOG_MS and the PLC program."));
    add("pico.watchdog", kSafety, QStringLiteral("Pico watchdog trips when the console goes silent"),
        QStringLiteral("watchdog reported within 310 ms"),
        QStringLiteral("Do not use the instrument: update the Pico firmware."));
    add("limits.soft", kSafety, QStringLiteral("Targets outside the soft limits are refused"),
        QStringLiteral("every end of every axis: refused by the console, nothing sent"),
        QStringLiteral("Do not operate: check the soft limits of the configuration."));
    add("limits.plc", kMotion, QStringLiteral("The PLC itself refuses a MOVE outside its soft limits"),
        QStringLiteral("each end of each axis, narrowed to 0.5 mm (0.1°) around the axis, a MOVE 1 mm (0.2°) beyond: CMD_RESULT 4, nothing moves; limits restored"),
        QStringLiteral("Do not operate: the PLC program does not check its soft limits."));
    add("motion.home", kMotion, QStringLiteral("Robot homed"), QStringLiteral("READY (all axes homed) within 180 s"),
        QStringLiteral("Check the home sensors on the Homing page."));
    for (int j = 0; j < 3; ++j)
        add(qPrintable(QStringLiteral("motion.q%1").arg(j + 1)), kMotion,
            QStringLiteral("Small supervised move of %1 and back").arg(jointName(j)),
            QStringLiteral("following error ≤ %1%2; duration within 2 % + 50 ms of the plan")
                .arg(config.robot.joints[j].maxFollowingError / 2.0 * displayScale(j), 0, 'f', j == 0 ? 3 : 2)
                .arg(displayUnit(j)),
            QStringLiteral("Check the axis' drive, mechanics and its velocity/acceleration parameters."));
    if (!wrist)
        for (SelfTestCheck &k : c)
            if (k.id.startsWith(QLatin1String("pico.")))
                k.detail = QStringLiteral("endoscope profile: no instrument wrist");
    return c;
}

SelfTest::SelfTest(ConsoleSystem &system, SelfTestOptions options, Progress progress)
    : m_system(system), m_options(std::move(options)), m_progress(std::move(progress))
{
    m_checks = plan(system.config());
}

std::vector<SelfTestCheck> SelfTest::checks() const
{
    std::lock_guard lock(m_mutex);
    return m_checks;
}

QString SelfTest::reportJsonPath() const { return QDir(m_options.outputDir).filePath(QStringLiteral("self-test.json")); }
QString SelfTest::reportHtmlPath() const { return QDir(m_options.outputDir).filePath(QStringLiteral("self-test.html")); }

QString SelfTest::failureSummary() const
{
    QStringList out;
    for (const SelfTestCheck &c : checks())
        if (c.verdict == CheckVerdict::Failed)
            out << c.id + QStringLiteral(": ") + c.detail;
    return out.join(QStringLiteral("; "));
}

SelfTestCheck &SelfTest::check(const QString &id)
{
    for (SelfTestCheck &c : m_checks)
        if (c.id == id)
            return c;
    throw std::logic_error("unknown self-test check " + id.toStdString());
}

void SelfTest::report(const SelfTestCheck &c)
{
    if (m_progress)
        m_progress(c);
}

void SelfTest::begin(const QString &id)
{
    SelfTestCheck copy;
    {
        std::lock_guard lock(m_mutex);
        check(id).verdict = CheckVerdict::Running;
        copy = check(id);
    }
    report(copy);
}

void SelfTest::pass(const QString &id, const QString &figure, const QJsonObject &values)
{
    SelfTestCheck copy;
    {
        std::lock_guard lock(m_mutex);
        SelfTestCheck &c = check(id);
        c.verdict = CheckVerdict::Passed;
        c.figure = figure;
        c.values = values;
        copy = c;
    }
    report(copy);
}

void SelfTest::fail(const QString &id, const QString &figure, const QString &detail, const QJsonObject &values)
{
    SelfTestCheck copy;
    {
        std::lock_guard lock(m_mutex);
        SelfTestCheck &c = check(id);
        c.verdict = CheckVerdict::Failed;
        c.figure = figure;
        c.detail = detail;
        c.values = values;
        copy = c;
    }
    report(copy);
}

void SelfTest::skip(const QString &id, const QString &why)
{
    SelfTestCheck copy;
    {
        std::lock_guard lock(m_mutex);
        SelfTestCheck &c = check(id);
        c.verdict = CheckVerdict::Skipped;
        c.detail = why;
        copy = c;
    }
    report(copy);
}

int SelfTest::run(const std::atomic<bool> *cancel)
{
    m_startedAt = QDateTime::currentDateTimeUtc().toString(Qt::ISODateWithMs);
    if (!QDir().mkpath(m_options.outputDir)) {
        m_abort = QStringLiteral("cannot create %1").arg(m_options.outputDir);
        return 2;
    }
    drivers::EventLog *log = m_system.eventLog();
    if (log)
        log->log(drivers::EventKind::Operator, QStringLiteral("self-test"),
                 QStringLiteral("self-test started%1").arg(m_options.allowMotion ? QStringLiteral(" (motion allowed)") : QString()),
                 QJsonObject{{QStringLiteral("output"), m_options.outputDir}});
    m_system.setMotionBusy(true); // the configuration (and with it the loop) is not replaced meanwhile
    int rc = 2;
    try {
        rc = runChecks(cancel);
    } catch (const std::exception &e) {
        m_abort = QString::fromUtf8(e.what());
        rc = 2;
    }
    // Leave the robot as a technician expects after a test: drives off, no level held.
    m_system.plc()->holdHeartbeat(false);
    m_system.pico()->holdKeepAlive(0ms);
    m_system.loop()->request(core::Request::Disable, QStringLiteral("self-test"));
    m_system.setMotionBusy(false);
    m_endedAt = QDateTime::currentDateTimeUtc().toString(Qt::ISODateWithMs);
    QString error;
    if (!writeReport(&error)) {
        m_abort = m_abort.isEmpty() ? error : m_abort + QStringLiteral("; ") + error;
        rc = 2;
    }
    if (log)
        log->log(drivers::EventKind::Operator, QStringLiteral("self-test"),
                 rc == 0 ? QStringLiteral("self-test passed") : rc == 1 ? QStringLiteral("self-test failed: %1").arg(failureSummary())
                                                                        : QStringLiteral("self-test could not run: %1").arg(m_abort),
                 QJsonObject{{QStringLiteral("report"), reportJsonPath()}, {QStringLiteral("sha256"), m_sha256},
                             {QStringLiteral("exit_code"), rc}});
    return rc;
}

bool SelfTest::timedCheck(const QString &id, const std::function<TimedSet()> &measure, const QString &passSuffix)
{
    std::vector<TimedSet> sets;
    do {
        sets.push_back(measure());
    } while (!sets.back().within && !sets.back().final && sets.size() < static_cast<std::size_t>(kTimedSets));
    const TimedSet &last = sets.back();
    QJsonObject values = last.values;
    QJsonArray all;
    for (const TimedSet &s : sets) {
        QJsonObject v = s.values;
        v.insert(QStringLiteral("figure"), s.figure);
        v.insert(QStringLiteral("within_limit"), s.within);
        all.append(v);
    }
    values.insert(QStringLiteral("sets"), all);
    QString figure = last.figure;
    if (sets.size() > 1) {
        QStringList earlier;
        for (std::size_t i = 0; i + 1 < sets.size(); ++i)
            earlier << QStringLiteral("set %1: %2").arg(i + 1).arg(sets[i].summary.isEmpty() ? sets[i].figure : sets[i].summary);
        figure += QStringLiteral(" (set %1 of %2; %3)").arg(sets.size()).arg(kTimedSets).arg(earlier.join(QStringLiteral("; ")));
    }
    if (last.within) {
        pass(id, figure + passSuffix, values);
        return true;
    }
    const QString why = last.final || sets.size() == 1 ? last.failure : QStringLiteral("%1 in %2 sets").arg(last.failure).arg(sets.size());
    fail(id, figure, why, values);
    return false;
}

int SelfTest::runChecks(const std::atomic<bool> *cancel)
{
    auto cancelled = [&] { return cancel && cancel->load(); };
    if (!checkPlcConnect())
        return 2;
    checkPlcVersion();
    checkPlcTiming();
    checkPico();
    checkCamera();
    checkInput();
    checkRecordingSpace();
    if (cancelled())
        return 2;

    drivers::ControlLoop *loop = m_system.loop();
    if (!recover(*loop) && stateOf(*loop) != S::Connected) {
        m_abort = QStringLiteral("the console is not CONNECTED (%1): the safety checks need the drives off")
                      .arg(QString::fromLatin1(core::describe(stateOf(*loop))));
        for (const char *id : {"estop.latency", "plc.watchdog", "pico.watchdog", "limits.soft"})
            skip(QLatin1String(id), m_abort);
    } else {
        checkEStop();
        recover(*loop);
        checkPlcWatchdog();
        recover(*loop);
        checkPicoWatchdog();
        checkSoftLimits();
        recover(*loop);
    }
    if (cancelled())
        return 2;

    if (!m_options.allowMotion) {
        for (const char *id : {"limits.plc", "motion.home", "motion.q1", "motion.q2", "motion.q3"})
            skip(QLatin1String(id), QStringLiteral("motion not allowed (--allow-motion, or the operator's confirmation)"));
    } else if (checkHome()) {
        plcSoftLimitProbe();
        for (int j = 0; j < 3 && !cancelled(); ++j)
            if (!checkAxisMove(j))
                break;
        for (const char *id : {"motion.q1", "motion.q2", "motion.q3"})
            if (check(QLatin1String(id)).verdict == CheckVerdict::Pending || check(QLatin1String(id)).verdict == CheckVerdict::Running)
                skip(QLatin1String(id), QStringLiteral("an earlier motion check stopped the robot"));
    }

    bool failed = false;
    for (const SelfTestCheck &c : checks())
        failed |= c.verdict == CheckVerdict::Failed;
    return failed ? 1 : 0;
}

bool SelfTest::checkPlcConnect()
{
    drivers::PlcClient *plc = m_system.plc();
    const drivers::Config &cfg = m_system.config();
    begin(QStringLiteral("plc.connect"));
    const auto t0 = Clock::now();
    const bool connected = plc->waitForSnapshot([](const drivers::PlcSnapshot &s) {
        return s.link == drivers::PlcLinkState::Connected && s.valid && s.parametersVerified; }, 10s);
    if (!connected) {
        const drivers::PlcSnapshot s = plc->latest();
        fail(QStringLiteral("plc.connect"), drivers::describe(s.link),
             QStringLiteral("no PLC link within 10 s%1").arg(s.linkReason.isEmpty() ? QString() : QStringLiteral(": ") + s.linkReason));
        m_abort = QStringLiteral("no PLC link: nothing else can be checked");
        return false;
    }
    pass(QStringLiteral("plc.connect"), QStringLiteral("connected to %1 in %2").arg(cfg.plc.endpoint.toString(), ms(msSince(t0), 0)));
    return true;
}

void SelfTest::checkPlcVersion()
{
    begin(QStringLiteral("plc.version"));
    const drivers::PlcSnapshot first = m_system.plc()->latest();
    if (first.icdVersion == 1)
        pass(QStringLiteral("plc.version"), QStringLiteral("ICD_VERSION %1").arg(first.icdVersion), {{QStringLiteral("icd_version"), first.icdVersion}});
    else
        fail(QStringLiteral("plc.version"), QStringLiteral("ICD_VERSION %1").arg(first.icdVersion),
             QStringLiteral("the console reads ICD version 1 only"), {{QStringLiteral("icd_version"), first.icdVersion}});
}

void SelfTest::checkPlcTiming()
{
    drivers::PlcClient *plc = m_system.plc();
    begin(QStringLiteral("plc.rtt"));
    begin(QStringLiteral("plc.clock"));
    // The round trips of these reads only: the client's own statistics window (1024 reads)
    // still holds the connection's first seconds. Each new read's time is taken from the
    // snapshots (a read the waiter does not see is not counted).
    struct ReadSet {
        bool complete = false;
        double p50 = 0, p99 = 0, worst = 0;
        std::size_t reads = 0, over = 0;
        std::uint64_t errors = 0;
        double wallMs = 0, plcMs = 0;
    };
    auto readSet = [&]() {
        ReadSet rs;
        const drivers::PlcSnapshot before = plc->latest();
        const auto start = Clock::now();
        std::vector<double> rtts;
        rtts.reserve(256);
        std::uint64_t seen = before.stats.cycles;
        rs.complete = plc->waitForSnapshot(
            [&](const drivers::PlcSnapshot &s) {
                if (s.stats.cycles != seen) {
                    seen = s.stats.cycles;
                    rtts.push_back(s.stats.rttLastMs);
                }
                return rtts.size() >= kRttReads;
            },
            20s);
        const drivers::PlcSnapshot after = plc->latest();
        rs.wallMs = msSince(start);
        rs.plcMs = static_cast<double>(static_cast<std::uint32_t>(after.plcTimeMs - before.plcTimeMs));
        rs.reads = rtts.size();
        rs.errors = after.stats.errors - before.stats.errors;
        rs.over = static_cast<std::size_t>(std::count_if(rtts.begin(), rtts.end(), [](double v) { return v >= kRttLimitMs; }));
        rs.worst = rtts.empty() ? 0.0 : *std::max_element(rtts.begin(), rtts.end());
        rs.p50 = core::percentile(rtts, 0.50);
        rs.p99 = core::percentile(rtts, 0.99);
        return rs;
    };
    // A p99 over 200 reads is the second-worst read: one stall of the console's own host (a
    // virtual machine's CPU taken away for 5–11 ms was measured on the CI machines, with a
    // SCHED_FIFO thread and nothing else running) can put two reads over the limit. A failed
    // read fails at once: that is the link.
    std::vector<ReadSet> readSets;
    timedCheck(QStringLiteral("plc.rtt"), [&] {
        readSets.push_back(readSet());
        const ReadSet &rs = readSets.back();
        TimedSet t;
        t.figure = QStringLiteral("p50 %1, p99 %2 over %3 reads, %4 failed").arg(ms(rs.p50, 2), ms(rs.p99, 2)).arg(rs.reads).arg(rs.errors);
        t.summary = QStringLiteral("p99 %1, %2 of %3 reads ≥ %4 ms").arg(ms(rs.p99, 2)).arg(rs.over).arg(rs.reads).arg(kRttLimitMs, 0, 'f', 0);
        t.values = QJsonObject{{QStringLiteral("reads"), static_cast<double>(rs.reads)}, {QStringLiteral("p50_ms"), rs.p50},
                               {QStringLiteral("p99_ms"), rs.p99}, {QStringLiteral("worst_ms"), rs.worst},
                               {QStringLiteral("reads_over_limit"), static_cast<double>(rs.over)},
                               {QStringLiteral("errors"), static_cast<double>(rs.errors)}};
        t.within = rs.complete && rs.errors == 0 && rs.p99 < kRttLimitMs;
        t.final = !rs.complete || rs.errors != 0;
        t.failure = !rs.complete    ? QStringLiteral("200 reads did not complete within 20 s")
                    : rs.errors != 0 ? QStringLiteral("reads failed")
                                     : QStringLiteral("p99 round trip ≥ 5 ms");
        return t;
    });
    // The PLC clock over the same sets of reads (and more sets of its own when it is off: a stall
    // of the console during a set lengthens the wall time the PLC's clock is compared with).
    std::size_t clockSet = 0;
    timedCheck(QStringLiteral("plc.clock"), [&] {
        const ReadSet rs = clockSet < readSets.size() ? readSets[clockSet] : readSet();
        ++clockSet;
        TimedSet t;
        t.figure = QStringLiteral("PLC_TIME_MS +%1 ms in %2 ms").arg(rs.plcMs, 0, 'f', 0).arg(rs.wallMs, 0, 'f', 0);
        t.values = QJsonObject{{QStringLiteral("plc_ms"), rs.plcMs}, {QStringLiteral("wall_ms"), rs.wallMs}};
        t.within = rs.wallMs > 0 && std::abs(rs.plcMs - rs.wallMs) <= 0.2 * rs.wallMs;
        t.failure = QStringLiteral("the PLC clock does not follow the wall clock");
        return t;
    });
}

void SelfTest::checkPico()
{
    drivers::PicoClient *pico = m_system.pico();
    if (m_system.config().robot.activeTool != core::ToolKind::Instrument) {
        for (const char *id : {"pico.hello", "pico.rtt", "pico.telemetry"})
            skip(QLatin1String(id), QStringLiteral("endoscope profile: no instrument wrist"));
        return;
    }
    begin(QStringLiteral("pico.hello"));
    const auto h0 = Clock::now();
    const bool hello = pollUntil([&] { return pico->latest().authenticated; }, 5s);
    const drivers::PicoSnapshot ps = pico->latest();
    if (!hello) {
        fail(QStringLiteral("pico.hello"), QString::fromLatin1(drivers::toString(ps.linkState)),
             QStringLiteral("no HELLO within 5 s (%1)").arg(QString::fromLatin1(drivers::toString(ps.linkReason))));
        skip(QStringLiteral("pico.rtt"), QStringLiteral("no Pico session"));
        skip(QStringLiteral("pico.telemetry"), QStringLiteral("no Pico session"));
        return;
    }
    pass(QStringLiteral("pico.hello"), QStringLiteral("%1 %2 in %3").arg(ps.firmwareName, ps.firmwareVersion, ms(msSince(h0), 0)));
    begin(QStringLiteral("pico.rtt"));
    begin(QStringLiteral("pico.telemetry"));
    // A set: the commands answered over 1.2 s (the client pings at ≥ 20 Hz), each one's round
    // trip from the client's ring of recent round trips — the max of this set, not of the session.
    double telemetryHz = -1.0; // the STAT rate at the end of the last RTT set, for the first telemetry set
    timedCheck(QStringLiteral("pico.rtt"), [&] {
        const drivers::PicoLinkStats s0 = pico->latest().stats;
        std::this_thread::sleep_for(1200ms);
        const drivers::PicoLinkStats s1 = pico->latest().stats;
        telemetryHz = s1.telemetryHz;
        const std::uint64_t answered = s1.rttCount - s0.rttCount;
        const std::uint64_t inRing = std::min<std::uint64_t>(answered, drivers::PicoLinkStats::kRecentRtts);
        double worst = answered > inRing ? s1.rttMaxMs : 0.0, sum = 0.0;
        std::size_t over = 0;
        for (std::uint64_t n = s1.rttCount - inRing + 1; n <= s1.rttCount; ++n) {
            const double rtt = s1.rttRecentMs[(n - 1) % drivers::PicoLinkStats::kRecentRtts];
            worst = std::max(worst, rtt);
            sum += rtt;
            over += rtt >= kPicoRttLimitMs ? 1 : 0;
        }
        const double mean = inRing > 0 ? sum / static_cast<double>(inRing) : 0.0;
        TimedSet t;
        t.figure = QStringLiteral("max %1, mean %2 over %3 commands").arg(ms(worst, 2), ms(mean, 2)).arg(answered);
        t.summary = QStringLiteral("max %1, %2 of %3 commands ≥ %4 ms").arg(ms(worst, 2)).arg(over).arg(answered).arg(kPicoRttLimitMs, 0, 'f', 0);
        t.values = QJsonObject{{QStringLiteral("max_ms"), worst}, {QStringLiteral("mean_ms"), mean},
                               {QStringLiteral("commands"), static_cast<double>(answered)},
                               {QStringLiteral("commands_over_limit"), static_cast<double>(over)}};
        t.within = answered >= 20 && worst < kPicoRttLimitMs;
        t.final = answered == 0;
        t.failure = answered < 20 ? QStringLiteral("too few answers") : QStringLiteral("round trip ≥ 20 ms");
        return t;
    });
    timedCheck(QStringLiteral("pico.telemetry"), [&] {
        if (telemetryHz < 0.0) { // a later set: a second of STATs of its own
            std::this_thread::sleep_for(1050ms);
            telemetryHz = pico->latest().stats.telemetryHz;
        }
        const double hz = std::exchange(telemetryHz, -1.0);
        TimedSet t;
        t.figure = QStringLiteral("%1 Hz").arg(hz, 0, 'f', 1);
        t.values = QJsonObject{{QStringLiteral("hz"), hz}};
        t.within = hz >= 45.0 && hz <= 55.0;
        t.failure = QStringLiteral("STAT rate outside 45..55 Hz");
        return t;
    });
}

void SelfTest::checkCamera()
{
    const drivers::Config &cfg = m_system.config();
    begin(QStringLiteral("camera.rate"));
    begin(QStringLiteral("camera.changes"));
    drivers::CameraSource *camera = m_system.camera();
    drivers::CameraFramePtr f0, f1;
    timedCheck(QStringLiteral("camera.rate"), [&] {
        f0 = camera->latestFrame();
        const std::int64_t frames0 = camera->stats().framesCaptured;
        const auto c0 = Clock::now();
        std::this_thread::sleep_for(2s);
        const double camS = msSince(c0) / 1000.0;
        const std::int64_t frames = camera->stats().framesCaptured - frames0;
        f1 = camera->latestFrame();
        const double fps = static_cast<double>(frames) / camS;
        TimedSet t;
        t.figure = QStringLiteral("%1 frames/s (%2 frames in %3 s)").arg(fps, 0, 'f', 1).arg(frames).arg(camS, 0, 'f', 2);
        t.summary = QStringLiteral("%1 frames/s").arg(fps, 0, 'f', 1);
        t.values = QJsonObject{{QStringLiteral("fps"), fps}, {QStringLiteral("nominal_fps"), cfg.camera.fps}};
        t.within = std::abs(fps - cfg.camera.fps) <= 0.1 * cfg.camera.fps;
        t.failure = frames == 0 ? QStringLiteral("no frame arrived (%1)")
                                      .arg(camera->stateReason().isEmpty() ? drivers::CameraSource::stateName(camera->state()) : camera->stateReason())
                                : QStringLiteral("rate outside ±10 % of %1 frames/s").arg(cfg.camera.fps);
        return t;
    });
    // The picture of the last set: a frozen one never changes, whatever the rate.
    const bool changed = f0 && f1 && f0->index != f1->index && f0->image.size == f1->image.size
                         && cv::norm(f0->image, f1->image, cv::NORM_L1) > 0.0;
    if (changed)
        pass(QStringLiteral("camera.changes"), QStringLiteral("frame %1 differs from frame %2").arg(f1->index).arg(f0->index));
    else
        fail(QStringLiteral("camera.changes"), !f1 ? QStringLiteral("no picture") : QStringLiteral("frame %1 = frame %2").arg(f1->index).arg(f0 ? f0->index : -1),
             QStringLiteral("the picture does not change: frozen video must never be shown as live"));
}

void SelfTest::checkInput()
{
    const drivers::Config &cfg = m_system.config();
    // 3D mouse at rest: the device itself, or the scripted input a test plays instead.
    begin(QStringLiteral("input.rest"));
    drivers::InputSource *input = nullptr;
    if (m_system.spaceMouse()->state() == drivers::InputLinkState::Connected)
        input = m_system.spaceMouse();
    else if (!m_system.script()->script().empty())
        input = m_system.script();
    if (!input) {
        if (m_system.options().simulate)
            skip(QStringLiteral("input.rest"), QStringLiteral("no 3D mouse connected (simulated robot)"));
        else
            fail(QStringLiteral("input.rest"), QStringLiteral("not connected"), QStringLiteral("no 3D mouse (is spacenavd running?)"));
    } else {
        if (input == m_system.script())
            QMetaObject::invokeMethod(m_system.script(), [s = m_system.script()] { s->start(); }, Qt::BlockingQueuedConnection);
        double worst = 0.0;
        int worstAxis = 0;
        bool clutchSeen = false;
        const auto r0 = Clock::now();
        while (Clock::now() - r0 < 2s) {
            const drivers::InputSample sample = input->latest();
            for (int a = 0; a < 6; ++a)
                if (std::abs(sample.axes[static_cast<std::size_t>(a)]) > worst) {
                    worst = std::abs(sample.axes[static_cast<std::size_t>(a)]);
                    worstAxis = a;
                }
            clutchSeen |= sample.button(cfg.input.clutchButton);
            std::this_thread::sleep_for(5ms);
        }
        static const char *axes[] = {"x", "y", "z", "rx", "ry", "rz"};
        const QString text = QStringLiteral("%1: largest deflection %2 on %3").arg(input->name()).arg(worst, 0, 'f', 3).arg(QLatin1String(axes[worstAxis]));
        const QJsonObject values{{QStringLiteral("max_deflection"), worst}, {QStringLiteral("dead_band"), cfg.input.deadBand}};
        if (worst <= cfg.input.deadBand)
            pass(QStringLiteral("input.rest"), text, values);
        else
            fail(QStringLiteral("input.rest"), text, QStringLiteral("the 3D mouse drifts: axis %1 at %2 beyond the dead band %3")
                                                        .arg(QLatin1String(axes[worstAxis])).arg(worst, 0, 'f', 3).arg(cfg.input.deadBand, 0, 'f', 2), values);
        if (input != m_system.script() && m_options.interactive) {
            // An operator is at the console: ask for the clutch and wait for it (the checklist
            // line shows the prompt while it runs).
            {
                std::lock_guard lock(m_mutex);
                SelfTestCheck &c = check(QStringLiteral("input.clutch"));
                c.verdict = CheckVerdict::Running;
                c.figure = QStringLiteral("press and release the clutch button now (10 s)");
            }
            report(check(QStringLiteral("input.clutch")));
            const bool seen = pollUntil([&] { return input->latest().button(cfg.input.clutchButton); }, 10s);
            if (seen)
                pass(QStringLiteral("input.clutch"), QStringLiteral("button %1 seen").arg(cfg.input.clutchButton));
            else
                fail(QStringLiteral("input.clutch"), QStringLiteral("not seen in 10 s"), QStringLiteral("the clutch button was not seen when asked for"));
        }
        if (input == m_system.script()) {
            begin(QStringLiteral("input.clutch"));
            if (clutchSeen)
                pass(QStringLiteral("input.clutch"), QStringLiteral("button %1 seen").arg(cfg.input.clutchButton));
            else
                fail(QStringLiteral("input.clutch"), QStringLiteral("not seen"), QStringLiteral("the clutch button was never pressed in the script"));
        }
    }
    if (check(QStringLiteral("input.clutch")).verdict == CheckVerdict::Pending)
        skip(QStringLiteral("input.clutch"), m_options.interactive ? QStringLiteral("no 3D mouse") : QStringLiteral("needs an operator at the console (GUI)"));
}

void SelfTest::checkRecordingSpace()
{
    const drivers::Config &cfg = m_system.config();
    // Recording: the bit rate measured by recording 2 s of this camera with this codec.
    begin(QStringLiteral("recording.space"));
    drivers::RecordingSettings probeSettings = cfg.recording;
    // A fresh directory each run, removed afterwards: a probe left by an earlier run in the
    // same OUTDIR must not count (it tripled the measured rate once).
    QTemporaryDir probeDir(QDir(m_options.outputDir).filePath(QStringLiteral("recording-probe-XXXXXX")));
    probeSettings.directory = probeDir.path();
    probeSettings.minFreeBytes = 1;
    drivers::Recorder probe(probeSettings);
    probe.attach(m_system.camera());
    qint64 bytes = 0;
    if (!probeDir.isValid()) {
        fail(QStringLiteral("recording.space"), QStringLiteral("no probe recording"),
             QStringLiteral("cannot create a probe directory in %1: %2").arg(m_options.outputDir, probeDir.errorString()));
        return;
    }
    if (!probe.start()) {
        fail(QStringLiteral("recording.space"), QStringLiteral("no probe recording"), probe.errorString());
        return;
    }
    std::this_thread::sleep_for(2s);
    probe.stop();
    for (QDirIterator it(probeSettings.directory, QDir::Files, QDirIterator::Subdirectories); it.hasNext();)
        bytes += QFileInfo(it.next()).size();
    const double rate = static_cast<double>(bytes) / 2.0; // bytes/s
    const double needed = rate * 60.0 * cfg.recording.caseMinutes + static_cast<double>(cfg.recording.minFreeBytes);
    const qint64 free = freeBytes(cfg.recording.directory);
    const QString text = QStringLiteral("%1 MB free; %2 min at %3 MB/s need %4 MB")
                             .arg(free / 1.0e6, 0, 'f', 0).arg(cfg.recording.caseMinutes).arg(rate / 1.0e6, 0, 'f', 2).arg(needed / 1.0e6, 0, 'f', 0);
    const QJsonObject values{{QStringLiteral("free_bytes"), static_cast<double>(free)}, {QStringLiteral("bytes_per_s"), rate},
                             {QStringLiteral("needed_bytes"), needed}, {QStringLiteral("minutes"), cfg.recording.caseMinutes}};
    if (free < 0)
        fail(QStringLiteral("recording.space"), text, QStringLiteral("free space of %1 unknown (statvfs failed)").arg(cfg.recording.directory), values);
    else if (bytes == 0)
        fail(QStringLiteral("recording.space"), text, QStringLiteral("the probe recording wrote nothing"), values);
    else if (static_cast<double>(free) < needed)
        fail(QStringLiteral("recording.space"), text, QStringLiteral("not enough free space in %1").arg(cfg.recording.directory), values);
    else
        pass(QStringLiteral("recording.space"), text, values);
}

void SelfTest::checkEStop()
{
    drivers::ControlLoop *loop = m_system.loop();
    drivers::PlcClient *plc = m_system.plc();
    const QString origin = QStringLiteral("self-test");
    begin(QStringLiteral("estop.latency"));
    // A set: five E-stops, each timed from the request to the PLC's ESTOP, each reset. A
    // problem of the chain (no ESTOP, no latch, no reset, drives on) fails at once.
    timedCheck(QStringLiteral("estop.latency"), [&] {
        std::vector<double> latencies;
        QString problem;
        for (int i = 0; i < 5 && problem.isEmpty(); ++i) {
            const auto e0 = Clock::now();
            loop->emergencyStop(origin);
            if (!plc->waitForSnapshot([](const drivers::PlcSnapshot &s) { return s.estop; }, 1s)) {
                problem = QStringLiteral("try %1: the PLC did not report ESTOP within 1 s").arg(i + 1);
                break;
            }
            latencies.push_back(msSince(e0));
            if (!waitState(*loop, {S::EStop}, 1s))
                problem = QStringLiteral("try %1: the console did not latch E-STOP").arg(i + 1);
            loop->request(core::Request::ResetEStop, origin);
            if (!waitState(*loop, {S::Connected}, 3s) || !plc->waitForSnapshot([](const drivers::PlcSnapshot &s) { return !s.estop && !s.fault; }, 2s))
                problem = QStringLiteral("try %1: the reset did not clear the E-stop").arg(i + 1);
            else if (plc->latest().enabled)
                problem = QStringLiteral("try %1: the drives are powered after the reset").arg(i + 1);
        }
        const double worst = latencies.empty() ? 0.0 : *std::max_element(latencies.begin(), latencies.end());
        QJsonArray all;
        for (double l : latencies)
            all.append(l);
        TimedSet t;
        t.figure = QStringLiteral("worst %1 of %2 tries").arg(ms(worst, 1)).arg(latencies.size());
        t.summary = QStringLiteral("worst %1").arg(ms(worst, 1));
        t.values = QJsonObject{{QStringLiteral("latencies_ms"), all}, {QStringLiteral("worst_ms"), worst}};
        t.within = problem.isEmpty() && worst < kEStopLimitMs;
        t.final = !problem.isEmpty();
        t.failure = !problem.isEmpty() ? problem : QStringLiteral("E-stop latency ≥ 50 ms");
        if (!t.within && !t.final)
            recover(*loop);
        return t;
    });
}

void SelfTest::checkPlcWatchdog()
{
    drivers::ControlLoop *loop = m_system.loop();
    drivers::PlcClient *plc = m_system.plc();
    const drivers::Config &cfg = m_system.config();
    const QString origin = QStringLiteral("self-test");
    // PLC watchdog: drives on, no motion, heartbeat withheld. A set: one trip and its reset.
    begin(QStringLiteral("plc.watchdog"));
    const int limitMs = cfg.plc.watchdogMs + 100;
    timedCheck(QStringLiteral("plc.watchdog"), [&] {
        TimedSet t;
        t.final = true;
        loop->request(core::Request::Enable, origin);
        if (!waitState(*loop, {S::Enabled, S::Ready}, 5s)) {
            t.figure = QString::fromLatin1(core::describe(stateOf(*loop)));
            t.failure = QStringLiteral("the drives did not come on within 5 s");
            return t;
        }
        const auto w0 = Clock::now();
        plc->holdHeartbeat(true);
        const bool tripped = plc->waitForSnapshot([](const drivers::PlcSnapshot &s) { return s.watchdog; }, std::chrono::milliseconds(limitMs + 1000));
        const double latency = msSince(w0);
        plc->holdHeartbeat(false);
        t.values = QJsonObject{{QStringLiteral("latency_ms"), latency}, {QStringLiteral("watchdog_ms"), cfg.plc.watchdogMs}};
        if (!tripped) {
            t.figure = QStringLiteral("no WATCHDOG after %1").arg(ms(latency, 0));
            t.failure = QStringLiteral("the PLC kept the drives on with the heartbeat stopped");
            return t;
        }
        // The supervisor sees the fault; RESET with the heartbeat back must not re-power.
        waitState(*loop, {S::Fault}, 1s);
        loop->request(core::Request::ResetFault, origin);
        const bool cleared = waitState(*loop, {S::Connected}, 3s) && plc->waitForSnapshot([](const drivers::PlcSnapshot &s) { return !s.fault && !s.watchdog; }, 2s);
        const bool powered = plc->latest().enabled;
        t.figure = QStringLiteral("WATCHDOG after %1").arg(ms(latency, 0));
        if (!cleared) {
            t.failure = QStringLiteral("RESET did not clear the watchdog fault");
        } else if (powered) {
            t.failure = QStringLiteral("RESET re-powered the drives");
        } else {
            t.final = false; // the latency is the console's clock: measured again when over
            t.within = latency <= limitMs;
            t.failure = QStringLiteral("later than WATCHDOG_MS + 100 ms = %1 ms").arg(limitMs);
            if (!t.within)
                recover(*loop);
        }
        return t;
    }, QStringLiteral("; reset, drives off"));
}

void SelfTest::checkPicoWatchdog()
{
    drivers::ControlLoop *loop = m_system.loop();
    drivers::PicoClient *pico = m_system.pico();
    const QString origin = QStringLiteral("self-test");
    if (m_system.config().robot.activeTool != core::ToolKind::Instrument) {
        skip(QStringLiteral("pico.watchdog"), QStringLiteral("endoscope profile: no instrument wrist"));
        return;
    }
    if (!pico->latest().authenticated) {
        skip(QStringLiteral("pico.watchdog"), QStringLiteral("no Pico session"));
        return;
    }
    begin(QStringLiteral("pico.watchdog"));
    // A set: instrument enabled, the client's PINGs withheld, one trip; then drives off.
    timedCheck(QStringLiteral("pico.watchdog"), [&] {
        TimedSet t;
        t.final = true;
        loop->request(core::Request::Enable, origin);
        const bool on = waitState(*loop, {S::Enabled, S::Ready}, 5s) && pollUntil([&] { return pico->latest().flags.enabled; }, 2s);
        if (!on) {
            t.figure = QStringLiteral("not enabled");
            t.failure = QStringLiteral("the instrument motors did not come on");
            recover(*loop);
            return t;
        }
        const auto p0 = Clock::now();
        pico->holdKeepAlive(std::chrono::milliseconds(drivers::PicoClient::kMaxKeepAliveHoldMs));
        const bool tripped = pollUntil([&] { return pico->latest().flags.watchdog; }, 500ms);
        const double latency = msSince(p0);
        pico->holdKeepAlive(0ms);
        t.values = QJsonObject{{QStringLiteral("latency_ms"), latency}};
        if (!tripped) {
            t.figure = QStringLiteral("no watchdog after %1").arg(ms(latency, 0));
            t.failure = QStringLiteral("the Pico kept its motors on with the console silent");
        } else {
            t.figure = QStringLiteral("watchdog after %1").arg(ms(latency, 0));
            t.final = false; // the console's clock: measured again when over
            t.within = latency <= kPicoWatchdogLimitMs;
            t.failure = QStringLiteral("later than 310 ms");
        }
        recover(*loop);
        return t;
    });
}

void SelfTest::checkSoftLimits()
{
    drivers::ControlLoop *loop = m_system.loop();
    const drivers::Config &cfg = m_system.config();
    const QString origin = QStringLiteral("self-test");
    // Soft limits: a target just outside each end is refused before anything is sent.
    begin(QStringLiteral("limits.soft"));
    const drivers::ControlSnapshot s = loop->latest();
    const std::uint32_t wireBefore = s.lastMoveWireId;
    QStringList accepted;
    int refused = 0;
    for (int j = 0; j < 3; ++j) {
        const core::JointLimits &lim = cfg.robot.joints[static_cast<std::size_t>(j)];
        const double step = j == 0 ? 0.2 * std::numbers::pi / 180.0 : 0.001;
        for (double target : {lim.softMin - step, lim.softMax + step}) {
            drivers::MoveRequest m;
            m.target = s.measuredQ;
            m.target[j] = target;
            m.mask = static_cast<std::uint8_t>(1u << j);
            QString why;
            if (loop->requestMove(m, &why, origin) == 0)
                ++refused;
            else
                accepted << QStringLiteral("%1 = %2%3").arg(jointName(j)).arg(target * displayScale(j), 0, 'f', 2).arg(displayUnit(j));
        }
    }
    std::this_thread::sleep_for(50ms);
    const bool nothingSent = loop->latest().lastMoveWireId == wireBefore;
    const QString text = QStringLiteral("%1 of 6 refused").arg(refused);
    if (!accepted.isEmpty() || !nothingSent)
        fail(QStringLiteral("limits.soft"), text, QStringLiteral("accepted outside the soft limits: %1").arg(accepted.join(QStringLiteral(", "))),
             {{QStringLiteral("refused"), refused}});
    else
        pass(QStringLiteral("limits.soft"), text + QStringLiteral(", nothing sent"), {{QStringLiteral("refused"), refused}});
}

bool SelfTest::checkHome()
{
    drivers::ControlLoop *loop = m_system.loop();
    const QString origin = QStringLiteral("self-test");
    begin(QStringLiteral("motion.home"));
    loop->request(core::Request::Enable, origin);
    bool ready = waitState(*loop, {S::Enabled, S::Ready}, 5s);
    const auto h0 = Clock::now();
    if (ready && stateOf(*loop) == S::Enabled) {
        loop->requestHome(0, origin); // every axis, and the wrist of an instrument
        ready = waitState(*loop, {S::Homing}, 3s) && waitState(*loop, {S::Ready}, 180s);
    }
    if (!ready || stateOf(*loop) != S::Ready) {
        fail(QStringLiteral("motion.home"), QString::fromLatin1(core::describe(stateOf(*loop))), QStringLiteral("the robot did not reach READY"));
        for (const char *id : {"limits.plc", "motion.q1", "motion.q2", "motion.q3"})
            skip(QLatin1String(id), QStringLiteral("not homed"));
        return false;
    }
    pass(QStringLiteral("motion.home"), QStringLiteral("READY after %1").arg(ms(msSince(h0), 0)));
    return true;
}

bool SelfTest::checkAxisMove(int j)
{
    drivers::ControlLoop *loop = m_system.loop();
    const drivers::Config &cfg = m_system.config();
    const QString origin = QStringLiteral("self-test");
    const QString id = QStringLiteral("motion.q%1").arg(j + 1);
    begin(id);
    const core::JointLimits &lim = cfg.robot.joints[static_cast<std::size_t>(j)];
    const double allowance = lim.maxFollowingError / 2.0;
    // A set: the axis out and back. The duration is timed by the console's clock (measured again
    // when over); the following error is the PLC's own figure and a stopped or refused move is
    // the robot's: those fail at once.
    timedCheck(id, [&] {
        waitState(*loop, {S::Ready}, 5s);
        const double amount = j == 0 ? std::numbers::pi / 180.0 : 0.002;
        const Eigen::Vector3d start = loop->latest().measuredQ;
        // ± around where the axis is, inside the soft limits.
        const double there = start[j] + amount <= lim.softMax ? start[j] + amount : start[j] - amount;
        double worstFe = 0.0, worstDuration = 0.0, plannedDuration = 0.0;
        QString problem, late;
        for (double target : {there, start[j]}) {
            core::AxisProfile profile;
            const core::AxisLimits al{lim.maxVelocity, lim.maxAcceleration, lim.maxJerk};
            core::AxisProfile::plan(loop->latest().measuredQ[j], target, al, core::ProfileKind::Trapezoidal, profile);
            drivers::MoveRequest m;
            m.target = loop->latest().measuredQ;
            m.target[j] = target;
            m.mask = static_cast<std::uint8_t>(1u << j);
            m.profile = core::ProfileKind::Trapezoidal;
            QString why;
            const std::uint32_t rid = loop->requestMove(m, &why, origin);
            if (rid == 0) {
                problem = QStringLiteral("move refused: %1").arg(why);
                break;
            }
            const auto m0 = Clock::now();
            bool moving = false;
            while (msSince(m0) < 10000.0) {
                const drivers::ControlSnapshot s = loop->latest();
                if (s.state == S::Fault || s.state == S::EStop) {
                    problem = QStringLiteral("stopped by the supervisor: %1").arg(s.faultText);
                    break;
                }
                moving |= s.state == S::Moving;
                if (!moving && msSince(m0) > 2000.0) {
                    problem = QStringLiteral("the move did not start (state %1%2)")
                                  .arg(QString::fromLatin1(core::describe(s.state)),
                                       s.lastRefusal.isEmpty() ? QString() : QStringLiteral(": ") + s.lastRefusal);
                    break;
                }
                worstFe = std::max(worstFe, std::abs(s.setpointQ[j] - s.measuredQ[j]));
                if (moving && s.state == S::Ready && s.lastMoveRequestId == rid)
                    break;
                std::this_thread::sleep_for(2ms);
            }
            if (!problem.isEmpty())
                break;
            const double measured = msSince(m0) / 1000.0;
            worstDuration = std::max(worstDuration, measured - profile.duration());
            plannedDuration = std::max(plannedDuration, profile.duration());
            if (std::abs(measured - profile.duration()) > 0.02 * profile.duration() + 0.050 && late.isEmpty())
                late = QStringLiteral("took %1 s, planned %2 s").arg(measured, 0, 'f', 3).arg(profile.duration(), 0, 'f', 3);
        }
        TimedSet t;
        t.figure = QStringLiteral("following error %1%2 (limit %3%2), duration +%4 ms over %5 s planned")
                       .arg(worstFe * displayScale(j), 0, 'f', 4).arg(displayUnit(j))
                       .arg(allowance * displayScale(j), 0, 'f', 4).arg(worstDuration * 1000.0, 0, 'f', 0)
                       .arg(plannedDuration, 0, 'f', 3);
        t.summary = late.isEmpty() ? t.figure : late;
        t.values = QJsonObject{{QStringLiteral("following_error"), worstFe}, {QStringLiteral("allowance"), allowance},
                               {QStringLiteral("duration_excess_s"), worstDuration}, {QStringLiteral("planned_s"), plannedDuration}};
        t.final = !problem.isEmpty() || worstFe > allowance;
        t.within = !t.final && late.isEmpty();
        t.failure = !problem.isEmpty() ? problem : worstFe > allowance ? QStringLiteral("following error beyond half the allowance") : late;
        return t;
    });
    return stateOf(*loop) == S::Ready;
}

void SelfTest::plcSoftLimitProbe()
{
    // The PLC's own check, through the supervised path: its SOFT_MIN and SOFT_MAX of every axis
    // are narrowed to just around where the axes are, then an ordinary MOVE to each end in turn,
    // inside the console's soft limits but beyond the narrowed one, must come back CMD_RESULT 4
    // with nothing moving. A PLC that accepts one moves that axis 1 mm (0.2°) inside the real
    // limits (this runs only with motion allowed) and back; the parameters are restored and read
    // back either way.
    const QString id = QStringLiteral("limits.plc");
    begin(id);
    drivers::ControlLoop *loop = m_system.loop();
    drivers::PlcClient *plc = m_system.plc();
    const drivers::Config &cfg = m_system.config();
    const QString origin = QStringLiteral("self-test");
    const drivers::ControlSnapshot s0 = loop->latest();
    const Eigen::Vector3d here = s0.measuredQ;
    auto stepOf = [](int j) { return j == 0 ? 0.2 * std::numbers::pi / 180.0 : 0.001; };
    // An end the axis stands at (q3 homed fully retracted, say) cannot be probed without moving
    // towards the real limit: it is left out and named.
    auto probeable = [&](int j, int end) {
        const core::JointLimits &lim = cfg.robot.joints[static_cast<std::size_t>(j)];
        return end < 0 ? here[j] - 2 * stepOf(j) >= lim.softMin : here[j] + 2 * stepOf(j) <= lim.softMax;
    };
    QStringList notProbed;
    for (int j = 0; j < 3; ++j)
        for (int end : {-1, +1})
            if (!probeable(j, end))
                notProbed << QStringLiteral("%1 %2").arg(jointName(j), end < 0 ? QStringLiteral("SOFT_MIN") : QStringLiteral("SOFT_MAX"));
    if (notProbed.size() == 6) {
        skip(id, QStringLiteral("every axis stands at a soft limit"));
        return;
    }
    const drivers::PlcParameters original = drivers::PlcParameters::fromRobot(cfg.robot, cfg.plc.watchdogMs);
    drivers::PlcParameters narrowed = original;
    for (int j = 0; j < 3; ++j) {
        narrowed.axes[static_cast<std::size_t>(j)].softMin = here[j] - stepOf(j) / 2.0;
        narrowed.axes[static_cast<std::size_t>(j)].softMax = here[j] + stepOf(j) / 2.0;
    }
    // Through the console's one guarded route for parameter writes (HZ-038): refused while a
    // motion runs, and no motion starts while it is queued.
    auto write = [&](const drivers::PlcParameters &p) {
        const drivers::PlcTicket t = m_system.writePlcParameters(p, origin);
        return t.ok() && plc->waitFor(t, 3s).ok();
    };
    auto toReady = [&] {
        if (loop->latest().state == S::Fault) {
            loop->request(core::Request::ResetFault, origin);
            pollUntil([&] { return loop->latest().state != S::Fault; }, 3s);
        }
        if (loop->latest().state == S::Ready)
            return true;
        loop->request(core::Request::Enable, origin);
        return pollUntil([&] { return loop->latest().state == S::Ready; }, 5s);
    };
    if (!write(narrowed)) {
        const bool restored = write(original);
        fail(id, QStringLiteral("not written"),
             restored ? QStringLiteral("the narrowed soft limits could not be written and read back")
                      : QStringLiteral("the narrowed soft limits could not be written, nor the original restored: do not operate, "
                                       "re-apply the calibration"));
        return;
    }
    QStringList accepted, unsent;
    QJsonArray probes;
    int refused = 0;
    for (int j = 0; j < 3; ++j) {
        for (int end : {-1, +1}) {
            const QString name = QStringLiteral("%1 %2").arg(jointName(j), end < 0 ? QStringLiteral("SOFT_MIN") : QStringLiteral("SOFT_MAX"));
            if (!probeable(j, end))
                continue;
            if (!toReady()) {
                unsent << QStringLiteral("%1 (not READY: %2)").arg(name, QString::fromLatin1(core::describe(loop->latest().state)));
                continue;
            }
            const drivers::ControlSnapshot before = loop->latest();
            drivers::MoveRequest m;
            m.target = here;
            m.target[j] = here[j] + end * stepOf(j);
            m.mask = static_cast<std::uint8_t>(1u << j);
            QString why;
            const std::uint32_t rid = loop->requestMove(m, &why, origin);
            if (rid == 0) {
                unsent << QStringLiteral("%1 (%2)").arg(name, why);
                continue;
            }
            bool moved = false;
            // Refused by the PLC: the supervisor stops on the refused command (Fault) or returns
            // to READY; accepted: the axis moves. Wait for either, at most 2 s.
            pollUntil([&] {
                const drivers::ControlSnapshot s = loop->latest();
                moved |= std::abs(s.measuredQ[j] - here[j]) > stepOf(j) / 2.0;
                return s.state == S::Fault || moved
                    || (s.lastMoveRequestId == rid && s.state == S::Ready && s.lastMoveWireId != before.lastMoveWireId);
            }, 2s);
            std::this_thread::sleep_for(100ms);
            const std::uint16_t result = plc->latest().cmdResult;
            moved |= std::abs(loop->latest().measuredQ[j] - here[j]) > stepOf(j) / 2.0;
            if (moved) { // a defective PLC took it: let the move end, then bring the axis back
                pollUntil([&] { return loop->latest().state != S::Moving; }, 3s);
                if (toReady()) {
                    drivers::MoveRequest back;
                    back.target = here;
                    back.mask = m.mask;
                    // Back inside the narrowed window, which a defective PLC accepts too.
                    if (loop->requestMove(back, &why, origin) != 0) {
                        pollUntil([&] { return loop->latest().state == S::Moving; }, 1s);
                        pollUntil([&] { return loop->latest().state != S::Moving; }, 3s);
                    }
                }
            }
            probes.append(QJsonObject{{QStringLiteral("limit"), name}, {QStringLiteral("cmd_result"), result}, {QStringLiteral("moved"), moved}});
            if (moved || result != 4)
                accepted << QStringLiteral("%1 (CMD_RESULT %2%3)").arg(name).arg(result).arg(moved ? QStringLiteral(", moved") : QString());
            else
                ++refused;
        }
    }
    loop->request(core::Request::Disable, origin);
    if (loop->latest().state == S::Fault)
        loop->request(core::Request::ResetFault, origin);
    pollUntil([&] { return loop->latest().state == S::Connected; }, 3s);
    const bool restored = write(original);
    QString text = QStringLiteral("%1 of %2 refused with CMD_RESULT 4").arg(refused).arg(6 - notProbed.size());
    if (!notProbed.isEmpty())
        text += QStringLiteral(" (%1 not probed: the axis stands at it)").arg(notProbed.join(QStringLiteral(", ")));
    const QJsonObject values{{QStringLiteral("refused"), refused}, {QStringLiteral("probes"), probes},
                             {QStringLiteral("not_probed"), QJsonArray::fromStringList(notProbed)}};
    if (!restored)
        fail(id, text, QStringLiteral("the original parameters could not be restored: do not operate, re-apply the calibration"), values);
    else if (!accepted.isEmpty())
        fail(id, text, QStringLiteral("the PLC accepted a MOVE outside its soft limits: %1").arg(accepted.join(QStringLiteral(", "))), values);
    else if (!unsent.isEmpty())
        fail(id, text, QStringLiteral("probe not sent: %1").arg(unsent.join(QStringLiteral(", "))), values);
    else
        pass(id, text + QStringLiteral(", nothing moved; parameters restored"), values);
    // The moves that follow start from READY again.
    toReady();
}

bool SelfTest::writeReport(QString *error)
{
    const drivers::Config &cfg = m_system.config();
    const QByteArray configData = configBytes(m_system);
    QJsonArray checks;
    int passed = 0, failed = 0, skipped = 0;
    for (const SelfTestCheck &c : this->checks()) {
        checks.append(QJsonObject{{QStringLiteral("id"), c.id}, {QStringLiteral("group"), c.group}, {QStringLiteral("title"), c.title},
                                  {QStringLiteral("limit"), c.limit}, {QStringLiteral("figure"), c.figure},
                                  {QStringLiteral("verdict"), QString::fromLatin1(toString(c.verdict))}, {QStringLiteral("detail"), c.detail},
                                  {QStringLiteral("remedy"), c.verdict == CheckVerdict::Failed ? c.remedy : QString()},
                                  {QStringLiteral("values"), c.values}});
        passed += c.verdict == CheckVerdict::Passed;
        failed += c.verdict == CheckVerdict::Failed;
        skipped += c.verdict == CheckVerdict::Skipped;
    }
    const QString verdict = !m_abort.isEmpty() && failed == 0 ? QStringLiteral("could not run") : failed ? QStringLiteral("failed") : QStringLiteral("passed");
    const QJsonObject root{
        {QStringLiteral("verdict"), verdict},
        {QStringLiteral("aborted"), m_abort},
        {QStringLiteral("passed"), passed}, {QStringLiteral("failed"), failed}, {QStringLiteral("skipped"), skipped},
        {QStringLiteral("console_version"), QStringLiteral(SURGEON_VERSION)},
        {QStringLiteral("git_revision"), QStringLiteral(SURGEON_GIT_REVISION)},
        {QStringLiteral("config_path"), m_system.configPath().isEmpty() ? QStringLiteral("(built-in)") : m_system.configPath()},
        {QStringLiteral("config_revision"), cfg.revision},
        {QStringLiteral("config_sha256"), QString::fromLatin1(QCryptographicHash::hash(configData, QCryptographicHash::Sha256).toHex())},
        {QStringLiteral("plc"), cfg.plc.endpoint.toString()},
        {QStringLiteral("pico"), cfg.pico.endpoint.toString()},
        {QStringLiteral("simulated"), m_system.options().simulate},
        {QStringLiteral("tool"), cfg.robot.activeTool == core::ToolKind::Endoscope ? QStringLiteral("endoscope") : QStringLiteral("instrument")},
        {QStringLiteral("motion_allowed"), m_options.allowMotion},
        {QStringLiteral("started"), m_startedAt}, {QStringLiteral("ended"), m_endedAt},
        {QStringLiteral("checks"), checks},
    };
    const QByteArray json = QJsonDocument(root).toJson(QJsonDocument::Indented);
    m_sha256 = QString::fromLatin1(QCryptographicHash::hash(json, QCryptographicHash::Sha256).toHex());

    auto write = [&](const QString &path, const QByteArray &data) {
        QSaveFile f(path);
        if (!f.open(QIODevice::WriteOnly) || f.write(data) != data.size() || !f.commit()) {
            *error = QStringLiteral("cannot write %1: %2").arg(path, f.errorString());
            return false;
        }
        return true;
    };
    if (!write(reportJsonPath(), json))
        return false;

    // One printable page: the header, then a row per check.
    auto esc = [](const QString &s) { return s.toHtmlEscaped(); };
    QString html = QStringLiteral(
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>Self-test %1</title><style>"
        "@page{size:A4;margin:12mm} body{font:10pt DejaVu Sans,sans-serif;color:#111} h1{font-size:14pt;margin:0 0 4px}"
        "table{border-collapse:collapse;width:100%} td,th{border:1px solid #999;padding:2px 4px;vertical-align:top;font-size:8.5pt}"
        "th{background:#eee;text-align:left} .passed{color:#1b5e20;font-weight:bold} .failed{color:#b71c1c;font-weight:bold}"
        ".skipped{color:#666} .meta td{border:none;padding:0 8px 0 0;font-size:9pt}</style></head><body>")
                       .arg(esc(m_startedAt));
    html += QStringLiteral("<h1>Pre-operative self-test: <span class=\"%1\">%2</span></h1>")
                .arg(failed ? QStringLiteral("failed") : QStringLiteral("passed"), esc(verdict.toUpper()));
    html += QStringLiteral("<table class=\"meta\"><tr><td>Started %1</td><td>Ended %2</td><td>Console %3 (%4)</td></tr>"
                           "<tr><td>Configuration %5, revision %6</td><td colspan=\"2\">SHA-256 %7</td></tr>"
                           "<tr><td>PLC %8</td><td>Pico %9</td><td>Tool %10%11</td></tr></table><br>")
                .arg(esc(m_startedAt), esc(m_endedAt), QStringLiteral(SURGEON_VERSION), QStringLiteral(SURGEON_GIT_REVISION),
                     esc(root.value(QStringLiteral("config_path")).toString()))
                .arg(cfg.revision)
                .arg(root.value(QStringLiteral("config_sha256")).toString(), esc(cfg.plc.endpoint.toString()), esc(cfg.pico.endpoint.toString()),
                     root.value(QStringLiteral("tool")).toString(), m_system.options().simulate ? QStringLiteral(" — simulated robot") : QString());
    if (!m_abort.isEmpty())
        html += QStringLiteral("<p class=\"failed\">%1</p>").arg(esc(m_abort));
    html += QStringLiteral("<table><tr><th>Check</th><th>Limit</th><th>Measured</th><th>Verdict</th><th>Note / what to do</th></tr>");
    for (const SelfTestCheck &c : this->checks())
        html += QStringLiteral("<tr><td><b>%1</b><br>%2</td><td>%3</td><td>%4</td><td class=\"%5\">%6</td><td>%7</td></tr>")
                    .arg(esc(c.id), esc(c.title), esc(c.limit), esc(c.figure), QString::fromLatin1(toString(c.verdict)),
                         QString::fromLatin1(toString(c.verdict)).toUpper(),
                         esc(c.verdict == CheckVerdict::Failed ? c.detail + QStringLiteral(" — ") + c.remedy : c.detail));
    html += QStringLiteral("</table><p>%1 passed, %2 failed, %3 skipped. Report SHA-256 (self-test.json): %4</p></body></html>")
                .arg(passed).arg(failed).arg(skipped).arg(m_sha256);
    return write(reportHtmlPath(), html.toUtf8());
}

SelfTestLauncher::SelfTestLauncher(ConsoleSystem &system, QObject *parent) : QObject(parent), m_system(system) {}

SelfTestLauncher::~SelfTestLauncher()
{
    m_cancel = true;
    if (m_thread.joinable())
        m_thread.join();
}

bool SelfTestLauncher::start(bool allowMotion, QString *error)
{
    auto refuse = [&](const QString &why) {
        if (error)
            *error = why;
        return false;
    };
    if (m_running)
        return refuse(QStringLiteral("a self-test is already running"));
    if (m_system.motionBusy())
        return refuse(QStringLiteral("a validation run is moving the robot"));
    const S s = m_system.loop()->latest().state;
    if (s == S::Teleoperation || s == S::Moving || s == S::Homing)
        return refuse(QStringLiteral("the robot is busy (%1): stop it first").arg(QString::fromLatin1(core::describe(s))));
    if (m_thread.joinable())
        m_thread.join();
    m_dir = QDir(dataDirectory()).filePath(QStringLiteral("self-test/self-test-%1")
                                               .arg(QDateTime::currentDateTime().toString(QStringLiteral("yyyyMMdd-HHmmss"))));
    m_cancel = false;
    m_running = true;
    SelfTestOptions o;
    o.outputDir = m_dir;
    o.allowMotion = allowMotion;
    o.interactive = true;
    QPointer<SelfTestLauncher> self(this);
    m_thread = std::thread([this, self, o] {
        SelfTest test(m_system, o, [self](const SelfTestCheck &c) {
            QMetaObject::invokeMethod(qApp, [self, c] {
                if (self)
                    emit self->checkUpdated(c);
            }, Qt::QueuedConnection);
        });
        const int rc = test.run(&m_cancel);
        const QString text = rc == 0   ? QStringLiteral("Self-test passed. Report: %1 (SHA-256 %2)").arg(test.reportHtmlPath(), test.reportSha256())
                             : rc == 1 ? QStringLiteral("Self-test FAILED: %1. Report: %2").arg(test.failureSummary(), test.reportHtmlPath())
                                       : QStringLiteral("Self-test could not run%1. Report: %2")
                                             .arg(m_cancel.load() ? QStringLiteral(" to the end (aborted)") : QString(), test.reportHtmlPath());
        const QString report = test.reportJsonPath();
        QMetaObject::invokeMethod(qApp, [self, rc, text, report] {
            if (!self)
                return;
            self->m_running = false;
            self->m_system.setSelfTestResult(rc == 0, report);
            emit self->finished(rc, text);
        }, Qt::QueuedConnection);
    });
    return true;
}

void SelfTestLauncher::abort()
{
    m_cancel = true;
}

int runSelfTestCommand(const ConsoleOptions &options, const drivers::Config &config, QTextStream &out, QTextStream &err)
{
    ConsoleSystem system(config, options);
    QString error;
    if (!system.start(&error)) {
        err << "self-test: " << error << Qt::endl;
        return 2;
    }
    // Test hooks: a 3D-mouse script, and a defect of the simulated robot for a check to catch.
    if (const QString script = qEnvironmentVariable("SURGEON_SELF_TEST_INPUT"); !script.isEmpty()) {
        if (const auto e = system.script()->loadFile(script)) {
            err << "self-test: " << e->text() << Qt::endl;
            return 2;
        }
    }
    bool stallDuringPicoRtt = false;
    if (const QString defect = qEnvironmentVariable("SURGEON_SIM_DEFECT"); !defect.isEmpty()) {
        if (!options.simulate) {
            err << "self-test: SURGEON_SIM_DEFECT needs --simulate" << Qt::endl;
            return 2;
        }
        if (defect == QLatin1String("no-watchdog"))
            system.plcSimulator()->setDefect(drivers::PlcSimDefect::NoWatchdog, true);
        else if (defect == QLatin1String("no-soft-limits"))
            system.plcSimulator()->setDefect(drivers::PlcSimDefect::NoSoftLimits, true);
        else if (defect == QLatin1String("no-soft-min"))
            system.plcSimulator()->setDefect(drivers::PlcSimDefect::NoSoftMin, true);
        else if (defect == QLatin1String("slow-plc"))
            system.plcSimulator()->setLatencyMs(6);
        else if (defect == QLatin1String("frozen-camera"))
            system.camera()->simulateStall(std::chrono::minutes(10));
        else if (defect == QLatin1String("pico-no-watchdog"))
            system.picoSimulator()->setWatchdogEnabled(false);
        else if (defect == QLatin1String("slow-pico"))
            system.picoSimulator()->setAnswerDelay(25);
        else if (defect == QLatin1String("stall-during-pico-rtt"))
            stallDuringPicoRtt = true; // a sound robot, one stall of this computer: below
        else {
            err << "self-test: unknown SURGEON_SIM_DEFECT '" << defect << "'" << Qt::endl;
            return 2;
        }
    }
    SelfTestOptions o;
    o.outputDir = options.selfTestDir;
    o.allowMotion = options.allowMotion;
    std::mutex outMutex;
    SelfTest test(system, o, [&](const SelfTestCheck &c) {
        // The simulated Pico's thread loses its CPU for 40 ms once, with a command waiting, as
        // when this computer stalls: one set of pico.rtt sees it, the next does not.
        if (stallDuringPicoRtt && c.id == QLatin1String("pico.rtt") && c.verdict == CheckVerdict::Running)
            system.picoSimulator()->stallOnce(40);
        if (c.verdict == CheckVerdict::Running || c.verdict == CheckVerdict::Pending)
            return;
        std::lock_guard lock(outMutex);
        out << QStringLiteral("[%1] %2: %3").arg(QString::fromLatin1(toString(c.verdict)).toUpper(), -7).arg(c.id, c.verdict == CheckVerdict::Skipped ? c.detail : c.figure);
        if (c.verdict == CheckVerdict::Failed)
            out << QStringLiteral(" — %1 (limit: %2)").arg(c.detail, c.limit);
        out << Qt::endl;
    });
    int rc = 2;
    std::thread worker([&] {
        rc = test.run();
        QMetaObject::invokeMethod(qApp, [] { QCoreApplication::quit(); }, Qt::QueuedConnection);
    });
    QCoreApplication::exec();
    worker.join();
    system.shutdown();
    out << QStringLiteral("self-test %1: report %2 (SHA-256 %3)")
               .arg(rc == 0 ? QStringLiteral("passed") : rc == 1 ? QStringLiteral("FAILED") : QStringLiteral("could not run"),
                    test.reportJsonPath(), test.reportSha256())
        << Qt::endl;
    if (rc == 1)
        err << "self-test failed: " << test.failureSummary() << Qt::endl;
    return rc;
}

} // namespace sc::app
