// Double-precision brushed-DC motor + H-bridge + encoder model for the firmware's
// own host tests. Self-contained on purpose: firmware/ builds standalone
// (cmake -S firmware) without the ROS package, whose simulator, tools and tests
// use the package's one motor model instead (sim::AmplifierBank,
// include/kiwi_controller/sim/amplifier_bank.hpp). This one differs in the
// diode drop and integrates the rotor 10 times per PWM period:
//   L di/dt = V - R i - kphi * omega
//   J domega/dt = kphi * i - load - B * omega
//   V = (duty_a - duty_b) * V_bus while the bridge is enabled; with the bridge
//   off the freewheel diodes clamp the terminals to the rails until i = 0.
// The encoder reports floor(theta / 2pi * counts_per_rev) wrapped to 32 bits.
#ifndef KIWI_FIRMWARE_TEST_DC_MOTOR_MODEL_H
#define KIWI_FIRMWARE_TEST_DC_MOTOR_MODEL_H

#include <cmath>
#include <cstdint>

namespace kiwi_test {

struct DcMotorParams {
  double resistance_ohm = 1.0;
  double inductance_H = 0.2e-3;
  double kphi_Nm_per_A = 0.03;       // torque constant = back-EMF constant [V s/rad]
  double inertia_kg_m2 = 3e-5;       // rotor + reflected wheel/robot inertia
  double viscous_Nm_s_per_rad = 1e-6;
  double load_torque_Nm = 0.0;
  double diode_drop_V = 0.7;
  uint32_t encoder_counts_per_rev = 4096;
  bool rotor_locked = false;
};

class DcMotorModel {
 public:
  explicit DcMotorModel(const DcMotorParams &p = DcMotorParams()) : p_(p) {}

  // Advance by dt_s with the given bridge outputs, in `substeps` exact
  // electrical steps (i exponential at frozen omega) + Euler mechanics.
  void step(double duty_a, double duty_b, bool bridge_enabled, double bus_voltage_V, double dt_s,
            int substeps = 10) {
    const double h = dt_s / substeps;
    const double decay = std::exp(-p_.resistance_ohm * h / p_.inductance_H);
    for (int k = 0; k < substeps; ++k) {
      const double emf_V = p_.kphi_Nm_per_A * omega_rad_s;
      if (bridge_enabled) {
        const double v = (duty_a - duty_b) * bus_voltage_V;
        const double i_ss = (v - emf_V) / p_.resistance_ohm;
        current_A = i_ss + (current_A - i_ss) * decay;
      } else if (current_A != 0.0) {
        // diodes return the current to the bus: terminal voltage opposes it
        const double v = (current_A > 0 ? -1.0 : 1.0) * (bus_voltage_V + 2 * p_.diode_drop_V);
        const double i_ss = (v - emf_V) / p_.resistance_ohm;
        const double next = i_ss + (current_A - i_ss) * decay;
        current_A = (next > 0) != (current_A > 0) ? 0.0 : next;
      }
      if (p_.rotor_locked) {
        omega_rad_s = 0.0;
      } else {
        const double torque = p_.kphi_Nm_per_A * current_A - p_.load_torque_Nm -
                              p_.viscous_Nm_s_per_rad * omega_rad_s;
        omega_rad_s += torque / p_.inertia_kg_m2 * h;
        theta_rad += omega_rad_s * h;
      }
    }
  }

  uint32_t encoder_counts() const {
    const double counts = std::floor(theta_rad / (2 * M_PI) * p_.encoder_counts_per_rev);
    return static_cast<uint32_t>(static_cast<int64_t>(counts));
  }

  DcMotorParams &params() { return p_; }

  double current_A = 0.0;
  double omega_rad_s = 0.0;
  double theta_rad = 0.0;

 private:
  DcMotorParams p_;
};

}  // namespace kiwi_test

#endif  // KIWI_FIRMWARE_TEST_DC_MOTOR_MODEL_H
