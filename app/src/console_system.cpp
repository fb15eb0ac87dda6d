#include "console_system.h"

#include "sc/drivers/camera_source.h"
#include "sc/drivers/control_loop.h"
#include "sc/drivers/dds_bridge.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/keyboard_jog_input.h"
#include "sc/drivers/pico_client.h"
#include "sc/drivers/pico_simulator.h"
#include "sc/drivers/plc_client.h"
#include "sc/drivers/plc_simulator.h"
#include "sc/drivers/recorder.h"
#include "sc/drivers/scripted_input.h"
#include "sc/drivers/spacemouse_input.h"

#include <QDateTime>

#include <limits>
#include <QDir>
#include <QScopeGuard>
#include <QStandardPaths>

namespace sc::app {

drivers::RecordingTelemetry recordingTelemetry(const drivers::ControlSnapshot &s)
{
    drivers::RecordingTelemetry t;
    t.state = QString::fromLatin1(core::describe(s.state)).toUpper();
    t.q = {s.measuredQ[0], s.measuredQ[1], s.measuredQ[2]};
    t.qd = {s.measuredQd[0], s.measuredQd[1], s.measuredQd[2]};
    const double nan = std::numeric_limits<double>::quiet_NaN();
    t.tip = s.tipValid ? std::array<double, 3>{s.tip.x(), s.tip.y(), s.tip.z()} : std::array<double, 3>{nan, nan, nan};
    t.insertion_m = s.tipValid ? s.insertion : nan;
    t.wrist = {s.wristMeasured.roll, s.wristMeasured.pitch, s.wristMeasured.yaw, s.wristMeasured.grip};
    t.clutch = s.clutch;
    t.motionScale = s.motionScale;
    t.fault = s.faultText;
    return t;
}

QString dataDirectory()
{
    const QByteArray env = qgetenv("SURGEON_DATA_DIR");
    if (!env.isEmpty())
        return QString::fromLocal8Bit(env);
    return QStandardPaths::writableLocation(QStandardPaths::AppLocalDataLocation);
}

ConsoleSystem::ConsoleSystem(const drivers::Config &config, const ConsoleOptions &options, QObject *parent)
    : QObject(parent), m_config(config), m_options(options)
{
}

ConsoleSystem::~ConsoleSystem()
{
    shutdown();
}

bool ConsoleSystem::start(QString *error)
{
    auto fail = [&](const QString &why) {
        if (error)
            *error = why;
        return false;
    };
    m_log = std::make_unique<drivers::EventLog>();
    const QString logPath = QDir(dataDirectory()).filePath(
        QStringLiteral("events-%1.jsonl").arg(QDateTime::currentDateTime().toString(QStringLiteral("yyyyMMdd-HHmmss"))));
    QString logError;
    if (!m_log->open(logPath, &logError))
        return fail(logError);
    m_log->log(drivers::EventKind::Info, QStringLiteral("console"),
               QStringLiteral("console started%1").arg(m_options.simulate ? QStringLiteral(" on the simulated robot") : QString()),
               QJsonObject{{QStringLiteral("config_revision"), m_config.revision},
                           {QStringLiteral("plc"), m_config.plc.endpoint.toString()},
                           {QStringLiteral("pico"), m_config.pico.endpoint.toString()}});

    if (m_options.simulate) {
        // Simulation is a driver: real servers on loopback, the real clients pointed at them.
        drivers::PlcSimOptions plcOptions;
        plcOptions.seed = static_cast<std::uint64_t>(QDateTime::currentMSecsSinceEpoch());
        m_plcSim = std::make_unique<drivers::PlcSimulator>(plcOptions);
        QString simError;
        if (!m_plcSim->start(&simError))
            return fail(QStringLiteral("simulated PLC: ") + simError);
        m_config.plc.endpoint = drivers::Endpoint{QStringLiteral("127.0.0.1"), m_plcSim->port()};
        drivers::PicoSimulatorOptions picoOptions;
        picoOptions.token = m_config.pico.token;
        m_picoSim = std::make_unique<drivers::PicoSimulator>(picoOptions);
        if (!m_picoSim->start(&simError))
            return fail(QStringLiteral("simulated Pico: ") + simError);
        m_config.pico.endpoint = drivers::Endpoint{QStringLiteral("127.0.0.1"), m_picoSim->port()};
        m_log->log(drivers::EventKind::Info, QStringLiteral("console"),
                   QStringLiteral("simulators on %1 (PLC) and %2 (Pico)")
                       .arg(m_config.plc.endpoint.toString(), m_config.pico.endpoint.toString()));
    }

    // The links' lifecycle: configure (settings checked), activate (connect); the loop drives them.
    m_plc = std::make_unique<drivers::PlcClient>(m_config.plc, m_config.robot);
    m_pico = std::make_unique<drivers::PicoClient>(m_config.pico);
    watchLinks(); // before either connects: the first change is logged too
    if (const drivers::LinkResult r = m_plc->configure(); !r.ok)
        return fail(QStringLiteral("PLC client: ") + QString::fromUtf8(r.reason.c_str()));
    if (const drivers::LinkResult r = m_plc->activate(); !r.ok)
        return fail(QStringLiteral("PLC client: ") + QString::fromUtf8(r.reason.c_str()));
    if (const drivers::LinkResult r = m_pico->configure(); !r.ok)
        return fail(QStringLiteral("Pico client: ") + QString::fromUtf8(r.reason.c_str()));
    if (m_config.robot.activeTool == core::ToolKind::Instrument) {
        if (const drivers::LinkResult r = m_pico->activate(); !r.ok)
            return fail(QStringLiteral("Pico client: ") + QString::fromUtf8(r.reason.c_str()));
    }

    m_camera = std::make_unique<drivers::CameraSource>(m_config.camera);
    if (!m_camera->start())
        m_log->log(drivers::EventKind::Link, QStringLiteral("camera"), QStringLiteral("camera not started: ") + m_camera->errorString());
    m_recorder = std::make_unique<drivers::Recorder>(m_config.recording);
    m_recorder->attach(m_camera.get());

    m_spaceMouse = std::make_unique<drivers::SpaceMouseInput>(m_config.input.fullScale);
    m_spaceMouse->start();
    m_keyboard = std::make_unique<drivers::KeyboardJogInput>();
    m_script = std::make_unique<drivers::ScriptedInput>();
    // The keyboard, the jog pad and scripts live on this (the GUI) thread: their samples are only
    // as fresh as its heartbeat, so a blocked GUI with a jog key held makes the loop hold.
    m_guiHeartbeat = std::make_unique<ThreadHeartbeat>();
    m_input = std::make_unique<MergedInput>();
    m_input->addDevice(m_spaceMouse.get());
    m_input->addLive(m_keyboard.get(), m_guiHeartbeat.get());
    m_input->addLive(m_script.get(), m_guiHeartbeat.get());

    createLoop();
    m_started = true;
    return true;
}

void ConsoleSystem::setSelfTestResult(bool passed, const QString &report)
{
    m_selfTest = {true, passed, QDateTime::currentDateTime(), report};
    updateTeleopBlock();
}

void ConsoleSystem::updateTeleopBlock()
{
    const bool block = m_config.safety.requireSelfTest == drivers::SafetySettings::SelfTestRule::Block && !m_selfTest.passed;
    if (m_loop)
        m_loop->setTeleopBlock(block ? "a passed self-test is required before teleoperation (safety.require_self_test: block): "
                                       "run it on the technician screen"
                                     : nullptr);
}

void ConsoleSystem::watchLinks()
{
    // Every change of a link's state goes to the event log with the endpoint (a technician
    // looking for why the instrument never came up finds "refused the token" and where), and
    // never the Pico token: the detail comes from the other side, which could echo it back.
    // A link that keeps failing the same way (a wrong token retried every 5 s) is logged when it
    // starts and then once a minute with the count, so the log stays readable.
    const auto redact = [this](QString text) {
        if (!m_config.pico.token.isEmpty())
            text.replace(m_config.pico.token, QStringLiteral("[token]"));
        return text;
    };
    connect(m_pico.get(), &drivers::PicoClient::linkStateChanged, this,
            [this, redact](drivers::PicoLinkState state, drivers::PicoLinkReason reason, const QString &detail) {
                const QString endpoint = m_config.pico.endpoint.toString();
                const bool refused = state == drivers::PicoLinkState::Lost
                                     && (reason == drivers::PicoLinkReason::Auth || reason == drivers::PicoLinkReason::Version);
                if (refused) {
                    const auto now = std::chrono::steady_clock::now();
                    ++m_picoRefusals;
                    if (m_picoRefusals > 1 && now - m_picoRefusalLogged < std::chrono::seconds(60))
                        return;
                    m_picoRefusalLogged = now;
                    m_log->log(drivers::EventKind::Fault, QStringLiteral("pico"),
                               reason == drivers::PicoLinkReason::Auth
                                   ? QStringLiteral("the Pico at %1 refused the console's token (AUTH): check pico.token on both sides").arg(endpoint)
                                   : QStringLiteral("the Pico at %1 refused the protocol version (VERSION)").arg(endpoint),
                               QJsonObject{{QStringLiteral("endpoint"), endpoint},
                                           {QStringLiteral("reason"), QString::fromLatin1(drivers::toString(reason))},
                                           {QStringLiteral("detail"), redact(detail)},
                                           {QStringLiteral("refusals"), static_cast<double>(m_picoRefusals)}});
                    return;
                }
                if (state == drivers::PicoLinkState::Connected)
                    m_picoRefusals = 0;
                if (state == drivers::PicoLinkState::Connecting)
                    return; // every retry passes through here: only outcomes are logged
                m_log->log(drivers::EventKind::Link, QStringLiteral("pico"),
                           QStringLiteral("instrument link %1 (%2)%3")
                               .arg(QString::fromLatin1(drivers::toString(state)).toLower(), endpoint,
                                    detail.isEmpty() ? QString() : QStringLiteral(": ") + redact(detail)),
                           QJsonObject{{QStringLiteral("endpoint"), endpoint},
                                       {QStringLiteral("reason"), QString::fromLatin1(drivers::toString(reason))}});
            });
    connect(m_plc.get(), &drivers::PlcClient::linkStateChanged, this, [this](drivers::PlcLinkState state, const QString &reason) {
        if (state == drivers::PlcLinkState::Connecting)
            return;
        const QString endpoint = m_config.plc.endpoint.toString();
        const QString text = QStringLiteral("PLC link %1 (%2)%3").arg(drivers::describe(state), endpoint,
                                                                     reason.isEmpty() ? QString() : QStringLiteral(": ") + reason);
        // A PLC that stays unreachable fails the same way on every retry: once a minute is enough.
        const auto now = std::chrono::steady_clock::now();
        if (text == m_plcLastLinkText && now - m_plcLinkLogged < std::chrono::seconds(60)) {
            ++m_plcLinkRepeats;
            return;
        }
        QJsonObject data{{QStringLiteral("endpoint"), endpoint}};
        if (m_plcLinkRepeats > 0 && text == m_plcLastLinkText)
            data.insert(QStringLiteral("repeats"), static_cast<double>(m_plcLinkRepeats));
        m_plcLastLinkText = text;
        m_plcLinkLogged = now;
        m_plcLinkRepeats = 0;
        m_log->log(drivers::EventKind::Link, QStringLiteral("plc"), text, data);
    });
}

void ConsoleSystem::createLoop(const std::optional<core::FaultInfo> &carry)
{
    if (m_dds)
        m_dds->stop(); // it reads the loop that is about to go
    m_dds.reset();
    if (m_loop)
        m_loop->stop();
    // The input follows the configuration: the clutch that gates each source's axes, the
    // heartbeat's period for the stale-input time.
    m_keyboard->setButtonAssignment(m_config.input.clutchButton, m_config.input.gripButton);
    m_input->setButtonAssignment(m_config.input.clutchButton, m_config.input.gripButton);
    m_guiHeartbeat->start(heartbeatPeriodFor(m_config.teleop.staleInputMs));
    // A deflection held still is proved alive by asking spacenavd as often as the GUI beats: the
    // same fifth of the stale-input time (docs/input.md, HZ-049).
    m_spaceMouse->setProbePeriod(heartbeatPeriodFor(m_config.teleop.staleInputMs));
    m_loop = std::make_unique<drivers::ControlLoop>(m_config, m_plc.get(), m_pico.get(), m_log.get());
    if (carry)
        m_loop->carryFault(*carry);
    m_loop->setInput(m_input.get());
    // The surgeon steers by this picture: teleoperation holds when it is stale or lost (HZ-020),
    // also when the camera never started (a console without a picture must not teleoperate).
    m_loop->setVideo(&m_camera->videoClock());
    // The picture reaches the surgeon through the console's display, on this (the GUI) thread: a
    // display that stopped shows a frozen frame without its STALE banner, so teleoperation holds
    // on the thread's heartbeat too, whichever input steers (the 3D mouse lives on its own thread;
    // HZ-028). Headless runs have no display.
    if (!m_options.headless)
        m_loop->setDisplay(&m_guiHeartbeat->clock());
    // Every recording gets the robot's data with each frame, with a window or without (scenario
    // `record start`): straight from the reporter thread, without a trip through the GUI queue
    // (setTelemetry is thread-safe and short), so the sidecar lags the loop by ≤ one publish period.
    connect(m_loop.get(), &drivers::ControlLoop::snapshotPublished, m_recorder.get(),
            [recorder = m_recorder.get()](const drivers::ControlSnapshot &s) { recorder->setTelemetry(recordingTelemetry(s)); },
            Qt::DirectConnection);
    updateTeleopBlock();
    m_loop->start();
    if (m_config.dds.enabled) {
        m_dds = std::make_unique<drivers::DdsBridge>(m_config, m_loop.get(), m_log.get());
        QString ddsError;
        if (!m_dds->start(&ddsError))
            m_dds.reset(); // logged by the bridge; the console runs without it
    }
    emit loopRecreated();
}

bool ConsoleSystem::setTool(core::ToolKind tool, QString *error)
{
    if (tool == m_config.robot.activeTool)
        return true;
    drivers::Config next = m_config;
    next.robot.activeTool = tool;
    return applyConfig(next, error);
}

std::uint32_t ConsoleSystem::applyPlcParameters(const drivers::Config &config, QString *error)
{
    if (m_motionBusy.load()) {
        const QString why = QStringLiteral("a validation or self-test run owns the motion: wait until it ends");
        m_log->log(drivers::EventKind::Config, QStringLiteral("technician"), QStringLiteral("Apply to PLC refused: %1").arg(why));
        if (error)
            *error = why;
        return 0;
    }
    QString refusal;
    const drivers::PlcTicket t = writePlcParameters(drivers::PlcParameters::fromRobot(config.robot, config.plc.watchdogMs),
                                                    QStringLiteral("technician"), &refusal);
    if (!t.ok()) {
        if (error)
            *error = refusal.isEmpty() ? t.error.describe() : refusal;
        return 0;
    }
    return t.id;
}

drivers::PlcTicket ConsoleSystem::writePlcParameters(const drivers::PlcParameters &parameters, const QString &origin, QString *refusal)
{
    using S = core::SystemState;
    QString why;
    // No motion may start between the check and the write: the loop refuses every start while
    // the parameters are checked and queued (the PLC client writes them before any later MOVE or
    // HOME), and the state checked is the one of a cycle decided under that block.
    std::optional<S> state;
    if (m_loop)
        state = m_loop->blockMotion("PLC parameters are being written: try again in a moment", std::chrono::milliseconds(500));
    auto unblock = qScopeGuard([this] {
        if (m_loop)
            m_loop->unblockMotion();
    });
    if (!state)
        why = QStringLiteral("the control loop did not answer within 500 ms: nothing written");
    else if (*state == S::Homing || *state == S::Moving || *state == S::Teleoperation)
        why = QStringLiteral("the robot is in %1: stop the motion first").arg(QString::fromLatin1(core::describe(*state)));
    if (!why.isEmpty()) {
        const QString what = origin == QLatin1String("technician") ? QStringLiteral("Apply to PLC")
                                                                    : QStringLiteral("PLC parameter write (%1)").arg(origin);
        m_log->log(drivers::EventKind::Config, origin, QStringLiteral("%1 refused: %2").arg(what, why));
        if (refusal)
            *refusal = why;
        return drivers::PlcTicket{0, drivers::PlcError::invalid(why)};
    }
    return m_plc->writeParameters(parameters);
}

bool ConsoleSystem::applyConfig(const drivers::Config &config, QString *error)
{
    if (m_motionBusy.load()) {
        if (error)
            *error = QStringLiteral("a validation run is moving the robot: wait until it ends");
        return false;
    }
    const auto state = m_loop ? m_loop->latest().state : core::SystemState::Disconnected;
    if (state != core::SystemState::Disconnected && state != core::SystemState::Connected
        && state != core::SystemState::Fault) {
        if (error)
            *error = QStringLiteral("disable the drives first");
        return false;
    }
    // A fault stays latched across the new loop (its cause may be what the new configuration
    // fixes, a wrong Pico endpoint or token: so applying is allowed in Fault, resetting is not
    // skipped; HZ-041).
    std::optional<core::FaultInfo> carry;
    if (state == core::SystemState::Fault)
        carry = m_loop->latest().fault;
    const drivers::Endpoint plcEndpoint = m_config.plc.endpoint;
    const drivers::Endpoint picoEndpoint = m_config.pico.endpoint;
    m_config = config;
    if (m_options.simulate) { // keep talking to the in-process simulators
        m_config.plc.endpoint = plcEndpoint;
        m_config.pico.endpoint = picoEndpoint;
    }
    if (m_config.robot.activeTool == core::ToolKind::Instrument && m_pico->lifecycle() != drivers::LinkLifecycle::Active) {
        if (const drivers::LinkResult r = m_pico->activate(); !r.ok)
            m_log->log(drivers::EventKind::Link, QStringLiteral("pico"),
                       QStringLiteral("instrument link not started: %1").arg(QString::fromUtf8(r.reason.c_str())));
    }
    if (m_config.robot.activeTool == core::ToolKind::Endoscope)
        m_pico->deactivate();
    m_log->log(drivers::EventKind::Config, QStringLiteral("console"),
               QStringLiteral("configuration applied (revision %1, tool %2)")
                   .arg(m_config.revision)
                   .arg(m_config.robot.activeTool == core::ToolKind::Endoscope ? QStringLiteral("endoscope") : QStringLiteral("instrument")));
    createLoop(carry);
    return true;
}

void ConsoleSystem::shutdown()
{
    if (!m_started)
        return;
    m_started = false;
    if (m_dds)
        m_dds->stop();
    if (m_loop)
        m_loop->stop();
    if (m_guiHeartbeat)
        m_guiHeartbeat->stop();
    if (m_script)
        m_script->stop();
    if (m_spaceMouse)
        m_spaceMouse->stop();
    if (m_recorder && m_recorder->isRecording())
        m_recorder->stop();
    if (m_camera)
        m_camera->stop();
    if (m_plc) {
        m_plc->disable();
        m_plc->deactivate();
    }
    if (m_pico)
        m_pico->deactivate();
    if (m_picoSim)
        m_picoSim->stop();
    if (m_plcSim)
        m_plcSim->stop();
    if (m_log)
        m_log->log(drivers::EventKind::Info, QStringLiteral("console"), QStringLiteral("console stopped"));
}

} // namespace sc::app
