// The session review's reader on real recordings (docs/replay.md): the recorder writes MJPG/mkv
// and its sidecar, the reader reads them back — frames against their sidecar lines by the
// synthetic scene's frame code, the lazy index across its block boundaries, split sessions,
// the event log placed on the right frame, a SIGKILLed recorder, damaged sidecars, paths that
// are no recording, and that nothing of a recording changes when it is read or exported.
#include "sc/drivers/camera_source.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/recorder.h"
#include "sc/drivers/recording_reader.h"
#include "sc/drivers/synthetic_scene.h"
#include "fingerprint.h"

#include <QCryptographicHash>
#include <QDir>
#include <QDirIterator>
#include <QFile>
#include <QFileInfo>
#include <QProcess>
#include <QStandardPaths>
#include <QSet>
#include <QTemporaryDir>
#include <QTest>

#include <opencv2/videoio.hpp>

#include <chrono>
#include <functional>
#include <thread>

using namespace sc::drivers;
using Clock = std::chrono::steady_clock;

namespace {

struct Recording {
    QString dir;
    std::vector<Clock::time_point> captures; ///< capture time of each frame pushed
};

/// Records \a frames synthetic frames (640×360, 30 fps stream time) with the real recorder,
/// capture times 33.3 ms apart from \a t0, telemetry state "S<k>" changing every 50 frames.
/// Pushes at most a few frames ahead of the writer, so none is dropped.
bool record(const QString &dir, int frames, qint64 splitBytes, Clock::time_point t0, Recording &out,
            const std::function<bool(int)> &skip = {})
{
    RecordingSettings s;
    s.directory = dir;
    s.splitBytes = splitBytes;
    s.splitSeconds = 0;
    s.minFreeBytes = 0;
    Recorder rec(s);
    rec.setFrameRate(30.0);
    if (!rec.start(dir))
        return false;
    SyntheticScene scene(640, 360);
    out.dir = dir;
    for (int i = 0; i < frames; ++i) {
        if (skip && skip(i))
            continue; // a camera frame the recording does not get (queue full, paused)
        auto f = std::make_shared<CameraFrame>();
        scene.render(f->image, i, i / 30.0);
        f->index = i;
        f->captureTime = t0 + std::chrono::microseconds(33'333LL * i);
        RecordingTelemetry t;
        t.state = QStringLiteral("S%1").arg(i / 50);
        t.q = {0.001 * i, 0.002 * i, 0.003 * i};
        t.tip = {0.1 + 0.0001 * i, 0.2, 0.3};
        t.clutch = (i / 20) % 2 == 1;
        t.motionScale = 0.25;
        rec.setTelemetry(t);
        rec.pushFrame(f);
        out.captures.push_back(f->captureTime);
        while (rec.stats().queued > 4)
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    rec.stop();
    return rec.stats().framesDropped == 0;
}

QStringList files(const QString &dir, const QString &pattern)
{
    QStringList out;
    for (const QString &n : QDir(dir).entryList({pattern}, QDir::Files, QDir::Name))
        out << QDir(dir).filePath(n);
    return out;
}

/// The distinct sessions ("rec-yyyyMMdd-HHmmss") of the videos in \a dir.
QSet<QString> sessionNames(const QString &dir)
{
    QSet<QString> out;
    for (const QString &n : QDir(dir).entryList({QStringLiteral("rec-*.mkv")}, QDir::Files))
        out.insert(n.left(QStringLiteral("rec-yyyyMMdd-HHmmss").size()));
    return out;
}

void copyDir(const QString &from, const QString &to)
{
    QDir().mkpath(to);
    for (const QString &n : QDir(from).entryList(QDir::Files))
        QFile::copy(QDir(from).filePath(n), QDir(to).filePath(n));
}

} // namespace

class TestRecordingReader : public QObject {
    Q_OBJECT
private:
    QTemporaryDir m_tmp;
    Recording m_one;   ///< one part, 600 frames
    Recording m_split; ///< several parts

private slots:
    void initTestCase()
    {
        QVERIFY(m_tmp.isValid());
        QVERIFY(record(m_tmp.filePath(QStringLiteral("one")), 600, 0, Clock::now(), m_one));
        QVERIFY(record(m_tmp.filePath(QStringLiteral("split")), 300, 1'000'000, Clock::now(), m_split));
        QVERIFY2(files(m_split.dir, QStringLiteral("*.mkv")).size() >= 3, "the split recording has fewer than 3 parts");
    }

    void parsesASidecarLine()
    {
        const SidecarRecord r = parseSidecarLine(
            R"({"frame":3,"source_frame":1234,"capture_ns":2425200259879,"unix_ms":1797278380202,"t_s":0.1,"state":"TELEOPERATION","q1_rad":0.1,"q2_m":0.02,"q3_m":null,"tip_m":[0.24,0.17,-0.01],"wrist":{"roll_rad":0.5,"pitch_rad":-0.25,"yaw_rad":0.125,"grip":0.75},"clutch":true,"scale":0.3,"fault":"x"})");
        QVERIFY(r.valid);
        QCOMPARE(r.frame, 3);
        QCOMPARE(r.sourceFrame, 1234);
        QCOMPARE(r.captureNs, Q_INT64_C(2425200259879));
        QCOMPARE(r.state, QStringLiteral("TELEOPERATION"));
        QVERIFY(std::isnan(r.q[2]));
        QCOMPARE(r.tip[2], -0.01);
        QCOMPARE(r.wrist[3], 0.75);
        QCOMPARE(r.clutch, 1);
        QCOMPARE(r.motionScale, 0.3);
        QCOMPARE(r.fault, QStringLiteral("x"));
        QVERIFY(std::isnan(r.insertionM)); // an older sidecar has no insertion
        QVERIFY(!parseSidecarLine(R"({"frame":3,"source_frame":12)").valid);
        QVERIFY(!parseSidecarLine("garbage").valid);
        QVERIFY(!parseSidecarLine(R"({"state":"READY"})").valid);
    }

    void framesMatchTheirSidecarLines()
    {
        RecordingReader r;
        QString error;
        QVERIFY2(r.open(m_one.dir, &error), qPrintable(error));
        QCOMPARE(r.integrity(), RecordingReader::Integrity::Ok);
        QCOMPARE(r.frameCount(), 600);
        QCOMPARE(r.parts().size(), std::size_t(1));
        QCOMPARE(r.parts()[0].sidecarLines, 600);
        QVERIFY(r.parts()[0].finalized);
        QCOMPARE(r.fps(), 30.0);
        // Sequential, forwards and backwards seeks, across the index's 256-line blocks.
        for (std::int64_t f : {0, 1, 2, 255, 256, 257, 599, 300, 10, 511, 512, 100, 101, 598}) {
            const SidecarRecord rec = r.record(f);
            QVERIFY2(rec.valid, qPrintable(QString::number(f)));
            QCOMPARE(rec.frame, f);
            QCOMPARE(rec.sourceFrame, f);
            QCOMPARE(rec.state, QStringLiteral("S%1").arg(f / 50));
            QCOMPARE(rec.captureNs, std::chrono::duration_cast<std::chrono::nanoseconds>(m_one.captures[std::size_t(f)].time_since_epoch()).count());
            const cv::Mat image = r.frame(f);
            QVERIFY2(!image.empty(), qPrintable(QString::number(f)));
            QCOMPARE(SyntheticScene::decodeFrameIndex(image).value_or(-1), rec.sourceFrame);
        }
        QVERIFY(r.frame(600).empty());
        QVERIFY(!r.record(600).valid);
        QVERIFY(!r.record(-1).valid);
    }

    void aSplitSessionPlaysAsOne()
    {
        RecordingReader r;
        QString error;
        QVERIFY2(r.open(m_split.dir, &error), qPrintable(error));
        QCOMPARE(r.integrity(), RecordingReader::Integrity::Ok);
        QCOMPARE(r.frameCount(), 300);
        QVERIFY(r.parts().size() >= 3);
        const TelemetryTrack track = r.scan();
        QVERIFY(track.complete);
        r.adoptScan(track);
        int splits = 0;
        for (const ReplayMarker &m : r.markers(track))
            if (m.kind == MarkerKind::Split) {
                QCOMPARE(m.frame, r.parts()[std::size_t(++splits)].firstFrame);
            }
        QCOMPARE(splits, int(r.parts().size()) - 1);
        // Each part boundary: the frame before and after, in the session's numbering.
        for (std::size_t k = 1; k < r.parts().size(); ++k) {
            for (std::int64_t f : {r.parts()[k].firstFrame - 1, r.parts()[k].firstFrame}) {
                QCOMPARE(r.record(f).sourceFrame, f);
                QCOMPARE(SyntheticScene::decodeFrameIndex(r.frame(f)).value_or(-1), f);
            }
        }
        // One file of the session alone is that file.
        RecordingReader one;
        QVERIFY(one.open(r.parts()[1].video, &error));
        QCOMPARE(one.frameCount(), r.parts()[1].frames);
        QCOMPARE(one.record(0).sourceFrame, r.parts()[1].firstFrame);
        // The session by its base name.
        RecordingReader base;
        QVERIFY2(base.open(QDir(m_split.dir).filePath(r.sessionName()), &error), qPrintable(error));
        QCOMPARE(base.frameCount(), 300);
    }

    void markersFromTheSidecar()
    {
        RecordingReader r;
        QVERIFY(r.open(m_one.dir));
        const TelemetryTrack track = r.scan();
        r.adoptScan(track);
        std::vector<std::int64_t> states, clutchOn, clutchOff;
        for (const ReplayMarker &m : r.markers(track)) {
            if (m.kind == MarkerKind::State)
                states.push_back(m.frame);
            if (m.kind == MarkerKind::ClutchOn)
                clutchOn.push_back(m.frame);
            if (m.kind == MarkerKind::ClutchOff)
                clutchOff.push_back(m.frame);
            QVERIFY2(m.kind != MarkerKind::Gap, qPrintable(m.text));
        }
        QCOMPARE(states, (std::vector<std::int64_t>{50, 100, 150, 200, 250, 300, 350, 400, 450, 500, 550}));
        QCOMPARE(clutchOn.front(), 20);
        QCOMPARE(clutchOff.front(), 40);
        QCOMPARE(clutchOn.size(), std::size_t(15));
        const ReplaySummary s = r.summary(track);
        QCOMPARE(s.frames, 600);
        QCOMPARE(s.durationS, 599 * 0.033333);
        QCOMPARE(s.timeInState.size(), std::size_t(12));
        QCOMPARE(s.timeInState[0].first, QStringLiteral("S0"));
        QVERIFY(std::abs(s.timeInState[0].second - 50 * 0.033333) < 1e-6);
        QVERIFY(std::abs(s.tipPathM - 599 * 0.0001) < 1e-6);
        QVERIFY(std::abs(s.maxTipSpeedMS - 0.0001 * 30) < 1e-4);
    }

    void gapsAreMarked()
    {
        // Camera frames 100..104 never reach the recorder (queue full), 200..259 neither (paused).
        QTemporaryDir dir;
        Recording rec;
        QVERIFY(record(dir.path(), 300, 0, Clock::now(), rec, [](int i) { return (i >= 100 && i < 105) || (i >= 200 && i < 260); }));
        RecordingReader r;
        QVERIFY(r.open(dir.path()));
        QCOMPARE(r.frameCount(), 300 - 5 - 60);
        const TelemetryTrack track = r.scan();
        r.adoptScan(track);
        std::vector<std::pair<std::int64_t, std::int64_t>> gaps;
        for (const ReplayMarker &m : r.markers(track))
            if (m.kind == MarkerKind::Gap)
                gaps.emplace_back(m.frame, m.length);
        // On the first frame after each gap, in the session's numbering, with the frames missing.
        QCOMPARE(gaps, (std::vector<std::pair<std::int64_t, std::int64_t>>{{100, 5}, {195, 60}}));
        QCOMPARE(r.summary(track).gaps.size(), std::size_t(2));
        QVERIFY(r.summary(track).text().contains(QStringLiteral("frame 195: 60 camera frames not recorded")));
    }

    // The event log and the sidecar share the steady clock: an event logged between the
    // captures of frames k and k+1 is on frame k (an E-stop at a known frame).
    void eventsLandOnTheirFrame()
    {
        QTemporaryDir dir;
        Recording rec;
        const Clock::time_point t0 = Clock::now();
        QVERIFY(record(dir.path(), 90, 0, t0, rec));
        EventLog log;
        const QString logPath = dir.filePath(QStringLiteral("events-test.jsonl"));
        QVERIFY(log.open(logPath));
        log.logAt(rec.captures[40] + std::chrono::milliseconds(5), EventKind::Transition, QStringLiteral("supervisor"),
                  QStringLiteral("Teleoperation → E-Stop: E-stop requested"),
                  QJsonObject{{QStringLiteral("from"), QStringLiteral("Teleoperation")}, {QStringLiteral("to"), QStringLiteral("E-Stop")}});
        log.logAt(rec.captures[60], EventKind::Fault, QStringLiteral("recorder"), QStringLiteral("a fault exactly at a capture"));
        log.logAt(rec.captures[70] - std::chrono::nanoseconds(1), EventKind::Fault, QStringLiteral("pico"), QStringLiteral("just before frame 70"));
        log.logAt(rec.captures[0] - std::chrono::seconds(5), EventKind::Fault, QStringLiteral("pico"), QStringLiteral("before the recording"));

        RecordingReader r;
        QVERIFY(r.open(dir.path()));
        r.adoptScan(r.scan());
        QCOMPARE(r.loadEvents(), 3); // found in the recording's directory; the one before it left out
        const TelemetryTrack track = r.scan();
        std::vector<std::pair<MarkerKind, std::int64_t>> got;
        for (const ReplayMarker &m : r.markers(track))
            if (m.kind == MarkerKind::EStop || m.kind == MarkerKind::Fault)
                got.emplace_back(m.kind, m.frame);
        QCOMPARE(got, (std::vector<std::pair<MarkerKind, std::int64_t>>{{MarkerKind::EStop, 40}, {MarkerKind::Fault, 60}, {MarkerKind::Fault, 69}}));
        // Without a scan too (bisection over lazily read lines).
        RecordingReader lazy;
        QVERIFY(lazy.open(dir.path()));
        QCOMPARE(lazy.loadEvents(logPath), 3);
        QCOMPARE(lazy.events()[0].frame, 40);
        QCOMPARE(lazy.events()[2].frame, 69);
    }

    void eventLogWritesItsTimeAsAnInteger()
    {
        Event e;
        e.monotonicNs = 1'000'000'000'000; // QJson prints this double as 1e+12
        const QByteArray line = e.toJsonLine();
        QVERIFY2(line.contains("\"mono_ns\":1000000000000"), line.constData());
    }

    void aKilledRecorderPlaysUpToItsLastGoodFrame()
    {
        const QString tool = QStringLiteral(SURGEON_BIN_DIR "/surgeon-record");
        QVERIFY(QFileInfo::exists(tool));
        QTemporaryDir dir;
        QProcess proc;
        proc.start(tool, {QStringLiteral("--width"), QStringLiteral("640"), QStringLiteral("--height"), QStringLiteral("360"),
                          QStringLiteral("--min-free-bytes"), QStringLiteral("1000000"), dir.path()});
        QVERIFY(proc.waitForStarted());
        auto sidecarLines = [&] {
            const QStringList s = files(dir.path(), QStringLiteral("*.jsonl"));
            if (s.isEmpty())
                return 0;
            QFile f(s.front());
            return f.open(QIODevice::ReadOnly) ? int(f.readAll().count('\n')) : 0;
        };
        QTRY_VERIFY_WITH_TIMEOUT(sidecarLines() >= 90, 20000);
        proc.kill(); // SIGKILL: no trailer, the last block of video lost
        QVERIFY(proc.waitForFinished(5000));
        QCOMPARE(proc.exitStatus(), QProcess::CrashExit);

        const auto before = fingerprint(dir.path());
        RecordingReader r;
        QString error;
        QVERIFY2(r.open(dir.path(), &error), qPrintable(error));
        QCOMPARE(r.integrity(), RecordingReader::Integrity::Truncated);
        QVERIFY(!r.parts()[0].finalized);
        QVERIFY2(r.problems().join(QLatin1Char('\n')).contains(QStringLiteral("was not closed (the recorder was killed?)")),
                 qPrintable(r.problems().join(QLatin1Char('\n'))));
        const std::int64_t n = r.frameCount();
        QVERIFY(n > 30);
        QVERIFY(n <= r.parts()[0].sidecarLines);
        // The last good frame is there and matches its line; nothing after it.
        const cv::Mat last = r.frame(n - 1);
        QVERIFY(!last.empty());
        QCOMPARE(SyntheticScene::decodeFrameIndex(last).value_or(-1), r.record(n - 1).sourceFrame);
        QVERIFY(r.frame(n).empty());
        // OpenCV on its own reads as many frames (the player's count is the reader's).
        cv::VideoCapture cap(r.parts()[0].video.toStdString(), cv::CAP_FFMPEG);
        std::int64_t read = 0;
        cv::Mat m;
        while (cap.read(m))
            ++read;
        QCOMPARE(read, n);
        r.adoptScan(r.scan());
        QCOMPARE(fingerprint(dir.path()), before);
    }

    void damagedSidecars_data()
    {
        QTest::addColumn<QString>("damage");
        QTest::addColumn<int>("integrity");
        QTest::addColumn<QString>("problem");
        QTest::newRow("corrupt lines") << "corrupt" << int(RecordingReader::Integrity::Mismatched) << "2 corrupt sidecar lines (first at frame 10)";
        QTest::newRow("shorter than the video") << "short" << int(RecordingReader::Integrity::Mismatched) << "the last 100 frames have no telemetry";
        QTest::newRow("longer than the video") << "long" << int(RecordingReader::Integrity::Mismatched) << "the last 2 lines have no picture";
        QTest::newRow("missing") << "missing" << int(RecordingReader::Integrity::Mismatched) << "has no sidecar";
        QTest::newRow("a cut last line") << "cut" << int(RecordingReader::Integrity::Mismatched) << "the last 1 frames have no telemetry";
    }

    void damagedSidecars()
    {
        QFETCH(QString, damage);
        QFETCH(int, integrity);
        QFETCH(QString, problem);
        QTemporaryDir dir;
        copyDir(m_one.dir, dir.path());
        const QString sidecar = files(dir.path(), QStringLiteral("*.jsonl")).front();
        QFile f(sidecar);
        QVERIFY(f.open(QIODevice::ReadOnly));
        QList<QByteArray> lines = f.readAll().split('\n');
        f.close();
        lines.removeLast(); // after the last newline
        if (damage == QLatin1String("corrupt")) {
            lines[10] = "{\"frame\":10,\"source_fr";
            lines[11] = "\x01\x02 not json";
        } else if (damage == QLatin1String("short")) {
            lines = lines.mid(0, 500);
        } else if (damage == QLatin1String("long")) {
            lines << lines.last() << lines.last();
        }
        QByteArray data = lines.join('\n') + '\n';
        if (damage == QLatin1String("cut"))
            data.chop(40); // the last line without its end, as a kill mid-write leaves it
        QVERIFY(f.open(QIODevice::WriteOnly | QIODevice::Truncate));
        f.write(data);
        f.close();
        if (damage == QLatin1String("missing"))
            QVERIFY(QFile::remove(sidecar));

        RecordingReader r;
        QString error;
        QVERIFY2(r.open(dir.path(), &error), qPrintable(error));
        QCOMPARE(r.frameCount(), 600); // the video decides; nothing is lost
        const TelemetryTrack track = r.scan();
        r.adoptScan(track);
        QCOMPARE(int(r.integrity()), integrity);
        QVERIFY2(r.problems().join(QLatin1Char('\n')).contains(problem), qPrintable(r.problems().join(QLatin1Char('\n'))));
        if (damage == QLatin1String("corrupt")) {
            QVERIFY(!r.record(10).valid);
            QVERIFY(!r.record(11).valid);
            QCOMPARE(r.record(12).sourceFrame, 12);
            QCOMPARE(r.record(9).sourceFrame, 9);
        }
        if (damage == QLatin1String("short")) {
            QVERIFY(r.record(499).valid);
            QVERIFY(!r.record(500).valid);
            QVERIFY(!r.frame(550).empty()); // the picture is still there
        }
        // The CSV has a row per frame, also for frames without telemetry.
        const QString csv = QDir(m_tmp.path()).filePath(QStringLiteral("damaged-%1.csv").arg(damage));
        QVERIFY(r.exportCsv(csv, 0, 599, &error));
        QFile c(csv);
        QVERIFY(c.open(QIODevice::ReadOnly));
        QCOMPARE(c.readAll().count('\n'), 601);
    }

    void pathsThatAreNoRecording_data()
    {
        QTest::addColumn<QString>("path");
        QTest::addColumn<QString>("message");
        QTest::newRow("missing") << "/nonexistent/rec" << "no such recording";
        QTest::newRow("empty directory") << "EMPTY" << "is not a recording: no rec-*.mkv";
        QTest::newRow("a text file") << "TEXT" << "is not a recording: expected a video file";
        QTest::newRow("not a video") << "FAKEVIDEO" << "is not a video file FFmpeg can read";
        QTest::newRow("two sessions") << "TWO" << "holds 2 recordings";
    }

    void pathsThatAreNoRecording()
    {
        QFETCH(QString, path);
        QFETCH(QString, message);
        QTemporaryDir dir;
        if (path == QLatin1String("EMPTY")) {
            path = dir.path();
        } else if (path == QLatin1String("TEXT")) {
            path = dir.filePath(QStringLiteral("notes.txt"));
            QFile f(path);
            QVERIFY(f.open(QIODevice::WriteOnly));
            f.write("hello\n");
        } else if (path == QLatin1String("FAKEVIDEO")) {
            path = dir.filePath(QStringLiteral("rec-20260101-000000-001.mkv"));
            QFile f(path);
            QVERIFY(f.open(QIODevice::WriteOnly));
            f.write(QByteArray(4096, 'x'));
        } else if (path == QLatin1String("TWO")) {
            // Two recordings started one after the other in one directory, most often within one
            // second: the recorder names them apart (not two copies whose names carry the second
            // they were made in, which were one session whenever that second was the same).
            Recording first, second;
            QVERIFY(record(dir.path(), 30, 0, Clock::now(), first));
            QVERIFY(record(dir.path(), 30, 0, Clock::now(), second));
            QCOMPARE(sessionNames(dir.path()).size(), 2);
            path = dir.path();
        }
        RecordingReader r;
        QString error;
        QVERIFY(!r.open(path, &error));
        QVERIFY2(error.contains(message), qPrintable(error));
    }

    void exportedClipIsRemuxedAndMatches()
    {
        const QString ffprobe = QStandardPaths::findExecutable(QStringLiteral("ffprobe"));
        if (ffprobe.isEmpty())
            QSKIP("ffprobe not installed");
        const auto before = fingerprint(m_split.dir);
        RecordingReader r;
        QVERIFY(r.open(m_split.dir));
        // A range across a split: from inside part 1 into part 2 (or further).
        const std::int64_t from = r.parts()[1].firstFrame - 7, to = r.parts()[2].firstFrame + 5;
        QTemporaryDir out;
        const QString clip = out.filePath(QStringLiteral("clip.mkv"));
        QString error;
        bool reencoded = true;
        QVERIFY2(r.exportClip(clip, from, to, &error, &reencoded), qPrintable(error));
        QVERIFY(!reencoded); // MJPEG: re-muxed
        QProcess p;
        p.start(ffprobe, {QStringLiteral("-v"), QStringLiteral("error"), QStringLiteral("-count_frames"), QStringLiteral("-select_streams"),
                          QStringLiteral("v:0"), QStringLiteral("-show_entries"), QStringLiteral("stream=codec_name,nb_read_frames"),
                          QStringLiteral("-of"), QStringLiteral("csv=p=0"), clip});
        QVERIFY(p.waitForFinished(30000));
        QCOMPARE(QString::fromLatin1(p.readAllStandardOutput()).trimmed(), QStringLiteral("mjpeg,%1").arg(to - from + 1));
        RecordingReader c;
        QVERIFY2(c.open(clip, &error), qPrintable(error));
        QCOMPARE(c.integrity(), RecordingReader::Integrity::Ok);
        QCOMPARE(c.frameCount(), to - from + 1);
        for (std::int64_t i : {std::int64_t(0), std::int64_t(6), std::int64_t(7), to - from}) {
            QCOMPARE(SyntheticScene::decodeFrameIndex(c.frame(i)).value_or(-1), from + i);
            QCOMPARE(c.record(i).sourceFrame, from + i);
            QCOMPARE(c.record(i).frame, i);
        }
        QCOMPARE(fingerprint(m_split.dir), before);
        // Never into the recording itself.
        QVERIFY(!r.exportClip(r.parts()[0].video, 0, 5, &error));
        QVERIFY2(error.contains(QStringLiteral("part of the recording")), qPrintable(error));
        QCOMPARE(fingerprint(m_split.dir), before);
    }
};

QTEST_GUILESS_MAIN(TestRecordingReader)
#include "tst_recording_reader.moc"
