#include "console_options.h"

#include <QCommandLineParser>

#include <cmath>

namespace sc::app {

ParseOutcome parseConsoleArguments(const QStringList &argumentsIn)
{
    // --dds takes an optional DOMAIN_ID, which QCommandLineParser cannot express: taken out
    // here ("--dds", "--dds 7", "--dds=7"); a following word that is not an option is its value.
    QStringList arguments;
    bool dds = false;
    std::optional<QString> ddsValue;
    for (qsizetype i = 0; i < argumentsIn.size(); ++i) {
        const QString &a = argumentsIn[i];
        if (i > 0 && a == QLatin1String("--dds")) {
            dds = true;
            if (i + 1 < argumentsIn.size() && !argumentsIn[i + 1].startsWith(QLatin1Char('-')))
                ddsValue = argumentsIn[++i];
        } else if (i > 0 && a.startsWith(QLatin1String("--dds="))) {
            dds = true;
            ddsValue = a.mid(6);
        } else {
            arguments << a;
        }
    }
    QCommandLineParser p;
    p.setApplicationDescription(QStringLiteral(
        "Surgeon console for the spherical MIS robot: camera, status, teleoperation with a 3D mouse,\n"
        "homing, calibration and the paper's functional validation."));
    const QCommandLineOption help(QStringList{QStringLiteral("h"), QStringLiteral("help")}, QStringLiteral("Show this help and exit."));
    const QCommandLineOption version(QStringList{QStringLiteral("v"), QStringLiteral("version")}, QStringLiteral("Show the version and exit."));
    const QCommandLineOption simulate(QStringLiteral("simulate"),
        QStringLiteral("Run on the simulated robot: in-process PLC (Modbus TCP) and Pico (TCP) servers on loopback, synthetic camera."));
    const QCommandLineOption config(QStringLiteral("config"), QStringLiteral("Robot configuration file (JSON). Default: built-in reference parameters."), QStringLiteral("FILE"));
    const QCommandLineOption plc(QStringLiteral("plc"), QStringLiteral("PLC Modbus TCP endpoint, overrides the configuration."), QStringLiteral("HOST:PORT"));
    const QCommandLineOption pico(QStringLiteral("pico"), QStringLiteral("Pico TCP endpoint, overrides the configuration."), QStringLiteral("HOST:PORT"));
    const QCommandLineOption camera(QStringLiteral("camera"),
        QStringLiteral("Camera source: V4L2 index or /dev/videoN, video file, rtsp:// URL, GStreamer pipeline, or 'synthetic'."), QStringLiteral("SOURCE"));
    const QCommandLineOption scenario(QStringLiteral("scenario"), QStringLiteral("Run a scripted session (docs/scenarios.md); exit 0 if every expectation held."), QStringLiteral("FILE"));
    const QCommandLineOption validate(QStringLiteral("validate"), QStringLiteral("Run the functional validation headless and write its results to OUTDIR."), QStringLiteral("OUTDIR"));
    const QCommandLineOption mode(QStringLiteral("mode"), QStringLiteral("Validation runs: sequential, simultaneous or both (default)."), QStringLiteral("MODE"), QStringLiteral("both"));
    const QCommandLineOption from(QStringLiteral("from"), QStringLiteral("Validation start tip position in mm."), QStringLiteral("X,Y,Z"));
    const QCommandLineOption to(QStringLiteral("to"), QStringLiteral("Validation goal tip position in mm."), QStringLiteral("X,Y,Z"));
    const QCommandLineOption scurve(QStringLiteral("scurve"),
        QStringLiteral("With --validate: also run the simultaneous plan with the jerk-limited S-curve (PROFILE 1)."));
    const QCommandLineOption headless(QStringLiteral("headless"), QStringLiteral("With --scenario: run without a window."));
    const QCommandLineOption setPin(QStringLiteral("set-pin"),
        QStringLiteral("With --config FILE: set the technician PIN (read twice from standard input, not echoed), then exit."));
    const QCommandLineOption selfTest(QStringLiteral("self-test"),
        QStringLiteral("Run the pre-operative self-test headless and write its report to OUTDIR (docs/self-test.md); exit 0 passed, 1 failed, 2 could not run."),
        QStringLiteral("OUTDIR"));
    const QCommandLineOption allowMotion(QStringLiteral("allow-motion"),
        QStringLiteral("With --self-test: home and make the small test moves (without it nothing moves)."));
    const QCommandLineOption fullscreen(QStringLiteral("fullscreen"),
        QStringLiteral("Open the window full screen on the primary screen (also ui.fullscreen in the configuration)."));
    const QCommandLineOption replay(QStringLiteral("replay"),
        QStringLiteral("Review a recording (a recording directory, one video file, or DIR/rec-yyyyMMdd-HHmmss): video, telemetry, "
                       "event markers (docs/replay.md)."),
        QStringLiteral("PATH"));
    const QCommandLineOption exportCsv(QStringLiteral("export-csv"),
        QStringLiteral("With --replay: write the telemetry as CSV (one row per frame; --from S --to S: a range of session time), no window."),
        QStringLiteral("FILE"));
    const QCommandLineOption summary(QStringLiteral("summary"),
        QStringLiteral("With --replay: print duration, frames, gaps, time in each state, faults, tip path and speed; no window."));
    // Listed for --help only; parsed above.
    const QCommandLineOption ddsHelp(QStringLiteral("dds"),
        QStringLiteral("Publish the robot's state on DDS (ROS 2 compatible, docs/dds.md) in domain DOMAIN_ID (0..232; default dds.domain_id)."),
        QStringLiteral("DOMAIN_ID"));
    p.addOptions({ddsHelp, help, version, simulate, config, plc, pico, camera, scenario, validate, mode, from, to, scurve, headless, setPin,
                  selfTest, allowMotion, replay, exportCsv, summary, fullscreen});

    ParseOutcome out;
    if (!p.parse(arguments)) {
        out.exitCode = 2;
        out.text = p.errorText() + QStringLiteral("\nTry 'surgeon-console --help'.");
        return out;
    }
    if (p.isSet(help)) {
        out.text = p.helpText();
        return out;
    }
    if (p.isSet(version)) {
        out.text = QStringLiteral("surgeon-console " SURGEON_VERSION " (ICD-PLC v1, ICD-PICO v1)");
        return out;
    }
    if (!p.positionalArguments().isEmpty()) {
        out.exitCode = 2;
        out.text = QStringLiteral("unexpected argument '%1'\nTry 'surgeon-console --help'.").arg(p.positionalArguments().first());
        return out;
    }
    auto fail = [&](const QString &why) {
        out.exitCode = 2;
        out.text = why + QStringLiteral("\nTry 'surgeon-console --help'.");
        return out;
    };
    ConsoleOptions o;
    o.replay = p.value(replay);
    if (p.isSet(replay) && o.replay.isEmpty())
        return fail(QStringLiteral("--replay: the recording path is empty"));
    o.exportCsv = p.value(exportCsv);
    if (p.isSet(exportCsv) && o.exportCsv.isEmpty())
        return fail(QStringLiteral("--export-csv: the file name is empty"));
    o.summary = p.isSet(summary);
    if ((p.isSet(exportCsv) || o.summary) && o.replay.isEmpty())
        return fail(QStringLiteral("--export-csv and --summary need --replay PATH"));
    if (!o.replay.isEmpty()) {
        // A review reads files only: nothing of the robot applies.
        for (const QCommandLineOption *other : {&simulate, &plc, &pico, &camera, &scenario, &validate, &selfTest, &headless, &setPin,
                                                &mode, &scurve, &allowMotion, &config}) {
            if (p.isSet(*other))
                return fail(QStringLiteral("--replay cannot be combined with --%1").arg(other->names().constLast()));
        }
        for (const auto &[opt, target] : {std::pair{&from, &o.replayFromS}, std::pair{&to, &o.replayToS}}) {
            if (!p.isSet(*opt))
                continue;
            bool ok = false;
            const double v = p.value(*opt).toDouble(&ok);
            if (!ok || !std::isfinite(v) || v < 0)
                return fail(QStringLiteral("--%1 '%2': expected seconds since the recording's start (a number ≥ 0)")
                                .arg(opt->names().first(), p.value(*opt)));
            *target = v;
        }
        if ((o.replayFromS || o.replayToS) && o.exportCsv.isEmpty())
            return fail(QStringLiteral("--from and --to with --replay need --export-csv FILE"));
        if (o.replayFromS && o.replayToS && *o.replayFromS > *o.replayToS)
            return fail(QStringLiteral("--from %1 is after --to %2").arg(*o.replayFromS).arg(*o.replayToS));
        out.options = o;
        return out;
    }
    o.simulate = p.isSet(simulate);
    o.configPath = p.value(config);
    if (p.isSet(config) && o.configPath.isEmpty())
        return fail(QStringLiteral("--config: the file name is empty"));
    for (const auto &[opt, target] : {std::pair{&plc, &o.plc}, std::pair{&pico, &o.pico}}) {
        if (!p.isSet(*opt))
            continue;
        auto ep = drivers::Endpoint::parse(p.value(*opt));
        if (!ep)
            return fail(QStringLiteral("--%1 '%2': expected HOST:PORT with a port in 1..65535")
                            .arg(opt->names().first(), p.value(*opt)));
        *target = *ep;
    }
    if (o.simulate && (o.plc || o.pico))
        return fail(QStringLiteral("--simulate cannot be combined with --plc or --pico"));
    o.camera = p.value(camera);
    if (p.isSet(camera) && o.camera.trimmed().isEmpty())
        return fail(QStringLiteral("--camera: the source is empty"));
    o.scenario = p.value(scenario);
    if (p.isSet(scenario) && o.scenario.isEmpty())
        return fail(QStringLiteral("--scenario: the file name is empty"));
    o.validateDir = p.value(validate);
    if (p.isSet(validate) && o.validateDir.isEmpty())
        return fail(QStringLiteral("--validate: the output directory is empty"));
    o.validateMode = p.value(mode);
    if (o.validateMode != QLatin1String("sequential") && o.validateMode != QLatin1String("simultaneous")
        && o.validateMode != QLatin1String("both"))
        return fail(QStringLiteral("--mode '%1': expected sequential, simultaneous or both").arg(o.validateMode));
    o.validateFrom = p.value(from);
    o.validateTo = p.value(to);
    o.validateSCurve = p.isSet(scurve);
    if ((p.isSet(from) || p.isSet(to) || p.isSet(mode) || o.validateSCurve) && o.validateDir.isEmpty())
        return fail(QStringLiteral("--mode, --from, --to and --scurve need --validate OUTDIR"));
    if (!o.scenario.isEmpty() && !o.validateDir.isEmpty())
        return fail(QStringLiteral("--scenario and --validate cannot be combined"));
    o.headless = p.isSet(headless);
    o.selfTestDir = p.value(selfTest);
    o.allowMotion = p.isSet(allowMotion);
    if (p.isSet(selfTest) && o.selfTestDir.isEmpty())
        return fail(QStringLiteral("--self-test: the output directory is empty"));
    if (!o.selfTestDir.isEmpty() && (!o.scenario.isEmpty() || !o.validateDir.isEmpty()))
        return fail(QStringLiteral("--self-test cannot be combined with --scenario or --validate"));
    if (o.allowMotion && o.selfTestDir.isEmpty())
        return fail(QStringLiteral("--allow-motion needs --self-test OUTDIR"));
    if (o.headless && o.scenario.isEmpty() && o.validateDir.isEmpty() && o.selfTestDir.isEmpty())
        return fail(QStringLiteral("--headless needs --scenario FILE, --validate OUTDIR or --self-test OUTDIR: without a window there is nothing else to run"));
    o.fullscreen = p.isSet(fullscreen);
    if (o.fullscreen && (o.headless || !o.validateDir.isEmpty() || !o.selfTestDir.isEmpty()))
        return fail(QStringLiteral("--fullscreen needs a window: not with --headless, --validate or --self-test"));
    o.setPin = p.isSet(setPin);
    if (o.setPin) {
        if (o.configPath.isEmpty())
            return fail(QStringLiteral("--set-pin needs --config FILE: the PIN is stored in the configuration file"));
        if (!o.scenario.isEmpty() || !o.validateDir.isEmpty() || !o.selfTestDir.isEmpty() || o.headless || o.simulate || o.plc || o.pico || !o.camera.isEmpty()
            || o.fullscreen)
            return fail(QStringLiteral("--set-pin takes only --config FILE"));
    }
    o.dds = dds;
    if (ddsValue) {
        bool ok = false;
        const int id = ddsValue->toInt(&ok);
        if (!ok || id < 0 || id > 232)
            return fail(QStringLiteral("--dds '%1': expected a domain id in 0..232").arg(*ddsValue));
        o.ddsDomain = id;
    }
    if (o.dds && o.setPin)
        return fail(QStringLiteral("--set-pin takes only --config FILE"));
    out.options = o;
    return out;
}

} // namespace sc::app
