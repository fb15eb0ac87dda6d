#include "sc/ui/camera_view.h"

#include <QPainter>
#include <QPainterPath>

namespace sc::ui {

using sc::drivers::CameraSource;

namespace {

using Clock = std::chrono::steady_clock;

QString clockText(double seconds)
{
    const int s = int(seconds);
    return QStringLiteral("%1:%2:%3").arg(s / 3600, 2, 10, QLatin1Char('0')).arg(s / 60 % 60, 2, 10, QLatin1Char('0')).arg(s % 60, 2, 10, QLatin1Char('0'));
}

QString reasonFor(CameraSource::State state, const QString &reason)
{
    switch (state) {
    case CameraSource::State::Stopped: return QStringLiteral("camera stopped");
    case CameraSource::State::Opening: return QStringLiteral("connecting");
    case CameraSource::State::Running: return QStringLiteral("waiting for the first frame");
    case CameraSource::State::Lost: return reason.isEmpty() ? QStringLiteral("camera lost") : reason;
    }
    return reason;
}


} // namespace

CameraView::CameraView(QWidget *parent) : QWidget(parent)
{
    setAttribute(Qt::WA_OpaquePaintEvent); // every pixel is painted
    setObjectName(QStringLiteral("cameraView"));
    m_tick.setInterval(100);
    connect(&m_tick, &QTimer::timeout, this, &CameraView::refreshDisplay);
}

CameraView::~CameraView() = default;

void CameraView::setSource(CameraSource *source)
{
    for (const auto &c : std::as_const(m_connections))
        disconnect(c);
    m_connections.clear();
    m_source = source;
    m_frame.reset();
    m_image = QImage();
    if (source) {
        // Both signals come from the capture thread: AutoConnection queues them to this thread.
        m_connections << connect(source, &CameraSource::frameAvailable, this, &CameraView::onFrameAvailable)
                      << connect(source, &CameraSource::stateChanged, this, &CameraView::onStateChanged);
        m_cameraState = source->state();
        m_reason = source->stateReason();
        onFrameAvailable(); // a frame may already wait
    }
    refreshDisplay();
    update();
}

void CameraView::setOverlay(const CameraOverlay &overlay)
{
    m_overlay = overlay;
    if (isVisible())
        update();
}

void CameraView::onFrameAvailable()
{
    if (!m_source)
        return;
    sc::drivers::CameraFramePtr frame = m_source->takeLatestFrame();
    if (!frame || frame->image.empty() || frame->image.type() != CV_8UC3)
        return;
    m_frame = std::move(frame);
    // No copy: the QImage reads the frame's pixels; its cleanup releases a heap cv::Mat header
    // that keeps them alive as long as the QImage (or a copy of it) exists.
    // The 32-bit display copy made on the capture thread scales ~20x faster than BGR888.
    const bool bgrx = m_frame->display.type() == CV_8UC4 && m_frame->display.size() == m_frame->image.size();
    auto *keep = new cv::Mat(bgrx ? m_frame->display : m_frame->image);
    m_image = QImage(keep->data, keep->cols, keep->rows, int(keep->step), bgrx ? QImage::Format_RGB32 : QImage::Format_BGR888,
                     [](void *mat) { delete static_cast<cv::Mat *>(mat); }, keep);
    // A frame proves the camera runs, even if its stateChanged is still queued behind it.
    if (m_cameraState != CameraSource::State::Running)
        m_cameraState = m_source->state();
    refreshDisplay();
    if (isVisible())
        update();
}

void CameraView::onStateChanged(CameraSource::State state, const QString &reason)
{
    m_cameraState = state;
    m_reason = reason;
    refreshDisplay();
    if (isVisible())
        update();
}

void CameraView::refreshDisplay()
{
    Display d;
    if (!m_source) {
        d = Display::NoSource;
    } else if (m_cameraState != CameraSource::State::Running || !m_frame) {
        d = Display::NoSignal;
    } else if (Clock::now() - m_frame->captureTime > kStaleAfter) {
        d = Display::Stale;
    } else {
        d = Display::Picture;
    }
    const double fps = m_source ? m_source->stats().measuredFps : 0.0;
    const bool fpsChanged = std::abs(fps - m_fps) >= 0.05;
    m_fps = fps;
    if (d != m_display) {
        m_display = d;
        emit displayChanged(d);
        update();
    } else if (d == Display::Stale || (fpsChanged && isVisible())) {
        update(); // the stale age and the fps text move on
    }
}

QString CameraView::noSignalText() const
{
    if (m_display != Display::NoSignal)
        return {};
    return QStringLiteral("NO SIGNAL — %1").arg(reasonFor(m_cameraState, m_reason));
}

QStringList CameraView::overlayLines() const
{
    QStringList lines;
    if (!m_overlay.stateText.isEmpty())
        lines << m_overlay.stateText;
    if (m_overlay.recording)
        lines << QStringLiteral("REC %1").arg(clockText(m_overlay.recordingSeconds));
    if (m_source)
        lines << QStringLiteral("%1 fps").arg(m_fps, 0, 'f', 1);
    if (m_overlay.showKinematics) {
        lines << QStringLiteral("Insertion %1 mm").arg(m_overlay.insertion_mm, 0, 'f', 1);
        lines << QStringLiteral("Tip X %1  Y %2  Z %3 mm")
                     .arg(m_overlay.tip_mm[0], 0, 'f', 1)
                     .arg(m_overlay.tip_mm[1], 0, 'f', 1)
                     .arg(m_overlay.tip_mm[2], 0, 'f', 1);
    }
    return lines;
}

QRect CameraView::imageRect() const
{
    if (m_image.isNull())
        return {};
    const QSize scaled = m_image.size().scaled(size(), Qt::KeepAspectRatio);
    return QRect(QPoint((width() - scaled.width()) / 2, (height() - scaled.height()) / 2), scaled);
}

void CameraView::showEvent(QShowEvent *event)
{
    QWidget::showEvent(event);
    m_tick.start();
    onFrameAvailable();
    refreshDisplay();
}

void CameraView::hideEvent(QHideEvent *event)
{
    QWidget::hideEvent(event);
    m_tick.stop();
}

void CameraView::paintEvent(QPaintEvent *)
{
    ++m_paintCount;
    QPainter p(this);
    const bool picture = (m_display == Display::Picture || m_display == Display::Stale) && !m_image.isNull();
    if (picture) {
        const QRect target = imageRect();
        // Letterbox bars only: the picture covers the rest.
        const QRegion bars = QRegion(rect()).subtracted(target);
        for (const QRect &r : bars)
            p.fillRect(r, Qt::black);
        p.setRenderHint(QPainter::SmoothPixmapTransform, target.width() < m_image.width());
        p.drawImage(target, m_image);
    } else {
        p.fillRect(rect(), QColor(12, 12, 14));
    }

    if (m_display == Display::NoSignal || m_display == Display::NoSource) {
        QFont big = font();
        big.setBold(true);
        big.setPixelSize(std::max(18, height() / 8));
        p.setFont(big);
        p.setPen(QColor(255, 70, 60));
        const QString title = m_display == Display::NoSource ? QStringLiteral("NO CAMERA") : QStringLiteral("NO SIGNAL");
        const QRect upper(0, 0, width(), height() / 2);
        p.drawText(upper, Qt::AlignHCenter | Qt::AlignBottom, title);
        QFont small = font();
        small.setPixelSize(std::max(12, height() / 20));
        p.setFont(small);
        p.setPen(QColor(235, 235, 235));
        const QString detail = m_display == Display::NoSource ? QStringLiteral("no camera source configured")
                                                               : QStringLiteral("— %1").arg(reasonFor(m_cameraState, m_reason));
        p.drawText(QRect(8, height() / 2 + 8, width() - 16, height() / 2 - 8), Qt::AlignHCenter | Qt::AlignTop | Qt::TextWordWrap, detail);
    } else if (m_display == Display::Stale && m_frame) {
        const double age = std::chrono::duration<double>(Clock::now() - m_frame->captureTime).count();
        QFont f = font();
        f.setBold(true);
        f.setPixelSize(std::max(16, height() / 14));
        p.setFont(f);
        const QString text = QStringLiteral("STALE — no new frame for %1 s").arg(age, 0, 'f', 1);
        const QFontMetrics fm(f);
        const QRect r((width() - fm.horizontalAdvance(text)) / 2 - 12, height() / 2 - fm.height(), fm.horizontalAdvance(text) + 24,
                      fm.height() + 12);
        p.fillRect(r, QColor(0, 0, 0, 170));
        p.setPen(QColor(255, 210, 0));
        p.drawText(r, Qt::AlignCenter, text);
    }
    paintOverlay(p);
}

QFont CameraView::overlayFont() const
{
    QFont f = font();
    f.setPixelSize(std::clamp(height() / 26, 11, 22));
    f.setBold(true);
    return f;
}

QList<CameraView::OverlayBox> CameraView::overlayBoxes() const
{
    const QFontMetrics fm(overlayFont());
    const int lineH = fm.height() + 10;
    const int margin = 8;
    auto box = [&](const QPoint &topLeft, const QString &text, const QColor &colour) {
        return OverlayBox{QRect(topLeft, QSize(fm.horizontalAdvance(text) + 12, fm.height() + 6)), text, colour};
    };
    QList<OverlayBox> boxes;
    if (!m_overlay.stateText.isEmpty())
        boxes << box(QPoint(margin, margin), m_overlay.stateText, m_overlay.stateColor);

    // Top right: recording indicator, then the measured frame rate.
    int y = margin;
    if (m_overlay.recording) {
        const QString rec = QStringLiteral("REC %1").arg(clockText(m_overlay.recordingSeconds));
        const int w = fm.horizontalAdvance(rec) + 12;
        const int dot = fm.height() - 4;
        boxes << OverlayBox{QRect(width() - margin - w - dot - 8, y, w + dot + 8, fm.height() + 6), rec, Qt::white, true};
        y += lineH;
    }
    if (m_source) {
        const QString fps = QStringLiteral("%1 fps").arg(m_fps, 0, 'f', 1);
        boxes << box(QPoint(width() - margin - fm.horizontalAdvance(fps) - 12, y), fps, QColor(200, 255, 200));
    }

    // Bottom left: insertion depth and tip position.
    if (m_overlay.showKinematics) {
        const QStringList lines = overlayLines();
        boxes << box(QPoint(margin, height() - margin - 2 * lineH), lines.value(lines.size() - 2), Qt::white);
        boxes << box(QPoint(margin, height() - margin - lineH), lines.value(lines.size() - 1), Qt::white);
    }
    return boxes;
}

QList<QRect> CameraView::overlayRects() const
{
    QList<QRect> rects;
    for (const OverlayBox &b : overlayBoxes())
        rects << b.rect;
    return rects;
}

void CameraView::paintOverlay(QPainter &p)
{
    p.setFont(overlayFont());
    const QFontMetrics fm(p.font());
    for (const OverlayBox &b : overlayBoxes()) {
        p.fillRect(b.rect, QColor(0, 0, 0, 150));
        QRect textRect = b.rect;
        if (b.recordingDot) {
            const int dot = fm.height() - 4;
            p.setRenderHint(QPainter::Antialiasing, true);
            p.setPen(Qt::NoPen);
            p.setBrush(QColor(230, 20, 20));
            p.drawEllipse(QRect(b.rect.left() + 6, b.rect.top() + (b.rect.height() - dot) / 2, dot, dot));
            p.setRenderHint(QPainter::Antialiasing, false);
            textRect.adjust(dot + 8, 0, 0, 0);
        }
        p.setPen(b.colour);
        p.drawText(textRect, Qt::AlignCenter, b.text);
    }
}

} // namespace sc::ui
