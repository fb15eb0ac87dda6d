// CameraSource: classification, the synthetic endoscope (size, rate, burnt-in index), loss and
// reconnection, latest-frame-only delivery with drop counting, a looping video file, and sources
// that cannot open.
#include "sc/drivers/camera_source.h"
#include "sc/drivers/synthetic_scene.h"
#include "sc/drivers/video_clock.h"

#include <QSignalSpy>
#include <QTemporaryDir>
#include <QTest>

#include <opencv2/videoio.hpp>

#include <cmath>

using namespace std::chrono_literals;
using sc::drivers::CameraFramePtr;
using sc::drivers::CameraSettings;
using sc::drivers::CameraSource;
using sc::drivers::SyntheticScene;

Q_DECLARE_METATYPE(CameraSource::Kind)

namespace {

CameraSettings synthetic(int w = 320, int h = 240, double fps = 30.0)
{
    CameraSettings s;
    s.source = QStringLiteral("synthetic");
    s.width = w;
    s.height = h;
    s.fps = fps;
    return s;
}

/// States seen on the spy, in order, without repeats.
QList<CameraSource::State> states(const QSignalSpy &spy)
{
    QList<CameraSource::State> out;
    for (const auto &args : spy) {
        const auto s = args.at(0).value<CameraSource::State>();
        if (out.isEmpty() || out.back() != s)
            out << s;
    }
    return out;
}

} // namespace

class TestCameraSource : public QObject {
    Q_OBJECT
private slots:
    // The loop's view of the picture (HZ-020): the age of the newest frame, +inf without one,
    // and never negative for a frame stored after the loop took its cycle's time.
    void videoClockAgesTheNewestFrame()
    {
        sc::drivers::VideoClock clock;
        const auto t0 = sc::drivers::VideoClock::Clock::now();
        QVERIFY(std::isinf(clock.ageS(t0)));
        clock.frameArrived(t0);
        QCOMPARE(clock.ageS(t0 - 1ms), 0.0);
        QVERIFY(std::abs(clock.ageS(t0 + 250ms) - 0.250) < 1e-9);
        clock.frameArrived(t0 + 300ms);
        QVERIFY(std::abs(clock.ageS(t0 + 350ms) - 0.050) < 1e-9);
        clock.pictureGone();
        QVERIFY(std::isinf(clock.ageS(t0 + 350ms)));
    }

    void classify_data()
    {
        QTest::addColumn<QString>("source");
        QTest::addColumn<CameraSource::Kind>("kind");
        QTest::newRow("synthetic") << "synthetic" << CameraSource::Kind::Synthetic;
        QTest::newRow("index") << "0" << CameraSource::Kind::V4l2;
        QTest::newRow("index 12") << "12" << CameraSource::Kind::V4l2;
        QTest::newRow("device") << "/dev/video2" << CameraSource::Kind::V4l2;
        QTest::newRow("rtsp") << "rtsp://10.0.0.5:8554/scope" << CameraSource::Kind::Network;
        QTest::newRow("RTSP upper") << "RTSP://host/x" << CameraSource::Kind::Network;
        QTest::newRow("gstreamer") << "v4l2src device=/dev/video0 ! videoconvert" << CameraSource::Kind::GStreamer;
        QTest::newRow("file") << "/data/scope.mkv" << CameraSource::Kind::File;
        QTest::newRow("relative file") << "clip.avi" << CameraSource::Kind::File;
        QTest::newRow("not a device") << "/dev/videox" << CameraSource::Kind::File;
    }
    void classify()
    {
        QFETCH(QString, source);
        QFETCH(CameraSource::Kind, kind);
        QCOMPARE(CameraSource::classify(source), kind);
    }

    void gstreamerPipelineGetsAppsink()
    {
        QCOMPARE(CameraSource::gstreamerPipeline(QStringLiteral("videotestsrc ! video/x-raw,width=320")),
                 QStringLiteral("videotestsrc ! video/x-raw,width=320 ! videoconvert ! appsink drop=true max-buffers=2"));
        const QString own = QStringLiteral("videotestsrc ! appsink name=s drop=true max-buffers=1");
        QCOMPARE(CameraSource::gstreamerPipeline(own), own);
    }

    void rejectsImpossibleSettings_data()
    {
        QTest::addColumn<QString>("source");
        QTest::addColumn<int>("width");
        QTest::addColumn<double>("fps");
        QTest::newRow("empty source") << "" << 320 << 30.0;
        QTest::newRow("tiny") << "synthetic" << 10 << 30.0;
        QTest::newRow("zero fps") << "synthetic" << 320 << 0.0;
        QTest::newRow("nan fps") << "synthetic" << 320 << std::nan("");
    }
    void rejectsImpossibleSettings()
    {
        QFETCH(QString, source);
        QFETCH(int, width);
        QFETCH(double, fps);
        CameraSettings s = synthetic(width, 240, fps);
        s.source = source;
        CameraSource cam(s);
        QVERIFY(!cam.start());
        QVERIFY(!cam.errorString().isEmpty());
        QVERIFY(!cam.isStarted());
    }

    void sceneIndexRoundTrip()
    {
        for (const auto &[w, h] : {std::pair{320, 240}, std::pair{1920, 1080}, std::pair{640, 480}}) {
            SyntheticScene scene(w, h);
            cv::Mat frame;
            for (const std::int64_t i : {0LL, 1LL, 77LL, 123456LL, (1LL << 24) - 1}) {
                scene.render(frame, i, double(i) / 30.0);
                QCOMPARE(frame.cols, w);
                QCOMPARE(frame.rows, h);
                QCOMPARE(frame.type(), CV_8UC3);
                const auto decoded = SyntheticScene::decodeFrameIndex(frame);
                QVERIFY2(decoded.has_value(), qPrintable(QStringLiteral("%1x%2 #%3").arg(w).arg(h).arg(i)));
                QCOMPARE(*decoded, i);
            }
            // Tissue in the middle is red-dominant, the rim outside the scope circle is black.
            const cv::Scalar centre = cv::mean(frame(cv::Rect(w / 2 - 10, h / 2 - 10, 20, 20)));
            QVERIFY(centre[2] > centre[1] + 40 && centre[2] > centre[0] + 40);
            const cv::Vec3b corner = frame.at<cv::Vec3b>(h / 3, 2);
            QVERIFY(corner[0] < 10 && corner[1] < 10 && corner[2] < 10);
        }
        QVERIFY(!SyntheticScene::decodeFrameIndex(cv::Mat(240, 320, CV_8UC3, cv::Scalar(0, 0, 0))).has_value());
    }

    void syntheticDefaultsTo1080p30()
    {
        CameraSettings s;
        s.source = QStringLiteral("synthetic");
        CameraSource cam(s); // 1920x1080 @ 30 by default
        QVERIFY(cam.start()); // Opening, before the spy
        QSignalSpy stateSpy(&cam, &CameraSource::stateChanged);
        QTRY_COMPARE_WITH_TIMEOUT(cam.state(), CameraSource::State::Running, 5000);
        QTest::qWait(2500);
        const auto frame = cam.latestFrame();
        QVERIFY(frame);
        QCOMPARE(frame->size(), QSize(1920, 1080));
        QCOMPARE(SyntheticScene::decodeFrameIndex(frame->image).value_or(-1), frame->index);
        const auto st = cam.stats();
        // Paced to 30 fps: never faster; on a loaded machine it may run somewhat slower.
        QVERIFY2(st.measuredFps > 15.0 && st.measuredFps < 32.0, qPrintable(QString::number(st.measuredFps)));
        QVERIFY(st.framesCaptured >= 40 && st.framesCaptured <= 85);
        cam.stop();
        QCOMPARE(cam.state(), CameraSource::State::Stopped);
        QCOMPARE(states(stateSpy), (QList<CameraSource::State>{CameraSource::State::Running, CameraSource::State::Stopped}));
    }

    void paced320x240()
    {
        CameraSource cam(synthetic(320, 240, 30.0));
        QVERIFY(cam.start());
        QTRY_COMPARE_WITH_TIMEOUT(cam.state(), CameraSource::State::Running, 5000);
        QTest::qWait(300);
        const auto c0 = cam.stats().framesCaptured;
        const auto t0 = std::chrono::steady_clock::now();
        QTest::qWait(2000);
        const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double rate = double(cam.stats().framesCaptured - c0) / dt;
        QVERIFY2(rate > 24.0 && rate < 31.5, qPrintable(QString::number(rate)));
        const auto f = cam.latestFrame();
        QCOMPARE(f->size(), QSize(320, 240));
    }

    void lossIsReportedAndRecovered()
    {
        CameraSource cam(synthetic());
        QSignalSpy spy(&cam, &CameraSource::stateChanged);
        QVERIFY(cam.start());
        QTRY_COMPARE_WITH_TIMEOUT(cam.state(), CameraSource::State::Running, 5000);
        QVERIFY(!CameraSource(CameraSettings{}).simulateLoss(100ms)); // only the synthetic source
        QVERIFY(cam.simulateLoss(900ms));
        const auto lostAt = std::chrono::steady_clock::now();
        QTRY_COMPARE_WITH_TIMEOUT(cam.state(), CameraSource::State::Lost, 2000);
        // Reported at once (the next read), not after a timeout.
        QVERIFY(std::chrono::steady_clock::now() - lostAt < 800ms);
        QCOMPARE(cam.stateReason(), QStringLiteral("simulated signal loss"));
        const auto framesWhileLost = cam.stats().framesCaptured;
        QTest::qWait(300);
        QCOMPARE(cam.stats().framesCaptured, framesWhileLost);
        QTRY_COMPARE_WITH_TIMEOUT(cam.state(), CameraSource::State::Running, 5000);
        QTRY_VERIFY_WITH_TIMEOUT(cam.stats().framesCaptured > framesWhileLost + 5, 3000);
        QCOMPARE(cam.stats().reconnects, 1);
        QVERIFY(cam.stateReason().isEmpty());
        QCOMPARE(states(spy), (QList<CameraSource::State>{CameraSource::State::Opening, CameraSource::State::Running,
                                                           CameraSource::State::Lost, CameraSource::State::Running}));
        bool sawReason = false;
        for (const auto &args : spy)
            sawReason |= args.at(1).toString() == QLatin1String("simulated signal loss");
        QVERIFY(sawReason);
    }

    void latestFrameOnlyForSlowConsumer()
    {
        CameraSource cam(synthetic(320, 240, 30.0));
        int notifications = 0;
        connect(&cam, &CameraSource::frameAvailable, this, [&] { ++notifications; });
        QVERIFY(cam.start());
        QTRY_COMPARE_WITH_TIMEOUT(cam.state(), CameraSource::State::Running, 5000);
        QVERIFY(cam.takeLatestFrame()); // now a display consumer exists
        const auto dropped0 = cam.stats().framesDropped;
        const auto captured0 = cam.stats().framesCaptured;
        std::int64_t lastIndex = -1;
        int taken = 0;
        for (int i = 0; i < 10; ++i) {
            QTest::qWait(200); // a slow consumer: 5 takes per second against 30 frames
            const CameraFramePtr f = cam.takeLatestFrame();
            QVERIFY(f);
            QVERIFY(f->index > lastIndex + 1); // frames in between were dropped
            // The frame taken is the newest one: nothing newer than one frame period exists.
            QVERIFY(cam.latestFrame()->index - f->index <= 1);
            QCOMPARE(SyntheticScene::decodeFrameIndex(f->image).value_or(-1), f->index);
            lastIndex = f->index;
            ++taken;
        }
        cam.stop();
        const auto st = cam.stats();
        const auto captured = st.framesCaptured - captured0;
        const auto dropped = st.framesDropped - dropped0;
        QVERIFY2(captured > 30, qPrintable(QString::number(captured)));
        // Everything not taken was dropped (±2 for the extra takes and the edges of the window).
        QVERIFY2(std::abs(dropped - (captured - taken)) <= 3,
                 qPrintable(QStringLiteral("captured %1 dropped %2 taken %3").arg(captured).arg(dropped).arg(taken)));
        QVERIFY(dropped > captured / 2);
        // Notifications are coalesced: at most one per take (+1), not one per frame.
        QVERIFY2(notifications <= 2 * taken + 3, qPrintable(QString::number(notifications)));
    }

    void fileSourceLoopsAtEndOfStream()
    {
        QTemporaryDir dir;
        const QString path = dir.filePath(QStringLiteral("clip.mkv"));
        {
            SyntheticScene scene(320, 240);
            cv::VideoWriter w(path.toStdString(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30.0,
                              cv::Size(320, 240));
            QVERIFY(w.isOpened());
            cv::Mat f;
            for (int i = 0; i < 15; ++i) {
                scene.render(f, i, i / 30.0);
                w.write(f);
            }
        }
        CameraSettings s;
        s.source = path;
        CameraSource cam(s);
        QCOMPARE(cam.kind(), CameraSource::Kind::File);
        QSignalSpy spy(&cam, &CameraSource::stateChanged);
        QVERIFY(cam.start());
        QTRY_COMPARE_WITH_TIMEOUT(cam.state(), CameraSource::State::Running, 5000);
        // 15 frames at 30 fps: the end comes after ~0.5 s, then the file plays again.
        QTRY_VERIFY_WITH_TIMEOUT(cam.stats().reconnects >= 2, 8000);
        bool sawEnd = false;
        for (const auto &args : spy)
            sawEnd |= args.at(0).value<CameraSource::State>() == CameraSource::State::Lost &&
                      args.at(1).toString() == QLatin1String("end of stream");
        QVERIFY(sawEnd);
        const auto f = cam.latestFrame();
        QCOMPARE(f->size(), QSize(320, 240));
        // The file's own frame code restarts at 0 on each loop.
        const auto code = SyntheticScene::decodeFrameIndex(f->image);
        QVERIFY(code.has_value() && *code < 15);
        QVERIFY(f->index >= 30);
    }

    void unopenableSourcesGoLostAndRetry_data()
    {
        QTest::addColumn<QString>("source");
        QTest::addColumn<QString>("reasonPart");
        QTest::newRow("missing file") << "/nonexistent/scope.mkv" << "file not found";
        QTest::newRow("missing device") << "/dev/video97" << "cannot open";
        QTest::newRow("rtsp refused") << "rtsp://127.0.0.1:9/none" << "cannot open";
        QTest::newRow("gstreamer bad element") << "nosuchelement_xyz ! fakesink" << "";
    }
    void unopenableSourcesGoLostAndRetry()
    {
        QFETCH(QString, source);
        QFETCH(QString, reasonPart);
        CameraSettings s;
        s.source = source;
        CameraSource cam(s);
        QVERIFY(cam.start());
        QTRY_COMPARE_WITH_TIMEOUT(cam.state(), CameraSource::State::Lost, 8000);
        QVERIFY2(cam.stateReason().contains(reasonPart), qPrintable(cam.stateReason()));
        QVERIFY(!cam.stateReason().isEmpty());
        QVERIFY(!cam.latestFrame());
        const auto t0 = std::chrono::steady_clock::now();
        cam.stop(); // interrupts the back-off wait
        QVERIFY(std::chrono::steady_clock::now() - t0 < 6s);
        QCOMPARE(cam.state(), CameraSource::State::Stopped);
    }

    void stallKeepsRunningButStopsFrames()
    {
        CameraSource cam(synthetic());
        QVERIFY(cam.start());
        QTRY_COMPARE_WITH_TIMEOUT(cam.state(), CameraSource::State::Running, 5000);
        QVERIFY(cam.simulateStall(1500ms));
        QTest::qWait(200);
        const auto c = cam.stats().framesCaptured;
        QTest::qWait(1100);
        QVERIFY(cam.stats().framesCaptured <= c + 1);
        QCOMPARE(cam.state(), CameraSource::State::Running);
        QCOMPARE(cam.stats().measuredFps, 0.0); // a stalled source does not claim its old rate
        QTRY_VERIFY_WITH_TIMEOUT(cam.stats().framesCaptured > c + 5, 3000);
    }
};

QTEST_MAIN(TestCameraSource)
#include "tst_camera_source.moc"
