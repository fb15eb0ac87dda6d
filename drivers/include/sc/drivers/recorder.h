#pragma once
/// \file recorder.h
/// Records the endoscope picture on a writer thread of its own: a bounded queue (full → the
/// frame is dropped and counted, the capture thread never waits), timestamped and numbered
/// files split by size or duration, one JSON-lines telemetry sidecar per video file, a free disk
/// space guard (statvfs(2) on the recording directory), and PNG snapshots. See docs/camera.md.

#include "sc/drivers/camera_source.h"
#include "sc/drivers/config.h"

#include <QDateTime>
#include <QObject>
#include <QString>

#include <array>
#include <memory>
#include <thread>

namespace sc::drivers {

class CameraSource;

/// Robot data attached to each recorded frame (the latest value set when the frame arrives).
struct RecordingTelemetry {
    QString state;                  ///< system state name, e.g. "TELEOP"
    std::array<double, 3> q{};      ///< q1 [rad], q2 [m], q3 [m]
    std::array<double, 3> tip{};    ///< tip position x, y, z [m] (robot base frame)
    std::array<double, 4> wrist{};  ///< roll, pitch, yaw [rad], grip [0 open .. 1 closed]
    std::array<double, 3> qd{};     ///< measured joint velocities q1 [rad/s], q2, q3 [m/s]
    double insertion_m = 0.0;       ///< insertion beyond the RCM [m]
    bool clutch = false;            ///< the clutch (dead-man) held
    double motionScale = 0.0;       ///< teleoperation motion scale 0.05..1
    QString fault;                  ///< the fault in plain words, "" without one
};

/// Video + sidecar recorder.
/// \note start/pause/resume/stop/snapshot belong to the owner's thread. pushFrame() and
///       setTelemetry() are thread-safe and never block for longer than a short mutex hold.
///       Signals come from the owner's thread or the writer thread (queued to the GUI).
class Recorder final : public QObject {
    Q_OBJECT
public:
    /// Idle: no file open. Recording: frames are queued and written. Paused: file open, frames
    /// ignored (the video plays on seamlessly; the sidecar's capture times show the gap).
    enum class State { Idle, Recording, Paused };
    Q_ENUM(State)

    /// Why the last start() returned false.
    enum class StartRefusal {
        None,             ///< the last start() succeeded (or none was made)
        AlreadyRecording, ///< start() while not Idle
        Settings,         ///< no directory configured, bad FOURCC or extension, refused or unsupported pair
        Directory,        ///< the directory cannot be created or is not writable
        DiskSpace,        ///< less free space than the minimum
    };
    Q_ENUM(StartRefusal)

    struct Stats {
        std::int64_t framesWritten = 0;  ///< all parts of this recording
        std::int64_t framesDropped = 0;  ///< queue full
        std::int64_t framesInFile = 0;   ///< current part
        int part = 0;                    ///< current part number, 1-based (0: none yet)
        QString currentFile;             ///< video path of the current part
        double elapsedS = 0.0;           ///< recording time without pauses [s]
        double meanWriteMs = 0.0;        ///< encode + write per frame, video and sidecar [ms]
        double maxWriteMs = 0.0;         ///< [ms]
        int queued = 0;                  ///< frames waiting for the writer
    };

    explicit Recorder(RecordingSettings settings, QObject *parent = nullptr);
    ~Recorder() override;

    /// Takes every frame of \a source (Qt::DirectConnection on frameCaptured) and its frame rate.
    void attach(CameraSource *source);
    /// Frame rate written into the container [frames/s] (default 30, or the attached source's).
    void setFrameRate(double fps);
    /// Queue length in frames (default 60 = 2 s at 30 fps). Only while Idle.
    void setQueueCapacity(int frames);
    /// Changes the stop threshold, also while recording (checked at least once a second).
    void setMinFreeBytes(qint64 bytes);

    /// Opens a new recording in \a directory (RecordingSettings::directory when empty; "~" is
    /// the home directory; created if missing). Checks first the settings (FOURCC, extension; MJPG
    /// into .mp4 is refused: not crash-safe), that a file can be created in the directory, the
    /// free space, and the codec/container pair with a real cv::VideoWriter. Returns false with
    /// errorString(), startRefusal() (and errorOccurred()) when it cannot record. The first file
    /// opens with the first frame.
    bool start(const QString &directory = {});
    void pause();
    void resume();
    /// Writes what is queued, closes the files and joins the writer (≤ queue × write time).
    void stop();

    State state() const;
    bool isRecording() const { return state() != State::Idle; }
    QString errorString() const;
    /// Why the last start() failed (None after a successful one).
    StartRefusal startRefusal() const;
    Stats stats() const;
    QString directory() const;

    /// Latest robot data; copied into each frame's sidecar line. Thread-safe.
    void setTelemetry(const RecordingTelemetry &telemetry);
    /// Queues \a frame if recording (drops and counts it when the queue is full); remembers it
    /// for snapshot() in any state. Thread-safe, never blocks.
    void pushFrame(const CameraFramePtr &frame);

    /// Writes the latest frame to DIRECTORY/snap-yyyyMMdd-HHmmss-zzz.png (fast PNG compression).
    /// Returns the path, or an empty string with errorString().
    QString snapshot(const QString &directory = {});

    /// "rec-yyyyMMdd-HHmmss-NNN" for a recording started at \a start, part \a part (1-based).
    static QString baseName(const QDateTime &start, int part);

signals:
    void stateChanged(sc::drivers::Recorder::State state);
    /// A clear message: bad codec/container, directory not writable, low disk space, disk full, …
    void errorOccurred(const QString &message);
    void fileOpened(const QString &videoPath);
    void fileClosed(const QString &videoPath, qint64 frames);
    /// Recording ended: \a reason is empty after stop(), else why the recorder stopped itself.
    void stopped(const QString &reason);

private:
    struct Shared;
    void writerLoop();
    void fail(const QString &message);
    bool refuse(StartRefusal why, const QString &message); ///< records why, fail(), returns false
    void setState(State state);

    std::shared_ptr<Shared> m_d; // also held by the capture-thread connection
    RecordingSettings m_settings;
    std::thread m_writer;
};

} // namespace sc::drivers
