#include "kiwi_controller/node/drive_cycle.hpp"

#include <chrono>
#include <thread>

namespace kiwi_controller {
namespace node {

DriveCycle::DriveCycle(const RobotModel& model, const master::MasterConfig& config,
                       const master::DriveControllerConfig& drive, can::Transport& transport)
    : transport_(transport), master_(config, transport_), controller_(model, drive, master_) {}

void DriveCycle::cycle(double start_s, loop::CycleTiming& timing) {
  // A new model switches here, between two cycles, never inside one.
  if (handoff_)
    if (const LiveModel* m = applyModelHandoff(*handoff_, controller_, start_s)) model_version_ = m->version;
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
