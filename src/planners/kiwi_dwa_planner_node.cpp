// kiwi_dwa_planner: the dynamic window approach inside the limits the controller publishes
// (kiwi_controller/limits: velocity_space, acceleration_space at the measured twist).
// Topics and common params: PlannerNodeIo (planner_ros_common.hpp). DWA params under
// ~dwa/, named as the fields of DwaParams: horizon_s, sim_step_s, samples_vx, samples_vy,
// samples_w, robot_radius_m, safety_margin_m, clearance_cap_m, weight_progress,
// weight_clearance, weight_speed, weight_overspeed, weight_rotation, weight_facing,
// braking_fraction, braking_margin.
#include "kiwi_controller/planners/dwa_planner.hpp"
#include "kiwi_controller/planners/kinematic_robot.hpp"
#include "planner_ros_common.hpp"

#include <ros/ros.h>

using namespace kiwi_controller;
using namespace kiwi_controller::planners;

namespace {
const char* const kSummary = R"(  The dynamic window approach inside the limits the controller publishes (velocity space,
  acceleration space at the measured twist), driving a goal sequence along global paths.
)";
const char* const kOwnParams = R"(  ~dwa/* (horizon, samples_vx, robot_radius, ...): docs/planners.md "DWA".
)";
}  // namespace

int main(int argc, char** argv) {
  const RenamedParams renamed{{"horizon", "horizon_s"}, {"sim_step", "sim_step_s"}, {"robot_radius", "robot_radius_m"},
                              {"safety_margin", "safety_margin_m"}, {"clearance_cap", "clearance_cap_m"}};
  PlannerNodeStart start = startPlannerNode(
      argc, argv, {"kiwi_dwa_planner", kSummary, kOwnParams, "dwa", renamed, DwaParams().robot_radius_m, DwaParams().safety_margin_m});
  if (start.exit_code >= 0) return start.exit_code;
  PlannerNodeIo& io = *start.io;
  DwaParams p;
  p.control_period_s = io.controlPeriod();
  p.goal_tolerance_m = io.goalTolerance();
  ros::NodeHandle d(*start.pnh, "dwa");
  d.param("horizon_s", p.horizon_s, p.horizon_s);
  d.param("sim_step_s", p.sim_step_s, p.sim_step_s);
  d.param("samples_vx", p.samples_vx, p.samples_vx);
  d.param("samples_vy", p.samples_vy, p.samples_vy);
  d.param("samples_w", p.samples_w, p.samples_w);
  d.param("robot_radius_m", p.robot_radius_m, p.robot_radius_m);
  d.param("safety_margin_m", p.safety_margin_m, p.safety_margin_m);
  d.param("crawl_margin_m", p.crawl_margin_m, p.crawl_margin_m);
  d.param("margin_speed_mps", p.margin_speed_mps, p.margin_speed_mps);
  d.param("clearance_cap_m", p.clearance_cap_m, p.clearance_cap_m);
  d.param("weight_progress", p.weight_progress, p.weight_progress);
  d.param("weight_clearance", p.weight_clearance, p.weight_clearance);
  d.param("weight_speed", p.weight_speed, p.weight_speed);
  d.param("weight_overspeed", p.weight_overspeed, p.weight_overspeed);
  d.param("weight_rotation", p.weight_rotation, p.weight_rotation);
  d.param("weight_facing", p.weight_facing, p.weight_facing);
  d.param("braking_fraction", p.braking_fraction, p.braking_fraction);
  d.param("braking_margin", p.braking_margin, p.braking_margin);
  const std::string error = validate(p);
  if (!error.empty()) {
    ROS_FATAL("kiwi_dwa_planner: ~%s", error.c_str());
    return 1;
  }
  ROS_INFO("kiwi_dwa_planner: horizon %.2f s, %dx%dx%d samples, radius %.2f m + %.2f m margin", p.horizon_s,
           p.samples_vx, p.samples_vy, p.samples_w, p.robot_radius_m, p.safety_margin_m);
  DwaPlanner dwa(p);
  PlannerStep step = dwaPlannerStep(dwa);
  io.run([&](const PlannerNodeIo::Inputs& in, PlannerNodeIo::Outputs& out) { step(in, out); },
         [](const std::string&) {});
  return 0;
}
