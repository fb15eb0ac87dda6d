// Recorder: recordings read back with OpenCV and ffprobe (frame count, size, rate), the sidecar
// lines up with the video frame by frame (the synthetic source burns its frame index into each
// picture), splitting, pause, a full queue, bad codecs, the disk-space guard, snapshots, and a
// recording process killed with SIGKILL.
#include "sc/drivers/camera_source.h"
#include "sc/drivers/recorder.h"
#include "sc/drivers/synthetic_scene.h"

#include <QDir>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QRegularExpression>
#include <QSignalSpy>
#include <QStorageInfo>
#include <QTemporaryDir>
#include <QTest>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

using namespace std::chrono_literals;
using sc::drivers::CameraFrame;
using sc::drivers::CameraFramePtr;
using sc::drivers::CameraSettings;
using sc::drivers::CameraSource;
using sc::drivers::Recorder;
using sc::drivers::RecordingSettings;
using sc::drivers::RecordingTelemetry;
using sc::drivers::SyntheticScene;

namespace {

CameraSettings smallSynthetic()
{
    CameraSettings s;
    s.source = QStringLiteral("synthetic");
    s.width = 320;
    s.height = 240;
    s.fps = 30.0;
    return s;
}

RecordingSettings recording(const QString &codec = QStringLiteral("MJPG"), const QString &container = QStringLiteral("mkv"))
{
    RecordingSettings r;
    r.codec = codec;
    r.container = container;
    r.splitBytes = 0;
    r.splitSeconds = 0;
    r.minFreeBytes = 1000 * 1000;
    return r;
}

struct Probe {
    qint64 frames = -1;
    int width = 0;
    int height = 0;
    QString rate;
    QString error;
};

/// ffprobe -count_frames on the first video stream.
Probe ffprobe(const QString &path)
{
    QProcess p;
    p.start(QStringLiteral("ffprobe"),
            {QStringLiteral("-v"), QStringLiteral("error"), QStringLiteral("-count_frames"), QStringLiteral("-select_streams"),
             QStringLiteral("v:0"), QStringLiteral("-show_entries"), QStringLiteral("stream=nb_read_frames,width,height,r_frame_rate"),
             QStringLiteral("-of"), QStringLiteral("json"), path});
    Probe r;
    if (!p.waitForFinished(30000)) {
        r.error = QStringLiteral("ffprobe did not finish");
        return r;
    }
    r.error = QString::fromUtf8(p.readAllStandardError());
    const auto streams = QJsonDocument::fromJson(p.readAllStandardOutput()).object().value(QLatin1String("streams")).toArray();
    if (streams.isEmpty())
        return r;
    const QJsonObject s = streams.first().toObject();
    r.frames = s.value(QLatin1String("nb_read_frames")).toString().toLongLong();
    r.width = s.value(QLatin1String("width")).toInt();
    r.height = s.value(QLatin1String("height")).toInt();
    r.rate = s.value(QLatin1String("r_frame_rate")).toString();
    return r;
}

struct ReadBack {
    QList<std::int64_t> codes; ///< burnt-in index of each frame (-1: unreadable)
    cv::Size size;
    double fps = 0.0;
};

ReadBack readWithOpenCv(const QString &path)
{
    ReadBack r;
    cv::VideoCapture cap(path.toStdString(), cv::CAP_FFMPEG);
    if (!cap.isOpened())
        return r;
    r.fps = cap.get(cv::CAP_PROP_FPS);
    cv::Mat f;
    while (cap.read(f)) {
        r.size = f.size();
        r.codes << SyntheticScene::decodeFrameIndex(f).value_or(-1);
    }
    return r;
}

/// Complete lines only (a line cut by a crash is ignored).
QList<QJsonObject> readSidecar(const QString &path)
{
    QFile f(path);
    QList<QJsonObject> out;
    if (!f.open(QIODevice::ReadOnly))
        return out;
    const QByteArray all = f.readAll();
    const QList<QByteArray> lines = all.split('\n');
    for (int i = 0; i + 1 < lines.size(); ++i) // the last element follows the last '\n'
        out << QJsonDocument::fromJson(lines[i]).object();
    return out;
}

QString sidecarOf(const QString &video)
{
    return video.left(video.lastIndexOf(QLatin1Char('.'))) + QStringLiteral(".jsonl");
}

QStringList videos(const QString &dir, const QString &container)
{
    QStringList out;
    for (const QString &name : QDir(dir).entryList({QStringLiteral("rec-*.") + container}, QDir::Files, QDir::Name))
        out << dir + QLatin1Char('/') + name;
    return out;
}

/// Checks one recorded file against its sidecar; returns the sidecar's source frame numbers.
QList<std::int64_t> checkFile(const QString &video, qint64 expectedFrames)
{
    QList<std::int64_t> sourceFrames;
    const Probe probe = ffprobe(video);
    const ReadBack cv = readWithOpenCv(video);
    const QList<QJsonObject> side = readSidecar(sidecarOf(video));
    [&] {
        QVERIFY2(probe.frames >= 0, qPrintable(probe.error));
        QCOMPARE(probe.frames, expectedFrames);
        QCOMPARE(probe.width, 320);
        QCOMPARE(probe.height, 240);
        QCOMPARE(probe.rate, QStringLiteral("30/1"));
        QCOMPARE(qint64(cv.codes.size()), expectedFrames);
        QCOMPARE(cv.size, cv::Size(320, 240));
        QVERIFY(std::abs(cv.fps - 30.0) < 0.01);
        QCOMPARE(qint64(side.size()), expectedFrames);
        for (int i = 0; i < side.size(); ++i) {
            QCOMPARE(side[i].value(QLatin1String("frame")).toInteger(), qint64(i));
            // Frame by frame: the picture's burnt-in index is the sidecar's source frame.
            QCOMPARE(cv.codes[i], side[i].value(QLatin1String("source_frame")).toInteger());
            sourceFrames << cv.codes[i];
        }
    }();
    return sourceFrames;
}

} // namespace

class TestRecorder : public QObject {
    Q_OBJECT
private slots:
    void baseNames()
    {
        const QDateTime t(QDate(2026, 12, 14), QTime(19, 30, 12));
        QCOMPARE(Recorder::baseName(t, 1), QStringLiteral("rec-20261214-193012-001"));
        QCOMPARE(Recorder::baseName(t, 42), QStringLiteral("rec-20261214-193012-042"));
    }

    void recordsAndReadsBack_data()
    {
        QTest::addColumn<QString>("codec");
        QTest::addColumn<QString>("container");
        QTest::newRow("MJPG/mkv (default)") << "MJPG" << "mkv";
        QTest::newRow("MJPG/avi") << "MJPG" << "avi";
        QTest::newRow("FFV1/mkv") << "FFV1" << "mkv";
    }
    void recordsAndReadsBack()
    {
        QFETCH(QString, codec);
        QFETCH(QString, container);
        QTemporaryDir dir;
        CameraSource cam(smallSynthetic());
        Recorder rec(recording(codec, container));
        rec.attach(&cam);
        rec.setTelemetry({QStringLiteral("TELEOP \"A\""), {0.1, 0.02, 0.03}, {0.24, 0.17, -0.01}, {0.5, -0.25, 0.125, 0.75}});
        QSignalSpy opened(&rec, &Recorder::fileOpened);
        QSignalSpy closed(&rec, &Recorder::fileClosed);
        QSignalSpy stopped(&rec, &Recorder::stopped);
        QVERIFY(cam.start());
        QTRY_COMPARE_WITH_TIMEOUT(cam.state(), CameraSource::State::Running, 5000);
        QVERIFY2(rec.start(dir.path()), qPrintable(rec.errorString()));
        QCOMPARE(rec.state(), Recorder::State::Recording);
        QTRY_VERIFY_WITH_TIMEOUT(rec.stats().framesWritten >= 45, 10000);
        rec.stop();
        QCOMPARE(rec.state(), Recorder::State::Idle);
        const auto st = rec.stats();
        QCOMPARE(st.framesDropped, 0);
        QTRY_COMPARE(closed.count(), 1);
        QCOMPARE(opened.count(), 1);
        QCOMPARE(stopped.count(), 1);
        QVERIFY(stopped.at(0).at(0).toString().isEmpty());

        const QStringList files = videos(dir.path(), container);
        QCOMPARE(files.size(), 1);
        QCOMPARE(files.first(), opened.at(0).at(0).toString());
        QCOMPARE(closed.at(0).at(1).toLongLong(), st.framesWritten);
        QVERIFY(QRegularExpression(QStringLiteral("/rec-\\d{8}-\\d{6}-001\\.%1$").arg(container)).match(files.first()).hasMatch());
        const QList<std::int64_t> frames = checkFile(files.first(), st.framesWritten);
        if (QTest::currentTestFailed())
            return;
        for (int i = 1; i < frames.size(); ++i)
            QCOMPARE(frames[i], frames[i - 1] + 1); // nothing lost between capture and file

        const QJsonObject line = readSidecar(sidecarOf(files.first())).first();
        QCOMPARE(line.value(QLatin1String("state")).toString(), QStringLiteral("TELEOP \"A\""));
        QCOMPARE(line.value(QLatin1String("q1_rad")).toDouble(), 0.1);
        QCOMPARE(line.value(QLatin1String("q3_m")).toDouble(), 0.03);
        QCOMPARE(line.value(QLatin1String("tip_m")).toArray().at(2).toDouble(), -0.01);
        QCOMPARE(line.value(QLatin1String("wrist")).toObject().value(QLatin1String("grip")).toDouble(), 0.75);
        QCOMPARE(line.value(QLatin1String("t_s")).toDouble(), 0.0);
        QVERIFY(line.value(QLatin1String("unix_ms")).toInteger() > 1700000000000LL);
    }

    void splitsByDuration()
    {
        QTemporaryDir dir;
        CameraSource cam(smallSynthetic());
        RecordingSettings rs = recording();
        rs.splitSeconds = 1;
        Recorder rec(rs);
        rec.attach(&cam);
        QVERIFY(cam.start());
        QTRY_COMPARE_WITH_TIMEOUT(cam.state(), CameraSource::State::Running, 5000);
        QVERIFY(rec.start(dir.path()));
        QTRY_VERIFY_WITH_TIMEOUT(rec.stats().framesWritten >= 100, 15000);
        rec.stop();
        const auto st = rec.stats();
        const QStringList files = videos(dir.path(), QStringLiteral("mkv"));
        QVERIFY2(files.size() >= 4, qPrintable(files.join(QLatin1Char(' '))));
        QCOMPARE(qint64(files.size()), (st.framesWritten + 29) / 30);
        QList<std::int64_t> all;
        qint64 total = 0;
        for (int i = 0; i < files.size(); ++i) {
            QVERIFY(files[i].endsWith(QStringLiteral("-%1.mkv").arg(i + 1, 3, 10, QLatin1Char('0'))));
            const qint64 expected = i + 1 < files.size() ? 30 : st.framesWritten - 30 * i; // 1 s at 30 fps
            all << checkFile(files[i], expected);
            if (QTest::currentTestFailed())
                return;
            total += expected;
        }
        QCOMPARE(total, st.framesWritten);
        for (int i = 1; i < all.size(); ++i)
            QCOMPARE(all[i], all[i - 1] + 1); // no frame lost or doubled at a split
    }

    void splitsBySize()
    {
        QTemporaryDir dir;
        CameraSource cam(smallSynthetic());
        RecordingSettings rs = recording();
        rs.splitBytes = 150 * 1000;
        Recorder rec(rs);
        rec.attach(&cam);
        QVERIFY(cam.start());
        QVERIFY(rec.start(dir.path()));
        QTRY_VERIFY_WITH_TIMEOUT(rec.stats().framesWritten >= 60, 15000);
        rec.stop();
        const QStringList files = videos(dir.path(), QStringLiteral("mkv"));
        QVERIFY2(files.size() >= 2, qPrintable(QString::number(files.size())));
        qint64 total = 0;
        for (const QString &f : files) {
            const qint64 lines = readSidecar(sidecarOf(f)).size();
            QCOMPARE(ffprobe(f).frames, lines);
            total += lines;
        }
        QCOMPARE(total, rec.stats().framesWritten);
        // Every part but the last reached the limit (within one frame's bytes + trailer).
        for (int i = 0; i + 1 < files.size(); ++i)
            QVERIFY(QFileInfo(files[i]).size() >= rs.splitBytes - 64 * 1024);
    }

    void pauseAndResume()
    {
        QTemporaryDir dir;
        CameraSource cam(smallSynthetic());
        Recorder rec(recording());
        rec.attach(&cam);
        QSignalSpy states(&rec, &Recorder::stateChanged);
        QVERIFY(cam.start());
        QVERIFY(rec.start(dir.path()));
        QTRY_VERIFY_WITH_TIMEOUT(rec.stats().framesWritten >= 10, 10000);
        rec.pause();
        QCOMPARE(rec.state(), Recorder::State::Paused);
        QTest::qWait(150);
        const auto paused = rec.stats();
        QTest::qWait(600);
        QCOMPARE(rec.stats().framesWritten, paused.framesWritten);
        QVERIFY(std::abs(rec.stats().elapsedS - paused.elapsedS) < 1e-9); // time stands still too
        rec.resume();
        QTRY_VERIFY_WITH_TIMEOUT(rec.stats().framesWritten >= paused.framesWritten + 10, 10000);
        rec.stop();
        const QStringList files = videos(dir.path(), QStringLiteral("mkv"));
        QCOMPARE(files.size(), 1);
        const auto side = readSidecar(sidecarOf(files.first()));
        QCOMPARE(ffprobe(files.first()).frames, qint64(side.size()));
        double maxGapS = 0.0;
        for (int i = 1; i < side.size(); ++i)
            maxGapS = std::max(maxGapS, (side[i].value(QLatin1String("capture_ns")).toInteger() -
                                         side[i - 1].value(QLatin1String("capture_ns")).toInteger()) * 1e-9);
        QVERIFY2(maxGapS > 0.6, qPrintable(QString::number(maxGapS))); // the pause shows in the sidecar
        QCOMPARE(states.count(), 4); // Recording, Paused, Recording, Idle
    }

    void fullQueueDropsWithoutBlocking()
    {
        QTemporaryDir dir;
        Recorder rec(recording());
        rec.setQueueCapacity(4);
        SyntheticScene scene(1920, 1080);
        cv::Mat image;
        scene.render(image, 0, 0.0);
        // Must open a first file with the frames' size: the probe uses the last frame seen.
        auto makeFrame = [&](std::int64_t i) {
            auto f = std::make_shared<CameraFrame>();
            f->image = image;
            f->index = i;
            f->captureTime = std::chrono::steady_clock::now();
            return CameraFramePtr(f);
        };
        rec.pushFrame(makeFrame(-1));
        QVERIFY(rec.start(dir.path()));
        constexpr int kPushed = 200;
        const auto t0 = std::chrono::steady_clock::now();
        for (int i = 0; i < kPushed; ++i)
            rec.pushFrame(makeFrame(i));
        const double pushS = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        rec.stop();
        const auto st = rec.stats();
        QVERIFY2(st.framesDropped > 0, qPrintable(QString::number(st.framesDropped)));
        QCOMPARE(st.framesWritten + st.framesDropped, qint64(kPushed));
        // 200 pushes never waited for the encoder (a 1080p MJPG frame takes milliseconds).
        QVERIFY2(pushS < 0.5, qPrintable(QString::number(pushS)));
        const QStringList files = videos(dir.path(), QStringLiteral("mkv"));
        QCOMPARE(files.size(), 1);
        QCOMPARE(ffprobe(files.first()).frames, st.framesWritten);
    }

    void badCodecIsAClearError_data()
    {
        QTest::addColumn<QString>("codec");
        QTest::addColumn<QString>("container");
        QTest::addColumn<QString>("messagePart");
        QTest::newRow("unknown FOURCC") << "ZZZZ" << "mkv" << "cv::VideoWriter did not open";
        QTest::newRow("five characters") << "MJPEG" << "mkv" << "not a FOURCC";
        QTest::newRow("empty codec") << "" << "mkv" << "not a FOURCC";
        QTest::newRow("unknown container") << "MJPG" << "zzfmt" << "cv::VideoWriter did not open";
        QTest::newRow("bad extension") << "MJPG" << "m/kv" << "not a file extension";
    }
    void badCodecIsAClearError()
    {
        QFETCH(QString, codec);
        QFETCH(QString, container);
        QFETCH(QString, messagePart);
        QTemporaryDir dir;
        CameraSource cam(smallSynthetic());
        Recorder rec(recording(codec, container));
        rec.attach(&cam);
        QSignalSpy errors(&rec, &Recorder::errorOccurred);
        QVERIFY(cam.start());
        QVERIFY(!rec.start(dir.path()));
        QCOMPARE(rec.state(), Recorder::State::Idle);
        QVERIFY2(rec.errorString().contains(messagePart), qPrintable(rec.errorString()));
        if (!codec.isEmpty())
            QVERIFY(rec.errorString().contains(codec) || rec.errorString().contains(container));
        QCOMPARE(errors.count(), 1);
        QVERIFY(QDir(dir.path()).entryList(QDir::Files | QDir::Hidden).isEmpty()); // no probe left over
        QTRY_VERIFY(cam.stats().framesCaptured > 5); // the camera is unaffected
    }

    void diskSpaceGuard()
    {
        QTemporaryDir dir;
        const qint64 total = QStorageInfo(dir.path()).bytesTotal();
        QVERIFY(total > 0);
        CameraSource cam(smallSynthetic());
        QVERIFY(cam.start());
        {
            // Forced through the settings: more than the disk has → refused before any file.
            RecordingSettings rs = recording();
            rs.minFreeBytes = 2 * total;
            Recorder rec(rs);
            rec.attach(&cam);
            QVERIFY(!rec.start(dir.path()));
            QVERIFY2(rec.errorString().contains(QLatin1String("free disk space")), qPrintable(rec.errorString()));
            QVERIFY(videos(dir.path(), QStringLiteral("mkv")).isEmpty());
        }
        Recorder rec(recording());
        rec.attach(&cam);
        QSignalSpy errors(&rec, &Recorder::errorOccurred);
        QSignalSpy stopped(&rec, &Recorder::stopped);
        QVERIFY(rec.start(dir.path()));
        QTRY_VERIFY_WITH_TIMEOUT(rec.stats().framesWritten >= 15, 10000);
        rec.setMinFreeBytes(2 * total); // the disk "fills up" while recording
        QTRY_COMPARE_WITH_TIMEOUT(rec.state(), Recorder::State::Idle, 5000);
        QTRY_COMPARE(errors.count(), 1);
        QVERIFY2(errors.at(0).at(0).toString().contains(QLatin1String("free")), qPrintable(errors.at(0).at(0).toString()));
        QTRY_COMPARE(stopped.count(), 1);
        QVERIFY(!stopped.at(0).at(0).toString().isEmpty());
        // The file is complete and readable, and the rest of the system keeps going.
        const QStringList files = videos(dir.path(), QStringLiteral("mkv"));
        QCOMPARE(files.size(), 1);
        const auto written = rec.stats().framesWritten;
        QCOMPARE(ffprobe(files.first()).frames, written);
        QCOMPARE(qint64(readSidecar(sidecarOf(files.first())).size()), written);
        QCOMPARE(cam.state(), CameraSource::State::Running);
        const auto captured = cam.stats().framesCaptured;
        QTRY_VERIFY(cam.stats().framesCaptured > captured + 5);
        QVERIFY(!rec.start(dir.path())); // still too little space
        rec.stop();                       // harmless when already stopped
        QCOMPARE(stopped.count(), 1);
        rec.setMinFreeBytes(0);
        QVERIFY(rec.start(dir.path())); // space is back: recording works again
        QTRY_VERIFY_WITH_TIMEOUT(rec.stats().framesWritten >= 5, 10000);
        rec.stop();
    }

    void snapshotToPng()
    {
        QTemporaryDir dir;
        Recorder rec(recording());
        QVERIFY(rec.snapshot(dir.path()).isEmpty()); // nothing seen yet
        QVERIFY(rec.errorString().contains(QLatin1String("no frame")));
        CameraSource cam(smallSynthetic());
        rec.attach(&cam);
        QVERIFY(cam.start());
        QTRY_VERIFY(cam.stats().framesCaptured > 3);
        const QString path = rec.snapshot(dir.path() + QStringLiteral("/snaps"));
        QVERIFY2(!path.isEmpty(), qPrintable(rec.errorString()));
        QVERIFY(path.endsWith(QLatin1String(".png")));
        const cv::Mat png = cv::imread(path.toStdString());
        QCOMPARE(png.size(), cv::Size(320, 240));
        QVERIFY(SyntheticScene::decodeFrameIndex(png).has_value());
        QVERIFY(rec.snapshot(dir.path() + QStringLiteral("/snaps")) != path); // never overwrites
    }

    void sigkillLeavesReadableFile()
    {
        const QString tool = QStringLiteral(SURGEON_BIN_DIR "/surgeon-record");
        if (!QFileInfo::exists(tool))
            QFAIL("surgeon-record not built");
        QTemporaryDir dir;
        QProcess proc;
        proc.setProcessChannelMode(QProcess::ForwardedErrorChannel);
        proc.start(tool, {QStringLiteral("--width"), QStringLiteral("320"), QStringLiteral("--height"), QStringLiteral("240"),
                          QStringLiteral("--fps"), QStringLiteral("30"), QStringLiteral("--min-free-bytes"),
                          QStringLiteral("1000000"), dir.path()});
        QVERIFY(proc.waitForStarted());
        QString video;
        QTRY_VERIFY_WITH_TIMEOUT(!(video = videos(dir.path(), QStringLiteral("mkv")).value(0)).isEmpty(), 10000);
        QTRY_VERIFY_WITH_TIMEOUT(readSidecar(sidecarOf(video)).size() >= 75, 15000);
        proc.kill(); // SIGKILL: no destructor, no trailer
        QVERIFY(proc.waitForFinished(5000));
        QCOMPARE(proc.exitStatus(), QProcess::CrashExit);

        const auto side = readSidecar(sidecarOf(video));
        const Probe probe = ffprobe(video);
        const ReadBack back = readWithOpenCv(video);
        qInfo("after SIGKILL: sidecar %lld lines, ffprobe %lld frames, OpenCV %lld frames", qint64(side.size()),
              probe.frames, qint64(back.codes.size()));
        QVERIFY(probe.frames > 0);
        // All but the last few frames survive: FFmpeg hands the file its data in 512 KiB
        // blocks, so what is lost is at most one block (+ the frame being written).
        QVERIFY(probe.frames <= side.size());
        const double frameBytes = double(QFileInfo(video).size()) / double(probe.frames);
        const double lostBytes = double(side.size() - probe.frames) * frameBytes;
        QVERIFY2(lostBytes <= 512 * 1024 + 2 * frameBytes,
                 qPrintable(QStringLiteral("%1 of %2 frames, %3 bytes/frame").arg(probe.frames).arg(side.size()).arg(frameBytes)));
        QVERIFY(std::abs(qint64(back.codes.size()) - probe.frames) <= 1);
        for (int i = 0; i < back.codes.size(); ++i)
            QCOMPARE(back.codes[i], side[i].value(QLatin1String("source_frame")).toInteger());
    }
};

QTEST_MAIN(TestRecorder)
#include "tst_recorder.moc"
