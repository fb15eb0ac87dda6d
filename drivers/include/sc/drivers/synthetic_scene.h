#pragma once
/// \file synthetic_scene.h
/// A synthetic endoscope picture: tissue in a circular vignette, a moving two-jaw instrument,
/// moving specular glints, the frame number and times burnt in, and a machine-readable frame
/// index code (bottom left) so that tests can check frame-by-frame alignment after a recording.

#include <opencv2/core.hpp>

#include <cstdint>
#include <optional>

namespace sc::drivers {

/// Renders frames of a fixed size. The background (tissue, vessels, lighting, vignette) is
/// rendered once in the constructor; render() copies it and draws only the small moving parts.
/// \note Not thread-safe: one scene per thread. render() allocates nothing once \a out has the
///       right size and type.
class SyntheticScene final {
public:
    /// \param width, height frame size [px], each at least 64.
    /// \throws std::invalid_argument for a smaller size.
    SyntheticScene(int width, int height);

    int width() const { return m_background.cols; }
    int height() const { return m_background.rows; }

    /// Draws frame \a index into \a out (CV_8UC3, BGR; (re)allocated if needed).
    /// \param streamTimeS time of the frame since the stream started [s]; drives the motion.
    void render(cv::Mat &out, std::int64_t index, double streamTimeS) const;

    /// Reads the frame index code drawn by render() back from a frame of the same size (also
    /// after lossy JPEG compression). Returns nothing when no valid code is found.
    static std::optional<std::int64_t> decodeFrameIndex(const cv::Mat &frame);

    /// The corner of a frame of \a width × \a height that render() writes its frame number, time
    /// and index code into: bottom right, where the console's overlay draws nothing.
    static cv::Rect markingsRect(int width, int height);

    /// Number of bits of the index code: indices are drawn modulo 2^kIndexBits.
    static constexpr int kIndexBits = 24;

private:
    cv::Mat m_background;   ///< pre-rendered, CV_8UC3
    cv::Mat m_outside;      ///< CV_8U, 255 outside the endoscope circle
    cv::Point2d m_centre;   ///< [px]
    double m_radius = 0.0;  ///< [px]
};

} // namespace sc::drivers
