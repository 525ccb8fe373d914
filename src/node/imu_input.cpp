#include "kiwi_controller/node/imu_input.hpp"

#include "kiwi_controller/common/format_number.hpp"

#include <cstdio>

namespace kiwi_controller {
namespace node {

namespace {

const char* const kAxes[3] = {"x", "y", "z"};

std::string nonFinite(double v) {
  if (std::isnan(v)) return "nan";
  return v > 0 ? "inf" : "-inf";
}

// A stamp with the nine decimals of a ROS time, without trailing zeros: "10.005".
std::string stampText(double t) {
  char text[48];
  std::snprintf(text, sizeof text, "%.9f", t);
  std::string s = text;
  if (s.find('.') != std::string::npos) {
    s.erase(s.find_last_not_of('0') + 1);
    if (s.back() == '.') s.pop_back();
  }
  return s;
}

ImuVerdict refuse(ImuProblem problem, const std::string& reason, const std::string& key) {
  return {problem, reason, key};
}

// The first non-finite, then the first saturated axis of `value` ("angular_velocity").
ImuVerdict checkVector(const char* field, const Eigen::Vector3d& value, double range, const char* unit,
                       const char* range_param) {
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(value[i])) {
      const std::string reason = std::string(field) + "." + kAxes[i] + " is " + nonFinite(value[i]);
      return refuse(ImuProblem::kNotFinite, reason, reason);
    }
  for (int i = 0; i < 3; ++i)
    if (std::fabs(value[i]) >= range)
      return refuse(ImuProblem::kSaturated,
                    std::string(field) + "." + kAxes[i] + " is " + formatNumber(value[i]) + " " + unit +
                        ", at the full scale (" + range_param + " " + formatNumber(range) + ")",
                    std::string(field) + "." + kAxes[i] + " saturated");
  return {};
}

std::string within(const std::string& key, double value, double low, double high, const std::string& unit) {
  if (std::isfinite(value) && value >= low && value <= high) return {};
  return key + ": must be within " + formatNumber(low) + ".." + formatNumber(high) + unit + gotValue(value);
}

}  // namespace

std::vector<std::string> validate(const ImuInputConfig& c) {
  std::vector<std::string> errors;
  // From a slow automotive gyro (±5 °/s) to far beyond any MEMS part; ±0.5 g .. ±1000 g.
  std::string e = within("imu_gyro_range_radps", c.gyro_range_radps, 0.05, 1000.0, " rad/s");
  if (!e.empty()) errors.push_back(e);
  e = within("imu_accel_range_mps2", c.accel_range_mps2, 0.5 * kStandardGravity_mps2, 1000.0 * kStandardGravity_mps2,
             " m/s^2");
  if (!e.empty()) errors.push_back(e);
  return errors;
}

ImuVerdict ImuValidator::check(const ImuMessage& m) {
  const double previous = previous_stamp_s_;
  previous_stamp_s_ = m.stamp_s;
  if (m.angular_velocity_covariance0 == -1.0)
    return refuse(ImuProblem::kNotProvided, "angular_velocity_covariance[0] is -1 (no angular velocity in the message)",
                  "angular_velocity not provided");
  if (m.linear_acceleration_covariance0 == -1.0)
    return refuse(ImuProblem::kNotProvided,
                  "linear_acceleration_covariance[0] is -1 (no linear acceleration in the message)",
                  "linear_acceleration not provided");
  ImuVerdict v = checkVector("angular_velocity", m.angular_velocity_radps, config_.gyro_range_radps, "rad/s",
                             "imu_gyro_range_radps");
  if (!v.ok()) return v;
  v = checkVector("linear_acceleration", m.linear_acceleration_mps2, config_.accel_range_mps2, "m/s^2",
                  "imu_accel_range_mps2");
  if (!v.ok()) return v;
  if (!(m.stamp_s > 0.0)) return refuse(ImuProblem::kStampNotSet, "header.stamp is 0 (not set)", "header.stamp not set");
  if (!(m.stamp_s > previous))
    return refuse(ImuProblem::kStampNotIncreasing,
                  "header.stamp " + stampText(m.stamp_s) + " s is not after the previous message's (" +
                      stampText(previous) + " s)",
                  "header.stamp not increasing");
  return {};
}

std::string validateMount(const ImuMount& mount) {
  const Eigen::Vector4d q = mount.rotation.coeffs();
  if (!q.allFinite() || !mount.position_m.allFinite()) return "the transform is not finite";
  if (std::fabs(q.norm() - 1.0) > 1e-3) return "the rotation is not a unit quaternion (norm " + formatNumber(q.norm()) + ")";
  return {};
}

estimation::ImuSample toBaseLink(const ImuMessage& m, const ImuMount& mount, double clock_offset_s) {
  const Eigen::Matrix3d r = mount.rotation.normalized().toRotationMatrix();
  estimation::ImuSample s;
  s.stamp_s = m.stamp_s + clock_offset_s;
  s.angular_velocity_radps = r * m.angular_velocity_radps;
  s.specific_force_mps2 = r * m.linear_acceleration_mps2;
  s.sensor_position_m = mount.position_m;
  return s;
}

}  // namespace node
}  // namespace kiwi_controller
