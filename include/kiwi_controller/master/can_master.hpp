// ROS-free CANopen master for the kiwi servo amplifiers (docs/can_protocol.md, docs/node.md).
//
// One CanMaster drives N amplifiers (one per wheel) over a can::Transport. It is called
// from the control loop, twice per cycle:
//   poll(now)           drains every received frame (TPDO1/2, heartbeat, EMCY), decodes it
//                       with kiwi_canopen.h into WheelFeedback, supervises heartbeats,
//                       steps the re-commissioning of a drive that booted again (SDO);
//   sendCycle(now, ...) runs NMT start and the CiA 402 enable / fault-reset sequence per
//                       drive, sends one RPDO1 per wheel (controlword + target velocity)
//                       and then one SYNC, so SYNC goes out at the control rate.
// Time is passed in (steady-clock seconds), so tests run it on a simulated clock.
// Neither call allocates, throws or blocks (the transport's receive is polled with 0 s).
#pragma once

#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/master/bus_load.hpp"
#include "kiwi_protocol/kiwi_canopen.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace kiwi_controller {
namespace master {

class DriveCommissioner;  // drive_commissioning.hpp (which includes this header)
struct CommissioningConfig;
struct DriveIdentity;

constexpr int kMaxDrives = 8;

/// Encoder and gear scaling of one wheel: wire units (motor shaft) ↔ rim quantities.
struct WheelScaling {
  double wheel_radius_m = 0.05;        ///< rolling radius r_w [m]
  double gear_ratio = 1.0;             ///< motor revolutions per wheel revolution
  double encoder_counts_per_rev = 4096;///< quadrature increments per motor revolution
  double direction = 1.0;              ///< +1, or −1 when the motor is mounted reversed
  /// The amplifier's rated torque 0x6076 [N m at the motor]: the unit of RPDO3's torque
  /// offset and limits. 0 = the amplifier takes no force budget (no RPDO3 is sent).
  double rated_torque_Nm = 0.0;
  /// cia402 profile: rad/s at the motor shaft per unit of 0x60FF / 0x606C (0.001 = the
  /// in-tree amplifier's mrad/s; 2π/60 = rpm). The kiwi profile's wire is mrad/s / 0.1 rad/s.
  double velocity_unit_rad_s = 0.001;

  /// Rim speed [m/s] → target velocity at the motor shaft [mrad/s] (RPDO1 0x60FF).
  double rimSpeedToMotorMradPerS(double rim_speed_mps) const {
    return direction * rim_speed_mps / wheel_radius_m * gear_ratio * 1000.0;
  }
  /// Actual velocity [0.1 rad/s at the motor] (kiwi TPDO1 0x2004) → rim speed [m/s].
  double motorDradPerSToRimSpeed(double velocity_drad_s) const {
    return direction * velocity_drad_s * 0.1 / gear_ratio * wheel_radius_m;
  }
  /// Motor-shaft velocity [rad/s] → rim speed [m/s].
  double motorRadPerSToRimSpeed(double motor_rad_s) const {
    return direction * motor_rad_s / gear_ratio * wheel_radius_m;
  }
  /// Rim force [N] → motor torque in per mille of the rated torque (RPDO3), unrounded.
  double rimForceToPermille(double rim_force_N) const {
    return direction * rim_force_N * wheel_radius_m / gear_ratio / rated_torque_Nm * 1000.0;
  }
  /// Encoder increments → wheel angle [rad].
  double incrementsToWheelRad(double increments) const {
    return direction * increments * 2.0 * M_PI / encoder_counts_per_rev / gear_ratio;
  }
};

struct MasterConfig {
  /// Which objects the cyclic PDOs carry: kKiwi the in-tree amplifier's default mapping,
  /// kCia402 the standard layout that commissioning maps by SDO (docs/can_protocol.md,
  /// "Drive profiles"): RPDO1 0x6040 + 0x60FF, RPDO2 0x60B2 + 0x60E0 + 0x60E1 (force
  /// budget), TPDO1 0x6041 + 0x606C, TPDO2 0x6064.
  DriveProfile profile = DriveProfile::kKiwi;
  /// CANopen node id of wheel i (1-based wheels → index i); a kiwi robot's three by default.
  std::vector<std::uint8_t> node_ids = {1, 2, 3};
  /// Same size as node_ids. The node sets encoder counts and direction from its parameters,
  /// radius and gear ratio from the robot's.
  std::vector<WheelScaling> scaling = std::vector<WheelScaling>(3);
  /// A drive whose heartbeat (or, before the first one, any frame) is older than this is
  /// "missing" → fault. 3 × the amplifiers' 100 ms heartbeat period by default; 0.01..10 s.
  double heartbeat_timeout_s = 0.3;
  /// Fault reset is retried at this period while a drive is in Fault; the amplifier
  /// accepts it only when the cause is gone (docs/can_protocol.md "Faults"). 0.01..10 s.
  double fault_reset_retry_s = 0.2;
  /// NMT start is re-sent to a drive that reports a non-operational heartbeat, at most
  /// this often.
  double nmt_retry_s = 0.1;
  /// A wheel's TPDO1 feedback older than this is stale (odometry and closed loop pause).
  double feedback_timeout_s = 0.05;
  /// Send SYNC with a counter byte (1..240) instead of DLC 0.
  bool sync_counter = false;
  /// TPDO2 (kiwi: currents, bus voltage, fault bits; cia402: position actual) on every n-th
  /// SYNC, 1..240: CiA 301 transmission type n in 0x1801:02, written by commissioning. TPDO1
  /// (everything the limiter needs each cycle) stays on every SYNC. Not supervised: only
  /// TPDO1 is feedback that can be stale; odometry integrates each new position.
  /// 10: at 1 Mbit/s with the force budget 653 Hz fit instead of 503 (docs/can_protocol.md,
  /// "Bus load"); 1 = TPDO2 on every SYNC.
  int tpdo2_sync_divider = 10;
  /// This many consecutive cycles in which the transport refused a frame → transport fault
  /// (docs/faults.md). One full TX queue (ENOBUFS) is transient; three cycles (30 ms at
  /// 100 Hz) stay below the amplifiers' 100 ms RPDO watchdog, so the fault is reported
  /// before the amplifiers trip on their own.
  int send_error_cycles = 3;
};

/// One wheel's force budget for a cycle (core/force_budget.hpp), rim forces [N]: the
/// feed-forward and the interval the amplifier clamps its current demand to (min ≤ 0 ≤ max).
struct WheelForceCommand {
  double feed_forward_N = 0.0;
  double min_N = 0.0;
  double max_N = 0.0;
};

/// Empty when usable, else one line naming the field ("node_ids[2]: 0 outside 1..127").
std::string validate(const MasterConfig& config);

/// Why a drive is not available for driving; bits, several may be set.
enum DriveFault : std::uint32_t {
  kFaultNone = 0,
  kFaultHeartbeatLost = 1u << 0,  ///< no heartbeat within heartbeat_timeout_s
  kFaultEmcy = 1u << 1,           ///< an EMCY with a non-zero error code, not yet reset
  kFaultDriveState = 1u << 2,     ///< statusword says Fault / Fault reaction active
  kFaultBits = 1u << 3,           ///< the amplifier reports latched fault bits (TPDO2/EMCY)
  /// A boot-up heartbeat from a drive that had been running (power loss, watchdog reset,
  /// NMT reset): its power stage was off for an unknown time. Cleared when the drive
  /// reports Operation enabled again.
  kFaultRestarted = 1u << 4,
  /// The restarted drive could not be commissioned again (identity changed, SDO abort or
  /// timeout): it stays in Pre-operational, without PDOs, until it boots again.
  kFaultRecommissioning = 1u << 5,
};

/// Why the bus as a whole is unusable; bits.
enum TransportFault : std::uint32_t {
  kTransportOk = 0,
  kTransportBusOff = 1u << 0,      ///< the controller reports bus-off (TransportStats::bus_off)
  kTransportSendErrors = 1u << 1,  ///< send_error_cycles consecutive cycles with refused frames
};

/// Everything known about one amplifier; plain data, copied to the ROS side.
struct WheelFeedback {
  std::uint8_t node_id = 0;
  // TPDO1
  bool has_tpdo1 = false;
  double tpdo1_time_s = 0.0;
  std::int32_t position_inc = 0;
  double position_rad = 0.0;          ///< wheel angle, unwrapped from position_inc
  double rim_speed_mps = 0.0;         ///< from the actual velocity (kiwi 0x2004, cia402 0x606C)
  double motor_speed_rad_s = 0.0;     ///< the actual velocity at the motor shaft [rad/s]
  std::uint16_t statusword = 0;
  kiwi_co402_state_t drive_state = KIWI_CO402_NOT_READY_TO_SWITCH_ON;
  std::uint32_t tpdo1_count = 0;
  /// Positions received (kiwi: each TPDO1; cia402: each TPDO2, every tpdo2_sync_divider-th SYNC).
  std::uint32_t position_count = 0;
  // TPDO2 (kiwi profile: currents, bus voltage, fault bits; cia402: position, has_tpdo2 false)
  bool has_tpdo2 = false;
  double current_A = 0.0;
  double bus_voltage_V = 0.0;
  std::uint16_t fault_bits = 0;       ///< KIWI_FAULT_*, latest of TPDO2 and EMCY
  std::uint32_t tpdo2_count = 0;
  // Heartbeat
  bool has_heartbeat = false;
  double heartbeat_time_s = 0.0;
  std::uint8_t nmt_state = KIWI_CO_NMT_STATE_BOOTUP;
  // EMCY
  std::uint16_t last_emcy_code = 0;   ///< 0 after an "error reset" EMCY
  std::uint32_t emcy_count = 0;
  bool emcy_active = false;           ///< non-zero EMCY received, no reset EMCY since
  // Master side
  std::uint32_t faults = kFaultNone;  ///< DriveFault bits
  std::uint16_t controlword_sent = 0;
  std::int32_t target_mrad_s_sent = 0;
  /// The 0x60FF value sent, in the drive's unit (kiwi: mrad/s; cia402: velocity_unit_rad_s).
  std::int32_t target_velocity_sent = 0;
  /// The last RPDO3 sent (per mille of rated torque, motor shaft); all 0 before the first.
  std::int16_t torque_offset_permille_sent = 0;
  std::uint16_t positive_torque_limit_permille_sent = 0;
  std::uint16_t negative_torque_limit_permille_sent = 0;
  double reference_rim_speed_mps = 0.0;
  std::uint32_t fault_resets_sent = 0;
  // Re-commissioning after a restart (CanMaster::enableRecommissioning)
  bool recommissioning = false;          ///< SDO transfers to this drive in progress
  std::uint32_t recommissionings = 0;    ///< completed: identity matched, mapping and 0x1017 written
  std::uint32_t recommission_failures = 0;
  /// What the last successful re-commissioning read of 0x1018:01..04 (all 0 before one): a
  /// drive swapped for another of the same vendor and product shows its own revision and serial.
  std::uint32_t recommissioned_vendor_id = 0, recommissioned_product_code = 0, recommissioned_revision = 0,
                recommissioned_serial = 0;
  /// What it read of 0x1008 (empty before one, or when the drive has none), NUL-terminated,
  /// cut to 63 bytes: a fixed array, as recommission_error.
  char recommissioned_device_name[64] = {};
  /// The last failure's line ("node 2: identity 0x1018:01 (vendor id) = …"), NUL-terminated;
  /// a fixed array so the feedback stays plain data copied without allocation.
  char recommission_error[200] = {};
};

/// Frames the master received but did not use, by reason.
struct RxCounters {
  std::uint64_t frames = 0;           ///< every frame received
  std::uint64_t used = 0;             ///< decoded and applied
  std::uint64_t bad_flags = 0;        ///< extended, RTR or error frames
  std::uint64_t unknown_id = 0;       ///< function code or node id the master does not own
  std::uint64_t bad_dlc = 0;          ///< a known id with the wrong length
  std::uint64_t bad_value = 0;        ///< decoder rejected a field (e.g. heartbeat state)
  std::uint64_t ignored() const { return bad_flags + unknown_id + bad_dlc + bad_value; }
};

struct TxCounters {
  std::uint64_t nmt = 0, rpdo1 = 0, rpdo3 = 0, sync = 0;  ///< rpdo3: the force budget (cia402: RPDO2)
  std::uint64_t send_errors = 0;      ///< transport refused a frame
  int consecutive_error_cycles = 0;   ///< cycles in a row with at least one refused frame
};

enum class BusState : std::uint8_t {
  kStarting,     ///< not every drive is Operational and Operation enabled yet
  kOperational,  ///< every drive Operation enabled, no fault
  kFault,        ///< at least one drive has a fault (see WheelFeedback::faults)
};
const char* toString(BusState state);

class CanMaster {
 public:
  /// `config` must pass validate(); the transport must outlive the master.
  CanMaster(const MasterConfig& config, can::Transport& transport);
  ~CanMaster();
  CanMaster(const CanMaster&) = delete;
  CanMaster& operator=(const CanMaster&) = delete;

  /// From now on a drive that boots again while the master runs (a boot-up heartbeat after
  /// its feedback) is commissioned again: the start-up's steps (drive_commissioning.hpp) for
  /// that node only, its identity checked against `config.expected` where configured, else
  /// against `start_up` (the identities the start-up found; may be empty = not checked).
  /// While that runs the drive gets no PDO and no NMT start; afterwards NMT start and the
  /// enable sequence as at start-up. Call before the loop starts (it allocates).
  void enableRecommissioning(const CommissioningConfig& config, const std::vector<DriveIdentity>& start_up);

  /// Drains received frames and updates feedback and supervision. Returns the number
  /// of frames read.
  int poll(double now_s);

  /// Sends the cycle's frames: NMT when needed, RPDO1 for every wheel, then SYNC.
  /// `rim_speed_refs_mps[i]` is wheel i's reference; it is sent while that drive is
  /// Operation enabled or in Fault reaction active, and in the frame that enables it (0
  /// otherwise). `drive_enabled` false parks every drive in Switched on (motors unpowered)
  /// instead of Operation enabled.
  /// With `forces` (one per wheel), each Operation-enabled wheel whose scaling has a rated
  /// torque, and the one being enabled, also gets an RPDO3 with its force budget, after its
  /// RPDO1; without, none is sent and the amplifiers clamp at their own current limit only.
  void sendCycle(double now_s, const double* rim_speed_refs_mps, bool drive_enabled = true,
                 const WheelForceCommand* forces = nullptr);
  /// sendCycle() with wheel i's target given as it goes on the wire: the motor-shaft
  /// velocity [rad/s] of RPDO1 0x60FF, without the wheel's scaling (radius, gear,
  /// direction). For tools and tests that command the amplifiers directly.
  void sendCycleMotorTargets(double now_s, const double* motor_targets_rad_s, bool drive_enabled = true);

  BusState busState() const { return bus_state_; }
  /// True when no drive has a fault; becomes true again after recovery.
  bool anyFault() const { return bus_state_ == BusState::kFault; }
  bool allOperational() const { return bus_state_ == BusState::kOperational; }
  /// Feedback of all wheels has a TPDO1 newer than feedback_timeout_s.
  bool feedbackFresh(double now_s) const;
  /// TransportFault bits; non-zero makes the bus state kFault.
  std::uint32_t transportFault() const { return transport_fault_; }
  /// Seconds (master clock) of the last change into kOperational; −1 before the first.
  double operationalSince_s() const { return operational_since_s_; }

  int wheelCount() const { return static_cast<int>(config_.node_ids.size()); }
  const WheelFeedback& wheel(int i) const { return wheels_[i]; }
  const RxCounters& rxCounters() const { return rx_; }
  const TxCounters& txCounters() const { return tx_; }
  const MasterConfig& config() const { return config_; }

  /// Description of the first faulted drive ("wheel 2 (node 2): EMCY 0x2310 fault bits 0x01"),
  /// written into `out` (no allocation when out has capacity). Empty when no fault.
  void describeFault(std::string& out) const;
  /// The same from copies of the wheels' feedback and transportFault() (the node's
  /// diagnostics thread describes a snapshot, not the live master).
  static void describeFault(const WheelFeedback* wheels, int count, std::uint32_t transport_fault, std::string& out);

 private:
  void handleFrame(const kiwi_can_frame_t& frame, double now_s);
  int decodeCia402Tpdo(const kiwi_can_frame_t& frame, std::uint32_t function, int index, double now_s);
  void updatePosition(int index, std::int32_t position_inc);
  int wheelIndexOfNode(std::uint8_t node_id) const;
  std::uint16_t nextControlword(WheelFeedback& w, int index, double now_s, bool drive_enabled);
  void updateSupervision(double now_s);
  /// Queues a frame of this cycle; flushSent() sends the queue in one batch (one system call
  /// where the transport can) and counts what failed.
  void send(const kiwi_can_frame_t& frame);
  void flushSent();
  void sendCycleFrames(double now_s, const double* targets, bool motor_units, bool drive_enabled,
                       const WheelForceCommand* forces);
  void sendForceBudget(WheelFeedback& w, const WheelScaling& s, const WheelForceCommand& force);
  void startRecommissioning(int index);
  void stepRecommissioning(double now_s);
  /// The drive gets no PDO and no NMT start: being commissioned again, or refused.
  bool heldForCommissioning(int index) const { return wheels_[index].recommissioning || recommission_failed_[index]; }

  MasterConfig config_;
  can::Transport& transport_;
  std::array<WheelFeedback, kMaxDrives> wheels_{};
  std::array<std::int8_t, 128> wheel_of_node_{};  ///< node id → wheel index, −1 = not ours
  std::array<double, kMaxDrives> last_nmt_start_s_{};
  std::array<double, kMaxDrives> last_fault_reset_s_{};
  std::array<std::int64_t, kMaxDrives> position_unwrapped_inc_{};
  std::array<bool, kMaxDrives> has_position_{};
  std::array<bool, kMaxDrives> fault_reset_high_{};
  std::array<bool, kMaxDrives> restart_pending_{};  ///< boot-up seen, not Operation enabled since
  std::array<bool, kMaxDrives> rebase_position_{};  ///< restarted: the next position is the new origin
  std::array<bool, kMaxDrives> recommission_failed_{};
  /// One single-node commissioner per wheel, built by enableRecommissioning(); null = off.
  std::array<std::unique_ptr<DriveCommissioner>, kMaxDrives> recommissioners_;
  std::uint32_t transport_fault_ = kTransportOk;
  bool cycle_send_failed_ = false;
  /// A cycle's frames: NMT, SDO and RPDOs per drive, then the SYNC (flushed early when full).
  static constexpr int kMaxQueuedFrames = 6 * kMaxDrives + 1;
  std::array<kiwi_can_frame_t, kMaxQueuedFrames> queued_{};
  std::array<can::Status, kMaxQueuedFrames> queued_status_{};
  int queued_count_ = 0;
  double start_time_s_ = -1.0;
  double operational_since_s_ = -1.0;
  std::uint8_t sync_counter_ = 0;
  BusState bus_state_ = BusState::kStarting;
  RxCounters rx_;
  TxCounters tx_;
};

}  // namespace master
}  // namespace kiwi_controller
