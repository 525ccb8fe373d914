#include "kiwi_controller/master/can_master.hpp"
#include "kiwi_controller/common/format_number.hpp"
#include "kiwi_controller/master/drive_commissioning.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace kiwi_controller {
namespace master {

namespace {

bool within(double value, double low, double high) { return std::isfinite(value) && value >= low && value <= high; }

}  // namespace

const char* toString(BusState state) {
  switch (state) {
    case BusState::kStarting: return "starting";
    case BusState::kOperational: return "operational";
    case BusState::kFault: return "fault";
  }
  return "?";
}

std::string validate(const MasterConfig& c) {
  if (c.node_ids.empty()) return "node_ids: must list one node id per wheel";
  if (c.node_ids.size() > static_cast<std::size_t>(kMaxDrives))
    return "node_ids: at most " + std::to_string(kMaxDrives) + " drives";
  if (c.scaling.size() != c.node_ids.size())
    return "scaling: one entry per node id needed (" + std::to_string(c.node_ids.size()) + ")";
  for (std::size_t i = 0; i < c.node_ids.size(); ++i) {
    const std::string at = "node_ids[" + std::to_string(i) + "]";
    if (!kiwi_co_node_id_valid(c.node_ids[i]))
      return at + ": " + std::to_string(c.node_ids[i]) + " outside 1..127";
    for (std::size_t j = 0; j < i; ++j)
      if (c.node_ids[j] == c.node_ids[i]) return at + ": " + std::to_string(c.node_ids[i]) + " used twice";
    const WheelScaling& s = c.scaling[i];
    const std::string sat = "scaling[" + std::to_string(i) + "]";
    if (!(s.wheel_radius_m > 0) || !std::isfinite(s.wheel_radius_m)) return sat + ".wheel_radius_m: must be > 0";
    if (!(s.gear_ratio > 0) || !std::isfinite(s.gear_ratio)) return sat + ".gear_ratio: must be > 0";
    if (!(s.encoder_counts_per_rev >= 1) || !std::isfinite(s.encoder_counts_per_rev) ||
        s.encoder_counts_per_rev != std::floor(s.encoder_counts_per_rev))
      return sat + ".encoder_counts_per_rev: must be an integer >= 1" + gotValue(s.encoder_counts_per_rev);
    if (s.direction != 1.0 && s.direction != -1.0) return sat + ".direction: must be +1 or -1" + gotValue(s.direction);
    if (!(s.rated_torque_Nm >= 0) || !std::isfinite(s.rated_torque_Nm))
      return sat + ".rated_torque_Nm: must be >= 0 (0 = no force budget)" + gotValue(s.rated_torque_Nm);
    if (!within(s.velocity_unit_rad_s, 1e-9, 1e3))
      return sat + ".velocity_unit_rad_s: must be within 1e-9..1000 rad/s per unit" + gotValue(s.velocity_unit_rad_s);
    // the kiwi profile's frames carry mrad/s; another unit needs the standard mapping
    if (c.profile == DriveProfile::kKiwi && s.velocity_unit_rad_s != 0.001)
      return sat + ".velocity_unit_rad_s: the kiwi profile's 0x60FF is 0.001 rad/s (set the cia402 profile for another unit)" +
             gotValue(s.velocity_unit_rad_s);
  }
  if (!within(c.heartbeat_timeout_s, 0.01, 10.0))
    return "heartbeat_timeout_s: must be within 0.01..10 s" + gotValue(c.heartbeat_timeout_s);
  if (!within(c.fault_reset_retry_s, 0.01, 10.0))
    return "fault_reset_retry_s: must be within 0.01..10 s" + gotValue(c.fault_reset_retry_s);
  if (!(c.nmt_retry_s > 0) || !std::isfinite(c.nmt_retry_s)) return "nmt_retry_s: must be > 0";
  if (!(c.feedback_timeout_s > 0) || !std::isfinite(c.feedback_timeout_s)) return "feedback_timeout_s: must be > 0";
  if (c.send_error_cycles < 1) return "send_error_cycles: must be >= 1";
  if (c.tpdo2_sync_divider < 1 || c.tpdo2_sync_divider > 240)
    return "tpdo2_sync_divider: must be within 1..240 (CiA 301 transmission type) (got " +
           std::to_string(c.tpdo2_sync_divider) + ")";
  return {};
}

CanMaster::CanMaster(const MasterConfig& config, can::Transport& transport)
    : config_(config), transport_(transport) {
  wheel_of_node_.fill(-1);
  for (int i = 0; i < wheelCount(); ++i) {
    wheels_[i].node_id = config_.node_ids[i];
    wheel_of_node_[config_.node_ids[i]] = static_cast<std::int8_t>(i);
    last_nmt_start_s_[i] = -1e9;
    last_fault_reset_s_[i] = -1e9;
  }
}

CanMaster::~CanMaster() = default;

// Re-commissioning runs in the control loop, stepped once per cycle, not on a thread of its
// own: the SdoClient never blocks, one transfer per drive is in flight (at most one request
// plus one NMT frame go out per cycle, its response is one of the frames poll() drains
// anyway), so a cycle's extra work is a few comparisons; and the frames share the loop's
// transport and clock, with no second reader racing poll() for the 0x580 + n responses and
// no lock between the loop and another thread. The price: one transfer per control period
// (about 27 cycles in the kiwi profile, 33 in cia402, plus the name's segments).
void CanMaster::enableRecommissioning(const CommissioningConfig& config, const std::vector<DriveIdentity>& start_up) {
  for (int i = 0; i < wheelCount(); ++i) {
    MasterConfig one = config_;
    one.node_ids = {config_.node_ids[i]};
    one.scaling = {config_.scaling[i]};
    CommissioningConfig c = config;
    ExpectedIdentity e = config.expected.empty() ? ExpectedIdentity{} : config.expected[i];
    // Not configured: the drive must still be the one found at start-up.
    if (i < static_cast<int>(start_up.size()) && start_up[i].identified) {
      if (e.vendor_id < 0) e = {start_up[i].vendor_id, e.product_code, true};
      if (e.product_code < 0) e = {e.vendor_id, start_up[i].product_code, true};
      if (start_up[i].rated_torque_mNm > 0) e.rated_torque_mNm = start_up[i].rated_torque_mNm;
    }
    c.expected = {e};
    recommissioners_[i].reset(new DriveCommissioner(one, c));
    recommissioners_[i]->restart();  // sizes the step list once, here, not in the loop
  }
}

void CanMaster::startRecommissioning(int i) {
  if (!recommissioners_[i]) return;
  WheelFeedback& w = wheels_[i];
  recommissioners_[i]->restart();
  recommission_failed_[i] = false;
  w.recommissioning = true;
}

void CanMaster::stepRecommissioning(double now_s) {
  for (int i = 0; i < wheelCount(); ++i) {
    WheelFeedback& w = wheels_[i];
    if (!w.recommissioning) continue;
    DriveCommissioner& c = *recommissioners_[i];
    c.step(now_s);
    if (!c.finished()) continue;
    w.recommissioning = false;
    if (c.ok()) {
      ++w.recommissionings;
      const DriveIdentity& id = c.identity(0);
      w.recommissioned_vendor_id = id.vendor_id;
      w.recommissioned_product_code = id.product_code;
      w.recommissioned_revision = id.revision;
      w.recommissioned_serial = id.serial;
      std::snprintf(w.recommissioned_device_name, sizeof w.recommissioned_device_name, "%s", id.device_name.c_str());
      last_nmt_start_s_[i] = -1e9;  // NMT start in this cycle's sendCycle
    } else {
      recommission_failed_[i] = true;
      ++w.recommission_failures;
      std::snprintf(w.recommission_error, sizeof w.recommission_error, "%s", c.error().c_str());
    }
  }
}

int CanMaster::wheelIndexOfNode(std::uint8_t node_id) const {
  return node_id < wheel_of_node_.size() ? wheel_of_node_[node_id] : -1;
}

int CanMaster::poll(double now_s) {
  if (start_time_s_ < 0) start_time_s_ = now_s;
  // What is there, in batches (one timed transport call per batch, not per frame).
  constexpr int kBatch = 16;
  kiwi_can_frame_t frames[kBatch];
  int count = 0;
  for (;;) {
    const int n = transport_.receiveBatch(frames, kBatch);
    for (int i = 0; i < n; ++i) handleFrame(frames[i], now_s);
    count += n;
    if (n < kBatch) break;
  }
  stepRecommissioning(now_s);
  updateSupervision(now_s);
  return count;
}

void CanMaster::handleFrame(const kiwi_can_frame_t& frame, double now_s) {
  ++rx_.frames;
  if (frame.flags & (KIWI_CAN_FLAG_EXTENDED | KIWI_CAN_FLAG_RTR | KIWI_CAN_FLAG_ERROR)) {
    ++rx_.bad_flags;
    return;
  }
  std::uint32_t function = kiwi_co_cob_function(frame.id);
  const std::uint8_t node = kiwi_co_cob_node(frame.id);
  const int index = (frame.id > KIWI_CAN_SFF_MASK) ? -1 : wheelIndexOfNode(node);
  // An SDO response of a drive being commissioned again goes to its commissioner.
  if (index >= 0 && function == KIWI_SDO_COB_RESPONSE && wheels_[index].recommissioning &&
      recommissioners_[index]->onFrame(frame, now_s)) {
    ++rx_.used;
    return;
  }
  // Our own frame types (NMT, SYNC, RPDOs) from another master are not ours to use.
  if (index < 0 || (function != KIWI_CO_COB_TPDO1 && function != KIWI_CO_COB_TPDO2 &&
                    function != KIWI_CO_COB_HEARTBEAT && function != KIWI_CO_COB_EMCY)) {
    ++rx_.unknown_id;
    return;
  }
  WheelFeedback& w = wheels_[index];
  const WheelScaling& s = config_.scaling[index];
  int rc = KIWI_CO_ERR_ID;
  if (config_.profile == DriveProfile::kCia402 &&
      (function == KIWI_CO_COB_TPDO1 || function == KIWI_CO_COB_TPDO2)) {
    rc = decodeCia402Tpdo(frame, function, index, now_s);
    function = 0;  // decoded
  }
  switch (function) {
    case KIWI_CO_COB_TPDO1: {
      kiwi_co_tpdo1_t p;
      rc = kiwi_co_tpdo1_decode(&frame, node, &p);
      if (rc != KIWI_CO_OK) break;
      updatePosition(index, p.position_actual_inc);
      w.rim_speed_mps = s.motorDradPerSToRimSpeed(p.velocity_actual_drad_s);
      w.motor_speed_rad_s = 0.1 * p.velocity_actual_drad_s;
      w.statusword = p.statusword;
      w.drive_state = kiwi_co402_state_from_statusword(p.statusword);
      if (w.drive_state == KIWI_CO402_OPERATION_ENABLED) restart_pending_[index] = false;
      w.has_tpdo1 = true;
      w.tpdo1_time_s = now_s;
      ++w.tpdo1_count;
      break;
    }
    case KIWI_CO_COB_TPDO2: {
      kiwi_co_tpdo2_t p;
      rc = kiwi_co_tpdo2_decode(&frame, node, &p);
      if (rc != KIWI_CO_OK) break;
      w.current_A = p.current_actual_mA * 1e-3;
      w.bus_voltage_V = p.bus_voltage_mV * 1e-3;
      w.fault_bits = p.fault_bits;
      w.has_tpdo2 = true;
      ++w.tpdo2_count;
      break;
    }
    case KIWI_CO_COB_HEARTBEAT: {
      std::uint8_t state;
      rc = kiwi_co_heartbeat_decode(&frame, node, &state);
      if (rc != KIWI_CO_OK) break;
      // A boot-up after this drive has sent feedback: it restarted under us.
      if (state == KIWI_CO_NMT_STATE_BOOTUP && w.has_tpdo1) {
        restart_pending_[index] = true;
        // Its state machine starts over; its position counter may too (odometry continues
        // from where the drive was last heard, the motion while it was off is unknown).
        w.drive_state = KIWI_CO402_NOT_READY_TO_SWITCH_ON;
        rebase_position_[index] = true;
        startRecommissioning(index);
      }
      w.nmt_state = state;
      w.has_heartbeat = true;
      w.heartbeat_time_s = now_s;
      break;
    }
    case KIWI_CO_COB_EMCY: {
      kiwi_co_emcy_t e;
      rc = kiwi_co_emcy_decode(&frame, node, &e);
      if (rc != KIWI_CO_OK) break;
      ++w.emcy_count;
      w.last_emcy_code = e.error_code;
      w.fault_bits = e.fault_bits;
      // "Error reset / no error" (0x0000) is sent when the last fault has been cleared.
      w.emcy_active = e.error_code != KIWI_CO_EMCY_NO_ERROR;
      break;
    }
    default: break;
  }
  if (rc == KIWI_CO_OK) {
    ++rx_.used;
  } else if (rc == KIWI_CO_ERR_DLC) {
    ++rx_.bad_dlc;
  } else {
    ++rx_.bad_value;
  }
}

void CanMaster::updatePosition(int index, std::int32_t position_inc) {
  WheelFeedback& w = wheels_[index];
  if (rebase_position_[index]) {
    rebase_position_[index] = false;
  } else if (has_position_[index]) {
    // Wrap-safe: the 32-bit counter difference is the motion since the last position.
    const std::int32_t delta =
        static_cast<std::int32_t>(static_cast<std::uint32_t>(position_inc) - static_cast<std::uint32_t>(w.position_inc));
    position_unwrapped_inc_[index] += delta;
  } else {
    position_unwrapped_inc_[index] = position_inc;
  }
  has_position_[index] = true;
  ++w.position_count;
  w.position_inc = position_inc;
  w.position_rad = config_.scaling[index].incrementsToWheelRad(static_cast<double>(position_unwrapped_inc_[index]));
}

// The standard layout commissioning mapped (can_master.hpp, MasterConfig::profile):
// TPDO1 = 0x6041 statusword (2 bytes) + 0x606C velocity actual (4), TPDO2 = 0x6064 (4).
int CanMaster::decodeCia402Tpdo(const kiwi_can_frame_t& frame, std::uint32_t function, int index, double now_s) {
  WheelFeedback& w = wheels_[index];
  const WheelScaling& s = config_.scaling[index];
  if (function == KIWI_CO_COB_TPDO1) {
    if (frame.dlc != 6) return KIWI_CO_ERR_DLC;
    w.statusword = kiwi_co_get_u16(&frame.data[0]);
    const std::int32_t velocity = kiwi_co_u32_to_i32(kiwi_co_get_u32(&frame.data[2]));
    w.motor_speed_rad_s = velocity * s.velocity_unit_rad_s;
    w.rim_speed_mps = s.motorRadPerSToRimSpeed(w.motor_speed_rad_s);
    w.drive_state = kiwi_co402_state_from_statusword(w.statusword);
    if (w.drive_state == KIWI_CO402_OPERATION_ENABLED) restart_pending_[index] = false;
    w.has_tpdo1 = true;
    w.tpdo1_time_s = now_s;
    ++w.tpdo1_count;
    return KIWI_CO_OK;
  }
  if (frame.dlc != 4) return KIWI_CO_ERR_DLC;
  updatePosition(index, kiwi_co_u32_to_i32(kiwi_co_get_u32(&frame.data[0])));
  ++w.tpdo2_count;
  return KIWI_CO_OK;
}

void CanMaster::updateSupervision(double now_s) {
  bool any_fault = false, all_enabled = true;
  for (int i = 0; i < wheelCount(); ++i) {
    WheelFeedback& w = wheels_[i];
    std::uint32_t faults = kFaultNone;
    const double last_heard_s = w.has_heartbeat ? w.heartbeat_time_s : start_time_s_;
    if (now_s - last_heard_s > config_.heartbeat_timeout_s) faults |= kFaultHeartbeatLost;
    if (w.emcy_active) faults |= kFaultEmcy;
    if (w.has_tpdo1 &&
        (w.drive_state == KIWI_CO402_FAULT || w.drive_state == KIWI_CO402_FAULT_REACTION_ACTIVE))
      faults |= kFaultDriveState;
    if (w.fault_bits != 0) faults |= kFaultBits;
    if (restart_pending_[i]) faults |= kFaultRestarted;
    if (recommission_failed_[i]) faults |= kFaultRecommissioning;
    w.faults = faults;
    any_fault |= faults != kFaultNone;
    all_enabled &= w.has_tpdo1 && w.drive_state == KIWI_CO402_OPERATION_ENABLED &&
                   now_s - w.tpdo1_time_s <= config_.feedback_timeout_s;
  }
  // The transport: bus-off as the controller reports it, or frames refused cycle after cycle.
  transport_fault_ = kTransportOk;
  if (transport_.stats().bus_off) transport_fault_ |= kTransportBusOff;
  if (tx_.consecutive_error_cycles >= config_.send_error_cycles) transport_fault_ |= kTransportSendErrors;
  any_fault |= transport_fault_ != kTransportOk;
  const BusState next = any_fault ? BusState::kFault
                        : all_enabled ? BusState::kOperational
                                      : BusState::kStarting;
  if (next == BusState::kOperational && bus_state_ != BusState::kOperational) operational_since_s_ = now_s;
  bus_state_ = next;
}

bool CanMaster::feedbackFresh(double now_s) const {
  for (int i = 0; i < wheelCount(); ++i)
    if (!wheels_[i].has_tpdo1 || now_s - wheels_[i].tpdo1_time_s > config_.feedback_timeout_s) return false;
  return true;
}

std::uint16_t CanMaster::nextControlword(WheelFeedback& w, int i, double now_s, bool drive_enabled) {
  // The statusword lags the controlword by one SYNC; repeating a command is harmless,
  // every transition below is idempotent in its target state.
  switch (w.drive_state) {
    case KIWI_CO402_FAULT: {
      // Rising edge of bit 7, one cycle high, retried while the drive stays in Fault.
      if (!fault_reset_high_[i] && now_s - last_fault_reset_s_[i] >= config_.fault_reset_retry_s) {
        fault_reset_high_[i] = true;
        last_fault_reset_s_[i] = now_s;
        ++w.fault_resets_sent;
        return KIWI_CW_CMD_FAULT_RESET;
      }
      fault_reset_high_[i] = false;
      return KIWI_CW_CMD_DISABLE_VOLTAGE;
    }
    case KIWI_CO402_FAULT_REACTION_ACTIVE:
      fault_reset_high_[i] = false;
      return KIWI_CW_CMD_DISABLE_VOLTAGE;
    case KIWI_CO402_SWITCH_ON_DISABLED:
      return KIWI_CW_CMD_SHUTDOWN;
    case KIWI_CO402_READY_TO_SWITCH_ON:
      return KIWI_CW_CMD_SWITCH_ON;
    case KIWI_CO402_SWITCHED_ON:
      return drive_enabled ? KIWI_CW_CMD_ENABLE_OPERATION : KIWI_CW_CMD_SWITCH_ON;
    case KIWI_CO402_OPERATION_ENABLED:
    case KIWI_CO402_QUICK_STOP_ACTIVE:
      return drive_enabled ? KIWI_CW_CMD_ENABLE_OPERATION : KIWI_CW_CMD_DISABLE_OPERATION;
    case KIWI_CO402_NOT_READY_TO_SWITCH_ON:
    default:
      // No statusword yet (or booting): Shutdown is the first step of the sequence.
      return KIWI_CW_CMD_SHUTDOWN;
  }
}

void CanMaster::send(const kiwi_can_frame_t& frame) {
  if (queued_count_ == kMaxQueuedFrames) flushSent();
  queued_[queued_count_++] = frame;
}

void CanMaster::flushSent() {
  if (queued_count_ == 0) return;
  if (transport_.sendBatch(queued_.data(), queued_count_, queued_status_.data()) != queued_count_) {
    for (int i = 0; i < queued_count_; ++i) {
      if (queued_status_[i] == can::Status::kOk) continue;
      ++tx_.send_errors;
      cycle_send_failed_ = true;
    }
  }
  queued_count_ = 0;
}

void CanMaster::sendCycle(double now_s, const double* rim_speed_refs_mps, bool drive_enabled,
                          const WheelForceCommand* forces) {
  sendCycleFrames(now_s, rim_speed_refs_mps, false, drive_enabled, forces);
}

void CanMaster::sendCycleMotorTargets(double now_s, const double* motor_targets_rad_s, bool drive_enabled) {
  sendCycleFrames(now_s, motor_targets_rad_s, true, drive_enabled, nullptr);
}

void CanMaster::sendForceBudget(WheelFeedback& w, const WheelScaling& s, const WheelForceCommand& force) {
  // A non-finite budget is not sent: the amplifier holds the last one (never happens with
  // the limiter's finite outputs; a guard for other callers).
  if (!std::isfinite(force.feed_forward_N) || !std::isfinite(force.min_N) || !std::isfinite(force.max_N)) return;
  // A reversed motor swaps the limits; the limits round towards zero (never wider than
  // the budget), the offset to the nearest per mille.
  const double offset = s.rimForceToPermille(force.feed_forward_N);
  const double at_min = s.rimForceToPermille(force.min_N), at_max = s.rimForceToPermille(force.max_N);
  const double positive = std::max(at_min, at_max), negative = -std::min(at_min, at_max);
  auto limit = [](double permille) {
    if (!(permille > 0.0)) return std::uint16_t{0};
    return static_cast<std::uint16_t>(std::min(65535.0, std::floor(permille)));
  };
  kiwi_co_rpdo3_t pdo;
  pdo.torque_offset_permille = static_cast<std::int16_t>(std::lround(std::max(-32768.0, std::min(32767.0, offset))));
  pdo.positive_torque_limit_permille = limit(positive);
  pdo.negative_torque_limit_permille = limit(negative);
  kiwi_can_frame_t frame;
  kiwi_co_rpdo3_encode(&frame, w.node_id, &pdo);
  // cia402: the same three objects in the same order, mapped to RPDO2
  if (config_.profile == DriveProfile::kCia402) frame.id = KIWI_CO_COB_RPDO2 + w.node_id;
  send(frame);
  ++tx_.rpdo3;
  w.torque_offset_permille_sent = pdo.torque_offset_permille;
  w.positive_torque_limit_permille_sent = pdo.positive_torque_limit_permille;
  w.negative_torque_limit_permille_sent = pdo.negative_torque_limit_permille;
}

void CanMaster::sendCycleFrames(double now_s, const double* targets, bool motor_units, bool drive_enabled,
                                const WheelForceCommand* forces) {
  if (start_time_s_ < 0) start_time_s_ = now_s;
  cycle_send_failed_ = false;
  kiwi_can_frame_t frame;
  for (int i = 0; i < wheelCount(); ++i) {
    WheelFeedback& w = wheels_[i];
    // A drive is Operational once its heartbeat says so or a TPDO1 (sent only in
    // Operational) arrived after its last heartbeat; otherwise start it.
    const bool operational = (w.has_heartbeat && w.nmt_state == KIWI_CO_NMT_STATE_OPERATIONAL) ||
                             (w.has_tpdo1 && w.tpdo1_time_s >= w.heartbeat_time_s);
    if (heldForCommissioning(i)) {
      // CiA 301: a drive being configured stays in Pre-operational (SDO, no PDO); NMT start
      // follows the last transfer. Bounded: one SDO request (+ one NMT) per drive and cycle.
      if (w.recommissioning)
        while (recommissioners_[i]->nextFrame(frame)) send(frame);
      continue;
    }
    if (!operational && now_s - last_nmt_start_s_[i] >= config_.nmt_retry_s) {
      kiwi_co_nmt_encode(&frame, KIWI_CO_NMT_START, w.node_id);
      send(frame);
      ++tx_.nmt;
      last_nmt_start_s_[i] = now_s;
    }
  }
  for (int i = 0; i < wheelCount(); ++i) {
    WheelFeedback& w = wheels_[i];
    if (heldForCommissioning(i)) {
      w.controlword_sent = 0;
      w.target_mrad_s_sent = 0;
      w.target_velocity_sent = 0;
      w.reference_rim_speed_mps = 0.0;
      continue;
    }
    const std::uint16_t controlword = nextControlword(w, i, now_s, drive_enabled);
    // A drive in Fault reaction active ramps itself to standstill, and takes the target
    // when it is nearer standstill (firmware): the limiter's braking reference keeps the
    // faulted wheel on the same braking path as the others.
    // The frame that enables a drive (Switched on → Operation enabled) carries the plan's
    // target and, after it, the budget: the amplifier enables on this RPDO1 and runs its loop
    // from the next tick, so a target of 0 would brake a wheel that still rolls (a recovery
    // mid-stop) at its full current limit, unclamped, until the next cycle.
    const bool enabling = w.drive_state == KIWI_CO402_SWITCHED_ON && controlword == KIWI_CW_CMD_ENABLE_OPERATION;
    const bool driving = (w.drive_state == KIWI_CO402_OPERATION_ENABLED ||
                          w.drive_state == KIWI_CO402_FAULT_REACTION_ACTIVE || enabling) && drive_enabled;
    const double target = driving && std::isfinite(targets[i]) ? targets[i] : 0.0;
    const WheelScaling& s = config_.scaling[i];
    const double target_mrad_s = motor_units ? target * 1000.0 : s.rimSpeedToMotorMradPerS(target);
    const double ref = motor_units ? s.motorDradPerSToRimSpeed(target * 10.0) : target;
    kiwi_co_rpdo1_t pdo;
    pdo.controlword = controlword;
    pdo.target_velocity_mrad_s = kiwi_co_round_sat_i32(static_cast<float>(target_mrad_s));
    pdo.mode_of_operation = KIWI_CO_MODE_CSV;
    std::int32_t target_units = pdo.target_velocity_mrad_s;
    if (config_.profile == DriveProfile::kCia402) {
      // RPDO1 = 0x6040 controlword + 0x60FF target velocity in the drive's unit (6 bytes)
      target_units = static_cast<std::int32_t>(std::lround(
          std::max(-2147483648.0, std::min(2147483647.0, target_mrad_s * 0.001 / s.velocity_unit_rad_s))));
      frame = kiwi_can_frame_t{};
      frame.id = KIWI_CO_COB_RPDO1 + w.node_id;
      frame.dlc = 6;
      kiwi_co_put_u16(&frame.data[0], controlword);
      kiwi_co_put_u32(&frame.data[2], static_cast<std::uint32_t>(target_units));
    } else {
      kiwi_co_rpdo1_encode(&frame, w.node_id, &pdo);
    }
    send(frame);
    ++tx_.rpdo1;
    w.controlword_sent = controlword;
    w.target_mrad_s_sent = pdo.target_velocity_mrad_s;
    w.target_velocity_sent = target_units;
    w.reference_rim_speed_mps = ref;
    // A drive that follows the node's plan gets its budget after its RPDO1: an amplifier
    // keeps a budget only while Operation enabled, which the enabling RPDO1 starts. In Fault
    // reaction active it ramps on its own; after an encoder fault (on its back-EMF estimate)
    // it clamps that ramp to the budget's larger limit, which follows the braking plan.
    if (forces != nullptr && s.rated_torque_Nm > 0.0 && drive_enabled &&
        (w.drive_state == KIWI_CO402_OPERATION_ENABLED || enabling ||
         w.drive_state == KIWI_CO402_FAULT_REACTION_ACTIVE))
      sendForceBudget(w, s, forces[i]);
  }
  if (config_.sync_counter) sync_counter_ = sync_counter_ >= 240 ? 1 : sync_counter_ + 1;
  kiwi_co_sync_encode(&frame, config_.sync_counter ? sync_counter_ : 0);
  send(frame);
  ++tx_.sync;
  flushSent();
  tx_.consecutive_error_cycles = cycle_send_failed_ ? tx_.consecutive_error_cycles + 1 : 0;
}

void CanMaster::describeFault(std::string& out) const {
  describeFault(wheels_.data(), wheelCount(), transport_fault_, out);
}

void CanMaster::describeFault(const WheelFeedback* wheels, int count, std::uint32_t transport_fault,
                              std::string& out) {
  out.clear();
  if (transport_fault != kTransportOk) {
    out.append("CAN transport:");
    if (transport_fault & kTransportBusOff) out.append(" bus-off");
    if (transport_fault & kTransportSendErrors) out.append(" frames refused in consecutive cycles");
    return;
  }
  for (int i = 0; i < count; ++i) {
    const WheelFeedback& w = wheels[i];
    if (w.faults == kFaultNone) continue;
    char line[320];
    if (w.faults & kFaultRecommissioning) {
      std::snprintf(line, sizeof line, "wheel %d (node %u): restarted, re-commissioning failed: %s", i + 1,
                    static_cast<unsigned>(w.node_id), w.recommission_error);
      out.append(line);
      return;
    }
    std::snprintf(line, sizeof line, "wheel %d (node %u):%s%s%s%s%s EMCY 0x%04X fault bits 0x%02X", i + 1,
                  static_cast<unsigned>(w.node_id), (w.faults & kFaultHeartbeatLost) ? " heartbeat lost" : "",
                  (w.faults & kFaultRestarted) ? (w.recommissioning ? " restarted, re-commissioning" : " restarted") : "",
                  (w.faults & kFaultEmcy) ? " EMCY" : "", (w.faults & kFaultDriveState) ? " drive in Fault" : "",
                  (w.faults & kFaultBits) ? " fault bits set" : "", static_cast<unsigned>(w.last_emcy_code),
                  static_cast<unsigned>(w.fault_bits));
    out.append(line);
    return;
  }
}

}  // namespace master
}  // namespace kiwi_controller
