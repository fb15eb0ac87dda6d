#pragma once
/// \file config.h
/// The console's configuration: one JSON file with a schema version (see docs/configuration.md).
/// In memory everything is SI (m, rad, s) or carries its unit in the field name.

#include "sc/core/robot_params.h"

#include <QString>

#include <array>
#include <optional>
#include <variant>
#include <stdexcept>

namespace sc::drivers {

struct Endpoint {
    QString host;
    quint16 port = 0;
    QString toString() const { return host + QLatin1Char(':') + QString::number(port); }
    /// Parses "HOST:PORT". Returns nothing when malformed (no colon, empty host, port not 1..65535).
    static std::optional<Endpoint> parse(const QString &text);
};

struct PlcSettings {
    Endpoint endpoint{QStringLiteral("192.168.0.10"), 502};
    int cycleHz = 100;           ///< status read + command write rate, 10..1000
    int responseTimeoutMs = 100; ///< Modbus response timeout, 10..1000
    int watchdogMs = 200;        ///< WATCHDOG_MS written to the PLC, 50..1000
};

struct PicoSettings {
    Endpoint endpoint{QStringLiteral("192.168.0.20"), 4210};
    QString token;               ///< shared secret, 1..64 of [A-Za-z0-9_-]
    int commandTimeoutMs = 100;  ///< an answer is expected within this, 20..2000
    int pingHz = 25;             ///< keep-alive rate, 20..100
};

struct CameraSettings {
    QString source = QStringLiteral("0"); ///< V4L2 index or path, file, rtsp:// URL, GStreamer pipeline, "synthetic"
    int width = 1920;
    int height = 1080;
    double fps = 30.0;
};

struct RecordingSettings {
    QString directory;             ///< where recordings go; "~" expands to the home directory
    QString codec = QStringLiteral("MJPG");     ///< FOURCC
    QString container = QStringLiteral("mkv");  ///< file extension
    qint64 splitBytes = 2000LL * 1000 * 1000;   ///< start a new file past this size (0: never)
    int splitSeconds = 30 * 60;                 ///< start a new file past this duration (0: never)
    qint64 minFreeBytes = 500LL * 1000 * 1000;  ///< stop recording below this free space
    int caseMinutes = 240;                      ///< a case's recording, for the self-test's space check
};

struct InputSettings {
    double fullScale = 350.0;                 ///< raw 3D-mouse value that maps to ±1
    double deadBand = 0.05;                   ///< normalised, 0..0.5
    std::array<int, 6> axisMap{0, 1, 2, 3, 4, 5}; ///< output axis i takes device axis axisMap[i]
    std::array<bool, 6> axisInvert{};         ///< invert output axis i
    bool dominantAxis = false;                ///< keep only the largest translation and the largest rotation
    int clutchButton = 0;                     ///< -1: none
    int gripButton = 1;                       ///< -1: none
    int estopButton = -1;                     ///< -1: none
};

struct TeleopSettings {
    int loopHz = 500;                 ///< control loop rate, 50..1000 [Hz]
    double motionScale = 0.2;         ///< 0.05..1.0
    double maxTipSpeed = 0.050;       ///< [m/s]
    double maxWristRate = 1.5707963;  ///< [rad/s]
    double gripRate = 1.0;            ///< [fraction of full grip per s]
    double slowdownZoneAngle = 0.0872665; ///< q1 slow-down zone before a limit [rad]
    double slowdownZoneLength = 0.010;    ///< q2/q3/insertion slow-down zone [m]
    int staleInputMs = 100;           ///< clutch held and no sample for longer → hold
    int refusalLimit = 5;             ///< consecutive refused stream/wrist targets → Fault, 1..50
    int videoHoldMs = 500;            ///< no new camera frame for longer → hold (the STALE banner's age), 100..5000
};

struct ValidationSettings {
    Eigen::Vector3d from{0.2431147, 0.1723870, 0.1058209}; ///< A [m]
    Eigen::Vector3d to{0.2636415, 0.0576293, -0.0215508};  ///< B [m]
    std::array<double, 3> positionTolerance{0.005, 0.0005, 0.0005}; ///< [rad, m, m]
    double velocityRmsFraction = 0.05;     ///< of the joint's peak planned velocity
    double accelerationRmsFraction = 0.20; ///< of the joint's acceleration limit
    double durationFraction = 0.02;
    double durationSlackS = 0.050;
    double tipTolerance = 0.00005;         ///< [m]
};

struct TechnicianSettings {
    QString pinHash;    ///< Argon2id hash string (libsodium crypto_pwhash_str); "" = no PIN, nothing unlocks
    int maxAttempts = 5; ///< wrong entries before a lock-out, 1..10
    int lockoutS = 300;  ///< first lock-out [s], 1..3600; doubled for each further one
    bool legacyPinDropped = false; ///< loaded from schema 1, whose SHA-256 PIN was not kept (not saved)
};

struct SafetySettings {
    enum class SelfTestRule { Off, Warn, Block };
    /// Teleoperation without a passed self-test in this session: allowed silently (Off), allowed
    /// with a warning on the surgeon screen (Warn, the default), refused (Block).
    SelfTestRule requireSelfTest = SelfTestRule::Warn;
    /// A homing still running after this long faults (HZ-019) [s]. 240: the ICD's slowest
    /// worst case is q1 across its whole 360° travel at 10 % of 20°/s, 180 s (q2 471 mm at
    /// 5 mm/s: 94 s; q3 300 mm at 3 mm/s: 100 s); the back-off off the sensor adds < 5 s.
    int homingTimeoutS = 240;
};

struct UiSettings {
    /// Open full screen (the operating-room monitor) instead of maximised; `--fullscreen` too.
    bool fullscreen = false;
};

/// The ROS 2-compatible DDS bridge (docs/dds.md). Off unless enabled here or by --dds.
struct DdsSettings {
    bool enabled = false;          ///< publish the robot's state on DDS
    int domainId = 0;              ///< DDS domain (ROS_DOMAIN_ID), 0..232
    QString ns = QStringLiteral("surgeon_console"); ///< ROS 2 namespace: topics rt/<ns>/<topic>
    int rateHz = 100;              ///< state publication rate, 1..1000 [Hz]
    bool acceptCommands = false;   ///< subscribe to servo_jp/servo_cp/state_command (still needs the operator's grant)
    QString interface = QStringLiteral("127.0.0.1"); ///< address or name of the one network interface DDS uses
    int grantIdleS = 30;           ///< remote control granted and no servo target for this long: revoked (HZ-045), 1..600 [s]
};

struct Config {
    static constexpr int kSchemaVersion = 2; ///< 2: Argon2id PIN hash (1 is read, its PIN dropped)
    int schemaVersion = kSchemaVersion;
    int revision = 1;   ///< incremented by every save
    core::RobotParams robot;
    PlcSettings plc;
    PicoSettings pico;
    CameraSettings camera;
    RecordingSettings recording;
    InputSettings input;
    TeleopSettings teleop;
    ValidationSettings validation;
    TechnicianSettings technician;
    SafetySettings safety;
    UiSettings ui;
    DdsSettings dds;
};

/// A configuration refused: which key, what value, and why.
struct ConfigError {
    QString key;     ///< dotted path, e.g. "robot.joints.q2.max_velocity_mm_s"
    QString value;   ///< the offending value as text ("" when missing)
    QString reason;
    QString message() const;
};

/// Loads, validates and saves the configuration. Loading validates every field and either
/// returns a complete Config or a ConfigError: nothing is ever half-applied.
class ConfigStore final {
public:
    /// The built-in defaults (resources/config/default-config.json, compiled in).
    static Config defaults();
    static QByteArray defaultsJson();

    /// Parses and validates a JSON document.
    static std::variant<Config, ConfigError> fromJson(const QByteArray &json);
    /// The largest configuration file read [bytes]; anything bigger is refused unread.
    static constexpr qint64 kMaxFileBytes = 1LL << 20;
    /// Reads and validates a file: a regular file of at most kMaxFileBytes, valid JSON without
    /// duplicate keys, every field checked. A file that cannot be read is a ConfigError with key "".
    static std::variant<Config, ConfigError> load(const QString &path);

    static QByteArray toJson(const Config &config);
    /// Validates \a config, then writes it atomically (QSaveFile) with mode 0600 (it holds the
    /// Pico token and the PIN hash), keeping the previous file as PATH.prev (also 0600).
    /// Returns the error, or nothing on success.
    static std::optional<ConfigError> save(const QString &path, const Config &config);
    /// Validates a Config built in memory (e.g. the calibration screen's edits).
    static std::optional<ConfigError> validate(const Config &config);
};

} // namespace sc::drivers
