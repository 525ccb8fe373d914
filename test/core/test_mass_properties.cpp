// Mass properties (core/mass_properties.hpp) against hand-computed values: a prismatic lift,
// a revolute shoulder, a fixed payload; the refusal lines.
#include "kiwi_controller/core/mass_properties.hpp"
#include "support/serial_arm.hpp"
#include "test_robots.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using namespace kiwi_controller;
using kiwi_test::boxInertia;

namespace {

constexpr double kTol = 1e-12;

RigidBody body(double mass_kg, const Eigen::Vector3d& com_m, const Eigen::Matrix3d& inertia) {
  RigidBody b;
  b.mass_kg = mass_kg;
  b.com_m = com_m;
  b.inertia_about_com_kgm2 = inertia;
  return b;
}

// base_link: 30 kg, CoM (0, 0, h), inertia diag(1.5, 1.5, 2.0) about it.
TreeLink baseLink(double com_height_m) {
  TreeLink base;
  base.name = "base_link";
  base.inertial = body(30.0, Eigen::Vector3d(0, 0, com_height_m), Eigen::Vector3d(1.5, 1.5, 2.0).asDiagonal());
  return base;
}

TreeLink child(const std::string& name, JointType type, const Eigen::Vector3d& origin, const Eigen::Vector3d& axis,
               int position_index, const RigidBody& inertial) {
  TreeLink l;
  l.name = name;
  l.parent = 0;
  l.joint_name = name + "_joint";
  l.joint_type = type;
  l.joint_origin.translation() = origin;
  l.axis = axis;
  l.position_index = position_index;
  l.inertial = inertial;
  return l;
}

RigidBody compute(const KinematicTree& tree, const std::vector<double>& q) {
  EXPECT_EQ(validate(tree), "");
  MassPropertiesWorkspace ws(tree);
  RigidBody out;
  EXPECT_TRUE(computeMassProperties(tree, q, ws, out));
  return out;
}

// A prismatic lift (axis z, origin (0.1, 0, 0.5)) raising a 5 kg block (diag 0.02, 0.02,
// 0.01) on the 30 kg base (CoM 0.25 m up).
KinematicTree liftTree() {
  KinematicTree tree;
  tree.links.push_back(baseLink(0.25));
  tree.links.push_back(child("lift", JointType::kPrismatic, {0.1, 0, 0.5}, Eigen::Vector3d::UnitZ(), 0,
                             body(5.0, Eigen::Vector3d::Zero(), Eigen::Vector3d(0.02, 0.02, 0.01).asDiagonal())));
  tree.joint_names = {"lift_joint"};
  return tree;
}

}  // namespace

TEST(MassProperties, PrismaticLiftRaisesTheCogNotIz) {
  const KinematicTree tree = liftTree();
  const RigidBody down = compute(tree, {0.0});
  const RigidBody up = compute(tree, {0.3});
  // Mass 35; CoG x = 5 · 0.1 / 35 = 1/70; z = (30 · 0.25 + 5 · 0.8) / 35 = 11.5/35.
  EXPECT_NEAR(up.mass_kg, 35.0, kTol);
  EXPECT_NEAR(up.com_m.x(), 1.0 / 70.0, kTol);
  EXPECT_NEAR(up.com_m.y(), 0.0, kTol);
  EXPECT_NEAR(up.com_m.z(), 11.5 / 35.0, kTol);
  EXPECT_NEAR(up.com_m.z() - down.com_m.z(), 5.0 * 0.3 / 35.0, kTol);
  // Izz = 2.0 + 0.01 + μ d², μ = 30 · 5 / 35, d = 0.1 (horizontal): 2.01 + 3/70, at any lift.
  EXPECT_NEAR(up.inertia_about_com_kgm2(2, 2), 2.01 + 3.0 / 70.0, kTol);
  EXPECT_NEAR(down.inertia_about_com_kgm2(2, 2), 2.01 + 3.0 / 70.0, kTol);
  // The full tensor: d = (0.1, 0, 0.55) up: Ixx = 1.52 + μ 0.55², Ixz = −μ 0.1 · 0.55.
  const double mu = 150.0 / 35.0;
  EXPECT_NEAR(up.inertia_about_com_kgm2(0, 0), 1.52 + mu * 0.55 * 0.55, kTol);
  EXPECT_NEAR(up.inertia_about_com_kgm2(1, 1), 1.52 + mu * (0.1 * 0.1 + 0.55 * 0.55), kTol);
  EXPECT_NEAR(up.inertia_about_com_kgm2(0, 2), -mu * 0.1 * 0.55, kTol);
  EXPECT_NEAR(up.inertia_about_com_kgm2(2, 0), -mu * 0.1 * 0.55, kTol);
  EXPECT_NEAR(up.inertia_about_com_kgm2(0, 1), 0.0, kTol);
}

TEST(MassProperties, RevoluteShoulderSwingsTheCog) {
  // Shoulder yaw at (0, 0, 0.6); a 2 kg box 0.2 × 0.05 × 0.05 m at 0.6 m reach.
  KinematicTree tree;
  tree.links.push_back(baseLink(0.3));
  const Eigen::Matrix3d box = boxInertia(2.0, 0.2, 0.05, 0.05);
  tree.links.push_back(child("arm", JointType::kRevolute, {0, 0, 0.6}, Eigen::Vector3d::UnitZ(), 0,
                             body(2.0, Eigen::Vector3d(0.6, 0, 0), box)));
  tree.joint_names = {"arm_joint"};
  const double mu = 30.0 * 2.0 / 32.0;
  // Izz = 2.0 + 2 (0.2² + 0.05²)/12 + μ 0.6², the same at 0° and 90°.
  const double izz = 2.0 + 2.0 * (0.04 + 0.0025) / 12.0 + mu * 0.36;
  const RigidBody at0 = compute(tree, {0.0});
  EXPECT_NEAR(at0.mass_kg, 32.0, kTol);
  EXPECT_NEAR(at0.com_m.x(), 1.2 / 32.0, kTol);  // 0.0375
  EXPECT_NEAR(at0.com_m.y(), 0.0, kTol);
  EXPECT_NEAR(at0.com_m.z(), (30.0 * 0.3 + 2.0 * 0.6) / 32.0, kTol);  // 0.31875
  EXPECT_NEAR(at0.inertia_about_com_kgm2(2, 2), izz, kTol);
  // Ixx: the box's own 2 (0.05² + 0.05²)/12, then μ (dy² + dz²), d = (0.6, 0, 0.3).
  EXPECT_NEAR(at0.inertia_about_com_kgm2(0, 0), 1.5 + 2.0 * 0.005 / 12.0 + mu * 0.09, kTol);
  const RigidBody at90 = compute(tree, {M_PI / 2});
  EXPECT_NEAR(at90.com_m.x(), 0.0, kTol);
  EXPECT_NEAR(at90.com_m.y(), 1.2 / 32.0, kTol);
  EXPECT_NEAR(at90.com_m.z(), 0.31875, kTol);
  EXPECT_NEAR(at90.inertia_about_com_kgm2(2, 2), izz, kTol);
  // The box's long axis now along y: its Ixx is 2 (0.2² + 0.05²)/12, d = (0, 0.6, 0.3).
  EXPECT_NEAR(at90.inertia_about_com_kgm2(0, 0), 1.5 + 2.0 * 0.0425 / 12.0 + mu * 0.45, kTol);
  EXPECT_NEAR(at90.inertia_about_com_kgm2(1, 1), 1.5 + 2.0 * 0.005 / 12.0 + mu * 0.09, kTol);
}

TEST(MassProperties, FixedPayloadOnEthon) {
  // The YAML robot (37 kg, CoG (−0.02, 0.02, 0.35), I_z 20) and 20 kg at (0.1, 0, 0.8).
  const RobotParams ethon = kiwi_test::ethonParams();
  const RigidBody robot = body(ethon.mass_kg, ethon.cog_m, Eigen::Vector3d(12.0, 12.0, ethon.inertia_z_kgm2).asDiagonal());
  PayloadSet payloads;
  Eigen::Isometry3d at = Eigen::Isometry3d::Identity();
  at.translation() = Eigen::Vector3d(0.1, 0.0, 0.8);
  ASSERT_EQ(payloads.set("tray", body(20.0, Eigen::Vector3d::Zero(), Eigen::Vector3d(0.2, 0.2, 0.1).asDiagonal()), at), "");
  const RigidBody whole = payloads.addTo(robot);
  EXPECT_NEAR(whole.mass_kg, 57.0, kTol);
  EXPECT_NEAR(whole.com_m.x(), 1.26 / 57.0, kTol);   // (37 · −0.02 + 20 · 0.1) / 57
  EXPECT_NEAR(whole.com_m.y(), 0.74 / 57.0, kTol);   // 37 · 0.02 / 57
  EXPECT_NEAR(whole.com_m.z(), 28.95 / 57.0, kTol);  // (37 · 0.35 + 20 · 0.8) / 57
  // Izz = 20 + 0.1 + μ (0.12² + 0.02²), μ = 37 · 20 / 57.
  EXPECT_NEAR(whole.inertia_about_com_kgm2(2, 2), 20.1 + 740.0 / 57.0 * 0.0148, kTol);

  const RobotParams loaded = applyMassProperties(ethon, whole);
  EXPECT_EQ(loaded.mass_kg, whole.mass_kg);
  EXPECT_EQ(loaded.cog_m, whole.com_m);
  EXPECT_NEAR(loaded.inertia_z_kgm2, 20.292140350877193, 1e-12);
  EXPECT_EQ(loaded.wheels.size(), 3u);
  EXPECT_EQ(loaded.friction_coefficient, ethon.friction_coefficient);
  EXPECT_EQ(validate(loaded), "");
  EXPECT_TRUE(buildRobotModel(loaded).ok());

  // The payload's frame turned 90° about z: its x inertia lies along base_link's y.
  at.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  ASSERT_EQ(payloads.set("tray", body(20.0, Eigen::Vector3d(0.05, 0, 0), Eigen::Vector3d(0.3, 0.2, 0.2).asDiagonal()), at), "");
  EXPECT_EQ(payloads.size(), 1);  // replaced, same frame id
  const RigidBody turned = payloads.addTo(body(0.0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero()));
  EXPECT_NEAR(turned.com_m.x(), 0.1, kTol);
  EXPECT_NEAR(turned.com_m.y(), 0.05, kTol);
  EXPECT_NEAR(turned.inertia_about_com_kgm2(0, 0), 0.2, kTol);
  EXPECT_NEAR(turned.inertia_about_com_kgm2(1, 1), 0.3, kTol);

  // A second payload, then mass 0 removes each by frame id.
  ASSERT_EQ(payloads.set("box", body(3.0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero()), Eigen::Isometry3d::Identity()), "");
  EXPECT_EQ(payloads.size(), 2);
  EXPECT_NEAR(payloads.addTo(robot).mass_kg, 60.0, kTol);
  EXPECT_EQ(payloads.set("tray", RigidBody{}, at), "");
  EXPECT_EQ(payloads.size(), 1);
  EXPECT_NEAR(payloads.addTo(robot).mass_kg, 40.0, kTol);
  EXPECT_EQ(payloads.set("box", RigidBody{}, at), "");
  EXPECT_EQ(payloads.size(), 0);
  const RigidBody bare = payloads.addTo(robot);
  EXPECT_EQ(bare.mass_kg, robot.mass_kg);
  EXPECT_EQ(bare.com_m, robot.com_m);
  EXPECT_EQ(bare.inertia_about_com_kgm2, robot.inertia_about_com_kgm2);
}

TEST(MassProperties, CombinationIsOrderFreeAndMassZeroIsNeutral) {
  const RigidBody a = body(3.0, {0.1, -0.2, 0.4}, Eigen::Vector3d(0.1, 0.2, 0.25).asDiagonal());
  const RigidBody b = body(7.0, {-0.3, 0.1, 0.2}, boxInertia(7.0, 0.3, 0.2, 0.1));
  const RigidBody ab = combineBodies(a, b), ba = combineBodies(b, a);
  EXPECT_NEAR((ab.inertia_about_com_kgm2 - ba.inertia_about_com_kgm2).cwiseAbs().maxCoeff(), 0.0, kTol);
  EXPECT_NEAR((ab.com_m - ba.com_m).norm(), 0.0, kTol);
  // Parallel-axis about the common CoM, reduced mass form: Izz = 0.25 + Izz_b + 2.1 (0.4² + 0.3²).
  EXPECT_NEAR(ab.inertia_about_com_kgm2(2, 2), 0.25 + 7.0 * 0.13 / 12.0 + 2.1 * 0.25, kTol);
  const RigidBody same = combineBodies(RigidBody{}, a);
  EXPECT_EQ(same.com_m, a.com_m);
  EXPECT_EQ(same.inertia_about_com_kgm2, a.inertia_about_com_kgm2);
  // The result is physical.
  EXPECT_EQ(validateRigidBody(ab, "ab"), "");
}

TEST(MassProperties, RefusalLines) {
  KinematicTree tree = liftTree();
  tree.links[1].inertial.mass_kg = -1.0;
  EXPECT_EQ(validate(tree), "link lift <inertial> mass: must be a finite number >= 0 (got -1)");
  tree.links[1].inertial.mass_kg = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(validate(tree), "link lift <inertial> mass: must be a finite number >= 0 (got nan)");
  tree.links[1].inertial.mass_kg = 5.0;
  tree.links[1].inertial.inertia_about_com_kgm2(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(validate(tree), "link lift <inertial> inertia: must be finite");
  tree.links[1].inertial.inertia_about_com_kgm2 = Eigen::Vector3d(1.0, 1.0, -0.5).asDiagonal();
  EXPECT_EQ(validate(tree), "link lift <inertial> inertia: must be positive semi-definite (smallest principal moment -0.5)");
  tree.links[1].inertial.inertia_about_com_kgm2 = Eigen::Vector3d(4.0, 4.0, 20.0).asDiagonal();
  EXPECT_EQ(validate(tree), "link lift <inertial> inertia: principal moments 4, 4, 20 violate the triangle inequality (20 > 4 + 4)");
  tree.links[1].inertial.inertia_about_com_kgm2 = Eigen::Vector3d(1.0, 1.0, 1.0).asDiagonal();
  tree.links[1].inertial.inertia_about_com_kgm2(0, 1) = 0.1;
  EXPECT_EQ(validate(tree), "link lift <inertial> inertia: must be symmetric");
  tree.links[1].inertial = body(0.0, Eigen::Vector3d::Zero(), Eigen::Vector3d(0.1, 0.1, 0.1).asDiagonal());
  EXPECT_EQ(validate(tree), "link lift <inertial> inertia: must be zero with mass 0");
  tree = liftTree();
  tree.links[1].axis = Eigen::Vector3d(0, 0, 2);
  EXPECT_EQ(validate(tree), "joint lift_joint axis: must be a unit vector");
  tree = liftTree();
  tree.links[1].position_index = 1;
  EXPECT_EQ(validate(tree), "joint lift_joint: position index 1 outside 0..0");
  tree = liftTree();
  tree.links[1].parent = 1;
  EXPECT_EQ(validate(tree), "link lift: parent index 1 must name an earlier link");
  tree = liftTree();

  // joint_states: an unknown joint, a NaN position, mismatched sizes; a refusal changes nothing.
  std::vector<double> q = {0.1};
  EXPECT_EQ(applyJointStates(tree, {"gripper_joint"}, {0.2}, q),
            "joint_states: unknown joint 'gripper_joint' (not a moving joint of the robot's tree)");
  EXPECT_EQ(applyJointStates(tree, {"lift_joint", "gripper_joint"}, {0.2, 0.0}, q),
            "joint_states: unknown joint 'gripper_joint' (not a moving joint of the robot's tree)");
  EXPECT_EQ(q[0], 0.1);
  EXPECT_EQ(applyJointStates(tree, {"lift_joint"}, {std::nan("")}, q),
            "joint_states: joint lift_joint position: must be finite (got nan)");
  EXPECT_EQ(applyJointStates(tree, {"lift_joint"}, {0.2, 0.3}, q), "joint_states: 1 names but 2 positions");
  EXPECT_EQ(applyJointStates(tree, {"lift_joint"}, {0.25}, q), "");
  EXPECT_EQ(q[0], 0.25);
  // computeMassProperties refuses a NaN or a wrong-size vector, leaving the output alone.
  MassPropertiesWorkspace ws(tree);
  RigidBody out = body(1.0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero());
  EXPECT_FALSE(computeMassProperties(tree, {std::nan("")}, ws, out));
  EXPECT_FALSE(computeMassProperties(tree, {0.1, 0.2}, ws, out));
  EXPECT_EQ(out.mass_kg, 1.0);

  // Payloads.
  PayloadSet payloads;
  EXPECT_EQ(payloads.set("tray", body(-2.0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero()), Eigen::Isometry3d::Identity()),
            "payload tray mass: must be a finite number >= 0 (got -2)");
  EXPECT_EQ(payloads.set("tray", body(2.0, Eigen::Vector3d::Zero(), Eigen::Vector3d(0.1, 0.1, 0.3).asDiagonal()),
                         Eigen::Isometry3d::Identity()),
            "payload tray inertia: principal moments 0.1, 0.1, 0.3 violate the triangle inequality (0.3 > 0.1 + 0.1)");
  EXPECT_EQ(payloads.set("", body(2.0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero()), Eigen::Isometry3d::Identity()),
            "payload: frame_id must not be empty");
  EXPECT_EQ(payloads.size(), 0);
  for (int i = 0; i < PayloadSet::kMaxPayloads; ++i)
    ASSERT_EQ(payloads.set("p" + std::to_string(i), body(1.0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero()),
                           Eigen::Isometry3d::Identity()),
              "");
  EXPECT_EQ(payloads.set("p16", body(1.0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero()), Eigen::Isometry3d::Identity()),
            "payload p16: at most 16 payloads");
  EXPECT_NEAR(payloads.addTo(RigidBody{}).mass_kg, 16.0, kTol);
}

TEST(MassProperties, SerialArmStretchedAndFolded) {
  // 10 links of 1 kg, 0.1 m each from (0, 0, 0.6): stretched along x, the arm's CoM is at
  // x = 0.5 (link i's CoM at 0.1 i + 0.05), so the whole CoG x = 10 · 0.5 / 40 = 0.125.
  const KinematicTree tree = kiwi_test::serialArm(10);
  const RigidBody stretched = compute(tree, std::vector<double>(10, 0.0));
  EXPECT_NEAR(stretched.mass_kg, 40.0, kTol);
  EXPECT_NEAR(stretched.com_m.x(), 0.125, kTol);
  EXPECT_NEAR(stretched.com_m.z(), (30.0 * 0.3 + 10.0 * 0.6) / 40.0, kTol);
  // The first joint (yaw) at 90°: the same CoG turned onto +y, Izz unchanged.
  std::vector<double> q(10, 0.0);
  q[0] = M_PI / 2;
  const RigidBody turned = compute(tree, q);
  EXPECT_NEAR(turned.com_m.x(), 0.0, kTol);
  EXPECT_NEAR(turned.com_m.y(), 0.125, kTol);
  EXPECT_NEAR(turned.inertia_about_com_kgm2(2, 2), stretched.inertia_about_com_kgm2(2, 2), 1e-12);
}
