// Rigid-body plant: friction limit, load transfer, momentum/energy, tip-over, each against
// the core's model (RobotModel loads, castRay on the slip and tip-over sets).
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/sim/plant.hpp"
#include "kiwi_controller/sim/sim_params.hpp"
#include "sim_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace kiwi_controller {
namespace {

using sim::RigidBodyPlant;

using sim_test::torquesFor;

double slipScale(const RobotModel& model, const Eigen::Vector3d& direction, int* wheel) {
  HalfSpaceSet set;
  AccelerationSets sets;
  sets.torque = false;
  sets.tip_over = false;
  const AccelerationRows rows =
      buildAccelerationSpace(model, Twist::Zero(), model.params.friction_coefficient, sets, set);
  const RayResult ray = castRay(set, direction, rows.slip_begin, rows.slip_end);
  *wheel = set.tag[ray.binding_row].wheel;
  return ray.scale;
}

TEST(SimPlant, PushBelowFrictionLimitSticksAboveSlipsAtTheModelsLoad) {
  const RobotModel model = sim_test::buildModel(sim_test::ethonParams());
  const sim::PlantParams pp;  // default wheel inertia
  const double mu = model.params.friction_coefficient;
  for (double deg : {0.0, 45.0, 100.0, 210.0, 300.0}) {
    SCOPED_TRACE(deg);
    const Eigen::Vector3d dir(std::cos(deg * M_PI / 180), std::sin(deg * M_PI / 180), 0.0);
    int wheel = -1;
    const double limit = slipScale(model, dir, &wheel);
    ASSERT_GT(limit, 0.5);
    ASSERT_LT(limit, 3.0);

    // 3 % below the limit: all wheels stick, the plant's forces and loads are the core's.
    const Twist below = 0.97 * limit * dir;
    RigidBodyPlant plant(model, pp);
    plant.step(1e-3, torquesFor(model, pp.wheel_inertia_kgm2, Twist::Zero(), below));
    Eigen::Vector3d drive, load;
    wheelForces(model, cogAcceleration(model, Twist::Zero(), below), drive, load);
    for (int i = 0; i < 3; ++i) {
      EXPECT_FALSE(plant.contacts().slipping[i]) << "wheel " << i;
      EXPECT_NEAR(plant.contacts().load_N(i), load(i), 1e-6 * load(i));
      EXPECT_NEAR(plant.contacts().drive_force_N(i), drive(i), 1e-6 * std::abs(load(i)));
    }
    EXPECT_NEAR(plant.state().twist.x(), below.x() * 1e-3, 1e-9);
    EXPECT_NEAR(plant.state().twist.y(), below.y() * 1e-3, 1e-9);
    // the binding wheel is close to, but inside, its friction cone
    EXPECT_LT(std::abs(plant.contacts().drive_force_N(wheel)), mu * plant.contacts().load_N(wheel));
    EXPECT_GT(std::abs(plant.contacts().drive_force_N(wheel)), 0.9 * mu * plant.contacts().load_N(wheel));

    // 3 % above: the wheel the model names slips, with the Coulomb force μ N.
    const Twist above = 1.03 * limit * dir;
    RigidBodyPlant slipping(model, pp);
    slipping.step(1e-3, torquesFor(model, pp.wheel_inertia_kgm2, Twist::Zero(), above));
    EXPECT_TRUE(slipping.contacts().slipping[wheel]);
    EXPECT_NEAR(std::abs(slipping.contacts().drive_force_N(wheel)),
                mu * slipping.contacts().load_N(wheel), 1e-9);
    EXPECT_GT(std::abs(slipping.contacts().slip_speed_mps(wheel)), 0.0);
    // ... and the robot accelerates less than commanded
    EXPECT_LT(slipping.state().twist.head<2>().norm(), above.norm() * 1e-3);
  }
}

TEST(SimPlant, CoastWithMasslessWheelsConservesMomentumAndEnergy) {
  const RobotModel model = sim_test::buildModel(sim_test::ethonParams());
  sim::PlantParams pp;
  pp.wheel_inertia_kgm2 = 0.0;
  RigidBodyPlant plant(model, pp);
  sim::PlantState s;
  s.pose << 0.3, -0.2, 0.4;
  s.twist << 0.5, -0.3, 0.8;
  plant.setState(s);
  const Eigen::Vector2d p0 = plant.linearMomentum();
  const double l0 = plant.angularMomentum(), e0 = plant.kineticEnergy();
  for (int k = 0; k < 5000; ++k) plant.step(1e-3, Eigen::Vector3d::Zero());
  EXPECT_NEAR((plant.linearMomentum() - p0).norm(), 0.0, 1e-9);
  EXPECT_NEAR(plant.angularMomentum(), l0, 1e-9);
  EXPECT_NEAR(plant.kineticEnergy(), e0, 1e-9 * e0);
  EXPECT_NEAR(plant.state().pose.z(), 0.4 + 0.8 * 5.0, 1e-9);
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(plant.contacts().slipping[i]);
}

TEST(SimPlant, CoastWithWheelInertiaNeverGainsEnergy) {
  const RobotModel model = sim_test::buildModel(sim_test::ethonParams());
  const sim::PlantParams pp;
  RigidBodyPlant plant(model, pp);
  sim::PlantState s;
  s.twist << 0.6, 0.2, -0.7;
  plant.setState(s);
  double previous = plant.kineticEnergy();
  const double e0 = previous;
  for (int k = 0; k < 5000; ++k) {
    plant.step(1e-3, Eigen::Vector3d::Zero());
    const double e = plant.kineticEnergy();
    ASSERT_LE(e, previous * (1.0 + 1e-12)) << "step " << k;
    previous = e;
  }
  // The floor's constraint impulses spin the wheels up and down: a little energy is lost
  // per step (first-order implicit scheme), but not much over 5 s.
  EXPECT_GT(previous, 0.97 * e0);
  // A pure translation needs no floor force at all: momentum is then conserved exactly.
  RigidBodyPlant straight(model, pp);
  sim::PlantState t;
  t.twist << 0.4, -0.5, 0.0;
  straight.setState(t);
  const Eigen::Vector2d p0 = straight.linearMomentum();
  for (int k = 0; k < 2000; ++k) straight.step(1e-3, Eigen::Vector3d::Zero());
  EXPECT_NEAR((straight.linearMomentum() - p0).norm(), 0.0, 1e-9);
  EXPECT_NEAR(straight.kineticEnergy(), 0.5 * 37.0 * (0.16 + 0.25) +
                  0.5 * pp.wheel_inertia_kgm2 * straight.state().wheel_speed_rad_s.squaredNorm(), 1e-9);
}

TEST(SimPlant, TipOverWhereTheCoreSaysTheLoadReachesZero) {
  // A wheel whose load goes to zero while it still drives slips first (μ N → 0), so the
  // tip-over is tested in the directions where the lifting wheel's drive force is zero
  // (perpendicular to its row of D, away from it); μ = 5 keeps the other wheels sticking.
  RobotParams params = sim_test::ethonParams();
  params.friction_coefficient = 5.0;
  const RobotModel model = sim_test::buildModel(params);
  const sim::PlantParams pp;
  for (int lifting = 0; lifting < 3; ++lifting) {
    SCOPED_TRACE(lifting);
    const Eigen::Vector2d d_row = model.drive_force_per_cog_accel.row(lifting).head<2>();
    Eigen::Vector3d dir(-d_row.y(), d_row.x(), 0.0);
    dir.normalize();
    if (model.load_per_cog_accel.row(lifting).dot(dir) > 0.0) dir = -dir;
    HalfSpaceSet set;
    AccelerationSets sets;
    sets.torque = false;
    sets.slip = false;
    const AccelerationRows rows = buildAccelerationSpace(model, Twist::Zero(), 5.0, sets, set);
    const RayResult ray = castRay(set, dir, rows.tip_begin, rows.tip_end);
    ASSERT_EQ(set.tag[ray.binding_row].wheel, lifting);

    // Ramp the acceleration at 5 m/s³ (5 mm/s² per 1 ms step) until a load reaches zero.
    RigidBodyPlant plant(model, pp);
    const double jerk = 5.0, dt = 1e-3;
    bool slipped = false;
    for (int k = 1; k < 20000 && !plant.tippedOver(); ++k) {
      plant.step(dt, torquesFor(model, pp.wheel_inertia_kgm2, plant.state().twist, jerk * k * dt * dir));
      for (int i = 0; i < 3; ++i) slipped = slipped || plant.contacts().slipping[i];
    }
    ASSERT_TRUE(plant.tippedOver());
    EXPECT_FALSE(slipped);
    EXPECT_EQ(plant.tipWheel(), lifting);
    // Tolerance: one ramp step (5 mm/s²) plus 0.1 % for the turning terms the ramp
    // accumulates (the robot is moving at ~1.5 m/s when it tips).
    const double measured = plant.tipCogAcceleration().head<2>().norm();
    EXPECT_NEAR(measured, ray.scale, jerk * dt + 1e-3 * ray.scale) << "core boundary " << ray.scale;
  }
}

TEST(SimParams, DefaultsValidAndBadKeysNamed) {
  FlatConfig flat;
  EXPECT_TRUE(sim::parseSimParams(flat).ok());
  flat["sim.motor_inductance_H"] = ConfigValue{ConfigValue::Kind::kScalar, "0", {}};
  EXPECT_EQ(sim::parseSimParams(flat).error, "sim.motor_inductance_H: must be > 0 (got 0)");
  flat.clear();
  flat["sim.wheel_inertia"] = ConfigValue{ConfigValue::Kind::kScalar, "1", {}};
  EXPECT_EQ(sim::parseSimParams(flat).error, "sim.wheel_inertia: unknown key");
  flat.clear();
  flat["sim.pwm_rate_hz"] = ConfigValue{ConfigValue::Kind::kScalar, "2500", {}};
  EXPECT_EQ(sim::parseSimParams(flat).error.rfind("sim.pwm_rate_hz:", 0), 0u);
  flat.clear();  // a key of an older sim.yaml: refused with its new name
  flat["sim.physics_rate_Hz"] = ConfigValue{ConfigValue::Kind::kScalar, "1000", {}};
  EXPECT_EQ(sim::parseSimParams(flat).error, "sim.physics_rate_Hz: renamed, set sim.physics_rate_hz instead");
  FlatConfig file;
  ASSERT_EQ(loadYamlFlatConfig(std::string(KIWI_SOURCE_DIR) + "/config/sim.yaml", file), "");
  const sim::SimParamsResult from_file = sim::parseSimParams(file);
  ASSERT_TRUE(from_file.ok()) << from_file.error;
  EXPECT_DOUBLE_EQ(from_file.params.plant.wheel_inertia_kgm2, sim::SimParams().plant.wheel_inertia_kgm2);
  EXPECT_EQ(from_file.params.encoder_counts_per_rev, sim::SimParams().encoder_counts_per_rev);
}

}  // namespace
}  // namespace kiwi_controller
