#include "validation_plot.h"

#include <QFont>
#include <QPainter>
#include <QPainterPath>
#include <QPen>

#include <algorithm>
#include <cmath>

namespace sc::app {
namespace {

constexpr std::array<const char *, 3> kJointNames{"q1", "q2", "q3"};
constexpr std::array<const char *, 3> kQuantityNames{"position", "velocity", "acceleration"};

QString unitOf(int joint, int quantity)
{
    const QString base = joint == 0 ? QStringLiteral("deg") : QStringLiteral("mm");
    switch (quantity) {
    case 0: return base;
    case 1: return base + QStringLiteral("/s");
    default: return base + QStringLiteral("/s²");
    }
}

/// A "nice" tick step (1, 2 or 5 × 10^k) giving about `count` ticks over `span`.
double niceStep(double span, int count)
{
    if (!(span > 0.0) || !std::isfinite(span))
        return 1.0;
    const double raw = span / count;
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    const double norm = raw / mag;
    const double nice = norm < 1.5 ? 1.0 : norm < 3.5 ? 2.0 : norm < 7.5 ? 5.0 : 10.0;
    return nice * mag;
}

QString tickLabel(double v, double step)
{
    const int decimals = step >= 1.0 ? 0 : std::min(6, static_cast<int>(std::ceil(-std::log10(step))));
    if (std::abs(v) < step * 1e-6)
        v = 0.0;
    return QString::number(v, 'f', decimals);
}

void drawCell(QPainter &p, const QRectF &cell, const std::vector<double> &time,
              const std::vector<double> &planned, const std::vector<double> &measured,
              const QString &title, const QString &yLabel, bool showLegend)
{
    const QFontMetricsF fm(p.font());
    const double left = fm.horizontalAdvance(QStringLiteral("-0000.00")) + fm.height() + 12;
    const QRectF plot(cell.left() + left, cell.top() + fm.height() + 8, cell.width() - left - 12,
                      cell.height() - fm.height() * 3 - 18);

    // Ranges over both curves.
    double t0 = time.empty() ? 0.0 : time.front();
    double t1 = time.empty() ? 1.0 : time.back();
    if (!(t1 > t0))
        t1 = t0 + 1.0;
    double y0 = 0.0, y1 = 0.0;
    bool any = false;
    for (const auto *curve : {&planned, &measured}) {
        if (curve->size() != time.size())
            continue;
        for (double v : *curve) {
            if (!std::isfinite(v))
                continue;
            y0 = any ? std::min(y0, v) : v;
            y1 = any ? std::max(y1, v) : v;
            any = true;
        }
    }
    if (!(y1 - y0 > 1e-9)) {
        const double c = (y0 + y1) / 2.0;
        const double h = std::max(1.0, std::abs(c) * 0.1);
        y0 = c - h;
        y1 = c + h;
    }
    const double margin = (y1 - y0) * 0.06;
    y0 -= margin;
    y1 += margin;

    auto mapX = [&](double t) { return plot.left() + (t - t0) / (t1 - t0) * plot.width(); };
    auto mapY = [&](double v) { return plot.bottom() - (v - y0) / (y1 - y0) * plot.height(); };

    // Title.
    p.setPen(Qt::black);
    QFont bold = p.font();
    bold.setBold(true);
    p.save();
    p.setFont(bold);
    p.drawText(QRectF(plot.left(), cell.top(), plot.width(), fm.height() + 6),
               Qt::AlignHCenter | Qt::AlignVCenter, title);
    p.restore();

    // Grid and ticks.
    const double xs = niceStep(t1 - t0, 6);
    const double ys = niceStep(y1 - y0, 5);
    p.setPen(QPen(QColor(225, 225, 225), 1));
    for (double t = std::ceil(t0 / xs) * xs; t <= t1 + 1e-9; t += xs)
        p.drawLine(QPointF(mapX(t), plot.top()), QPointF(mapX(t), plot.bottom()));
    for (double v = std::ceil(y0 / ys) * ys; v <= y1 + 1e-9; v += ys)
        p.drawLine(QPointF(plot.left(), mapY(v)), QPointF(plot.right(), mapY(v)));
    p.setPen(QPen(Qt::black, 1));
    p.drawRect(plot);
    for (double t = std::ceil(t0 / xs) * xs; t <= t1 + 1e-9; t += xs)
        p.drawText(QRectF(mapX(t) - 40, plot.bottom() + 2, 80, fm.height()), Qt::AlignHCenter | Qt::AlignTop,
                   tickLabel(t, xs));
    for (double v = std::ceil(y0 / ys) * ys; v <= y1 + 1e-9; v += ys)
        p.drawText(QRectF(cell.left() + fm.height() + 2, mapY(v) - fm.height() / 2, left - fm.height() - 8,
                          fm.height()),
                   Qt::AlignRight | Qt::AlignVCenter, tickLabel(v, ys));
    p.drawText(QRectF(plot.left(), plot.bottom() + fm.height() + 2, plot.width(), fm.height() + 4),
               Qt::AlignHCenter | Qt::AlignTop, QStringLiteral("time [s]"));
    p.save();
    p.translate(cell.left() + 2, plot.center().y());
    p.rotate(-90);
    p.drawText(QRectF(-plot.height() / 2, 0, plot.height(), fm.height() + 2), Qt::AlignCenter, yLabel);
    p.restore();

    // Curves.
    p.save();
    p.setClipRect(plot);
    p.setRenderHint(QPainter::Antialiasing, true);
    auto path = [&](const std::vector<double> &curve) {
        QPainterPath pp;
        bool started = false;
        for (std::size_t i = 0; i < time.size(); ++i) {
            if (!std::isfinite(curve[i])) {
                started = false;
                continue;
            }
            const QPointF pt(mapX(time[i]), mapY(curve[i]));
            if (started)
                pp.lineTo(pt);
            else
                pp.moveTo(pt);
            started = true;
        }
        return pp;
    };
    const QPen plannedPen(QColor(20, 60, 200), 2.0, Qt::SolidLine);
    QPen measuredPen(QColor(210, 40, 30), 2.2, Qt::DotLine);
    measuredPen.setCapStyle(Qt::RoundCap);
    if (planned.size() == time.size()) {
        p.setPen(plannedPen);
        p.drawPath(path(planned));
    }
    if (measured.size() == time.size()) {
        p.setPen(measuredPen);
        p.drawPath(path(measured));
    }
    p.restore();

    if (showLegend) {
        const double w = fm.horizontalAdvance(QStringLiteral("measured")) + 60;
        const QRectF box(plot.right() - w - 8, plot.top() + 8, w, fm.height() * 2 + 12);
        p.fillRect(box, QColor(255, 255, 255, 230));
        p.setPen(QPen(Qt::gray, 1));
        p.drawRect(box);
        const double y1l = box.top() + 6 + fm.height() / 2, y2l = y1l + fm.height() + 2;
        p.setPen(plannedPen);
        p.drawLine(QPointF(box.left() + 6, y1l), QPointF(box.left() + 40, y1l));
        p.setPen(measuredPen);
        p.drawLine(QPointF(box.left() + 6, y2l), QPointF(box.left() + 40, y2l));
        p.setPen(Qt::black);
        p.drawText(QPointF(box.left() + 46, y1l + fm.ascent() / 2 - 1), QStringLiteral("planned"));
        p.drawText(QPointF(box.left() + 46, y2l + fm.ascent() / 2 - 1), QStringLiteral("measured"));
    }
}

} // namespace

QImage renderValidationPlot(const ValidationSeries &series, QSize size)
{
    QImage image(size, QImage::Format_RGB32);
    image.fill(Qt::white);
    QPainter p(&image);
    p.setRenderHint(QPainter::TextAntialiasing, true);
    QFont font = p.font();
    font.setPixelSize(std::max(10, size.height() / 75));
    p.setFont(font);

    QFont titleFont = font;
    titleFont.setPixelSize(font.pixelSize() * 3 / 2);
    titleFont.setBold(true);
    // First line of the title large and bold, further lines (e.g. A and B) in the body font.
    const QStringList lines = series.title.split(QLatin1Char('\n'));
    const double headH = QFontMetricsF(titleFont).height() + 8;
    const double lineH = QFontMetricsF(font).height() + 2;
    const double titleH = headH + lineH * (lines.size() - 1) + 6;
    p.save();
    p.setFont(titleFont);
    p.drawText(QRectF(0, 4, size.width(), headH), Qt::AlignCenter, lines.value(0));
    p.restore();
    for (int i = 1; i < lines.size(); ++i)
        p.drawText(QRectF(0, 4 + headH + (i - 1) * lineH, size.width(), lineH), Qt::AlignCenter, lines[i]);

    const double cellW = size.width() / 3.0;
    const double cellH = (size.height() - titleH) / 3.0;
    for (int j = 0; j < 3; ++j) {
        for (int k = 0; k < 3; ++k) {
            const QRectF cell(k * cellW + 4, titleH + j * cellH + 2, cellW - 8, cellH - 6);
            const QString title = QStringLiteral("%1 %2").arg(QLatin1String(kJointNames[j]),
                                                              QLatin1String(kQuantityNames[k]));
            const QString yLabel = QStringLiteral("%1 %2 [%3]").arg(QLatin1String(kJointNames[j]),
                                                                   QLatin1String(kQuantityNames[k]),
                                                                   unitOf(j, k));
            drawCell(p, cell, series.time, series.planned[j][k], series.measured[j][k], title, yLabel,
                     j == 0 && k == 0);
        }
    }
    p.end();
    return image;
}

bool saveValidationPlot(const ValidationSeries &series, const QString &path, QString *error, QSize size)
{
    const QImage image = renderValidationPlot(series, size);
    if (!image.save(path, "PNG")) {
        if (error)
            *error = QStringLiteral("cannot write %1").arg(path);
        return false;
    }
    return true;
}

} // namespace sc::app
