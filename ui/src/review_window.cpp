#include "sc/ui/review_window.h"

#include "sc/ui/chart_style.h"

#include <QApplication>
#include <QChart>
#include <QChartView>
#include <QComboBox>
#include <QFileDialog>
#include <QFileInfo>
#include <QHBoxLayout>
#include <QHelpEvent>
#include <QKeyEvent>
#include <QLabel>
#include <QLineSeries>
#include <QMessageBox>
#include <QMouseEvent>
#include <QPainter>
#include <QPushButton>
#include <QToolButton>
#include <QToolTip>
#include <QValueAxis>
#include <QVBoxLayout>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace sc::ui {

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

QColor colorOfState(const QString &state)
{
    if (state == QLatin1String("E-STOP"))
        return QColor(0xff, 0x3b, 0x30);
    if (state == QLatin1String("FAULT"))
        return QColor(0xff, 0x95, 0x00);
    if (state == QLatin1String("TELEOPERATION") || state == QLatin1String("MOVING"))
        return QColor(0x34, 0xc7, 0x59);
    if (state == QLatin1String("READY") || state == QLatin1String("ENABLED") || state == QLatin1String("HOMING"))
        return QColor(0x4f, 0xc3, 0xf7);
    return QColor(0xee, 0xee, 0xee);
}

QColor colorOfMarker(drivers::MarkerKind k)
{
    switch (k) {
    case drivers::MarkerKind::EStop: return QColor(0xff, 0x3b, 0x30);
    case drivers::MarkerKind::Fault: return QColor(0xff, 0x95, 0x00);
    case drivers::MarkerKind::ClutchOn: return QColor(0x34, 0xc7, 0x59);
    case drivers::MarkerKind::ClutchOff: return QColor(0x1e, 0x7a, 0x36);
    case drivers::MarkerKind::Split: return QColor(0xbb, 0x86, 0xfc);
    case drivers::MarkerKind::Gap: return QColor(0xff, 0xeb, 0x3b);
    case drivers::MarkerKind::State: return QColor(0x4f, 0xc3, 0xf7);
    }
    return Qt::white;
}

/// Row of each marker kind on the timeline (top to bottom).
int rowOf(drivers::MarkerKind k)
{
    switch (k) {
    case drivers::MarkerKind::State: return 0;
    case drivers::MarkerKind::EStop:
    case drivers::MarkerKind::Fault: return 1;
    case drivers::MarkerKind::ClutchOn:
    case drivers::MarkerKind::ClutchOff: return 2;
    case drivers::MarkerKind::Split:
    case drivers::MarkerKind::Gap: return 3;
    }
    return 0;
}

QString mm(double m, int decimals = 1)
{
    return std::isfinite(m) ? QString::number(m * 1e3, 'f', decimals) : QStringLiteral("—");
}

QImage toImage(const cv::Mat &bgr)
{
    if (bgr.empty())
        return {};
    cv::Mat rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    return QImage(rgb.data, rgb.cols, rgb.rows, int(rgb.step), QImage::Format_RGB888).copy();
}

} // namespace

QStringList reviewOverlayLines(const drivers::SidecarRecord &r, std::int64_t frame, std::int64_t frames, double timeS)
{
    QStringList l;
    l << (r.valid ? r.state : QStringLiteral("NO TELEMETRY"));
    l << QStringLiteral("frame %1 / %2   t %3 s").arg(frame).arg(frames).arg(timeS, 0, 'f', 3);
    if (!r.valid)
        return l;
    l << QStringLiteral("tip X %1  Y %2  Z %3 mm").arg(mm(r.tip[0]), mm(r.tip[1]), mm(r.tip[2]));
    l << QStringLiteral("insertion %1 mm").arg(mm(r.insertionM));
    l << QStringLiteral("q1 %1°  q2 %2 mm  q3 %3 mm")
             .arg(std::isfinite(r.q[0]) ? QString::number(r.q[0] * kRadToDeg, 'f', 2) : QStringLiteral("—"), mm(r.q[1], 2), mm(r.q[2], 2));
    l << QStringLiteral("clutch %1   scale %2")
             .arg(r.clutch < 0 ? QStringLiteral("—") : r.clutch ? QStringLiteral("ON") : QStringLiteral("off"),
                  std::isfinite(r.motionScale) ? QStringLiteral("×%1").arg(r.motionScale, 0, 'f', 2) : QStringLiteral("—"));
    if (!r.fault.isEmpty())
        l << QStringLiteral("FAULT: %1").arg(r.fault);
    return l;
}

void paintReviewOverlay(QPainter &p, const QRect &target, const QStringList &lines, const QString &state)
{
    if (lines.isEmpty())
        return;
    p.save();
    QFont f = QApplication::font();
    f.setPixelSize(std::max(11, target.height() / 34));
    f.setBold(true);
    p.setFont(f);
    const QFontMetrics fm(f);
    const int pad = fm.height() / 3;
    // At most half the picture wide: a long fault text is cut with "…" (the timeline has it whole).
    const int maxW = std::max(80, target.width() / 2 - 2 * pad);
    QStringList shown;
    int w = 0;
    for (const QString &s : lines) {
        shown << fm.elidedText(s, Qt::ElideRight, maxW);
        w = std::max(w, fm.horizontalAdvance(shown.back()));
    }
    // Top right: the camera's own burnt-in text (the synthetic endoscope's, a real camera's) is
    // usually top left, and the frame code bottom left.
    const QRect box(target.right() - pad - (w + 2 * pad), target.top() + pad, w + 2 * pad, int(lines.size()) * fm.height() + 2 * pad);
    p.fillRect(box, QColor(0, 0, 0, 150));
    int y = box.top() + pad + fm.ascent();
    for (qsizetype i = 0; i < lines.size(); ++i) {
        QColor c = Qt::white;
        if (i == 0)
            c = colorOfState(state);
        else if (lines[i].startsWith(QLatin1String("FAULT")))
            c = QColor(0xff, 0x6b, 0x60);
        p.setPen(c);
        p.drawText(box.left() + pad, y, shown[i]);
        y += fm.height();
    }
    p.restore();
}

// ─── ReplayView ──────────────────────────────────────────────────────────────

ReplayView::ReplayView(QWidget *parent) : QWidget(parent)
{
    setObjectName(QStringLiteral("replayView"));
    setMinimumSize(320, 180);
    setAttribute(Qt::WA_OpaquePaintEvent);
}

void ReplayView::setFrame(const QImage &image, const QStringList &overlay, const QString &state)
{
    m_image = image;
    m_lines = overlay;
    m_state = state;
    update();
}

void ReplayView::paintEvent(QPaintEvent *)
{
    QPainter p(this);
    p.fillRect(rect(), Qt::black);
    QRect target = rect();
    if (!m_image.isNull()) {
        const QSize s = m_image.size().scaled(size(), Qt::KeepAspectRatio);
        target = QRect(QPoint((width() - s.width()) / 2, (height() - s.height()) / 2), s);
        p.setRenderHint(QPainter::SmoothPixmapTransform);
        p.drawImage(target, m_image);
    } else {
        p.setPen(QColor(0xff, 0x6b, 0x60));
        QFont f = font();
        f.setPixelSize(28);
        p.setFont(f);
        p.drawText(rect(), Qt::AlignCenter, tr("NO PICTURE for this frame"));
    }
    paintReviewOverlay(p, target, m_lines, m_state);
}

// ─── ReplayTimeline ──────────────────────────────────────────────────────────

ReplayTimeline::ReplayTimeline(QWidget *parent) : QWidget(parent)
{
    setObjectName(QStringLiteral("replayTimeline"));
    setMouseTracking(true);
    setMinimumHeight(96);
}

void ReplayTimeline::setSession(std::int64_t frames, const std::vector<drivers::ReplayMarker> &markers)
{
    m_frames = frames;
    m_markers = markers;
    update();
}

void ReplayTimeline::setPosition(std::int64_t frame)
{
    m_position = frame;
    update();
}

namespace {
constexpr int kLabelWidth = 110; ///< row names left of the bar [px]
}

int ReplayTimeline::xOf(std::int64_t frame) const
{
    const int w = std::max(1, width() - kLabelWidth - 8);
    return kLabelWidth + int(double(frame) / double(std::max<std::int64_t>(1, m_frames - 1)) * w);
}

std::int64_t ReplayTimeline::frameOf(int x) const
{
    const int w = std::max(1, width() - kLabelWidth - 8);
    return std::clamp<std::int64_t>(std::llround(double(x - kLabelWidth) / w * double(std::max<std::int64_t>(1, m_frames - 1))), 0,
                                    std::max<std::int64_t>(0, m_frames - 1));
}

QStringList ReplayTimeline::markersNear(int x) const
{
    QStringList out;
    for (const auto &m : m_markers)
        if (std::abs(xOf(m.frame) - x) <= 3)
            out << QStringLiteral("frame %1 — %2: %3").arg(m.frame).arg(QLatin1String(drivers::toString(m.kind)), m.text);
    return out;
}

void ReplayTimeline::paintEvent(QPaintEvent *)
{
    QPainter p(this);
    p.fillRect(rect(), QColor(0x10, 0x16, 0x1c));
    const int rows = 4;
    const int rowH = std::max(8, (height() - 8) / rows);
    const QString names[rows] = {tr("state"), tr("fault / E-stop"), tr("clutch"), tr("split / gap")};
    QFont f = font();
    f.setPixelSize(std::clamp(rowH - 6, 9, 14));
    p.setFont(f);
    for (int r = 0; r < rows; ++r) {
        p.fillRect(QRect(kLabelWidth, 4 + r * rowH + 1, width() - kLabelWidth - 8, rowH - 2), QColor(0x1c, 0x26, 0x30));
        p.setPen(QColor(0x9e, 0xae, 0xba));
        p.drawText(QRect(4, 4 + r * rowH, kLabelWidth - 10, rowH), Qt::AlignVCenter | Qt::AlignRight, names[r]);
    }
    for (const auto &m : m_markers) {
        const int x = xOf(m.frame);
        const int r = rowOf(m.kind);
        p.fillRect(QRect(x - 1, 4 + r * rowH + 1, m.kind == drivers::MarkerKind::EStop ? 4 : 3, rowH - 2), colorOfMarker(m.kind));
    }
    const int x = xOf(m_position);
    p.setPen(QPen(Qt::white, 2));
    p.drawLine(x, 0, x, height());
}

void ReplayTimeline::mousePressEvent(QMouseEvent *e)
{
    if (e->button() == Qt::LeftButton)
        emit seekRequested(frameOf(int(e->position().x())));
}

void ReplayTimeline::mouseMoveEvent(QMouseEvent *e)
{
    if (e->buttons() & Qt::LeftButton)
        emit seekRequested(frameOf(int(e->position().x())));
}

bool ReplayTimeline::event(QEvent *e)
{
    if (e->type() == QEvent::ToolTip) {
        auto *h = static_cast<QHelpEvent *>(e);
        const QStringList near = markersNear(h->pos().x());
        if (near.isEmpty())
            QToolTip::showText(h->globalPos(), QStringLiteral("frame %1").arg(frameOf(h->pos().x())), this);
        else
            QToolTip::showText(h->globalPos(), near.mid(0, 8).join(QLatin1Char('\n')), this);
        return true;
    }
    return QWidget::event(e);
}

// ─── ReviewWindow ────────────────────────────────────────────────────────────

ReviewWindow::ReviewWindow(std::unique_ptr<drivers::RecordingReader> reader, QStringList eventSearchDirs, QWidget *parent)
    : QWidget(parent), m_reader(std::move(reader)), m_searchDirs(std::move(eventSearchDirs))
{
    setObjectName(QStringLiteral("reviewWindow"));
    setWindowTitle(tr("Session review — %1").arg(m_reader->sessionName()));
    m_rangeTo = std::max<std::int64_t>(0, m_reader->frameCount() - 1);

    auto *layout = new QVBoxLayout(this);
    auto *top = new QHBoxLayout;
    m_view = new ReplayView(this);
    top->addWidget(m_view, 3);

    auto *plots = new QVBoxLayout;
    plots->addWidget(makePlot(tr("Joint position  (q1 °, q2 q3 mm)"), m_posView, m_pos, m_posCursor, m_posX, m_posY), 1);
    plots->addWidget(makePlot(tr("Joint velocity  (q1 °/s, q2 q3 mm/s)"), m_velView, m_vel, m_velCursor, m_velX, m_velY), 1);
    auto *legend = new QLabel(tr("<span style='color:#4fc3f7'>━ q1</span>&nbsp;&nbsp;<span style='color:#ffb74d'>━ q2</span>"
                                 "&nbsp;&nbsp;<span style='color:#81c784'>━ q3</span>"), this);
    plots->addWidget(legend);
    top->addLayout(plots, 2);
    layout->addLayout(top, 1);

    m_timeline = new ReplayTimeline(this);
    layout->addWidget(m_timeline);
    auto *key = new QLabel(tr("<span style='color:#4fc3f7'>state</span> · <span style='color:#ff3b30'>E-stop</span> / "
                              "<span style='color:#ff9500'>fault</span> · <span style='color:#34c759'>clutch on</span> / off · "
                              "<span style='color:#bb86fc'>split</span> / <span style='color:#ffeb3b'>gap</span> — hover for the text"), this);
    layout->addWidget(key);

    auto *bar = new QHBoxLayout;
    auto button = [&](const QString &text, const QString &tip, auto fn) {
        auto *b = new QToolButton(this);
        b->setText(text);
        b->setToolTip(tip);
        b->setMinimumSize(44, 36);
        connect(b, &QToolButton::clicked, this, fn);
        bar->addWidget(b);
        return b;
    };
    button(tr("◀ event"), tr("Previous event (Page Up)"), [this] { previousEvent(); });
    button(QStringLiteral("◀|"), tr("One frame back (Left)"), [this] { step(-1); });
    m_playButton = button(tr("Play ▶"), tr("Play / pause (Space)"), [this] { playing() ? pause() : play(); });
    m_playButton->setMinimumWidth(80);
    button(QStringLiteral("|▶"), tr("One frame on (Right)"), [this] { step(1); });
    button(tr("event ▶"), tr("Next event (Page Down)"), [this] { nextEvent(); });
    m_speedBox = new QComboBox(this);
    for (double s : {0.25, 0.5, 1.0, 2.0, 4.0})
        m_speedBox->addItem(QStringLiteral("%1×").arg(s), s);
    m_speedBox->setCurrentIndex(2);
    connect(m_speedBox, &QComboBox::currentIndexChanged, this, [this](int i) { setSpeed(m_speedBox->itemData(i).toDouble()); });
    bar->addWidget(m_speedBox);
    m_status = new QLabel(this);
    m_status->setObjectName(QStringLiteral("reviewStatus"));
    bar->addWidget(m_status, 1);
    layout->addLayout(bar);
    // The range and the exports on a row of their own: on one row with the transport the window
    // was wider than a 1280×720 screen.
    auto *exports = new QHBoxLayout;
    auto textButton = [&](const QString &text, auto fn) {
        auto *b = new QPushButton(text, this);
        connect(b, &QPushButton::clicked, this, fn);
        exports->addWidget(b);
        return b;
    };
    textButton(tr("Range start"), [this] { setRange(m_position, std::max(m_position, m_rangeTo)); });
    textButton(tr("Range end"), [this] { setRange(std::min(m_rangeFrom, m_position), m_position); });
    m_exportClipButton = textButton(tr("Export clip…"), [this] {
        const QString path = QFileDialog::getSaveFileName(this, tr("Export clip"), m_reader->directory() + QStringLiteral("/clip.mkv"),
                                                          tr("Matroska video (*.mkv)"));
        if (!path.isEmpty())
            startClipExport(path);
    });
    textButton(tr("Export CSV…"), [this] {
        const QString path = QFileDialog::getSaveFileName(this, tr("Export telemetry"), m_reader->directory() + QStringLiteral("/telemetry.csv"),
                                                          tr("CSV (*.csv)"));
        QString error;
        if (!path.isEmpty() && !exportCsv(path, &error))
            QMessageBox::warning(this, tr("Export CSV"), error);
    });
    textButton(tr("Snapshot…"), [this] {
        const QString path = QFileDialog::getSaveFileName(this, tr("Snapshot"), m_reader->directory() + QStringLiteral("/snapshot.png"),
                                                          tr("PNG (*.png)"));
        QString error;
        if (!path.isEmpty() && !saveSnapshot(path, &error))
            QMessageBox::warning(this, tr("Snapshot"), error);
    });
    exports->addStretch(1);
    layout->addLayout(exports);

    m_problems = new QLabel(this);
    m_problems->setObjectName(QStringLiteral("reviewProblems"));
    m_problems->setWordWrap(true);
    m_problems->setStyleSheet(QStringLiteral("color: #ffcc00;"));
    layout->addWidget(m_problems);

    connect(m_timeline, &ReplayTimeline::seekRequested, this, &ReviewWindow::seek);
    m_play.setTimerType(Qt::PreciseTimer);
    connect(&m_play, &QTimer::timeout, this, &ReviewWindow::tick);
    m_timeline->setSession(m_reader->frameCount(), {});
    m_problems->setText(m_reader->problems().join(QLatin1Char('\n')));
    seek(0);

    // Every line of the sidecar, on a thread of its own: the window is usable meanwhile.
    drivers::RecordingReader *r = m_reader.get();
    m_scanThread = std::thread([this, r] {
        auto track = std::make_shared<drivers::TelemetryTrack>(r->scan(&m_cancel));
        if (!m_cancel.load())
            QMetaObject::invokeMethod(this, [this, track] { onScanned(track); }, Qt::QueuedConnection);
    });
}

ReviewWindow::~ReviewWindow()
{
    m_cancel.store(true);
    if (m_scanThread.joinable())
        m_scanThread.join();
    if (m_exportThread.joinable())
        m_exportThread.join(); // a clip half written would be left in its temporary directory
}

QWidget *ReviewWindow::makePlot(const QString &title, QChartView *&view, std::array<QLineSeries *, 3> &series, QLineSeries *&cursor,
                                QValueAxis *&xAxis, QValueAxis *&yAxis)
{
    QChart *chart = makeConsoleChart(title);
    xAxis = new QValueAxis;
    yAxis = new QValueAxis;
    for (QValueAxis *a : {xAxis, yAxis})
        styleConsoleAxis(a);
    xAxis->setTitleText(tr("session time [s]"));
    chart->addAxis(xAxis, Qt::AlignBottom);
    chart->addAxis(yAxis, Qt::AlignLeft);
    const QColor colors[3] = {QColor(0x4f, 0xc3, 0xf7), QColor(0xff, 0xb7, 0x4d), QColor(0x81, 0xc7, 0x84)};
    for (int k = 0; k < 3; ++k) {
        series[std::size_t(k)] = new QLineSeries;
        series[std::size_t(k)]->setPen(QPen(colors[k], 1.5));
        chart->addSeries(series[std::size_t(k)]);
        series[std::size_t(k)]->attachAxis(xAxis);
        series[std::size_t(k)]->attachAxis(yAxis);
    }
    cursor = new QLineSeries;
    cursor->setPen(QPen(Qt::white, 1.5));
    chart->addSeries(cursor);
    cursor->attachAxis(xAxis);
    cursor->attachAxis(yAxis);
    view = new QChartView(chart, this);
    view->setRenderHint(QPainter::Antialiasing);
    view->setMinimumHeight(160);
    return view;
}

void ReviewWindow::onScanned(std::shared_ptr<drivers::TelemetryTrack> track)
{
    if (m_scanThread.joinable())
        m_scanThread.join();
    m_track = std::move(track);
    m_reader->adoptScan(*m_track);
    m_reader->loadEvents({}, m_searchDirs);
    m_markers = m_reader->markers(*m_track);
    m_timeline->setSession(m_reader->frameCount(), m_markers);
    m_problems->setText(m_reader->problems().join(QLatin1Char('\n')));
    buildPlots();
    m_scanned = true;
    showFrame(m_position); // the time axis is now the capture time
    emit scanFinished();
}

bool ReviewWindow::waitForScan(int timeoutMs)
{
    QElapsedTimer t;
    t.start();
    while (!m_scanned && t.elapsed() < timeoutMs)
        QApplication::processEvents(QEventLoop::AllEvents, 20);
    return m_scanned;
}

void ReviewWindow::buildPlots()
{
    const std::size_t n = m_track->captureNs.size();
    // At most ~1500 points per series: every k-th frame (the plot is a session overview).
    const std::size_t stride = std::max<std::size_t>(1, n / 1500);
    double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300}, tMax = 0.0;
    for (int k = 0; k < 3; ++k) {
        QList<QPointF> pos, vel;
        const double scale = k == 0 ? kRadToDeg : 1e3;
        for (std::size_t i = 0; i < n; i += stride) {
            if (m_track->captureNs[i] == 0)
                continue;
            const double t = m_reader->timeOf(std::int64_t(i));
            tMax = std::max(tMax, t);
            const double q = double(m_track->q[k][i]) * scale, qd = double(m_track->qd[k][i]) * scale;
            if (std::isfinite(q)) {
                pos << QPointF(t, q);
                lo[0] = std::min(lo[0], q);
                hi[0] = std::max(hi[0], q);
            }
            if (std::isfinite(qd)) {
                vel << QPointF(t, qd);
                lo[1] = std::min(lo[1], qd);
                hi[1] = std::max(hi[1], qd);
            }
        }
        m_pos[std::size_t(k)]->replace(pos);
        m_vel[std::size_t(k)]->replace(vel);
    }
    QValueAxis *ys[2] = {m_posY, m_velY};
    for (int c = 0; c < 2; ++c) {
        if (lo[c] > hi[c]) {
            lo[c] = -1;
            hi[c] = 1;
        }
        const double margin = std::max(1e-3, (hi[c] - lo[c]) * 0.08);
        ys[c]->setRange(lo[c] - margin, hi[c] + margin);
        ys[c]->applyNiceNumbers(); // round ticks (the time axis keeps the session's span)
    }
    m_posX->setRange(0, std::max(0.1, tMax));
    m_velX->setRange(0, std::max(0.1, tMax));
}

int ReviewWindow::plotPointCount() const
{
    int n = 0;
    for (QLineSeries *s : m_pos)
        n += int(s->count());
    return n;
}

double ReviewWindow::plotCursorS() const
{
    return m_posCursor->count() > 0 ? m_posCursor->at(0).x() : -1.0;
}

QString ReviewWindow::statusText() const
{
    return m_status->text();
}

void ReviewWindow::showFrame(std::int64_t frame)
{
    const std::int64_t frames = m_reader->frameCount();
    if (frames <= 0)
        return;
    frame = std::clamp<std::int64_t>(frame, 0, frames - 1);
    const bool moved = frame != m_position;
    m_position = frame;
    m_image = toImage(m_reader->frame(frame));
    const drivers::SidecarRecord r = m_reader->record(frame);
    const double t = m_reader->timeOf(frame);
    m_view->setFrame(m_image, reviewOverlayLines(r, frame, frames, t), r.state);
    m_timeline->setPosition(frame);
    for (auto [cursor, axis] : {std::pair{m_posCursor, m_posY}, std::pair{m_velCursor, m_velY}})
        cursor->replace(QList<QPointF>{QPointF(t, axis->min()), QPointF(t, axis->max())});
    updateStatus();
    if (moved)
        emit positionChanged(frame);
}

void ReviewWindow::updateStatus()
{
    const double fps = std::max(1.0, m_reader->fps());
    const std::int64_t frames = m_reader->frameCount();
    m_status->setText(tr("frame %1 / %2 · %3 s of %4 s · %5× · range %6–%7%8")
                          .arg(m_position).arg(frames)
                          .arg(m_reader->timeOf(m_position), 0, 'f', 2)
                          .arg(m_reader->timeOf(frames - 1) + 1.0 / fps, 0, 'f', 1)
                          .arg(m_speed).arg(m_rangeFrom).arg(m_rangeTo)
                          .arg(m_scanned ? QString() : tr(" · reading the telemetry…")));
    m_playButton->setText(playing() ? tr("Pause") : tr("Play ▶"));
}

void ReviewWindow::seek(std::int64_t frame)
{
    showFrame(frame);
    if (playing()) {
        m_playStartS = double(m_position) / std::max(1.0, m_reader->fps());
        m_playClock.restart();
    }
}

void ReviewWindow::step(int frames)
{
    pause();
    showFrame(m_position + frames);
}

void ReviewWindow::play()
{
    if (m_position >= m_reader->frameCount() - 1)
        showFrame(0);
    m_playStartS = double(m_position) / std::max(1.0, m_reader->fps());
    m_playClock.start();
    m_play.start(std::max(5, int(1000.0 / std::max(1.0, m_reader->fps()) / m_speed / 2)));
    updateStatus();
}

void ReviewWindow::pause()
{
    m_play.stop();
    updateStatus();
}

void ReviewWindow::tick()
{
    // Frames by the video's own timing, scaled: late ticks skip frames instead of slowing down.
    const double fps = std::max(1.0, m_reader->fps());
    const double s = m_playStartS + m_playClock.elapsed() / 1000.0 * m_speed;
    const std::int64_t target = std::int64_t(s * fps);
    if (target >= m_reader->frameCount()) {
        showFrame(m_reader->frameCount() - 1);
        pause();
        return;
    }
    if (target != m_position)
        showFrame(target);
}

void ReviewWindow::setSpeed(double factor)
{
    factor = std::clamp(factor, 0.25, 4.0);
    if (playing()) {
        m_playStartS = double(m_position) / std::max(1.0, m_reader->fps());
        m_playClock.restart();
    }
    m_speed = factor;
    for (int i = 0; i < m_speedBox->count(); ++i)
        if (std::abs(m_speedBox->itemData(i).toDouble() - factor) < 1e-9 && m_speedBox->currentIndex() != i)
            m_speedBox->setCurrentIndex(i);
    if (playing())
        m_play.setInterval(std::max(5, int(1000.0 / std::max(1.0, m_reader->fps()) / m_speed / 2)));
    updateStatus();
}

bool ReviewWindow::nextEvent()
{
    for (const auto &m : m_markers) {
        if (m.frame > m_position) {
            pause();
            showFrame(m.frame);
            return true;
        }
    }
    return false;
}

bool ReviewWindow::previousEvent()
{
    for (auto it = m_markers.rbegin(); it != m_markers.rend(); ++it) {
        if (it->frame < m_position) {
            pause();
            showFrame(it->frame);
            return true;
        }
    }
    return false;
}

void ReviewWindow::setRange(std::int64_t from, std::int64_t to)
{
    const std::int64_t last = std::max<std::int64_t>(0, m_reader->frameCount() - 1);
    m_rangeFrom = std::clamp<std::int64_t>(from, 0, last);
    m_rangeTo = std::clamp<std::int64_t>(to, m_rangeFrom, last);
    updateStatus();
}

bool ReviewWindow::startClipExport(const QString &videoPath)
{
    if (m_exporting)
        return false;
    if (m_exportThread.joinable())
        m_exportThread.join(); // the last one, finished
    m_exporting = true;
    m_exportClipButton->setEnabled(false);
    const std::int64_t from = m_rangeFrom, to = m_rangeTo;
    m_problems->setText(tr("Exporting frames %1–%2 to %3 …").arg(from).arg(to).arg(videoPath));
    // A reader of its own: the window's reader keeps decoding what is shown (one reader's video
    // position is not to be shared between threads).
    m_exportThread = std::thread([this, source = m_reader->openedPath(), videoPath, from, to] {
        drivers::RecordingReader reader;
        QString error;
        bool reencoded = false;
        const bool ok = reader.open(source, &error) && reader.exportClip(videoPath, from, to, &error, &reencoded);
        const QString message = !ok ? error
                              : reencoded ? tr("Clip written (re-encoded to MJPG: the codec cannot be cut without decoding): %1").arg(videoPath)
                                          : tr("Clip written (re-muxed, not re-encoded): %1").arg(videoPath);
        QMetaObject::invokeMethod(
            this,
            [this, ok, message] {
                m_exporting = false;
                m_exportClipButton->setEnabled(true);
                m_problems->setText(ok ? message : tr("Clip not written: %1").arg(message));
                emit clipExported(ok, message);
            },
            Qt::QueuedConnection);
    });
    return true;
}

bool ReviewWindow::exportCsv(const QString &path, QString *error)
{
    return m_reader->exportCsv(path, m_rangeFrom, m_rangeTo, error);
}

bool ReviewWindow::saveSnapshot(const QString &path, QString *error)
{
    if (m_image.isNull()) {
        if (error)
            *error = tr("no picture at frame %1").arg(m_position);
        return false;
    }
    QImage out = m_image.convertToFormat(QImage::Format_RGB32);
    QPainter p(&out);
    paintReviewOverlay(p, out.rect(), m_view->overlayLines(), m_reader->record(m_position).state);
    p.end();
    if (!out.save(path, "PNG")) {
        if (error)
            *error = tr("cannot write %1").arg(path);
        return false;
    }
    return true;
}

void ReviewWindow::keyPressEvent(QKeyEvent *e)
{
    switch (e->key()) {
    case Qt::Key_Space: playing() ? pause() : play(); return;
    case Qt::Key_Left: step(-1); return;
    case Qt::Key_Right: step(1); return;
    case Qt::Key_PageUp: previousEvent(); return;
    case Qt::Key_PageDown: nextEvent(); return;
    case Qt::Key_Home: seek(0); return;
    case Qt::Key_End: seek(m_reader->frameCount() - 1); return;
    default: QWidget::keyPressEvent(e);
    }
}

} // namespace sc::ui
