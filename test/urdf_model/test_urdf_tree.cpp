// URDF → KinematicTree → the whole robot's mass properties (src/urdf_model): the hand-computed
// trees of test/core/test_mass_properties.cpp written as URDF, config/ethon.urdf against
// config/ethon.yaml, and the refusal lines.
#include "kiwi_controller/core/mass_properties.hpp"
#include "kiwi_controller/urdf_model/urdf_tree.hpp"
#include "support/ethon.hpp"
#include "support/files.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace kiwi_controller;

namespace {

constexpr double kTol = 1e-12;

// base_link: 30 kg, CoM (0, 0, h), diag(1.5, 1.5, 2.0); then `rest` (joints and links).
std::string robot(double base_com_height_m, const std::string& rest) {
  return "<robot name=\"t\"><link name=\"base_link\"><inertial><origin xyz=\"0 0 " +
         std::to_string(base_com_height_m) +
         "\"/><mass value=\"30\"/><inertia ixx=\"1.5\" ixy=\"0\" ixz=\"0\" iyy=\"1.5\" iyz=\"0\" izz=\"2.0\"/>"
         "</inertial></link>" + rest + "</robot>";
}

std::string link(const std::string& name, const std::string& inertial) {
  return "<link name=\"" + name + "\">" + inertial + "</link>";
}

std::string inertial(const std::string& xyz, double mass, const std::string& inertia, const std::string& rpy = "0 0 0") {
  return "<inertial><origin xyz=\"" + xyz + "\" rpy=\"" + rpy + "\"/><mass value=\"" + std::to_string(mass) +
         "\"/><inertia " + inertia + "/></inertial>";
}

std::string joint(const std::string& name, const std::string& type, const std::string& parent, const std::string& child,
                  const std::string& xyz, const std::string& axis, const std::string& extra = "") {
  return "<joint name=\"" + name + "\" type=\"" + type + "\"><parent link=\"" + parent + "\"/><child link=\"" + child +
         "\"/><origin xyz=\"" + xyz + "\" rpy=\"0 0 0\"/><axis xyz=\"" + axis + "\"/>" +
         "<limit lower=\"-3\" upper=\"3\" effort=\"10\" velocity=\"1\"/>" + extra + "</joint>";
}

KinematicTree treeOrDie(const std::string& xml) {
  const UrdfTreeResult r = kinematicTreeFromUrdf(xml);
  EXPECT_TRUE(r.ok()) << r.error;
  return r.tree;
}

RigidBody at(const KinematicTree& tree, const std::vector<std::string>& names, const std::vector<double>& positions) {
  std::vector<double> q(tree.joint_names.size(), 0.0);
  EXPECT_EQ(applyJointStates(tree, names, positions, q), "");
  MassPropertiesWorkspace ws(tree);
  RigidBody out;
  EXPECT_TRUE(computeMassProperties(tree, q, ws, out));
  return out;
}

const std::string kBlock = "ixx=\"0.02\" ixy=\"0\" ixz=\"0\" iyy=\"0.02\" iyz=\"0\" izz=\"0.01\"";

}  // namespace

TEST(UrdfMassProperties, PrismaticLift) {
  const KinematicTree tree = treeOrDie(robot(0.25, joint("lift_joint", "prismatic", "base_link", "block", "0.1 0 0.5", "0 0 1") +
                                                    link("block", inertial("0 0 0", 5.0, kBlock))));
  ASSERT_EQ(tree.joint_names, std::vector<std::string>{"lift_joint"});
  const RigidBody up = at(tree, {"lift_joint"}, {0.3});
  EXPECT_NEAR(up.mass_kg, 35.0, kTol);
  EXPECT_NEAR(up.com_m.x(), 1.0 / 70.0, kTol);
  EXPECT_NEAR(up.com_m.z(), 11.5 / 35.0, kTol);
  EXPECT_NEAR(up.inertia_about_com_kgm2(2, 2), 2.01 + 3.0 / 70.0, kTol);
}

TEST(UrdfMassProperties, RevoluteShoulderWithRotatedInertial) {
  // The 2 kg box's long axis (0.2 m) given along the inertial frame's y, turned by yaw −90°
  // onto the link's x: the same body as the core test's.
  const std::string box_along_y = "ixx=\"0.0070833333333333333\" ixy=\"0\" ixz=\"0\" iyy=\"0.00083333333333333333\" iyz=\"0\" izz=\"0.0070833333333333333\"";
  const KinematicTree tree = treeOrDie(robot(0.3, joint("shoulder", "revolute", "base_link", "arm", "0 0 0.6", "0 0 1") +
                                                   link("arm", inertial("0.6 0 0", 2.0, box_along_y, "0 0 -1.5707963267948966"))));
  const double mu = 60.0 / 32.0;
  const double izz = 2.0 + 2.0 * 0.0425 / 12.0 + mu * 0.36;
  const RigidBody at0 = at(tree, {"shoulder"}, {0.0});
  EXPECT_NEAR(at0.com_m.x(), 0.0375, kTol);
  EXPECT_NEAR(at0.com_m.y(), 0.0, kTol);
  EXPECT_NEAR(at0.inertia_about_com_kgm2(2, 2), izz, 1e-9);
  EXPECT_NEAR(at0.inertia_about_com_kgm2(0, 0), 1.5 + 2.0 * 0.005 / 12.0 + mu * 0.09, 1e-9);
  const RigidBody at90 = at(tree, {"shoulder"}, {M_PI / 2});
  EXPECT_NEAR(at90.com_m.x(), 0.0, kTol);
  EXPECT_NEAR(at90.com_m.y(), 0.0375, kTol);
  EXPECT_NEAR(at90.com_m.z(), 0.31875, kTol);
  EXPECT_NEAR(at90.inertia_about_com_kgm2(2, 2), izz, 1e-9);
}

TEST(UrdfMassProperties, FixedPayloadAndAFootprintRoot) {
  // base_footprint is the root, base_link 0.05 m above it; the payload (20 kg) is fixed at
  // (0.1, 0, 0.8) in base_link; the result is in base_link.
  const std::string xml =
      "<robot name=\"t\"><link name=\"base_footprint\"/>" +
      joint("footprint_joint", "fixed", "base_footprint", "base_link", "0 0 0.05", "1 0 0") +
      "<link name=\"base_link\">" + inertial("-0.02 0.02 0.35", 37.0, "ixx=\"12\" ixy=\"0\" ixz=\"0\" iyy=\"12\" iyz=\"0\" izz=\"20\"") +
      "</link>" + joint("tray_joint", "fixed", "base_link", "tray", "0.1 0 0.8", "1 0 0") +
      link("tray", inertial("0 0 0", 20.0, "ixx=\"0.2\" ixy=\"0\" ixz=\"0\" iyy=\"0.2\" iyz=\"0\" izz=\"0.1\"")) + "</robot>";
  const KinematicTree tree = treeOrDie(xml);
  EXPECT_TRUE(tree.joint_names.empty());
  EXPECT_NEAR(tree.root_in_base.translation().z(), -0.05, kTol);
  const RigidBody whole = at(tree, {}, {});
  EXPECT_NEAR(whole.mass_kg, 57.0, kTol);
  EXPECT_NEAR(whole.com_m.x(), 1.26 / 57.0, kTol);
  EXPECT_NEAR(whole.com_m.y(), 0.74 / 57.0, kTol);
  EXPECT_NEAR(whole.com_m.z(), 28.95 / 57.0, kTol);
  EXPECT_NEAR(whole.inertia_about_com_kgm2(2, 2), 20.1 + 740.0 / 57.0 * 0.0148, kTol);
}

TEST(UrdfMassProperties, MimicJointFollowsItsSource) {
  // Two 1 kg fingers: the second mimics the first with multiplier −1 (a symmetric gripper):
  // opening both by 0.05 m keeps the CoG on the centre line.
  const std::string finger = inertial("0 0 0", 1.0, "ixx=\"0.001\" ixy=\"0\" ixz=\"0\" iyy=\"0.001\" iyz=\"0\" izz=\"0.001\"");
  const KinematicTree tree = treeOrDie(
      robot(0.3, joint("left", "prismatic", "base_link", "finger_l", "0.2 0.01 0.5", "0 1 0") + link("finger_l", finger) +
                     joint("right", "prismatic", "base_link", "finger_r", "0.2 -0.01 0.5", "0 1 0",
                           "<mimic joint=\"left\" multiplier=\"-1\" offset=\"0\"/>") +
                     link("finger_r", finger)));
  EXPECT_EQ(tree.joint_names, std::vector<std::string>{"left"});
  EXPECT_EQ(tree.mimic_joint_names, std::vector<std::string>{"right"});
  const RigidBody open = at(tree, {"left", "right"}, {0.05, -0.05});  // the mimic's value is ignored
  EXPECT_NEAR(open.com_m.y(), 0.0, kTol);
  // Fingers at y = ±0.06 about the CoG line: Izz gains 2 · 1 · 0.06² over their own 0.002,
  // plus the x offset μ 0.2², μ = 30 · 2 / 32, and the base's 2.0.
  EXPECT_NEAR(open.inertia_about_com_kgm2(2, 2), 2.0 + 0.002 + 2.0 * 0.0036 + 60.0 / 32.0 * 0.04, kTol);
}

TEST(UrdfMassProperties, EthonUrdfIsTheYamlRobot) {
  // config/ethon.urdf has no moving joints but its wheels (no inertial): the YAML robot.
  const RobotParams yaml = kiwi_test::ethonParams();
  const UrdfTreeResult r = kinematicTreeFromUrdf(kiwi_test::readFile(kiwi_test::sourcePath("config/ethon.urdf")));
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.tree.joint_names, (std::vector<std::string>{"wheel_1_joint", "wheel_2_joint", "wheel_3_joint"}));
  MassPropertiesWorkspace ws(r.tree);
  RigidBody whole;
  for (const double wheel_angle : {0.0, 1.3}) {
    ASSERT_TRUE(computeMassProperties(r.tree, std::vector<double>(3, wheel_angle), ws, whole));
    const RobotParams from_urdf = applyMassProperties(yaml, whole);
    EXPECT_NEAR(from_urdf.mass_kg, yaml.mass_kg, 1e-9);
    EXPECT_NEAR(from_urdf.mass_kg, 37.0, 1e-9);
    EXPECT_NEAR((from_urdf.cog_m - yaml.cog_m).cwiseAbs().maxCoeff(), 0.0, 1e-9);
    EXPECT_NEAR(from_urdf.cog_m.z(), 0.35, 1e-9);
    EXPECT_NEAR(from_urdf.inertia_z_kgm2, yaml.inertia_z_kgm2, 1e-9);
    EXPECT_NEAR(from_urdf.inertia_z_kgm2, 20.0, 1e-9);
  }
}

TEST(UrdfMassProperties, RefusalLines) {
  const auto error = [](const std::string& xml) { return kinematicTreeFromUrdf(xml).error; };
  const std::string block = inertial("0 0 0", 5.0, kBlock);
  EXPECT_EQ(error(robot(0.25, joint("lift_joint", "prismatic", "base_link", "block", "0 0 0.5", "0 0 1") +
                                  link("block", inertial("0 0 0", -1.0, kBlock)))),
            "robot_description: link block <inertial> mass: must be a finite number >= 0 (got -1)");
  EXPECT_EQ(error(robot(0.25, joint("lift_joint", "prismatic", "base_link", "block", "0 0 0.5", "0 0 1") +
                                  link("block", inertial("0 0 0", 5.0, "ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"-0.5\"")))),
            "robot_description: link block <inertial> inertia: must be positive semi-definite (smallest principal moment -0.5)");
  EXPECT_EQ(error(robot(0.25, joint("lift_joint", "prismatic", "base_link", "block", "0 0 0.5", "0 0 1") +
                                  link("block", inertial("0 0 0", 5.0, "ixx=\"1\" ixy=\"2\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"")))),
            "robot_description: link block <inertial> inertia: must be positive semi-definite (smallest principal moment -1)");
  // NaN: urdfdom drops that <inertial> (and returns the model): refused, naming the link.
  const std::string nan_line = error(robot(0.25, joint("lift_joint", "prismatic", "base_link", "block", "0 0 0.5", "0 0 1") +
                                                     "<link name=\"block\"><inertial><mass value=\"nan\"/><inertia " + kBlock +
                                                     "/></inertial></link>"));
  EXPECT_EQ(nan_line, "robot_description: urdfdom dropped an element it could not parse (Inertial: mass [nan] is not a "
                      "float; Could not parse inertial element for Link [block])");
  EXPECT_EQ(error(robot(0.25, joint("free", "floating", "base_link", "block", "0 0 0.5", "0 0 1") + link("block", block))),
            "robot_description: joint free: floating joints are not supported (joint_states gives no pose for them; "
            "attach a free body as a payload)");
  EXPECT_EQ(error(robot(0.25, joint("slide", "planar", "base_link", "block", "0 0 0.5", "0 0 1") + link("block", block))),
            "robot_description: joint slide: planar joints are not supported (joint_states gives no pose for them; "
            "attach a free body as a payload)");
  EXPECT_EQ(error(robot(0.25, "")).empty(), true);
  EXPECT_EQ(kinematicTreeFromUrdf(robot(0.25, ""), "chassis").error, "robot_description: no link 'chassis'");
  // base_link below a moving joint: its frame would move.
  EXPECT_EQ(error("<robot name=\"t\"><link name=\"mast\"/>" + joint("turn", "continuous", "mast", "base_link", "0 0 0", "0 0 1") +
                  "<link name=\"base_link\"/></robot>"),
            "robot_description: joint turn: between the root and base_link only fixed joints are supported (base_link "
            "must not move in the tree)");
  EXPECT_EQ(error("not xml").rfind("robot_description: not a valid URDF (urdfdom: ", 0), 0u);

  // An update naming a joint the tree does not have.
  const KinematicTree tree = treeOrDie(robot(0.25, joint("lift_joint", "prismatic", "base_link", "block", "0.1 0 0.5", "0 0 1") +
                                                    link("block", block)));
  std::vector<double> q(1, 0.0);
  EXPECT_EQ(applyJointStates(tree, {"lift_joint", "elbow"}, {0.1, 0.2}, q),
            "joint_states: unknown joint 'elbow' (not a moving joint of the robot's tree)");
  EXPECT_EQ(q[0], 0.0);
}

TEST(UrdfMassProperties, EthonArmAtTwoConfigurations) {
  // config/ethon_arm.urdf: Ethon (37 kg, CoG (−0.02, 0.02, 0.35), I_z 20) with a 4 kg upper arm
  // on a shoulder yaw at (0.1, 0, 0.6) and a 4 kg forearm on an elbow (about y) 0.3 m out.
  const RobotParams yaml = kiwi_test::ethonParams();
  const UrdfTreeResult r = kinematicTreeFromUrdf(kiwi_test::readFile(kiwi_test::sourcePath("config/ethon_arm.urdf")));
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.tree.joint_names, (std::vector<std::string>{"shoulder_yaw_joint", "wheel_1_joint", "wheel_2_joint",
                                                          "wheel_3_joint", "elbow_joint"}));
  const Eigen::Vector2d base_xy(-0.02, 0.02);
  // Horizontal parallel-axis terms about the combined CoG (x, y), for the CoMs listed.
  const auto spread = [&](const Eigen::Vector2d& c, const Eigen::Vector2d& upper, const Eigen::Vector2d& fore) {
    return 37.0 * (base_xy - c).squaredNorm() + 4.0 * (upper - c).squaredNorm() + 4.0 * (fore - c).squaredNorm();
  };
  {
    // Stretched forward: upper arm CoM (0.25, 0, 0.6), forearm CoM (0.55, 0, 0.6).
    const RigidBody whole = at(r.tree, {"shoulder_yaw_joint", "elbow_joint"}, {0.0, 0.0});
    const RobotParams p = applyMassProperties(yaml, whole);
    EXPECT_NEAR(p.mass_kg, 45.0, kTol);
    EXPECT_NEAR(p.cog_m.x(), 2.46 / 45.0, kTol);  // (−0.74 + 1.0 + 2.2) / 45 = 0.05467
    EXPECT_NEAR(p.cog_m.y(), 0.74 / 45.0, kTol);
    EXPECT_NEAR(p.cog_m.z(), 17.75 / 45.0, kTol);  // (12.95 + 8 · 0.6) / 45
    const Eigen::Vector2d c(2.46 / 45.0, 0.74 / 45.0);
    // Own I_z: 20, 4 (0.3² + 0.08²)/12, 4 (0.3² + 0.06²)/12; the arm adds 1.343 about the CoG.
    EXPECT_NEAR(p.inertia_z_kgm2, 20.0 + 0.0321333333333333 + 0.0312 + spread(c, {0.25, 0.0}, {0.55, 0.0}), 1e-9);
    EXPECT_NEAR(p.inertia_z_kgm2, 21.4062844444444, 1e-9);
    EXPECT_EQ(validate(p), "");
    EXPECT_TRUE(buildRobotModel(p).ok());
  }
  {
    // Shoulder 90° (to the left), elbow −90° (forearm up): upper arm CoM (0.1, 0.15, 0.6),
    // forearm CoM (0.1, 0.3, 0.75), its long axis vertical (own I_z 4 (0.06² + 0.06²)/12).
    const RigidBody whole = at(r.tree, {"shoulder_yaw_joint", "elbow_joint", "wheel_1_joint"}, {M_PI / 2, -M_PI / 2, 2.0});
    const RobotParams p = applyMassProperties(yaml, whole);
    EXPECT_NEAR(p.mass_kg, 45.0, kTol);
    EXPECT_NEAR(p.cog_m.x(), 0.06 / 45.0, kTol);   // (−0.74 + 0.4 + 0.4) / 45
    EXPECT_NEAR(p.cog_m.y(), 2.54 / 45.0, kTol);   // (0.74 + 0.6 + 1.2) / 45
    EXPECT_NEAR(p.cog_m.z(), 18.35 / 45.0, kTol);  // (12.95 + 2.4 + 3.0) / 45
    const Eigen::Vector2d c(0.06 / 45.0, 2.54 / 45.0);
    EXPECT_NEAR(p.inertia_z_kgm2, 20.0 + 0.0321333333333333 + 0.0024 + spread(c, {0.1, 0.15}, {0.1, 0.3}), 1e-9);
    EXPECT_NEAR(p.inertia_z_kgm2, 20.4506844444444, 1e-9);
    EXPECT_EQ(validate(p), "");
  }
}
