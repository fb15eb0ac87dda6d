#include "sc/drivers/realtime.h"

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

namespace sc::drivers {

namespace {

std::atomic<int> g_lockState{0}; // 0 not tried, 1 locked, -errno failed

} // namespace

std::string RealtimeResult::describe() const
{
    std::string s = scheduling ? "loop thread: SCHED_FIFO priority " + std::to_string(priority)
                               : "loop thread: normal scheduling (SCHED_FIFO not permitted: " + schedulingError + ")";
    s += memoryLocked ? ", memory locked" : ", memory not locked (" + lockError + ")";
    return s;
}

RealtimeResult makeThreadRealtime(int priority)
{
    RealtimeResult r;
    r.priority = priority;
    if (const char *off = std::getenv("SURGEON_NO_REALTIME"); off && *off && *off != '0') {
        r.schedulingError = r.lockError = "SURGEON_NO_REALTIME set";
        return r;
    }
    sched_param p{};
    p.sched_priority = priority;
    if (const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p); e == 0)
        r.scheduling = true;
    else
        r.schedulingError = std::strerror(e);

    int state = g_lockState.load();
    if (state == 0) {
        // MCL_ONFAULT: lock pages as they are touched, without populating every mapping now.
        const int rc = mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT);
        state = rc == 0 ? 1 : -errno;
        g_lockState.store(state);
    }
    r.memoryLocked = state == 1;
    if (!r.memoryLocked)
        r.lockError = std::strerror(-state);
    return r;
}

} // namespace sc::drivers
