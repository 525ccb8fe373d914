#include "kiwi_controller/sim/bus_master.hpp"

namespace kiwi_controller {
namespace sim {

BusMaster::BusMaster(can::Transport& bus, std::uint8_t first_node_id)
    : bus_(bus), first_node_id_(first_node_id) {}

void BusMaster::send(const kiwi_can_frame_t& frame) {
  if (bus_.send(frame) != can::Status::kOk) ++send_failures_;
}

kiwi_co402_state_t BusMaster::driveState(int wheel) const {
  if (tpdo1_count_[wheel] == 0) return KIWI_CO402_NOT_READY_TO_SWITCH_ON;
  return kiwi_co402_state_from_statusword(tpdo1_[wheel].statusword);
}

bool BusMaster::enabled() const {
  for (int i = 0; i < kWheels; ++i)
    if (driveState(i) != KIWI_CO402_OPERATION_ENABLED) return false;
  return true;
}

void BusMaster::cycle() {
  kiwi_can_frame_t frame;
  while (tryReceive(bus_, frame)) {
    const std::uint32_t function = kiwi_co_cob_function(frame.id);
    const std::uint8_t node = kiwi_co_cob_node(frame.id);
    const int wheel = static_cast<int>(node) - first_node_id_;
    if (wheel < 0 || wheel >= kWheels) continue;
    if (function == KIWI_CO_COB_TPDO1) {
      if (kiwi_co_tpdo1_decode(&frame, node, &tpdo1_[wheel]) == KIWI_CO_OK) ++tpdo1_count_[wheel];
    } else if (function == KIWI_CO_COB_TPDO2) {
      kiwi_co_tpdo2_decode(&frame, node, &tpdo2_[wheel]);
    } else if (function == KIWI_CO_COB_EMCY && frame.dlc == KIWI_CO_EMCY_DLC) {
      ++emcy_count_;
    }
  }
  if (!nmt_sent_) {
    kiwi_co_nmt_encode(&frame, KIWI_CO_NMT_START, 0);  // all nodes
    send(frame);
    nmt_sent_ = true;
  }
  for (int i = 0; i < kWheels; ++i) {
    // CiA 402 enable sequence (docs/can_protocol.md): Shutdown → Switch on → Enable
    // operation, each sent until the statusword shows the next state.
    std::uint16_t controlword = KIWI_CW_CMD_SHUTDOWN;
    switch (driveState(i)) {
      case KIWI_CO402_READY_TO_SWITCH_ON: controlword = KIWI_CW_CMD_SWITCH_ON; break;
      case KIWI_CO402_SWITCHED_ON:
      case KIWI_CO402_OPERATION_ENABLED: controlword = KIWI_CW_CMD_ENABLE_OPERATION; break;
      default: break;
    }
    kiwi_co_rpdo1_t rpdo;
    rpdo.controlword = controlword;
    rpdo.target_velocity_mrad_s =
        driveState(i) == KIWI_CO402_OPERATION_ENABLED ? kiwi_co_round_sat_i32(static_cast<float>(target_rad_s_[i] * 1000.0)) : 0;
    rpdo.mode_of_operation = KIWI_CO_MODE_CSV;
    kiwi_co_rpdo1_encode(&frame, static_cast<std::uint8_t>(first_node_id_ + i), &rpdo);
    send(frame);
  }
  kiwi_co_sync_encode(&frame, 0);
  send(frame);
}

}  // namespace sim
}  // namespace kiwi_controller
