// The wheels' position increments for odometry, from the master's absolute positions: one
// definition for the controller's odometry and the encoder-only dead reckoning the slip
// measurements compare it with (src/sim/slip_route.cpp).
#pragma once

#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/master/can_master.hpp"

#include <array>
#include <cmath>
#include <cstdint>

namespace kiwi_controller {
namespace master {

class WheelIncrements {
 public:
  enum class Step {
    kNoFeedback,   ///< some wheel has not reported a position yet
    kStarted,      ///< the first positions were taken: increments from the next step on
    kWaiting,      ///< some wheel has no new position since the last step
    kIncrements,   ///< `rim_m` holds every wheel's rim travel since the last step
  };

  /// Integrate only when every wheel has a new position (kiwi: each TPDO1; cia402: each
  /// TPDO2): the positions are absolute, so a late sample is caught up on the next step.
  Step update(const RobotModel& model, const CanMaster& master, WheelVector& rim_m) {
    const int n = model.wheel_count;
    for (int i = 0; i < n; ++i)
      if (!master.wheel(i).has_tpdo1 || master.wheel(i).position_count == 0) return Step::kNoFeedback;
    if (!started_) {
      for (int i = 0; i < n; ++i) {
        count_[i] = master.wheel(i).position_count;
        angle_rad_[i] = master.wheel(i).position_rad;
      }
      started_ = true;
      return Step::kStarted;
    }
    for (int i = 0; i < n; ++i)
      if (master.wheel(i).position_count == count_[i]) return Step::kWaiting;
    rim_m.setZero(n);
    for (int i = 0; i < n; ++i) {
      rim_m[i] = (master.wheel(i).position_rad - angle_rad_[i]) * model.params.wheels[i].radius_m;
      angle_rad_[i] = master.wheel(i).position_rad;
      count_[i] = master.wheel(i).position_count;
    }
    return Step::kIncrements;
  }

  /// The positions are taken afresh at the next update (after a gap, a rebooted amplifier).
  void restart() { started_ = false; }
  bool started() const { return started_; }

 private:
  bool started_ = false;
  std::array<std::uint32_t, kMaxDrives> count_{};
  std::array<double, kMaxDrives> angle_rad_{};
};

/// A body displacement (dx, dy, dθ in the body frame) added to a planar pose (x, y, θ) at the
/// step's mid-point heading.
inline void addBodyDisplacement(double& x_m, double& y_m, double& yaw_rad, const Twist& dq) {
  const double mid_yaw = yaw_rad + 0.5 * dq.z();
  const double c = std::cos(mid_yaw), s = std::sin(mid_yaw);
  x_m += c * dq.x() - s * dq.y();
  y_m += s * dq.x() + c * dq.y();
  yaw_rad = std::remainder(yaw_rad + dq.z(), 2.0 * M_PI);
}

}  // namespace master
}  // namespace kiwi_controller
