// Suite "plc": PLC link cycle (FC04 read of 44 input registers + FC16 write of 16 holding
// registers) on loopback against the in-process simulated PLC at 100, 500 and 1000 Hz, and the
// same 44-register read done by the third-party client mbpoll in the same run.
#include "bench.h"

#include "sc/drivers/config.h"
#include "sc/drivers/plc_client.h"
#include "sc/drivers/plc_simulator.h"

#include <QProcess>
#include <QStandardPaths>
#include <QStringList>

#include <algorithm>
#include <chrono>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

void benchPlc(sc::bench::Reporter &r)
{
    using namespace sc::drivers;
    PlcSimOptions opt;
    opt.log = false;
    PlcSimulator sim(opt);
    QString error;
    if (!sim.start(&error)) {
        std::fprintf(stderr, "plc bench: simulator: %s\n", qPrintable(error));
        return;
    }
    const sc::core::RobotParams robot = ConfigStore::defaults().robot;
    double cycleP50At100 = 0.0;
    for (int hz : {100, 500, 1000}) {
        PlcSettings s;
        s.endpoint = {QStringLiteral("127.0.0.1"), sim.port()};
        s.cycleHz = hz;
        PlcClient client(s, robot);
        if (!client.start().ok()
            || !client.waitForSnapshot([](const PlcSnapshot &x) { return x.link == PlcLinkState::Connected && x.valid; },
                                       std::chrono::seconds(5))) {
            std::fprintf(stderr, "plc bench: no connection at %d Hz\n", hz);
            continue;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        const auto c0 = client.latest().stats.cycles;
        const auto t0 = Clock::now();
        // At least 1024 cycles (the statistics window) or 3 s.
        const auto window = std::chrono::milliseconds(std::max(3000, 1100 * 1000 / hz));
        std::this_thread::sleep_for(window);
        const PlcSnapshot snap = client.latest();
        const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
        const std::string p = "at_" + std::to_string(hz) + "hz_";
        r.figure(p + "achieved_rate", static_cast<double>(snap.stats.cycles - c0) / seconds, "Hz");
        r.figure(p + "cycle_p50", snap.stats.cycleP50Ms, "ms");
        r.figure(p + "cycle_p99", snap.stats.cycleP99Ms, "ms");
        r.figure(p + "read_rtt_p50", snap.stats.rttP50Ms, "ms");
        r.figure(p + "read_rtt_p99", snap.stats.rttP99Ms, "ms");
        r.figure(p + "jitter_p99", snap.stats.jitterP99Us, "us");
        r.figure(p + "overruns", static_cast<double>(snap.stats.overruns), "cycles");
        r.figure(p + "errors", static_cast<double>(snap.stats.errors), "count");
        if (hz == 100)
            cycleP50At100 = snap.stats.cycleP50Ms;
        client.stop();
    }

    // mbpoll: one process per read (process start + TCP connect + FC04 44 registers + close).
    const QString mbpoll = QStandardPaths::findExecutable(QStringLiteral("mbpoll"));
    if (mbpoll.isEmpty()) {
        std::fprintf(stderr, "plc bench: mbpoll not found, comparison skipped\n");
        return;
    }
    const QStringList args{QStringLiteral("-m"), QStringLiteral("tcp"), QStringLiteral("-a"), QStringLiteral("1"),
                           QStringLiteral("-p"), QString::number(sim.port()), QStringLiteral("-0"), QStringLiteral("-1"),
                           QStringLiteral("-t"), QStringLiteral("3"), QStringLiteral("-r"), QStringLiteral("0"),
                           QStringLiteral("-c"), QStringLiteral("44"), QStringLiteral("127.0.0.1")};
    constexpr int kRuns = 40;
    std::vector<double> ms;
    for (int i = 0; i < kRuns; ++i) {
        QProcess p;
        const auto t0 = Clock::now();
        p.start(mbpoll, args);
        if (!p.waitForFinished(5000) || p.exitCode() != 0) {
            std::fprintf(stderr, "plc bench: mbpoll failed: %s\n", p.readAllStandardError().constData());
            return;
        }
        ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    }
    std::sort(ms.begin(), ms.end());
    const double p50 = ms[ms.size() / 2];
    r.figure("mbpoll_read44_p50", p50, "ms");
    r.figure("mbpoll_read44_p99", ms[ms.size() - 1], "ms");
    if (cycleP50At100 > 0)
        r.figure("mbpoll_over_client_cycle_ratio", p50 / cycleP50At100, "x");
    sim.stop();
}

} // namespace

SC_BENCH_SUITE("plc", benchPlc);
