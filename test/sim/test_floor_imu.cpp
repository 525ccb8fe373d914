// The floor's friction by region (FrictionMap, the plant's per-wheel μ, sim.friction_regions)
// and the simulated IMU (ImuModel, sim.imu, the imu_* faults of SimulatedRobot).
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/sim/fault_injection.hpp"
#include "kiwi_controller/sim/friction_map.hpp"
#include "kiwi_controller/sim/imu_model.hpp"
#include "kiwi_controller/sim/lockstep_stack.hpp"
#include "kiwi_controller/sim/plant.hpp"
#include "kiwi_controller/sim/sim_params.hpp"
#include "kiwi_controller/sim/simulated_robot.hpp"
#include "sim_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

namespace kiwi_controller {
namespace {

using sim::FrictionMap;
using sim::FrictionRegion;

FrictionRegion square(double x0, double y0, double x1, double y1, double mu) {
  return FrictionRegion{{{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}, mu};
}

ConfigValue scalar(const std::string& text) { return ConfigValue{ConfigValue::Kind::kScalar, text, {}}; }
ConfigValue list(const std::vector<std::string>& items) { return ConfigValue{ConfigValue::Kind::kList, "", items}; }

// ---------------------------------------------------------------- friction map

TEST(FrictionMap, InsideOutsideEdgesAndTheLastListedWins) {
  const std::vector<FrictionRegion> regions = {
      square(0.0, 0.0, 2.0, 1.0, 0.12),
      FrictionRegion{{{1.0, 0.0}, {3.0, 0.0}, {2.0, 1.0}}, 0.5},  // a triangle over the square's right half
  };
  ASSERT_EQ(sim::validateFrictionRegions(regions), "");
  const FrictionMap map(regions, 0.26);
  EXPECT_DOUBLE_EQ(map.muAt({0.5, 0.5}), 0.12);   // square only
  EXPECT_DOUBLE_EQ(map.muAt({2.5, 0.2}), 0.5);    // triangle only
  EXPECT_DOUBLE_EQ(map.muAt({1.9, 0.5}), 0.5);    // both: the last listed
  EXPECT_EQ(map.regionAt({1.9, 0.5}), 1);
  EXPECT_DOUBLE_EQ(map.muAt({-0.1, 0.5}), 0.26);  // outside both
  EXPECT_EQ(map.regionAt({-0.1, 0.5}), -1);
  EXPECT_DOUBLE_EQ(map.muAt({2.9, 0.9}), 0.26);   // in the triangle's bounding box, outside it
  // The boundary belongs to the region; 1e-9 m tolerance, not more.
  EXPECT_DOUBLE_EQ(map.muAt({0.0, 0.5}), 0.12);
  EXPECT_DOUBLE_EQ(map.muAt({0.5, 1.0}), 0.12);
  EXPECT_DOUBLE_EQ(map.muAt({0.0, 0.0}), 0.12);   // a vertex
  EXPECT_DOUBLE_EQ(map.muAt({-1e-10, 0.5}), 0.12);
  EXPECT_DOUBLE_EQ(map.muAt({-1e-6, 0.5}), 0.26);
  EXPECT_DOUBLE_EQ(map.muAt({0.5, 1.0 + 1e-6}), 0.26);
  // A concave polygon (an L): the notch is outside.
  const FrictionMap l({FrictionRegion{{{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}}, 0.3}}, 0.26);
  EXPECT_DOUBLE_EQ(l.muAt({0.5, 1.5}), 0.3);
  EXPECT_DOUBLE_EQ(l.muAt({1.5, 1.5}), 0.26);
  EXPECT_DOUBLE_EQ(l.muAt({1.5, 0.5}), 0.3);
}

TEST(FrictionMap, WheelsTakeTheRegionOfTheirContactPoint) {
  const RobotModel model = sim_test::buildModel(sim_test::ethonParams());
  // Ethon's wheel 1 touches the floor at (0, 0.3) in base_link.
  ASSERT_NEAR(model.params.wheels[0].contact_m.x(), 0.0, 1e-9);
  ASSERT_NEAR(model.params.wheels[0].contact_m.y(), 0.3, 1e-9);
  const FrictionMap map({square(0.9, 0.9, 1.1, 1.1, 0.12)}, 0.26);
  Eigen::Vector3d mu;
  map.wheelFriction(model, Eigen::Vector3d(1.0, 0.7, 0.0), mu);  // wheel 1 at (1.0, 1.0)
  EXPECT_EQ(mu, Eigen::Vector3d(0.12, 0.26, 0.26));
  map.wheelFriction(model, Eigen::Vector3d(1.3, 1.0, M_PI / 2), mu);  // turned: wheel 1 at (1.0, 1.0)
  EXPECT_EQ(mu, Eigen::Vector3d(0.12, 0.26, 0.26));
  map.wheelFriction(model, Eigen::Vector3d(1.0, 1.0, 0.0), mu);  // the centre in, no wheel in
  EXPECT_EQ(mu, Eigen::Vector3d(0.26, 0.26, 0.26));
}

TEST(FrictionMap, ValidationNamesTheRegion) {
  EXPECT_EQ(sim::validateFrictionRegions({square(0, 0, 1, 1, 0.2), FrictionRegion{{{0, 0}, {1, 0}}, 0.2}}),
            "sim.friction_regions[1].polygon: needs >= 3 points (got 2)");
  EXPECT_EQ(sim::validateFrictionRegions({square(0, 0, 1, 1, 0.0)}),
            "sim.friction_regions[0].mu: must be a finite number > 0 (got 0)");
  EXPECT_EQ(sim::validateFrictionRegions({square(0, 0, 1, 1, NAN)}),
            "sim.friction_regions[0].mu: must be a finite number > 0 (got nan)");
  EXPECT_EQ(sim::validateFrictionRegions({FrictionRegion{{{0, 0}, {1, 1}, {1, 0}, {0, 1}}, 0.2}}),
            "sim.friction_regions[0].polygon: has zero area");  // a bow tie: the halves cancel
  EXPECT_EQ(sim::validateFrictionRegions({FrictionRegion{{{0, 0}, {2, 2}, {2, 0}, {0, 1}}, 0.2}}),
            "sim.friction_regions[0].polygon: edges 0 and 2 cross (self-intersecting)");
  EXPECT_EQ(sim::validateFrictionRegions({FrictionRegion{{{0, 0}, {1, 0}, {2, 0}}, 0.2}}),
            "sim.friction_regions[0].polygon: has zero area");
  EXPECT_EQ(sim::validateFrictionRegions({FrictionRegion{{{0, 0}, {1, 0}, {1, 0}, {0, 1}}, 0.2}}),
            "sim.friction_regions[0].polygon: point 1 repeats its neighbour");
  EXPECT_EQ(sim::validateFrictionRegions({FrictionRegion{{{0, 0}, {1, INFINITY}, {0, 1}}, 0.2}}),
            "sim.friction_regions[0].polygon[1]: must be finite");
}

TEST(SimParams, FrictionRegionsAndImuParseAndRefuseWithOneLine) {
  FlatConfig flat;
  flat["sim.friction_regions"] = list({});
  EXPECT_TRUE(sim::parseSimParams(flat).ok());
  flat.clear();
  for (int j = 0; j < 3; ++j) flat["sim.friction_regions.0.polygon." + std::to_string(j)] = list({std::to_string(j % 2), std::to_string(j / 2)});
  flat["sim.friction_regions.0.mu"] = scalar("0.12");
  sim::SimParamsResult ok = sim::parseSimParams(flat);
  ASSERT_TRUE(ok.ok()) << ok.error;
  ASSERT_EQ(ok.params.friction_regions.size(), 1u);
  EXPECT_EQ(ok.params.friction_regions[0].polygon.size(), 3u);
  EXPECT_EQ(ok.params.friction_regions[0].polygon[2], Eigen::Vector2d(0, 1));
  EXPECT_DOUBLE_EQ(ok.params.friction_regions[0].mu, 0.12);

  auto error = [](const FlatConfig& f) { return sim::parseSimParams(f).error; };
  FlatConfig bad = flat;
  bad["sim.friction_regions.1.polygon.0"] = list({"0", "0"});
  bad["sim.friction_regions.1.polygon.1"] = list({"1", "0"});
  bad["sim.friction_regions.1.mu"] = scalar("0.3");
  EXPECT_EQ(error(bad), "sim.friction_regions[1].polygon: needs >= 3 points (got 2)");
  bad = flat;
  bad["sim.friction_regions.0.mu"] = scalar("-1");
  EXPECT_EQ(error(bad), "sim.friction_regions[0].mu: must be a finite number > 0 (got -1)");
  bad = flat;
  bad["sim.friction_regions.0.mu"] = scalar("wet");
  EXPECT_EQ(error(bad), "sim.friction_regions[0].mu: must be a number (got 'wet')");
  bad = flat;
  bad.erase("sim.friction_regions.0.mu");
  EXPECT_EQ(error(bad), "sim.friction_regions[0].mu: missing");
  bad = flat;
  bad["sim.friction_regions.0.polygon.1"] = list({"1", "0", "2"});
  EXPECT_EQ(error(bad), "sim.friction_regions[0].polygon[1]: must be [x, y], two numbers in metres");
  bad = flat;
  bad["sim.friction_regions.0.colour"] = scalar("blue");
  EXPECT_EQ(error(bad), "sim.friction_regions[0]: unknown key 'colour'");
  bad.clear();
  bad["sim.friction_regions.0.mu"] = scalar("0.2");
  EXPECT_EQ(error(bad), "sim.friction_regions[0].polygon: missing");
  bad["sim.friction_regions.0.polygon"] = list({});
  EXPECT_EQ(error(bad), "sim.friction_regions[0].polygon: needs >= 3 points (got 0)");
  bad.clear();
  bad["sim.friction_regions"] = list({"1", "2"});
  EXPECT_EQ(error(bad), "sim.friction_regions: must be a list of {polygon: [[x, y], ...], mu: M}");

  FlatConfig imu;
  imu["sim.imu.enabled"] = scalar("true");
  imu["sim.imu.rate_hz"] = scalar("250");
  imu["sim.imu.mount_xyz"] = list({"0.1", "0.05", "0.15"});
  imu["sim.imu.mount_rpy"] = list({"0", "0", "1.5707963267948966"});
  imu["sim.imu.frame_id"] = scalar("imu");
  imu["sim.imu.publish_tf"] = scalar("false");
  imu["sim.imu.seed"] = scalar("42");
  const sim::SimParamsResult parsed = sim::parseSimParams(imu);
  ASSERT_TRUE(parsed.ok()) << parsed.error;
  EXPECT_TRUE(parsed.params.imu.enabled);
  EXPECT_EQ(parsed.params.imu.rate_hz, 250u);
  EXPECT_EQ(parsed.params.imu.mount_xyz_m, Eigen::Vector3d(0.1, 0.05, 0.15));
  EXPECT_EQ(parsed.params.imu.frame_id, "imu");
  EXPECT_FALSE(parsed.params.imu.publish_tf);
  EXPECT_EQ(parsed.params.imu.seed, 42u);
  FlatConfig bad_imu = imu;
  bad_imu["sim.imu.rate_hz"] = scalar("300");
  EXPECT_EQ(error(bad_imu), "sim.imu.rate_hz: must divide sim.physics_rate_hz (1000; got 300)");
  bad_imu = imu;
  bad_imu["sim.imu.enabled"] = scalar("yes please");
  EXPECT_EQ(error(bad_imu), "sim.imu.enabled: must be true or false (got 'yes please')");
  bad_imu = imu;
  bad_imu["sim.imu.mount_xyz"] = list({"0", "0"});
  EXPECT_EQ(error(bad_imu), "sim.imu.mount_xyz: must be a list [x, y, z] in metres");
  bad_imu = imu;
  bad_imu["sim.imu.accel_noise_density_mps2_sqrt_hz"] = scalar("-1");
  EXPECT_EQ(error(bad_imu), "sim.imu.accel_noise_density_mps2_sqrt_hz: must be a finite number >= 0 (got -1)");
  bad_imu = imu;
  bad_imu["sim.imu.gyro_range"] = scalar("1");
  EXPECT_EQ(error(bad_imu), "sim.imu.gyro_range: unknown key");
  bad_imu = imu;
  bad_imu["sim.imu.frame_id"] = scalar("my imu");
  EXPECT_EQ(error(bad_imu), "sim.imu.frame_id: must be a tf frame name without spaces or '/' (got 'my imu')");

  // config/sim.yaml: no regions, the IMU on with the part's defaults.
  FlatConfig file;
  ASSERT_EQ(loadYamlFlatConfig(std::string(KIWI_SOURCE_DIR) + "/config/sim.yaml", file), "");
  const sim::SimParamsResult from_file = sim::parseSimParams(file);
  ASSERT_TRUE(from_file.ok()) << from_file.error;
  EXPECT_TRUE(from_file.params.friction_regions.empty());
  EXPECT_TRUE(from_file.params.imu.enabled);
  EXPECT_EQ(from_file.params.imu.rate_hz, 200u);
  EXPECT_EQ(from_file.params.imu.frame_id, "imu_link");
  const sim::ImuNoiseParams part;
  EXPECT_NEAR(from_file.params.imu.noise.gyro_noise_density_rad_s_sqrt_hz, part.gyro_noise_density_rad_s_sqrt_hz, 1e-8);
  EXPECT_NEAR(from_file.params.imu.noise.accel_noise_density_mps2_sqrt_hz, part.accel_noise_density_mps2_sqrt_hz, 1e-7);
  EXPECT_NEAR(from_file.params.imu.noise.accel_bias_initial_mps2, part.accel_bias_initial_mps2, 1e-4);
  EXPECT_NEAR(from_file.params.imu.noise.gyro_full_scale_rad_s, part.gyro_full_scale_rad_s, 1e-3);
  EXPECT_NEAR(from_file.params.imu.noise.accel_full_scale_mps2, part.accel_full_scale_mps2, 0.01);
}

// ---------------------------------------------------------------- plant with per-wheel μ

double slipScale(const RobotModel& model, const Eigen::Vector3d& direction, int* wheel) {
  HalfSpaceSet set;
  AccelerationSets sets;
  sets.torque = false;
  sets.tip_over = false;
  const AccelerationRows rows = buildAccelerationSpace(model, Twist::Zero(), model.params.friction_coefficient, sets, set);
  const RayResult ray = castRay(set, direction, rows.slip_begin, rows.slip_end);
  *wheel = set.tag[ray.binding_row].wheel;
  return ray.scale;
}

TEST(SimPlant, AWheelOnTheWetPatchSlipsWhereTheDryFloorHolds) {
  const RobotModel model = sim_test::buildModel(sim_test::ethonParams());
  ASSERT_DOUBLE_EQ(model.params.friction_coefficient, 0.26);
  const sim::PlantParams pp;
  for (double deg : {0.0, 100.0, 210.0}) {
    SCOPED_TRACE(deg);
    const Eigen::Vector3d dir(std::cos(deg * M_PI / 180), std::sin(deg * M_PI / 180), 0.0);
    int wheel = -1;
    const Twist drive = 0.97 * slipScale(model, dir, &wheel) * dir;  // 3 % inside the dry limit
    const Eigen::Vector3d torque = sim_test::torquesFor(model, pp.wheel_inertia_kgm2, Twist::Zero(), drive);

    sim::RigidBodyPlant dry(model, pp);
    dry.step(1e-3, torque);
    for (int i = 0; i < 3; ++i) EXPECT_FALSE(dry.contacts().slipping[i]) << "wheel " << i;
    EXPECT_EQ(dry.contacts().friction_coefficient, Eigen::Vector3d::Constant(0.26));

    sim::RigidBodyPlant wet(model, pp);
    Eigen::Vector3d mu = Eigen::Vector3d::Constant(0.26);
    mu(wheel) = 0.12;
    ASSERT_EQ(wet.setWheelFriction(mu), "");
    wet.step(1e-3, torque);
    EXPECT_TRUE(wet.contacts().slipping[wheel]);
    EXPECT_NEAR(std::abs(wet.contacts().drive_force_N(wheel)), 0.12 * wet.contacts().load_N(wheel), 1e-6);
    EXPECT_EQ(wet.contacts().friction_coefficient, mu);
    // The same wheel on the dry floor transmitted more than the wet floor allows.
    EXPECT_GT(std::abs(dry.contacts().drive_force_N(wheel)), 0.2 * dry.contacts().load_N(wheel));
  }
  sim::RigidBodyPlant plant(model, pp);
  EXPECT_EQ(plant.setWheelFriction(Eigen::Vector3d(0.2, 0.0, 0.2)),
            "plant wheel 2 friction: must be a finite number > 0 (got 0.000000)");
  EXPECT_EQ(plant.wheelFriction(), Eigen::Vector3d::Constant(0.26));
}

TEST(SimPlant, TheYamlsMuSetPerWheelIsBitIdentical) {
  const RobotModel model = sim_test::buildModel(sim_test::ethonParams());
  const sim::PlantParams pp;
  sim::RigidBodyPlant a(model, pp), b(model, pp);
  ASSERT_EQ(b.setWheelFriction(Eigen::Vector3d::Constant(model.params.friction_coefficient)), "");
  const Eigen::Vector3d torque = sim_test::torquesFor(model, pp.wheel_inertia_kgm2, Twist::Zero(), Twist(3.0, 1.0, 2.0));
  for (int k = 0; k < 500; ++k) {
    a.step(1e-3, torque);
    b.step(1e-3, torque);
  }
  EXPECT_TRUE(a.contacts().slipping[0] || a.contacts().slipping[1] || a.contacts().slipping[2]);
  EXPECT_EQ(a.state().pose, b.state().pose);
  EXPECT_EQ(a.state().twist, b.state().twist);
  EXPECT_EQ(a.state().wheel_speed_rad_s, b.state().wheel_speed_rad_s);
}

TEST(SimulatedRobot, EachStepAWheelGetsTheMuOfItsContactPoint) {
  const RobotModel model = sim_test::buildModel(sim_test::ethonParams());
  sim::SimParams params;
  params.friction_regions = {square(-0.1, 0.2, 0.1, 0.4, 0.12)};  // under wheel 1 only
  std::string error;
  auto robot = sim::SimulatedRobot::create(model, params, nullptr, &error);
  ASSERT_TRUE(robot) << error;
  robot->step();
  EXPECT_EQ(robot->plant().contacts().friction_coefficient, Eigen::Vector3d(0.12, 0.26, 0.26));
  sim::PlantState moved = robot->plant().state();
  moved.pose << 5.0, 0.0, 0.0;
  robot->plant().setState(moved);
  robot->step();
  EXPECT_EQ(robot->plant().contacts().friction_coefficient, Eigen::Vector3d::Constant(0.26));
  params.friction_regions = {square(0, 0, 1, 1, -0.5)};
  EXPECT_FALSE(sim::SimulatedRobot::create(model, params, nullptr, &error));
  EXPECT_EQ(error, "sim.friction_regions[0].mu: must be a finite number > 0 (got -0.5)");
}

// ---------------------------------------------------------------- IMU

constexpr double kG = 9.81;

sim::ImuParams imuParams() {
  sim::ImuParams p;
  p.enabled = true;
  return p;
}

struct Stats {
  double mean = 0.0, stddev = 0.0;
};
Stats stats(const std::vector<double>& v) {
  Stats s;
  for (double x : v) s.mean += x;
  s.mean /= v.size();
  for (double x : v) s.stddev += (x - s.mean) * (x - s.mean);
  s.stddev = std::sqrt(s.stddev / (v.size() - 1));
  return s;
}

TEST(ImuModel, AtRestGravityOnUpWithinTheBiasAndTheWhiteNoiseOfTheDatasheet) {
  const sim::ImuParams p = imuParams();
  sim::ImuModel imu(p, 1000, kG);
  const double accel_sigma = p.noise.accel_noise_density_mps2_sqrt_hz * std::sqrt(200.0);
  const double gyro_sigma = p.noise.gyro_noise_density_rad_s_sqrt_hz * std::sqrt(200.0);
  EXPECT_NEAR(imu.accelVariance(), accel_sigma * accel_sigma, 1e-15);
  EXPECT_NEAR(imu.gyroVariance(), gyro_sigma * gyro_sigma, 1e-18);
  std::vector<double> az, noise_az, noise_gz, noise_ax;
  std::int64_t t = 0;
  int samples = 0;
  while (samples < 10000) {
    const Eigen::Vector3d gyro_bias = imu.gyroBias(), accel_bias = imu.accelBias();
    t += 1000000;
    if (!imu.addStep(0.0, 0.0, Eigen::Vector3d::Zero(), Eigen::Vector2d(0.02, -0.01), t)) continue;
    ++samples;
    EXPECT_EQ(imu.reading().stamp_ns, t);
    EXPECT_EQ(imu.idealReading().linear_acceleration_mps2, Eigen::Vector3d(0, 0, kG));
    az.push_back(imu.reading().linear_acceleration_mps2.z());
    noise_az.push_back(imu.reading().linear_acceleration_mps2.z() - kG - accel_bias.z());
    noise_ax.push_back(imu.reading().linear_acceleration_mps2.x() - accel_bias.x());
    noise_gz.push_back(imu.reading().angular_velocity_rad_s.z() - gyro_bias.z());
  }
  EXPECT_EQ(t, 50000000000LL);  // 10 000 samples at 200 Hz = 50 s of 1 ms steps
  // Mean: g plus the turn-on bias (uniform within ±20 mg) plus 50 s of random walk.
  const double walk = 4.0 * p.noise.accel_bias_random_walk_mps3_sqrt_hz * std::sqrt(50.0);
  const Stats z = stats(az);
  EXPECT_LT(std::abs(z.mean - kG), p.noise.accel_bias_initial_mps2 + walk);
  // White noise: σ = density·sqrt(rate) within 10 % (10 000 samples: ±0.7 % at 1σ).
  const Stats nz = stats(noise_az), nx = stats(noise_ax), gz = stats(noise_gz);
  std::printf("IMU at rest, 10000 samples: accel z mean %.5f (g %.2f, bias %.5f), noise std z %.6f x %.6f (model %.6f), "
              "gyro z %.7f (model %.7f)\n", z.mean, kG, imu.accelBias().z(), nz.stddev, nx.stddev, accel_sigma,
              gz.stddev, gyro_sigma);
  EXPECT_NEAR(nz.stddev, accel_sigma, 0.1 * accel_sigma);
  EXPECT_NEAR(nx.stddev, accel_sigma, 0.1 * accel_sigma);
  EXPECT_NEAR(gz.stddev, gyro_sigma, 0.1 * gyro_sigma);
  EXPECT_NEAR(nz.mean, 0.0, 4.0 * accel_sigma / 100.0);
  // The turn-on biases are within the datasheet's tolerance (before the walk moves them).
  sim::ImuModel fresh(p, 1000, kG);
  for (int k = 0; k < 3; ++k) {
    EXPECT_LE(std::abs(fresh.gyroBias()(k)), p.noise.gyro_bias_initial_rad_s);
    EXPECT_LE(std::abs(fresh.accelBias()(k)), p.noise.accel_bias_initial_mps2);
  }
}

TEST(ImuModel, ConstantTurnAtAnOffsetMountReadsTheCentripetalTerm) {
  sim::ImuParams p = imuParams();
  p.noise.gyro_bias_initial_rad_s = p.noise.accel_bias_initial_mps2 = 0.0;
  p.noise.gyro_bias_random_walk_rad_s2_sqrt_hz = p.noise.accel_bias_random_walk_mps3_sqrt_hz = 0.0;
  p.mount_xyz_m << 0.2, 0.1, 0.15;
  const double w = 2.0;
  sim::ImuModel imu(p, 1000, kG);
  // Turning about base_link's origin with the CoG there: a_cog = 0, a_mount = −ω² r.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (std::int64_t t = 1; n < 1000; ++t) {
    if (!imu.addStep(w, w, Eigen::Vector3d::Zero(), Eigen::Vector2d::Zero(), t * 1000000)) continue;
    ++n;
    sum += imu.reading().linear_acceleration_mps2;
    // Ideal: −ω² r, plus a tangential ω³ r dt / 2 ≈ 9e-4 from the 1 ms discretisation.
    EXPECT_NEAR(imu.idealReading().linear_acceleration_mps2.x(), -w * w * 0.2, 2e-3);
    EXPECT_NEAR(imu.idealReading().linear_acceleration_mps2.y(), -w * w * 0.1, 2e-3);
    EXPECT_DOUBLE_EQ(imu.idealReading().angular_velocity_rad_s.z(), w);
  }
  const double sigma_mean = p.noise.accel_noise_density_mps2_sqrt_hz * std::sqrt(200.0) / std::sqrt(1000.0);
  const Eigen::Vector3d mean = sum / n;
  std::printf("turn at 2 rad/s, mount (0.2, 0.1): mean accel (%.5f, %.5f, %.5f), expected (-0.8, -0.4, %.2f)\n",
              mean.x(), mean.y(), mean.z(), kG);
  EXPECT_NEAR(mean.x(), -0.8, 2e-3 + 4 * sigma_mean);
  EXPECT_NEAR(mean.y(), -0.4, 2e-3 + 4 * sigma_mean);
  EXPECT_NEAR(mean.z(), kG, 4 * sigma_mean);

  // The plant's own rigid body: massless wheels, spinning freely about the CoG (c ≠ 0):
  // the mount reads −ω² (r − c), consistent with the plant's CoG motion.
  const RobotModel model = sim_test::buildModel(sim_test::ethonParams());
  sim::PlantParams pp;
  pp.wheel_inertia_kgm2 = 0.0;
  sim::RigidBodyPlant plant(model, pp);
  const Eigen::Vector2d c = model.params.cog_m.head<2>();
  ASSERT_GT(c.norm(), 1e-3);
  sim::PlantState s;
  s.twist << w * c.y(), -w * c.x(), w;  // CoG at rest: v_base = −ω ẑ × c
  plant.setState(s);
  sim::ImuModel on_plant(p, 1000, kG);
  for (int k = 1; k <= 500; ++k) {
    const double w0 = plant.state().twist.z();
    plant.step(1e-3, Eigen::Vector3d::Zero());
    if (!on_plant.addStep(w0, plant.state().twist.z(), plant.contacts().cog_acceleration, c, k * 1000000LL)) continue;
    const Eigen::Vector2d d = p.mount_xyz_m.head<2>() - c;
    EXPECT_NEAR(on_plant.idealReading().linear_acceleration_mps2.x(), -w * w * d.x(), 2e-3) << k;
    EXPECT_NEAR(on_plant.idealReading().linear_acceleration_mps2.y(), -w * w * d.y(), 2e-3) << k;
  }
  EXPECT_NEAR(plant.state().twist.z(), w, 1e-9);

  // A mount turned by 90° about z reads base_link's y on its x and −x on its y; upside
  // down (roll π) reads −g on its z.
  sim::ImuParams turned = p;
  turned.mount_rpy_rad << 0.0, 0.0, M_PI / 2;
  sim::ImuModel yawed(turned, 1000, kG);
  turned.mount_rpy_rad << M_PI, 0.0, 0.0;
  sim::ImuModel flipped(turned, 1000, kG);
  for (std::int64_t t = 1; t <= 5; ++t) {
    yawed.addStep(w, w, Eigen::Vector3d::Zero(), Eigen::Vector2d::Zero(), t * 1000000);
    flipped.addStep(w, w, Eigen::Vector3d::Zero(), Eigen::Vector2d::Zero(), t * 1000000);
  }
  EXPECT_NEAR(yawed.idealReading().linear_acceleration_mps2.x(), -0.4, 2e-3);
  EXPECT_NEAR(yawed.idealReading().linear_acceleration_mps2.y(), 0.8, 2e-3);
  EXPECT_NEAR(flipped.idealReading().linear_acceleration_mps2.z(), -kG, 1e-12);
  EXPECT_NEAR(flipped.idealReading().angular_velocity_rad_s.z(), -w, 1e-12);
}

TEST(ImuModel, OnThePlantTheMountReadsTheVelocityChangeOfItsPoint) {
  // The plant driven along x from a turning start (wheels may slip: the check is kinematic): the mount's mean
  // acceleration over a sample = the change of the mount point's world velocity
  // R(θ)(v + ω ẑ × r) between the period's ends over T, taken from the plant's states (1e-3:
  // mean in the turning body frame vs in odom); a mount yawed 90° reads it as (a_y, −a_x).
  sim::ImuParams p = imuParams();
  p.noise.gyro_bias_initial_rad_s = p.noise.accel_bias_initial_mps2 = 0.0;
  p.mount_xyz_m << 0.2, 0.1, 0.15;
  const RobotModel model = sim_test::buildModel(sim_test::ethonParams());
  const sim::PlantParams pp;
  const Eigen::Vector2d c = model.params.cog_m.head<2>();
  auto mount_velocity = [&](const sim::PlantState& s) {
    const Eigen::Vector2d body(s.twist.x() - s.twist.z() * 0.1, s.twist.y() + s.twist.z() * 0.2);
    const double ct = std::cos(s.pose.z()), st = std::sin(s.pose.z());
    return Eigen::Vector2d(ct * body.x() - st * body.y(), st * body.x() + ct * body.y());
  };
  for (double xi : {0.0, 0.5}) {
    SCOPED_TRACE(xi);
    sim::RigidBodyPlant plant(model, pp);
    sim::PlantState start;
    start.twist << 0.3, 0.1, 0.8;
    plant.setState(start);
    sim::ImuModel straight(p, 1000, kG);
    sim::ImuParams yawed_params = p;
    yawed_params.mount_rpy_rad << 0.0, 0.0, M_PI / 2;
    sim::ImuModel yawed(yawed_params, 1000, kG);
    const Twist rate(1.0, 0.0, xi);
    const Eigen::Vector2d v0 = mount_velocity(plant.state());
    double theta_sum = 0.0;
    for (int k = 1; k <= 5; ++k) {
      const double w0 = plant.state().twist.z();
      theta_sum += w0;
      plant.step(1e-3, sim_test::torquesFor(model, pp.wheel_inertia_kgm2, plant.state().twist, rate));
      straight.addStep(w0, plant.state().twist.z(), plant.contacts().cog_acceleration, c, k * 1000000LL);
      yawed.addStep(w0, plant.state().twist.z(), plant.contacts().cog_acceleration, c, k * 1000000LL);
    }
    const Eigen::Vector2d world = (mount_velocity(plant.state()) - v0) / 5e-3;
    const double th = plant.state().pose.z() - 0.5 * 5e-3 * plant.state().twist.z();  // mid-period heading
    const Eigen::Vector2d body(std::cos(th) * world.x() + std::sin(th) * world.y(),
                               -std::sin(th) * world.x() + std::cos(th) * world.y());
    const Eigen::Vector3d& a = straight.idealReading().linear_acceleration_mps2;
    std::printf("xi %.1f: mount reads (%.5f, %.5f, %.3f), velocity change (%.5f, %.5f)\n", xi, a.x(), a.y(), a.z(),
                body.x(), body.y());
    EXPECT_GT(body.norm(), 0.5);  // centripetal ω² r + the drive: a real signal
    EXPECT_NEAR(a.x(), body.x(), 1e-3);
    EXPECT_NEAR(a.y(), body.y(), 1e-3);
    EXPECT_DOUBLE_EQ(a.z(), kG);
    EXPECT_NEAR(yawed.idealReading().linear_acceleration_mps2.x(), body.y(), 1e-3);
    EXPECT_NEAR(yawed.idealReading().linear_acceleration_mps2.y(), -body.x(), 1e-3);
    EXPECT_NEAR(straight.idealReading().angular_velocity_rad_s.z(), theta_sum / 5.0, 1e-15);  // = Δθ / T
  }
}

TEST(ImuModel, BiasRandomWalkGrowsAsTheSquareRootOfTime) {
  sim::ImuParams p = imuParams();
  p.noise.gyro_bias_initial_rad_s = p.noise.accel_bias_initial_mps2 = 0.0;
  const int runs = 400;
  std::vector<double> g1, g4, a4;
  for (int r = 0; r < runs; ++r) {
    p.seed = 1000 + r;
    sim::ImuModel imu(p, 1000, kG);
    for (int k = 1; k <= 4000; ++k) {  // 4 s
      imu.addStep(0.0, 0.0, Eigen::Vector3d::Zero(), Eigen::Vector2d::Zero(), k * 1000000LL);
      if (k == 1000) g1.push_back(imu.gyroBias().z());
    }
    g4.push_back(imu.gyroBias().z());
    a4.push_back(imu.accelBias().x());
  }
  const double s1 = stats(g1).stddev, s4 = stats(g4).stddev, sa4 = stats(a4).stddev;
  std::printf("bias random walk over %d runs: gyro std %.3g at 1 s, %.3g at 4 s (ratio %.3f, sqrt 2.0); accel %.3g at 4 s\n",
              runs, s1, s4, s4 / s1, sa4);
  // 400 runs: the std of a std is ≈ 3.5 %.
  EXPECT_NEAR(s1, p.noise.gyro_bias_random_walk_rad_s2_sqrt_hz * 1.0, 0.12 * p.noise.gyro_bias_random_walk_rad_s2_sqrt_hz);
  EXPECT_NEAR(s4, p.noise.gyro_bias_random_walk_rad_s2_sqrt_hz * 2.0, 0.24 * p.noise.gyro_bias_random_walk_rad_s2_sqrt_hz);
  EXPECT_NEAR(sa4, p.noise.accel_bias_random_walk_mps3_sqrt_hz * 2.0, 0.24 * p.noise.accel_bias_random_walk_mps3_sqrt_hz);
  EXPECT_NEAR(s4 / s1, 2.0, 0.3);
}

TEST(ImuModel, SaturatesAtFullScaleAndRepeatsWithTheSameSeed) {
  const sim::ImuParams p = imuParams();
  sim::ImuModel imu(p, 1000, kG);
  for (std::int64_t t = 1; t <= 5; ++t) imu.addStep(50.0, 50.0, Eigen::Vector3d(200.0, -1.0, 0.0), Eigen::Vector2d::Zero(), t);
  EXPECT_TRUE(imu.reading().saturated);
  EXPECT_DOUBLE_EQ(imu.reading().angular_velocity_rad_s.z(), 2000.0 * M_PI / 180.0);
  EXPECT_DOUBLE_EQ(imu.reading().linear_acceleration_mps2.x(), 16.0 * 9.80665);  // 200 − ω²·0 clamped
  EXPECT_LT(std::abs(imu.reading().linear_acceleration_mps2.y()), 5.0);
  EXPECT_FALSE(std::abs(imu.reading().linear_acceleration_mps2.y()) >= p.noise.accel_full_scale_mps2);

  sim::ImuParams q = p;
  sim::ImuModel a(q, 1000, kG), b(q, 1000, kG);
  q.seed = 2;
  sim::ImuModel c(q, 1000, kG);
  bool differs = false;
  for (std::int64_t t = 1; t <= 5000; ++t) {
    const bool ready = a.addStep(0.3, 0.3, Eigen::Vector3d(0.1, 0.2, 0.0), Eigen::Vector2d::Zero(), t);
    b.addStep(0.3, 0.3, Eigen::Vector3d(0.1, 0.2, 0.0), Eigen::Vector2d::Zero(), t);
    c.addStep(0.3, 0.3, Eigen::Vector3d(0.1, 0.2, 0.0), Eigen::Vector2d::Zero(), t);
    if (!ready) continue;
    ASSERT_EQ(a.reading().angular_velocity_rad_s, b.reading().angular_velocity_rad_s) << t;
    ASSERT_EQ(a.reading().linear_acceleration_mps2, b.reading().linear_acceleration_mps2) << t;
    differs = differs || a.reading().linear_acceleration_mps2 != c.reading().linear_acceleration_mps2;
  }
  EXPECT_TRUE(differs);
}

// ---------------------------------------------------------------- the simulated robot's IMU and its faults

TEST(SimulatedRobot, ImuEmitsAtItsRateAndTheImuFaultsChangeItsMessages) {
  const RobotModel model = sim_test::buildModel(sim_test::ethonParams());
  sim::SimParams params;
  std::string error;
  auto no_imu = sim::SimulatedRobot::create(model, params, nullptr, &error);
  ASSERT_TRUE(no_imu) << error;
  EXPECT_EQ(no_imu->imu(), nullptr);
  sim::FaultCommand c;
  ASSERT_EQ(sim::parseFaultCommand("imu_nan duration=0.1", c), "");
  EXPECT_EQ(no_imu->injectFault(c), "the simulator has no IMU (sim.imu.enabled: false)");
  for (int k = 0; k < 20; ++k) {
    no_imu->step();
    EXPECT_FALSE(no_imu->imuMessageDue());
  }

  params.imu = imuParams();
  auto robot = sim::SimulatedRobot::create(model, params, nullptr, &error);
  ASSERT_TRUE(robot) << error;
  ASSERT_NE(robot->imu(), nullptr);
  // Run for 0.1 s: 20 messages, every 5th step, stamped at the step's end.
  struct Seen {
    std::int64_t stamp;
    sim::ImuReading message;
  };
  auto run = [&](double seconds) {
    std::vector<Seen> seen;
    const int steps = static_cast<int>(std::lround(seconds * 1000));
    for (int k = 0; k < steps; ++k) {
      robot->step();
      if (robot->imuMessageDue()) seen.push_back({robot->timeNs(), robot->imuMessage()});
    }
    return seen;
  };
  std::vector<Seen> normal = run(0.1);
  ASSERT_EQ(normal.size(), 20u);
  EXPECT_EQ(normal[0].message.stamp_ns, 5000000);
  for (const Seen& s : normal) {
    EXPECT_EQ(s.message.stamp_ns, s.stamp);
    EXPECT_NEAR(s.message.linear_acceleration_mps2.z(), 9.81, 0.25);
  }
  auto inject = [&](const std::string& text) {
    sim::FaultCommand command;
    ASSERT_EQ(sim::parseFaultCommand(text, command), "");
    EXPECT_EQ(sim::formatFaultCommand(command), text);
    EXPECT_EQ(robot->injectFault(command), "");
  };
  inject("imu_silence duration=0.05");
  EXPECT_EQ(run(0.05).size(), 0u);
  EXPECT_EQ(run(0.05).size(), 10u);

  inject("imu_freeze duration=0.05");
  const std::int64_t last = robot->imuMessage().stamp_ns;
  std::vector<Seen> frozen = run(0.05);
  ASSERT_EQ(frozen.size(), 10u);
  for (const Seen& s : frozen) EXPECT_EQ(s.message.stamp_ns, last);
  EXPECT_EQ(frozen.back().message.linear_acceleration_mps2, frozen.front().message.linear_acceleration_mps2);
  std::vector<Seen> after = run(0.05);
  EXPECT_EQ(after.front().message.stamp_ns, after.front().stamp);

  inject("imu_nan duration=0.05");
  for (const Seen& s : run(0.05)) {
    EXPECT_TRUE(std::isnan(s.message.angular_velocity_rad_s.z()));
    EXPECT_TRUE(std::isnan(s.message.linear_acceleration_mps2.x()));
    EXPECT_EQ(s.message.stamp_ns, s.stamp);
  }
  EXPECT_FALSE(std::isnan(run(0.05).back().message.angular_velocity_rad_s.z()));

  inject("imu_saturate duration=0.05");
  for (const Seen& s : run(0.05)) {
    EXPECT_DOUBLE_EQ(s.message.angular_velocity_rad_s.z(), params.imu.noise.gyro_full_scale_rad_s);
    EXPECT_DOUBLE_EQ(s.message.linear_acceleration_mps2.z(), params.imu.noise.accel_full_scale_mps2);
    EXPECT_TRUE(s.message.saturated);
  }
  inject("imu_silence duration=10");
  ASSERT_EQ(sim::parseFaultCommand("clear", c), "");
  EXPECT_EQ(robot->injectFault(c), "");
  EXPECT_EQ(run(0.05).size(), 10u);

  EXPECT_EQ(sim::parseFaultCommand("imu_nan", c), "imu_nan: missing duration=");
  EXPECT_EQ(sim::parseFaultCommand("imu_freeze duration=0", c), "duration=0.000000: must be in (0, 3600] s");
  EXPECT_EQ(sim::parseFaultCommand("imu_saturate duration=1 wheel=1", c), "imu_saturate: unknown key 'wheel'");
}

TEST(LockstepStack, HandsOutTheImuMessagesAndDrivesOnTheRegions) {
  const RobotModel model = sim_test::buildModel(sim_test::ethonParams());
  sim::SimParams params;
  params.imu = imuParams();
  params.friction_regions = {square(-0.1, 0.2, 0.1, 0.4, 0.12)};  // under wheel 1
  master::DriveControllerConfig drive;
  std::string error;
  auto stack = sim::LockstepStack::create(model, params, drive, &error);
  ASSERT_TRUE(stack) << error;
  std::vector<std::int64_t> stamps;
  stack->on_imu = [&](const sim::ImuReading& r) {
    EXPECT_EQ(r.stamp_ns, stack->robot().timeNs());
    stamps.push_back(r.stamp_ns);
  };
  for (int k = 0; k < 1000; ++k) stack->step();
  ASSERT_EQ(stamps.size(), 200u);  // 1 s at 200 Hz
  for (std::size_t k = 0; k < stamps.size(); ++k) EXPECT_EQ(stamps[k], 5000000LL * static_cast<std::int64_t>(k + 1));
  EXPECT_EQ(stack->robot().plant().contacts().friction_coefficient, Eigen::Vector3d(0.12, 0.26, 0.26));
}

}  // namespace
}  // namespace kiwi_controller
