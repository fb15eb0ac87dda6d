#pragma once
/// \file camera_source.h
/// The endoscopic camera: a capture thread of its own that opens a V4L2 device, a video file, an
/// RTSP stream, a GStreamer pipeline or the synthetic endoscope, publishes the latest frame, and
/// reconnects by itself when the picture is lost. See docs/camera.md.

#include "sc/drivers/config.h"
#include "sc/drivers/video_clock.h"

#include <QObject>
#include <QSize>
#include <QString>

#include <opencv2/core.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace sc::drivers {

/// One captured picture. Immutable once published: every consumer shares the same pixels.
struct CameraFrame {
    cv::Mat image;         ///< CV_8UC3, BGR
    /// The same picture as CV_8UC4 BGRx (alpha 255: QImage::Format_RGB32 without a copy), made
    /// on the capture thread once a display consumer exists; empty before. Qt scales 32-bit
    /// images about 20× faster than 24-bit ones (docs/camera.md), so the GUI thread uses this.
    cv::Mat display;
    std::int64_t index = -1; ///< frame number since CameraSource::start(), counting every captured frame
    std::chrono::steady_clock::time_point captureTime; ///< when the capture thread got the frame
    QSize size() const { return {image.cols, image.rows}; } ///< [px]
};
using CameraFramePtr = std::shared_ptr<const CameraFrame>;

/// Captures frames on its own thread. The GUI gets only the latest frame: frameAvailable() says
/// that one is waiting, takeLatestFrame() takes it; frames replaced before anyone took them are
/// dropped and counted. Writers that need every frame (the Recorder) connect to frameCaptured()
/// with Qt::DirectConnection and must never block.
/// \note start(), stop() and the destructor belong to the thread that owns the object; the
///       other methods are thread-safe. Signals are emitted from the capture thread.
class CameraSource final : public QObject {
    Q_OBJECT
public:
    /// What CameraSettings::source names (see classify()).
    enum class Kind { Synthetic, V4l2, File, Network, GStreamer };
    Q_ENUM(Kind)
    /// Stopped: no thread. Opening: first connection attempt. Running: frames arrive.
    /// Lost: no picture (the reason says why); the source keeps trying to reconnect.
    enum class State { Stopped, Opening, Running, Lost };
    Q_ENUM(State)

    struct Stats {
        double measuredFps = 0.0;       ///< over the last second [frames/s]
        std::int64_t framesCaptured = 0;
        std::int64_t framesDropped = 0; ///< replaced in the latest slot before a display took them
        int reconnects = 0;             ///< recoveries after a loss (a looping file counts one per loop)
        State state = State::Stopped;
        QString reason;                 ///< why Lost (empty otherwise)
    };

    explicit CameraSource(CameraSettings settings, QObject *parent = nullptr);
    ~CameraSource() override;

    /// "synthetic" → Synthetic; contains '!' → GStreamer; "N" or "/dev/videoN" → V4l2;
    /// "scheme://…" (rtsp, rtsps, http, https, udp, tcp) → Network (FFmpeg); anything else → File.
    static Kind classify(const QString &source);
    /// The pipeline handed to CAP_GSTREAMER: \a pipeline, with " ! videoconvert ! appsink
    /// drop=true max-buffers=2" appended unless it already has an appsink.
    static QString gstreamerPipeline(const QString &pipeline);
    static QString stateName(State state);

    const CameraSettings &settings() const { return m_settings; }
    Kind kind() const { return m_kind; }

    /// Starts the capture thread. Returns false (errorString()) only for a configuration that can
    /// never work (empty source, size or rate out of range); a camera that is merely absent
    /// goes Lost and is retried.
    bool start();
    /// Stops and joins the capture thread. May wait for one blocking read (RTSP: ≤ 3 s).
    void stop();
    bool isStarted() const { return m_thread.joinable(); }
    QString errorString() const { return m_error; }

    /// The latest frame if nobody took it yet, else null; clears the frameAvailable() flag.
    /// Meant for the one display consumer.
    CameraFramePtr takeLatestFrame();
    /// The latest frame (taken or not), or null before the first one. Does not consume it.
    CameraFramePtr latestFrame() const;

    /// When the newest frame arrived, lock-free (the control loop holds teleoperation on a stale
    /// or lost picture, HZ-020); no picture while not Running.
    const VideoClock &videoClock() const { return m_videoClock; }

    Stats stats() const;
    State state() const;
    QString stateReason() const;

    /// Test API, synthetic source only: the signal disappears for \a duration (reads fail, as
    /// when a cable is pulled) and comes back. Returns false for other kinds.
    bool simulateLoss(std::chrono::milliseconds duration);
    /// Test API, synthetic source only: the read blocks for \a duration without an error, as a
    /// frozen pipeline would (the display must show STALE). Returns false for other kinds.
    bool simulateStall(std::chrono::milliseconds duration);

    /// Reconnect back-off: starts here, doubles after each failed attempt, up to kMaxBackoff.
    static constexpr std::chrono::milliseconds kInitialBackoff{100};
    static constexpr std::chrono::milliseconds kMaxBackoff{2000};

signals:
    /// A new latest frame is waiting (emitted once until takeLatestFrame() is called).
    void frameAvailable();
    /// Every frame, on the capture thread. Connect with Qt::DirectConnection; never block.
    void frameCaptured(const sc::drivers::CameraFramePtr &frame);
    /// State or reason changed (Lost is reported as soon as a read fails).
    void stateChanged(sc::drivers::CameraSource::State state, const QString &reason);

private:
    void run();
    void setState(State state, const QString &reason);
    void publish(cv::Mat &image, std::chrono::steady_clock::time_point captured);
    static cv::Mat &acquireBuffer(std::vector<cv::Mat> &pool);
    /// Sleeps until \a deadline or stop(); returns false when stopped.
    bool sleepUntil(std::chrono::steady_clock::time_point deadline);

    CameraSettings m_settings;
    Kind m_kind;
    QString m_error;
    std::thread m_thread;

    mutable std::mutex m_mutex; // guards everything below up to m_wake
    CameraFramePtr m_latest;
    bool m_latestTaken = true;
    bool m_consumerSeen = false;
    Stats m_stats;
    std::deque<std::chrono::steady_clock::time_point> m_fpsWindow;
    std::condition_variable m_wake;

    std::atomic<bool> m_stopRequested{false};
    std::atomic<bool> m_notifyPending{false};
    std::atomic<std::int64_t> m_lossUntilNs{0};  ///< steady_clock, synthetic test API
    std::atomic<std::int64_t> m_stallUntilNs{0}; ///< steady_clock, synthetic test API
    std::int64_t m_nextIndex = 0;                 ///< capture thread only
    std::vector<cv::Mat> m_pool;                  ///< capture thread only: reusable frame buffers
    std::vector<cv::Mat> m_displayPool;           ///< capture thread only: reusable display buffers
    std::atomic<bool> m_wantDisplay{false};       ///< a display consumer took a frame
    VideoClock m_videoClock;
};

} // namespace sc::drivers

Q_DECLARE_METATYPE(sc::drivers::CameraFramePtr)
