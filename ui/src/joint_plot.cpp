#include "sc/ui/joint_plot.h"

#include "sc/ui/chart_style.h"

#include <QChart>
#include <QChartView>
#include <QComboBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineSeries>
#include <QTimer>
#include <QValueAxis>
#include <QVBoxLayout>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace sc::ui {

namespace {
constexpr double kRadToDeg = 180.0 / std::numbers::pi;
/// Display scale of each joint: q1 in degrees, q2/q3 in mm.
double displayScale(int joint) { return joint == 0 ? kRadToDeg : 1000.0; }
QString unit(int joint) { return joint == 0 ? QStringLiteral("deg") : QStringLiteral("mm"); }
} // namespace

JointPlot::JointPlot(QWidget *parent, double windowS, double rateHz)
    : QWidget(parent), m_windowS(std::max(1.0, windowS)), m_minDtS(1.0 / std::clamp(rateHz, 1.0, 60.0))
{
    setObjectName(QStringLiteral("jointPlot"));
    // Room for the whole window at the top rate plus a margin: never grows after this.
    m_ring.resize(static_cast<std::size_t>(std::ceil(m_windowS / m_minDtS)) + 4);

    auto *layout = new QVBoxLayout(this);
    layout->setContentsMargins(0, 0, 0, 0);
    auto *top = new QHBoxLayout;
    auto *label = new QLabel(tr("&Joint:"), this);
    m_selector = new QComboBox(this);
    m_selector->setObjectName(QStringLiteral("jointSelector"));
    m_selector->addItems({tr("q1 rotation (deg)"), tr("q2 arc (mm)"), tr("q3 insertion (mm)")});
    label->setBuddy(m_selector);
    top->addWidget(label);
    top->addWidget(m_selector);
    auto *legend = new QLabel(tr("<span style='color:#4fc3f7'>━ planned (PLC setpoint)</span>&nbsp;&nbsp;"
                                 "<span style='color:#ffb74d'>━ measured</span>"), this);
    top->addWidget(legend);
    top->addStretch();
    layout->addLayout(top);

    m_charts[0] = makeChart(tr("Position"));
    m_charts[1] = makeChart(tr("Velocity"));
    m_charts[2] = makeChart(tr("Acceleration"));
    // The time axis is the same in the three: its title only under the last.
    m_charts[0].x->setTitleVisible(false);
    m_charts[1].x->setTitleVisible(false);
    for (const Chart &c : m_charts)
        layout->addWidget(c.view, 1);
    updateTitles();

    connect(m_selector, &QComboBox::currentIndexChanged, this, &JointPlot::setJoint);

    m_timer = new QTimer(this);
    m_timer->setInterval(100); // redraw at 10 Hz while visible
    connect(m_timer, &QTimer::timeout, this, [this] {
        if (m_dirty)
            refresh();
    });
}

JointPlot::Chart JointPlot::makeChart(const QString &title)
{
    Chart c;
    QChart *chart = makeConsoleChart(title);
    QFont titleFont = font();
    titleFont.setPointSize(10);
    titleFont.setBold(true);
    chart->setTitleFont(titleFont);

    c.planned = new QLineSeries;
    c.measured = new QLineSeries;
    c.planned->setPen(QPen(QColor(0x4f, 0xc3, 0xf7), 2));
    c.measured->setPen(QPen(QColor(0xff, 0xb7, 0x4d), 2));
    chart->addSeries(c.planned);
    chart->addSeries(c.measured);

    QFont axisFont = font();
    axisFont.setPointSize(9);
    c.x = new QValueAxis;
    c.y = new QValueAxis;
    for (QValueAxis *a : {c.x, c.y}) {
        styleConsoleAxis(a);
        a->setLabelsFont(axisFont);
        a->setTitleFont(axisFont);
    }
    c.x->setRange(-m_windowS, 0.0);
    c.x->setLabelFormat(QStringLiteral("%.0f"));
    c.x->setTickCount(static_cast<int>(std::lround(m_windowS / 2.0)) + 1);
    c.x->setTitleText(tr("time [s]"));
    c.y->setLabelFormat(QStringLiteral("%.1f"));
    chart->addAxis(c.x, Qt::AlignBottom);
    chart->addAxis(c.y, Qt::AlignLeft);
    for (QLineSeries *s : {c.planned, c.measured}) {
        s->attachAxis(c.x);
        s->attachAxis(c.y);
    }

    c.view = new QChartView(chart, this);
    c.view->setRenderHint(QPainter::Antialiasing);
    c.view->setMinimumHeight(120);
    c.view->setFocusPolicy(Qt::NoFocus);
    return c;
}

void JointPlot::updateTitles()
{
    const QString u = unit(m_joint);
    m_charts[0].y->setTitleText(u);
    m_charts[1].y->setTitleText(u + QStringLiteral("/s"));
    m_charts[2].y->setTitleText(u + QStringLiteral("/s²"));
}

void JointPlot::setJoint(int joint)
{
    joint = std::clamp(joint, 0, 2);
    if (joint == m_joint && m_selector->currentIndex() == joint)
        return;
    m_joint = joint;
    if (m_selector->currentIndex() != joint)
        m_selector->setCurrentIndex(joint);
    updateTitles();
    m_dirty = true;
    if (isVisible())
        refresh();
}

void JointPlot::append(const drivers::ControlSnapshot &s)
{
    const auto when = s.time == std::chrono::steady_clock::time_point{} ? std::chrono::steady_clock::now() : s.time;
    if (!m_haveStart) {
        m_start = when;
        m_haveStart = true;
    }
    const double t = std::chrono::duration<double>(when - m_start).count();
    if (m_count > 0) {
        const Sample &last = m_ring[(m_head + m_ring.size() - 1) % m_ring.size()];
        if (t < last.t) { // the clock restarted (another source): start over
            m_count = 0;
            m_start = when;
        } else if (t - last.t < m_minDtS) {
            return;
        }
    }
    Sample x;
    x.t = m_count == 0 ? 0.0 : t;
    Sample *prev = m_count > 0 ? &m_ring[(m_head + m_ring.size() - 1) % m_ring.size()] : nullptr;
    x.qddValid = prev && x.t > prev->t && x.t - prev->t <= kMaxDerivativeGapS;
    for (int j = 0; j < 3; ++j) {
        x.setQ[j] = s.setpointQ[j];
        x.setQd[j] = s.setpointQd[j];
        x.setQdd[j] = s.setpointQdd[j];
        x.q[j] = s.measuredQ[j];
        x.qd[j] = s.measuredQd[j];
        // The snapshot has no measured acceleration: differentiate the measured velocity, where
        // there is history for it (the first sample and one after a gap have none: not drawn).
        x.qdd[j] = x.qddValid ? (x.qd[j] - prev->qd[j]) / (x.t - prev->t) : 0.0;
    }
    m_ring[m_head] = x;
    m_head = (m_head + 1) % m_ring.size();
    m_count = std::min(m_count + 1, m_ring.size());
    m_dirty = true;
}

int JointPlot::pointCount() const
{
    int n = 0;
    for (const Chart &c : m_charts)
        n += static_cast<int>(c.planned->count() + c.measured->count());
    return n;
}

void JointPlot::refresh()
{
    m_dirty = false;
    if (m_count == 0) {
        for (Chart &c : m_charts) {
            c.planned->clear();
            c.measured->clear();
        }
        return;
    }
    const double scale = displayScale(m_joint);
    const Sample &newest = m_ring[(m_head + m_ring.size() - 1) % m_ring.size()];
    std::array<QList<QPointF>, 3> planned, measured;
    std::array<double, 3> lo, hi;
    lo.fill(1e300);
    hi.fill(-1e300);
    for (std::size_t i = 0; i < m_count; ++i) {
        const Sample &x = m_ring[(m_head + m_ring.size() - m_count + i) % m_ring.size()];
        const double age = x.t - newest.t;
        if (age < -m_windowS)
            continue;
        const std::array<double, 3> p{x.setQ[m_joint], x.setQd[m_joint], x.setQdd[m_joint]};
        const std::array<double, 3> m{x.q[m_joint], x.qd[m_joint], x.qdd[m_joint]};
        for (int k = 0; k < 3; ++k) {
            planned[k].append(QPointF(age, p[k] * scale));
            lo[k] = std::min(lo[k], p[k] * scale);
            hi[k] = std::max(hi[k], p[k] * scale);
            if (k == 2 && !x.qddValid)
                continue; // no derivative without history: neither drawn nor scaled to
            measured[k].append(QPointF(age, m[k] * scale));
            lo[k] = std::min(lo[k], m[k] * scale);
            hi[k] = std::max(hi[k], m[k] * scale);
        }
    }
    for (int k = 0; k < 3; ++k) {
        Chart &c = m_charts[k];
        c.planned->replace(planned[k]);
        c.measured->replace(measured[k]);
        if (!(lo[k] <= hi[k])) {
            lo[k] = -1.0;
            hi[k] = 1.0;
        }
        const double pad = std::max(0.05 * (hi[k] - lo[k]), 0.5);
        c.y->setRange(lo[k] - pad, hi[k] + pad);
    }
}

std::pair<double, double> JointPlot::yRange(int k) const
{
    const QValueAxis *y = m_charts[static_cast<std::size_t>(std::clamp(k, 0, 2))].y;
    return {y->min(), y->max()};
}

void JointPlot::showEvent(QShowEvent *event)
{
    QWidget::showEvent(event);
    refresh();
    m_timer->start();
}

void JointPlot::hideEvent(QHideEvent *event)
{
    m_timer->stop();
    QWidget::hideEvent(event);
}

} // namespace sc::ui
