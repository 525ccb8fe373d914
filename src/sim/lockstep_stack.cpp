#include "kiwi_controller/sim/lockstep_stack.hpp"

#include <cmath>

namespace kiwi_controller {
namespace sim {

LockstepStack::LockstepStack(const RobotModel& model) : model_(model) {}

master::MasterConfig LockstepStack::masterConfig(const RobotModel& model, const SimParams& sim,
                                                 double control_rate_hz) {
  master::MasterConfig c = SimulatedRobot::masterConfigFor(model, sim);
  c.feedback_timeout_s = 5.0 / control_rate_hz;  // as the node: five periods
  return c;
}

std::unique_ptr<LockstepStack> LockstepStack::create(const RobotModel& model, const SimParams& sim,
                                                     const master::DriveControllerConfig& drive, std::string* error,
                                                     const MasterTransport& master_transport) {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return std::unique_ptr<LockstepStack>();
  };
  std::string e = master::validate(drive);
  if (!e.empty()) return fail(e);
  const double steps_per_cycle = static_cast<double>(sim.physics_rate_hz) / drive.control_rate_hz;
  if (std::abs(steps_per_cycle - std::round(steps_per_cycle)) > 1e-9 || steps_per_cycle < 1.0)
    return fail("control_rate_hz " + std::to_string(drive.control_rate_hz) + " must divide physics_rate_hz " +
                std::to_string(sim.physics_rate_hz));
  const master::MasterConfig mc = masterConfig(model, sim, drive.control_rate_hz);
  e = master::validate(mc);
  if (!e.empty()) return fail(e);

  std::unique_ptr<LockstepStack> s(new LockstepStack(model));
  s->sim_end_ = s->bus_.connect();
  s->master_end_ = s->bus_.connect();
  s->robot_ = SimulatedRobot::create(s->model_, sim, s->sim_end_.get(), &e);
  if (!s->robot_) return fail(e);
  can::Transport& transport = master_transport ? master_transport(*s->master_end_) : *s->master_end_;
  s->master_ = std::make_unique<master::CanMaster>(mc, transport);
  s->controller_ = std::make_unique<master::DriveController>(s->model_, drive, *s->master_);
  s->cycle_period_ns_ = std::llround(1e9 / drive.control_rate_hz);
  return s;
}

std::string LockstepStack::enableEstimator(const estimation::EstimatorConfig& config,
                                           const estimation::FrictionSettings& settings) {
  std::string e = estimation::validate(config);
  if (e.empty()) e = estimation::validateFrictionSettings(settings);
  if (!e.empty()) return e;
  estimator_ = std::make_unique<estimation::SlipEstimator>(model_, config, settings);
  imu_queue_ = std::make_unique<estimation::ImuRing<64>>();
  imu_overflows_seen_ = 0;
  controller_->setEstimator(estimator_.get());
  return {};
}

void LockstepStack::step() {
  if (cycleDue()) {
    if (estimator_) {  // as DriveCycle::cycle: the samples that arrived, then the cycle
      estimation::ImuSample sample;
      while (imu_queue_->pop(sample)) estimator_->addSample(sample, now());
      const std::uint64_t overflows = imu_queue_->overflows();
      if (overflows != imu_overflows_seen_) estimator_->countRefused(overflows - imu_overflows_seen_);
      imu_overflows_seen_ = overflows;
    }
    controller_->cycle(now(), slot_.read());
    if (on_cycle) on_cycle();
  }
  robot_->step();
  if (!robot_->imuMessageDue()) return;
  const ImuReading& m = robot_->imuMessage();
  if (estimator_) {
    // What the node's imu/data callback hands the loop: the IMU frame's vectors in base_link
    // axes (the mount's rotation, tf's base_link ← imu_link) and where the sensor sits.
    const ImuModel& imu = *robot_->imu();
    estimation::ImuSample sample;
    sample.stamp_s = 1e-9 * static_cast<double>(m.stamp_ns);
    sample.angular_velocity_radps = imu.rotation() * m.angular_velocity_rad_s;
    sample.specific_force_mps2 = imu.rotation() * m.linear_acceleration_mps2;
    sample.sensor_position_m = imu.params().mount_xyz_m;
    imu_queue_->push(sample);
  }
  if (on_imu) on_imu(m);
}

}  // namespace sim
}  // namespace kiwi_controller
