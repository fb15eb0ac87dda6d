#pragma once
// Private to CameraSource: one Grabber per kind of source, all driven by the same capture loop.

#include "sc/drivers/camera_source.h"
#include "sc/drivers/synthetic_scene.h"

#include <opencv2/videoio.hpp>

#include <memory>
#include <optional>
#include <string>

namespace sc::drivers::detail {

enum class ReadStatus { Frame, EndOfStream, Failed };

class Grabber {
public:
    virtual ~Grabber() = default;
    /// Opens the source; on failure fills \a error.
    virtual bool open(std::string &error) = 0;
    /// Reads the next frame into \a frame (reusing its buffer when the size fits).
    virtual ReadStatus read(cv::Mat &frame, std::string &error) = 0;
    virtual void close() = 0;
    /// True when read() itself waits for the next frame (live devices); otherwise the capture
    /// loop paces reads to nominalFps().
    virtual bool live() const = 0;
    /// Frames per second to pace at when !live() [1/s].
    virtual double nominalFps() const = 0;
};

/// Shared with the synthetic grabber: the test API and the stop flag, all steady_clock in ns.
struct SyntheticControl {
    const std::atomic<std::int64_t> *lossUntilNs;
    const std::atomic<std::int64_t> *stallUntilNs;
    const std::atomic<bool> *stopRequested;
};

std::unique_ptr<Grabber> makeGrabber(CameraSource::Kind kind, const CameraSettings &settings,
                                     SyntheticControl control);

} // namespace sc::drivers::detail
