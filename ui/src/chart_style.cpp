#include "sc/ui/chart_style.h"

#include <QChart>
#include <QValueAxis>

namespace sc::ui {

QChart *makeConsoleChart(const QString &title)
{
    auto *chart = new QChart;
    chart->setTitle(title);
    chart->legend()->hide();
    chart->setBackgroundBrush(QColor(0x18, 0x22, 0x2b));
    chart->setTitleBrush(QColor(0xee, 0xf3, 0xf7));
    chart->setMargins(QMargins(4, 4, 4, 4));
    chart->setAnimationOptions(QChart::NoAnimation);
    return chart;
}

void styleConsoleAxis(QValueAxis *axis)
{
    axis->setLabelsBrush(QColor(0xcf, 0xd8, 0xdc));
    axis->setTitleBrush(QColor(0xcf, 0xd8, 0xdc));
    axis->setGridLineColor(QColor(0x2c, 0x3a, 0x46));
}

} // namespace sc::ui
