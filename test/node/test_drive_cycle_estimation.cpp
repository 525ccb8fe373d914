// DriveCycle's estimator side without ROS: IMU samples and friction settings from other
// threads, taken between two cycles; the snapshot's estimator status; no IMU = today's limits.
#include "kiwi_controller/can/in_process_bus.h"
#include "kiwi_controller/node/drive_cycle.hpp"
#include "support/amplifier_rig.hpp"

#include <gtest/gtest.h>

#include <thread>

using namespace kiwi_controller;

namespace {

struct CycleRig {
  can::InProcessBus bus;
  std::unique_ptr<can::Transport> master_end = bus.connect();
  std::unique_ptr<can::Transport> amplifiers_end = bus.connect();
  std::unique_ptr<sim::AmplifierBank> rig = kiwi_test::rigAmplifiers(*amplifiers_end);
  RobotModel model;
  std::unique_ptr<node::DriveCycle> cycle;
  double now_s = 0.0;
  std::uint64_t cycles = 0;

  CycleRig() {
    const RobotModelResult built = buildRobotModel(kiwi_test::rigRobotParams());
    EXPECT_TRUE(built.ok()) << built.error;
    model = built.model;
    master::DriveControllerConfig drive;
    drive.control_rate_hz = 100.0;
    cycle = std::make_unique<node::DriveCycle>(model, kiwi_test::rigMasterConfig(), drive, *master_end);
  }
  void step() {
    loop::CycleTiming timing;
    cycle->cycle(now_s, timing);
    cycle->afterCycle(++cycles);
    rig->step(10);
    now_s += 0.01;
  }
  node::NodeSnapshot snapshot() const {
    node::NodeSnapshot s;
    cycle->snapshots().read(s);
    return s;
  }
};

estimation::ImuSample still(double stamp_s) {
  estimation::ImuSample s;
  s.stamp_s = stamp_s;
  s.specific_force_mps2 = {0.0, 0.0, 9.81};
  return s;
}

TEST(DriveCycleEstimation, WithoutAnImuTheLimitsUseTheConfiguredFriction) {
  CycleRig r;
  for (int k = 0; k < 30; ++k) r.step();
  const node::NodeSnapshot s = r.snapshot();
  ASSERT_TRUE(s.valid);
  EXPECT_EQ(s.estimator.imu, estimation::ImuState::kNone);
  EXPECT_FALSE(s.estimator.slip_detected);
  EXPECT_DOUBLE_EQ(s.estimator.friction_in_use, r.model.params.friction_coefficient);
  EXPECT_DOUBLE_EQ(s.result.friction_in_use, r.model.params.friction_coefficient);
  EXPECT_EQ(&r.cycle->controller().limitModel(), &r.model);  // the model itself: today's numbers
}

TEST(DriveCycleEstimation, SettingsFromAnotherThreadApplyBetweenTwoCycles) {
  CycleRig r;
  r.step();
  estimation::FrictionSettings bad = estimation::frictionSettingsFrom(r.model.params);
  bad.friction_safety = 0.0;
  EXPECT_FALSE(r.cycle->setFrictionSettings(bad));
  estimation::FrictionSettings next = estimation::frictionSettingsFrom(r.model.params, true, 0.05);
  next.friction_coefficient = 0.2;
  next.friction_safety = 0.5;
  bool accepted = false;
  std::thread writer([&] { accepted = r.cycle->setFrictionSettings(next); });
  writer.join();
  EXPECT_TRUE(accepted);
  // Not yet: the last cycle ran before.
  EXPECT_DOUBLE_EQ(r.cycle->controller().result().friction_in_use, r.model.params.friction_coefficient);
  r.step();
  EXPECT_DOUBLE_EQ(r.cycle->controller().result().friction_in_use, 0.2);
  EXPECT_DOUBLE_EQ(r.cycle->controller().result().friction_safety, 0.5);
  EXPECT_DOUBLE_EQ(r.cycle->controller().limitModel().params.usableFriction(), 0.1);
  EXPECT_DOUBLE_EQ(r.cycle->estimator().settings().friction_recovery_rate_per_s, 0.05);
  EXPECT_DOUBLE_EQ(r.snapshot().estimator.friction_configured, 0.2);
  // Estimation off keeps the configured μ.
  next.friction_estimation = false;
  EXPECT_TRUE(r.cycle->setFrictionSettings(next));
  r.step();
  EXPECT_FALSE(r.cycle->estimator().settings().friction_estimation);
  EXPECT_DOUBLE_EQ(r.cycle->controller().result().friction_in_use, 0.2);
}

TEST(DriveCycleEstimation, ImuSamplesFromAnotherThreadAreUsedAndOverflowIsCounted) {
  CycleRig r;
  r.step();
  std::thread producer([&] {
    for (int k = 0; k < 2; ++k) EXPECT_TRUE(r.cycle->pushImuSample(still(k * 0.005)));
  });
  producer.join();
  r.step();
  node::NodeSnapshot s = r.snapshot();
  EXPECT_EQ(s.estimator.imu, estimation::ImuState::kOk);
  EXPECT_EQ(s.estimator.samples_used, 2u);
  EXPECT_EQ(s.estimator.samples_refused, 0u);
  // More than the queue holds between two cycles: the rest is dropped and counted.
  const int n = static_cast<int>(node::DriveCycle::kImuQueueSize) + 6;
  int accepted = 0;
  for (int k = 0; k < n; ++k) accepted += r.cycle->pushImuSample(still(0.01 + k * 0.005)) ? 1 : 0;
  EXPECT_EQ(accepted, static_cast<int>(node::DriveCycle::kImuQueueSize));
  r.step();
  s = r.snapshot();
  EXPECT_EQ(s.estimator.samples_used, 2u + node::DriveCycle::kImuQueueSize);
  EXPECT_EQ(s.estimator.samples_refused, 6u);
  // Then nothing for longer than imu_timeout_s (50 ms): stale, encoder-only.
  for (int k = 0; k < 6; ++k) r.step();
  s = r.snapshot();
  EXPECT_EQ(s.estimator.imu, estimation::ImuState::kStale);
  EXPECT_FALSE(s.estimator.slip_detected);
  EXPECT_DOUBLE_EQ(s.result.friction_in_use, r.model.params.friction_coefficient);
}

}  // namespace
