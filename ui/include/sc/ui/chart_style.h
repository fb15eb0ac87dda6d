#pragma once
/// \file chart_style.h
/// The console's look for Qt Charts (dark background, light text, quiet grid), shared by the
/// technician's joint plots and the review window's plots.

#include <QString>

class QChart;
class QValueAxis;

namespace sc::ui {

/// A chart titled \a title in the console's colours, no legend, no animation, small margins.
QChart *makeConsoleChart(const QString &title);
/// An axis in the console's colours (labels, title, grid).
void styleConsoleAxis(QValueAxis *axis);

} // namespace sc::ui
