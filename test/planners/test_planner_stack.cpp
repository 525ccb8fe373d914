// rostest: a planner (kiwi_dwa_planner or kiwi_nd_navigator, as /kiwi_planner) drives the
// simulated robot (kiwi_sim + kiwi_controller_node, simulated_robot.launch) through a goal sequence in
// the demo world (kiwi_world_sim). Asserts, with the numbers printed:
//  * the planner's status reaches "done" within ~timeout_s wall seconds;
//  * sim/collision was published (> 50 messages) and never true;
//  * sim/wheel_slip was published (> 500 messages) and no wheel ever slipped; no sim/tip_over;
//  * every cmd_vel lies inside the velocity half-spaces of the latest kiwi_controller/limits
//    received before it: max_j (n_j·q − b_j) ≤ ~velocity_tolerance_mps (default 0.005);
//  * its step from the measured twist q_m, as a rate over one planner period dt (~period_s),
//    lies inside the acceleration half-spaces of a limits message the planner could have
//    planned with: max_j (n_j·(q − q_m)/dt − b_j) ≤ ~accel_tolerance_mps2 (default 0.15).
//    First any message received during the last period before it (the planner planned with
//    one of them, not necessarily the newest; the controller moves q_m at 50 Hz in between).
//    Else, late: an older one received at most ~limits_age_window_s before it (default 0.5,
//    the planners' limits_max_age_s, beyond which they stop) and not older than the message
//    matched to the command before (a planner reads its limits in order). Under load a
//    starved planner's command arrives up to ~0.2 s after the limits it used (measured
//    with 4 busy loops on 2 cores); on a quiet machine no command is late. The late
//    commands and the oldest match are printed.
#include <kiwi_controller/Limits.h>

#include "support/stack_probe.hpp"

#include <geometry_msgs/Twist.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <std_msgs/String.h>

#include <algorithm>
#include <deque>
#include <cstdio>
#include <limits>
#include <string>

namespace {

double maxViolation(const std::vector<kiwi_controller::HalfSpace>& rows, double x, double y, double z, double scale_b) {
  double v = -std::numeric_limits<double>::infinity();
  for (const auto& r : rows) v = std::max(v, r.normal[0] * x + r.normal[1] * y + r.normal[2] * z - scale_b * r.offset);
  return v;
}

TEST(PlannerStack, ReachesGoalsInsideLimitsWithoutCollisionOrSlip) {
  ros::NodeHandle nh, pnh("~");
  double timeout_s = 80.0, period_s = 0.1, vel_tol = 0.005, acc_tol = 0.15, age_window_s = 0.5;
  std::string status_topic = "/kiwi_planner/status";
  pnh.param("timeout_s", timeout_s, timeout_s);
  pnh.param("period_s", period_s, period_s);
  pnh.param("velocity_tolerance_mps", vel_tol, vel_tol);
  pnh.param("accel_tolerance_mps2", acc_tol, acc_tol);
  pnh.param("limits_age_window_s", age_window_s, age_window_s);
  pnh.param("status_topic", status_topic, status_topic);

  kiwi_controller::Limits limits;
  bool have_limits = false;
  struct Received {
    long index;
    ros::WallTime at;
    kiwi_controller::Limits limits;
  };
  std::deque<Received> recent;  // those of the last age window
  long received = 0, last_matched = -1;
  double oldest_match_age_s = 0.0;
  int late_matches = 0;  // commands that fit only a message older than one period (+ 0.02 s)
  int commands = 0, moving_commands = 0, commands_checked = 0, vel_violations = 0, acc_violations = 0;
  double worst_vel = -1e9, worst_acc = -1e9;
  bool done = false;
  std::string status;

  auto lsub = nh.subscribe<kiwi_controller::Limits>("kiwi_controller/limits", 20,
      [&](const kiwi_controller::Limits::ConstPtr& m) {
        limits = *m;
        have_limits = true;
        const ros::WallTime now = ros::WallTime::now();
        recent.push_back(Received{received++, now, *m});
        while (recent.size() > 1 && (now - recent.front().at).toSec() > age_window_s) recent.pop_front();
      });
  auto csub = nh.subscribe<geometry_msgs::Twist>("cmd_vel", 20, [&](const geometry_msgs::Twist::ConstPtr& m) {
    ++commands;
    const double x = m->linear.x, y = m->linear.y, z = m->angular.z;
    if (std::abs(x) + std::abs(y) + std::abs(z) > 1e-9) ++moving_commands;
    if (!have_limits) return;
    ++commands_checked;
    const double v = maxViolation(limits.velocity_space, x, y, z, 1.0);
    // The least excess over the last period's messages (the oldest fitting one is the match,
    // for the order), else the oldest fitting older one in order.
    const ros::WallTime now = ros::WallTime::now();
    double a = std::numeric_limits<double>::infinity();
    geometry_msgs::Vector3 qm;
    const Received* match = nullptr;
    for (const bool late : {false, true}) {
      for (const auto& r : recent) {
        const double age = (now - r.at).toSec();
        const bool in_period = age <= period_s + 0.02 || &r == &recent.back();
        if (late ? (in_period || r.index < last_matched || age > age_window_s) : !in_period) continue;
        const auto& q0 = r.limits.measured_twist;
        const double ai = maxViolation(r.limits.acceleration_space, (x - q0.x) / period_s, (y - q0.y) / period_s,
                                       (z - q0.z) / period_s, 1.0);
        if (ai < a) {
          a = ai;
          qm = q0;
        }
        if (ai <= acc_tol && !match) {
          match = &r;
          if (late) break;
        }
      }
      if (match) {
        if (late) {
          ++late_matches;
          oldest_match_age_s = std::max(oldest_match_age_s, (now - match->at).toSec());
        }
        break;
      }
    }
    if (match) last_matched = match->index;
    worst_vel = std::max(worst_vel, v);
    worst_acc = std::max(worst_acc, a);
    if (v > vel_tol) {
      ++vel_violations;
      std::printf("cmd (%.3f, %.3f, %.3f) outside phi_v by %.4f\n", x, y, z, v);
    }
    if (a > acc_tol) {
      ++acc_violations;
      std::printf("cmd (%.3f, %.3f, %.3f) from q_m (%.3f, %.3f, %.3f): rate outside phi_a by %.3f\n", x, y, z, qm.x,
                  qm.y, qm.z, a);
    }
  });
  const kiwi_test::StackProbe probe(nh);
  auto ssub = nh.subscribe<std_msgs::String>(status_topic, 10, [&](const std_msgs::String::ConstPtr& m) {
    const std::string label = m->data.substr(0, m->data.find(':'));
    if (label != status.substr(0, status.find(':'))) std::printf("status: %s\n", m->data.c_str());
    status = m->data;
    if (status.rfind("done", 0) == 0) done = true;
  });

  const ros::WallTime start = ros::WallTime::now();
  ros::WallRate rate(50.0);
  while (ros::ok() && !done && (ros::WallTime::now() - start).toSec() < timeout_s) {
    ros::spinOnce();
    rate.sleep();
  }
  std::printf("after %.1f s wall: status \"%s\"; %d commands (%d moving, %d checked), worst phi_v excess %.4f m/s "
              "(%d > %.3f), worst rate excess %.3f (%d > %.3f), %d late commands (oldest "
              "limits matched %.3f s); %s\n",
              (ros::WallTime::now() - start).toSec(), status.c_str(), commands, moving_commands, commands_checked,
              worst_vel, vel_violations, vel_tol, worst_acc, acc_violations, acc_tol, late_matches, oldest_match_age_s,
              probe.describe().c_str());
  const kiwi_test::StackProbe::Counts truth = probe.counts();
  EXPECT_TRUE(done) << "status: " << status;
  EXPECT_GT(moving_commands, 50);
  EXPECT_GT(commands_checked, 50);
  EXPECT_EQ(vel_violations, 0) << "worst " << worst_vel;
  EXPECT_EQ(acc_violations, 0) << "worst " << worst_acc;
  EXPECT_GT(truth.collision_messages, 50);
  EXPECT_EQ(truth.collisions, 0);
  EXPECT_GT(truth.slip_messages, 500);
  EXPECT_EQ(truth.slipping_samples, 0);
  EXPECT_EQ(truth.tip_over_messages, 0);
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "planner_stack_test");
  return RUN_ALL_TESTS();
}
