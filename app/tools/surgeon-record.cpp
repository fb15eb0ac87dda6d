// surgeon-record: records a camera (the synthetic endoscope by default) to a directory until
// killed, interrupted (SIGINT/SIGTERM: clean stop) or --seconds N have passed. Used by the
// crash-safety test (SIGKILL) and handy to check a camera and codec on a new machine.
// Exit code: 0 stopped as asked; 2 a bad argument or a refused configuration (codec, container,
// directory); 1 a failure at run time (camera, too little disk space, disk full, write error).
#include "sc/drivers/camera_source.h"
#include "sc/drivers/recorder.h"

#include <QCommandLineParser>
#include <QCoreApplication>
#include <QTimer>

#include <atomic>
#include <csignal>
#include <cstdio>

namespace {

std::atomic<bool> g_quit{false};

void onSignal(int)
{
    g_quit = true;
}

} // namespace

int main(int argc, char *argv[])
{
    QCoreApplication app(argc, argv);
    QCoreApplication::setApplicationName(QStringLiteral("surgeon-record"));
    QCommandLineParser parser;
    parser.setApplicationDescription(QStringLiteral(
        "Records a camera to DIRECTORY (rec-yyyyMMdd-HHmmss-NNN.<container> + .jsonl sidecar per file)\n"
        "until killed, interrupted or --seconds have passed.\n"
        "Exit code: 0 stopped as asked, 2 bad argument or refused configuration (codec, container,\n"
        "directory), 1 failure while running (camera, too little disk space, disk full, write error)."));
    parser.addHelpOption();
    const QCommandLineOption camera(QStringLiteral("camera"),
                                    QStringLiteral("Camera source: synthetic, V4L2 index or /dev/videoN, file, rtsp:// URL, "
                                                   "GStreamer pipeline (default: synthetic)."),
                                    QStringLiteral("SOURCE"), QStringLiteral("synthetic"));
    const QCommandLineOption width(QStringLiteral("width"), QStringLiteral("Frame width [px] (default 1920)."), QStringLiteral("PX"),
                                   QStringLiteral("1920"));
    const QCommandLineOption height(QStringLiteral("height"), QStringLiteral("Frame height [px] (default 1080)."), QStringLiteral("PX"),
                                    QStringLiteral("1080"));
    const QCommandLineOption fps(QStringLiteral("fps"), QStringLiteral("Frame rate [1/s] (default 30)."), QStringLiteral("FPS"),
                                 QStringLiteral("30"));
    const QCommandLineOption seconds(QStringLiteral("seconds"), QStringLiteral("Stop after N seconds (default: run until killed)."),
                                     QStringLiteral("N"), QStringLiteral("0"));
    const QCommandLineOption codec(QStringLiteral("codec"), QStringLiteral("FOURCC (default MJPG)."), QStringLiteral("FOURCC"),
                                   QStringLiteral("MJPG"));
    const QCommandLineOption container(QStringLiteral("container"), QStringLiteral("File extension (default mkv)."),
                                       QStringLiteral("EXT"), QStringLiteral("mkv"));
    const QCommandLineOption splitSeconds(QStringLiteral("split-seconds"), QStringLiteral("New file after N s of video (0: never)."),
                                          QStringLiteral("N"), QStringLiteral("1800"));
    const QCommandLineOption splitBytes(QStringLiteral("split-bytes"), QStringLiteral("New file past N bytes (0: never)."),
                                        QStringLiteral("N"), QStringLiteral("2000000000"));
    const QCommandLineOption minFree(QStringLiteral("min-free-bytes"), QStringLiteral("Stop below N free bytes (default 500 MB)."),
                                     QStringLiteral("N"), QStringLiteral("500000000"));
    parser.addOptions({camera, width, height, fps, seconds, codec, container, splitSeconds, splitBytes, minFree});
    parser.addPositionalArgument(QStringLiteral("directory"), QStringLiteral("Where the recording goes."));
    parser.process(app);

    const QStringList args = parser.positionalArguments();
    if (args.size() != 1) {
        std::fprintf(stderr, "surgeon-record: exactly one DIRECTORY expected (see --help)\n");
        return 2;
    }
    auto number = [&](const QCommandLineOption &o, double min, double max, double &out) {
        bool ok = false;
        out = parser.value(o).toDouble(&ok);
        if (!ok || !(out >= min && out <= max)) {
            std::fprintf(stderr, "surgeon-record: --%s must be a number in [%g, %g], got '%s'\n", qPrintable(o.names().first()), min,
                         max, qPrintable(parser.value(o)));
            return false;
        }
        return true;
    };
    double w, h, rate, secs, splitS, splitB, minB;
    if (!number(width, 64, 7680, w) || !number(height, 64, 4320, h) || !number(fps, 1, 240, rate) ||
        !number(seconds, 0, 1e7, secs) || !number(splitSeconds, 0, 1e7, splitS) || !number(splitBytes, 0, 1e15, splitB) ||
        !number(minFree, 0, 1e15, minB))
        return 2;

    sc::drivers::CameraSettings cs;
    cs.source = parser.value(camera);
    cs.width = int(w);
    cs.height = int(h);
    cs.fps = rate;
    sc::drivers::RecordingSettings rs;
    rs.codec = parser.value(codec);
    rs.container = parser.value(container);
    rs.splitSeconds = int(splitS);
    rs.splitBytes = qint64(splitB);
    rs.minFreeBytes = qint64(minB);

    sc::drivers::CameraSource source(cs);
    sc::drivers::Recorder recorder(rs);
    recorder.attach(&source);
    sc::drivers::RecordingTelemetry telemetry;
    telemetry.state = QStringLiteral("STANDALONE");
    recorder.setTelemetry(telemetry);
    QObject::connect(&source, &sc::drivers::CameraSource::stateChanged, &app,
                     [](sc::drivers::CameraSource::State s, const QString &reason) {
                         std::fprintf(stderr, "camera %s %s\n", qPrintable(sc::drivers::CameraSource::stateName(s)),
                                      qPrintable(reason));
                     });
    QObject::connect(&recorder, &sc::drivers::Recorder::fileOpened, &app, [](const QString &path) {
        std::printf("file %s\n", qPrintable(path));
        std::fflush(stdout);
    });
    int exitCode = 0;
    QObject::connect(&recorder, &sc::drivers::Recorder::stopped, &app, [&](const QString &reason) {
        if (!reason.isEmpty()) {
            std::fprintf(stderr, "surgeon-record: %s\n", qPrintable(reason));
            exitCode = 1;
            app.quit();
        }
    });
    // The recording first: a refused configuration is reported before the camera opens.
    if (!recorder.start(args.first())) {
        std::fprintf(stderr, "surgeon-record: %s\n", qPrintable(recorder.errorString()));
        using Refusal = sc::drivers::Recorder::StartRefusal;
        const Refusal why = recorder.startRefusal();
        return why == Refusal::Settings || why == Refusal::Directory ? 2 : 1;
    }
    if (!source.start()) {
        std::fprintf(stderr, "surgeon-record: %s\n", qPrintable(source.errorString()));
        return 1;
    }
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    const auto started = std::chrono::steady_clock::now();
    QTimer poll;
    int ticks = 0;
    QObject::connect(&poll, &QTimer::timeout, &app, [&] {
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
        if (g_quit || (secs > 0 && elapsed >= secs))
            app.quit();
        if (++ticks % 10 == 0) {
            const auto st = recorder.stats();
            const auto cam = source.stats();
            std::fprintf(stderr, "%.1f s: %lld frames written, %lld dropped, part %d, camera %.1f fps\n", st.elapsedS,
                         static_cast<long long>(st.framesWritten), static_cast<long long>(st.framesDropped), st.part,
                         cam.measuredFps);
        }
    });
    poll.start(100);
    app.exec();
    recorder.stop();
    source.stop();
    const auto st = recorder.stats();
    std::fprintf(stderr, "surgeon-record: %lld frames in %d file(s), %lld dropped\n", static_cast<long long>(st.framesWritten),
                 st.part, static_cast<long long>(st.framesDropped));
    return exitCode;
}
