#include "kiwi_controller/core/robot_params.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <sstream>

namespace kiwi_controller {

std::vector<WheelParams> kiwiLayout(double base_radius_m, double first_wheel_angle_deg,
                                    double wheel_radius_m, double max_rim_speed_mps) {
  std::vector<WheelParams> wheels(3);
  for (int i = 0; i < 3; ++i) {
    const double angle = (first_wheel_angle_deg + 120.0 * i) * M_PI / 180.0;
    WheelParams& w = wheels[i];
    w.contact_m = base_radius_m * Eigen::Vector2d(std::cos(angle), std::sin(angle));
    // Clockwise tangent: wheel 1 at (0, r) drives along +x (thesis Fig. 16, eq. 27).
    w.drive_direction = Eigen::Vector2d(std::sin(angle), -std::cos(angle));
    w.radius_m = wheel_radius_m;
    w.max_rim_speed_mps = max_rim_speed_mps;
  }
  return wheels;
}

namespace {

std::string format(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

bool finite(double v) { return std::isfinite(v); }

// "robot.<field>: must be > 0 (got <v>)" or empty.
std::string requirePositive(const char* field, double value) {
  if (!finite(value) || value <= 0.0)
    return std::string("robot.") + field + ": must be a finite number > 0 (got " + format(value) + ")";
  return {};
}

// True when p lies strictly inside the convex hull of the contact points.
bool insideSupportPolygon(const std::vector<WheelParams>& wheels, const Eigen::Vector2d& p) {
  // Gift-wrap the hull of at most kMaxWheels points, then test each edge.
  const int n = static_cast<int>(wheels.size());
  int start = 0;
  for (int i = 1; i < n; ++i) {
    const auto& a = wheels[i].contact_m;
    const auto& s = wheels[start].contact_m;
    if (a.x() < s.x() || (a.x() == s.x() && a.y() < s.y())) start = i;
  }
  int current = start;
  for (int guard = 0; guard <= n; ++guard) {
    int next = (current + 1) % n;
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector2d a = wheels[next].contact_m - wheels[current].contact_m;
      const Eigen::Vector2d b = wheels[k].contact_m - wheels[current].contact_m;
      if (a.x() * b.y() - a.y() * b.x() < 0.0) next = k;  // k is more clockwise
    }
    const Eigen::Vector2d edge = wheels[next].contact_m - wheels[current].contact_m;
    const Eigen::Vector2d rel = p - wheels[current].contact_m;
    const double cross = edge.x() * rel.y() - edge.y() * rel.x();
    if (cross <= 1e-9 * edge.norm()) return false;
    current = next;
    if (current == start) return true;
  }
  return false;
}

}  // namespace

std::string validate(const RobotParams& p) {
  const int n = static_cast<int>(p.wheels.size());
  if (n < 3) return "robot.wheels: need at least 3 wheels for a holonomic base (got " + std::to_string(n) + ")";
  if (n > kMaxWheels)
    return "robot.wheels: at most " + std::to_string(kMaxWheels) + " wheels (got " + std::to_string(n) + ")";
  for (int i = 0; i < n; ++i) {
    const WheelParams& w = p.wheels[i];
    const std::string name = "robot.wheels[" + std::to_string(i) + "]";
    if (!w.contact_m.allFinite()) return name + ".x/y: must be finite";
    if (!w.drive_direction.allFinite() || std::abs(w.drive_direction.norm() - 1.0) > 1e-9)
      return name + ".drive_angle_deg: drive direction must be a finite unit vector";
    if (!finite(w.radius_m) || w.radius_m <= 0.0)
      return "robot.wheel_radius: must be a finite number > 0 (got " + format(w.radius_m) + ")";
    if (!finite(w.max_rim_speed_mps) || w.max_rim_speed_mps <= 0.0)
      return "robot.max_wheel_speed: must be a finite number > 0 (got " + format(w.max_rim_speed_mps) + ")";
    for (int j = 0; j < i; ++j)
      if ((p.wheels[j].contact_m - w.contact_m).norm() < 1e-6)
        return name + ": contact point coincides with wheel " + std::to_string(j + 1);
  }
  std::string e;
  if (!(e = requirePositive("mass", p.mass_kg)).empty()) return e;
  if (!(e = requirePositive("inertia_z", p.inertia_z_kgm2)).empty()) return e;
  if (!p.cog_m.allFinite()) return "robot.cog: must be three finite numbers";
  if (p.cog_m.z() < 0.0) return "robot.cog: height z must be >= 0 (got " + format(p.cog_m.z()) + ")";
  if (!(e = requirePositive("friction_coefficient", p.friction_coefficient)).empty()) return e;
  if (!finite(p.friction_safety) || p.friction_safety <= 0.0 || p.friction_safety > 1.0)
    return "robot.friction_safety: must be in (0, 1] (got " + format(p.friction_safety) + ")";
  if (!(e = requirePositive("gravity", p.gravity_mps2)).empty()) return e;
  if (!(e = requirePositive("motor.voltage", p.motor.voltage_V)).empty()) return e;
  if (!(e = requirePositive("motor.speed_constant", p.motor.speed_constant_Vs_per_rad)).empty()) return e;
  if (!(e = requirePositive("motor.armature_resistance", p.motor.armature_resistance_ohm)).empty()) return e;
  if (!(e = requirePositive("motor.gear_ratio", p.motor.gear_ratio)).empty()) return e;
  if (!finite(p.motor.current_limit_A) || p.motor.current_limit_A < 0.0)
    return "robot.motor.current_limit: must be >= 0, 0 = none (got " + format(p.motor.current_limit_A) + ")";
  if (!finite(p.motor.rated_torque_Nm) || p.motor.rated_torque_Nm < 0.0)
    return "robot.motor.rated_torque: must be >= 0, 0 = speed_constant x current_limit (got " +
           format(p.motor.rated_torque_Nm) + ")";

  // Kinematics must be invertible: the wheels' rows (e_i, p_i × e_i) must span R³.
  Eigen::Matrix<double, Eigen::Dynamic, 3> jacobian(n, 3);
  for (int i = 0; i < n; ++i) {
    const auto& w = p.wheels[i];
    jacobian.row(i) << w.drive_direction.x(), w.drive_direction.y(),
        w.contact_m.x() * w.drive_direction.y() - w.contact_m.y() * w.drive_direction.x();
  }
  Eigen::Matrix3d gram = jacobian.transpose() * jacobian;
  const double scale = gram.trace();
  if (std::abs(gram.determinant()) < 1e-9 * scale * scale * scale)
    return "robot.wheels: singular kinematics (the drive directions cannot produce every body twist)";

  if (!insideSupportPolygon(p.wheels, p.cog_m.head<2>()))
    return "robot.cog: (" + format(p.cog_m.x()) + ", " + format(p.cog_m.y()) +
           ") lies outside the wheels' support polygon; the robot would tip over at rest";
  return {};
}

double ratedMotorTorque_Nm(const MotorParams& motor) {
  if (motor.rated_torque_Nm > 0.0) return motor.rated_torque_Nm;
  const double current_A = motor.current_limit_A > 0.0 ? motor.current_limit_A
                                                       : motor.voltage_V / motor.armature_resistance_ohm;
  return motor.speed_constant_Vs_per_rad * current_A;
}

}  // namespace kiwi_controller
