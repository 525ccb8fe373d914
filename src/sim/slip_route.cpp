#include "kiwi_controller/sim/slip_route.hpp"

#include "kiwi_controller/sim/fault_injection.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

namespace kiwi_controller {
namespace sim {

namespace {

// [0, 1) from 53 bits of the engine: the same draws with every standard library.
double uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// Dead reckoning from the wheels' positions alone (the controller's formula without the IMU
// term): the "without IMU" odometry of the same run.
class EncoderOdometry {
 public:
  void update(const RobotModel& model, const master::CanMaster& master) {
    WheelVector ds = WheelVector::Zero(model.wheel_count);
    if (increments_.update(model, master, ds) != master::WheelIncrements::Step::kIncrements) return;
    master::addBodyDisplacement(pose_.x(), pose_.y(), pose_.z(), forwardKinematics(model, ds));
  }
  const Eigen::Vector3d& pose() const { return pose_; }

 private:
  master::WheelIncrements increments_;
  Eigen::Vector3d pose_ = Eigen::Vector3d::Zero();
};

double yawError(double a, double b) { return std::abs(std::remainder(a - b, 2.0 * M_PI)); }

}  // namespace

std::vector<RouteSegment> randomTwists(std::uint64_t seed, double duration_s, double max_speed_mps,
                                       double max_angular_radps, double hold_min_s, double hold_max_s) {
  std::mt19937_64 rng(seed);
  std::vector<RouteSegment> out;
  double t = 0.0;
  for (int k = 0; t < duration_s; ++k) {
    RouteSegment s;
    s.duration_s = hold_min_s + (hold_max_s - hold_min_s) * uniform(rng);
    const double heading = 2.0 * M_PI * uniform(rng), speed = max_speed_mps * uniform(rng);
    const double omega = max_angular_radps * (2.0 * uniform(rng) - 1.0);
    if (k % 5 != 4) s.twist = Twist(speed * std::cos(heading), speed * std::sin(heading), omega);
    out.push_back(s);
    t += s.duration_s;
  }
  return out;
}

std::vector<RouteSegment> patchRoute(double hold_s) {
  // 0.8 m/s reaches x = 1.5 (the patch's edge) after ≈ 2.4 s; the turn starts on the patch.
  return {{Twist(0.8, 0.0, 0.0), 2.6},
          {Twist(0.5, 0.5, 0.6), 1.2},
          {Twist(0.8, 0.0, 0.0), 2.5},
          {Twist(0.0, 0.0, 0.0), hold_s}};
}

double patchRouteHoldS(double configured_mu, double patch_mu, double friction_recovery_rate_per_s) {
  if (!(friction_recovery_rate_per_s > 0.0)) return 12.0;
  return std::max(12.0, (configured_mu - patch_mu) / friction_recovery_rate_per_s + 4.0);
}

FrictionRegion patchRegion(double mu) {
  FrictionRegion r;
  r.polygon = {{1.5, -2.0}, {3.0, -2.0}, {3.0, 2.0}, {1.5, 2.0}};
  r.mu = mu;
  return r;
}

SlipRunResult runSlipRoute(const RobotModel& model, const SimParams& sim, const SlipRunConfig& config) {
  SlipRunResult r;
  std::string error;
  auto stack = LockstepStack::create(model, sim, config.drive, &error);
  if (!stack) {
    r.error = error;
    return r;
  }
  estimation::FrictionSettings settings;
  settings.friction_coefficient = model.params.friction_coefficient;
  settings.friction_safety = model.params.friction_safety;
  settings.friction_recovery_rate_per_s = config.friction_recovery_rate_per_s;
  settings.friction_estimation = config.friction_estimation;
  error = stack->enableEstimator(config.estimator, settings);
  if (!error.empty()) {
    r.error = error;
    return r;
  }
  FaultCommand fault;
  if (!config.fault.empty()) {
    error = parseFaultCommand(config.fault, fault);
    if (!error.empty()) {
      r.error = "fault: " + error;
      return r;
    }
  }
  SimulatedRobot& robot = stack->robot();
  const master::CanMaster& master = stack->master();
  const double dt = robot.stepS();
  while (!master.allOperational() && stack->now() < 2.0) stack->step();
  if (!master.allOperational()) {
    r.error = "the drives did not become operational within 2 s";
    return r;
  }
  // The route starts after 2 s at rest and once the detector is armed (with an IMU), as a
  // robot switched on stands a while: the estimator learns its biases standing still first.
  {
    const double rest_until_s = stack->now() + 2.0, give_up_s = stack->now() + 12.0;
    auto ready = [&] { return stack->now() >= rest_until_s && (!robot.imu() || stack->estimator()->status().armed); };
    double next_s = stack->now();
    while (!ready() && stack->now() < give_up_s) {
      if (stack->cycleDue() && stack->now() >= next_s - 1e-9) {
        stack->slot().write(Twist::Zero(), stack->now());
        next_s += 0.02;
      }
      stack->step();
    }
    if (!ready()) {
      r.error = "the slip detector did not arm within 12 s at rest";
      return r;
    }
  }
  const double start_s = stack->now();
  double route_s = 0.0;
  for (const RouteSegment& s : config.route) route_s += s.duration_s;
  const double end_s = start_s + route_s;

  EncoderOdometry encoders;
  const double outside_mu = robot.frictionMap().empty() ? model.params.friction_coefficient : robot.frictionMap().outsideMu();
  std::size_t segment = 0;
  double segment_end_s = start_s + (config.route.empty() ? 0.0 : config.route[0].duration_s);
  double next_command_s = stack->now();
  bool fault_done = config.fault.empty();
  bool on_low = false;
  double last_slip_s = -1e9, episode_onset_s = 0.0, episode_slip_s = 0.0;
  std::vector<double> onsets, ends, detections;
  std::uint64_t detections_seen = 0;
  RunSample pending;
  std::uint8_t cycle_slipping = 0;
  r.min_friction_in_use = model.params.friction_coefficient;
  Eigen::Vector2d last_position = robot.plant().state().pose.head<2>();
  if (config.record) r.samples.reserve(static_cast<std::size_t>((end_s - stack->now()) / stack->controlPeriodS()) + 2);

  while (stack->now() < end_s - 1e-9) {
    const double now = stack->now();
    const bool cycle = stack->cycleDue();
    Twist command = Twist::Zero();
    if (now >= start_s) {
      while (segment < config.route.size() && now >= segment_end_s - 1e-9) {
        ++segment;
        if (segment < config.route.size()) segment_end_s += config.route[segment].duration_s;
      }
      if (segment < config.route.size()) command = config.route[segment].twist;
    }
    if (cycle && now >= next_command_s - 1e-9) {
      stack->slot().write(command, now);
      next_command_s += 0.02;
    }
    if (!fault_done && now >= start_s + config.fault_at_s - 1e-9) {
      robot.injectFault(fault);
      fault_done = true;
    }
    stack->step();

    // Per physics step: the plant's contacts.
    const ContactReport& contacts = robot.plant().contacts();
    const PlantState& state = robot.plant().state();
    bool slipping = false;
    for (int i = 0; i < kSimWheels; ++i)
      if (contacts.slipping[i]) {
        slipping = true;
        cycle_slipping |= std::uint8_t(1u << i);
      }
    const Eigen::Vector2d position = state.pose.head<2>();
    const double step_distance = (position - last_position).norm();
    last_position = position;
    r.distance_m += step_distance;
    const double t = stack->now();
    if (slipping) {
      if (t - last_slip_s > config.estimator.slip_release_s) {
        if (!onsets.empty()) {
          ends.push_back(last_slip_s);
          r.max_episode_slip_s = std::max(r.max_episode_slip_s, episode_slip_s);
        }
        onsets.push_back(t - dt);
        episode_onset_s = t - dt;
        episode_slip_s = 0.0;
      }
      last_slip_s = t;
      episode_slip_s += dt;
      r.slip_time_s += dt;
      r.slip_distance_m += step_distance;
    }
    (void)episode_onset_s;
    bool low = false;
    for (int i = 0; i < kSimWheels; ++i) low = low || contacts.friction_coefficient[i] < outside_mu - 1e-12;
    if (low && !on_low) ++r.patch_entries;
    if (low) r.last_patch_exit_s = t;
    on_low = low;
    if (robot.plant().tippedOver()) r.tipped_over = true;

    if (!cycle) continue;
    // Per control cycle: the estimator and the odometries after it.
    encoders.update(model, master);
    const estimation::EstimatorStatus& st = stack->estimator()->status();
    if (st.detections > detections_seen) {
      for (std::uint64_t k = detections_seen; k < st.detections; ++k) detections.push_back(now);
      detections_seen = st.detections;
    }
    const double configured = st.friction_configured;
    const double in_use = stack->controller().result().friction_in_use;
    r.min_friction_in_use = std::min(r.min_friction_in_use, in_use);
    const double period = stack->controlPeriodS();
    if (in_use < configured * (1.0 - 1e-6)) {
      r.lowered_time_s += period;
      if (now - last_slip_s > 10.0) r.lowered_without_cause_s += period;
    }
    if (r.last_patch_exit_s >= 0.0 && !low && r.recovered_at_s < r.last_patch_exit_s &&
        in_use >= r.recovered_fraction * configured)
      r.recovered_at_s = now;
    if (low) r.recovered_at_s = -1.0;
    if (config.record) {
      RunSample s;
      s.t_s = now - start_s;
      s.truth = state.pose;
      const master::Odometry& o = stack->controller().odometry();
      s.odom = Eigen::Vector3d(o.x_m, o.y_m, o.yaw_rad);
      s.odom_encoders = encoders.pose();
      s.speed_mps = state.twist.head<2>().norm();
      s.command_speed_mps = command.head<2>().norm();
      s.friction_in_use = in_use;
      s.friction_configured = configured;
      s.slip_detected = st.slip_detected;
      s.odometry_aided = stack->controller().result().odometry_aided;
      s.slip_speed_mps = contacts.slip_speed_mps;
      s.slipping = cycle_slipping;
      s.floor_mu = contacts.friction_coefficient;
      r.samples.push_back(s);
    }
    cycle_slipping = 0;
  }
  if (!onsets.empty()) {
    ends.push_back(last_slip_s);
    r.max_episode_slip_s = std::max(r.max_episode_slip_s, episode_slip_s);
  }
  r.duration_s = stack->now() - start_s;
  r.slip_episodes = static_cast<int>(onsets.size());
  r.detections = static_cast<int>(detections.size());
  // Each true episode's first detection within [onset − 0.2 s, end + release + 0.1 s].
  for (std::size_t e = 0; e < onsets.size(); ++e) {
    double first = -1.0;
    for (double d : detections)
      if (d >= onsets[e] - 0.2 && d <= ends[e] + config.estimator.slip_release_s + 0.1) {
        first = d;
        break;
      }
    if (first < 0.0) {
      ++r.undetected_episodes;
    } else {
      r.detection_delays_s.push_back(first - onsets[e]);
      r.max_detection_delay_s = std::max(r.max_detection_delay_s, first - onsets[e]);
    }
  }
  for (double d : detections) {
    bool cause = false;
    for (std::size_t e = 0; e < onsets.size(); ++e) cause = cause || (d >= onsets[e] - 0.2 && d <= ends[e] + 0.5);
    if (!cause) ++r.false_detections;
  }
  const Eigen::Vector3d truth = robot.plant().state().pose;
  const master::Odometry& o = stack->controller().odometry();
  r.odom_error_m = std::hypot(o.x_m - truth.x(), o.y_m - truth.y());
  r.odom_yaw_error_rad = yawError(o.yaw_rad, truth.z());
  r.encoder_error_m = (encoders.pose().head<2>() - truth.head<2>()).norm();
  r.encoder_yaw_error_rad = yawError(encoders.pose().z(), truth.z());
  r.friction_in_use_at_end = stack->controller().result().friction_in_use;
  r.imu_samples_used = stack->estimator()->status().samples_used;
  r.imu_samples_refused = stack->estimator()->status().samples_refused;
  return r;
}

double slipTimeBoundPerEntry(const estimation::EstimatorConfig& c, double control_period_s, double imu_period_s,
                             double excess_accel_mps2) {
  const double k = c.velocity_gain_per_s, v = c.slip_speed_threshold_mps;
  if (!(excess_accel_mps2 > k * v)) return INFINITY;
  const double fill_s = -std::log(1.0 - k * v / excess_accel_mps2) / k;
  return c.slip_persistence_s + fill_s + control_period_s + imu_period_s + c.slip_release_s;
}

double patchExcessAcceleration(const RobotModel& model, double patch_mu) {
  return (model.params.usableFriction() - patch_mu) * model.static_load_N.minCoeff() / model.params.mass_kg;
}

std::string samplesCsv(const std::vector<RunSample>& samples) {
  std::string out =
      "t_s,truth_x_m,truth_y_m,truth_yaw_rad,odom_x_m,odom_y_m,odom_yaw_rad,enc_x_m,enc_y_m,enc_yaw_rad,speed_mps,"
      "command_speed_mps,mu_in_use,mu_configured,slip_detected,odometry_aided,slip_speed_1_mps,slip_speed_2_mps,"
      "slip_speed_3_mps,slipping_1,slipping_2,slipping_3,floor_mu_1,floor_mu_2,floor_mu_3\n";
  char line[512];
  for (const RunSample& s : samples) {
    std::snprintf(line, sizeof line,
                  "%.3f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.4f,%.4f,%.5f,%.5f,%d,%d,%.4f,%.4f,%.4f,%d,%d,%d,"
                  "%.3f,%.3f,%.3f\n",
                  s.t_s, s.truth.x(), s.truth.y(), s.truth.z(), s.odom.x(), s.odom.y(), s.odom.z(), s.odom_encoders.x(),
                  s.odom_encoders.y(), s.odom_encoders.z(), s.speed_mps, s.command_speed_mps, s.friction_in_use,
                  s.friction_configured, s.slip_detected ? 1 : 0, s.odometry_aided ? 1 : 0, s.slip_speed_mps.x(),
                  s.slip_speed_mps.y(), s.slip_speed_mps.z(), s.slipping & 1 ? 1 : 0, s.slipping & 2 ? 1 : 0,
                  s.slipping & 4 ? 1 : 0, s.floor_mu.x(), s.floor_mu.y(), s.floor_mu.z());
    out += line;
  }
  return out;
}

}  // namespace sim
}  // namespace kiwi_controller
