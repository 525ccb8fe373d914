// The simulator's true mass distribution (sim/mass_truth.hpp) and the plant's changeable mass
// properties: a payload's static wheel loads by hand, a braking deceleration that becomes
// unsafe with it, the arm trajectory's interpolation and its mass update, payloads moving
// with their link, and no allocation per update.
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/sim/mass_truth.hpp"
#include "kiwi_controller/sim/plant.hpp"
#include "kiwi_controller/urdf_model/urdf_tree.hpp"
#include "sim_test_util.hpp"
#include "support/count_allocations.hpp"
#include "support/files.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace kiwi_controller {
namespace {

using sim::RigidBodyPlant;

RigidBody pointMass(double m, const Eigen::Vector3d& com) {
  RigidBody b;
  b.mass_kg = m;
  b.com_m = com;
  return b;
}

KinematicTree ethonArmTree() {
  const UrdfTreeResult r = kinematicTreeFromUrdf(kiwi_test::readFile(kiwi_test::sourcePath("config/ethon_arm.urdf")));
  EXPECT_TRUE(r.ok()) << r.error;
  return r.tree;
}

// The smallest of the slip and tip-over limits [m/s²] along `dir` from rest (the core's rays).
struct Limits2 {
  double slip, tip;
};
Limits2 coreLimits(const RobotModel& model, const Eigen::Vector3d& dir) {
  HalfSpaceSet set;
  AccelerationSets sets;
  sets.torque = false;
  const AccelerationRows rows =
      buildAccelerationSpace(model, Twist::Zero(), model.params.friction_coefficient, sets, set);
  return {castRay(set, dir, rows.slip_begin, rows.slip_end).scale, castRay(set, dir, rows.tip_begin, rows.tip_end).scale};
}

using sim_test::torquesFor;

TEST(SimMassTruth, PayloadHighUpGivesTheHandComputedStaticWheelLoads) {
  // Ethon (37 kg, CoG (−0.02, 0.02, 0.35)) + 20 kg at (0.1, 0, 0.8) on base_link:
  // m = 57, m c = (1.26, 0.74, 28.95). Wheels at 90°, 210°, 330° on r = 0.3: the loads are
  // m g times the CoG's barycentric coordinates in the contact triangle:
  //   N1 = g (m c_y + 0.15 m) / 0.45,  N3 − N2 = g m c_x / (0.3 cos 30°),  ΣN = m g.
  const RobotParams base = sim_test::ethonParams();
  const RobotModel model = sim_test::buildModel(base);
  ASSERT_NEAR(model.params.wheels[0].contact_m.y(), 0.3, 1e-12);
  ASSERT_NEAR(model.params.wheels[1].contact_m.x(), -0.3 * std::cos(M_PI / 6), 1e-12);
  ASSERT_NEAR(model.params.wheels[2].contact_m.x(), 0.3 * std::cos(M_PI / 6), 1e-12);
  const double g = 9.81;

  sim::MassTruth truth(sim::singleBodyTree(base));
  RigidBodyPlant plant(model, sim::PlantParams{});
  // Without a payload: N1 = g (0.74 + 5.55) / 0.45, N3 − N2 = g (−0.74) / 0.259808.
  {
    const double n1 = g * (0.74 + 0.15 * 37.0) / 0.45;
    const double diff = g * -0.74 / (0.3 * std::cos(M_PI / 6));
    const double n2 = 0.5 * (37.0 * g - n1 - diff), n3 = 0.5 * (37.0 * g - n1 + diff);
    EXPECT_NEAR(plant.staticLoads_N()(0), n1, 1e-9);
    EXPECT_NEAR(plant.staticLoads_N()(1), n2, 1e-9);
    EXPECT_NEAR(plant.staticLoads_N()(2), n3, 1e-9);
  }
  ASSERT_EQ(truth.setPayload("base_link", pointMass(20.0, {0.1, 0.0, 0.8})), "");
  ASSERT_EQ(truth.updatePlant(plant), "");
  EXPECT_NEAR(plant.model().params.mass_kg, 57.0, 1e-12);
  EXPECT_NEAR(plant.model().params.cog_m.x(), 1.26 / 57.0, 1e-12);
  EXPECT_NEAR(plant.model().params.cog_m.y(), 0.74 / 57.0, 1e-12);
  EXPECT_NEAR(plant.model().params.cog_m.z(), 28.95 / 57.0, 1e-12);
  // I_z about the new CoG: 20 + 37 |c_robot − c|² + 20 |c_payload − c|² (a point mass).
  const Eigen::Vector2d cog(1.26 / 57.0, 0.74 / 57.0);
  const double iz = 20.0 + 37.0 * (Eigen::Vector2d(-0.02, 0.02) - cog).squaredNorm() +
                    20.0 * (Eigen::Vector2d(0.1, 0.0) - cog).squaredNorm();
  EXPECT_NEAR(iz, 20.19214035, 1e-8);
  EXPECT_NEAR(plant.model().params.inertia_z_kgm2, iz, 1e-12);
  const double n1 = g * (0.74 + 0.15 * 57.0) / 0.45;          // 9.81 · 9.29 / 0.45
  const double diff = g * 1.26 / (0.3 * std::cos(M_PI / 6));  // 9.81 · 1.26 / 0.259808
  const double n2 = 0.5 * (57.0 * g - n1 - diff), n3 = 0.5 * (57.0 * g - n1 + diff);
  EXPECT_NEAR(n1, 202.522, 1e-3);
  EXPECT_NEAR(n2, 154.536, 1e-3);
  EXPECT_NEAR(n3, 202.112, 1e-3);
  EXPECT_NEAR(plant.staticLoads_N()(0), n1, 1e-9);
  EXPECT_NEAR(plant.staticLoads_N()(1), n2, 1e-9);
  EXPECT_NEAR(plant.staticLoads_N()(2), n3, 1e-9);
  // Standing still with zero torque the step reports the same loads.
  plant.step(1e-3, Eigen::Vector3d::Zero());
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(plant.contacts().load_N(i), plant.staticLoads_N()(i), 1e-9);
  // Mass 0 removes the payload: back to Ethon exactly.
  ASSERT_EQ(truth.setPayload("base_link", RigidBody{}), "");
  EXPECT_EQ(truth.payloadCount(), 0);
  ASSERT_EQ(truth.updatePlant(plant), "");
  EXPECT_NEAR(plant.model().params.mass_kg, 37.0, 1e-12);
  EXPECT_NEAR(plant.model().params.cog_m.z(), 0.35, 1e-12);
  EXPECT_NEAR(plant.model().params.inertia_z_kgm2, 20.0, 1e-12);
}

TEST(SimMassTruth, BrakingThatWasSafeSlipsWithThePayload) {
  // Braking from forward drive (the CoG decelerating along −x), Ethon's μ = 0.26: the core's
  // slip limit drops from 1.399 to 1.230 m/s² with 20 kg at 0.8 m; 95 % of the first sticks
  // without the payload and slips with it.
  const RobotParams base = sim_test::ethonParams();
  const RobotModel model = sim_test::buildModel(base);
  sim::MassTruth truth(sim::singleBodyTree(base));
  ASSERT_EQ(truth.setPayload("base_link", pointMass(20.0, {0.1, 0.0, 0.8})), "");
  truth.update();
  const RobotModel loaded = sim_test::buildModel(truth.robotParams(base));
  const Eigen::Vector3d dir(-1.0, 0.0, 0.0);
  const Limits2 free = coreLimits(model, dir), heavy = coreLimits(loaded, dir);
  EXPECT_NEAR(free.slip, 1.399, 1e-3);
  EXPECT_NEAR(heavy.slip, 1.230, 1e-3);
  const double a = 0.95 * free.slip;

  const sim::PlantParams pp;
  RigidBodyPlant alone(model, pp), carrying(model, pp);
  ASSERT_EQ(truth.updatePlant(carrying), "");  // the payload arrives between two steps
  ASSERT_NEAR(carrying.model().params.mass_kg, 57.0, 1e-12);
  bool alone_slipped = false, carrying_slipped = false;
  for (int k = 0; k < 200; ++k) {
    alone.step(1e-3, torquesFor(model, pp.wheel_inertia_kgm2, alone.state().twist, a * dir));
    carrying.step(1e-3, torquesFor(loaded, pp.wheel_inertia_kgm2, carrying.state().twist, a * dir));
    for (int i = 0; i < 3; ++i) {
      alone_slipped = alone_slipped || alone.contacts().slipping[i];
      carrying_slipped = carrying_slipped || carrying.contacts().slipping[i];
    }
  }
  EXPECT_FALSE(alone_slipped);
  EXPECT_NEAR(alone.cogVelocity().x(), -0.2 * a, 0.01 * a);  // 200 ms at a
  EXPECT_TRUE(carrying_slipped);
  EXPECT_FALSE(alone.tippedOver());
  EXPECT_FALSE(carrying.tippedOver());
}

TEST(SimMassTruth, AccelerationThatWasSafeTipsWithThePayload) {
  // μ = 5 (no slip), the direction in which wheel 2's drive force is zero and its load
  // falls: the core's tip-over limit drops from 4.41 to 2.40 m/s² with the payload. A ramp
  // to 90 % of the first (5 m/s³) leaves the robot alone standing; carrying, it tips on
  // wheel 2 at the loaded core's limit.
  RobotParams base = sim_test::ethonParams();
  base.friction_coefficient = 5.0;
  const RobotModel model = sim_test::buildModel(base);
  sim::MassTruth truth(sim::singleBodyTree(base));
  ASSERT_EQ(truth.setPayload("base_link", pointMass(20.0, {0.1, 0.0, 0.8})), "");
  truth.update();
  const RobotModel loaded = sim_test::buildModel(truth.robotParams(base));
  const Eigen::Vector2d d_row = model.drive_force_per_cog_accel.row(1).head<2>();
  Eigen::Vector3d dir(-d_row.y(), d_row.x(), 0.0);
  dir.normalize();
  if (model.load_per_cog_accel.row(1).dot(dir) > 0.0) dir = -dir;
  const Limits2 free = coreLimits(model, dir), heavy = coreLimits(loaded, dir);
  EXPECT_NEAR(free.tip, 4.414, 1e-3);
  EXPECT_NEAR(heavy.tip, 2.405, 1e-3);
  const double a_max = 0.9 * free.tip;

  const sim::PlantParams pp;
  RigidBodyPlant alone(model, pp), carrying(model, pp);
  ASSERT_EQ(truth.updatePlant(carrying), "");
  ASSERT_NEAR(carrying.model().params.cog_m.z(), 28.95 / 57.0, 1e-12);
  const double jerk = 5.0, dt = 1e-3;
  for (int k = 1; jerk * k * dt <= a_max; ++k) {
    const Twist rate = jerk * k * dt * dir;
    alone.step(dt, torquesFor(model, pp.wheel_inertia_kgm2, alone.state().twist, rate));
    if (!carrying.tippedOver())
      carrying.step(dt, torquesFor(loaded, pp.wheel_inertia_kgm2, carrying.state().twist, rate));
  }
  EXPECT_FALSE(alone.tippedOver());
  for (int i = 0; i < 3; ++i) EXPECT_GT(alone.contacts().load_N(i), 0.0);
  ASSERT_TRUE(carrying.tippedOver());
  EXPECT_EQ(carrying.tipWheel(), 1);
  EXPECT_NEAR(carrying.tipCogAcceleration().head<2>().norm(), heavy.tip, jerk * dt + 1e-3 * heavy.tip);
}

TEST(SimMassTruth, ArmTrajectoryInterpolatesLinearlyAndHolds) {
  const KinematicTree tree = ethonArmTree();
  const std::vector<std::string> arm =
      sim::armJointNames(tree, {"wheel_1_joint", "wheel_2_joint", "wheel_3_joint"});
  ASSERT_EQ(arm, (std::vector<std::string>{"shoulder_yaw_joint", "elbow_joint"}));
  sim::ArmTrajectory t;
  ASSERT_EQ(sim::buildArmTrajectory(tree, arm,
                                    {{1.0, {{"shoulder_yaw_joint", 0.0}}},
                                     {3.0, {{"shoulder_yaw_joint", 1.0}, {"elbow_joint", -1.0}}},
                                     {5.0, {{"elbow_joint", 0.5}}}},
                                    t),
            "");
  EXPECT_DOUBLE_EQ(t.endS(), 5.0);
  const int s = 0, e = 1;  // the arm joints' indices in the tree's vector: found by name below
  ASSERT_EQ(tree.joint_names[t.jointIndices()[s]], "shoulder_yaw_joint");
  ASSERT_EQ(tree.joint_names[t.jointIndices()[e]], "elbow_joint");
  std::vector<double> q(tree.joint_names.size(), 7.0);  // the wheels' entries are kept
  const auto at = [&](double time, double shoulder, double elbow) {
    SCOPED_TRACE(time);
    t.sample(time, q);
    EXPECT_NEAR(q[t.jointIndices()[s]], shoulder, 1e-12);
    EXPECT_NEAR(q[t.jointIndices()[e]], elbow, 1e-12);
  };
  at(0.0, 0.0, 0.0);   // before the first waypoint: its positions (the elbow's unnamed: 0)
  at(1.0, 0.0, 0.0);
  at(2.0, 0.5, -0.5);
  at(2.5, 0.75, -0.75);
  at(3.0, 1.0, -1.0);
  at(4.0, 1.0, -0.25);  // the shoulder not named at t = 5 keeps 1.0
  at(5.0, 1.0, 0.5);
  at(60.0, 1.0, 0.5);
  int wheels_kept = 0;
  for (std::size_t i = 0; i < q.size(); ++i)
    if (q[i] == 7.0) ++wheels_kept;
  EXPECT_EQ(wheels_kept, 3);

  // Refusals, one line each.
  sim::ArmTrajectory r;
  EXPECT_EQ(sim::buildArmTrajectory(tree, arm, {}, r), "arm_trajectory: needs at least one waypoint");
  EXPECT_EQ(sim::buildArmTrajectory(tree, arm, {{1.0, {}}, {1.0, {}}}, r),
            "arm_trajectory[1] t: must be greater than the previous waypoint's (1, got 1)");
  EXPECT_EQ(sim::buildArmTrajectory(tree, arm, {{-1.0, {}}}, r),
            "arm_trajectory[0] t: must be a finite number >= 0 (got -1)");
  EXPECT_EQ(sim::buildArmTrajectory(tree, arm, {{0.0, {{"wheel_2_joint", 1.0}}}}, r),
            "arm_trajectory[0] positions: 'wheel_2_joint' is a wheel joint, not an arm joint");
  EXPECT_EQ(sim::buildArmTrajectory(tree, arm, {{0.0, {{"wrist", 1.0}}}}, r),
            "arm_trajectory[0] positions: unknown joint 'wrist' (not a moving joint of robot_description)");
  EXPECT_EQ(sim::buildArmTrajectory(tree, arm, {{0.0, {{"elbow_joint", NAN}}}}, r),
            "arm_trajectory[0] positions elbow_joint: must be finite (got nan)");
  EXPECT_TRUE(r.empty());
}

TEST(SimMassTruth, ArmMovesTheCogAndAPayloadOnTheForearmMovesWithIt) {
  const KinematicTree tree = ethonArmTree();
  const std::vector<std::string> arm =
      sim::armJointNames(tree, {"wheel_1_joint", "wheel_2_joint", "wheel_3_joint"});
  sim::ArmTrajectory t;
  ASSERT_EQ(sim::buildArmTrajectory(tree, arm, {{0.0, {}}, {2.0, {{"elbow_joint", -M_PI / 2}}}}, t), "");
  sim::MassTruth truth(tree);
  const RobotParams base = sim_test::ethonParams();
  RigidBodyPlant plant(sim_test::buildModel(base), sim::PlantParams{});

  // Stretched (q = 0): upper arm CoM (0.25, 0, 0.6), forearm (0.55, 0, 0.6), 4 kg each.
  truth.followTrajectory(t, 0.0);
  ASSERT_EQ(truth.updatePlant(plant), "");  // the first update is already done: nothing new
  EXPECT_FALSE(truth.update());
  EXPECT_NEAR(truth.whole().mass_kg, 45.0, 1e-12);
  EXPECT_NEAR(truth.whole().com_m.x(), 2.46 / 45.0, 1e-12);
  EXPECT_NEAR(truth.whole().com_m.y(), 0.74 / 45.0, 1e-12);
  EXPECT_NEAR(truth.whole().com_m.z(), 17.75 / 45.0, 1e-12);
  // The core on the same tree and q agrees exactly.
  {
    MassPropertiesWorkspace ws(tree);
    RigidBody core;
    ASSERT_TRUE(computeMassProperties(tree, truth.jointPositions(), ws, core));
    EXPECT_NEAR((core.com_m - truth.whole().com_m).norm(), 0.0, 1e-15);
  }

  // Halfway and at the end: the elbow at −π/4 and −π/2 (forearm up: CoM (0.4, 0, 0.75)).
  truth.followTrajectory(t, 1.0);
  ASSERT_TRUE(truth.update());
  const double c = std::cos(M_PI / 4);
  EXPECT_NEAR(truth.whole().com_m.x(), (-0.74 + 1.0 + 4.0 * (0.4 + 0.15 * c)) / 45.0, 1e-12);
  EXPECT_NEAR(truth.whole().com_m.z(), (12.95 + 2.4 + 4.0 * (0.6 + 0.15 * c)) / 45.0, 1e-12);
  truth.followTrajectory(t, 2.0);
  ASSERT_EQ(truth.updatePlant(plant), "");
  EXPECT_NEAR(plant.model().params.mass_kg, 45.0, 1e-12);
  EXPECT_NEAR(plant.model().params.cog_m.x(), 1.86 / 45.0, 1e-12);
  EXPECT_NEAR(plant.model().params.cog_m.z(), 18.35 / 45.0, 1e-12);
  // Held after the end: no recomputation.
  truth.followTrajectory(t, 3.0);
  EXPECT_FALSE(truth.update());

  // 2 kg at the forearm's tip (0.3, 0, 0) in its frame: at (0.4, 0, 0.9) in base_link now.
  ASSERT_EQ(truth.setPayload("forearm", pointMass(2.0, {0.3, 0.0, 0.0})), "");
  ASSERT_TRUE(truth.update());
  EXPECT_NEAR(truth.whole().mass_kg, 47.0, 1e-12);
  EXPECT_NEAR(truth.whole().com_m.x(), (1.86 + 0.8) / 47.0, 1e-12);
  EXPECT_NEAR(truth.whole().com_m.z(), (18.35 + 1.8) / 47.0, 1e-12);
  // The arm stretched again: the payload at (0.7, 0, 0.6).
  truth.followTrajectory(t, 0.0);
  ASSERT_TRUE(truth.update());
  EXPECT_NEAR(truth.whole().com_m.x(), (2.46 + 1.4) / 47.0, 1e-12);
  EXPECT_NEAR(truth.whole().com_m.z(), (17.75 + 1.2) / 47.0, 1e-12);

  // Refusals: an unknown frame, a bad body, the 17th payload.
  EXPECT_EQ(truth.setPayload("tray", pointMass(1.0, Eigen::Vector3d::Zero())),
            "payload tray: unknown frame (base_link or a link of robot_description)");
  EXPECT_EQ(truth.setPayload("base_link", pointMass(-2.0, Eigen::Vector3d::Zero())),
            "payload base_link mass: must be a finite number >= 0 (got -2)");
  EXPECT_EQ(truth.setPayload("", pointMass(1.0, Eigen::Vector3d::Zero())), "payload: frame_id must not be empty");
  EXPECT_EQ(truth.payloadCount(), 1);
  // The plant refuses a CoG below the floor and keeps its mass properties.
  EXPECT_EQ(plant.setMassProperties(45.0, Eigen::Vector3d(0.0, 0.0, -0.1), 20.0),
            "plant cog z: must be >= 0 (height above the floor, got -0.100000)");
  EXPECT_NEAR(plant.model().params.cog_m.z(), 18.35 / 45.0, 1e-12);
}

TEST(SimMassTruth, UpdatesBetweenStepsAllocateNothing) {
  const KinematicTree tree = ethonArmTree();
  const std::vector<std::string> arm =
      sim::armJointNames(tree, {"wheel_1_joint", "wheel_2_joint", "wheel_3_joint"});
  sim::ArmTrajectory t;
  ASSERT_EQ(sim::buildArmTrajectory(tree, arm,
                                    {{0.0, {}}, {0.5, {{"shoulder_yaw_joint", 1.0}, {"elbow_joint", -1.0}}}}, t),
            "");
  sim::MassTruth truth(tree);
  ASSERT_EQ(truth.setPayload("forearm", pointMass(2.0, {0.3, 0.0, 0.0})), "");
  RigidBodyPlant plant(sim_test::buildModel(sim_test::ethonParams()), sim::PlantParams{});
  int updates = 0;
  const long allocations = kiwi_test::allocationsDuring([&] {
    for (int k = 0; k < 1000; ++k) {
      truth.followTrajectory(t, 1e-3 * k);
      if (truth.updatePlant(plant).empty()) ++updates;
      plant.step(1e-3, Eigen::Vector3d::Zero());
    }
  });
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(updates, 1000);
  EXPECT_NEAR(plant.model().params.mass_kg, 47.0, 1e-12);
}

}  // namespace
}  // namespace kiwi_controller
