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

/// Absolute-deadline periodic wait on CLOCK_MONOTONIC. With spin_s > 0 it sleeps until
/// `spin_s` before the deadline and then polls the clock until the deadline: the kernel's
/// wake-up latency (timer slack, a busy core finishing its time slice) is absorbed by the
/// spin instead of making the cycle late, at the price of that much CPU per period
/// (100 µs at 1 kHz = 10 % of one core). A cycle that ends after the next deadline is an
/// overrun; the missed deadlines are skipped, not made up in a burst.
class SpinningSchedule {
 public:
  SpinningSchedule(double period_s, double spin_s)
      : period_ns_(static_cast<std::int64_t>(period_s * 1e9 + 0.5)),
        spin_ns_(static_cast<std::int64_t>(spin_s * 1e9 + 0.5)) {
    clock_gettime(CLOCK_MONOTONIC, &next_);
    add(next_, period_ns_);
  }

  /// Waits for the next deadline; returns it in steady seconds.
  double waitNext() {
    if (spin_ns_ > 0) {
      timespec wake = next_;
      add(wake, -spin_ns_);
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &wake, nullptr) == EINTR) {
      }
      timespec now;
      do {
        clock_gettime(CLOCK_MONOTONIC, &now);
      } while (less(now, next_));
    } else {
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next_, nullptr) == EINTR) {
      }
    }
    const double deadline = static_cast<double>(next_.tv_sec) + 1e-9 * static_cast<double>(next_.tv_nsec);
    add(next_, period_ns_);
    timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    while (less(next_, now)) {
      add(next_, period_ns_);
      overruns_.fetch_add(1, std::memory_order_relaxed);
    }
    return deadline;
  }
  std::uint64_t overruns() const { return overruns_.load(std::memory_order_relaxed); }

 private:
  static void add(timespec& t, std::int64_t ns) {
    std::int64_t total = static_cast<std::int64_t>(t.tv_nsec) + ns;
    std::int64_t sec = total / 1000000000;
    total %= 1000000000;
    if (total < 0) {
      total += 1000000000;
      --sec;
    }
    t.tv_sec += sec;
    t.tv_nsec = static_cast<long>(total);
  }
  static bool less(const timespec& a, const timespec& b) {
    return a.tv_sec < b.tv_sec || (a.tv_sec == b.tv_sec && a.tv_nsec < b.tv_nsec);
  }
  std::int64_t period_ns_;
  std::int64_t spin_ns_;
  timespec next_;
  std::atomic<std::uint64_t> overruns_{0};
};

}  // namespace realtime
}  // namespace kiwi_controller
