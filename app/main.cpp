// surgeon-console: the surgeon's and the technician's program.
#include "console_options.h"
#include "console_system.h"
#include "console_window.h"
#include "replay_command.h"
#include "scenario.h"
#include "self_test.h"
#include "set_pin.h"
#include "startup.h"
#include "validation_run.h"
#include "window_placement.h"

#include "sc/ui/main_window.h"

#include <QApplication>
#include <QGuiApplication>
#include <QIcon>
#include <QTextStream>

#include <csignal>
#include <cstdio>

namespace {
void quitOnSignal(int)
{
    QCoreApplication::quit();
}
} // namespace

int main(int argc, char *argv[])
{
    QStringList arguments;
    for (int i = 0; i < argc; ++i)
        arguments << QString::fromLocal8Bit(argv[i]);
    const sc::app::ParseOutcome parsed = sc::app::parseConsoleArguments(arguments);
    if (!parsed.options) {
        std::fprintf(parsed.exitCode == 0 ? stdout : stderr, "%s\n", qPrintable(parsed.text));
        return parsed.exitCode;
    }
    if (parsed.options->setPin) {
        QCoreApplication app(argc, argv);
        QCoreApplication::setApplicationName(QStringLiteral("surgeon-console"));
        QTextStream err(stderr);
        return sc::app::runSetPin(parsed.options->configPath, sc::app::dataDirectory(), stdin, err);
    }
    if (!parsed.options->replay.isEmpty()) {
        QTextStream out(stdout), err(stderr);
        if (parsed.options->summary || !parsed.options->exportCsv.isEmpty()) {
            QCoreApplication app(argc, argv); // headless: files only, no display
            QCoreApplication::setApplicationName(QStringLiteral("surgeon-console"));
            return sc::app::runReplayHeadless(*parsed.options, out, err);
        }
        QApplication app(argc, argv);
        QApplication::setApplicationName(QStringLiteral("surgeon-console"));
        app.setStyleSheet(sc::ui::consoleStyleSheet());
        return sc::app::runReplayWindow(*parsed.options, err);
    }
    const auto resolved = sc::app::resolveConfig(*parsed.options);
    if (const auto *err = std::get_if<QString>(&resolved)) {
        std::fprintf(stderr, "surgeon-console: %s\n", qPrintable(*err));
        return 2;
    }
    const sc::drivers::Config &config = std::get<sc::drivers::Config>(resolved);

    if (!parsed.options->validateDir.isEmpty()) {
        // Headless: no display needed; plots are rendered offscreen.
        if (qEnvironmentVariableIsEmpty("DISPLAY") && qEnvironmentVariableIsEmpty("WAYLAND_DISPLAY")
            && qEnvironmentVariableIsEmpty("QT_QPA_PLATFORM"))
            qputenv("QT_QPA_PLATFORM", "offscreen");
        QGuiApplication app(argc, argv);
        QTextStream out(stdout), err(stderr);
        return sc::app::runValidation(*parsed.options, config, out, err);
    }
    if (!parsed.options->selfTestDir.isEmpty()) {
        // Headless, like --validate: the console's own system, no window.
        if (qEnvironmentVariableIsEmpty("QT_QPA_PLATFORM"))
            qputenv("QT_QPA_PLATFORM", "offscreen");
        QGuiApplication app(argc, argv);
        QGuiApplication::setApplicationName(QStringLiteral("surgeon-console"));
        QTextStream out(stdout), err(stderr);
        return sc::app::runSelfTestCommand(*parsed.options, config, out, err);
    }
    if (!parsed.options->scenario.isEmpty()) {
        // Headless: no window, no display needed (offscreen platform unless one is chosen).
        if (parsed.options->headless && qEnvironmentVariableIsEmpty("QT_QPA_PLATFORM"))
            qputenv("QT_QPA_PLATFORM", "offscreen");
        QApplication app(argc, argv);
        QApplication::setApplicationName(QStringLiteral("surgeon-console"));
        QApplication::setApplicationVersion(QStringLiteral(SURGEON_VERSION));
        app.setStyleSheet(sc::ui::consoleStyleSheet());
        QTextStream out(stdout), err(stderr);
        return sc::app::runScenarioCommand(*parsed.options, config, out, err);
    }

    QApplication app(argc, argv);
    QApplication::setApplicationName(QStringLiteral("surgeon-console"));
    QApplication::setApplicationVersion(QStringLiteral(SURGEON_VERSION));
    QApplication::setWindowIcon(QIcon(QStringLiteral(":/surgeon/icons/surgeon-console.svg")));
    app.setStyleSheet(sc::ui::consoleStyleSheet());
    std::signal(SIGINT, quitOnSignal);
    std::signal(SIGTERM, quitOnSignal);

    sc::app::ConsoleSystem system(config, *parsed.options);
    QString error;
    if (!system.start(&error)) {
        std::fprintf(stderr, "surgeon-console: %s\n", qPrintable(error));
        return 2;
    }
    sc::app::ConsoleWindow ui(system);
    sc::app::showConsoleWindow(ui.window(), parsed.options->fullscreen || config.ui.fullscreen);
    const int code = QApplication::exec();
    sc::app::saveConsoleWindowGeometry(ui.window());
    system.shutdown();
    return code;
}
