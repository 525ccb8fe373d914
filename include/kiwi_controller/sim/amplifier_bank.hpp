// A bank of amplifiers: N instances of the real amplifier firmware (firmware/src/kiwi_servo.c)
// on one CAN transport, each driving a brushed DC motor (R, L, kφ, gear) from one battery
// with internal resistance, with quantised encoders. ROS-free; the one place the package
// runs firmware amplifiers on a bus (the simulator, kiwi_amplifier_stack and the tests).
//
// Two drivers:
//   lock-step  AmplifierBank::step() advances one amplifier control period in simulated
//              time (the simulator between its plant steps, the master tests between
//              master cycles);
//   real time  RealtimeAmplifierBank runs step() on its own thread at the control rate on
//              the monotonic clock (kiwi_amplifier_stack, the node and SocketCAN tests).
//
// One step() = one control period:
//   1. CAN frames waiting on the transport are handed to every amplifier;
//   2. kiwi_servo_control_tick() of each amplifier (velocity loop, state machine);
//   3. pwm_rate/control_rate PWM periods: kiwi_servo_pwm_tick() (current loop) reads the
//      simulated current and bus voltage and sets the duties; then each armature current is
//      advanced exactly over the period (exponential, back-EMF frozen) and the battery sags
//      with the bridges' supply current; motors with a rotor of their own integrate it.
// The mechanics are either the owner's (setWheelMotion() before step(), wheelTorque_Nm()
// after it: the simulator's rigid body) or a rotor per motor (inertia, viscous damping).
#pragma once

#include "kiwi_controller/can/transport.h"
#include "kiwi_servo/kiwi_servo.h"

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace kiwi_controller {
namespace sim {

/// A brushed DC motor and its gear: L di/dt = V − R i − kφ ω_motor, torque at the gear
/// output = gear · kφ · i, ω_motor = gear · ω_wheel.
struct DcMotorParams {
  double resistance_ohm = 1.0;     ///< armature resistance R
  double inductance_H = 0.2e-3;    ///< armature inductance L
  double kphi_V_s_per_rad = 0.03;  ///< back-EMF constant = torque constant [V s/rad = N m/A]
  double gear_ratio = 1.0;         ///< motor revolutions per wheel revolution
};

/// The motor's own mechanics, for a bank without a rigid body: J dω/dt = τ − B ω at the
/// gear output.
struct RotorParams {
  double inertia_kg_m2 = 3e-5;          ///< rotor + reflected load inertia J
  double viscous_Nm_s_per_rad = 1e-6;   ///< viscous friction B
};

/// Electrical state of one motor and its H-bridge.
struct MotorState {
  double current_A = 0.0;       ///< armature current, positive = forward torque
  double duty_a = 0.5, duty_b = 0.5;
  bool bridge_enabled = false;
  bool fault_line = false;
};

struct AmplifierBankConfig {
  /// One firmware configuration per amplifier (node id, rates, loops, limits). All share
  /// one control rate and one PWM rate, a multiple of it.
  std::vector<kiwi_servo_config_t> amplifiers;
  DcMotorParams motor;                       ///< every amplifier drives one of these
  double battery_open_circuit_V = 24.0;      ///< V_oc
  double battery_internal_resistance_ohm = 0.0;  ///< R_int: V_bus = V_oc − R_int · I_supply
  /// true: each motor turns a rotor of its own (`rotor`); false: the owner integrates the
  /// mechanics (setWheelMotion / wheelTorque_Nm).
  bool own_rotors = false;
  RotorParams rotor;
};

/// The firmware's reference amplifier (kiwi_servo_default_config: 20 kHz PWM, 1 kHz
/// control, 4096 increments per revolution) and the motor its defaults are tuned for
/// (R 1 Ω, L 0.2 mH, kφ 0.03 V s/rad, rotor 3e-5 kg m², no gear), `count` of them with node
/// ids first_node_id, first_node_id + 1, ... on a stiff 24 V bus.
AmplifierBankConfig firmwareReferenceBank(int count, std::uint8_t first_node_id = 1);

/// Empty when usable, else one line naming the field ("amplifiers[1].control_rate_hz: ...").
std::string validate(const AmplifierBankConfig& config);

/// A free-running 32-bit quadrature counter at `motor_angle_rad`: floor(angle / 2π · cpr),
/// two's-complement wrapped.
std::uint32_t encoderCounts(double motor_angle_rad, double counts_per_rev);

/// Non-blocking read of one frame: receive() with a zero timeout, which never waits (a timed
/// wait's timer slack would dominate a simulation stepped at 1 kHz). Not gated by poll() on
/// pollFd(): frames the transport has already read (the UDP bus's recvmmsg batch) do not
/// show there. Returns true when `out` holds a frame.
bool tryReceive(can::Transport& bus, kiwi_can_frame_t& out);

/// What the fault injections did so far.
struct AmplifierFaultCounters {
  std::uint64_t frames_silenced = 0;    ///< frames a silenced or disconnected amplifier did not send
  std::uint64_t frames_dropped = 0;     ///< lost by dropFrames(), either direction
  std::uint64_t frames_duplicated = 0;  ///< delivered twice by duplicateFrames()
  std::uint64_t garbage_sent = 0;       ///< junk frames sent by sendGarbage()
  std::uint64_t restarts = 0;           ///< amplifier boots after powerOff()
};

class AmplifierBank {
 public:
  /// `bus` may be null (no CAN: the amplifiers stay in Pre-operational). The bank keeps the
  /// pointer; the transport must outlive it. The amplifiers boot (boot-up heartbeats go
  /// out). Returns null and a one-line reason on an invalid configuration or when the
  /// firmware rejects one.
  static std::unique_ptr<AmplifierBank> create(const AmplifierBankConfig& config, can::Transport* bus,
                                               std::string* error);
  AmplifierBank(const AmplifierBank&) = delete;
  AmplifierBank& operator=(const AmplifierBank&) = delete;

  /// Owner's mechanics: wheel i's angle and speed at the gear output for the next step().
  void setWheelMotion(int i, double angle_rad, double speed_rad_s) {
    wheel_angle_rad_[i] = angle_rad;
    wheel_speed_rad_s_[i] = speed_rad_s;
  }
  /// Advances `control_periods` control periods.
  void step(int control_periods = 1);
  /// Mean torque at wheel i's gear output over the last control period.
  double wheelTorque_Nm(int i) const { return wheel_torque_Nm_[i]; }

  int size() const { return static_cast<int>(amplifiers_.size()); }
  std::int64_t timeNs() const { return time_ns_; }
  double timeS() const { return static_cast<double>(time_ns_) * 1e-9; }
  std::int64_t stepNs() const { return step_ns_; }
  double stepS() const { return static_cast<double>(step_ns_) * 1e-9; }

  const kiwi_servo_t& amplifier(int i) const { return amplifiers_[i]; }
  const kiwi_servo_config_t& amplifierConfig(int i) const { return amplifiers_[i].config; }
  const MotorState& motor(int i) const { return motors_[i]; }
  const DcMotorParams& motorParams() const { return config_.motor; }
  double busVoltageV() const { return bus_voltage_V_; }
  /// Wheel angle and speed (gear output) as the last step saw them, or as its own rotor
  /// left them.
  double wheelAngle_rad(int i) const { return wheel_angle_rad_[i]; }
  double wheelSpeed_rad_s(int i) const { return wheel_speed_rad_s_[i]; }
  /// Encoder counter of motor i, as the firmware reads it.
  std::uint32_t encoderCounts(int i) const;
  /// Own rotors only: its parameters, changeable between steps.
  RotorParams& rotor(int i) { return rotors_[i]; }

  std::uint64_t framesSent() const { return frames_sent_; }
  std::uint64_t framesRefused() const { return frames_refused_; }  ///< the transport refused them

  // Fault injection; `until_ns` on the bank's clock (timeNs()), a time passed ends it.
  /// Amplifier i's transceiver is dead: what it sends is lost, the firmware believes it went out.
  void silence(int i, std::int64_t until_ns) { silence_until_ns_[i] = until_ns; }
  /// Amplifier i's encoder interface reports a fault.
  void breakEncoder(int i, std::int64_t until_ns) { encoder_fault_until_ns_[i] = until_ns; }
  /// Amplifier i's current sensor reads twice its trip level (with the current's sign).
  void overcurrent(int i, std::int64_t until_ns) { overcurrent_until_ns_[i] = until_ns; }
  /// Amplifier i loses power (bridge open, deaf and mute) and boots at `until_ns`.
  void powerOff(int i, std::int64_t until_ns);
  /// Each frame, in either direction, lost / delivered twice with `probability`.
  void dropFrames(double probability, std::int64_t until_ns);
  void duplicateFrames(double probability, std::int64_t until_ns);
  /// Junk frames at `rate_hz` from the bank's endpoint: unknown ids, known ids with a wrong
  /// DLC, remote and extended frames.
  void sendGarbage(double rate_hz, std::int64_t until_ns);
  /// Ends every timed injection now (a powered-off amplifier boots at the next step).
  void clearFaults();
  /// Amplifier i's current sensor reads `current_A` until releaseCurrentSensor(i).
  void overrideCurrentSensor(int i, float current_A);
  void releaseCurrentSensor(int i) { current_override_[i] = false; }
  /// Cuts (false) or restores (true) amplifier i's CAN connection, both ways.
  void setConnected(int i, bool connected) { connected_[i] = connected; }
  bool poweredOff(int i) const { return powered_off_[i]; }
  const AmplifierFaultCounters& faultCounters() const { return fault_counters_; }

 private:
  struct Binding {
    AmplifierBank* bank;
    int index;
  };
  AmplifierBank(const AmplifierBankConfig& config, can::Transport* bus);
  static AmplifierBank& bankOf(void* user) { return *static_cast<Binding*>(user)->bank; }
  static int indexOf(void* user) { return static_cast<Binding*>(user)->index; }
  kiwi_servo_hal_t makeHal(int i);
  void stepOnce();
  void electricalSubstep(double dt_s);
  bool active(std::int64_t until_ns) const { return time_ns_ < until_ns; }
  bool chance(double probability) { return probability > 0.0 && uniform_(rng_) < probability; }
  /// The bus as the faults see it: drop and duplicate, then the transport.
  bool transmit(const kiwi_can_frame_t& frame);
  void sendOneGarbageFrame();
  void updatePower();

  AmplifierBankConfig config_;
  can::Transport* bus_;
  // Sized once in the constructor: the firmware's HAL points into bindings_.
  std::vector<Binding> bindings_;
  std::vector<kiwi_servo_hal_t> hals_;
  std::vector<kiwi_servo_t> amplifiers_;
  std::vector<MotorState> motors_;
  std::vector<RotorParams> rotors_;
  std::vector<double> wheel_angle_rad_, wheel_speed_rad_s_, wheel_torque_Nm_, torque_sum_Nm_;
  double bus_voltage_V_;
  std::int64_t time_ns_ = 0;
  std::int64_t step_ns_;
  int pwm_per_step_;
  std::uint64_t frames_sent_ = 0;
  std::uint64_t frames_refused_ = 0;

  // Fault injection; times on the bank's clock, "until" in the past = inactive.
  std::vector<std::int64_t> silence_until_ns_, encoder_fault_until_ns_, overcurrent_until_ns_, power_off_until_ns_;
  std::vector<bool> powered_off_, connected_, current_override_;
  std::vector<float> current_override_A_;
  std::int64_t drop_until_ns_ = 0, duplicate_until_ns_ = 0, garbage_until_ns_ = 0;
  double drop_probability_ = 0.0, duplicate_probability_ = 0.0, garbage_rate_Hz_ = 0.0, garbage_due_ = 0.0;
  std::mt19937_64 rng_{0x6b69776946ULL};  // fixed seed: an injection run is reproducible
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  AmplifierFaultCounters fault_counters_;
};

/// An AmplifierBank on its own thread: one step() per control period, on absolute
/// deadlines of the monotonic clock (missed periods are skipped, the bank's clock counts
/// steps). The bus peer of the node, of the master-over-SocketCAN test and of
/// kiwi_amplifier_stack.
class RealtimeAmplifierBank {
 public:
  /// Null and a one-line reason when the bank cannot be created (or `transport` is null).
  static std::unique_ptr<RealtimeAmplifierBank> start(const AmplifierBankConfig& config,
                                                      std::unique_ptr<can::Transport> transport,
                                                      std::string* error);
  /// Stops the thread after its current step.
  ~RealtimeAmplifierBank();
  RealtimeAmplifierBank(const RealtimeAmplifierBank&) = delete;
  RealtimeAmplifierBank& operator=(const RealtimeAmplifierBank&) = delete;

  /// Runs `f(bank)` between two steps (fault injection, reading the motors).
  template <typename F>
  void with(F f) {
    std::lock_guard<std::mutex> lock(mutex_);
    f(*bank_);
  }
  const can::Transport& transport() const { return *transport_; }

 private:
  RealtimeAmplifierBank() = default;
  void run();

  std::unique_ptr<can::Transport> transport_;
  std::unique_ptr<AmplifierBank> bank_;
  std::atomic<bool> running_{true};
  std::mutex mutex_;
  std::thread thread_;
};

}  // namespace sim
}  // namespace kiwi_controller
