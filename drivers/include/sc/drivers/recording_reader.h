#pragma once
/// \file recording_reader.h
/// Reads a recording back for the session review (docs/replay.md): the video parts of one
/// session played as one, the telemetry sidecar indexed lazily (byte offsets every
/// kIndexStride lines; a line is parsed when asked for), the event log of the same time, the
/// timeline markers, the summary, and the exports (frame range as MKV + sidecar, telemetry as
/// CSV). Nothing here writes into the recording: every file is opened read-only.

#include <QJsonObject>
#include <QString>
#include <QStringList>

#include <opencv2/core.hpp>

#include <array>
#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

namespace cv {
class VideoCapture;
}

namespace sc::drivers {

inline constexpr double kNoValue = std::numeric_limits<double>::quiet_NaN();

/// One sidecar line (docs/camera.md). Values the line does not have (older sidecars have no
/// clutch, scale, insertion, fault, qd) are NaN / empty.
struct SidecarRecord {
    bool valid = false;            ///< the line was complete JSON with a frame number
    std::int64_t frame = -1;       ///< index in its video file
    std::int64_t sourceFrame = -1; ///< camera frame number
    std::int64_t captureNs = 0;    ///< steady clock [ns]
    std::int64_t unixMs = 0;       ///< the same instant, Unix time [ms]
    double tS = kNoValue;          ///< since its file's first frame [s]
    QString state;                 ///< "TELEOPERATION", "E-STOP", …
    std::array<double, 3> q{kNoValue, kNoValue, kNoValue};   ///< q1 [rad], q2 [m], q3 [m]
    std::array<double, 3> qd{kNoValue, kNoValue, kNoValue};  ///< [rad/s, m/s, m/s]
    std::array<double, 3> tip{kNoValue, kNoValue, kNoValue}; ///< base frame [m]
    std::array<double, 4> wrist{kNoValue, kNoValue, kNoValue, kNoValue}; ///< roll, pitch, yaw [rad], grip
    double insertionM = kNoValue;  ///< [m]
    double motionScale = kNoValue; ///< 0.05..1
    int clutch = -1;               ///< 1 held, 0 released, -1 not recorded
    QString fault;                 ///< plain words, "" without one
};

/// Parses one sidecar line (without its newline). Never throws; a bad line gives valid = false.
SidecarRecord parseSidecarLine(const QByteArray &line);

/// One video file of a session and its sidecar.
struct RecordingPart {
    QString video;                 ///< absolute path
    QString sidecar;               ///< absolute path ("" when missing)
    std::int64_t firstFrame = 0;   ///< index of its first frame in the session
    std::int64_t frames = 0;       ///< frames it plays (its readable video frames)
    std::int64_t sidecarLines = 0; ///< complete lines in the sidecar
    bool finalized = true;         ///< the container was closed (false: killed while recording)
    double fps = 0.0;              ///< [frames/s]
    int width = 0, height = 0;     ///< [px]
    QString codec;                 ///< FFmpeg's codec name ("mjpeg", "ffv1", "h264", …)
    std::int64_t videoBytes = 0;   ///< [B]
    std::vector<std::int64_t> lineOffsets; ///< byte offset of line k·kIndexStride, then the end of the last complete line
};

/// A line of the console's event log within the recording's time.
struct ReplayEvent {
    std::int64_t monoNs = 0;       ///< steady clock [ns]
    std::int64_t wallMs = 0;       ///< Unix time [ms]
    QString kind;                  ///< "transition", "fault", "operator", …
    QString source;
    QString message;
    QJsonObject data;
    std::int64_t frame = -1;       ///< the session frame on screen when it happened
};

/// What a timeline marker marks.
enum class MarkerKind { State, ClutchOn, ClutchOff, Fault, EStop, Split, Gap };
const char *toString(MarkerKind kind);

struct ReplayMarker {
    MarkerKind kind = MarkerKind::State;
    std::int64_t frame = 0;        ///< session frame
    QString text;                  ///< shown on hover
    std::int64_t length = 0;       ///< Gap: frames missing (dropped or paused)
};

/// Per-frame telemetry of the whole session, compact (one full pass over the sidecar).
struct TelemetryTrack {
    std::vector<std::int64_t> captureNs;   ///< per frame; 0 without a line
    std::vector<std::int64_t> sourceFrame; ///< per frame; -1 without a line
    std::vector<float> q[3], qd[3], tip[3];
    std::vector<std::uint8_t> stateIndex;  ///< into states
    std::vector<std::int8_t> clutch;       ///< 1, 0, -1 unknown
    std::vector<std::uint16_t> faultIndex; ///< into faults; 0 = none
    QStringList states;
    QStringList faults{QString()};
    std::int64_t corruptLines = 0;         ///< unparsable lines
    std::int64_t firstCorruptFrame = -1;
    std::int64_t misnumbered = 0;          ///< lines whose "frame" is not their place in the file
    bool complete = false;                 ///< every line was read (false: cancelled)
};

/// The figures `--summary` prints.
struct ReplaySummary {
    double durationS = 0.0;                ///< first to last frame's capture time [s]
    std::int64_t frames = 0;
    int parts = 0;
    double fps = 0.0;
    std::vector<ReplayMarker> gaps;
    std::vector<std::pair<QString, double>> timeInState; ///< state → [s], in order of first appearance
    std::vector<ReplayEvent> faults;       ///< fault and E-stop events (or sidecar faults)
    double tipPathM = 0.0;                 ///< tip path length [m]
    double maxTipSpeedMS = 0.0;            ///< [m/s]
    QString text() const;                  ///< the lines `--summary` prints
};

/// Opens one recording session read-only.
/// \note Not thread-safe, except scan() (own file handles); record() and frame() keep caches.
class RecordingReader final {
public:
    enum class Integrity {
        Ok,         ///< every part closed, one sidecar line per frame
        Truncated,  ///< a part was not closed (the recorder was killed): plays up to its last good frame
        Mismatched, ///< sidecar lines ≠ video frames, corrupt or misnumbered lines, a sidecar missing
    };

    static constexpr int kIndexStride = 256; ///< lines between two indexed byte offsets

    RecordingReader();
    ~RecordingReader();
    RecordingReader(const RecordingReader &) = delete;
    RecordingReader &operator=(const RecordingReader &) = delete;

    /// \a path: a recording directory (the one session in it), one video file, or a session's
    /// base path (DIR/rec-yyyyMMdd-HHmmss: all its parts). Reads the containers' headers, the
    /// end of each video and the sidecars' line offsets; parses nothing else. False with the
    /// reason: missing, not a recording, several sessions in a directory, unreadable video.
    bool open(const QString &path, QString *error = nullptr);

    const std::vector<RecordingPart> &parts() const { return m_parts; }
    std::int64_t frameCount() const { return m_frames; }
    double fps() const { return m_parts.empty() ? 0.0 : m_parts.front().fps; }
    QString sessionName() const { return m_session; } ///< "rec-yyyyMMdd-HHmmss"
    QString directory() const { return m_dir; }
    /// The path open() was given (a second reader of the same recording opens it again).
    QString openedPath() const { return m_openedPath; }
    Integrity integrity() const { return m_integrity; }
    /// Every problem found so far, in plain words (open(), scan(), loadEvents()).
    QStringList problems() const { return m_problems; }

    /// The part that plays session frame \a frame, or -1.
    int partOf(std::int64_t frame) const;
    /// The sidecar line of session frame \a frame (parsed now; a block of kIndexStride lines is cached).
    SidecarRecord record(std::int64_t frame) const;
    /// The session frame shown at steady time \a ns: the last frame captured at or before it
    /// (0 before the first). Needs frameTimes() (from a scan) or reads lines by bisection.
    std::int64_t frameAt(std::int64_t captureNs) const;

    /// Reads every sidecar line (once per session; a 1 h sidecar takes about a second).
    /// Sets problems for corrupt and misnumbered lines. \a cancel stops it early.
    TelemetryTrack scan(const std::atomic<bool> *cancel = nullptr) const;
    /// Makes frameAt() exact and fast and the problems of \a track part of problems().
    void adoptScan(const TelemetryTrack &track);

    /// Reads the console's event log(s) of the recording's time: \a eventLog when given, else
    /// every events-*.jsonl in the recording's directory and in \a searchDirs whose lines fall
    /// in the recording's time. A missing log is a problem ("no event log …"), not an error.
    /// Each event gets its frame (same boot: steady clock; else wall clock). Returns the count.
    int loadEvents(const QString &eventLog = {}, const QStringList &searchDirs = {});
    const std::vector<ReplayEvent> &events() const { return m_events; }
    QStringList eventLogs() const { return m_eventLogs; }

    /// Timeline markers, sorted by frame: state changes, faults and E-stops (from the event log
    /// when there is one, else from the sidecar), clutch on/off, splits, gaps (frames dropped, pauses).
    std::vector<ReplayMarker> markers(const TelemetryTrack &track) const;
    ReplaySummary summary(const TelemetryTrack &track) const;

    /// The decoded frame (BGR) of session frame \a frame; empty on a read error. Sequential
    /// reads cost one decode, a seek reopens the part's position in its container.
    cv::Mat frame(std::int64_t frame);

    /// Session time of \a frame [s]: its capture time since the first frame's (pauses count).
    double timeOf(std::int64_t frame) const;
    /// First frame at or after session time \a seconds.
    std::int64_t frameAtTime(double seconds) const;

    /// Writes frames [from, to] (inclusive) as CSV: a header, then one row per frame.
    bool exportCsv(const QString &path, std::int64_t from, std::int64_t to, QString *error = nullptr) const;
    /// Writes frames [from, to] as DIR/NAME.mkv + DIR/NAME.jsonl (a sidecar renumbered from 0).
    /// Intra-frame codecs (MJPEG, FFV1, …) are re-muxed with the ffmpeg CLI, nothing re-encoded;
    /// others are re-encoded to MJPG with OpenCV (\a reencoded says which).
    bool exportClip(const QString &videoPath, std::int64_t from, std::int64_t to, QString *error = nullptr,
                    bool *reencoded = nullptr);

private:
    struct Video;
    bool addPart(const QString &video, QString *error);
    void checkIntegrity();

    QString m_dir, m_session, m_openedPath;
    std::vector<RecordingPart> m_parts;
    std::int64_t m_frames = 0;
    Integrity m_integrity = Integrity::Ok;
    QStringList m_problems;
    std::vector<ReplayEvent> m_events;
    QStringList m_eventLogs;
    std::vector<std::int64_t> m_frameNs; ///< from adoptScan()

    mutable std::mutex m_cacheMutex;
    mutable int m_cachePart = -1;
    mutable std::int64_t m_cacheBlock = -1;
    mutable std::vector<QByteArray> m_cacheLines;
    std::unique_ptr<Video> m_video;
};

/// What a file's container says (libavformat, read-only): frame rate, size, codec, and the
/// number of readable frames (from the last packet's time near the end of the file, which
/// also works for a file whose recorder was killed). False with the reason.
struct VideoProbe {
    double fps = 0.0;
    int width = 0, height = 0;
    QString codec;
    std::int64_t frames = 0;
    bool finalized = true;   ///< the container has its duration (closed normally)
    bool intraOnly = false;  ///< every frame a key frame (re-mux at any frame)
};
std::optional<VideoProbe> probeVideo(const QString &path, QString *error = nullptr);

} // namespace sc::drivers
