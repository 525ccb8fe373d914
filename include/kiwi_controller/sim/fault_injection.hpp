// Fault injection in the simulator (docs/faults.md). ROS-free: the kiwi_sim node turns a
// std_msgs/String on `sim/inject_fault` into a FaultCommand with parseFaultCommand() and
// hands it to SimulatedRobot::injectFault(); tests call the same two functions.
//
// Command syntax (one command per string, keys in any order, SI units):
//   silence     wheel=N duration=S     amplifier N sends nothing (heartbeat, TPDOs, EMCY) for S s
//   encoder     wheel=N duration=S     N's encoder interface reports a fault for S s (firmware
//                                      latches KIWI_FAULT_ENCODER, sends EMCY)
//   overcurrent wheel=N duration=S     N's current sensor reads 2 × the trip level for S s
//                                      (firmware trips, latches KIWI_FAULT_OVERCURRENT, EMCY)
//   restart     wheel=N [off=S]        amplifier N loses power for S s (default 0.2; bridge
//                                      open, deaf and mute), then boots (kiwi_servo_init:
//                                      boot-up heartbeat, NMT Pre-operational)
//   drop        probability=P duration=S   each frame, in either direction, lost with P
//   duplicate   probability=P duration=S   each frame, in either direction, delivered twice with P
//   garbage     rate=HZ duration=S     HZ junk frames per second from the simulator's endpoint:
//                                      unknown ids, known ids with a wrong DLC, RTR/extended frames
//   imu_nan      duration=S            the IMU's messages carry NaN in every axis for S s
//   imu_freeze   duration=S            the IMU repeats its last message (same header stamp,
//                                      same values) at its rate for S s
//   imu_silence  duration=S            the IMU publishes nothing for S s
//   imu_saturate duration=S            every gyro and accelerometer axis reads + its full
//                                      scale for S s
//   clear                              ends every active injection now
// The imu_* kinds need sim.imu.enabled (SimulatedRobot::injectFault refuses them otherwise);
// several at once: silence > freeze > nan > saturate.
// Wheels are 1-based as on the robot; probabilities in [0, 1]; durations in (0, 3600].
#pragma once

#include <string>

namespace kiwi_controller {
namespace sim {

struct FaultCommand {
  enum class Kind {
    kSilence, kEncoder, kOvercurrent, kRestart, kDrop, kDuplicate, kGarbage, kClear,
    kImuNan, kImuFreeze, kImuSilence, kImuSaturate
  };
  Kind kind = Kind::kClear;
  int wheel = -1;            ///< 0-based; −1 for the bus-wide kinds
  double duration_s = 0.0;   ///< silence/encoder/overcurrent/drop/duplicate/garbage/imu_*; restart: power-off time
  double probability = 0.0;  ///< drop, duplicate
  double rate_hz = 0.0;      ///< garbage
};

/// Empty on success, else one line naming the problem ("wheel=4: must be 1..3").
std::string parseFaultCommand(const std::string& text, FaultCommand& out);

/// "silence wheel=2 duration=1" — the canonical text of a command (for logs and bags).
std::string formatFaultCommand(const FaultCommand& command);

}  // namespace sim
}  // namespace kiwi_controller
