#include "grabbers.h"

#include <QByteArray>
#include <QFileInfo>
#include <QtGlobal>

#include <chrono>
#include <thread>

namespace sc::drivers::detail {

namespace {

using Clock = std::chrono::steady_clock;

std::int64_t nowNs()
{
    return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

constexpr int kNetworkOpenTimeoutMs = 5000;
constexpr int kNetworkReadTimeoutMs = 3000;

/// Renders the synthetic endoscope. Frames are paced by the capture loop.
class SyntheticGrabber final : public Grabber {
public:
    SyntheticGrabber(const CameraSettings &s, SyntheticControl c) : m_settings(s), m_control(c) {}

    bool open(std::string &error) override
    {
        if (nowNs() < m_control.lossUntilNs->load()) {
            error = "simulated signal loss";
            return false;
        }
        if (!m_scene)
            m_scene.emplace(m_settings.width, m_settings.height);
        return true;
    }

    ReadStatus read(cv::Mat &frame, std::string &error) override
    {
        // A stall blocks without an error, like a frozen pipeline; stop() still ends it.
        while (nowNs() < m_control.stallUntilNs->load() && !m_control.stopRequested->load())
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        if (nowNs() < m_control.lossUntilNs->load()) {
            error = "simulated signal loss";
            return ReadStatus::Failed;
        }
        m_scene->render(frame, m_index, double(m_index) / m_settings.fps);
        ++m_index;
        return ReadStatus::Frame;
    }

    void close() override {}
    bool live() const override { return false; }
    double nominalFps() const override { return m_settings.fps; }

private:
    CameraSettings m_settings;
    SyntheticControl m_control;
    std::optional<SyntheticScene> m_scene;
    std::int64_t m_index = 0; ///< equals CameraFrame::index: every rendered frame is published
};

/// Everything OpenCV's VideoCapture opens: V4L2 devices, files, network streams, GStreamer.
class OpenCvGrabber final : public Grabber {
public:
    OpenCvGrabber(CameraSource::Kind kind, const CameraSettings &s) : m_kind(kind), m_settings(s) {}

    bool open(std::string &error) override
    {
        const QString src = m_settings.source.trimmed();
        bool ok = false;
        try {
            switch (m_kind) {
            case CameraSource::Kind::V4l2: {
                bool isIndex = false;
                const int index = src.toInt(&isIndex);
                ok = isIndex ? m_cap.open(index, cv::CAP_V4L2) : m_cap.open(src.toStdString(), cv::CAP_V4L2);
                if (ok) {
                    m_cap.set(cv::CAP_PROP_FRAME_WIDTH, m_settings.width);
                    m_cap.set(cv::CAP_PROP_FRAME_HEIGHT, m_settings.height);
                    m_cap.set(cv::CAP_PROP_FPS, m_settings.fps);
                    m_cap.set(cv::CAP_PROP_BUFFERSIZE, 2); // fewer queued buffers, less latency
                }
                break;
            }
            case CameraSource::Kind::File:
                if (!QFileInfo::exists(src)) {
                    error = "file not found: " + src.toStdString();
                    return false;
                }
                ok = m_cap.open(src.toStdString(), cv::CAP_FFMPEG);
                break;
            case CameraSource::Kind::Network:
                // TCP transport: no lost UDP packets, no smeared frames. Read by OpenCV's FFmpeg
                // backend at open time; only set when the user did not choose otherwise.
                if (qEnvironmentVariableIsEmpty("OPENCV_FFMPEG_CAPTURE_OPTIONS"))
                    qputenv("OPENCV_FFMPEG_CAPTURE_OPTIONS", "rtsp_transport;tcp");
                ok = m_cap.open(src.toStdString(), cv::CAP_FFMPEG,
                                {cv::CAP_PROP_OPEN_TIMEOUT_MSEC, kNetworkOpenTimeoutMs, cv::CAP_PROP_READ_TIMEOUT_MSEC,
                                 kNetworkReadTimeoutMs});
                break;
            case CameraSource::Kind::GStreamer:
                ok = m_cap.open(CameraSource::gstreamerPipeline(src).toStdString(), cv::CAP_GSTREAMER);
                break;
            case CameraSource::Kind::Synthetic:
                break;
            }
        } catch (const cv::Exception &e) {
            error = std::string("OpenCV: ") + e.what();
            m_cap.release();
            return false;
        }
        if (!ok || !m_cap.isOpened()) {
            error = "cannot open " + src.toStdString();
            m_cap.release();
            return false;
        }
        m_fileFps = m_cap.get(cv::CAP_PROP_FPS);
        return true;
    }

    ReadStatus read(cv::Mat &frame, std::string &error) override
    {
        bool ok = false;
        try {
            ok = m_cap.read(frame);
        } catch (const cv::Exception &e) {
            error = std::string("OpenCV: ") + e.what();
            return ReadStatus::Failed;
        }
        if (ok && !frame.empty())
            return ReadStatus::Frame;
        if (m_kind == CameraSource::Kind::File)
            return ReadStatus::EndOfStream;
        switch (m_kind) {
        case CameraSource::Kind::V4l2:
            error = "no frame from the device (unplugged?)";
            break;
        case CameraSource::Kind::Network:
            error = "stream dropped or timed out";
            break;
        default:
            error = "no frame (end of stream or pipeline error)";
            break;
        }
        return ReadStatus::Failed;
    }

    void close() override { m_cap.release(); }
    bool live() const override { return m_kind != CameraSource::Kind::File; }
    double nominalFps() const override
    {
        return (m_fileFps > 0.5 && m_fileFps < 500.0) ? m_fileFps : m_settings.fps;
    }

private:
    CameraSource::Kind m_kind;
    CameraSettings m_settings;
    cv::VideoCapture m_cap;
    double m_fileFps = 0.0;
};

} // namespace

std::unique_ptr<Grabber> makeGrabber(CameraSource::Kind kind, const CameraSettings &settings, SyntheticControl control)
{
    if (kind == CameraSource::Kind::Synthetic)
        return std::make_unique<SyntheticGrabber>(settings, control);
    return std::make_unique<OpenCvGrabber>(kind, settings);
}

} // namespace sc::drivers::detail
