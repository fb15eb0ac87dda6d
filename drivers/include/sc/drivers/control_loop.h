#pragma once
/// \file control_loop.h
/// The master's control loop: on its own thread at a fixed period it takes the latest input
/// sample and link snapshots, runs the supervisor, maps the input to tip and joint targets,
/// streams them to the PLC and the wrist targets to the Pico, and publishes a snapshot to the GUI.

#include "sc/core/kinematics.h"
#include "sc/core/motion_law.h"
#include "sc/core/supervisor.h"
#include "sc/core/teleop.h"
#include "sc/core/wrist.h"
#include "sc/drivers/config.h"
#include "sc/drivers/input.h"

#include <QObject>
#include <QString>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

namespace sc::drivers {

class PlcClient;
class PicoClient;
class EventLog;

/// Health of one link, as the status panel shows it.
enum class LinkHealth { Unused, Down, Connecting, Up, Lost };
const char *toString(LinkHealth health);

struct LinkView {
    LinkHealth health = LinkHealth::Down;
    QString detail;           ///< reason when not Up, device name for the 3D mouse
    double rttMs = 0.0;       ///< last round trip [ms]
    double ageMs = 0.0;       ///< age of the newest data from this link [ms]
};

/// What the GUI sees of the whole system; copied at ≤ 60 Hz.
struct ControlSnapshot {
    std::chrono::steady_clock::time_point time{};
    core::SystemState state = core::SystemState::Disconnected;
    core::FaultInfo fault;
    QString faultText;        ///< plain words, "" without fault
    QString clearHint;        ///< what clears it
    QString lastRefusal;      ///< why the last request was refused ("" when accepted)
    core::ToolKind tool = core::ToolKind::Endoscope;

    LinkView plc, pico, inputLink, camera;
    std::uint16_t plcStatus = 0, plcFaultCode = 0, homedMask = 0, limitSwitches = 0, homeSensors = 0,
                  busyMask = 0, axisFaultMask = 0;
    std::uint32_t plcTimeMs = 0;
    std::array<std::uint16_t, 44> plcRegisters{};

    Eigen::Vector3d measuredQ = Eigen::Vector3d::Zero();   ///< encoder [rad, m, m]
    Eigen::Vector3d measuredQd = Eigen::Vector3d::Zero();
    Eigen::Vector3d setpointQ = Eigen::Vector3d::Zero();   ///< PLC profile generator
    Eigen::Vector3d setpointQd = Eigen::Vector3d::Zero();
    Eigen::Vector3d setpointQdd = Eigen::Vector3d::Zero();
    Eigen::Vector3d targetQ = Eigen::Vector3d::Zero();     ///< what the console streams
    Eigen::Vector3d tip = Eigen::Vector3d::Zero();         ///< FGM of the measured joints [m]
    bool tipValid = false;
    double insertion = 0.0;                                ///< [m]

    core::WristPose wristMeasured, wristTarget;
    std::array<std::int32_t, 4> wristCurrentMa{};
    std::uint8_t picoFlags = 0, picoAxisFaults = 0;

    InputSample input;        ///< after the input settings
    bool clutch = false;
    bool inputStale = false;
    std::uint32_t nearLimits = 0;
    QString nearLimitText;
    double slowdown = 1.0;
    double motionScale = 0.2;

    std::uint64_t cycles = 0;
    double periodP50Us = 0.0, periodP99Us = 0.0; ///< measured loop period
    double jitterP99Us = 0.0;                    ///< |period − nominal|, p99
};

/// A planned point-to-point move (homing follow-ups, validation runs), executed by the PLC's MOVE.
struct MoveRequest {
    Eigen::Vector3d target = Eigen::Vector3d::Zero(); ///< [rad, m, m]
    std::uint8_t mask = 0x7;
    core::ProfileKind profile = core::ProfileKind::Trapezoidal;
    bool synchronised = true;
};

class ControlLoop final : public QObject {
    Q_OBJECT
public:
    /// \a pico may be null (endoscope profile: the Pico is not used). The clients must outlive the loop.
    ControlLoop(const Config &config, PlcClient *plc, PicoClient *pico, EventLog *log, QObject *parent = nullptr);
    ~ControlLoop() override;

    void start();
    void stop();

    /// Thread-safe: the input the loop reads each cycle (may be changed while running; null: none).
    void setInput(InputSource *input);
    void setCameraHealth(const LinkView &camera);

    /// Thread-safe operator requests; the outcome comes with requestDecided (and is logged).
    void request(core::Request request, const QString &origin = QStringLiteral("operator"));
    /// A planned move: validated (finite, soft limits) now; refused moves never reach the PLC.
    bool requestMove(const MoveRequest &move, QString *error = nullptr);
    /// Homes the axes in \a mask (b0 q1, b1 q2, b2 q3); the same guards as Request::Home.
    void requestHome(std::uint8_t mask, const QString &origin = QStringLiteral("operator"));
    void setMotionScale(double scale);

    ControlSnapshot latest() const;
    const core::Kinematics &kinematics() const { return m_kin; }

    /// E-stop from anywhere: the ESTOP bit is written at once by the PLC client (not a cycle later).
    void emergencyStop(const QString &origin);

signals:
    void snapshotPublished(const sc::drivers::ControlSnapshot &snapshot);
    void requestDecided(sc::core::Request request, bool accepted, const QString &reason);
    void stateChanged(sc::core::SystemState from, sc::core::SystemState to, const QString &cause);

private:
    struct PendingRequest {
        core::Request request;
        QString origin;
    };
    void run();
    void cycle(std::chrono::steady_clock::time_point now, double dt);
    void execute(core::Command command, const QString &why);
    void applyDecision(const core::Decision &d, const QString &what);

    Config m_config;
    core::Kinematics m_kin;
    core::TeleopMapper m_teleop;
    PlcClient *m_plc;
    PicoClient *m_pico;
    EventLog *m_log;

    std::atomic<InputSource *> m_input{nullptr};
    QMetaObject::Connection m_inputConnection;
    // A new input sample during teleoperation runs a cycle at once (between the scheduled ones),
    // so input → wire does not wait up to a period.
    std::mutex m_wakeMutex;
    std::condition_variable m_wakeCv;
    bool m_inputPending = false;
    std::atomic<bool> m_teleopActive{false};
    std::atomic<bool> m_running{false};
    std::thread m_thread;

    mutable std::mutex m_requestMutex;
    std::deque<PendingRequest> m_requests;
    std::optional<MoveRequest> m_pendingMove;
    std::uint8_t m_homeMask = 0x7;
    std::atomic<double> m_motionScale{0.2};

    mutable std::mutex m_snapshotMutex;
    ControlSnapshot m_snapshot;
    LinkView m_camera;

    // Loop-thread state.
    core::Supervisor m_supervisor;
    ControlSnapshot m_work;
    std::chrono::steady_clock::time_point m_start{};
    std::chrono::steady_clock::time_point m_lastPublish{};
    std::chrono::steady_clock::time_point m_lastWristSend{};
    std::uint32_t m_lastButtons = 0;
    std::vector<double> m_periods;
    std::size_t m_periodIndex = 0;
};

} // namespace sc::drivers

Q_DECLARE_METATYPE(sc::drivers::ControlSnapshot)
