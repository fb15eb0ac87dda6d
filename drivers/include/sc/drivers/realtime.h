#pragma once
/// \file realtime.h
/// Real-time scheduling for the threads the robot's timing depends on (the control loop, the PLC
/// link): SCHED_FIFO and locked memory where the process may (root, CAP_SYS_NICE, an rtkit or
/// RLIMIT_RTPRIO grant), normal scheduling where it may not — said once, never an error.

#include <string>

namespace sc::drivers {

/// SCHED_FIFO priorities: the loop above the PLC link, both above everything else of the console.
inline constexpr int kLoopPriority = 40;
inline constexpr int kPlcLinkPriority = 39;
/// The 3D mouse's reader thread: its samples wake the loop (input → wire).
inline constexpr int kInputPriority = 38;
/// The in-process simulated PLC (a device with its own CPU in reality): below the console's two.
inline constexpr int kSimulatedPlcPriority = 30;

struct RealtimeResult {
    bool scheduling = false;   ///< SCHED_FIFO in force on the calling thread
    bool memoryLocked = false; ///< mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT) in force
    int priority = 0;
    std::string schedulingError; ///< why not (strerror), empty when in force
    std::string lockError;
    /// One line for the log: "loop thread: SCHED_FIFO 40, memory locked" or why not.
    std::string describe() const;
};

/// Tries SCHED_FIFO at \a priority for the calling thread and locks the process's memory (once
/// per process). Set SURGEON_NO_REALTIME=1 to skip (debugging under a profiler).
RealtimeResult makeThreadRealtime(int priority);

} // namespace sc::drivers
