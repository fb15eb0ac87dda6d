// plc-sim: the simulated robot-structure PLC (ICD-PLC v1) as a standalone Modbus TCP server.
// Serves until SIGINT/SIGTERM; logs to stderr. See docs/plc-link.md.
#include "sc/drivers/plc_simulator.h"

#include <QString>
#include <QStringList>

#include <array>
#include <atomic>
#include <chrono>
#include <climits>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <optional>
#include <thread>
#include <vector>

namespace {

std::atomic<bool> g_quit{false};
void onSignal(int) { g_quit = true; }

const char *const kHelp = R"(usage: plc-sim [options]

Simulated robot-structure PLC implementing ICD-PLC v1 over Modbus TCP (unit id 1).

Options:
  --port P             TCP port to listen on (default 1502; 0 = any free port, printed)
  --bind ADDR          IPv4 address to bind (default 127.0.0.1)
  --seed N             seed for the start positions and the unknown encoder offsets (default 1)
  --cycle-us US        motion task period, 1000 or 2000 µs (default 1000)
  --start A,B,C        physical start positions of q1,q2,q3 in µrad,µm,µm (default: seeded
                       random, a little above each home sensor)
  --lag-ms MS          plant lag time constant (default 3)
  --icd-version N      ICD_VERSION to report (default 1; anything else tests the console's refusal)
  --quiet              do not log connections, commands and faults
  --fault SPEC         inject a fault (repeatable). SPEC is KIND[:ARGS][@START_MS][+DURATION_MS]:
                       START_MS delays it from start-up, DURATION_MS clears it again after that.
      drive:AXIS               drive fault on AXIS (1..3) -> FAULT 6
      limit-neg:AXIS           negative limit switch of AXIS forced active -> FAULT 3
      limit-pos:AXIS           positive limit switch forced active -> FAULT 3
      encoder-loss:AXIS        encoder of AXIS lost -> FAULT 9
      home-stuck:AXIS          home sensor of AXIS reads active everywhere: a HOME never ends
      ferror:AXIS:OFF[:AMP:HZ] encoder disturbance: OFF + AMP*sin(2*pi*HZ*t) units -> FAULT 2
      freeze                   the server stops answering (keeps the connections)
      stale                    answers, but the input image stops changing
      drop                     closes every connection (one shot at START_MS; +D repeats every D ms)
      latency:MS               delays every answer by MS ms
  -h, --help           this text

Examples:
  plc-sim --port 1502
  plc-sim --port 1502 --fault drive:2@10000 --fault latency:20
Exit status: 0 after SIGINT/SIGTERM, 1 if the port cannot be opened, 2 on bad arguments.
)";

[[noreturn]] void usageError(const QString &message)
{
    std::fprintf(stderr, "plc-sim: %s\n(see plc-sim --help)\n", qPrintable(message));
    std::exit(2);
}

struct TimedFault {
    QString kind;
    int axis = 0;
    double a = 0, b = 0, c = 0;
    qint64 startMs = 0;
    qint64 durationMs = -1; ///< -1: forever
    bool applied = false, cleared = false;
    qint64 nextDropMs = 0;
};

long long toInt(const QString &s, long long lo, long long hi, const QString &what)
{
    bool ok = false;
    const long long v = s.toLongLong(&ok);
    if (!ok || v < lo || v > hi)
        usageError(QStringLiteral("%1 '%2' must be an integer in %3..%4").arg(what, s).arg(lo).arg(hi));
    return v;
}

double toDouble(const QString &s, const QString &what)
{
    bool ok = false;
    const double v = s.toDouble(&ok);
    if (!ok || !std::isfinite(v))
        usageError(QStringLiteral("%1 '%2' must be a number").arg(what, s));
    return v;
}

TimedFault parseFault(const QString &specIn)
{
    TimedFault f;
    QString spec = specIn;
    const int plus = spec.indexOf(QLatin1Char('+'));
    if (plus >= 0) {
        f.durationMs = toInt(spec.mid(plus + 1), 1, 86'400'000, QStringLiteral("fault duration"));
        spec.truncate(plus);
    }
    const int at = spec.indexOf(QLatin1Char('@'));
    if (at >= 0) {
        f.startMs = toInt(spec.mid(at + 1), 0, 86'400'000, QStringLiteral("fault start"));
        spec.truncate(at);
    }
    const QStringList parts = spec.split(QLatin1Char(':'));
    f.kind = parts.value(0);
    auto axisArg = [&] {
        if (parts.size() < 2)
            usageError(QStringLiteral("--fault %1 needs an axis 1..3").arg(specIn));
        f.axis = static_cast<int>(toInt(parts[1], 1, 3, QStringLiteral("axis"))) - 1;
    };
    if (f.kind == QLatin1String("drive") || f.kind == QLatin1String("limit-neg")
        || f.kind == QLatin1String("limit-pos") || f.kind == QLatin1String("encoder-loss")
        || f.kind == QLatin1String("home-stuck")) {
        axisArg();
        if (parts.size() != 2)
            usageError(QStringLiteral("--fault %1: too many arguments").arg(specIn));
    } else if (f.kind == QLatin1String("ferror")) {
        axisArg();
        if (parts.size() != 3 && parts.size() != 5)
            usageError(QStringLiteral("--fault %1: expected ferror:AXIS:OFF[:AMP:HZ]").arg(specIn));
        f.a = toDouble(parts[2], QStringLiteral("offset"));
        if (parts.size() == 5) {
            f.b = toDouble(parts[3], QStringLiteral("amplitude"));
            f.c = toDouble(parts[4], QStringLiteral("frequency"));
        }
    } else if (f.kind == QLatin1String("latency")) {
        if (parts.size() != 2)
            usageError(QStringLiteral("--fault %1: expected latency:MS").arg(specIn));
        f.a = static_cast<double>(toInt(parts[1], 0, 10'000, QStringLiteral("latency")));
    } else if (f.kind == QLatin1String("freeze") || f.kind == QLatin1String("stale") || f.kind == QLatin1String("drop")) {
        if (parts.size() != 1)
            usageError(QStringLiteral("--fault %1 takes no arguments").arg(specIn));
    } else {
        usageError(QStringLiteral("unknown fault kind '%1'").arg(f.kind));
    }
    f.nextDropMs = f.startMs;
    return f;
}

void applyFault(sc::drivers::PlcSimulator &sim, const TimedFault &f, bool on)
{
    using sc::drivers::PlcSimFault;
    if (f.kind == QLatin1String("drive"))
        sim.setFault(PlcSimFault::DriveFault, f.axis, on);
    else if (f.kind == QLatin1String("limit-neg"))
        sim.setFault(PlcSimFault::LimitNegative, f.axis, on);
    else if (f.kind == QLatin1String("limit-pos"))
        sim.setFault(PlcSimFault::LimitPositive, f.axis, on);
    else if (f.kind == QLatin1String("encoder-loss"))
        sim.setFault(PlcSimFault::EncoderLoss, f.axis, on);
    else if (f.kind == QLatin1String("home-stuck"))
        sim.setFault(PlcSimFault::HomeSensorStuck, f.axis, on);
    else if (f.kind == QLatin1String("ferror"))
        on ? sim.setEncoderDisturbance(f.axis, f.a, f.b, f.c) : sim.setEncoderDisturbance(f.axis, 0, 0, 0);
    else if (f.kind == QLatin1String("freeze"))
        sim.setFrozen(on);
    else if (f.kind == QLatin1String("stale"))
        sim.setStaleImage(on);
    else if (f.kind == QLatin1String("latency"))
        sim.setLatencyMs(on ? static_cast<int>(f.a) : 0);
    std::fprintf(stderr, "plc-sim: fault %s %s\n", qPrintable(f.kind), on ? "on" : "off");
}

} // namespace

int main(int argc, char **argv)
{
    sc::drivers::PlcSimOptions opt;
    opt.port = sc::drivers::icd::kDefaultSimPort;
    opt.log = true;
    std::vector<TimedFault> faults;
    auto value = [&](int &i) -> QString {
        if (i + 1 >= argc)
            usageError(QStringLiteral("%1 needs a value").arg(QString::fromLocal8Bit(argv[i])));
        return QString::fromLocal8Bit(argv[++i]);
    };
    for (int i = 1; i < argc; ++i) {
        const QString a = QString::fromLocal8Bit(argv[i]);
        if (a == QLatin1String("-h") || a == QLatin1String("--help")) {
            std::fputs(kHelp, stdout);
            return 0;
        } else if (a == QLatin1String("--port")) {
            opt.port = static_cast<std::uint16_t>(toInt(value(i), 0, 65535, QStringLiteral("--port")));
        } else if (a == QLatin1String("--bind")) {
            opt.bindAddress = value(i);
        } else if (a == QLatin1String("--seed")) {
            opt.seed = static_cast<std::uint64_t>(toInt(value(i), 0, std::numeric_limits<long long>::max(), QStringLiteral("--seed")));
        } else if (a == QLatin1String("--cycle-us")) {
            const long long us = toInt(value(i), 1000, 2000, QStringLiteral("--cycle-us"));
            if (us != 1000 && us != 2000)
                usageError(QStringLiteral("--cycle-us must be 1000 or 2000"));
            opt.cyclePeriodUs = static_cast<int>(us);
        } else if (a == QLatin1String("--start")) {
            const QStringList p = value(i).split(QLatin1Char(','));
            if (p.size() != 3)
                usageError(QStringLiteral("--start needs three comma-separated positions"));
            std::array<std::int32_t, 3> s{};
            for (int k = 0; k < 3; ++k)
                s[static_cast<std::size_t>(k)] = static_cast<std::int32_t>(toInt(p[k], INT32_MIN, INT32_MAX, QStringLiteral("--start")));
            opt.startPosition = s;
        } else if (a == QLatin1String("--lag-ms")) {
            opt.plantLagS = toDouble(value(i), QStringLiteral("--lag-ms")) / 1000.0;
            if (opt.plantLagS < 0 || opt.plantLagS > 1)
                usageError(QStringLiteral("--lag-ms must be within 0..1000"));
        } else if (a == QLatin1String("--icd-version")) {
            opt.icdVersion = static_cast<std::uint16_t>(toInt(value(i), 0, 65535, QStringLiteral("--icd-version")));
        } else if (a == QLatin1String("--quiet")) {
            opt.log = false;
        } else if (a == QLatin1String("--fault")) {
            faults.push_back(parseFault(value(i)));
        } else {
            usageError(QStringLiteral("unknown argument '%1'").arg(a));
        }
    }

    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    std::signal(SIGPIPE, SIG_IGN);

    sc::drivers::PlcSimulator sim(opt);
    QString error;
    if (!sim.start(&error)) {
        std::fprintf(stderr, "plc-sim: %s\n", qPrintable(error));
        return 1;
    }
    std::fprintf(stderr, "plc-sim: listening on %s:%u\n", qPrintable(opt.bindAddress), sim.port());
    std::printf("%u\n", sim.port());
    std::fflush(stdout);

    const auto t0 = std::chrono::steady_clock::now();
    while (!g_quit) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        const qint64 ms = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0).count();
        for (TimedFault &f : faults) {
            if (f.kind == QLatin1String("drop")) {
                if (ms >= f.nextDropMs && (f.nextDropMs >= 0)) {
                    sim.dropConnections();
                    std::fprintf(stderr, "plc-sim: fault drop\n");
                    f.nextDropMs = f.durationMs > 0 ? f.nextDropMs + f.durationMs : -1;
                }
                continue;
            }
            if (!f.applied && ms >= f.startMs) {
                applyFault(sim, f, true);
                f.applied = true;
            }
            if (f.applied && !f.cleared && f.durationMs >= 0 && ms >= f.startMs + f.durationMs) {
                applyFault(sim, f, false);
                f.cleared = true;
            }
        }
    }
    std::fprintf(stderr, "plc-sim: shutting down\n");
    sim.stop();
    return 0;
}
