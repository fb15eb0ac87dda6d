// Recorder: recordings read back with OpenCV and ffprobe (frame count, size, rate), the sidecar
// lines up with the video frame by frame (the synthetic source burns its frame index into each
// picture), splitting, pause, a full queue, bad codecs, unwritable directories, the disk-space
// guard, a full disk, snapshots, a recording process killed with SIGKILL, and surgeon-record's
// exit codes. The full-disk and no-mount-table cases run surgeon-record in a private mount
// namespace (unshare -m; nothing leaks out) and are skipped where mounting is not permitted.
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
#include <QStandardPaths>
#include <QTemporaryDir>
#include <QTest>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <linux/magic.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <sys/vfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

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

QString errnoText(int error)
{
    return QString::fromLocal8Bit(std::strerror(error));
}

const QString kTool = QStringLiteral(SURGEON_BIN_DIR "/surgeon-record");

struct Run {
    int code = -1;
    QString out;
    QString err;
};

Run runProcess(const QString &program, const QStringList &args, int timeoutMs)
{
    QProcess p;
    p.start(program, args);
    Run r;
    if (!p.waitForFinished(timeoutMs)) {
        p.kill();
        p.waitForFinished();
        r.err = QStringLiteral("timed out");
        return r;
    }
    r.code = p.exitStatus() == QProcess::NormalExit ? p.exitCode() : -1;
    r.out = QString::fromLocal8Bit(p.readAllStandardOutput());
    r.err = QString::fromLocal8Bit(p.readAllStandardError());
    return r;
}

/// Runs `sh -c SCRIPT sh ARGS…` in a private mount namespace, so that what the script mounts
/// vanishes with it. The script prints "in-namespace" first and exits 77 when a mount is refused.
/// Returns the run, or an empty optional with \a skipReason where this machine does not allow it.
std::optional<Run> inMountNamespace(const QString &script, const QStringList &args, int timeoutMs, QString &skipReason)
{
    const QString unshare = QStandardPaths::findExecutable(QStringLiteral("unshare"));
    if (unshare.isEmpty()) {
        skipReason = QStringLiteral("no unshare(1) (util-linux) on this machine");
        return std::nullopt;
    }
    const Run r = runProcess(unshare,
                             QStringList{QStringLiteral("--mount"), QStringLiteral("--propagation"), QStringLiteral("private"),
                                         QStringLiteral("sh"), QStringLiteral("-c"), script, QStringLiteral("sh")} + args,
                             timeoutMs);
    if (!r.out.startsWith(QLatin1String("in-namespace")) || r.code == 77) {
        skipReason = QStringLiteral("no private mount namespace or mount here (needs CAP_SYS_ADMIN): ") + r.err.trimmed();
        return std::nullopt;
    }
    return r;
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
        sc::drivers::RecordingTelemetry telemetry;
        telemetry.state = QStringLiteral("TELEOP \"A\"");
        telemetry.q = {0.1, 0.02, 0.03};
        telemetry.tip = {0.24, 0.17, -0.01};
        telemetry.wrist = {0.5, -0.25, 0.125, 0.75};
        telemetry.qd = {0.01, -0.002, 0.003};
        telemetry.insertion_m = 0.18;
        telemetry.clutch = true;
        telemetry.motionScale = 0.3;
        telemetry.fault = QStringLiteral("overcurrent \"x\"");
        rec.setTelemetry(telemetry);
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
        // What the review's overlay shows besides (docs/replay.md).
        QCOMPARE(line.value(QLatin1String("qd")).toArray().at(1).toDouble(), -0.002);
        QCOMPARE(line.value(QLatin1String("insertion_m")).toDouble(), 0.18);
        QCOMPARE(line.value(QLatin1String("clutch")).toBool(), true);
        QCOMPARE(line.value(QLatin1String("scale")).toDouble(), 0.3);
        QCOMPARE(line.value(QLatin1String("fault")).toString(), QStringLiteral("overcurrent \"x\""));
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
        // OpenCV would accept it, writing the MJPEG stream under the tag 'mp4v' into a file that a
        // crash leaves unreadable.
        QTest::newRow("MJPG into mp4") << "MJPG" << "mp4" << "MP4 is not crash-safe";
        QTest::newRow("mjpg into MP4") << "mjpg" << "MP4" << "MP4 is not crash-safe";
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
        QCOMPARE(rec.startRefusal(), Recorder::StartRefusal::Settings);
        QVERIFY2(rec.errorString().contains(messagePart), qPrintable(rec.errorString()));
        if (!codec.isEmpty())
            QVERIFY(rec.errorString().contains(codec) || rec.errorString().contains(container));
        QCOMPARE(errors.count(), 1);
        QVERIFY(QDir(dir.path()).entryList(QDir::Files | QDir::Hidden).isEmpty()); // no probe left over
        QTRY_VERIFY(cam.stats().framesCaptured > 5); // the camera is unaffected
    }

    void mjpgIntoMp4LeavesNoFile()
    {
        // The refusal comes before the directory is touched: nothing created, nothing recorded.
        QTemporaryDir dir;
        const QString target = dir.filePath(QStringLiteral("new"));
        Recorder rec(recording(QStringLiteral("MJPG"), QStringLiteral("mp4")));
        QVERIFY(!rec.start(target));
        QVERIFY2(rec.errorString().contains(QLatin1String("record MJPG into .mkv")), qPrintable(rec.errorString()));
        QVERIFY2(rec.errorString().contains(QLatin1String("'mp4v'")), qPrintable(rec.errorString()));
        QVERIFY(!QFileInfo::exists(target));
    }

    void unwritableDirectoryIsAClearError_data()
    {
        QTest::addColumn<QString>("kind");
        QTest::addColumn<QString>("messagePart");
        QTest::newRow("parent is a regular file") << "under-file" << "cannot create the recording directory %1: " + errnoText(ENOTDIR);
        QTest::newRow("path is a regular file") << "file" << "cannot create the recording directory %1: " + errnoText(ENOTDIR);
        QTest::newRow("sysfs (root cannot write it either)") << "sysfs" << "recording directory %1 is not writable: ";
        QTest::newRow("mode 0555 (not as root)") << "chmod" << "recording directory %1 is not writable: " + errnoText(EACCES);
    }
    void unwritableDirectoryIsAClearError()
    {
        QFETCH(QString, kind);
        QFETCH(QString, messagePart);
        QTemporaryDir tmp;
        QString target;
        if (kind == QLatin1String("under-file") || kind == QLatin1String("file")) {
            QFile file(tmp.filePath(QStringLiteral("file")));
            QVERIFY(file.open(QIODevice::WriteOnly));
            target = kind == QLatin1String("file") ? file.fileName() : file.fileName() + QStringLiteral("/recordings");
        } else if (kind == QLatin1String("sysfs")) {
            struct statfs fs {};
            if (::statfs("/sys", &fs) != 0 || fs.f_type != SYSFS_MAGIC)
                QSKIP("/sys is not a sysfs mount here");
            target = QStringLiteral("/sys");
        } else {
            if (::geteuid() == 0)
                QSKIP("root writes into a mode 0555 directory: covered by the other rows");
            target = tmp.filePath(QStringLiteral("ro"));
            QVERIFY(QDir().mkpath(target));
            QVERIFY(::chmod(QFile::encodeName(target).constData(), 0555) == 0);
        }
        CameraSource cam(smallSynthetic());
        Recorder rec(recording());
        rec.attach(&cam);
        QSignalSpy errors(&rec, &Recorder::errorOccurred);
        QVERIFY(cam.start());
        QVERIFY(!rec.start(target));
        QCOMPARE(rec.state(), Recorder::State::Idle);
        QCOMPARE(rec.startRefusal(), Recorder::StartRefusal::Directory);
        const QString expected = messagePart.arg(target);
        QVERIFY2(rec.errorString().startsWith(expected), qPrintable(rec.errorString() + QStringLiteral(" / expected: ") + expected));
        QVERIFY2(!rec.errorString().endsWith(QLatin1String(": ")) && !rec.errorString().contains(QLatin1String("Unknown error")),
                 qPrintable(rec.errorString())); // the reason is the system's
        QCOMPARE(errors.count(), 1);
        QTRY_VERIFY(cam.stats().framesCaptured > 5); // the camera is unaffected
        if (kind == QLatin1String("chmod"))
            QVERIFY(QDir(target).entryList(QDir::Files | QDir::Hidden).isEmpty()); // no probe left over
    }

    void diskSpaceGuard()
    {
        QTemporaryDir dir;
        // statvfs, as the recorder: QStorageInfo finds no mount in a chroot or some containers.
        struct statvfs fs {};
        QVERIFY2(::statvfs(QFile::encodeName(dir.path()).constData(), &fs) == 0, qPrintable(errnoText(errno)));
        const qint64 total = qint64(fs.f_blocks) * qint64(fs.f_frsize);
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
            QCOMPARE(rec.startRefusal(), Recorder::StartRefusal::DiskSpace);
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

    void diskSpaceGuardWithoutMountTable()
    {
        // As in a chroot: no mount table (here /proc/PID/mountinfo covered with /dev/null for the
        // one process). The guard must still know the free space and refuse.
        if (!QFileInfo::exists(kTool))
            QFAIL("surgeon-record not built");
        QTemporaryDir dir;
        QString skip;
        const auto r = inMountNamespace(QStringLiteral("mount --bind /dev/null /proc/$$/mountinfo || exit 77\n"
                                                       "echo in-namespace\n"
                                                       "exec \"$@\""),
                                        {kTool, QStringLiteral("--width"), QStringLiteral("320"), QStringLiteral("--height"),
                                         QStringLiteral("240"), QStringLiteral("--seconds"), QStringLiteral("3"),
                                         QStringLiteral("--min-free-bytes"), QStringLiteral("1e15"), dir.path()},
                                        30000, skip);
        if (!r)
            QSKIP(qPrintable(skip));
        QVERIFY2(r->code == 1, qPrintable(QStringLiteral("exit %1: %2").arg(r->code).arg(r->err)));
        QVERIFY2(r->err.contains(QLatin1String("not enough free disk space to record in ") + dir.path()), qPrintable(r->err));
        QVERIFY(videos(dir.path(), QStringLiteral("mkv")).isEmpty());
    }

    void diskFullSidecarSaysDiskFull()
    {
        // A real ENOSPC without a mount: the second part's sidecar is a symbolic link to /dev/full.
        // Frames are pushed by hand, so that the link is in place before part 2 opens.
        if (!QFileInfo(QStringLiteral("/dev/full")).isWritable())
            QSKIP("no writable /dev/full here");
        QTemporaryDir dir;
        RecordingSettings rs = recording();
        rs.splitSeconds = 1; // part 2 with the 31st frame
        Recorder rec(rs);
        rec.setFrameRate(30.0);
        const SyntheticScene scene(320, 240);
        const auto t0 = std::chrono::steady_clock::now();
        auto push = [&](std::int64_t i) {
            auto f = std::make_shared<CameraFrame>();
            scene.render(f->image, i, double(i) / 30.0);
            f->index = i;
            f->captureTime = t0 + std::chrono::milliseconds(33 * i);
            rec.pushFrame(f);
        };
        QSignalSpy opened(&rec, &Recorder::fileOpened);
        QSignalSpy errors(&rec, &Recorder::errorOccurred);
        QSignalSpy stopped(&rec, &Recorder::stopped);
        QVERIFY(rec.start(dir.path()));
        for (int i = 0; i < 30; ++i)
            push(i);
        QTRY_COMPARE_WITH_TIMEOUT(rec.stats().framesWritten, 30, 10000);
        QCOMPARE(opened.count(), 1);
        QString part2 = opened.at(0).at(0).toString();
        QVERIFY(part2.endsWith(QLatin1String("-001.mkv")));
        part2.replace(part2.size() - 8, 8, QStringLiteral("-002.mkv"));
        QVERIFY(QFile::link(QStringLiteral("/dev/full"), sidecarOf(part2)));
        for (int i = 30; i < 40; ++i)
            push(i);
        QTRY_COMPARE_WITH_TIMEOUT(stopped.count(), 1, 10000);
        QCOMPARE(rec.state(), Recorder::State::Idle);
        const QString reason = stopped.at(0).at(0).toString();
        QCOMPARE(reason, QStringLiteral("recording stopped: disk full in %1 (the files recorded so far stay readable)").arg(dir.path()));
        QCOMPARE(errors.count(), 1);
        QCOMPARE(errors.at(0).at(0).toString(), reason);
        // Part 1 is whole; part 2 got the one frame whose sidecar line found no space.
        const QStringList files = videos(dir.path(), QStringLiteral("mkv"));
        QCOMPARE(files.size(), 2);
        QCOMPARE(files.at(1), part2);
        const QList<std::int64_t> frames = checkFile(files.at(0), 30);
        if (QTest::currentTestFailed())
            return;
        QCOMPARE(frames.first(), 0);
        QCOMPARE(frames.last(), 29);
        QCOMPARE(rec.stats().framesWritten, 30);
        QVERIFY(ffprobe(part2).frames <= 1);
    }

    void diskFullOnSmallFileSystem()
    {
        // A 1 MB tmpfs filled by surgeon-record (no free-space minimum): the disk fills up within
        // a frame and within a sidecar line (a short write), as on a real disk.
        if (!QFileInfo::exists(kTool))
            QFAIL("surgeon-record not built");
        QTemporaryDir tmp;
        const QString mnt = tmp.filePath(QStringLiteral("mnt"));
        const QString out = tmp.filePath(QStringLiteral("out"));
        QVERIFY(QDir().mkpath(mnt) && QDir().mkpath(out));
        QString skip;
        const auto r = inMountNamespace(QStringLiteral("mount -t tmpfs -o size=1m tmpfs \"$1\" || exit 77\n"
                                                       "echo in-namespace\n"
                                                       "mnt=$1 out=$2; shift 2\n"
                                                       "\"$@\" \"$mnt\"; rc=$?\n"
                                                       "cp -a \"$mnt\"/. \"$out\"/ || exit 99\n"
                                                       "exit $rc"),
                                        {mnt, out, kTool, QStringLiteral("--width"), QStringLiteral("320"), QStringLiteral("--height"),
                                         QStringLiteral("240"), QStringLiteral("--seconds"), QStringLiteral("60"),
                                         QStringLiteral("--min-free-bytes"), QStringLiteral("0")},
                                        90000, skip);
        if (!r)
            QSKIP(qPrintable(skip));
        QVERIFY2(r->code == 1, qPrintable(QStringLiteral("exit %1: %2").arg(r->code).arg(r->err)));
        QVERIFY2(r->err.contains(QStringLiteral("surgeon-record: recording stopped: disk full in %1 (the files recorded so far stay readable)")
                                     .arg(mnt)),
                 qPrintable(r->err));
        const QStringList files = videos(out, QStringLiteral("mkv"));
        QCOMPARE(files.size(), 1);
        // The sidecar ends with its last complete line (no cut line), the video reads back, and
        // every frame in it matches its line; the lines beyond describe frames that found no space.
        QFile sidecar(sidecarOf(files.first()));
        QVERIFY(sidecar.open(QIODevice::ReadOnly));
        const QByteArray all = sidecar.readAll();
        QVERIFY(all.endsWith('\n'));
        const auto side = readSidecar(sidecar.fileName());
        for (const QJsonObject &line : side)
            QVERIFY(line.contains(QLatin1String("wrist")));
        const Probe probe = ffprobe(files.first());
        const ReadBack back = readWithOpenCv(files.first());
        qInfo("disk full: sidecar %lld lines, ffprobe %lld frames, OpenCV %lld frames", qint64(side.size()), probe.frames,
              qint64(back.codes.size()));
        QVERIFY(probe.frames > 20);
        QVERIFY(probe.frames <= side.size());
        QVERIFY(std::abs(qint64(back.codes.size()) - probe.frames) <= 1);
        for (int i = 0; i < back.codes.size(); ++i)
            QCOMPARE(back.codes[i], side[i].value(QLatin1String("source_frame")).toInteger());
        QVERIFY2(r->err.contains(QStringLiteral("surgeon-record: %1 frames in 1 file(s)").arg(side.size())), qPrintable(r->err));
    }

    void surgeonRecordExitCodes_data()
    {
        QTest::addColumn<QStringList>("args");
        QTest::addColumn<int>("code");
        QTest::addColumn<QString>("message");
        // %1: a temporary directory, %2: a regular file in it.
        QTest::newRow("MJPG into mp4") << QStringList{"--codec", "MJPG", "--container", "mp4", "%1"} << 2 << "MP4 is not crash-safe";
        QTest::newRow("unknown FOURCC") << QStringList{"--codec", "ZZZZ", "%1"} << 2 << "cv::VideoWriter did not open";
        QTest::newRow("container not an extension") << QStringList{"--container", "m.kv", "%1"} << 2 << "not a file extension";
        QTest::newRow("directory under a file") << QStringList{"%2/rec"} << 2 << "cannot create the recording directory";
        QTest::newRow("bad number") << QStringList{"--fps", "0", "%1"} << 2 << "--fps must be a number";
        QTest::newRow("no directory") << QStringList{} << 2 << "exactly one DIRECTORY";
        QTest::newRow("too little disk space (runtime)") << QStringList{"--min-free-bytes", "1e15", "%1"} << 1
                                                         << "not enough free disk space";
    }
    void surgeonRecordExitCodes()
    {
        QFETCH(QStringList, args);
        QFETCH(int, code);
        QFETCH(QString, message);
        if (!QFileInfo::exists(kTool))
            QFAIL("surgeon-record not built");
        QTemporaryDir dir;
        QFile file(dir.filePath(QStringLiteral("file")));
        QVERIFY(file.open(QIODevice::WriteOnly));
        for (QString &a : args)
            a = a.replace(QLatin1String("%1"), dir.filePath(QStringLiteral("rec"))).replace(QLatin1String("%2"), file.fileName());
        // --seconds: a configuration wrongly accepted ends the run with 0.
        const Run r = runProcess(kTool,
                                 QStringList{QStringLiteral("--width"), QStringLiteral("320"), QStringLiteral("--height"),
                                             QStringLiteral("240"), QStringLiteral("--seconds"), QStringLiteral("2")} + args,
                                 30000);
        QVERIFY2(r.code == code, qPrintable(QStringLiteral("exit %1: %2").arg(r.code).arg(r.err)));
        QVERIFY2(r.err.contains(message), qPrintable(r.err));
        QVERIFY2(!r.err.contains(QLatin1String("camera ")), qPrintable(r.err)); // refused before the camera opens
        QVERIFY(videos(dir.filePath(QStringLiteral("rec")), QStringLiteral("mkv")).isEmpty());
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
        const QString tool = kTool;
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
