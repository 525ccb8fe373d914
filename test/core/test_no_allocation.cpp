// The limiter step and the mass-properties update must not touch the heap (support/count_allocations.hpp counts the calls).
#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/core/mass_properties.hpp"
#include "support/serial_arm.hpp"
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

TEST(NoAllocation, MassPropertiesUpdateAllocatesNothing) {
  // A 10-link arm moving through joint_states, payloads added, the result onto RobotParams'
  // fields: the update the node runs off the loop thread.
  const KinematicTree tree = kiwi_test::serialArm(10);
  ASSERT_EQ(validate(tree), "");
  MassPropertiesWorkspace workspace(tree);
  PayloadSet payloads;
  RigidBody box;
  box.mass_kg = 2.0;
  Eigen::Isometry3d at = Eigen::Isometry3d::Identity();
  at.translation() = Eigen::Vector3d(0.1, 0.0, 0.8);
  ASSERT_EQ(payloads.set("tray", box, at), "");
  std::vector<double> q(10, 0.0);
  const std::vector<std::string> names = tree.joint_names;
  std::vector<double> positions(10, 0.0);
  RigidBody whole, loaded;
  double mass_sum = 0.0;
  const long n = allocationsDuring([&] {
    for (int k = 0; k < 1000; ++k) {
      for (int j = 0; j < 10; ++j) positions[j] = 0.001 * k * (j + 1);
      if (!applyJointStates(tree, names, positions, q).empty()) return;
      if (!computeMassProperties(tree, q, workspace, whole)) return;
      loaded = payloads.addTo(whole);
      mass_sum += loaded.mass_kg;
    }
  });
  EXPECT_EQ(n, 0);
  EXPECT_NEAR(mass_sum, 1000 * 42.0, 1e-6);  // every update ran: 30 + 10 · 1 + 2 kg
}
