// The node's cycle work, ROS-free: the latest command from the CommandSlot, one
// DriveController cycle over a TimedTransport (so the loop's report separates the
// transport's system calls), then the results copied into the snapshot other threads read.
#pragma once

#include "kiwi_controller/loop/control_loop.hpp"
#include "kiwi_controller/loop/snapshot_exchange.hpp"
#include "kiwi_controller/loop/timed_transport.hpp"
#include "kiwi_controller/master/drive_commissioning.hpp"
#include "kiwi_controller/master/drive_controller.hpp"
#include "kiwi_controller/node/live_model.hpp"

#include <array>
#include <cstdint>

namespace kiwi_controller {
namespace node {

/// What the loop hands to the publisher, diagnostics and phase-space threads; fixed size,
/// copied by value.
struct NodeSnapshot {
  master::CycleResult result;
  master::Odometry odom;
  std::array<master::WheelFeedback, master::kMaxDrives> wheels{};
  int wheel_count = 0;
  HalfSpaceSet acceleration_space;
  master::RxCounters rx;
  master::TxCounters tx;
  std::uint32_t transport_fault = 0;  ///< CanMaster::transportFault()
  std::uint64_t cycles = 0;           ///< the loop's cycle count at this snapshot
  /// The model in use this cycle: mass [kg], CoG (base_link, z above the floor) [m], I_z
  /// about the CoG [kg m^2], and the hand-off's version (0 = the start-up model).
  double mass_kg = 0.0;
  Eigen::Vector3d cog_m = Eigen::Vector3d::Zero();
  double inertia_z_kgm2 = 0.0;
  std::uint64_t model_version = 0;
  bool support_stop = false;
  bool valid = false;                 ///< false until the first cycle
};

class DriveCycle final : public loop::CycleWork {
 public:
  /// `config` must pass master::validate, `drive` master::validate; the model and the
  /// transport must outlive this.
  DriveCycle(const RobotModel& model, const master::MasterConfig& config, const master::DriveControllerConfig& drive,
             can::Transport& transport);

  void cycle(double start_s, loop::CycleTiming& timing) override;
  void afterCycle(std::uint64_t cycles) override;

  /// Before the loop starts: a drive that boots again is commissioned again
  /// (CanMaster::enableRecommissioning; allocates).
  void enableRecommissioning(const master::CommissioningConfig& config,
                             const std::vector<master::DriveIdentity>& start_up) {
    master_.enableRecommissioning(config, start_up);
  }

  /// After the loop: the drives parked (Switched on, power stage off) over a few cycles.
  void park();

  /// Live mass properties: before each cycle the newest model of `handoff` (if any) becomes
  /// the controller's (applyModelHandoff). nullptr = the start-up model throughout.
  void setModelHandoff(ModelHandoff* handoff) { handoff_ = handoff; }

  master::CommandSlot& commands() { return commands_; }
  const loop::SnapshotExchange<NodeSnapshot>& snapshots() const { return snapshots_; }
  const master::DriveController& controller() const { return controller_; }
  const master::CanMaster& master() const { return master_; }

 private:
  loop::TimedTransport transport_;
  master::CanMaster master_;
  master::DriveController controller_;
  master::CommandSlot commands_;
  loop::SnapshotExchange<NodeSnapshot> snapshots_;
  std::uint64_t last_sequence_ = 0;
  ModelHandoff* handoff_ = nullptr;
  std::uint64_t model_version_ = 0;
};

}  // namespace node
}  // namespace kiwi_controller
