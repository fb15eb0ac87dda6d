#include "thread_heartbeat.h"

#include <QTimer>

#include <algorithm>

namespace sc::app {

ThreadHeartbeat::ThreadHeartbeat(QObject *parent) : QObject(parent), m_timer(new QTimer(this))
{
    m_timer->setTimerType(Qt::PreciseTimer);
    connect(m_timer, &QTimer::timeout, this, [this] { beat(Clock::now()); });
}

ThreadHeartbeat::~ThreadHeartbeat() = default;

void ThreadHeartbeat::start(std::chrono::milliseconds period)
{
    beat(Clock::now());
    m_timer->start(period);
}

void ThreadHeartbeat::stop()
{
    m_timer->stop();
}

bool ThreadHeartbeat::isRunning() const
{
    return m_timer->isActive();
}

std::chrono::milliseconds ThreadHeartbeat::period() const
{
    return m_timer->intervalAsDuration();
}

ThreadHeartbeat::Clock::time_point ThreadHeartbeat::last() const
{
    return m_clock.last();
}

void ThreadHeartbeat::beat(Clock::time_point t)
{
    m_clock.frameArrived(t);
}

std::chrono::milliseconds heartbeatPeriodFor(int staleInputMs)
{
    return std::chrono::milliseconds(std::clamp(staleInputMs / 5, 2, 20));
}

} // namespace sc::app
