// No heap allocation per IMU sample or per estimator update, nor per DriveCycle cycle with
// samples queued and friction settings changing.
#include "kiwi_controller/can/in_process_bus.h"
#include "kiwi_controller/estimation/slip_estimator.hpp"
#include "kiwi_controller/node/drive_cycle.hpp"
#include "support/amplifier_rig.hpp"
#include "estimation/imu_synth.hpp"
#include "support/count_allocations.hpp"
#include "support/ethon.hpp"

#include <gtest/gtest.h>

namespace kiwi_test {
namespace {

using namespace kiwi_controller;
using namespace kiwi_controller::estimation;

TEST(EstimationNoAllocation, PerSampleAndPerUpdate) {
  const RobotModel model = ethonModel();
  FrictionSettings fs;
  fs.friction_coefficient = 0.26;
  fs.friction_safety = 0.58;
  fs.friction_recovery_rate_per_s = 0.02;
  SlipEstimator est(model, EstimatorConfig{}, fs);
  ImuRing<64> ring;
  std::mt19937_64 rng(1);
  ImuNoise noise;
  std::vector<ImuSample> samples;
  for (int k = 0; k < 2000; ++k)
    samples.push_back(imuAt(k * 0.005, Twist(0.3, 0.0, 0.2), 0.0, Eigen::Vector2d(0.0, 0.06), Eigen::Vector3d(0.1, 0, 0.2),
                            noise, rng));
  const long n = allocationsDuring([&] {
    for (int k = 0; k < 2000; ++k) {
      ring.push(samples[k]);
      ImuSample s;
      while (ring.pop(s)) est.addSample(s, k * 0.005);
      // A slip in the middle, so every branch runs.
      const Twist enc = k > 800 && k < 900 ? Twist(0.5, 0.0, 0.2) : Twist(0.3, 0.0, 0.2);
      if (k % 2) est.update(k * 0.005, enc, true);
      if (k == 1500) est.setSettings(fs);
    }
  });
  EXPECT_EQ(n, 0);
  EXPECT_GE(est.status().detections, 1u);
  EXPECT_EQ(est.status().samples_used, 2000u);
}

// The loop's side: DriveCycle::cycle draining two IMU samples a cycle, with a friction
// setting taken every 50th, and the controller limiting with the changed friction.
TEST(EstimationNoAllocation, DriveCyclePerCycle) {
  can::InProcessBus bus;
  std::unique_ptr<can::Transport> master_end = bus.connect();
  std::unique_ptr<can::Transport> amplifiers_end = bus.connect();
  std::unique_ptr<sim::AmplifierBank> rig = rigAmplifiers(*amplifiers_end);
  const RobotModel model = buildOrDie(rigRobotParams());
  master::DriveControllerConfig drive;
  node::DriveCycle cycle(model, rigMasterConfig(), drive, *master_end);
  ImuSample s;
  s.specific_force_mps2 = {0.0, 0.0, 9.81};
  FrictionSettings fs = estimation::frictionSettingsFrom(model.params);
  long allocations = 0;
  double now_s = 0.0;
  for (int k = 0; k < 1000; ++k, now_s += 0.01) {
    for (int j = 0; j < 2; ++j) {
      s.stamp_s = now_s + 0.005 * j;
      cycle.pushImuSample(s);
    }
    if (k % 50 == 0) {
      fs.friction_coefficient = 0.2 + 0.001 * (k / 50);
      cycle.setFrictionSettings(fs);
    }
    // 8.5 s standing first (the estimator arms: still_warmup_s, consistent_arm_s), then the
    // last 1.5 s driving: shorter than slip_max_duration_s, so the episode is not discarded.
    if (k >= 850 && k % 50 == 0) cycle.commands().write(Twist(0.3, 0.0, 0.2), now_s);
    loop::CycleTiming timing;
    const long n = allocationsDuring([&] {
      cycle.cycle(now_s, timing);
      cycle.afterCycle(static_cast<std::uint64_t>(k + 1));
    });
    if (k >= 10) allocations += n;  // (the master's first cycles set up its bookkeeping)
    rig->step(10);
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(cycle.estimator().status().samples_used, 2000u);
  EXPECT_EQ(cycle.estimator().status().imu, ImuState::kOk);
  EXPECT_DOUBLE_EQ(cycle.estimator().settings().friction_coefficient, 0.2 + 0.001 * 19);
  // The IMU reads standing still while the wheels turn: they all slip, μ̂ at its floor.
  EXPECT_GE(cycle.estimator().status().detections, 1u);
  EXPECT_DOUBLE_EQ(cycle.controller().result().friction_in_use, EstimatorConfig{}.min_friction);
}

}  // namespace
}  // namespace kiwi_test
