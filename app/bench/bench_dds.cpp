// surgeon-bench dds: publish → receive latency of measured_js (sensor_msgs/JointState, the
// bridge's type, topic and QoS) between two processes on loopback, with the bridge's Cyclone DDS
// configuration (127.0.0.1, no multicast), at 100 and 1000 Hz; CPU per message on each side.
// Both sides are forked children (no DDS in the parent), each reports through a pipe. The
// target is p99 < 1 ms (docs/dds.md); nothing here asserts it.
#include "bench.h"

#include "sc/core/stats.h"
#include "sc/drivers/dds_bridge.h"

#include <dds/dds.h>

#include "sensor_msgs.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

namespace {

using namespace std::chrono;

std::int64_t monotonicNs()
{
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

double cpuSeconds()
{
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

dds_qos_t *sensorQos()
{
    dds_qos_t *q = dds_create_qos();
    dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 5);
    return q;
}

struct Side {
    dds_entity_t participant = 0, topic = 0;
};

bool open(Side &s, int domain)
{
    const QByteArray xml = sc::drivers::DdsBridge::cycloneConfigXml(QStringLiteral("127.0.0.1"));
    if (dds_create_domain(static_cast<dds_domainid_t>(domain), xml.constData()) < 0)
        return false;
    s.participant = dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
    if (s.participant < 0)
        return false;
    s.topic = dds_create_topic(s.participant, &sensor_msgs_msg_dds__JointState__desc, "rt/surgeon_bench/measured_js", nullptr, nullptr);
    return s.topic > 0;
}

void writeAll(int fd, const void *data, std::size_t n)
{
    const auto *p = static_cast<const char *>(data);
    while (n > 0) {
        const ssize_t w = ::write(fd, p, n);
        if (w <= 0)
            return;
        p += w;
        n -= static_cast<std::size_t>(w);
    }
}

bool readAll(int fd, void *data, std::size_t n)
{
    auto *p = static_cast<char *>(data);
    while (n > 0) {
        const ssize_t r = ::read(fd, p, n);
        if (r <= 0)
            return false;
        p += r;
        n -= static_cast<std::size_t>(r);
    }
    return true;
}

/// Subscriber child: latencies [ns] of up to \a count samples, then its CPU per sample.
[[noreturn]] void subscriber(int fd, int domain, int count)
{
    Side s;
    std::vector<double> latencyUs;
    latencyUs.reserve(static_cast<std::size_t>(count));
    double cpu = 0.0;
    if (open(s, domain)) {
        dds_qos_t *q = sensorQos();
        const dds_entity_t reader = dds_create_reader(s.participant, s.topic, q, nullptr);
        dds_delete_qos(q);
        const dds_entity_t ws = dds_create_waitset(s.participant);
        dds_set_status_mask(reader, DDS_DATA_AVAILABLE_STATUS);
        dds_waitset_attach(ws, reader, reader);
        const double cpu0 = cpuSeconds();
        auto last = steady_clock::now();
        bool started = false;
        while (static_cast<int>(latencyUs.size()) < count) {
            const auto waitFor = started ? DDS_SECS(1) : DDS_SECS(15);
            if (dds_waitset_wait(ws, nullptr, 0, waitFor) <= 0 && steady_clock::now() - last > seconds(1))
                break; // the publisher is done (some best-effort samples may be lost)
            void *samples[16] = {};
            dds_sample_info_t infos[16];
            const int n = dds_take(reader, samples, infos, 16, 16);
            const std::int64_t now = monotonicNs();
            for (int i = 0; i < n; ++i) {
                if (!infos[i].valid_data)
                    continue;
                const auto *m = static_cast<const sensor_msgs_msg_dds__JointState_ *>(samples[i]);
                const std::int64_t sent = static_cast<std::int64_t>(m->header.stamp.sec) * 1'000'000'000 + m->header.stamp.nanosec;
                latencyUs.push_back(static_cast<double>(now - sent) * 1e-3);
                started = true;
                last = steady_clock::now();
            }
            if (n > 0)
                dds_return_loan(reader, samples, n);
        }
        cpu = latencyUs.empty() ? 0.0 : (cpuSeconds() - cpu0) / static_cast<double>(latencyUs.size());
        dds_delete(DDS_CYCLONEDDS_HANDLE);
    }
    const std::uint64_t n = latencyUs.size();
    writeAll(fd, &n, sizeof n);
    writeAll(fd, latencyUs.data(), n * sizeof(double));
    writeAll(fd, &cpu, sizeof cpu);
    ::close(fd);
    _exit(0);
}

/// Publisher child: \a count samples at \a hz once a reader matched; its CPU per sample.
[[noreturn]] void publisher(int fd, int domain, int hz, int count)
{
    Side s;
    double cpu = -1.0;
    if (open(s, domain)) {
        dds_qos_t *q = sensorQos();
        const dds_entity_t writer = dds_create_writer(s.participant, s.topic, q, nullptr);
        dds_delete_qos(q);
        dds_publication_matched_status_t st{};
        const auto until = steady_clock::now() + seconds(10);
        while (steady_clock::now() < until && (dds_get_publication_matched_status(writer, &st) != DDS_RETCODE_OK || st.current_count == 0))
            std::this_thread::sleep_for(milliseconds(5));
        std::this_thread::sleep_for(milliseconds(300)); // the reader's side of the match, too
        char q1[] = "q1_rotation", q2[] = "q2_rail", q3[] = "q3_insertion", frame[] = "";
        char *names[3] = {q1, q2, q3};
        double pos[3] = {0.1, 0.2, 0.3}, vel[3] = {0.0, 0.0, 0.0};
        const auto period = nanoseconds(1'000'000'000LL / hz);
        auto next = steady_clock::now();
        const double cpu0 = cpuSeconds();
        for (int i = 0; i < count; ++i) {
            std::this_thread::sleep_until(next);
            next += period;
            sensor_msgs_msg_dds__JointState_ m{};
            const std::int64_t now = monotonicNs();
            m.header.stamp.sec = static_cast<std::int32_t>(now / 1'000'000'000);
            m.header.stamp.nanosec = static_cast<std::uint32_t>(now % 1'000'000'000);
            m.header.frame_id = frame;
            m.name = {3, 3, names, false};
            pos[0] = 1e-3 * i;
            m.position = {3, 3, pos, false};
            m.velocity = {3, 3, vel, false};
            dds_write(writer, &m);
        }
        cpu = (cpuSeconds() - cpu0) / count;
        std::this_thread::sleep_for(milliseconds(100));
        dds_delete(DDS_CYCLONEDDS_HANDLE);
    }
    writeAll(fd, &cpu, sizeof cpu);
    ::close(fd);
    _exit(0);
}

void run(sc::bench::Reporter &r, int hz, int count, int domain)
{
    int subPipe[2], pubPipe[2];
    if (::pipe(subPipe) != 0 || ::pipe(pubPipe) != 0)
        return;
    std::fflush(stdout);
    std::fflush(stderr);
    const pid_t sub = ::fork();
    if (sub == 0) {
        ::close(subPipe[0]);
        subscriber(subPipe[1], domain, count);
    }
    const pid_t pub = ::fork();
    if (pub == 0) {
        ::close(pubPipe[0]);
        publisher(pubPipe[1], domain, hz, count);
    }
    ::close(subPipe[1]);
    ::close(pubPipe[1]);
    std::uint64_t n = 0;
    std::vector<double> latencyUs;
    double subCpu = 0.0, pubCpu = 0.0;
    if (readAll(subPipe[0], &n, sizeof n)) {
        latencyUs.resize(n);
        readAll(subPipe[0], latencyUs.data(), n * sizeof(double));
        readAll(subPipe[0], &subCpu, sizeof subCpu);
    }
    readAll(pubPipe[0], &pubCpu, sizeof pubCpu);
    ::close(subPipe[0]);
    ::close(pubPipe[0]);
    int status = 0;
    ::waitpid(sub, &status, 0);
    ::waitpid(pub, &status, 0);
    const std::string k = std::to_string(hz) + "hz";
    r.figure("measured_js_" + k + "_received", static_cast<double>(n), "of " + std::to_string(count));
    if (n == 0)
        return;
    r.figure("measured_js_" + k + "_latency_p50_us", sc::core::percentile(latencyUs, 0.5), "us");
    r.figure("measured_js_" + k + "_latency_p99_us", sc::core::percentile(latencyUs, 0.99), "us");
    r.figure("measured_js_" + k + "_latency_max_us", *std::max_element(latencyUs.begin(), latencyUs.end()), "us");
    r.figure("measured_js_" + k + "_publisher_cpu_per_msg_us", pubCpu * 1e6, "us");
    r.figure("measured_js_" + k + "_subscriber_cpu_per_msg_us", subCpu * 1e6, "us");
}

void benchDds(sc::bench::Reporter &r)
{
    const int base = 200 + static_cast<int>(::getpid() % 15) * 2;
    run(r, 100, 500, base);       // 5 s
    run(r, 1000, 3000, base + 1); // 3 s
}

} // namespace

SC_BENCH_SUITE("dds", benchDds);
