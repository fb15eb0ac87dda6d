// pico-sim: the simulated instrument controller (ICD-PICO v1) as a stand-alone TCP server.
// Serves until SIGINT/SIGTERM; logs to stderr; bad arguments exit with code 2.
#include "sc/drivers/pico_simulator.h"

#include <QCommandLineParser>
#include <QCoreApplication>
#include <QSocketNotifier>

#include <csignal>
#include <cstdio>
#include <vector>
#include <sys/socket.h>
#include <unistd.h>

namespace {

int g_signalFd[2] = {-1, -1};

void onSignal(int)
{
    const char c = 1;
    [[maybe_unused]] const auto n = ::write(g_signalFd[1], &c, 1);
}

void logLine(const QString &text)
{
    std::fprintf(stderr, "pico-sim: %s\n", qPrintable(text));
    std::fflush(stderr);
}

int usageError(const QString &text)
{
    std::fprintf(stderr, "pico-sim: %s\nTry 'pico-sim --help'.\n", qPrintable(text));
    return 2;
}

} // namespace

int main(int argc, char **argv)
{
    QCoreApplication app(argc, argv);
    QCoreApplication::setApplicationName(QStringLiteral("pico-sim"));
    QCoreApplication::setApplicationVersion(QStringLiteral(SURGEON_VERSION));

    QCommandLineParser parser;
    parser.setApplicationDescription(QStringLiteral(
        "Simulated instrument controller (Raspberry Pi Pico) speaking ICD-PICO v1 over TCP:\n"
        "one session at a time, HELLO with a token, sequence-numbered commands, STAT at 50 Hz,\n"
        "250 ms watchdog, 1000 ms silence timeout, motor model with homing and grip-force limit.\n"
        "Serves until SIGINT or SIGTERM; logs to stderr.\n\n"
        "Faults (--fault, repeatable):\n"
        "  overcurrent:AXIS   AXIS = roll|pitch|yaw|grip (or 0..3): the axis overcurrents the\n"
        "                     first time it is powered (fault after 50 ms)\n"
        "  stall-telemetry    never send STAT (answers continue)\n"
        "  drop-after:MS      drop the connection MS ms into the first session\n"
        "  delay:MS           hold every answer MS ms before sending it"));
    const QCommandLineOption helpOption = parser.addHelpOption();
    const QCommandLineOption versionOption = parser.addVersionOption();
    const QCommandLineOption portOpt(QStringLiteral("port"), QStringLiteral("TCP port to listen on (0: any free port; default 14210)."),
                                     QStringLiteral("P"), QStringLiteral("14210"));
    const QCommandLineOption bindOpt(QStringLiteral("bind"), QStringLiteral("Address to listen on (default 127.0.0.1)."),
                                     QStringLiteral("ADDR"), QStringLiteral("127.0.0.1"));
    const QCommandLineOption tokenOpt(QStringLiteral("token"), QStringLiteral("Shared secret expected in HELLO, 1..64 of [A-Za-z0-9_-] (default sim-token)."),
                                      QStringLiteral("T"), QStringLiteral("sim-token"));
    const QCommandLineOption faultOpt(QStringLiteral("fault"), QStringLiteral("Inject a fault (see above); may be repeated."),
                                      QStringLiteral("FAULT"));
    parser.addOptions({portOpt, bindOpt, tokenOpt, faultOpt});

    if (!parser.parse(QCoreApplication::arguments()))
        return usageError(parser.errorText());
    if (parser.isSet(helpOption)) {
        std::fputs(qPrintable(parser.helpText()), stdout);
        return 0;
    }
    if (parser.isSet(versionOption)) {
        std::printf("pico-sim %s (ICD-PICO v1)\n", SURGEON_VERSION);
        return 0;
    }
    if (!parser.positionalArguments().isEmpty())
        return usageError(QStringLiteral("unexpected argument '%1'").arg(parser.positionalArguments().first()));

    sc::drivers::PicoSimulatorOptions options;
    bool ok = false;
    const uint port = parser.value(portOpt).toUInt(&ok);
    if (!ok || port > 65535)
        return usageError(QStringLiteral("--port must be 0..65535, got '%1'").arg(parser.value(portOpt)));
    options.port = static_cast<quint16>(port);
    options.bindAddress = parser.value(bindOpt);
    options.token = parser.value(tokenOpt);
    if (!sc::drivers::pico::isValidToken(options.token.toStdString()))
        return usageError(QStringLiteral("--token must be 1..64 characters of [A-Za-z0-9_-]"));

    struct Faults {
        std::vector<sc::drivers::pico::Axis> overcurrent;
        bool stall = false;
        int dropAfterMs = -1;
        int delayMs = 0;
    } faults;
    for (const QString &f : parser.values(faultOpt)) {
        const QString kind = f.section(QLatin1Char(':'), 0, 0);
        const QString arg = f.section(QLatin1Char(':'), 1);
        if (kind == QLatin1String("overcurrent")) {
            static const QStringList names{QStringLiteral("roll"), QStringLiteral("pitch"), QStringLiteral("yaw"), QStringLiteral("grip")};
            int axis = int(names.indexOf(arg));
            if (axis < 0) {
                axis = arg.toInt(&ok);
                if (!ok || axis < 0 || axis > 3)
                    return usageError(QStringLiteral("--fault overcurrent:AXIS needs roll|pitch|yaw|grip or 0..3, got '%1'").arg(arg));
            }
            faults.overcurrent.push_back(static_cast<sc::drivers::pico::Axis>(axis));
        } else if (kind == QLatin1String("stall-telemetry") && arg.isEmpty() && !f.contains(QLatin1Char(':'))) {
            faults.stall = true;
        } else if (kind == QLatin1String("drop-after") || kind == QLatin1String("delay")) {
            const int ms = arg.toInt(&ok);
            if (!ok || ms < 0 || ms > 600000)
                return usageError(QStringLiteral("--fault %1:MS needs MS in 0..600000, got '%2'").arg(kind, arg));
            (kind == QLatin1String("delay") ? faults.delayMs : faults.dropAfterMs) = ms;
        } else {
            return usageError(QStringLiteral("unknown fault '%1' (overcurrent:AXIS, stall-telemetry, drop-after:MS, delay:MS)").arg(f));
        }
    }

    if (::socketpair(AF_UNIX, SOCK_STREAM, 0, g_signalFd) != 0) {
        logLine(QStringLiteral("socketpair failed"));
        return 1;
    }
    QSocketNotifier notifier(g_signalFd[0], QSocketNotifier::Read);
    QObject::connect(&notifier, &QSocketNotifier::activated, &app, [] {
        char c = 0;
        [[maybe_unused]] const auto n = ::read(g_signalFd[0], &c, 1);
        logLine(QStringLiteral("signal received, stopping"));
        QCoreApplication::quit();
    });
    struct sigaction sa {};
    sa.sa_handler = onSignal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);

    sc::drivers::PicoSimulator sim(options);
    // Direct: the log lines come from the simulator thread in order, stderr is thread-safe.
    QObject::connect(&sim, &sc::drivers::PicoSimulator::logMessage, &app, &logLine, Qt::DirectConnection);
    for (const auto axis : faults.overcurrent)
        sim.injectOvercurrent(axis);
    if (faults.stall)
        sim.setTelemetryStalled(true);
    if (faults.dropAfterMs >= 0)
        sim.dropConnectionAfter(faults.dropAfterMs);
    if (faults.delayMs > 0)
        sim.setAnswerDelay(faults.delayMs);

    QString error;
    if (!sim.start(&error)) {
        logLine(error);
        return 1;
    }
    const int rc = app.exec();
    sim.stop();
    return rc;
}
