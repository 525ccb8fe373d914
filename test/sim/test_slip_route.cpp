// The slip detector and friction estimate measured on the lockstep stack (the node's loop with
// its estimator, the firmware amplifiers, the plant with sim.friction_regions, the simulated
// ICM-42688-P): the patch route with the estimate on and off, an hour of random driving on a dry
// floor, one wheel's amplifier losing power while turning (docs/estimation.md, *Measured*;
// docs/faults.md). Each prints what it measured.
#include "kiwi_controller/sim/slip_route.hpp"
#include "kiwi_controller/sim/tool_config.hpp"
#include "sim_test_util.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace kc = kiwi_controller;
using kc::Twist;

namespace {

kc::sim::SimParams simParams() {
  kc::FlatConfig flat;
  EXPECT_EQ(kc::loadYamlFlatConfig(std::string(KIWI_SOURCE_DIR) + "/config/sim.yaml", flat), "");
  const kc::sim::SimParamsResult p = kc::sim::parseSimParams(flat);
  EXPECT_TRUE(p.ok()) << p.error;
  kc::sim::SimParams sim = p.params;
  sim.imu.enabled = true;
  return sim;
}

const kc::RobotModel& ethon() {
  static const kc::RobotModel model = kc::sim_test::buildModel(kc::sim_test::ethonParams());
  return model;
}

/// config/tall_offset_robot.yaml: 55 kg, CoG 0.55 m high and 6 cm off-centre, μ 0.45.
const kc::RobotModel& tallRobot() {
  static const kc::RobotModel model = [] {
    kc::RobotModel m;
    kc::sim::SimParams unused;
    EXPECT_EQ(kc::sim::loadRobotAndSim(std::string(KIWI_SOURCE_DIR) + "/config/tall_offset_robot.yaml", "", m, unused),
              "");
    return m;
  }();
  return model;
}

void print(const char* what, const kc::sim::SlipRunResult& r) {
  std::string delays;
  for (double d : r.detection_delays_s) delays += (delays.empty() ? "" : ", ") + std::to_string(d);
  std::printf("%s: slip %.3f s in %d episodes (%d patch entries), %.3f m slipping of %.2f m, detections %d "
              "(false %d, undetected episodes %d), delays [%s] s, mu in use min %.3f end %.3f, recovered %.2f s "
              "after the exit, odometry error %.4f m / %.4f rad (encoder-only %.4f m / %.4f rad), tip-over %d\n",
              what, r.slip_time_s, r.slip_episodes, r.patch_entries, r.slip_distance_m, r.distance_m, r.detections,
              r.false_detections, r.undetected_episodes, delays.c_str(), r.min_friction_in_use,
              r.friction_in_use_at_end, r.recovered_at_s >= 0 ? r.recovered_at_s - r.last_patch_exit_s : -1.0,
              r.odom_error_m, r.odom_yaw_error_rad, r.encoder_error_m, r.encoder_yaw_error_rad, r.tipped_over);
}

}  // namespace

TEST(SlipRoute, TheBoundFollowsFromTheDetectorsTuning) {
  kc::estimation::EstimatorConfig c;
  c.slip_persistence_s = 0.02;
  c.slip_speed_threshold_mps = 0.03;
  c.velocity_gain_per_s = 0.5;
  c.slip_release_s = 0.1;
  // t_fill = −ln(1 − 0.5·0.03/0.1)/0.5 = −2 ln 0.85
  EXPECT_NEAR(kc::sim::slipTimeBoundPerEntry(c, 0.01, 0.005, 0.1), 0.02 - 2.0 * std::log(0.85) + 0.01 + 0.005 + 0.1,
              1e-12);
  EXPECT_TRUE(std::isinf(kc::sim::slipTimeBoundPerEntry(c, 0.01, 0.005, 0.015)));  // creeps below the threshold
  EXPECT_LT(kc::sim::slipTimeBoundPerEntry(c, 0.01, 0.005, 1.0), kc::sim::slipTimeBoundPerEntry(c, 0.01, 0.005, 0.1));
}

// The route across x 1.5..3.0 m at μ 0.12 on `model`: its configured μ and friction_safety
// plan more than the patch gives (Ethon: 0.26 · 0.58 = 0.151; the tall robot with its CoG
// 0.55 m high and off-centre: 0.45 · 0.6 = 0.27), so the turn on the patch asks more than the
// floor gives. Asserted for each robot alike.
void checkPatchRoute(const kc::RobotModel& model, const char* name) {
  const double configured_mu = model.params.friction_coefficient;
  const double usable_mu = configured_mu * model.params.friction_safety;
  ASSERT_GT(usable_mu, 0.12) << name << ": the patch must be worse than what the limiter plans";
  kc::sim::SimParams sim = simParams();
  sim.friction_regions = {kc::sim::patchRegion(0.12)};
  kc::sim::SlipRunConfig config;
  // Held still after the route long enough to recover from the patch's μ at 0.02 /s (12 s on
  // Ethon; 0.33 / 0.02 + 4 = 20.5 s on the tall robot).
  const double hold_s = kc::sim::patchRouteHoldS(configured_mu, 0.12, config.friction_recovery_rate_per_s);
  EXPECT_DOUBLE_EQ(hold_s, std::max(12.0, (configured_mu - 0.12) / 0.02 + 4.0));
  config.route = kc::sim::patchRoute(hold_s);
  const kc::sim::SlipRunResult on = kc::sim::runSlipRoute(model, sim, config);
  ASSERT_EQ(on.error, "");
  config.friction_estimation = false;
  const kc::sim::SlipRunResult off = kc::sim::runSlipRoute(model, sim, config);
  ASSERT_EQ(off.error, "");
  std::printf("%s:\n", name);
  print("estimate on ", on);
  print("estimate off", off);

  // The bound: the detector's delay for the lightest wheel asked for the dry floor's usable μ
  // on μ 0.12 (Ethon: (0.1508 − 0.12) · 98.95 N / 37 kg = 0.082 m/s²), then the limits act.
  const double excess_mps2 = kc::sim::patchExcessAcceleration(model, 0.12);
  EXPECT_NEAR(excess_mps2, (usable_mu - 0.12) * model.static_load_N.minCoeff() / model.params.mass_kg, 1e-12);
  const double bound_s = kc::sim::slipTimeBoundPerEntry(config.estimator, 1.0 / config.drive.control_rate_hz,
                                                        1.0 / sim.imu.rate_hz, excess_mps2);
  std::printf("bound: %.3f s per entry (excess acceleration %.4f m/s^2)\n", bound_s, excess_mps2);
  ASSERT_EQ(on.patch_entries, 1);
  EXPECT_GT(on.slip_time_s, 0.0);  // the route does slip: the measurement measures something
  EXPECT_LE(on.slip_time_s, on.patch_entries * bound_s);
  EXPECT_EQ(on.undetected_episodes, 0);
  EXPECT_EQ(on.false_detections, 0);
  ASSERT_FALSE(on.detection_delays_s.empty());
  EXPECT_LE(on.max_detection_delay_s, bound_s);
  EXPECT_FALSE(on.tipped_over);
  EXPECT_FALSE(off.tipped_over);
  // μ̂ is a lower bound of the patch's μ (the force the wheels transmitted as they slipped),
  // and not far below it: the accelerometer's learnt bias is out of the forces (a turn-on
  // offset of 0.2 m/s² once put μ̂ at 0.174 on the tall robot and 0.075 on Ethon).
  EXPECT_LE(on.min_friction_in_use, 0.12 + 0.01);
  EXPECT_GE(on.min_friction_in_use, 0.12 - 0.03);
  // Without the estimate the same route slips through the patch: more than twice as long.
  EXPECT_DOUBLE_EQ(off.min_friction_in_use, configured_mu);
  EXPECT_GT(off.slip_time_s, 2.0 * on.slip_time_s);
  EXPECT_GT(off.slip_time_s, on.patch_entries * bound_s);
  EXPECT_GT(off.slip_distance_m, 2.0 * on.slip_distance_m);
  // Recovery on the dry floor at 0.02 /s: back to 95 % of the configured μ no later than the
  // recovery from the lowest μ̂ takes (it starts when the slip ends, before the exit).
  ASSERT_GE(on.recovered_at_s, 0.0);
  EXPECT_LE(on.recovered_at_s - on.last_patch_exit_s, (0.95 * configured_mu - on.min_friction_in_use) / 0.02 + 0.05);
  EXPECT_DOUBLE_EQ(on.friction_in_use_at_end, configured_mu);
  // Odometry against the ground truth after the patch, at rest: the IMU term keeps the pose
  // where the wheels slipped. Off (2 s of slip on Ethon) it is the difference: measured 0.018
  // m vs 0.179 m.
  EXPECT_LT(off.odom_error_m, 0.12);
  EXPECT_GT(off.encoder_error_m, 1.5 * off.odom_error_m);
  EXPECT_LE(on.odom_error_m, on.encoder_error_m);
}

TEST(SlipRoute, PatchRouteSlipsLessWithTheEstimateAndRecovers) { checkPatchRoute(ethon(), "Ethon"); }

// The same on config/tall_offset_robot.yaml: 55 kg, CoG 0.55 m high and 6 cm off-centre, μ 0.45.
TEST(SlipRoute, PatchRouteOnATallRobotWithItsCogOffCentre) {
  checkPatchRoute(tallRobot(), "tall_offset_robot");
}

void checkHourOnADryFloor(const kc::RobotModel& model, const char* name) {
  kc::sim::SlipRunConfig config;
  config.route = kc::sim::randomTwists(1, 3600.0, 1.0, 2.0);
  config.record = false;
  const auto wall0 = std::chrono::steady_clock::now();
  const kc::sim::SlipRunResult r = kc::sim::runSlipRoute(model, simParams(), config);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  ASSERT_EQ(r.error, "");
  std::printf("%s: ", name);
  print("an hour on the dry floor", r);
  std::printf("%.0f s simulated in %.1f s wall, %llu IMU samples used, %llu refused\n", r.duration_s, wall_s,
              static_cast<unsigned long long>(r.imu_samples_used), static_cast<unsigned long long>(r.imu_samples_refused));
  EXPECT_GE(r.duration_s, 3600.0);
  EXPECT_GT(r.distance_m, 1000.0);
  EXPECT_EQ(r.slip_time_s, 0.0);  // the floor is uniform and the limits hold: nothing slips
  // Bounded: at most one false detection an hour and 5 s of limits lowered without cause.
  EXPECT_LE(r.false_detections, 1);
  EXPECT_LE(r.lowered_without_cause_s, 5.0);
  EXPECT_EQ(r.imu_samples_refused, 0u);
  EXPECT_GE(r.imu_samples_used, static_cast<std::uint64_t>(200 * 3600));
}

TEST(SlipRoute, AnHourOnADryFloorRaisesNoFalseAlarm) { checkHourOnADryFloor(ethon(), "Ethon"); }

TEST(SlipRoute, AnHourOnADryFloorRaisesNoFalseAlarmOnATallRobot) {
  checkHourOnADryFloor(tallRobot(), "tall_offset_robot");
}

// docs/faults.md, the unpowered wheel: while wheel 1's amplifier is off its encoder is gone and
// the motion that turns only that wheel is invisible to the other two; the IMU's twist carries
// the odometry until every wheel reports again.
TEST(SlipRoute, TheImuKeepsThePoseWhileAWheelIsUnpowered) {
  kc::sim::SlipRunConfig config;
  config.route = {{Twist(0.4, 0.2, 1.2), 2.5}, {Twist::Zero(), 1.0}, {Twist(0.4, 0.2, 1.2), 1.5}, {Twist::Zero(), 4.0}};
  config.fault = "restart wheel=1 off=1.2";
  config.fault_at_s = 2.0;
  config.record = true;
  const kc::sim::SlipRunResult r = kc::sim::runSlipRoute(ethon(), simParams(), config);
  ASSERT_EQ(r.error, "");
  print("wheel 1 unpowered 1.2 s", r);
  int aided = 0;
  for (const auto& s : r.samples) aided += s.odometry_aided;
  std::printf("IMU-carried odometry cycles: %d\n", aided);
  EXPECT_GT(aided, 50);  // the 1.2 s without feedback (less the 5-period feedback timeout)
  EXPECT_LT(r.odom_error_m, 0.03);
  EXPECT_LT(r.odom_yaw_error_rad, 0.03);
  EXPECT_GT(r.encoder_error_m, 3.0 * r.odom_error_m);
  EXPECT_GT(r.encoder_yaw_error_rad, 3.0 * r.odom_yaw_error_rad);
}

// Without sim.imu the estimator has nothing to work with: encoder-only, today's limits.
TEST(SlipRoute, WithoutAnImuTheLimitsAreTodays) {
  kc::sim::SimParams sim = simParams();
  sim.imu.enabled = false;
  sim.friction_regions = {kc::sim::patchRegion(0.12)};
  kc::sim::SlipRunConfig config;
  config.route = kc::sim::patchRoute(1.0);
  const kc::sim::SlipRunResult r = kc::sim::runSlipRoute(ethon(), sim, config);
  ASSERT_EQ(r.error, "");
  EXPECT_EQ(r.imu_samples_used, 0u);
  EXPECT_EQ(r.detections, 0);
  EXPECT_DOUBLE_EQ(r.min_friction_in_use, 0.26);
  EXPECT_GT(r.slip_time_s, 1.0);
  EXPECT_NEAR(r.odom_error_m, r.encoder_error_m, 1e-9);  // the same dead reckoning
  EXPECT_GT(r.encoder_error_m, 0.1);  // the slip it cannot see
}
