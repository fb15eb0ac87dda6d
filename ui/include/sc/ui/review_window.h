#pragma once
/// \file review_window.h
/// The session review (docs/replay.md): a recording's video with the overlay of each moment,
/// play/pause, frame step, scrub, speed 0.25–4×, jump between events; a timeline of the
/// markers (state changes, clutch, faults, E-stops, splits, gaps); the joint plots with a cursor
/// that follows the video; export of a frame range (MKV + sidecar), of the telemetry (CSV) and of
/// a snapshot with the overlay (PNG).

#include "sc/drivers/recording_reader.h"

#include <QElapsedTimer>
#include <QImage>
#include <QTimer>
#include <QWidget>

#include <atomic>
#include <memory>
#include <thread>

class QComboBox;
class QLabel;
class QLineSeries;
class QPushButton;
class QChartView;
class QToolButton;
class QValueAxis;

namespace sc::ui {

/// The overlay's lines for one sidecar line (state, frame/time, tip, insertion, joints, clutch,
/// scale, fault), as painted on the review and on snapshots.
QStringList reviewOverlayLines(const drivers::SidecarRecord &record, std::int64_t frame, std::int64_t frames, double timeS);
/// Paints \a lines over \a target (a frame drawn into \a target), scaled to its height.
void paintReviewOverlay(class QPainter &p, const QRect &target, const QStringList &lines, const QString &state);

/// The picture: the frame letterboxed and its overlay.
class ReplayView final : public QWidget {
    Q_OBJECT
public:
    explicit ReplayView(QWidget *parent = nullptr);
    void setFrame(const QImage &image, const QStringList &overlay, const QString &state);
    QStringList overlayLines() const { return m_lines; }
    QSize sizeHint() const override { return {960, 540}; }

protected:
    void paintEvent(QPaintEvent *event) override;

private:
    QImage m_image;
    QStringList m_lines;
    QString m_state;
};

/// The markers along the session, with the play position; click or drag to scrub.
class ReplayTimeline final : public QWidget {
    Q_OBJECT
public:
    explicit ReplayTimeline(QWidget *parent = nullptr);
    void setSession(std::int64_t frames, const std::vector<drivers::ReplayMarker> &markers);
    void setPosition(std::int64_t frame);
    /// The markers within a few pixels of widget x \a x (their hover text).
    QStringList markersNear(int x) const;
    int xOf(std::int64_t frame) const;
    QSize sizeHint() const override { return {960, 96}; }

signals:
    void seekRequested(std::int64_t frame);

protected:
    void paintEvent(QPaintEvent *event) override;
    void mousePressEvent(class QMouseEvent *event) override;
    void mouseMoveEvent(class QMouseEvent *event) override;
    bool event(QEvent *event) override;

private:
    std::int64_t frameOf(int x) const;
    std::int64_t m_frames = 0;
    std::int64_t m_position = 0;
    std::vector<drivers::ReplayMarker> m_markers;
};

class ReviewWindow final : public QWidget {
    Q_OBJECT
public:
    /// Takes an opened reader. \a eventSearchDirs: where else to look for the event log.
    explicit ReviewWindow(std::unique_ptr<drivers::RecordingReader> reader, QStringList eventSearchDirs = {},
                          QWidget *parent = nullptr);
    ~ReviewWindow() override;

    drivers::RecordingReader &reader() { return *m_reader; }
    std::int64_t position() const { return m_position; }
    bool playing() const { return m_play.isActive(); }
    double speed() const { return m_speed; }
    /// Markers (after the telemetry scan; empty before).
    const std::vector<drivers::ReplayMarker> &markers() const { return m_markers; }
    bool scanned() const { return m_scanned; }
    /// Waits (processing events) until the background scan delivered its result.
    bool waitForScan(int timeoutMs);

    ReplayView *view() const { return m_view; }
    /// The picture shown now (the decoded frame, without the overlay).
    const QImage &image() const { return m_image; }
    ReplayTimeline *timeline() const { return m_timeline; }
    QString statusText() const;
    /// Points drawn in the position chart (all joints), and the cursor's time [s].
    int plotPointCount() const;
    double plotCursorS() const;

    void seek(std::int64_t frame);
    void step(int frames);
    void play();
    void pause();
    void setSpeed(double factor);  ///< 0.25..4
    bool nextEvent();              ///< false when none after the position
    bool previousEvent();
    void setRange(std::int64_t from, std::int64_t to); ///< export range, inclusive
    std::pair<std::int64_t, std::int64_t> range() const { return {m_rangeFrom, m_rangeTo}; }

    /// Exports the range as a clip in the background, with a reader of its own, so the window
    /// keeps playing and seeking meanwhile; clipExported() says how it went. False (nothing
    /// started) while an export runs. Closing the window waits for it.
    bool startClipExport(const QString &videoPath);
    bool exporting() const { return m_exporting; }
    bool exportCsv(const QString &path, QString *error = nullptr);
    /// The current frame at its own size with the overlay, as PNG.
    bool saveSnapshot(const QString &path, QString *error = nullptr);

signals:
    void positionChanged(std::int64_t frame);
    void scanFinished();
    /// A clip export ended: \a message is the clip's path and how it was written, or why not.
    void clipExported(bool ok, const QString &message);

protected:
    void keyPressEvent(class QKeyEvent *event) override;

private:
    void showFrame(std::int64_t frame);
    void onScanned(std::shared_ptr<drivers::TelemetryTrack> track);
    void buildPlots();
    void tick();
    QWidget *makePlot(const QString &title, QChartView *&view, std::array<QLineSeries *, 3> &series, QLineSeries *&cursor,
                      QValueAxis *&xAxis, QValueAxis *&yAxis);
    void updateStatus();

    std::unique_ptr<drivers::RecordingReader> m_reader;
    QStringList m_searchDirs;
    std::shared_ptr<drivers::TelemetryTrack> m_track;
    std::vector<drivers::ReplayMarker> m_markers;
    bool m_scanned = false;
    std::atomic<bool> m_cancel{false};
    std::thread m_scanThread;
    std::thread m_exportThread;
    bool m_exporting = false;
    QPushButton *m_exportClipButton = nullptr;

    std::int64_t m_position = -1;
    std::int64_t m_rangeFrom = 0, m_rangeTo = 0;
    double m_speed = 1.0;
    QTimer m_play;
    QElapsedTimer m_playClock;
    double m_playStartS = 0.0;
    QImage m_image;

    ReplayView *m_view = nullptr;
    ReplayTimeline *m_timeline = nullptr;
    QLabel *m_status = nullptr;
    QLabel *m_problems = nullptr;
    QComboBox *m_speedBox = nullptr;
    QToolButton *m_playButton = nullptr;
    QChartView *m_posView = nullptr, *m_velView = nullptr;
    std::array<QLineSeries *, 3> m_pos{}, m_vel{};
    QLineSeries *m_posCursor = nullptr, *m_velCursor = nullptr;
    QValueAxis *m_posX = nullptr, *m_posY = nullptr, *m_velX = nullptr, *m_velY = nullptr;
};

} // namespace sc::ui
