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

void LockstepStack::step() {
  if (cycleDue()) {
    controller_->cycle(now(), slot_.read());
    if (on_cycle) on_cycle();
  }
  robot_->step();
  if (on_imu && robot_->imuMessageDue()) on_imu(robot_->imuMessage());
}

}  // namespace sim
}  // namespace kiwi_controller
