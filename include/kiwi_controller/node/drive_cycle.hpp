// The node's cycle work, ROS-free: the latest command from the CommandSlot, one
// DriveController cycle over a TimedTransport (so the loop's report separates the
// transport's system calls), then the results copied into the snapshot other threads read.
#pragma once

#include "kiwi_controller/estimation/slip_estimator.hpp"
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
  /// The slip detector and friction estimate after this cycle (kNone without an IMU).
  estimation::EstimatorStatus estimator;
  bool valid = false;                 ///< false until the first cycle
};


class DriveCycle final : public loop::CycleWork {
 public:
  /// IMU samples the queue holds between two cycles (200 Hz IMU, 100 Hz loop: 2 a cycle).
  static constexpr std::size_t kImuQueueSize = 64;

  /// `config` must pass master::validate, `drive` master::validate; the model and the
  /// transport must outlive this. The friction settings are the model's (estimation::frictionSettingsFrom).
  DriveCycle(const RobotModel& model, const master::MasterConfig& config, const master::DriveControllerConfig& drive,
             can::Transport& transport);
  /// With the estimator's tuning and the start-up friction settings (both validated by the
  /// caller: estimation::validate, validateFrictionSettings).
  DriveCycle(const RobotModel& model, const master::MasterConfig& config, const master::DriveControllerConfig& drive,
             can::Transport& transport, const estimation::EstimatorConfig& estimator,
             const estimation::FrictionSettings& friction);

  /// Any one thread (the imu/data callback): queues a sample for the next cycle; false when
  /// the queue is full (dropped, counted in EstimatorStatus::samples_refused). Lock-free.
  bool pushImuSample(const estimation::ImuSample& sample) { return imu_queue_.push(sample); }
  /// Any one thread (a dynamic_reconfigure callback): new friction settings, applied before
  /// the next cycle. False (nothing changes) when validateFrictionSettings refuses them.
  bool setFrictionSettings(const estimation::FrictionSettings& settings);

  void cycle(double start_s, loop::CycleTiming& timing) override;
  void afterCycle(std::uint64_t cycles) override;
  /// In the busy-wait: the controller's dry run of its last limiter step (DriveController::warmUp).
  void prepare() override { controller_.warmUp(); }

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
  /// The loop's thread only (or after the loop).
  const estimation::SlipEstimator& estimator() const { return estimator_; }

 private:
  /// Settings written by one thread, read by the loop without a lock (a sequence lock).
  class SettingsSlot {
   public:
    void write(const estimation::FrictionSettings& s);
    /// True with the settings when a write happened since the last successful take.
    bool take(estimation::FrictionSettings& out);

   private:
    std::atomic<std::uint64_t> version_{0};
    std::atomic<double> mu_{0}, safety_{1}, rate_{0};
    std::atomic<bool> enabled_{true};
    std::uint64_t taken_ = 0;  ///< the reader's
  };

  loop::TimedTransport transport_;
  master::CanMaster master_;
  master::DriveController controller_;
  master::CommandSlot commands_;
  loop::SnapshotExchange<NodeSnapshot> snapshots_;
  std::uint64_t last_sequence_ = 0;
  ModelHandoff* handoff_ = nullptr;
  std::uint64_t model_version_ = 0;
  estimation::SlipEstimator estimator_;
  estimation::ImuRing<kImuQueueSize> imu_queue_;
  std::uint64_t imu_overflows_seen_ = 0;
  SettingsSlot settings_slot_;
};

}  // namespace node
}  // namespace kiwi_controller
