#pragma once
/// \file pico_client.h
/// Console side of ICD-PICO v1 (docs/pico-link.md): a TCP client to the instrument controller
/// (Raspberry Pi Pico, or sc::drivers::PicoSimulator) that runs its socket on its own thread.

#include "sc/core/wrist.h"
#include "sc/drivers/config.h"
#include "sc/drivers/pico_codec.h"
#include "sc/drivers/robot_link.h"

#include <QObject>
#include <QString>

QT_BEGIN_NAMESPACE
class QThread;
QT_END_NAMESPACE

#include <array>
#include <chrono>
#include <cstdint>
#include <memory>

namespace sc::drivers {

/// State of the link to the Pico.
enum class PicoLinkState {
    Disconnected, ///< not started, or closed by shutdown()
    Connecting,   ///< TCP connect or HELLO exchange in progress
    Connected,    ///< HELLO answered: authenticated session, commands allowed
    Lost,         ///< the last attempt or session failed (see PicoLinkReason); a retry is scheduled
};

/// Why the link is in its state.
enum class PicoLinkReason {
    None,     ///< no failure (Disconnected by shutdown(), Connecting, Connected)
    Refused,  ///< TCP connection refused, unreachable or connect timed out
    Auth,     ///< the Pico answered ERR 0 AUTH (wrong token)
    Busy,     ///< the Pico answered ERR 0 BUSY (another console holds it)
    Version,  ///< ERR 0 VERSION, or the Pico's HELLO has another version or axis count
    Timeout,  ///< a command (or HELLO) was not answered within commandTimeoutMs
    Closed,   ///< the Pico closed the connection or the socket failed
    Protocol, ///< the Pico sent an answer that matches no outstanding command
};

/// Final outcome of a command.
enum class PicoResult {
    Ok,      ///< answered OK
    Syntax, Range, State, Seq, Busy, Auth, Version, Unknown, ///< answered ERR <code>
    Timeout,  ///< no answer within commandTimeoutMs (the link is then dropped)
    LinkLost, ///< the link went down before the answer
    Cancelled, ///< a SET not yet sent when STOP was asked for: superseded, never sent
};

const char *toString(PicoLinkState state);
const char *toString(PicoLinkReason reason);
const char *toString(PicoResult result);
PicoResult toResult(pico::ErrorCode code);

/// Decoded STAT flags.
struct PicoFlags {
    bool enabled = false;
    bool homed = false;
    bool moving = false;
    bool fault = false;
    bool watchdog = false;
    bool overcurrent = false;
    bool homing = false;
    bool gripForceLimited = false;
    static PicoFlags fromBits(std::uint8_t bits);
};

/// Decoded STAT axis_faults: the axes that caused a fault.
struct PicoAxisFaults {
    bool roll = false;
    bool pitch = false;
    bool yaw = false;
    bool grip = false;
    bool any() const { return roll || pitch || yaw || grip; }
    static PicoAxisFaults fromBits(std::uint8_t bits);
};

/// Link statistics since the client was constructed.
struct PicoLinkStats {
    double rttLastMs = 0.0;       ///< [ms] round trip of the last answered command
    double rttMeanMs = 0.0;       ///< [ms] mean over all answered commands
    double rttMaxMs = 0.0;        ///< [ms]
    /// The round trips of the last kRecentRtts answered commands, oldest overwritten first:
    /// answered command n (1-based, n ≤ rttCount) is at rttRecentMs[(n − 1) % kRecentRtts].
    /// Lets a caller take the round trips of just the commands answered since it last looked.
    static constexpr std::size_t kRecentRtts = 64;
    std::array<double, kRecentRtts> rttRecentMs{}; ///< [ms]
    std::uint64_t rttCount = 0;   ///< answered commands (OK or ERR) since construction
    double telemetryHz = 0.0;     ///< [Hz] STAT lines received over the last second
    std::uint64_t commandsSent = 0;   ///< including PING
    std::uint64_t commandsOk = 0;
    std::uint64_t commandsErr = 0;    ///< answered ERR
    std::uint64_t timeouts = 0;       ///< commands or HELLOs not answered in time
    std::uint64_t protocolErrors = 0; ///< malformed, over-long or unexpected lines received
    std::uint64_t telemetryLines = 0; ///< STAT lines decoded
    std::uint64_t errors = 0;         ///< every error above, plus refused connections and lost links
    std::uint64_t reconnects = 0;     ///< connection attempts after the first
    std::uint64_t sessions = 0;       ///< authenticated sessions
};

/// What the client knows, as one consistent copy.
struct PicoSnapshot {
    PicoLinkState linkState = PicoLinkState::Disconnected;
    PicoLinkReason linkReason = PicoLinkReason::None;
    bool connected = false;       ///< TCP connected
    bool authenticated = false;   ///< HELLO answered (linkState == Connected)
    QString firmwareName;         ///< from the Pico's HELLO
    QString firmwareVersion;
    bool hasTelemetry = false;    ///< a STAT was received in this session
    bool telemetryStale = false;  ///< authenticated, but no STAT for more than 100 ms
    std::uint8_t flagBits = 0;
    PicoFlags flags;
    core::WristCounts positionCounts; ///< [mdeg, permille] as received
    core::WristPose position;         ///< [rad, rad, rad, fraction] from positionCounts
    std::array<std::int32_t, 4> currentMa{}; ///< [mA] roll, pitch, yaw, grip
    std::uint8_t axisFaultBits = 0;
    PicoAxisFaults axisFaults;
    std::uint64_t tMs = 0;        ///< [ms] the Pico's clock in the last STAT
    std::chrono::steady_clock::time_point receivedAt{}; ///< when the last STAT arrived
    PicoLinkStats stats;
};

/// What a command call decided at once: queued with a sequence number, or refused.
struct [[nodiscard]] PicoCommandTicket {
    std::uint32_t seq = 0; ///< 0 when refused
    QString error;         ///< why it was refused (not connected, out of range, 4 unanswered)
    bool accepted() const { return seq != 0; }
    explicit operator bool() const { return accepted(); }
};

/// Client of ICD-PICO v1.
///
/// Lifecycle: construct with the settings → start() (connects, says HELLO with the configured
/// token, reconnects with back-off whenever the link is lost) → shutdown() (or destruction). While authenticated it
/// sends PING at settings.pingHz (at least 20 Hz), expects every command to be answered within
/// settings.commandTimeoutMs (a late answer drops the link: the Pico then stops its motors) and
/// keeps at most 4 commands unanswered. Sequence numbers strictly increase for the client's whole
/// life.
///
/// \note Thread-safety: every public method may be called from any thread and never blocks on
/// the network (only on a short internal mutex). The socket lives on the client's own thread.
/// Signals are emitted from that thread: connect with Qt::AutoConnection (queued to receivers in
/// other threads).
class PicoClient final : public QObject, public WristLink {
    Q_OBJECT
public:
    static constexpr int kMaxOutstanding = 4;   ///< commands sent or queued but unanswered (ICD)
    /// Every command but STOP may use only kMaxOutstanding − 1 of the window: one slot is always
    /// free for STOP, which the Pico would otherwise answer ERR BUSY.
    static constexpr int kMaxOutstandingNonStop = kMaxOutstanding - 1;
    static constexpr int kMinPingHz = 20;
    static constexpr int kStaleTelemetryMs = 100;

    /// Settings are copied; an invalid token or a pingHz below 20 is reported by start().
    explicit PicoClient(const PicoSettings &settings, QObject *parent = nullptr);
    ~PicoClient() override;

    /// Starts connecting (asynchronous). Returns false with \a error when the settings are
    /// unusable (token not 1..64 of [A-Za-z0-9_-], empty host, port 0).
    bool start(QString *error = nullptr);
    /// Closes the session (the Pico stops its motors) and stays Disconnected until start().
    /// Blocks until the client's thread has closed the socket (a few ms). Not the STOP command:
    /// see stop().
    void shutdown();

    /// Client name sent in HELLO (a word of printable ASCII). Default "surgeon-console".
    void setClientName(const QString &name);

    // Commands. Each returns at once: a ticket with the sequence number of the queued command, or
    // the reason it was refused without sending anything. The outcome comes with commandFinished.
    PicoCommandTicket enable();
    PicoCommandTicket disable();
    PicoCommandTicket home();
    /// New wrist targets [rad, rad, rad, fraction]; refused if outside the ICD ranges.
    PicoCommandTicket set(const core::WristPose &target);
    /// New targets in wire units [mdeg, permille]; refused if outside the ICD ranges.
    PicoCommandTicket setCounts(const core::WristCounts &target);
    /// STOP: stop all motors at once and hold position (the link stays open; see shutdown()).
    /// Its own lane: the window always keeps a slot for it, and SETs queued but not yet sent are
    /// cancelled (PicoResult::Cancelled) so that nothing moves the motors after the STOP. Refused
    /// only when not connected.
    PicoCommandTicket stop();
    /// PING (the client already pings at pingHz by itself; for tests and diagnostics).
    PicoCommandTicket ping();
    /// The pre-operative self-test's watchdog probe (docs/self-test.md): no PING for \a duration
    /// (at most kMaxKeepAliveHoldMs, so a probe can never starve the link for good), so an
    /// enabled Pico must report its watchdog within 250 ms. 0 ends the hold at once.
    void holdKeepAlive(std::chrono::milliseconds duration);
    static constexpr int kMaxKeepAliveHoldMs = 600;
    /// The keep-alive follows the supervisor: once a control loop has read status() (each
    /// cycle), no PING is sent while no loop cycle has read it for this long, so a stalled loop
    /// makes an enabled Pico trip its watchdog. A client no loop ever read keeps pinging.
    static constexpr std::chrono::milliseconds kSupervisionTimeout{100};
    /// Marks \a now as a cycle of the supervising loop (status() does it).
    void markSupervised(std::chrono::steady_clock::time_point now) const;

    /// Thread-safe copy of the current state.
    PicoSnapshot latest() const;
    PicoLinkState linkState() const;
    PicoSettings settings() const;

    // --- WristLink (drivers/src/pico/pico_wrist_link.cpp) -------------------------------------
    LinkResult configure() override;   ///< checks the settings (token, endpoint, rates)
    LinkResult activate() override;    ///< start()
    void deactivate() override;        ///< shutdown()
    LinkLifecycle lifecycle() const override;
    core::WristLinkStatus status(std::chrono::steady_clock::time_point now) const override;
    LinkResult execute(const core::WristOp &op) override;
    bool nextOutcome(core::CommandOutcome &out) override;
    LinkDetail detail() const override;

signals:
    void linkStateChanged(sc::drivers::PicoLinkState state, sc::drivers::PicoLinkReason reason, const QString &detail);
    /// A STAT was decoded (≈ 50 Hz).
    void snapshotUpdated(const sc::drivers::PicoSnapshot &snapshot);
    /// Final outcome of a command: \a text is the Pico's ERR text or the client's reason.
    void commandFinished(quint32 seq, sc::drivers::pico::CommandType command, sc::drivers::PicoResult result,
                         const QString &text);
    /// Any error, in words (for the log and the status bar).
    void errorOccurred(const QString &text);

private:
    /// What a command call decided, without allocating (the control loop's path): the sequence
    /// number, or 0 and why; the SETs a STOP cancelled.
    struct Admission {
        std::uint32_t seq = 0;
        core::ReasonText why;
        std::array<std::uint32_t, kMaxOutstanding> cancelled{};
        std::size_t cancelledCount = 0;
    };
    Admission admit(pico::CommandType type, const pico::Counts &target);
    void reportCancelled(const Admission &a); ///< commandFinished(Cancelled) for each
    PicoCommandTicket submit(pico::CommandType type, const pico::Counts &target);

    struct LinkSide;
    static std::shared_ptr<LinkSide> makeLinkSide();
    std::shared_ptr<LinkSide> m_link = makeLinkSide();

    struct Shared;
    class Worker;
    std::shared_ptr<Shared> m_shared;
    Worker *m_worker = nullptr;
    QThread *m_thread = nullptr;
};

} // namespace sc::drivers

Q_DECLARE_METATYPE(sc::drivers::PicoLinkState)
Q_DECLARE_METATYPE(sc::drivers::PicoLinkReason)
Q_DECLARE_METATYPE(sc::drivers::PicoResult)
Q_DECLARE_METATYPE(sc::drivers::PicoSnapshot)
Q_DECLARE_METATYPE(sc::drivers::pico::CommandType)
