// Live mass properties of the node without a roscore (src/node/live_model.cpp): the support
// polygon's margin with the CoG inside, on an edge and outside; the payload message's field
// checks; the bookkeeping of payloads through a frame resolver (tf in the node); joint_states
// with foreign names and NaN; the triple-buffer hand-off and the loop's switch.
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/node/live_model.hpp"
#include "kiwi_controller/urdf_model/urdf_tree.hpp"
#include "support/amplifier_rig.hpp"
#include "support/count_allocations.hpp"
#include "support/ethon.hpp"

#include "kiwi_controller/can/in_process_bus.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

using namespace kiwi_controller;
using namespace kiwi_controller::node;

namespace {

constexpr double kTol = 1e-12;

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

KinematicTree treeOf(const std::string& urdf_file) {
  const UrdfTreeResult t = kinematicTreeFromUrdf(readFile(kiwi_test::sourcePath(urdf_file)));
  EXPECT_TRUE(t.ok()) << t.error;
  return t.tree;
}

// tf stand-in: base_link, a "tray" frame 0.1 m forward and 0.8 m up, nothing else.
bool resolve(const std::string& frame, Eigen::Isometry3d& pose, std::string& why) {
  pose = Eigen::Isometry3d::Identity();
  if (frame == "base_link") return true;
  if (frame == "tray") {
    pose.translation() = Eigen::Vector3d(0.1, 0.0, 0.8);
    return true;
  }
  why = "no such frame";
  return false;
}

RigidBody pointMass(double m, const Eigen::Vector3d& at = Eigen::Vector3d::Zero()) {
  RigidBody b;
  b.mass_kg = m;
  b.com_m = at;
  return b;
}

}  // namespace

TEST(LiveModel, SupportMarginInsideOnTheEdgeAndOutside) {
  const RobotParams ethon = kiwi_test::ethonParams();  // contacts at 90°, 210°, 330° on r = 0.3
  // The centre: the inradius r / 2.
  EXPECT_NEAR(supportMargin_m(ethon.wheels, Eigen::Vector2d(0.0, 0.0)), 0.15, kTol);
  // Ethon's CoG (−0.02, 0.02): nearest the edge wheel 1 – wheel 2 (outward normal (−√3/2, 1/2)).
  EXPECT_NEAR(supportMargin_m(ethon.wheels, Eigen::Vector2d(-0.02, 0.02)), 0.15 - (0.01 * std::sqrt(3.0) + 0.01), kTol);
  // On the edge wheel 2 – wheel 3 (y = −0.15): margin 0, not supported.
  const double on_edge = supportMargin_m(ethon.wheels, Eigen::Vector2d(0.05, -0.15));
  EXPECT_NEAR(on_edge, 0.0, kTol);
  EXPECT_FALSE(cogSupported(0.0));
  EXPECT_TRUE(cogSupported(1e-9));
  // Outside, beyond wheel 3's contact (0.3 cos 30°, −0.15): minus the distance to that vertex.
  EXPECT_NEAR(supportMargin_m(ethon.wheels, Eigen::Vector2d(1.0, 0.0)),
              -std::hypot(1.0 - 0.3 * std::cos(M_PI / 6), 0.15), kTol);
  // Outside an edge: minus the distance to its line (below wheel 2 – wheel 3).
  EXPECT_NEAR(supportMargin_m(ethon.wheels, Eigen::Vector2d(0.0, -0.25)), -0.10, kTol);
  // 200 kg at (1.0, 0, 0.2) on Ethon: the CoG (199.26, 0.74) / 237 m is outside.
  const double x = (37.0 * -0.02 + 200.0) / 237.0, y = 37.0 * 0.02 / 237.0;
  EXPECT_LT(supportMargin_m(ethon.wheels, Eigen::Vector2d(x, y)), -0.5);
}

TEST(LiveModel, PayloadFieldsNameTheBadField) {
  RigidBody b = pointMass(1.0);
  const Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  EXPECT_EQ(payloadFromFields(NAN, origin, 0, 0, 0, 0, 0, 0, b), "inertia.m: must be a finite number >= 0 (got nan)");
  EXPECT_EQ(payloadFromFields(-2.0, origin, 0, 0, 0, 0, 0, 0, b), "inertia.m: must be a finite number >= 0 (got -2)");
  EXPECT_EQ(payloadFromFields(1.0, Eigen::Vector3d(0, NAN, 0), 0, 0, 0, 0, 0, 0, b), "inertia.com: must be finite");
  EXPECT_EQ(payloadFromFields(1.0, origin, 0, INFINITY, 0, 0, 0, 0, b), "inertia.ixy: must be finite (got inf)");
  EXPECT_EQ(payloadFromFields(1.0, origin, -1, 0, 0, 1, 0, 1, b).rfind("inertia inertia: must be positive semi-definite", 0),
            0u);
  EXPECT_EQ(b.mass_kg, 1.0);  // untouched by the refusals
  EXPECT_EQ(payloadFromFields(20.0, Eigen::Vector3d(0, 0, 0.1), 0.2, 0, 0, 0.2, 0, 0.1, b), "");
  EXPECT_EQ(b.mass_kg, 20.0);
  EXPECT_EQ(b.com_m, Eigen::Vector3d(0, 0, 0.1));
  EXPECT_EQ(b.inertia_about_com_kgm2(2, 2), 0.1);
  EXPECT_EQ(payloadFromFields(0.0, origin, 0, 0, 0, 0, 0, 0, b), "");  // mass 0: a removal
}

TEST(LiveModel, PayloadsByFrameThroughTheResolver) {
  const RobotParams ethon = kiwi_test::ethonParams();
  LiveMassModel live(ethon, treeOf("config/ethon.urdf"));
  const RigidBody alone = live.whole(resolve);
  EXPECT_EQ(alone.mass_kg, 37.0);
  EXPECT_NEAR((alone.com_m - Eigen::Vector3d(-0.02, 0.02, 0.35)).norm(), 0.0, kTol);
  EXPECT_NEAR(alone.inertia_about_com_kgm2(2, 2), 20.0, kTol);

  // 20 kg at (0, 0, 0.8) in base_link: 57 kg, CoG (−0.74, 0.74, 28.95) / 57,
  // I_z = 20 + μ (0.02² + 0.02²), μ = 37 · 20 / 57.
  ASSERT_EQ(live.setPayload("base_link", pointMass(20.0, Eigen::Vector3d(0, 0, 0.8)), resolve), "");
  RigidBody w = live.whole(resolve);
  EXPECT_NEAR(w.mass_kg, 57.0, kTol);
  EXPECT_NEAR(w.com_m.x(), -0.74 / 57.0, kTol);
  EXPECT_NEAR(w.com_m.y(), 0.74 / 57.0, kTol);
  EXPECT_NEAR(w.com_m.z(), 28.95 / 57.0, kTol);
  EXPECT_NEAR(w.inertia_about_com_kgm2(2, 2), 20.0 + 740.0 / 57.0 * 0.0008, kTol);

  // A second payload, in the resolved frame "tray" (0.1, 0, 0.8): 10 kg at its origin.
  ASSERT_EQ(live.setPayload("tray", pointMass(10.0), resolve), "");
  EXPECT_EQ(live.payloadCount(), 2);
  w = live.whole(resolve);
  EXPECT_NEAR(w.mass_kg, 67.0, kTol);
  EXPECT_NEAR(w.com_m.x(), (-0.74 + 1.0) / 67.0, kTol);
  // Replacing the base_link one (same frame id), 5 kg at the same point.
  ASSERT_EQ(live.setPayload("base_link", pointMass(5.0, Eigen::Vector3d(0, 0, 0.8)), resolve), "");
  EXPECT_EQ(live.payloadCount(), 2);
  EXPECT_NEAR(live.whole(resolve).mass_kg, 52.0, kTol);

  // Refused: an unknown frame, a negative mass, an empty frame id; the set holds.
  EXPECT_EQ(live.setPayload("nowhere", pointMass(3.0), resolve),
            "header.frame_id: 'nowhere' cannot be resolved to base_link (no such frame)");
  EXPECT_EQ(live.setPayload("tray", pointMass(-3.0), resolve),
            "inertia mass: must be a finite number >= 0 (got -3)");
  EXPECT_EQ(live.setPayload("", pointMass(3.0), resolve), "header.frame_id: must not be empty (base_link or a tf frame)");
  EXPECT_EQ(live.payloadCount(), 2);
  EXPECT_NEAR(live.whole(resolve).mass_kg, 52.0, kTol);

  // Mass 0 removes: back to the robot exactly.
  ASSERT_EQ(live.setPayload("base_link", pointMass(0.0), resolve), "");
  ASSERT_EQ(live.setPayload("tray", pointMass(0.0), resolve), "");
  EXPECT_EQ(live.payloadCount(), 0);
  w = live.whole(resolve);
  EXPECT_EQ(w.mass_kg, alone.mass_kg);
  EXPECT_EQ(w.com_m, alone.com_m);
  EXPECT_EQ(w.inertia_about_com_kgm2, alone.inertia_about_com_kgm2);
}

TEST(LiveModel, JointStatesIgnoreForeignNamesAndRefuseNaN) {
  LiveMassModel live(kiwi_test::ethonParams(), treeOf("config/ethon_arm.urdf"));
  // q = 0: the arm along +x at 0.6 m; 45 kg, x = (−0.74 + 4 · 0.25 + 4 · 0.55) / 45.
  RigidBody w = live.whole(resolve);
  EXPECT_NEAR(w.mass_kg, 45.0, kTol);
  EXPECT_NEAR(w.com_m.x(), 2.46 / 45.0, kTol);
  EXPECT_NEAR(w.com_m.y(), 0.74 / 45.0, kTol);
  EXPECT_NEAR(w.com_m.z(), 17.75 / 45.0, kTol);  // (37 · 0.35 + 8 · 0.6) / 45
  bool changed = true;
  // The node's own wheels and a joint of another robot part: ignored, nothing moves.
  EXPECT_EQ(live.applyJointStates({"wheel_1_joint", "camera_pan"}, {1.0, 0.3}, changed), "");
  EXPECT_NEAR(live.whole(resolve).com_m.x(), 2.46 / 45.0, kTol);
  // Shoulder yaw 90°: the arm along +y; x = (−0.74 + 0.4 + 0.4) / 45, y = (0.74 + 0.6 + 1.8) / 45.
  EXPECT_EQ(live.applyJointStates({"camera_pan", "shoulder_yaw_joint"}, {0.3, M_PI / 2}, changed), "");
  EXPECT_TRUE(changed);
  w = live.whole(resolve);
  EXPECT_NEAR(w.com_m.x(), 0.06 / 45.0, kTol);
  EXPECT_NEAR(w.com_m.y(), 3.14 / 45.0, kTol);
  EXPECT_EQ(live.applyJointStates({"shoulder_yaw_joint"}, {M_PI / 2}, changed), "");
  EXPECT_FALSE(changed);  // the same position again
  // A NaN position of a tree joint refuses the whole message.
  EXPECT_EQ(live.applyJointStates({"shoulder_yaw_joint", "elbow_joint"}, {0.0, NAN}, changed),
            "joint_states: joint elbow_joint position: must be finite (got nan)");
  EXPECT_FALSE(changed);
  EXPECT_NEAR(live.whole(resolve).com_m.y(), 3.14 / 45.0, kTol);
  EXPECT_EQ(live.applyJointStates({"a", "b"}, {0.0}, changed), "joint_states: 2 names but 1 positions");
}

TEST(LiveModel, FillKeepsTheLastGoodModelWhenTheCogLeavesTheSupport) {
  const RobotParams ethon = kiwi_test::ethonParams();
  LiveMassModel live(ethon, treeOf("config/ethon.urdf"));
  LiveModel slot;
  ASSERT_EQ(live.setPayload("base_link", pointMass(20.0, Eigen::Vector3d(0, 0, 0.8)), resolve), "");
  EXPECT_EQ(live.fill(live.whole(resolve), slot), "");
  EXPECT_TRUE(slot.supported);
  EXPECT_NEAR(slot.model.params.mass_kg, 57.0, kTol);
  EXPECT_NEAR(slot.model.params.inertia_z_kgm2, 20.0 + 740.0 / 57.0 * 0.0008, kTol);
  // The limiter's static loads follow: they sum to m g.
  EXPECT_NEAR(slot.model.static_load_N.sum(), 57.0 * ethon.gravity_mps2, 1e-9);

  ASSERT_EQ(live.setPayload("base_link", pointMass(200.0, Eigen::Vector3d(1.0, 0, 0.2)), resolve), "");
  const std::string why = live.fill(live.whole(resolve), slot);
  EXPECT_EQ(why.rfind("CoG (0.8408, 0.003122) m is outside the support polygon", 0), 0u) << why;
  EXPECT_FALSE(slot.supported);
  EXPECT_LT(slot.support_margin_m, 0.0);
  EXPECT_NEAR(slot.whole.mass_kg, 237.0, kTol);  // replaced the 20 kg (same frame id)
  EXPECT_NEAR(slot.model.params.mass_kg, 57.0, kTol);  // the last good model, to brake with

  ASSERT_EQ(live.setPayload("base_link", pointMass(0.0), resolve), "");
  EXPECT_EQ(live.fill(live.whole(resolve), slot), "");
  EXPECT_TRUE(slot.supported);
  EXPECT_EQ(slot.model.params.mass_kg, 37.0);
}

TEST(LiveModel, HandoffGivesTheNewestAndNeverTheSlotInUse) {
  ModelHandoff h;
  EXPECT_EQ(h.take(), nullptr);
  h.back().whole.mass_kg = 1.0;
  h.publish();
  h.back().whole.mass_kg = 2.0;
  h.publish();
  const LiveModel* in_use = h.take();
  ASSERT_NE(in_use, nullptr);
  EXPECT_EQ(in_use->whole.mass_kg, 2.0);  // the newest; the first was overwritten unread
  EXPECT_EQ(in_use->version, 2u);
  EXPECT_EQ(h.take(), nullptr);
  for (int k = 0; k < 5; ++k) {
    EXPECT_NE(&h.back(), in_use);
    h.back().whole.mass_kg = 10.0 + k;
    h.publish();
  }
  EXPECT_EQ(in_use->whole.mass_kg, 2.0);  // the writer never touched it
  const LiveModel* next = h.take();
  ASSERT_NE(next, nullptr);
  EXPECT_EQ(next->whole.mass_kg, 14.0);
  EXPECT_EQ(next->version, 7u);
}

TEST(LiveModel, TheLoopSwitchesModelAndSupportStopBetweenCycles) {
  can::InProcessBus bus;
  std::unique_ptr<can::Transport> end = bus.connect();
  const RobotModel start = kiwi_test::buildOrDie(kiwi_test::rigRobotParams());
  master::CanMaster can_master(kiwi_test::rigMasterConfig(), *end);
  master::DriveController controller(start, master::DriveControllerConfig{}, can_master);
  ModelHandoff h;
  EXPECT_EQ(applyModelHandoff(h, controller, 1.0), nullptr);
  EXPECT_EQ(&controller.model(), &start);

  LiveMassModel live(kiwi_test::rigRobotParams(), KinematicTree{});
  ASSERT_EQ(live.setPayload("base_link", pointMass(20.0, Eigen::Vector3d(0, 0, 0.8)), resolve), "");
  ASSERT_EQ(live.fill(live.whole(resolve), h.back()), "");
  h.publish();
  const LiveModel* used = applyModelHandoff(h, controller, 2.0);
  ASSERT_NE(used, nullptr);
  EXPECT_EQ(&controller.model(), &used->model);
  EXPECT_NEAR(controller.model().params.mass_kg, 57.0, kTol);
  EXPECT_FALSE(controller.supportStop());

  ASSERT_EQ(live.setPayload("base_link", pointMass(200.0, Eigen::Vector3d(1.0, 0, 0.2)), resolve), "");
  EXPECT_NE(live.fill(live.whole(resolve), h.back()), "");
  h.publish();
  used = applyModelHandoff(h, controller, 3.0);
  ASSERT_NE(used, nullptr);
  EXPECT_TRUE(controller.supportStop());
  EXPECT_NEAR(controller.model().params.mass_kg, 57.0, kTol);  // brakes with the last good one
}

// The numbers live_mass.test asserts on the node: Ethon's acceleration space at rest along
// +x, -x and +y, alone and with 20 kg at (0, 0, 0.8) in base_link (reserve of a unit rate).
TEST(LiveModel, TopPayloadShrinksTheAccelerationSpaceAtRest) {
  const RobotParams ethon = kiwi_test::ethonParams();
  LiveMassModel live(ethon, treeOf("config/ethon.urdf"));
  LiveModel alone, loaded;
  ASSERT_EQ(live.fill(live.whole(resolve), alone), "");
  ASSERT_EQ(live.setPayload("base_link", pointMass(20.0, Eigen::Vector3d(0, 0, 0.8)), resolve), "");
  ASSERT_EQ(live.fill(live.whole(resolve), loaded), "");
  HalfSpaceSet a, b;
  buildAccelerationSpace(alone.model, Twist::Zero(), ethon.usableFriction(), AccelerationSets{}, a);
  buildAccelerationSpace(loaded.model, Twist::Zero(), ethon.usableFriction(), AccelerationSets{}, b);
  // Tip-over and slip with the CoG 0.158 m higher and 20 kg more: the x reserve drops by 0.76203,
  // the y reserve by 0.87590 (live_mass_test.py checks the node's Limits against these).
  EXPECT_NEAR(castRay(a, Eigen::Vector3d::UnitX()).scale, 0.8112553548, 1e-9);
  EXPECT_NEAR(castRay(b, Eigen::Vector3d::UnitX()).scale, 0.6182026331, 1e-9);
  EXPECT_NEAR(castRay(b, -Eigen::Vector3d::UnitX()).scale / castRay(a, -Eigen::Vector3d::UnitX()).scale, 0.7620321141, 1e-9);
  EXPECT_NEAR(castRay(a, Eigen::Vector3d::UnitY()).scale, 0.8123157882, 1e-9);
  EXPECT_NEAR(castRay(b, Eigen::Vector3d::UnitY()).scale, 0.7115077094, 1e-9);
}

// The loop's side of the switch allocates nothing: 1000 switches, each model published by the
// writer (outside the count), taken and applied between two controller cycles.
TEST(LiveModel, TheLoopsSwitchAllocatesNothing) {
  can::InProcessBus bus;
  std::unique_ptr<can::Transport> end = bus.connect();
  const RobotModel start = kiwi_test::buildOrDie(kiwi_test::rigRobotParams());
  master::CanMaster can_master(kiwi_test::rigMasterConfig(), *end);
  master::DriveController controller(start, master::DriveControllerConfig{}, can_master);
  LiveMassModel live(kiwi_test::rigRobotParams(), KinematicTree{});
  ModelHandoff h;
  long allocations = 0;
  int switched = 0;
  for (int k = 0; k < 1000; ++k) {
    const double z = 0.3 + 0.5 * (k % 10) / 10.0;
    ASSERT_EQ(live.setPayload("base_link", pointMass(1.0 + k % 7, Eigen::Vector3d(0, 0, z)), resolve), "");
    ASSERT_EQ(live.fill(live.whole(resolve), h.back()), "");
    h.publish();
    allocations += kiwi_test::allocationsDuring([&] {
      if (applyModelHandoff(h, controller, 0.001 * k)) ++switched;
    });
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(switched, 1000);
  EXPECT_NEAR(controller.model().params.mass_kg, 37.0 + 1.0 + 999 % 7, 1e-12);
}
