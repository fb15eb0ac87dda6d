#pragma once
/// \file console_system.h
/// The wiring of the console: configuration, event log, the PLC and Pico clients (and, with
/// --simulate, their simulators on loopback), the camera and recorder, the inputs and the loop.
/// Used by surgeon-console, by the scenario runner and by the offscreen UI tests.

#include "console_options.h"
#include "merged_input.h"
#include "thread_heartbeat.h"

#include "sc/core/supervisor.h"
#include "sc/drivers/config.h"
#include "sc/drivers/plc_client.h"
#include "sc/drivers/plc_parameters.h"

#include <QDateTime>
#include <QObject>

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>

namespace sc::drivers {
class PlcSimulator;
class PicoSimulator;
class PlcClient;
class PicoClient;
class CameraSource;
class Recorder;
class SpaceMouseInput;
class KeyboardJogInput;
class ScriptedInput;
class ControlLoop;
class EventLog;
struct ControlSnapshot;
struct RecordingTelemetry;
class DdsBridge;
} // namespace sc::drivers

namespace sc::app {

class ConsoleSystem final : public QObject {
    Q_OBJECT
public:
    ConsoleSystem(const drivers::Config &config, const ConsoleOptions &options, QObject *parent = nullptr);
    ~ConsoleSystem() override;

    /// Starts everything. Returns false with a reason when something cannot start (a simulator
    /// port, the event log); links that are merely unreachable are not errors: they reconnect.
    bool start(QString *error = nullptr);
    void shutdown();

    const drivers::Config &config() const { return m_config; }
    QString configPath() const { return m_options.configPath; }
    const ConsoleOptions &options() const { return m_options; }

    drivers::EventLog *eventLog() const { return m_log.get(); }
    drivers::PlcClient *plc() const { return m_plc.get(); }
    drivers::PicoClient *pico() const { return m_pico.get(); }
    drivers::CameraSource *camera() const { return m_camera.get(); }
    drivers::Recorder *recorder() const { return m_recorder.get(); }
    drivers::KeyboardJogInput *keyboard() const { return m_keyboard.get(); }
    drivers::SpaceMouseInput *spaceMouse() const { return m_spaceMouse.get(); }
    drivers::ScriptedInput *script() const { return m_script.get(); }
    /// The GUI thread's heartbeat: the keyboard jog, the jog pad and the scripted input are as
    /// fresh as its last beat (MergedInput::addLive).
    const ThreadHeartbeat *guiHeartbeat() const { return m_guiHeartbeat.get(); }
    drivers::ControlLoop *loop() const { return m_loop.get(); }
    /// The DDS bridge (docs/dds.md); null unless dds.enabled or --dds.
    drivers::DdsBridge *dds() const { return m_dds.get(); }
    drivers::PlcSimulator *plcSimulator() const { return m_plcSim.get(); }
    drivers::PicoSimulator *picoSimulator() const { return m_picoSim.get(); }

    /// Switches the tool profile (endoscope / instrument): only while the drives are off.
    bool setTool(core::ToolKind tool, QString *error = nullptr);
    /// Replaces the configuration after a calibration save (restarts the loop; drives must be off).
    bool applyConfig(const drivers::Config &config, QString *error = nullptr);

    /// The technician's "Apply to PLC": writes the joint limits and the watchdog of \a config to
    /// the PLC (PlcClient::writeParameters) and returns the write's id, which parametersFinished
    /// reports. 0 with the reason in \a error when not sent: refused (and logged) while the robot
    /// moves (homing, a planned move, teleoperation) or a validation or self-test run owns the
    /// motion, so that the PLC's limits never change under a moving robot (HZ-038); or the
    /// client's own refusal (not connected, a value outside the ICD).
    std::uint32_t applyPlcParameters(const drivers::Config &config, QString *error);
    /// The one route for every write of the PLC's parameters, the technician's and the
    /// self-test's (HZ-038): the loop is blocked from starting any motion (ControlLoop::
    /// blockMotion), the state of a cycle decided under the block is checked, the write is queued
    /// (the PLC client writes it before any later MOVE or HOME) and the block is lifted. Refused,
    /// logged with \a origin and nothing written, while the robot is Homing, Moving or in
    /// Teleoperation, or when the loop does not answer within 500 ms (a ticket with an error and
    /// the reason in words in \a refusal); otherwise the client's own ticket.
    /// \note Any thread but the loop's; blocks for about one loop cycle.
    drivers::PlcTicket writePlcParameters(const drivers::PlcParameters &parameters, const QString &origin,
                                          QString *refusal = nullptr);

    /// Set while an in-process validation run moves the robot through the loop: the
    /// configuration (and with it the loop) is not replaced meanwhile.
    /// Thread-safe (set by a run's worker thread, read by the GUI thread).
    void setMotionBusy(bool busy) { m_motionBusy.store(busy); }

    /// The last self-test of this session (the surgeon screen shows it; with
    /// safety.require_self_test = block, teleoperation needs a passed one).
    struct SelfTestRecord {
        bool ran = false;
        bool passed = false;
        QDateTime at;
        QString report; ///< self-test.json
    };
    const SelfTestRecord &lastSelfTest() const { return m_selfTest; }
    void setSelfTestResult(bool passed, const QString &report);
    bool motionBusy() const { return m_motionBusy.load(); }

signals:
    void loopRecreated();

private:
    /// A new loop for the current configuration; \a carry: it starts latched in that fault.
    void createLoop(const std::optional<core::FaultInfo> &carry = std::nullopt);
    void watchLinks();
    void updateTeleopBlock();

    drivers::Config m_config;
    ConsoleOptions m_options;
    std::unique_ptr<drivers::EventLog> m_log;
    std::unique_ptr<drivers::PlcSimulator> m_plcSim;
    std::unique_ptr<drivers::PicoSimulator> m_picoSim;
    std::unique_ptr<drivers::PlcClient> m_plc;
    std::unique_ptr<drivers::PicoClient> m_pico;
    std::unique_ptr<drivers::CameraSource> m_camera;
    std::unique_ptr<drivers::Recorder> m_recorder;
    std::unique_ptr<drivers::SpaceMouseInput> m_spaceMouse;
    std::unique_ptr<drivers::KeyboardJogInput> m_keyboard;
    std::unique_ptr<drivers::ScriptedInput> m_script;
    std::unique_ptr<ThreadHeartbeat> m_guiHeartbeat; ///< outlives m_input, which reads it
    std::unique_ptr<MergedInput> m_input;
    std::unique_ptr<drivers::ControlLoop> m_loop;
    std::unique_ptr<drivers::DdsBridge> m_dds; ///< follows the loop (stopped before it is replaced)
    bool m_started = false;
    std::atomic<bool> m_motionBusy{false};
    SelfTestRecord m_selfTest;
    quint64 m_picoRefusals = 0; ///< consecutive AUTH/VERSION refusals
    std::chrono::steady_clock::time_point m_picoRefusalLogged{};
    QString m_plcLastLinkText; ///< the last PLC link change logged, and when
    std::chrono::steady_clock::time_point m_plcLinkLogged{};
    quint64 m_plcLinkRepeats = 0;
};

/// What a recording keeps of \a snapshot with each frame (the sidecar line, docs/camera.md).
drivers::RecordingTelemetry recordingTelemetry(const drivers::ControlSnapshot &snapshot);

/// Where the console keeps its files (event log, recordings): $XDG_STATE_HOME-like, or
/// SURGEON_DATA_DIR when set (tests).
QString dataDirectory();

} // namespace sc::app
