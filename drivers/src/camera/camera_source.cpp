#include "sc/drivers/camera_source.h"

#include "grabbers.h"

#include <QDebug>
#include <QRegularExpression>

#include <opencv2/imgproc.hpp>

#include <algorithm>

namespace sc::drivers {

namespace {

using Clock = std::chrono::steady_clock;

std::int64_t toNs(Clock::time_point t)
{
    return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

constexpr std::size_t kPoolSize = 6;

} // namespace

CameraSource::CameraSource(CameraSettings settings, QObject *parent)
    : QObject(parent), m_settings(std::move(settings)), m_kind(classify(m_settings.source))
{
    qRegisterMetaType<sc::drivers::CameraFramePtr>();
    qRegisterMetaType<sc::drivers::CameraSource::State>();
}

CameraSource::~CameraSource()
{
    stop();
}

CameraSource::Kind CameraSource::classify(const QString &source)
{
    const QString s = source.trimmed();
    if (s.compare(QLatin1String("synthetic"), Qt::CaseInsensitive) == 0)
        return Kind::Synthetic;
    if (s.contains(QLatin1Char('!')))
        return Kind::GStreamer;
    static const QRegularExpression device(QStringLiteral("^(\\d+|/dev/video\\d+)$"));
    if (device.match(s).hasMatch())
        return Kind::V4l2;
    static const QRegularExpression url(QStringLiteral("^(rtsps?|https?|udp|tcp|rtmp)://"),
                                        QRegularExpression::CaseInsensitiveOption);
    if (url.match(s).hasMatch())
        return Kind::Network;
    return Kind::File;
}

QString CameraSource::gstreamerPipeline(const QString &pipeline)
{
    const QString p = pipeline.trimmed();
    if (p.contains(QLatin1String("appsink")))
        return p;
    return p + QStringLiteral(" ! videoconvert ! appsink drop=true max-buffers=2");
}

QString CameraSource::stateName(State state)
{
    switch (state) {
    case State::Stopped: return QStringLiteral("stopped");
    case State::Opening: return QStringLiteral("opening");
    case State::Running: return QStringLiteral("running");
    case State::Lost: return QStringLiteral("lost");
    }
    return {};
}

bool CameraSource::start()
{
    if (m_thread.joinable())
        return true;
    m_error.clear();
    if (m_settings.source.trimmed().isEmpty())
        m_error = QStringLiteral("camera.source is empty");
    else if (m_settings.width < 64 || m_settings.height < 64 || m_settings.width > 7680 || m_settings.height > 4320)
        m_error = QStringLiteral("camera size %1x%2 out of range (64x64 .. 7680x4320)")
                      .arg(m_settings.width)
                      .arg(m_settings.height);
    else if (!(m_settings.fps >= 1.0 && m_settings.fps <= 240.0))
        m_error = QStringLiteral("camera fps %1 out of range (1 .. 240)").arg(m_settings.fps);
    if (!m_error.isEmpty()) {
        qWarning().noquote() << "camera:" << m_error;
        return false;
    }
    m_stopRequested = false;
    {
        std::lock_guard lock(m_mutex);
        m_stats = Stats{};
        m_fpsWindow.clear();
        m_latest.reset();
        m_latestTaken = true;
    }
    m_nextIndex = 0;
    setState(State::Opening, {});
    m_thread = std::thread([this] { run(); });
    return true;
}

void CameraSource::stop()
{
    if (!m_thread.joinable())
        return;
    {
        std::lock_guard lock(m_mutex);
        m_stopRequested = true;
    }
    m_wake.notify_all();
    m_thread.join();
    setState(State::Stopped, {});
}

CameraFramePtr CameraSource::takeLatestFrame()
{
    std::lock_guard lock(m_mutex);
    m_notifyPending = false;
    m_consumerSeen = true;
    m_wantDisplay = true;
    if (m_latestTaken)
        return nullptr;
    m_latestTaken = true;
    return m_latest;
}

CameraFramePtr CameraSource::latestFrame() const
{
    std::lock_guard lock(m_mutex);
    return m_latest;
}

CameraSource::Stats CameraSource::stats() const
{
    std::lock_guard lock(m_mutex);
    Stats s = m_stats;
    // The window only moves when frames arrive: a lost or stalled source must not keep its old rate.
    if (s.state != State::Running || (!m_fpsWindow.empty() && Clock::now() - m_fpsWindow.back() > std::chrono::seconds(1)))
        s.measuredFps = 0.0;
    return s;
}

CameraSource::State CameraSource::state() const
{
    std::lock_guard lock(m_mutex);
    return m_stats.state;
}

QString CameraSource::stateReason() const
{
    std::lock_guard lock(m_mutex);
    return m_stats.reason;
}

bool CameraSource::simulateLoss(std::chrono::milliseconds duration)
{
    if (m_kind != Kind::Synthetic)
        return false;
    m_lossUntilNs = toNs(Clock::now() + duration);
    return true;
}

bool CameraSource::simulateStall(std::chrono::milliseconds duration)
{
    if (m_kind != Kind::Synthetic)
        return false;
    m_stallUntilNs = toNs(Clock::now() + duration);
    return true;
}

void CameraSource::setState(State state, const QString &reason)
{
    {
        std::lock_guard lock(m_mutex);
        if (m_stats.state == state && m_stats.reason == reason)
            return;
        m_stats.state = state;
        m_stats.reason = reason;
    }
    if (state != State::Running)
        m_videoClock.pictureGone(); // as the display: NO SIGNAL, not an old frame's age
    if (state == State::Lost)
        qWarning().noquote() << "camera: lost:" << reason;
    emit stateChanged(state, reason);
}

bool CameraSource::sleepUntil(Clock::time_point deadline)
{
    std::unique_lock lock(m_mutex);
    m_wake.wait_until(lock, deadline, [this] { return m_stopRequested.load(); });
    return !m_stopRequested;
}

cv::Mat &CameraSource::acquireBuffer(std::vector<cv::Mat> &pool)
{
    // A buffer only the pool references is free: every consumer has let go of its frame.
    // (A shared buffer must never be handed out: Mat::create() reuses memory of the same size.)
    for (cv::Mat &m : pool) {
        if (!m.u || m.u->refcount == 1)
            return m;
    }
    if (pool.size() < kPoolSize)
        return pool.emplace_back();
    // All busy (a slow consumer holds many frames): hand out a new buffer in place of one busy
    // entry; the consumer keeps its reference alive.
    pool.front() = cv::Mat();
    return pool.front();
}

void CameraSource::publish(cv::Mat &image, Clock::time_point captured)
{
    auto frame = std::make_shared<CameraFrame>();
    if (image.type() == CV_8UC3) {
        frame->image = image;
    } else if (image.channels() == 1) {
        cv::cvtColor(image, frame->image, cv::COLOR_GRAY2BGR);
    } else if (image.channels() == 4) {
        cv::cvtColor(image, frame->image, cv::COLOR_BGRA2BGR);
    } else {
        image.convertTo(frame->image, CV_8U);
    }
    if (m_wantDisplay) {
        cv::Mat &display = acquireBuffer(m_displayPool);
        cv::cvtColor(frame->image, display, cv::COLOR_BGR2BGRA);
        frame->display = display;
    }
    frame->index = m_nextIndex++;
    frame->captureTime = captured;
    CameraFramePtr shared = frame;
    {
        std::lock_guard lock(m_mutex);
        if (m_latest && !m_latestTaken && m_consumerSeen)
            ++m_stats.framesDropped;
        m_latest = shared;
        m_latestTaken = false;
        ++m_stats.framesCaptured;
        m_fpsWindow.push_back(captured);
        while (m_fpsWindow.size() > 2 && captured - m_fpsWindow.front() > std::chrono::seconds(1))
            m_fpsWindow.pop_front();
        const double span = std::chrono::duration<double>(m_fpsWindow.back() - m_fpsWindow.front()).count();
        m_stats.measuredFps = span > 0.0 ? double(m_fpsWindow.size() - 1) / span : 0.0;
    }
    m_videoClock.frameArrived(captured);
    emit frameCaptured(shared);
    if (!m_notifyPending.exchange(true))
        emit frameAvailable();
}

void CameraSource::run()
{
    auto grabber = detail::makeGrabber(m_kind, m_settings, {&m_lossUntilNs, &m_stallUntilNs, &m_stopRequested});
    auto backoff = kInitialBackoff;
    bool everRunning = false;
    while (!m_stopRequested) {
        std::string error;
        if (!grabber->open(error)) {
            setState(State::Lost, QString::fromStdString(error));
            if (!sleepUntil(Clock::now() + backoff))
                break;
            backoff = std::min(backoff * 2, kMaxBackoff);
            continue;
        }
        const auto period = std::chrono::duration_cast<Clock::duration>(
            std::chrono::duration<double>(1.0 / std::max(1.0, grabber->nominalFps())));
        auto next = Clock::now();
        bool gotFrame = false;
        detail::ReadStatus status = detail::ReadStatus::Failed;
        while (!m_stopRequested) {
            if (!grabber->live()) {
                if (!sleepUntil(next))
                    break;
                next += period;
                if (Clock::now() - next > period)
                    next = Clock::now(); // fell behind (loaded machine): do not burst to catch up
            }
            cv::Mat &buffer = acquireBuffer(m_pool);
            status = grabber->read(buffer, error);
            const auto captured = Clock::now();
            if (status != detail::ReadStatus::Frame || buffer.empty()) {
                if (status == detail::ReadStatus::Frame) {
                    status = detail::ReadStatus::Failed;
                    error = "empty frame";
                }
                break;
            }
            publish(buffer, captured);
            if (!gotFrame) {
                gotFrame = true;
                backoff = kInitialBackoff;
                if (everRunning) {
                    std::lock_guard lock(m_mutex);
                    ++m_stats.reconnects;
                }
                everRunning = true;
                setState(State::Running, {});
            }
        }
        grabber->close();
        if (m_stopRequested)
            break;
        if (status == detail::ReadStatus::EndOfStream) {
            // A file at its end: say so, then play it again from the start.
            setState(State::Lost, QStringLiteral("end of stream"));
            if (gotFrame)
                continue;
        } else {
            setState(State::Lost, QString::fromStdString(error));
        }
        if (!sleepUntil(Clock::now() + backoff))
            break;
        backoff = std::min(backoff * 2, kMaxBackoff);
    }
    grabber->close();
}

} // namespace sc::drivers
