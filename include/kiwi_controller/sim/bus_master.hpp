// A minimal CANopen master for tests and tools (not the controller node): NMT start, the
// CiA 402 enable sequence through the controlword, SYNC and RPDO1 target velocities in
// csv mode, and the amplifiers' TPDO1/TPDO2 feedback. Non-blocking: call cycle() once per
// master period; it first reads what arrived, then sends. Uses the kiwi_canopen.h codecs.
#pragma once

#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/sim/amplifier_bank.hpp"
#include "kiwi_protocol/kiwi_canopen.h"

#include <array>
#include <cstdint>

namespace kiwi_controller {
namespace sim {

class BusMaster {
 public:
  static constexpr int kWheels = 3;
  BusMaster(can::Transport& bus, std::uint8_t first_node_id = 1);

  /// Reads all waiting frames, advances the enable sequence, sends NMT (once), RPDO1 to
  /// each amplifier and one SYNC.
  void cycle();

  /// Motor-shaft velocity references [rad/s], sent from the next cycle on.
  void setTargetVelocities(const std::array<double, kWheels>& motor_rad_s) { target_rad_s_ = motor_rad_s; }

  /// All three amplifiers report Operation enabled.
  bool enabled() const;
  kiwi_co402_state_t driveState(int wheel) const;
  /// TPDO1 feedback (received at least once).
  bool hasFeedback(int wheel) const { return tpdo1_count_[wheel] > 0; }
  std::int32_t positionInc(int wheel) const { return tpdo1_[wheel].position_actual_inc; }
  double velocityRadS(int wheel) const { return 0.1 * tpdo1_[wheel].velocity_actual_drad_s; }
  std::uint16_t statusword(int wheel) const { return tpdo1_[wheel].statusword; }
  const kiwi_co_tpdo2_t& tpdo2(int wheel) const { return tpdo2_[wheel]; }
  std::uint64_t tpdo1Count(int wheel) const { return tpdo1_count_[wheel]; }
  std::uint64_t emcyCount() const { return emcy_count_; }
  std::uint64_t sendFailures() const { return send_failures_; }

 private:
  void send(const kiwi_can_frame_t& frame);
  can::Transport& bus_;
  std::uint8_t first_node_id_;
  bool nmt_sent_ = false;
  std::array<double, kWheels> target_rad_s_{};
  std::array<kiwi_co_tpdo1_t, kWheels> tpdo1_{};
  std::array<kiwi_co_tpdo2_t, kWheels> tpdo2_{};
  std::array<std::uint64_t, kWheels> tpdo1_count_{};
  std::uint64_t emcy_count_ = 0;
  std::uint64_t send_failures_ = 0;
};

}  // namespace sim
}  // namespace kiwi_controller
