// Start-up identification and configuration of the drives by SDO (ROS-free, non-blocking;
// docs/can_protocol.md, "Commissioning"). Before the control loop starts, for each node id:
// 0x1000 must be a CiA 402 device type, 0x1018 the identity configured (when one is), 0x1008
// the device name (optional object), 0x6076 (rated torque, when the force budget is on: must
// be > 0), then 0x1017 (heartbeat period) is written, then the PDO
// mapping of MasterConfig::profile: kiwi puts the drive in NMT Pre-operational, reads the
// PDO COB-IDs and transmission types (0x1400/0x1402/0x1800 sub 1, 2; 0x1801 sub 1), writes
// 0x1801:02 = tpdo2_sync_divider and reads it back, reads the mapping objects the master uses
// and refuses anything but the kiwi defaults (KIWI_CO_MAP_* of kiwi_canopen.h); cia402 puts the
// drive in NMT Pre-operational, checks csv in 0x6502, maps the standard layout with CiA 301's
// procedure (COB-ID not valid, count 0, entries, count, COB-ID valid), disables the other
// PDOs and writes 0x6060 = 9 (csv). A drive that
// is not what the configuration expects is refused with one line naming the node and what it
// found. Runs on any transport through runCommissioning(), or frame by frame in lockstep tests
// and in CanMaster, for one restarted drive at a time (CanMaster::enableRecommissioning).
#pragma once

#include "kiwi_controller/master/can_master.hpp"
#include "kiwi_controller/master/sdo_client.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace kiwi_controller {
namespace master {

/// What a drive says it is (0x1000, 0x1018, 0x1008).
struct DriveIdentity {
  bool identified = false;        ///< every mandatory object was read
  std::uint32_t device_type = 0;  ///< 0x1000
  std::uint32_t vendor_id = 0, product_code = 0, revision = 0, serial = 0;  ///< 0x1018:01..04
  std::string device_name;        ///< 0x1008, empty when the drive has none
  std::uint16_t heartbeat_period_ms = 0;  ///< written to 0x1017
  std::uint32_t supported_modes = 0;      ///< 0x6502 (cia402 profile; 0 = not read)
  /// 0x6076 [mN m at the motor], read when the force budget is on (0 = not read): the unit of
  /// the torques the master sends (per mille of it), so the master scales with the drive's.
  std::uint32_t rated_torque_mNm = 0;
  bool pdos_configured = false;           ///< the profile's mapping was checked (kiwi) or written (cia402)
};

/// A configured identity; a field < 0 is not checked.
struct ExpectedIdentity {
  std::int64_t vendor_id = -1;
  std::int64_t product_code = -1;
  /// The values are what the drive reported at start-up (re-commissioning after a restart),
  /// not parameters: the error line says "at start-up" instead of "configured".
  bool from_start_up = false;
  /// 0x6076 as read at start-up (re-commissioning: the master's scaling was made with it);
  /// < 0 = not checked.
  std::int64_t rated_torque_mNm = -1;
};

struct CommissioningConfig {
  std::uint16_t heartbeat_period_ms = 100;  ///< 0x1017; 0 = heartbeat off (refused by validate)
  std::vector<ExpectedIdentity> expected;   ///< empty, or one per wheel
  double sdo_timeout_s = 0.5;               ///< one response
  double boot_timeout_s = 10.0;             ///< a drive that has not answered by then is refused
  /// The master sends the force budget (kiwi: RPDO3 0x1602 is checked; cia402: RPDO2 is
  /// mapped to 0x60B2 + 0x60E0 + 0x60E1, else disabled).
  bool force_budget = false;
};

/// Empty when usable, else one line naming the field.
std::string validate(const CommissioningConfig& config, std::size_t wheels, double heartbeat_timeout_s);

class DriveCommissioner {
 public:
  DriveCommissioner(const MasterConfig& master, const CommissioningConfig& config);

  /// Starts transfers, checks results; call with every new time (and after onFrame).
  void step(double now_s);
  /// Starts over from the first node's first object (a drive that booted again): the
  /// identities are cleared, a transfer in progress is forgotten. Reuses the step list's
  /// storage, so a commissioner built once commissions again without growing.
  void restart();
  bool nextFrame(kiwi_can_frame_t& out) {
    if (nmt_pending_) {  // before the SDO requests that follow it
      out = nmt_frame_;
      nmt_pending_ = false;
      return true;
    }
    return sdo_.nextFrame(out);
  }
  /// True when the frame was an SDO response for the transfer in progress.
  bool onFrame(const kiwi_can_frame_t& frame, double now_s) { return sdo_.onFrame(frame, now_s); }

  bool finished() const { return finished_; }
  bool ok() const { return finished_ && error_.empty(); }
  /// One line naming the node and what it found; empty while running or when ok.
  const std::string& error() const { return error_; }
  const DriveIdentity& identity(int wheel) const { return identities_[wheel]; }
  int wheelCount() const { return static_cast<int>(identities_.size()); }

 private:
  enum class Op : std::uint8_t {
    kUpload,      ///< identity objects
    kDownload,    ///< value of `size` bytes
    kCheck,       ///< upload, must equal value (kiwi profile's mapping)
    kModes,       ///< upload 0x6502, needs csv (bit 8)
    kPreOperational,  ///< NMT enter Pre-operational, no SDO
  };
  struct StepSpec {
    Op op;
    std::uint16_t index;
    std::uint8_t subindex;
    bool optional;  ///< "object does not exist" is accepted
    std::uint32_t value = 0;
    std::uint8_t size = 4;
  };
  void buildSteps(std::uint8_t node);
  void startStep(double now_s);
  void finishStep(double now_s);
  void fail(const std::string& line);

  MasterConfig master_;
  CommissioningConfig config_;
  SdoClient sdo_;
  std::vector<DriveIdentity> identities_;
  std::vector<StepSpec> steps_;
  int wheel_ = 0;
  std::size_t step_ = 0;
  bool started_ = false;
  bool finished_ = false;
  double start_s_ = -1.0;
  std::string error_;
  bool nmt_pending_ = false;
  kiwi_can_frame_t nmt_frame_{};
};

/// Runs the commissioner on a live transport until it finishes (start-up only). Frames that
/// are not SDO responses are dropped: the master sees the next heartbeats. Returns error().
std::string runCommissioning(DriveCommissioner& commissioner, can::Transport& transport,
                             const std::function<double()>& now_s);

/// The force budget's torque unit of each drive becomes the drive's own 0x6076 (when it was
/// read): `master.scaling[i].rated_torque_Nm`. Returns one line per wheel whose value differs
/// from the configured one by more than 0.1 % (for the log), else nothing.
std::vector<std::string> adoptRatedTorques(const std::vector<DriveIdentity>& identities, MasterConfig& master);

/// "node 1: kiwi_servo, vendor 0x00000000 product 0x… revision … serial …" for logs and diagnostics.
std::string describeIdentity(std::uint8_t node_id, const DriveIdentity& identity);

}  // namespace master
}  // namespace kiwi_controller
