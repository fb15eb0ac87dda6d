#pragma once
/// \file pico_simulator.h
/// Simulated instrument controller: a real TCP server speaking ICD-PICO v1 exactly, with a motor
/// model and fault injection (docs/pico-link.md). Used by tests, by `pico-sim` and by the
/// console's --simulate.

#include "sc/drivers/pico_codec.h"

#include <QObject>
#include <QString>

#include <array>
#include <chrono>
#include <cstdint>
#include <memory>

QT_BEGIN_NAMESPACE
class QThread;
QT_END_NAMESPACE

namespace sc::drivers {

/// Everything the simulated Pico can be configured with. Speeds in wire units per second.
struct PicoSimulatorOptions {
    QString bindAddress = QStringLiteral("127.0.0.1"); ///< IPv4/IPv6 literal; loopback by default
    quint16 port = 0;                                  ///< 0: any free port (see port())
    QString token = QStringLiteral("sim-token");       ///< expected HELLO token
    QString firmwareName = QStringLiteral("pico-sim");
    QString firmwareVersion = QStringLiteral("1.0.0");
    double wristSpeedMdegPerS = 90000.0;     ///< roll/pitch/yaw slew rate [mdeg/s]
    double gripSpeedPermillePerS = 2000.0;   ///< [permille/s]
    int homingMs = 300;                      ///< duration of HOME [ms]
    int idleCurrentMa = 60;                  ///< holding current of a powered motor [mA]
    double currentPerSpeedMa = 0.004;        ///< extra current per mdeg/s (or ‰/s) of speed [mA]
    int gripContactPermille = 700;           ///< jaws touch the grasped object here (> 1000: none)
    double gripCurrentPerPermilleMa = 4.0;   ///< grip current rise per ‰ past contact [mA]
    int gripForceLimitMa = 500;              ///< grip current limit: holds, flag b7, no fault [mA]
    int overcurrentLimitMa = 1500;           ///< any axis above this for 50 ms → fault [mA]
    int overcurrentTripMs = 50;
    int watchdogMs = 250;                    ///< no OK for this long while enabled → fault
    int silenceMs = 1000;                    ///< no line for this long → session closed
    int statPeriodMs = 20;                   ///< STAT period (50 Hz)
    qint64 maxPendingWriteBytes = 4096;      ///< STAT dropped while more than this waits to be sent
};

/// What the simulated Pico is doing (for tests and logs).
struct PicoSimulatorState {
    bool listening = false;
    bool sessionOpen = false;        ///< a TCP session is open (authenticated or not)
    bool authenticated = false;      ///< HELLO accepted
    std::uint8_t flags = 0;          ///< pico::StatFlag bits, as in STAT
    std::uint8_t axisFaults = 0;     ///< pico::Axis bits
    std::array<double, 4> position{};///< [mdeg, mdeg, mdeg, permille]
    std::array<double, 4> target{};  ///< [mdeg, mdeg, mdeg, permille]
    std::array<int, 4> currentMa{};
    std::uint32_t lastSeq = 0;       ///< last seq seen in this session
    int pendingAnswers = 0;          ///< answers received but not yet sent (delay fault)
    std::uint64_t sessions = 0;      ///< sessions accepted (TCP)
    std::uint64_t busyRejected = 0;  ///< connections refused with ERR 0 BUSY
    std::uint64_t commands = 0;      ///< command lines received (any answer)
    std::uint64_t stops = 0;         ///< STOP commands received (any session)
    /// When the last STOP command was received (steady clock; epoch when never): where the
    /// E-stop's latency to the instrument is measured.
    std::chrono::steady_clock::time_point lastStopAt{};
    std::uint64_t statSent = 0;
    std::uint64_t statDropped = 0;   ///< STAT skipped because the console read slowly
    std::uint64_t watchdogTrips = 0;
    std::uint64_t silentCloses = 0;  ///< sessions closed after silenceMs without a line
};

/// The simulated Pico. One session at a time; every rule of ICD-PICO v1 (see docs/pico-link.md
/// for the modelling choices: "unanswered" commands, stop on disconnect, …).
///
/// \note Runs its QTcpServer on its own thread. Every public method is thread-safe; start() and
/// stop() block until the server thread has done the work. Signals are emitted from the server
/// thread.
class PicoSimulator final : public QObject {
    Q_OBJECT
public:
    explicit PicoSimulator(const PicoSimulatorOptions &options = {}, QObject *parent = nullptr);
    ~PicoSimulator() override;

    /// Listens on options.bindAddress:options.port. Returns false with \a error when the
    /// address is invalid or the port cannot be bound.
    bool start(QString *error = nullptr);
    /// Closes the session (motors stopped first) and the server.
    void stop();
    bool isRunning() const;
    /// The port actually listened on (useful with port 0); 0 when not running.
    quint16 port() const;
    PicoSimulatorOptions options() const;

    // Fault injection (any time, also before start()).
    /// The next time \a axis is powered its current exceeds the overcurrent limit until the
    /// fault trips (after overcurrentTripMs): the motors stop, overcurrent+fault and the axis bit.
    void injectOvercurrent(pico::Axis axis);
    /// Stops (true) or resumes (false) STAT lines; answers continue.
    void setTelemetryStalled(bool stalled);
    /// Closes the current session now (the motors stop, as on a cable loss).
    void dropConnection();
    /// A power loss of the Pico: closes the session, unpowers the drivers, clears the faults and
    /// loses homing; the next session starts unhomed (blocks until done).
    void powerCycle();
    /// Closes the session \a ms after it is authenticated (the current one, or the next), once.
    void dropConnectionAfter(int ms);
    /// Answers every SET `ERR <seq> STATE` (an ERR storm) while on; STAT stays normal.
    void setRefuseSets(bool refuse);
    /// A defective firmware for the self-test to catch: false, the 250 ms watchdog never trips.
    void setWatchdogEnabled(bool enabled);
    /// Holds every answer for \a ms before sending it (0: answer at once).
    void setAnswerDelay(int ms);
    /// One stall of the simulator's thread, as when its computer takes the CPU away: at the next
    /// command of an authenticated session the thread sleeps \a ms (at most 1000) before it reads
    /// the command, so that command's answer and the STATs meanwhile come \a ms late, once.
    void stallOnce(int ms);
    /// Removes every injected fault (not the latched Pico faults: DISABLE clears those).
    void clearInjections();

    PicoSimulatorState state() const;

signals:
    void sessionOpened(const QString &peer);
    void sessionClosed(const QString &reason);
    /// Human-readable log line (connections, commands refused, faults).
    void logMessage(const QString &text);

private:
    struct Shared;
    class Server;
    std::shared_ptr<Shared> m_shared;
    Server *m_server = nullptr;
    QThread *m_thread = nullptr;
};

} // namespace sc::drivers
