#pragma once
/// \file camera_view.h
/// Shows the endoscope picture: the latest frame scaled with its aspect ratio (letterbox), an
/// overlay (system state, insertion depth, tip position, recording, fps), "NO SIGNAL — reason"
/// over a dark view when the camera is lost, and "STALE" when no frame came for > 500 ms.

#include "sc/drivers/camera_source.h"

#include <QColor>
#include <QImage>
#include <QPointer>
#include <QTimer>
#include <QWidget>

#include <array>
#include <chrono>

namespace sc::ui {

/// What the overlay shows; the owner (main window / control loop wiring) sets it.
struct CameraOverlay {
    QString stateText;                 ///< e.g. "TELEOP", "E-STOP"
    QColor stateColor = Qt::white;
    double insertion_mm = 0.0;         ///< instrument insertion depth [mm]
    std::array<double, 3> tip_mm{};    ///< tip position x, y, z [mm]
    bool showKinematics = true;        ///< false hides insertion and tip (e.g. before homing)
    bool recording = false;
    double recordingSeconds = 0.0;     ///< elapsed recording time [s]
};

/// \note GUI thread only. The only video work done here is wrapping the frame's pixels in a
///       QImage (no copy) and painting; frames arriving while hidden are kept, not painted.
class CameraView final : public QWidget {
    Q_OBJECT
public:
    /// NoSource: no camera set. NoSignal: source lost, stopped or not delivering yet.
    /// Picture: a fresh frame is shown. Stale: the last frame is older than kStaleAfter.
    enum class Display { NoSource, NoSignal, Picture, Stale };
    Q_ENUM(Display)

    static constexpr std::chrono::milliseconds kStaleAfter{500};

    explicit CameraView(QWidget *parent = nullptr);
    ~CameraView() override;

    /// Shows \a source (not owned; nullptr detaches). Safe to call again with another source.
    void setSource(sc::drivers::CameraSource *source);
    sc::drivers::CameraSource *source() const { return m_source; }
    void setOverlay(const CameraOverlay &overlay);
    const CameraOverlay &overlay() const { return m_overlay; }

    Display display() const { return m_display; }
    /// "NO SIGNAL — <reason>" while the display is NoSignal, else empty.
    QString noSignalText() const;
    /// The overlay's text lines as painted (for tests and accessibility).
    QStringList overlayLines() const;
    /// The boxes the overlay paints (state, recording, frame rate, insertion, tip), in widget
    /// coordinates, as paintOverlay() draws them.
    QList<QRect> overlayRects() const;
    /// Where the frame is drawn in widget coordinates (empty without a frame).
    QRect imageRect() const;
    std::int64_t shownFrameIndex() const { return m_frame ? m_frame->index : -1; }
    std::int64_t paintCount() const { return m_paintCount; }

    QSize sizeHint() const override { return {640, 360}; }
    QSize minimumSizeHint() const override { return {160, 90}; }

signals:
    void displayChanged(sc::ui::CameraView::Display display);

protected:
    void paintEvent(QPaintEvent *event) override;
    void showEvent(QShowEvent *event) override;
    void hideEvent(QHideEvent *event) override;

private:
    void onFrameAvailable();
    void onStateChanged(sc::drivers::CameraSource::State state, const QString &reason);
    void refreshDisplay();
    void paintOverlay(class QPainter &p);
    /// One box of the overlay: where, what, in which colour (a red dot before a recording's text).
    struct OverlayBox {
        QRect rect;
        QString text;
        QColor colour;
        bool recordingDot = false;
    };
    QFont overlayFont() const;
    QList<OverlayBox> overlayBoxes() const;

    QPointer<sc::drivers::CameraSource> m_source;
    QList<QMetaObject::Connection> m_connections;
    sc::drivers::CameraFramePtr m_frame;
    QImage m_image; ///< over m_frame's pixels, no copy
    sc::drivers::CameraSource::State m_cameraState = sc::drivers::CameraSource::State::Stopped;
    QString m_reason;
    CameraOverlay m_overlay;
    Display m_display = Display::NoSource;
    double m_fps = 0.0;
    QTimer m_tick;
    std::int64_t m_paintCount = 0;
};

} // namespace sc::ui
