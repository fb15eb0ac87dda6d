#pragma once
/// \file spacemouse_input.h
/// The 3D mouse through spacenavd and libspnav 1.0, on its own thread, reconnecting by itself.

#include "sc/drivers/input.h"

#include <QString>

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <thread>

namespace sc::drivers {

namespace detail {
struct SpnavMessage;
}

/// Reads a 3D mouse through spacenavd (AF_UNIX socket, libspnav 1.0).
///
/// - Motion events give axes = raw / fullScale, clamped to ±1; the value stands until the next
///   event. Button press/release update the mask and emit buttonChanged.
/// - spacenavd not running: state Disconnected, retried every retryInterval (default 1 s).
/// - spacenavd exits or restarts: end of file is detected on the socket (libspnav 1.0 does not
///   report it), the connection is closed and reopened when the daemon is back.
/// - Device removed (protocol v1 device event) or no device at connect time: Disconnected until a
///   device-add event (or any motion/button event) arrives.
/// - On every loss the axes are zeroed and held buttons released (buttonChanged(b, false)).
/// - A steady hand is not a frozen daemon (protocol v1): spacenavd forwards only changes, so
///   while a deflection stands and nothing has come from the daemon for probePeriod(), the worker
///   asks it a question (DEV_NAXES) without waiting for the answer. The sample's time is then the
///   last moment the daemon proved alive: the newest event, or the time the newest answered
///   question was sent. A constant deflection stays fresh for as long as it is held; a frozen
///   daemon (SIGSTOP, a deadlock) stops answering and the sample ages, so the control loop's
///   stale-input rule holds within stale_input_ms. Over protocol v0 (no requests) the time stays
///   the last event's: a steady hand then holds after stale_input_ms, as a frozen daemon does.
/// - The socket stream is read here, not through spnav_poll_event(), and requests are written
///   without libspnav's blocking request calls (which discard unread events): no event is lost
///   to a request, and the worker never waits for an answer.
///
/// libspnav holds one global connection per process: only one SpaceMouseInput can run at a
/// time; a second one stays Disconnected with a detail saying so. Every libspnav call is made
/// from this object's worker thread.
/// \note latest(), name(), state(), detail() are thread-safe. Signals are emitted from the worker
/// thread.
class SpaceMouseInput final : public InputSource {
    Q_OBJECT
public:
    /// \param fullScale raw device value mapping to ±1 (spacenavd reports about ±350), > 0
    explicit SpaceMouseInput(double fullScale = 350.0, QObject *parent = nullptr);
    ~SpaceMouseInput() override; ///< stops the worker and closes the connection

    /// Starts the worker thread (no-op when running). The connection is opened by the worker, so
    /// SPNAV_SOCKET must be set before this call.
    void start();
    /// Stops the worker, closes the connection, neutralises the sample; state Disconnected.
    void stop();
    bool isRunning() const;

    /// Raw value that maps to ±1; values <= 0 are ignored. Takes effect on the next event.
    void setFullScale(double fullScale);
    double fullScale() const;
    /// Delay between connection attempts while spacenavd is unreachable (clamped to 50 ms..10 s).
    /// Set before start().
    void setRetryInterval(std::chrono::milliseconds interval);
    /// The longest a standing deflection goes without a proof that spacenavd is alive (default
    /// 20 ms, clamped to 2 ms..1 s): a question is sent when nothing came for this long. Keep it
    /// well below teleop.stale_input_ms (a fifth, as the GUI heartbeat). Thread-safe; takes
    /// effect at the worker's next wake.
    void setProbePeriod(std::chrono::milliseconds period);
    std::chrono::milliseconds probePeriod() const { return std::chrono::milliseconds(m_probePeriodMs.load()); }

    InputSample latest() const override;
    /// Device name from spacenavd (protocol v1), or a generic name.
    QString name() const override;
    InputLinkState state() const override;
    /// Why the link is in its current state (e.g. "spacenavd not running (no socket at …)").
    QString detail() const;
    /// spacenavd protocol version of the current connection (-1 when not connected).
    int protocol() const;
    /// Number of successful connections to spacenavd since construction.
    int connectionCount() const;

private:
    struct Session; // the worker's view of one connection (spacemouse_input.cpp)

    void run();
    bool connectToDaemon(Session &session);
    void serve(Session &session);
    void handle(Session &session, const detail::SpnavMessage &message);
    void probeIfDue(Session &session);
    bool askDeviceName(Session &session);
    void onDeviceName(Session &session, const detail::SpnavMessage &chunk);
    void lose(Session &session, const QString &why);
    void setLink(InputLinkState state, const QString &detail);
    void setDeviceName(const QString &name);
    void neutralise();
    void onMotion(const std::array<int, 6> &raw, std::chrono::steady_clock::time_point now);
    void onButton(int button, bool pressed, std::chrono::steady_clock::time_point now);

    LatestSample m_latest;
    std::atomic<double> m_fullScale;
    std::chrono::milliseconds m_retryInterval{1000};
    std::atomic<int> m_probePeriodMs{20}; ///< [ms]

    mutable std::mutex m_infoMutex; // guards the three fields below
    InputLinkState m_state = InputLinkState::Disconnected;
    QString m_detail;
    QString m_deviceName;

    std::atomic<int> m_protocol{-1};
    std::atomic<int> m_connections{0};
    std::atomic<bool> m_stop{false};
    int m_wakeFd = -1; // eventfd: wakes the worker for stop()
    std::thread m_thread;
};

} // namespace sc::drivers
