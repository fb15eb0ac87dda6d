// The session review end to end (docs/replay.md): the console records a scripted session on the
// simulated robot (teleoperation, a wrist overcurrent fault, an E-stop; split files), then the
// review replays it: markers on the right frames, the overlay against the sidecar, the
// headless summary and CSV, an exported clip read back with ffprobe, screenshots of the window
// at 1920×1080 in build/test-artifacts/, and the recording unchanged by all of it.
#include "console_system.h"

#include "sc/drivers/recording_reader.h"
#include "sc/drivers/synthetic_scene.h"
#include "sc/ui/main_window.h"
#include "sc/ui/review_window.h"
#include "fingerprint.h"

#include <QApplication>
#include <QCryptographicHash>
#include <QDir>
#include <QDirIterator>
#include <QFile>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QLabel>
#include <QProcess>
#include <QSignalSpy>
#include <QStandardPaths>
#include <QTemporaryDir>
#include <QTest>
#include <QTimer>

#include <opencv2/core.hpp>

using namespace sc;

namespace {

struct Run {
    int code = -1;
    QString out, err;
};

Run run(const QStringList &args, const QString &dataDir, int timeoutMs = 60000)
{
    QProcess p;
    QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
    env.insert(QStringLiteral("SURGEON_DATA_DIR"), dataDir);
    env.insert(QStringLiteral("QT_QPA_PLATFORM"), QStringLiteral("offscreen"));
    p.setProcessEnvironment(env);
    p.start(QStringLiteral(SURGEON_BIN_DIR "/surgeon-console"), args);
    if (!p.waitForFinished(timeoutMs)) {
        p.kill();
        p.waitForFinished();
        return {-1, QString::fromLocal8Bit(p.readAllStandardOutput()), QStringLiteral("timed out")};
    }
    return {p.exitCode(), QString::fromLocal8Bit(p.readAllStandardOutput()), QString::fromLocal8Bit(p.readAllStandardError())};
}

/// Every sidecar line of the session, in order, parsed by the test itself.
QList<QJsonObject> sidecarLines(const QString &dir)
{
    QList<QJsonObject> out;
    for (const QString &n : QDir(dir).entryList({QStringLiteral("rec-*.jsonl")}, QDir::Files, QDir::Name)) {
        QFile f(QDir(dir).filePath(n));
        if (!f.open(QIODevice::ReadOnly))
            continue;
        for (const QByteArray &line : f.readAll().split('\n'))
            if (!line.isEmpty())
                out << QJsonDocument::fromJson(line).object();
    }
    return out;
}

cv::Mat toMat(const QImage &image)
{
    const QImage rgb = image.convertToFormat(QImage::Format_BGR888);
    return cv::Mat(rgb.height(), rgb.width(), CV_8UC3, const_cast<uchar *>(rgb.constBits()), size_t(rgb.bytesPerLine())).clone();
}

} // namespace

class TestReplay : public QObject {
    Q_OBJECT
private:
    QTemporaryDir m_dir;
    QString m_rec, m_data;
    QList<QJsonObject> m_lines;
    QMap<QString, QString> m_before;

    std::int64_t firstFrameInState(const QString &state) const
    {
        for (qsizetype i = 0; i < m_lines.size(); ++i)
            if (m_lines[i].value(QLatin1String("state")).toString() == state)
                return i;
        return -1;
    }
    std::unique_ptr<ui::ReviewWindow> openWindow()
    {
        auto reader = std::make_unique<drivers::RecordingReader>();
        QString error;
        if (!reader->open(m_rec, &error))
            qFatal("cannot open the recording: %s", qPrintable(error));
        auto w = std::make_unique<ui::ReviewWindow>(std::move(reader), QStringList{m_data});
        w->resize(1920, 1080);
        w->show();
        return w;
    }

private slots:
    void initTestCase()
    {
        qApp->setStyleSheet(ui::consoleStyleSheet());
        QVERIFY(m_dir.isValid());
        m_rec = m_dir.filePath(QStringLiteral("rec"));
        m_data = m_dir.filePath(QStringLiteral("data"));
        qputenv("SPNAV_SOCKET", m_dir.filePath(QStringLiteral("no-spacenavd.sock")).toLocal8Bit());
        // The defaults, with the synthetic camera at 640×360 and files split at 1 MB.
        QFile defaults(QStringLiteral(SURGEON_SOURCE_DIR "/resources/config/default-config.json"));
        QVERIFY(defaults.open(QIODevice::ReadOnly));
        QJsonObject config = QJsonDocument::fromJson(defaults.readAll()).object();
        config[QStringLiteral("camera")] = QJsonObject{{QStringLiteral("source"), QStringLiteral("synthetic")},
                                                       {QStringLiteral("width"), 640}, {QStringLiteral("height"), 360},
                                                       {QStringLiteral("fps"), 30.0}};
        QJsonObject recording = config[QStringLiteral("recording")].toObject();
        recording[QStringLiteral("directory")] = m_rec;
        recording[QStringLiteral("split_megabytes")] = 1;
        config[QStringLiteral("recording")] = recording;
        const QString configPath = m_dir.filePath(QStringLiteral("config.json"));
        QFile c(configPath);
        QVERIFY(c.open(QIODevice::WriteOnly));
        c.write(QJsonDocument(config).toJson());
        c.close();

        const Run r = run({QStringLiteral("--simulate"), QStringLiteral("--headless"), QStringLiteral("--config"), configPath,
                           QStringLiteral("--scenario"), QStringLiteral(SURGEON_SOURCE_DIR "/resources/scenarios/recorded-session.scn")},
                          m_data, 120000);
        QVERIFY2(r.code == 0, qPrintable(QStringLiteral("exit %1\n%2\n%3").arg(r.code).arg(r.out, r.err)));
        QVERIFY2(r.out.contains(QStringLiteral("record stop — ok")), qPrintable(r.out));
        m_lines = sidecarLines(m_rec);
        QVERIFY(m_lines.size() > 200);
        QVERIFY(QDir(m_rec).entryList({QStringLiteral("*.mkv")}).size() >= 2); // split
        m_before = fingerprint(m_dir.path());
    }

    void summaryForScripts()
    {
        const Run r = run({QStringLiteral("--replay"), m_rec, QStringLiteral("--summary")}, m_data);
        QVERIFY2(r.code == 0, qPrintable(r.out + r.err));
        QVERIFY2(r.out.contains(QStringLiteral("(%1 frames, 30.00 fps").arg(m_lines.size())), qPrintable(r.out));
        QVERIFY(r.out.contains(QStringLiteral("(complete)")));
        QVERIFY2(r.out.contains(QStringLiteral("faults: 2")), qPrintable(r.out));
        QVERIFY(r.out.contains(QStringLiteral("overcurrent on pitch")));
        QVERIFY(r.out.contains(QStringLiteral("Teleoperation → E-Stop")));
        QVERIFY(r.out.contains(QStringLiteral("  TELEOPERATION: ")));
        QVERIFY(r.out.contains(QStringLiteral("  E-STOP: ")));
        // The tip moved: the planned move to A alone is > 100 mm.
        const QRegularExpression path(QStringLiteral("tip path length: ([0-9.]+) mm"));
        const auto m = path.match(r.out);
        QVERIFY(m.hasMatch());
        QVERIFY2(m.captured(1).toDouble() > 100.0, qPrintable(m.captured(0)));
    }

    void csvHasOneRowPerFrameInRange_data()
    {
        QTest::addColumn<QStringList>("range");
        QTest::addColumn<double>("from");
        QTest::addColumn<double>("to");
        QTest::newRow("all") << QStringList{} << 0.0 << 1e9;
        QTest::newRow("2 s to 5 s") << QStringList{QStringLiteral("--from"), QStringLiteral("2"), QStringLiteral("--to"), QStringLiteral("5")} << 2.0 << 5.0;
        QTest::newRow("from 7.5 s") << QStringList{QStringLiteral("--from"), QStringLiteral("7.5")} << 7.5 << 1e9;
        QTest::newRow("to 0.5 s") << QStringList{QStringLiteral("--to"), QStringLiteral("0.5")} << 0.0 << 0.5;
    }

    void csvHasOneRowPerFrameInRange()
    {
        QFETCH(QStringList, range);
        QFETCH(double, from);
        QFETCH(double, to);
        const QString csv = m_dir.filePath(QStringLiteral("out/%1.csv").arg(QTest::currentDataTag()));
        QDir().mkpath(QFileInfo(csv).absolutePath());
        const Run r = run(QStringList{QStringLiteral("--replay"), m_rec, QStringLiteral("--export-csv"), csv} + range, m_data);
        QVERIFY2(r.code == 0, qPrintable(r.out + r.err));
        // The frames in range, counted from the sidecar by the test.
        const qint64 t0 = m_lines.front().value(QLatin1String("capture_ns")).toInteger();
        QList<qint64> expected;
        for (const QJsonObject &o : m_lines) {
            const double t = double(o.value(QLatin1String("capture_ns")).toInteger() - t0) / 1e9;
            if (t >= from - 1e-9 && t <= to + 1e-9)
                expected << o.value(QLatin1String("source_frame")).toInteger();
        }
        QFile f(csv);
        QVERIFY(f.open(QIODevice::ReadOnly));
        QList<QByteArray> rows = f.readAll().split('\n');
        rows.removeLast();
        QVERIFY(rows.takeFirst().startsWith("frame,part,part_frame,t_s,capture_ns"));
        QCOMPARE(rows.size(), expected.size());
        QCOMPARE(rows.front().split(',').at(6).toLongLong(), expected.front()); // source_frame column
        QCOMPARE(rows.back().split(',').at(6).toLongLong(), expected.back());
        QVERIFY(r.out.contains(QStringLiteral("wrote %1 rows").arg(expected.size())));
    }

    void reviewWindowShowsTheSession()
    {
        auto w = openWindow();
        QVERIFY(QTest::qWaitForWindowExposed(w.get()));
        QVERIFY(w->waitForScan(20000));
        drivers::RecordingReader &reader = w->reader();
        QCOMPARE(reader.frameCount(), m_lines.size());
        QCOMPARE(reader.integrity(), drivers::RecordingReader::Integrity::Ok);
        QVERIFY2(!reader.eventLogs().isEmpty(), qPrintable(reader.problems().join(QLatin1Char('\n'))));

        // Markers: the E-stop and the fault where the sidecar's state changes. The sidecar takes
        // the state from the loop's snapshot (≤ 60 Hz) when a frame arrives, so it shows the new
        // state on the marker's frame or at most two frames (at 30 fps) after it.
        std::vector<drivers::ReplayMarker> estops, faults, clutchOn, splits;
        for (const drivers::ReplayMarker &m : w->markers()) {
            if (m.kind == drivers::MarkerKind::EStop)
                estops.push_back(m);
            if (m.kind == drivers::MarkerKind::Fault)
                faults.push_back(m);
            if (m.kind == drivers::MarkerKind::ClutchOn)
                clutchOn.push_back(m);
            if (m.kind == drivers::MarkerKind::Split)
                splits.push_back(m);
        }
        QCOMPARE(estops.size(), std::size_t(1));
        QCOMPARE(faults.size(), std::size_t(1));
        QVERIFY2(faults[0].text.contains(QStringLiteral("overcurrent on pitch")), qPrintable(faults[0].text));
        QVERIFY2(estops[0].text.contains(QStringLiteral("E-stop requested")), qPrintable(estops[0].text));
        const std::int64_t estopLine = firstFrameInState(QStringLiteral("E-STOP"));
        const std::int64_t faultLine = firstFrameInState(QStringLiteral("FAULT"));
        QVERIFY2(estopLine - estops[0].frame >= 0 && estopLine - estops[0].frame <= 2,
                 qPrintable(QStringLiteral("E-stop marker at frame %1, sidecar E-STOP from frame %2").arg(estops[0].frame).arg(estopLine)));
        QVERIFY2(faultLine - faults[0].frame >= 0 && faultLine - faults[0].frame <= 2,
                 qPrintable(QStringLiteral("fault marker at frame %1, sidecar FAULT from frame %2").arg(faults[0].frame).arg(faultLine)));
        QCOMPARE(clutchOn.size(), std::size_t(3)); // the scenario holds the clutch three times
        QCOMPARE(splits.size(), reader.parts().size() - 1);
        // Hover text on the timeline.
        const QStringList near = w->timeline()->markersNear(w->timeline()->xOf(estops[0].frame));
        QVERIFY2(near.join(QLatin1Char('\n')).contains(QStringLiteral("E-stop requested")), qPrintable(near.join(QLatin1Char('\n'))));

        // Next/previous event, frame steps.
        w->seek(0);
        QVERIFY(w->nextEvent());
        QCOMPARE(w->position(), w->markers().front().frame > 0 ? w->markers().front().frame : w->markers()[1].frame);
        w->seek(estops[0].frame);
        QVERIFY(w->previousEvent());
        QVERIFY(w->position() < estops[0].frame);
        w->seek(100);
        w->step(1);
        QCOMPARE(w->position(), 101);
        w->step(-3);
        QCOMPARE(w->position(), 98);

        // The overlay against the sidecar, and the picture is that frame (its burnt-in code).
        for (std::int64_t f : {std::int64_t(5), faults[0].frame + 3, estops[0].frame + 4, std::int64_t(m_lines.size() - 1),
                               clutchOn[0].frame + 2}) {
            w->seek(f);
            QCOMPARE(w->position(), f);
            const QJsonObject &o = m_lines[qsizetype(f)];
            const QStringList lines = w->view()->overlayLines();
            QCOMPARE(lines.value(0), o.value(QLatin1String("state")).toString());
            QVERIFY2(lines.value(1).startsWith(QStringLiteral("frame %1 / %2").arg(f).arg(m_lines.size())), qPrintable(lines.value(1)));
            const QJsonArray tip = o.value(QLatin1String("tip_m")).toArray();
            if (tip[0].isDouble())
                QVERIFY2(lines.value(2).contains(QStringLiteral("X %1").arg(tip[0].toDouble() * 1e3, 0, 'f', 1)), qPrintable(lines.value(2)));
            if (o.value(QLatin1String("insertion_m")).isDouble())
                QVERIFY2(lines.value(3).contains(QString::number(o.value(QLatin1String("insertion_m")).toDouble() * 1e3, 'f', 1)),
                         qPrintable(lines.value(3)));
            QVERIFY2(lines.value(4).contains(QStringLiteral("q2 %1 mm").arg(o.value(QLatin1String("q2_m")).toDouble() * 1e3, 0, 'f', 2)),
                     qPrintable(lines.value(4)));
            QVERIFY2(lines.value(5).startsWith(o.value(QLatin1String("clutch")).toBool() ? QStringLiteral("clutch ON") : QStringLiteral("clutch off")),
                     qPrintable(lines.value(5)));
            QVERIFY2(lines.value(5).contains(QStringLiteral("×%1").arg(o.value(QLatin1String("scale")).toDouble(), 0, 'f', 2)), qPrintable(lines.value(5)));
            const QString fault = o.value(QLatin1String("fault")).toString();
            QCOMPARE(lines.contains(QStringLiteral("FAULT: ") + fault), !fault.isEmpty());
            QCOMPARE(drivers::SyntheticScene::decodeFrameIndex(toMat(w->image())).value_or(-1),
                     o.value(QLatin1String("source_frame")).toInteger());
            QVERIFY(std::abs(w->plotCursorS() - reader.timeOf(f)) < 1e-6); // the plots' cursor follows
        }
        QVERIFY(w->plotPointCount() > 3 * 100);

        // Screenshots at 1920×1080: at the fault and at the E-stop.
        QCOMPARE(w->size(), QSize(1920, 1080));
        w->seek(faults[0].frame + 3);
        QVERIFY(w->grab().save(QStringLiteral(SURGEON_TEST_ARTIFACTS "/review-window-fault.png")));
        w->seek(estops[0].frame + 4);
        QVERIFY(w->grab().save(QStringLiteral(SURGEON_TEST_ARTIFACTS "/review-window-estop.png")));

        // Playback at 4×: about 120 frames per second of wall time, never past the end.
        w->seek(0);
        w->setSpeed(4.0);
        w->play();
        QTest::qWait(500);
        w->pause();
        QVERIFY2(w->position() > 20, qPrintable(QString::number(w->position())));
        QVERIFY(w->position() < 200);
        w->setSpeed(0.25);
        QCOMPARE(w->speed(), 0.25);
    }

    void exportsFromTheWindow()
    {
        auto w = openWindow();
        QVERIFY(w->waitForScan(20000));
        drivers::RecordingReader &reader = w->reader();
        const std::int64_t from = reader.parts()[1].firstFrame - 10, to = reader.parts()[1].firstFrame + 20;
        w->setRange(from, to);
        const QString out = m_dir.filePath(QStringLiteral("out"));
        QDir().mkpath(out);

        // The clip: re-muxed MJPEG, read back with ffprobe, frame for frame the range. It is
        // written in the background: the window's event loop runs meanwhile (a 10 ms timer keeps
        // ticking), a second export is refused until it ends, and the button comes back.
        QString error;
        const QString clip = QDir(out).filePath(QStringLiteral("clip.mkv"));
        QSignalSpy exported(w.get(), &ui::ReviewWindow::clipExported);
        int ticks = 0;
        QTimer ticker;
        connect(&ticker, &QTimer::timeout, [&] { ticks += w->exporting() ? 1 : 0; });
        ticker.start(10);
        QVERIFY(w->startClipExport(clip));
        QVERIFY(w->exporting());
        QVERIFY(!w->startClipExport(QDir(out).filePath(QStringLiteral("second.mkv"))));
        QVERIFY(exported.wait(60000));
        ticker.stop();
        QVERIFY2(exported.at(0).at(0).toBool(), qPrintable(exported.at(0).at(1).toString()));
        QVERIFY2(exported.at(0).at(1).toString().contains(QStringLiteral("re-muxed, not re-encoded")), qPrintable(exported.at(0).at(1).toString()));
        QVERIFY(!w->exporting());
        qInfo("the window's 10 ms timer ticked %d times during the export", ticks);
        QVERIFY2(ticks >= 3, qPrintable(QString::number(ticks)));
        QVERIFY(!QFile::exists(QDir(out).filePath(QStringLiteral("second.mkv"))));
        // Where nothing can be written: said, in the signal and under the video, nothing left.
        QVERIFY(w->startClipExport(QStringLiteral("/proc/clip.mkv")));
        QVERIFY(exported.wait(30000));
        QVERIFY(!exported.at(1).at(0).toBool());
        QVERIFY2(exported.at(1).at(1).toString().contains(QStringLiteral("cannot write")), qPrintable(exported.at(1).at(1).toString()));
        QVERIFY(w->findChild<QLabel *>(QStringLiteral("reviewProblems"))->text().startsWith(QStringLiteral("Clip not written")));
        const QString ffprobe = QStandardPaths::findExecutable(QStringLiteral("ffprobe"));
        QVERIFY(!ffprobe.isEmpty());
        QProcess p;
        p.start(ffprobe, {QStringLiteral("-v"), QStringLiteral("error"), QStringLiteral("-count_frames"), QStringLiteral("-select_streams"),
                          QStringLiteral("v:0"), QStringLiteral("-show_entries"), QStringLiteral("stream=codec_name,width,height,nb_read_frames"),
                          QStringLiteral("-of"), QStringLiteral("csv=p=0"), clip});
        QVERIFY(p.waitForFinished(30000));
        QCOMPARE(QString::fromLatin1(p.readAllStandardOutput()).trimmed(), QStringLiteral("mjpeg,640,360,%1").arg(to - from + 1));
        const QList<QJsonObject> clipLines = sidecarLines(out); // none: the clip's sidecar is clip.jsonl
        QVERIFY(clipLines.isEmpty());
        QFile side(QDir(out).filePath(QStringLiteral("clip.jsonl")));
        QVERIFY(side.open(QIODevice::ReadOnly));
        const QList<QByteArray> sl = side.readAll().split('\n');
        QCOMPARE(sl.size() - 1, to - from + 1);
        QCOMPARE(QJsonDocument::fromJson(sl[0]).object().value(QLatin1String("source_frame")).toInteger(),
                 m_lines[qsizetype(from)].value(QLatin1String("source_frame")).toInteger());

        // The telemetry of the range.
        const QString csv = QDir(out).filePath(QStringLiteral("range.csv"));
        QVERIFY2(w->exportCsv(csv, &error), qPrintable(error));
        QFile c(csv);
        QVERIFY(c.open(QIODevice::ReadOnly));
        QCOMPARE(c.readAll().count('\n'), to - from + 2);

        // A snapshot: the frame at its own size with the overlay; the frame code still readable.
        w->seek(from + 3);
        const QString png = QDir(out).filePath(QStringLiteral("snap.png"));
        QVERIFY2(w->saveSnapshot(png, &error), qPrintable(error));
        const QImage snap(png);
        QCOMPARE(snap.size(), QSize(640, 360));
        QCOMPARE(drivers::SyntheticScene::decodeFrameIndex(toMat(snap)).value_or(-1),
                 m_lines[qsizetype(from + 3)].value(QLatin1String("source_frame")).toInteger());
        QVERIFY(snap != w->image().convertToFormat(snap.format())); // the overlay is painted on it
    }

    void aMissingEventLogIsSaid()
    {
        // The recording alone (copied away from its event log): it opens, the markers come from
        // the sidecar, and the review says why.
        QTemporaryDir alone;
        for (const QString &n : QDir(m_rec).entryList(QDir::Files))
            QVERIFY(QFile::copy(QDir(m_rec).filePath(n), alone.filePath(n)));
        const Run r = run({QStringLiteral("--replay"), alone.path(), QStringLiteral("--summary")}, alone.filePath(QStringLiteral("nodata")));
        QCOMPARE(r.code, 0);
        QVERIFY2(r.err.contains(QStringLiteral("no event log of the recording's time found")), qPrintable(r.err));
        QVERIFY2(r.out.contains(QStringLiteral("faults: 2")), qPrintable(r.out)); // from the sidecar's states
    }

    void aKilledRecordingExitsTwoAndSaysSo()
    {
        QTemporaryDir dir;
        QProcess rec;
        rec.start(QStringLiteral(SURGEON_BIN_DIR "/surgeon-record"),
                  {QStringLiteral("--width"), QStringLiteral("640"), QStringLiteral("--height"), QStringLiteral("360"),
                   QStringLiteral("--min-free-bytes"), QStringLiteral("1000000"), dir.path()});
        QVERIFY(rec.waitForStarted());
        QTRY_VERIFY_WITH_TIMEOUT(sidecarLines(dir.path()).size() >= 60, 20000);
        rec.kill();
        QVERIFY(rec.waitForFinished(5000));
        const auto before = fingerprint(dir.path());
        const Run r = run({QStringLiteral("--replay"), dir.path(), QStringLiteral("--summary")}, dir.filePath(QStringLiteral("nodata")));
        QCOMPARE(r.code, 2);
        QVERIFY2(r.err.contains(QStringLiteral("was not closed (the recorder was killed?): it plays up to its last good frame")), qPrintable(r.err));
        QVERIFY2(r.err.contains(QStringLiteral("the recording is truncated")), qPrintable(r.err));
        QVERIFY2(r.out.contains(QStringLiteral("(truncated)")), qPrintable(r.out)); // the summary of what is readable
        QCOMPARE(fingerprint(dir.path()), before);
    }

    void badRecordingsExitTwo_data()
    {
        QTest::addColumn<QString>("path");
        QTest::addColumn<QString>("message");
        QTest::newRow("missing") << "/nonexistent/recording" << "no such recording";
        QTest::newRow("not a recording") << SURGEON_SOURCE_DIR "/README.md" << "is not a recording";
        QTest::newRow("a directory without one") << SURGEON_SOURCE_DIR "/docs" << "is not a recording: no rec-*.mkv";
    }

    void badRecordingsExitTwo()
    {
        QFETCH(QString, path);
        QFETCH(QString, message);
        for (const QStringList &mode : {QStringList{QStringLiteral("--summary")},
                                        QStringList{QStringLiteral("--export-csv"), m_dir.filePath(QStringLiteral("never.csv"))}}) {
            const Run r = run(QStringList{QStringLiteral("--replay"), path} + mode, m_data);
            QCOMPARE(r.code, 2);
            QVERIFY2(r.err.contains(message), qPrintable(r.err));
        }
        QVERIFY(!QFileInfo::exists(m_dir.filePath(QStringLiteral("never.csv"))));
    }

    void openingNeverModifiesTheRecording()
    {
        // Everything above opened, scanned, played and exported it (into out/, a new folder).
        QMap<QString, QString> now = fingerprint(m_dir.path());
        for (auto it = now.begin(); it != now.end();) {
            if (it.key().startsWith(m_dir.filePath(QStringLiteral("out/"))))
                it = now.erase(it);
            else
                ++it;
        }
        QCOMPARE(now.keys(), m_before.keys());
        QCOMPARE(now, m_before);
    }
};

QTEST_MAIN(TestReplay)
#include "tst_replay.moc"
