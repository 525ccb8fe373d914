// The limiter step must not touch the heap. glibc lets a program replace malloc & co.;
// these count every call made while `g_counting` is set, in this process and its libraries.
#include "kiwi_controller/core/limiter.hpp"
#include "test_robots.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>
#include <functional>
#include <vector>

extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void __libc_free(void*);

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
}  // namespace

extern "C" void* malloc(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) ++g_allocations;
  return __libc_malloc(size);
}
extern "C" void* calloc(std::size_t count, std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) ++g_allocations;
  return __libc_calloc(count, size);
}
extern "C" void* realloc(void* ptr, std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) ++g_allocations;
  return __libc_realloc(ptr, size);
}
extern "C" void free(void* ptr) { __libc_free(ptr); }

using namespace kiwi_controller;

namespace {

long allocationsDuring(const std::function<void()>& work) {
  g_allocations = 0;
  g_counting = true;
  work();
  g_counting = false;
  return g_allocations.load();
}

}  // namespace

TEST(NoAllocation, TheHookSeesAllocations) {
  // The check can fail: a vector's growth is counted.
  const long n = allocationsDuring([] {
    std::vector<double> v(100, 1.0);
    EXPECT_EQ(v.size(), 100u);
  });
  EXPECT_GE(n, 1);
}

TEST(NoAllocation, LimiterStepAllocatesNothing) {
  const RobotModel model = kiwi_test::buildOrDie(kiwi_test::ethonParams());
  LimiterWorkspace workspace(model);
  LimiterOutput out;
  LimiterInput in;
  in.dt_s = 0.001;
  // Scaled path, stop path, and the projection path (cornering too fast).
  const Twist requests[] = {Twist(0.5, 0.2, 0.3), Twist::Zero(), Twist(1.0, 0.0, 1.6)};
  const Twist measured[] = {Twist(0.1, 0.0, 0.0), Twist(0.8, 0.0, 0.0), Twist(1.0, 0.0, 1.6)};
  bool saw_projection = false;
  const long n = allocationsDuring([&] {
    for (int k = 0; k < 3000; ++k) {
      in.requested_twist = requests[k % 3];
      in.measured_twist = measured[k % 3];
      limiterStep(model, in, workspace, out);
      saw_projection |= out.projected;
    }
  });
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(saw_projection);
}
