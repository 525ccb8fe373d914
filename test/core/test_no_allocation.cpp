// The limiter step must not touch the heap (support/count_allocations.hpp counts the calls).
#include "kiwi_controller/core/limiter.hpp"
#include "support/count_allocations.hpp"
#include "test_robots.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>
#include <functional>
#include <vector>

using namespace kiwi_controller;
using kiwi_test::allocationsDuring;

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
