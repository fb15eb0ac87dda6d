// Suite "replay": the session review on a 1-hour 1080p recording (docs/replay.md): the time to
// open it (containers' headers and tails, the sidecars' line index), warm and with its files
// dropped from the page cache, the full telemetry scan, and the time to show a frame when
// scrubbing (random seeks, and a drag: jumps of 1–10 s back and forth), each frame decoded and
// its sidecar line parsed. Figures only, no limits here.
//
// The hour is made once per run (or kept in $SURGEON_BENCH_DIR/replay-1h with
// SURGEON_BENCH_KEEP=1): 10 s recorded by the real recorder (synthetic 1080p, MJPG/mkv), looped
// to one hour by `ffmpeg -c copy` (no re-encoding) into 2 GB parts as the recorder splits them,
// with a sidecar line per frame as the recorder writes them.
#include "bench.h"

#include "sc/core/stats.h"
#include "sc/drivers/recorder.h"
#include "sc/drivers/recording_reader.h"
#include "sc/drivers/synthetic_scene.h"

#include <QDir>
#include <QFile>
#include <QProcess>
#include <QStandardPaths>
#include <QTemporaryDir>

#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <thread>

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0)
{
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// Drops \a dir's files from the page cache (posix_fadvise DONTNEED: no root needed).
void dropCache(const QString &dir)
{
    for (const QString &n : QDir(dir).entryList(QDir::Files)) {
        const int fd = ::open(QFile::encodeName(QDir(dir).filePath(n)).constData(), O_RDONLY | O_CLOEXEC);
        if (fd < 0)
            continue;
        ::fdatasync(fd);
        ::posix_fadvise(fd, 0, 0, POSIX_FADV_DONTNEED);
        ::close(fd);
    }
}

bool makeHour(const QString &dir, std::string &why)
{
    QDir().mkpath(dir);
    if (QFile::exists(QDir(dir).filePath(QStringLiteral(".complete"))))
        return true;
    const QString ffmpeg = QStandardPaths::findExecutable(QStringLiteral("ffmpeg"));
    if (ffmpeg.isEmpty()) {
        why = "ffmpeg not installed";
        return false;
    }
    // 10 s of the synthetic endoscope at 1080p through the real recorder.
    QTemporaryDir clipDir;
    sc::drivers::RecordingSettings s;
    s.splitBytes = 0;
    s.splitSeconds = 0;
    s.minFreeBytes = 0;
    sc::drivers::Recorder rec(s);
    rec.setFrameRate(30.0);
    if (!rec.start(clipDir.path())) {
        why = rec.errorString().toStdString();
        return false;
    }
    sc::drivers::SyntheticScene scene(1920, 1080);
    const auto t0 = Clock::now();
    for (int i = 0; i < 300; ++i) {
        auto f = std::make_shared<sc::drivers::CameraFrame>();
        scene.render(f->image, i, i / 30.0);
        f->index = i;
        f->captureTime = t0 + std::chrono::microseconds(33'333LL * i);
        rec.pushFrame(f);
        while (rec.stats().queued > 8)
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    rec.stop();
    const QStringList clips = QDir(clipDir.path()).entryList({QStringLiteral("*.mkv")});
    if (clips.isEmpty()) {
        why = "the clip was not recorded";
        return false;
    }
    const QString clip = QDir(clipDir.path()).filePath(clips.front());
    // Parts of at most 2 GB, as the recorder splits (recording.split_megabytes = 2000).
    const double bytesPerFrame = double(QFileInfo(clip).size()) / 300.0;
    const int partSeconds = int(std::floor(2e9 / bytesPerFrame / 30.0));
    QProcess ff;
    ff.start(ffmpeg, {QStringLiteral("-nostdin"), QStringLiteral("-v"), QStringLiteral("error"), QStringLiteral("-y"),
                      QStringLiteral("-stream_loop"), QStringLiteral("359"), QStringLiteral("-i"), clip, QStringLiteral("-c"),
                      QStringLiteral("copy"), QStringLiteral("-f"), QStringLiteral("segment"), QStringLiteral("-segment_time"),
                      QString::number(partSeconds), QStringLiteral("-reset_timestamps"), QStringLiteral("1"),
                      QStringLiteral("-segment_start_number"), QStringLiteral("1"),
                      QDir(dir).filePath(QStringLiteral("rec-20260101-080000-%03d.mkv"))});
    if (!ff.waitForFinished(3600 * 1000) || ff.exitCode() != 0) {
        why = "ffmpeg failed: " + ff.readAllStandardError().toStdString();
        return false;
    }
    // A sidecar per part, one line per frame, as the recorder writes it.
    std::int64_t global = 0;
    const std::int64_t baseNs = 1'000'000'000'000LL, baseUnixMs = 1767254400000LL;
    const char *states[] = {"READY", "TELEOPERATION", "TELEOPERATION", "MOVING"};
    for (const QString &n : QDir(dir).entryList({QStringLiteral("rec-*.mkv")}, QDir::Files, QDir::Name)) {
        const auto probe = sc::drivers::probeVideo(QDir(dir).filePath(n));
        if (!probe) {
            why = "cannot probe a part";
            return false;
        }
        QFile side(QDir(dir).filePath(QFileInfo(n).completeBaseName() + QStringLiteral(".jsonl")));
        if (!side.open(QIODevice::WriteOnly)) {
            why = "cannot write a sidecar";
            return false;
        }
        QByteArray buf;
        const std::int64_t partStart = baseNs + std::int64_t(std::llround(double(global) * 1e9 / 30.0));
        char line[640];
        for (std::int64_t i = 0; i < probe->frames; ++i, ++global) {
            const std::int64_t ns = baseNs + std::int64_t(std::llround(double(global) * 1e9 / 30.0));
            const double t = double(global) / 30.0;
            const int len = std::snprintf(
                line, sizeof line,
                "{\"frame\":%lld,\"source_frame\":%lld,\"capture_ns\":%lld,\"unix_ms\":%lld,\"t_s\":%.9g,\"state\":\"%s\","
                "\"q1_rad\":%.9g,\"q2_m\":%.9g,\"q3_m\":%.9g,\"tip_m\":[%.9g,%.9g,%.9g],\"wrist\":{\"roll_rad\":0,\"pitch_rad\":0,"
                "\"yaw_rad\":0,\"grip\":0.5},\"qd\":[%.9g,%.9g,%.9g],\"insertion_m\":%.9g,\"clutch\":%s,\"scale\":0.2,\"fault\":\"\"}\n",
                static_cast<long long>(i), static_cast<long long>(global), static_cast<long long>(ns),
                static_cast<long long>(baseUnixMs + (ns - baseNs) / 1'000'000), double(ns - partStart) / 1e9,
                states[(global / 900) % 4], 0.3 * std::sin(t / 7), 0.2 + 0.05 * std::sin(t / 5), 0.06 + 0.02 * std::sin(t / 3),
                0.24 + 0.01 * std::sin(t), 0.17 + 0.01 * std::cos(t), 0.1, 0.3 / 7 * std::cos(t / 7), 0.01 * std::cos(t / 5),
                0.02 / 3 * std::cos(t / 3), 0.3 + 0.02 * std::sin(t / 3), (global / 150) % 2 ? "true" : "false");
            buf.append(line, len);
        }
        side.write(buf);
    }
    QFile done(QDir(dir).filePath(QStringLiteral(".complete")));
    return done.open(QIODevice::WriteOnly);
}

void benchReplay(sc::bench::Reporter &r)
{
    const QString root = qEnvironmentVariableIsSet("SURGEON_BENCH_DIR") ? qEnvironmentVariable("SURGEON_BENCH_DIR") : QDir::tempPath();
    const QString dir = QDir(root).filePath(QStringLiteral("surgeon-bench-replay-1h"));
    const bool keep = qEnvironmentVariableIntValue("SURGEON_BENCH_KEEP") == 1;
    std::string why;
    const auto made = Clock::now();
    if (!makeHour(dir, why)) {
        std::fprintf(stderr, "replay: cannot make the 1-hour recording: %s\n", why.c_str());
        return;
    }
    r.figure("make_1h_recording_s", msSince(made) / 1000.0, "s");

    // Open: warm (just written or read), then cold (files dropped from the page cache).
    std::vector<double> warm, cold;
    std::int64_t frames = 0;
    for (int run = 0; run < 5; ++run) {
        for (bool dropped : {false, true}) {
            if (dropped)
                dropCache(dir);
            sc::drivers::RecordingReader reader;
            const auto t0 = Clock::now();
            QString error;
            if (!reader.open(dir, &error)) {
                std::fprintf(stderr, "replay: %s\n", qPrintable(error));
                return;
            }
            (void)reader.frame(0); // the first picture on screen
            (dropped ? cold : warm).push_back(msSince(t0));
            frames = reader.frameCount();
        }
    }
    r.figure("frames", double(frames), "frames");
    r.figure("open_1h_1080p_warm_p50_ms", sc::core::percentile(warm, 0.5), "ms");
    r.figure("open_1h_1080p_warm_max_ms", sc::core::percentile(warm, 1.0), "ms");
    r.figure("open_1h_1080p_cold_p50_ms", sc::core::percentile(cold, 0.5), "ms");
    r.figure("open_1h_1080p_cold_max_ms", sc::core::percentile(cold, 1.0), "ms");

    sc::drivers::RecordingReader reader;
    reader.open(dir);
    auto t0 = Clock::now();
    const sc::drivers::TelemetryTrack track = reader.scan();
    r.figure("scan_1h_sidecar_s", msSince(t0) / 1000.0, "s");
    reader.adoptScan(track);

    // Random seeks over the hour, then a drag (±1..10 s), each: frame decoded + line parsed.
    std::mt19937_64 rng(17);
    auto show = [&](std::int64_t f) {
        const auto t = Clock::now();
        const cv::Mat m = reader.frame(f);
        const sc::drivers::SidecarRecord rec = reader.record(f);
        sc::bench::doNotOptimize(m.data);
        sc::bench::doNotOptimize(rec.captureNs);
        return msSince(t);
    };
    std::vector<double> random, drag;
    std::uniform_int_distribution<std::int64_t> any(0, frames - 1);
    for (int i = 0; i < 300; ++i)
        random.push_back(show(any(rng)));
    std::int64_t pos = frames / 2;
    std::uniform_int_distribution<int> jump(30, 300);
    for (int i = 0; i < 300; ++i) {
        pos = std::clamp<std::int64_t>(pos + (rng() % 2 ? 1 : -1) * jump(rng), 0, frames - 1);
        drag.push_back(show(pos));
    }
    std::vector<double> stepMs;
    for (int i = 0; i < 300; ++i)
        stepMs.push_back(show(frames / 3 + i));
    r.figure("seek_random_p50_ms", sc::core::percentile(random, 0.5), "ms");
    r.figure("seek_random_p95_ms", sc::core::percentile(random, 0.95), "ms");
    r.figure("seek_random_max_ms", sc::core::percentile(random, 1.0), "ms");
    r.figure("seek_drag_p50_ms", sc::core::percentile(drag, 0.5), "ms");
    r.figure("seek_drag_p95_ms", sc::core::percentile(drag, 0.95), "ms");
    r.figure("seek_drag_max_ms", sc::core::percentile(drag, 1.0), "ms");
    r.figure("next_frame_p50_ms", sc::core::percentile(stepMs, 0.5), "ms");
    r.figure("next_frame_p95_ms", sc::core::percentile(stepMs, 0.95), "ms");

    if (!keep)
        QDir(dir).removeRecursively();
}

} // namespace

SC_BENCH_SUITE("replay", benchReplay);
