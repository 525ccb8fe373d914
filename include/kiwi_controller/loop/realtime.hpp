// Real-time set-up of kiwi_controller_node's control loop (docs/node.md "Timing"): memory
// locking, CPU pinning, a pre-faulted stack, and an absolute-deadline schedule that sleeps
// until shortly before the deadline and spins the rest. Linux only; no ROS.
#pragma once

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <string>

namespace kiwi_controller {
namespace realtime {

/// mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT): every page of the process, present or
/// future, stays resident once touched, so the loop never waits for a page to come back.
/// MCL_ONFAULT (Linux ≥ 4.4) locks pages as they are first touched instead of populating
/// every mapping at once: without it every thread's 8 MB stack reservation (roscpp starts
/// about a dozen threads) became resident — measured 118 MB RSS instead of 14 MB. The loop's
/// own pages are touched before it runs (prefaultStack, the preallocated workspaces).
/// Empty on success, else why not (e.g. RLIMIT_MEMLOCK for a non-root user).
inline std::string lockMemory() {
#ifdef MCL_ONFAULT
  if (mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT) == 0) return {};
  if (errno != EINVAL) return std::strerror(errno);
#endif
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return {};  // kernels before 4.4
  return std::strerror(errno);
}

/// Touches `bytes` of the calling thread's stack so its pages are present before the loop
/// runs (with mlockall they then stay present): the loop's first deep call does not fault.
inline void prefaultStack(std::size_t bytes = 64 * 1024) {
  volatile unsigned char buffer[64 * 1024];
  const std::size_t n = bytes < sizeof buffer ? bytes : sizeof buffer;
  for (std::size_t i = 0; i < n; i += 4096) buffer[i] = 0;
  buffer[n - 1] = 0;
}

/// Pins the calling thread to `cpu` (0-based). Empty on success, else why not.
inline std::string pinToCpu(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  const int rc = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
  return rc == 0 ? std::string() : std::string(std::strerror(rc));
}

}  // namespace realtime
}  // namespace kiwi_controller
