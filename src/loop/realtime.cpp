#include "kiwi_controller/loop/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

namespace kiwi_controller {
namespace loop {

std::string lockMemory() {
#ifdef MCL_ONFAULT
  if (mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT) == 0) return {};
  if (errno != EINVAL) return std::strerror(errno);
#endif
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return {};  // kernels before 4.4
  return std::strerror(errno);
}

void prefaultStack(std::size_t bytes) {
  volatile unsigned char buffer[64 * 1024];
  const std::size_t n = bytes < sizeof buffer ? bytes : sizeof buffer;
  if (n == 0) return;
  for (std::size_t i = 0; i < n; i += 4096) buffer[i] = 0;
  buffer[n - 1] = 0;
}

std::string pinToCpu(int cpu) {
  if (cpu < 0 || cpu >= CPU_SETSIZE) return "no CPU " + std::to_string(cpu);
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  const int rc = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
  return rc == 0 ? std::string() : std::string(std::strerror(rc));
}

std::string setFifoPriority(int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  return rc == 0 ? std::string() : std::string(std::strerror(rc));
}

RealtimeStatus enterRealtime(const RealtimeConfig& config) {
  RealtimeStatus status;
  if (config.priority > 0) {
    status.fifo_error = setFifoPriority(config.priority);
    status.sched_fifo = status.fifo_error.empty();
  }
  if (config.cpu >= 0) {
    status.cpu_error = pinToCpu(config.cpu);
    if (status.cpu_error.empty()) status.pinned_cpu = config.cpu;
  }
  // With mlockall these pages then stay present: the loop's deepest calls do not fault.
  prefaultStack();
  return status;
}

}  // namespace loop
}  // namespace kiwi_controller
