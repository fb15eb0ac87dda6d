// Suite "camera": synthetic 1080p render time, capture → display-ready latency (the frame
// wrapped in a QImage and drawn scaled to 1280x720, as the CameraView paints it), the cost of
// scaling 24-bit vs 32-bit images with Qt, and the recorder's encode + write time per 1080p
// frame (MJPG in .mkv, the default).
#include "bench.h"

#include "sc/core/stats.h"
#include "sc/drivers/camera_source.h"
#include "sc/drivers/recorder.h"
#include "sc/drivers/synthetic_scene.h"

#include <QCoreApplication>
#include <QEventLoop>
#include <QImage>
#include <QPainter>
#include <QTemporaryDir>
#include <QTimer>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

double mean(const std::vector<double> &v)
{
    double s = 0.0;
    for (double x : v)
        s += x;
    return v.empty() ? 0.0 : s / double(v.size());
}

void benchCamera(sc::bench::Reporter &r)
{
    // 1. Render cost of the synthetic endoscope at 1080p (one core).
    {
        sc::drivers::SyntheticScene scene(1920, 1080);
        cv::Mat frame;
        scene.render(frame, 0, 0.0); // allocation outside the timing
        std::vector<double> ms;
        for (int i = 1; i <= 150; ++i) {
            const auto t0 = Clock::now();
            scene.render(frame, i, i / 30.0);
            ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        }
        r.figure("synthetic_render_1080p_mean_ms", mean(ms), "ms");
        r.figure("synthetic_render_1080p_p95_ms", sc::core::percentile(ms, 0.95), "ms");
    }

    // 2. Capture → display-ready latency through CameraSource's latest-frame slot and the
    //    event loop, for a 1080p30 synthetic source.
    {
        sc::drivers::CameraSettings cs;
        cs.source = QStringLiteral("synthetic");
        sc::drivers::CameraSource source(cs);
        QImage target(1280, 720, QImage::Format_RGB32);
        std::vector<double> latencyMs;
        std::vector<double> drawMs;
        QObject::connect(&source, &sc::drivers::CameraSource::frameAvailable, &source, [&] {
            const auto frame = source.takeLatestFrame();
            if (!frame)
                return;
            const auto t0 = Clock::now();
            // As CameraView does: the BGRx display copy made on the capture thread, no copy here.
            const bool bgrx = !frame->display.empty();
            auto *keep = new cv::Mat(bgrx ? frame->display : frame->image);
            const QImage image(keep->data, keep->cols, keep->rows, int(keep->step),
                               bgrx ? QImage::Format_RGB32 : QImage::Format_BGR888,
                               [](void *m) { delete static_cast<cv::Mat *>(m); }, keep);
            QPainter p(&target);
            p.setRenderHint(QPainter::SmoothPixmapTransform);
            p.drawImage(target.rect(), image);
            p.end();
            const auto t1 = Clock::now();
            drawMs.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
            latencyMs.push_back(std::chrono::duration<double, std::milli>(t1 - frame->captureTime).count());
        });
        source.start();
        QEventLoop loop;
        QTimer::singleShot(4000, &loop, &QEventLoop::quit);
        loop.exec();
        const auto stats = source.stats();
        source.stop();
        r.figure("capture_to_display_ready_mean_ms", mean(latencyMs), "ms");
        r.figure("capture_to_display_ready_p95_ms", sc::core::percentile(latencyMs, 0.95), "ms");
        r.figure("draw_1080p_to_720p_mean_ms", mean(drawMs), "ms");
        r.figure("source_1080p_measured_fps", stats.measuredFps, "fps");
        r.figure("source_1080p_dropped_frames", double(stats.framesDropped), "frames");
    }

    // 3. Why the display uses a 32-bit copy: Qt's smooth scaling of BGR888 vs RGB32.
    {
        sc::drivers::SyntheticScene scene(1920, 1080);
        cv::Mat bgr;
        cv::Mat bgrx;
        scene.render(bgr, 1, 0.0);
        QImage target(1280, 720, QImage::Format_RGB32);
        auto drawCost = [&](const QImage &src) {
            const auto t0 = Clock::now();
            constexpr int kRuns = 20;
            for (int i = 0; i < kRuns; ++i) {
                QPainter p(&target);
                p.setRenderHint(QPainter::SmoothPixmapTransform);
                p.drawImage(target.rect(), src);
            }
            return std::chrono::duration<double, std::milli>(Clock::now() - t0).count() / kRuns;
        };
        r.figure("qt_smooth_scale_bgr888_1080p_to_720p_ms",
                 drawCost(QImage(bgr.data, bgr.cols, bgr.rows, int(bgr.step), QImage::Format_BGR888)), "ms");
        const auto t0 = Clock::now();
        cv::cvtColor(bgr, bgrx, cv::COLOR_BGR2BGRA);
        r.figure("bgr_to_bgrx_1080p_ms", std::chrono::duration<double, std::milli>(Clock::now() - t0).count(), "ms");
        r.figure("qt_smooth_scale_rgb32_1080p_to_720p_ms",
                 drawCost(QImage(bgrx.data, bgrx.cols, bgrx.rows, int(bgrx.step), QImage::Format_RGB32)), "ms");
    }

    // 4. Recorder: encode + write per 1080p frame, paced at 30 fps from a live source.
    {
        QTemporaryDir dir;
        sc::drivers::CameraSettings cs;
        cs.source = QStringLiteral("synthetic");
        sc::drivers::CameraSource source(cs);
        sc::drivers::RecordingSettings rs;
        rs.minFreeBytes = 0;
        sc::drivers::Recorder recorder(rs);
        recorder.attach(&source);
        source.start();
        QEventLoop loop;
        QTimer::singleShot(300, &loop, &QEventLoop::quit);
        loop.exec();
        recorder.start(dir.path());
        QTimer::singleShot(4000, &loop, &QEventLoop::quit);
        loop.exec();
        recorder.stop();
        source.stop();
        const auto st = recorder.stats();
        r.figure("recorder_write_1080p_mjpg_mean_ms", st.meanWriteMs, "ms");
        r.figure("recorder_write_1080p_mjpg_max_ms", st.maxWriteMs, "ms");
        r.figure("recorder_frames_written", double(st.framesWritten), "frames");
        r.figure("recorder_frames_dropped", double(st.framesDropped), "frames");
    }
}

} // namespace

SC_BENCH_SUITE("camera", benchCamera);
