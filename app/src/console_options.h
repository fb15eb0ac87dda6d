#pragma once
/// \file console_options.h
/// The surgeon-console command line.

#include "sc/drivers/config.h"

#include <QString>
#include <QStringList>

#include <optional>

namespace sc::app {

struct ConsoleOptions {
    bool simulate = false;
    QString configPath;                   ///< empty: built-in defaults
    std::optional<drivers::Endpoint> plc; ///< overrides the configuration
    std::optional<drivers::Endpoint> pico;
    QString camera;                       ///< empty: from the configuration
    QString scenario;                     ///< --scenario FILE
    QString validateDir;                  ///< --validate OUTDIR
    QString validateMode = QStringLiteral("both");
    QString validateFrom, validateTo;     ///< "X,Y,Z" in mm, as given
    bool validateSCurve = false;          ///< --scurve: third run, simultaneous with PROFILE 1
    bool headless = false;
    QString selfTestDir;                  ///< --self-test OUTDIR
    bool allowMotion = false;             ///< --allow-motion: the self-test may home and move
    bool fullscreen = false;              ///< --fullscreen: the window full screen (or ui.fullscreen)
    bool setPin = false;                  ///< --set-pin: set the technician PIN in configPath, then exit
    QString replay;                       ///< --replay PATH: a recording to review (docs/replay.md)
    QString exportCsv;                    ///< with --replay: write its telemetry as CSV, no window
    bool summary = false;                 ///< with --replay: print its summary, no window
    std::optional<double> replayFromS, replayToS; ///< with --export-csv: session time range [s]
    bool dds = false;                     ///< --dds [DOMAIN_ID]: the DDS bridge on, whatever dds.enabled says
    std::optional<int> ddsDomain;         ///< its domain id (0..232), overriding dds.domain_id
};

/// What parsing decided: run, or exit now with a code and a text (help, version, error).
struct ParseOutcome {
    std::optional<ConsoleOptions> options;
    int exitCode = 0;     ///< 0 help/version, 2 bad argument
    QString text;         ///< printed on stdout (code 0) or stderr (code 2)
};

ParseOutcome parseConsoleArguments(const QStringList &arguments);

} // namespace sc::app
