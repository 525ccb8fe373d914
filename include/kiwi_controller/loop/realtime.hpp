// Real-time set-up of the control loop (docs/node.md "Timing"): memory locking, SCHED_FIFO,
// CPU pinning and a pre-faulted stack. Linux only; no ROS.
#pragma once

#include <cstddef>
#include <string>

namespace kiwi_controller {
namespace loop {

/// mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT): every page of the process, present or
/// future, stays resident once touched, so the loop never waits for a page to come back.
/// MCL_ONFAULT (Linux ≥ 4.4) locks pages as they are first touched instead of populating
/// every mapping at once: without it every thread's 8 MB stack reservation (roscpp starts
/// about a dozen threads) became resident — measured 118 MB RSS instead of 14 MB. The loop's
/// own pages are touched before it runs (prefaultStack, the preallocated workspaces).
/// Empty on success, else why not (e.g. RLIMIT_MEMLOCK for a non-root user).
std::string lockMemory();

/// Touches `bytes` (at most 64 kB) of the calling thread's stack so its pages are present
/// before the loop runs (with mlockall they then stay present): the loop's first deep call
/// does not fault.
void prefaultStack(std::size_t bytes = 64 * 1024);

/// Pins the calling thread to `cpu` (0-based). Empty on success, else why not.
std::string pinToCpu(int cpu);

/// SCHED_FIFO at `priority` (1..99) for the calling thread. Empty on success, else why not.
std::string setFifoPriority(int priority);

struct RealtimeConfig {
  int priority = 0;  ///< SCHED_FIFO priority; 0 = normal scheduling
  int cpu = -1;      ///< pin to this CPU; -1 = any
};

/// What took effect, and why not where it did not (for the caller's log).
struct RealtimeStatus {
  bool sched_fifo = false;
  int pinned_cpu = -1;     ///< -1 = not pinned
  std::string fifo_error;  ///< non-empty: SCHED_FIFO was asked for and refused
  std::string cpu_error;   ///< non-empty: pinning was asked for and refused
};

/// For the calling thread, before its loop: SCHED_FIFO and pinning as configured, then the
/// stack pre-faulted. Memory locking is the process's (lockMemory, before the threads start).
RealtimeStatus enterRealtime(const RealtimeConfig& config);

}  // namespace loop
}  // namespace kiwi_controller
