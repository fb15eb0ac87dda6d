#pragma once
/// \file joint_plot.h
/// Joint position, velocity and acceleration of one selected joint over the last N seconds,
/// planned (PLC setpoint) and measured together, in three stacked Qt Charts. Samples go into a
/// fixed-size ring buffer (≤ 30 Hz); nothing is repainted while the widget is hidden.

#include "sc/drivers/control_loop.h"

#include <QWidget>

#include <chrono>
#include <utility>
#include <vector>

class QChart;
class QChartView;
class QComboBox;
class QLineSeries;
class QValueAxis;
class QTimer;

namespace sc::ui {

class JointPlot final : public QWidget {
    Q_OBJECT
public:
    /// \a windowS: the time shown [s], \a rateHz: the largest sample rate kept [Hz].
    explicit JointPlot(QWidget *parent = nullptr, double windowS = 10.0, double rateHz = 30.0);

    /// Appends a snapshot (cheap: at most one sample per 1/rateHz, older than the window dropped).
    /// Uses snapshot.time, or the current time when it is not set.
    void append(const drivers::ControlSnapshot &snapshot);

    /// 0 q1, 1 q2, 2 q3.
    void setJoint(int joint);
    int joint() const { return m_joint; }

    double windowS() const { return m_windowS; }
    /// Samples held (bounded by capacity()).
    int sampleCount() const { return static_cast<int>(m_count); }
    int capacity() const { return static_cast<int>(m_ring.size()); }
    /// Points in all series of the charts now (as last drawn).
    int pointCount() const;
    /// Redraws the series from the ring buffer (done by a timer while visible).
    void refresh();

    QComboBox *jointSelector() const { return m_selector; }
    /// The y range of chart \a k (0 position, 1 velocity, 2 acceleration) as last drawn, in the
    /// joint's display unit.
    std::pair<double, double> yRange(int k) const;
    /// Largest time between two samples over which the acceleration is still differentiated.
    static constexpr double kMaxDerivativeGapS = 0.25;

protected:
    void showEvent(QShowEvent *event) override;
    void hideEvent(QHideEvent *event) override;

private:
    struct Sample {
        double t = 0.0; ///< [s] since the first sample
        std::array<double, 3> setQ{}, setQd{}, setQdd{}, q{}, qd{}, qdd{};
        /// The measured acceleration is a derivative of the measured velocity: valid only with a
        /// previous sample close enough in time (not the first one, not across a gap).
        bool qddValid = false;
    };
    struct Chart {
        QChartView *view = nullptr;
        QLineSeries *planned = nullptr;
        QLineSeries *measured = nullptr;
        QValueAxis *x = nullptr;
        QValueAxis *y = nullptr;
    };
    Chart makeChart(const QString &title);
    void updateTitles();

    double m_windowS;
    double m_minDtS;
    std::vector<Sample> m_ring;
    std::size_t m_head = 0;  ///< next slot to write
    std::size_t m_count = 0;
    bool m_haveStart = false;
    std::chrono::steady_clock::time_point m_start{};
    bool m_dirty = false;
    int m_joint = 0;
    QComboBox *m_selector = nullptr;
    std::array<Chart, 3> m_charts{};
    QTimer *m_timer = nullptr;
};

} // namespace sc::ui
