#include "kiwi_controller/node/drive_cycle.hpp"

#include <chrono>
#include <thread>

namespace kiwi_controller {
namespace node {

DriveCycle::DriveCycle(const RobotModel& model, const master::MasterConfig& config,
                       const master::DriveControllerConfig& drive, can::Transport& transport)
    : DriveCycle(model, config, drive, transport, estimation::EstimatorConfig{}, estimation::frictionSettingsFrom(model.params)) {}

DriveCycle::DriveCycle(const RobotModel& model, const master::MasterConfig& config,
                       const master::DriveControllerConfig& drive, can::Transport& transport,
                       const estimation::EstimatorConfig& estimator, const estimation::FrictionSettings& friction)
    : transport_(transport),
      master_(config, transport_),
      controller_(model, drive, master_),
      estimator_(model, estimator, friction) {
  controller_.setEstimator(&estimator_);
}

void DriveCycle::SettingsSlot::write(const estimation::FrictionSettings& s) {
  const std::uint64_t v = version_.load(std::memory_order_relaxed);
  version_.store(v + 1, std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_release);
  mu_.store(s.friction_coefficient, std::memory_order_relaxed);
  safety_.store(s.friction_safety, std::memory_order_relaxed);
  rate_.store(s.friction_recovery_rate_per_s, std::memory_order_relaxed);
  enabled_.store(s.friction_estimation, std::memory_order_relaxed);
  version_.store(v + 2, std::memory_order_release);
}

bool DriveCycle::SettingsSlot::take(estimation::FrictionSettings& out) {
  const std::uint64_t v1 = version_.load(std::memory_order_acquire);
  if (v1 == taken_ || (v1 & 1u)) return false;  // nothing new, or a write in progress (next cycle)
  estimation::FrictionSettings s;
  s.friction_coefficient = mu_.load(std::memory_order_relaxed);
  s.friction_safety = safety_.load(std::memory_order_relaxed);
  s.friction_recovery_rate_per_s = rate_.load(std::memory_order_relaxed);
  s.friction_estimation = enabled_.load(std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_acquire);
  if (version_.load(std::memory_order_relaxed) != v1) return false;  // torn: next cycle
  taken_ = v1;
  out = s;
  return true;
}

bool DriveCycle::setFrictionSettings(const estimation::FrictionSettings& settings) {
  if (!estimation::validateFrictionSettings(settings).empty()) return false;
  settings_slot_.write(settings);
  return true;
}

void DriveCycle::cycle(double start_s, loop::CycleTiming& timing) {
  // A new model switches here, between two cycles, never inside one.
  if (handoff_)
    if (const LiveModel* m = applyModelHandoff(*handoff_, controller_, start_s)) {
      model_version_ = m->version;
      estimator_.setModel(controller_.model());
    }
  // New friction settings and the IMU samples that arrived, also between two cycles.
  estimation::FrictionSettings settings;
  if (settings_slot_.take(settings)) estimator_.setSettings(settings);
  estimation::ImuSample sample;
  while (imu_queue_.pop(sample)) estimator_.addSample(sample, start_s);
  const std::uint64_t overflows = imu_queue_.overflows();
  if (overflows != imu_overflows_seen_) {
    estimator_.countRefused(overflows - imu_overflows_seen_);
    imu_overflows_seen_ = overflows;
  }
  const master::CommandSlot::Command cmd = commands_.read();
  transport_.takeSpent_s();  // the time since the last cycle (parking, start-up) is not this cycle's
  controller_.cycle(start_s, cmd);
  const master::CycleResult& r = controller_.result();
  timing.poll_s = r.poll_s;
  timing.compute_s = r.compute_s;
  timing.send_s = r.send_s;
  timing.transport_s = transport_.takeSpent_s();
  // A new command's frames are written now: cmd_vel receipt → CAN.
  if (cmd.sequence != last_sequence_ && cmd.sequence != 0) {
    timing.command_receipt_s = cmd.receipt_time_s;
    last_sequence_ = cmd.sequence;
  }
}

void DriveCycle::afterCycle(std::uint64_t cycles) {
  snapshots_.tryPublish([&](NodeSnapshot& s) {
    s.result = controller_.result();
    s.odom = controller_.odometry();
    s.wheel_count = master_.wheelCount();
    for (int i = 0; i < s.wheel_count; ++i) s.wheels[i] = master_.wheel(i);
    s.acceleration_space = controller_.workspace().acceleration_space;
    s.rx = master_.rxCounters();
    s.tx = master_.txCounters();
    s.transport_fault = master_.transportFault();
    s.cycles = cycles;
    const RobotParams& p = controller_.model().params;
    s.mass_kg = p.mass_kg;
    s.cog_m = p.cog_m;
    s.inertia_z_kgm2 = p.inertia_z_kgm2;
    s.model_version = model_version_;
    s.support_stop = controller_.supportStop();
    s.estimator = estimator_.status();
    s.valid = true;
  });
}

void DriveCycle::park() {
  const double refs[master::kMaxDrives] = {};
  for (int k = 0; k < 3; ++k) {
    master_.poll(loop::monotonicNow_s());
    master_.sendCycle(loop::monotonicNow_s(), refs, false);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

}  // namespace node
}  // namespace kiwi_controller
