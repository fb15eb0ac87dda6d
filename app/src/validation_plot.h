#pragma once
/// \file validation_plot.h
/// The validation run's overlay plots, in the manner of the seed paper's Fig. 5/6: one grid cell
/// per joint × (position, velocity, acceleration) against time, planned solid, measured dotted.
/// Rendered with QPainter into a QImage (needs a QGuiApplication for the text; offscreen is fine).

#include <QImage>
#include <QSize>
#include <QString>

#include <array>
#include <vector>

namespace sc::app {

/// One run's curves in display units: q1 in deg, deg/s, deg/s²; q2 and q3 in mm, mm/s, mm/s².
struct ValidationSeries {
    QString title;                 ///< drawn on top; first line large, further lines ('\n') smaller
    std::vector<double> time;      ///< [s], shared by every curve
    /// [joint 0..2][quantity 0 position, 1 velocity, 2 acceleration], each time.size() long.
    std::array<std::array<std::vector<double>, 3>, 3> planned;
    std::array<std::array<std::vector<double>, 3>, 3> measured;
};

/// Draws the 3 × 3 grid. Curves of the wrong length are skipped; an empty series gives the axes
/// and the title only.
QImage renderValidationPlot(const ValidationSeries &series, QSize size = QSize(1800, 1200));

/// Renders and saves as PNG. Returns false with a message in `error` when the file cannot be written.
bool saveValidationPlot(const ValidationSeries &series, const QString &path, QString *error,
                        QSize size = QSize(1800, 1200));

} // namespace sc::app
