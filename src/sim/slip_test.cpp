#include "kiwi_controller/sim/slip_test.hpp"

#include "kiwi_controller/can/in_process_bus.h"
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/master/can_master.hpp"
#include "kiwi_controller/sim/simulated_robot.hpp"

#include <cmath>
#include <limits>

namespace kiwi_controller {
namespace sim {

SimParams slipTestSimParams(const RobotModel& model, SimParams sim) {
  const MotorParams& motor = model.params.motor;
  sim.current_limit_A = motor.voltage_V / motor.armature_resistance_ohm;
  return sim;
}

SlipTrialResult runSlipTrial(const RobotModel& model, const SimParams& sim, double direction_rad,
                             double linear_accel_mps2, double angular_accel_rad_s2,
                             const SlipProtocol& protocol) {
  SlipTrialResult result;
  can::InProcessBus bus;
  std::unique_ptr<can::Transport> robot_end = bus.connect();
  std::unique_ptr<can::Transport> master_end = bus.connect();
  std::string error;
  std::unique_ptr<SimulatedRobot> robot = SimulatedRobot::create(model, sim, robot_end.get(), &error);
  if (!robot) return result;
  master::CanMaster master(SimulatedRobot::masterConfigFor(model, sim), *master_end);
  const double dt = robot->stepS();
  const double gear = model.params.motor.gear_ratio;
  double motor_rad_s[kSimWheels] = {0.0, 0.0, 0.0};
  // One master cycle per physics step: read the feedback, send RPDO1s and SYNC.
  auto cycle = [&] {
    master.poll(robot->timeS());
    master.sendCycleMotorTargets(robot->timeS(), motor_rad_s);
    robot->step();
  };

  // Enable (at most 0.2 s), standing still.
  for (int k = 0; k < static_cast<int>(0.2 / dt) && !master.allOperational(); ++k) cycle();
  result.enabled = master.allOperational();
  if (!result.enabled) return result;

  const Twist accel(linear_accel_mps2 * std::cos(direction_rad),
                    linear_accel_mps2 * std::sin(direction_rad), angular_accel_rad_s2);
  const Eigen::Vector3d start_pose = robot->plant().state().pose;
  Eigen::Vector3d ref_pose = start_pose;
  const int accel_steps = static_cast<int>(std::lround(protocol.accel_time_s / dt));
  const int decel_steps = 2 * accel_steps;
  const int settle_steps = static_cast<int>(std::lround(protocol.settle_time_s / dt));
  Twist ref_twist = Twist::Zero();
  WheelVector rim(kSimWheels);
  for (int k = 0; k < accel_steps + decel_steps + settle_steps; ++k) {
    // Reference twist for this period (trapezoid: +accel, then −accel/2, then 0).
    const Twist rate = k < accel_steps ? accel : (k < accel_steps + decel_steps ? Twist(-0.5 * accel) : Twist::Zero());
    const Twist twist_begin = ref_twist;
    ref_twist += rate * dt;
    if (k == accel_steps + decel_steps - 1) ref_twist.setZero();  // exact stop
    // Reference pose: the body twist integrated exactly (midpoint twist, midpoint heading).
    const Twist mid = 0.5 * (twist_begin + ref_twist);
    const double heading = ref_pose.z() + 0.5 * mid.z() * dt;
    ref_pose.x() += dt * (std::cos(heading) * mid.x() - std::sin(heading) * mid.y());
    ref_pose.y() += dt * (std::sin(heading) * mid.x() + std::cos(heading) * mid.y());
    ref_pose.z() += dt * mid.z();
    inverseKinematics(model, ref_twist, rim);
    for (int i = 0; i < kSimWheels; ++i) motor_rad_s[i] = gear * rim(i) / model.params.wheels[i].radius_m;
    cycle();
    for (int i = 0; i < kSimWheels; ++i)
      result.plant_reported_slip = result.plant_reported_slip || robot->plant().contacts().slipping[i];
  }
  const Eigen::Vector3d pose = robot->plant().state().pose;
  result.tipped_over = robot->plant().tippedOver();
  result.stop_error_m = (pose.head<2>() - ref_pose.head<2>()).norm() +
                        model.base_radius_m * std::abs(pose.z() - ref_pose.z());
  result.slipped = result.stop_error_m > protocol.error_threshold_m || result.tipped_over;
  return result;
}

double measureSlipThreshold(const RobotModel& model, const SimParams& sim, double direction_rad,
                            double angular_accel_rad_s2, const SlipProtocol& protocol) {
  double lo = protocol.accel_min_mps2, hi = protocol.accel_max_mps2;
  for (int k = 0; k < protocol.bisection_steps; ++k) {
    const double mid = 0.5 * (lo + hi);
    const SlipTrialResult r = runSlipTrial(model, sim, direction_rad, mid, angular_accel_rad_s2, protocol);
    (r.slipped || !r.enabled ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

double modelSlipThreshold(const RobotModel& model, double direction_rad, double angular_accel_rad_s2) {
  HalfSpaceSet space;
  AccelerationSets sets;
  sets.torque = false;
  const AccelerationRows rows =
      buildAccelerationSpace(model, Twist::Zero(), model.params.friction_coefficient, sets, space);
  // Shift into the plane ξ = ξ0: n·(a d, ξ0) ≤ b  ⇔  (n_x, n_y, 0)·(a d) ≤ b − n_z ξ0.
  HalfSpaceSet plane;
  for (int j = rows.slip_begin; j < rows.tip_end; ++j) {
    const Eigen::Vector3d& n = space.normal[j];
    const double b = space.offset[j] - n.z() * angular_accel_rad_s2;
    if (b < 0.0) return 0.0;
    plane.add(Eigen::Vector3d(n.x(), n.y(), 0.0), b, space.tag[j].kind, space.tag[j].wheel);
  }
  const RayResult ray = castRay(plane, Eigen::Vector3d(std::cos(direction_rad), std::sin(direction_rad), 0.0));
  return ray.entered ? ray.scale : 0.0;
}

SlipStatistics slipStatistics(const std::vector<SlipRow>& rows) {
  SlipStatistics s;
  const double n = static_cast<double>(rows.size());
  if (rows.empty()) return s;
  double mean_measured = 0.0, mean_model = 0.0;
  for (const SlipRow& r : rows) {
    mean_measured += r.measured_mps2 / n;
    mean_model += r.model_mps2 / n;
  }
  s.constant_mps2 = mean_measured;
  double sxy = 0.0, sxx = 0.0, syy = 0.0;
  for (const SlipRow& r : rows) {
    s.core_mad_mps2 += std::abs(r.model_mps2 - r.measured_mps2) / n;
    s.core_mad_percent += 100.0 * std::abs(r.model_mps2 - r.measured_mps2) / r.measured_mps2 / n;
    s.constant_mad_mps2 += std::abs(s.constant_mps2 - r.measured_mps2) / n;
    s.constant_mad_percent += 100.0 * std::abs(s.constant_mps2 - r.measured_mps2) / r.measured_mps2 / n;
    sxy += (r.model_mps2 - mean_model) * (r.measured_mps2 - mean_measured);
    sxx += (r.model_mps2 - mean_model) * (r.model_mps2 - mean_model);
    syy += (r.measured_mps2 - mean_measured) * (r.measured_mps2 - mean_measured);
  }
  s.core_correlation = sxy / std::sqrt(sxx * syy);
  s.constant_correlation = std::numeric_limits<double>::quiet_NaN();  // zero variance
  return s;
}

}  // namespace sim
}  // namespace kiwi_controller
