// Synthetic endoscope picture. Everything static is rendered once; a frame costs one copy of the
// background plus a few small drawings (instrument, glints, text, index code).
#include "sc/drivers/synthetic_scene.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <stdexcept>

namespace sc::drivers {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kCodeBlocks = SyntheticScene::kIndexBits + 3; // guard 1, guard 0, bits, guard 1

struct CodeGeometry {
    int blockW, blockH, x0, y0;
};

/// The index code: in the bottom-right corner (the overlay uses the other three and the
/// bottom left), one block from the right edge.
CodeGeometry codeGeometry(int width, int height)
{
    const int bw = std::max(6, width / 64);
    const int bh = std::max(8, height / 30);
    return {bw, bh, width - (kCodeBlocks + 1) * bw, height - bh - bh / 2};
}

/// The two text lines above the code: font scale, thickness, line height.
struct TextGeometry {
    double fontScale;
    int thick, lineH;
};

TextGeometry textGeometry(int height)
{
    const double scale = height / 1080.0;
    const double fontScale = std::max(0.35, 1.1 * scale);
    return {fontScale, std::max(1, cvRound(2 * scale)), cvRound(40 * fontScale) + 4};
}

/// Smooth noise in [-1, 1]: random values on a coarse grid, interpolated up.
cv::Mat smoothNoise(cv::RNG &rng, cv::Size size, int cell)
{
    cv::Mat coarse(std::max(2, size.height / cell + 2), std::max(2, size.width / cell + 2), CV_32F);
    rng.fill(coarse, cv::RNG::UNIFORM, -1.0, 1.0);
    cv::Mat fine;
    cv::resize(coarse, fine, size, 0, 0, cv::INTER_CUBIC);
    return fine;
}

} // namespace

SyntheticScene::SyntheticScene(int width, int height)
{
    if (width < 64 || height < 64)
        throw std::invalid_argument("SyntheticScene: size must be at least 64x64 px");
    const cv::Size size(width, height);
    m_centre = {width / 2.0, height / 2.0};
    m_radius = 0.46 * std::min(width, height);

    cv::RNG rng(20261214); // fixed seed: every run shows the same tissue
    // Tissue: a pink-red base modulated by two octaves of smooth noise.
    const cv::Mat n1 = smoothNoise(rng, size, std::max(8, height / 8));
    const cv::Mat n2 = smoothNoise(rng, size, std::max(4, height / 40));
    cv::Mat shade = 1.0 + 0.18 * n1 + 0.07 * n2; // CV_32F
    std::array<cv::Mat, 3> ch;
    ch[0] = shade * 70.0;  // B
    ch[1] = shade * 80.0;  // G
    ch[2] = shade * 190.0; // R
    cv::Mat tissue;
    cv::merge(ch.data(), 3, tissue);

    // Vessels: darker, wandering polylines of decreasing width.
    const double scale = height / 1080.0;
    for (int v = 0; v < 14; ++v) {
        std::vector<cv::Point> pts;
        cv::Point2d p(rng.uniform(0.0, double(width)), rng.uniform(0.0, double(height)));
        double heading = rng.uniform(0.0, 2 * kPi);
        const int segments = 30;
        for (int s = 0; s < segments; ++s) {
            pts.emplace_back(cvRound(p.x), cvRound(p.y));
            heading += rng.gaussian(0.25);
            p += cv::Point2d(std::cos(heading), std::sin(heading)) * (18.0 * scale + 2.0);
        }
        const int thickness = std::max(1, cvRound((v < 4 ? 9.0 : v < 9 ? 5.0 : 2.5) * scale));
        cv::polylines(tissue, pts, false, cv::Scalar(45, 40, 120), thickness, cv::LINE_AA);
    }
    cv::GaussianBlur(tissue, tissue, cv::Size(0, 0), std::max(0.8, 1.5 * scale));

    // Lighting: bright centre, falling off towards the rim; black outside the scope circle.
    cv::Mat light(size, CV_32F);
    m_outside = cv::Mat(size, CV_8U);
    for (int y = 0; y < height; ++y) {
        auto *l = light.ptr<float>(y);
        auto *o = m_outside.ptr<uchar>(y);
        for (int x = 0; x < width; ++x) {
            const double r = std::hypot(x - m_centre.x, y - m_centre.y) / m_radius;
            const double edge = std::clamp((1.0 - r) * m_radius / 3.0, 0.0, 1.0); // anti-aliased rim
            l[x] = float((1.05 - 0.65 * r * r) * edge);
            o[x] = r > 1.0 ? 255 : 0;
        }
    }
    std::array<cv::Mat, 3> lit;
    cv::split(tissue, lit.data());
    for (auto &c : lit)
        c = c.mul(light);
    cv::merge(lit.data(), 3, tissue);
    tissue.convertTo(m_background, CV_8UC3);
}

void SyntheticScene::render(cv::Mat &out, std::int64_t index, double t) const
{
    m_background.copyTo(out);
    const double scale = height() / 1080.0;

    // Specular glints on moist tissue: small bright ellipses drifting with "breathing".
    const double breath = std::sin(2 * kPi * 0.25 * t);
    for (int g = 0; g < 5; ++g) {
        const double a = g * 1.3 + 0.2 * breath;
        const cv::Point c(cvRound(m_centre.x + m_radius * (0.25 + 0.1 * g) * std::cos(a)),
                          cvRound(m_centre.y + m_radius * (0.2 + 0.08 * g) * std::sin(a) + 6 * scale * breath));
        const cv::Size axes(std::max(2, cvRound((14 - g) * scale)), std::max(1, cvRound((6 - g / 2) * scale)));
        cv::ellipse(out, c, axes, g * 35.0, 0, 360, cv::Scalar(225, 230, 250), cv::FILLED, cv::LINE_AA);
    }

    // Instrument: a metallic shaft entering from the lower right, its tip on a Lissajous path,
    // with two jaws opening and closing.
    const cv::Point2d tip = m_centre + cv::Point2d(m_radius * (0.15 + 0.22 * std::sin(2 * kPi * 0.11 * t)),
                                                   m_radius * (0.10 + 0.18 * std::sin(2 * kPi * 0.07 * t + 1.0)));
    const cv::Point2d entry = m_centre + cv::Point2d(m_radius * 1.15, m_radius * 0.85);
    cv::Point2d axis = tip - entry;
    axis *= 1.0 / std::max(1e-9, std::hypot(axis.x, axis.y));
    const cv::Point2d normal(-axis.y, axis.x);
    const double halfWidth = 34.0 * scale + 2.0;
    const cv::Point shaft[4] = {entry + normal * halfWidth * 1.4, entry - normal * halfWidth * 1.4,
                                tip - normal * halfWidth, tip + normal * halfWidth};
    cv::fillConvexPoly(out, shaft, 4, cv::Scalar(150, 150, 145), cv::LINE_AA);
    cv::line(out, entry + normal * halfWidth * 0.5, tip + normal * halfWidth * 0.4, cv::Scalar(215, 215, 210),
             std::max(1, cvRound(6 * scale)), cv::LINE_AA); // highlight along the shaft
    const double open = 0.35 + 0.3 * std::sin(2 * kPi * 0.5 * t);
    const double jawLength = 70.0 * scale + 4.0;
    for (const double side : {1.0, -1.0}) {
        const double ang = side * open;
        const cv::Point2d dir(axis.x * std::cos(ang) - axis.y * std::sin(ang),
                              axis.x * std::sin(ang) + axis.y * std::cos(ang));
        const cv::Point2d n(-dir.y, dir.x);
        const cv::Point jaw[3] = {tip + normal * side * halfWidth * 0.8, tip + dir * jawLength,
                                  tip + n * side * halfWidth * 0.3};
        cv::fillConvexPoly(out, jaw, 3, cv::Scalar(110, 110, 108), cv::LINE_AA);
    }
    // Keep the scope's black rim: restore what the shaft painted outside the circle.
    cv::Rect box = cv::boundingRect(std::vector<cv::Point>(shaft, shaft + 4)) & cv::Rect(0, 0, width(), height());
    if (box.area() > 0)
        m_background(box).copyTo(out(box), m_outside(box));

    // Burnt-in frame number, stream time and wall-clock time.
    const auto now = std::chrono::system_clock::now();
    const std::time_t tt = std::chrono::system_clock::to_time_t(now);
    const int ms = int(std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000);
    std::tm local{};
    localtime_r(&tt, &local);
    char line1[64];
    char line2[64];
    std::snprintf(line1, sizeof line1, "#%06lld  t=%.3f s", static_cast<long long>(index), t);
    std::snprintf(line2, sizeof line2, "%02d:%02d:%02d.%03d SYNTHETIC", local.tm_hour, local.tm_min, local.tm_sec, ms);
    // Right-aligned above the index code, in the bottom-right corner.
    const TextGeometry tg = textGeometry(height());
    const CodeGeometry cg = codeGeometry(width(), height());
    int y = cg.y0 - cg.blockH / 2 - 2 * tg.lineH - tg.lineH / 4;
    for (const char *line : {line1, line2}) {
        int baseline = 0;
        const cv::Size size = cv::getTextSize(line, cv::FONT_HERSHEY_SIMPLEX, tg.fontScale, tg.thick, &baseline);
        cv::putText(out, line, cv::Point(width() - cg.blockW - size.width, y + tg.lineH - baseline), cv::FONT_HERSHEY_SIMPLEX,
                    tg.fontScale, line == line1 ? cv::Scalar(255, 255, 255) : cv::Scalar(200, 255, 255), tg.thick, cv::LINE_AA);
        y += tg.lineH;
    }

    // Index code: white guard, black guard, kIndexBits bits MSB first, white guard.
    const CodeGeometry g = codeGeometry(width(), height());
    cv::rectangle(out, cv::Rect(g.x0 - g.blockW / 2, g.y0 - g.blockH / 2, (kCodeBlocks + 1) * g.blockW, 2 * g.blockH),
                  cv::Scalar(0, 0, 0), cv::FILLED);
    const std::uint64_t code = static_cast<std::uint64_t>(index) & ((1ULL << kIndexBits) - 1);
    for (int b = 0; b < kCodeBlocks; ++b) {
        bool on;
        if (b == 0 || b == kCodeBlocks - 1)
            on = true;
        else if (b == 1)
            on = false;
        else
            on = (code >> (kIndexBits - 1 - (b - 2))) & 1U;
        if (on)
            cv::rectangle(out, cv::Rect(g.x0 + b * g.blockW, g.y0, g.blockW, g.blockH), cv::Scalar(255, 255, 255),
                          cv::FILLED);
    }
}

cv::Rect SyntheticScene::markingsRect(int width, int height)
{
    const CodeGeometry cg = codeGeometry(width, height);
    const TextGeometry tg = textGeometry(height);
    // As wide as the code or the longer text line ("#000000  t=00000.000 s"), whichever is wider.
    int baseline = 0;
    const int textW = cv::getTextSize("#000000  t=00000.000 s", cv::FONT_HERSHEY_SIMPLEX, tg.fontScale, tg.thick, &baseline).width;
    const int right = width - cg.blockW / 2 + 1;
    const int left = std::min(cg.x0 - cg.blockW / 2, width - cg.blockW - textW);
    const int top = cg.y0 - cg.blockH / 2 - 2 * tg.lineH - tg.lineH / 4;
    const int bottom = cg.y0 - cg.blockH / 2 + 2 * cg.blockH;
    return cv::Rect(left, top, right - left, bottom - top);
}

std::optional<std::int64_t> SyntheticScene::decodeFrameIndex(const cv::Mat &frame)
{
    if (frame.empty() || frame.depth() != CV_8U || frame.cols < 64 || frame.rows < 64)
        return std::nullopt;
    const CodeGeometry g = codeGeometry(frame.cols, frame.rows);
    if (g.x0 + kCodeBlocks * g.blockW > frame.cols)
        return std::nullopt;
    auto bit = [&](int b) {
        const cv::Rect probe(g.x0 + b * g.blockW + g.blockW / 4, g.y0 + g.blockH / 4, std::max(1, g.blockW / 2),
                             std::max(1, g.blockH / 2));
        const cv::Scalar m = cv::mean(frame(probe));
        double sum = 0.0;
        for (int c = 0; c < frame.channels(); ++c)
            sum += m[c];
        return sum / frame.channels() > 128.0;
    };
    if (!bit(0) || bit(1) || !bit(kCodeBlocks - 1))
        return std::nullopt;
    std::int64_t value = 0;
    for (int b = 0; b < kIndexBits; ++b)
        value = (value << 1) | (bit(b + 2) ? 1 : 0);
    return value;
}

} // namespace sc::drivers
