#include "kiwi_controller/sim/plant.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <string>

namespace kiwi_controller {
namespace sim {
namespace {

Eigen::Vector2d rotate(const Eigen::Vector2d& v, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}

// ẑ × v
Eigen::Vector2d zCross(const Eigen::Vector2d& v) { return {-v.y(), v.x()}; }

// An active-set solve flips a wheel between stick and slip at most this often per step;
// after that its last mode stands (guards against cycling at the friction boundary).
constexpr int kMaxSwitchesPerWheel = 2;
constexpr int kMaxActiveSetIterations = 3 * kSimWheels * kMaxSwitchesPerWheel + 1;

}  // namespace

RigidBodyPlant::RigidBodyPlant(const RobotModel& model, const PlantParams& params)
    : model_(model), params_(params), wheel_mu_(Eigen::Vector3d::Constant(model.params.friction_coefficient)) {
  updateLoadGeometry();
  setState(PlantState{});
}

void RigidBodyPlant::updateLoadGeometry() {
  const RobotParams& p = model_.params;
  const Eigen::Vector2d c = p.cog_m.head<2>();
  const double h = p.cog_m.z();
  Eigen::Matrix3d load_balance;  // rows: Σ N, Σ d_x N, Σ d_y N
  for (int i = 0; i < kSimWheels; ++i) {
    const Eigen::Vector2d d = p.wheels[i].contact_m - c;
    e_[i] = p.wheels[i].drive_direction;
    k_[i] = d.x() * e_[i].y() - d.y() * e_[i].x();
    load_balance.col(i) << 1.0, d.x(), d.y();
  }
  const Eigen::Matrix3d inv = load_balance.inverse();
  load_static_N_ = inv * Eigen::Vector3d(p.mass_kg * p.gravity_mps2, 0.0, 0.0);
  load_per_force_x_ = inv * Eigen::Vector3d(0.0, -h, 0.0);
  load_per_force_y_ = inv * Eigen::Vector3d(0.0, 0.0, -h);
}

std::string RigidBodyPlant::setMassProperties(double mass_kg, const Eigen::Vector3d& cog_m,
                                              double inertia_z_kgm2) {
  if (!(std::isfinite(mass_kg) && mass_kg > 0.0))
    return "plant mass: must be a finite number > 0 (got " + std::to_string(mass_kg) + ")";
  if (!cog_m.allFinite()) return "plant cog: must be finite";
  if (!(cog_m.z() >= 0.0)) return "plant cog z: must be >= 0 (height above the floor, got " + std::to_string(cog_m.z()) + ")";
  if (!(std::isfinite(inertia_z_kgm2) && inertia_z_kgm2 > 0.0))
    return "plant inertia_z: must be a finite number > 0 (got " + std::to_string(inertia_z_kgm2) + ")";
  RobotParams& p = model_.params;
  p.mass_kg = mass_kg;
  p.cog_m = cog_m;
  p.inertia_z_kgm2 = inertia_z_kgm2;
  updateLoadGeometry();
  return std::string();
}

std::string RigidBodyPlant::setWheelFriction(const Eigen::Vector3d& mu) {
  for (int i = 0; i < kSimWheels; ++i)
    if (!(std::isfinite(mu(i)) && mu(i) > 0.0))
      return "plant wheel " + std::to_string(i + 1) + " friction: must be a finite number > 0 (got " +
             std::to_string(mu(i)) + ")";
  wheel_mu_ = mu;
  return std::string();
}

Eigen::Vector3d RigidBodyPlant::staticLoads_N() const { return load_static_N_; }

void RigidBodyPlant::setState(const PlantState& state) {
  state_ = state;
  WheelVector rim(kSimWheels);
  inverseKinematics(model_, state_.twist, rim);
  for (int i = 0; i < kSimWheels; ++i) {
    if (state_.contact[i] != WheelContact::kSlipping)
      state_.wheel_speed_rad_s(i) = rim(i) / model_.params.wheels[i].radius_m;
  }
}

Eigen::Vector2d RigidBodyPlant::cogVelocity() const {
  const Eigen::Vector2d c = model_.params.cog_m.head<2>();
  return state_.twist.head<2>() + state_.twist.z() * zCross(c);
}

double RigidBodyPlant::kineticEnergy() const {
  const RobotParams& p = model_.params;
  const double w = state_.twist.z();
  return 0.5 * p.mass_kg * cogVelocity().squaredNorm() + 0.5 * p.inertia_z_kgm2 * w * w +
         0.5 * params_.wheel_inertia_kgm2 * state_.wheel_speed_rad_s.squaredNorm();
}

Eigen::Vector2d RigidBodyPlant::linearMomentum() const {
  return model_.params.mass_kg * rotate(cogVelocity(), state_.pose.z());
}

double RigidBodyPlant::angularMomentum() const {
  const RobotParams& p = model_.params;
  const double theta = state_.pose.z();
  const Eigen::Vector2d x_cog = state_.pose.head<2>() + rotate(p.cog_m.head<2>(), theta);
  const Eigen::Vector2d v_cog = rotate(cogVelocity(), theta);
  return p.mass_kg * (x_cog.x() * v_cog.y() - x_cog.y() * v_cog.x()) +
         p.inertia_z_kgm2 * state_.twist.z();
}

void RigidBodyPlant::step(double dt_s, const Eigen::Vector3d& wheel_torque_Nm) {
  const RobotParams& p = model_.params;
  const double m = p.mass_kg;
  const double inertia = p.inertia_z_kgm2;
  const Eigen::Vector3d& mu = wheel_mu_;  // the true μ per wheel, not the limiter's
  const double jw = params_.wheel_inertia_kgm2;
  const Eigen::Vector2d c = p.cog_m.head<2>();

  const double omega = state_.twist.z();
  const double dtheta = omega * dt_s;
  // The old CoG velocity seen from the body frame at the end of the step.
  const Eigen::Vector2d u_pred = rotate(cogVelocity(), -dtheta);

  // Slip direction of slipping wheels, from the slip speed at the start of the step.
  WheelVector rim0(kSimWheels);
  inverseKinematics(model_, state_.twist, rim0);
  std::array<double, kSimWheels> slip_sign{};
  std::array<WheelContact, kSimWheels> mode = state_.contact;
  for (int i = 0; i < kSimWheels; ++i) {
    const double s = p.wheels[i].radius_m * state_.wheel_speed_rad_s(i) - rim0(i);
    slip_sign[i] = s >= 0.0 ? 1.0 : -1.0;
    if (mode[i] == WheelContact::kLifted) mode[i] = WheelContact::kSticking;  // re-test contact
  }

  std::array<int, kSimWheels> switches{};
  Eigen::Matrix<double, 6, 1> z;  // u⁺x, u⁺y, ω⁺, F1, F2, F3
  Eigen::Vector3d force, load, wheel_next, slip_next;
  Eigen::Vector2d u_next;
  double omega_next = omega;
  int iteration = 0;
  // The first solution with a wheel in contact but without load: the acceleration at
  // which the robot starts to tip (before that wheel is taken out of contact).
  int lift_wheel = -1;
  Eigen::Vector3d lift_cog_acceleration = Eigen::Vector3d::Zero();
  for (;;) {
    ++iteration;
    Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    a(0, 0) = m;
    a(1, 1) = m;
    a(2, 2) = inertia;
    b.head<2>() = m * u_pred;
    b(2) = inertia * omega;
    for (int i = 0; i < kSimWheels; ++i) {
      a(0, 3 + i) = -dt_s * e_[i].x();
      a(1, 3 + i) = -dt_s * e_[i].y();
      a(2, 3 + i) = -dt_s * k_[i];
      const double r = p.wheels[i].radius_m;
      const int row = 3 + i;
      switch (mode[i]) {
        case WheelContact::kSticking:
          // (J_w/r)(e_i·u⁺ + k_i ω⁺) + r dt F_i = J_w ω_i + dt τ_i
          a(row, 0) = jw / r * e_[i].x();
          a(row, 1) = jw / r * e_[i].y();
          a(row, 2) = jw / r * k_[i];
          a(row, 3 + i) = r * dt_s;
          b(row) = jw * state_.wheel_speed_rad_s(i) + dt_s * wheel_torque_Nm(i);
          break;
        case WheelContact::kSlipping:
          // F_i − σ μ N_i(F) = 0, N_i = N0_i + n_x,i (Σ F e)_x + n_y,i (Σ F e)_y
          a(row, 3 + i) += 1.0;
          for (int j = 0; j < kSimWheels; ++j)
            a(row, 3 + j) -= slip_sign[i] * mu(i) *
                             (load_per_force_x_(i) * e_[j].x() + load_per_force_y_(i) * e_[j].y());
          b(row) = slip_sign[i] * mu(i) * load_static_N_(i);
          break;
        case WheelContact::kLifted:
          a(row, 3 + i) = 1.0;  // no contact force
          break;
      }
    }
    z = a.partialPivLu().solve(b);
    u_next = z.head<2>();
    omega_next = z(2);
    force = z.tail<3>();
    Eigen::Vector2d total = Eigen::Vector2d::Zero();
    for (int i = 0; i < kSimWheels; ++i) total += force(i) * e_[i];
    load = load_static_N_ + load_per_force_x_ * total.x() + load_per_force_y_ * total.y();

    bool changed = false;
    for (int i = 0; i < kSimWheels; ++i) {
      const double r = p.wheels[i].radius_m;
      const double ground = e_[i].dot(u_next) + k_[i] * omega_next;  // J_i · twist⁺
      if (mode[i] == WheelContact::kSticking) {
        wheel_next(i) = ground / r;
      } else if (jw > 0.0) {
        wheel_next(i) = state_.wheel_speed_rad_s(i) + dt_s * (wheel_torque_Nm(i) - r * force(i)) / jw;
      } else {
        wheel_next(i) = ground / r;  // a massless free wheel follows the floor at once
      }
      slip_next(i) = r * wheel_next(i) - ground;
      if (switches[i] >= kMaxSwitchesPerWheel) continue;
      WheelContact wanted = mode[i];
      if (load(i) <= 0.0) {
        wanted = WheelContact::kLifted;
        if (lift_wheel < 0 && mode[i] != WheelContact::kLifted) {
          lift_wheel = i;
          lift_cog_acceleration << (u_next - u_pred) / dt_s, (omega_next - omega) / dt_s;
        }
      } else if (mode[i] == WheelContact::kSticking && std::abs(force(i)) > mu(i) * load(i)) {
        wanted = WheelContact::kSlipping;
        slip_sign[i] = force(i) > 0.0 ? 1.0 : -1.0;  // the wheel breaks loose ahead of the floor
      } else if (mode[i] == WheelContact::kSlipping && slip_sign[i] * slip_next(i) <= 0.0) {
        wanted = WheelContact::kSticking;  // the slip speed crossed zero within the step
      } else if (mode[i] == WheelContact::kLifted) {
        wanted = WheelContact::kSticking;
      }
      if (wanted != mode[i]) {
        mode[i] = wanted;
        ++switches[i];
        changed = true;
      }
    }
    if (!changed || iteration >= kMaxActiveSetIterations) break;
  }

  // Integrate. CoG moves with its new world velocity (exact momentum bookkeeping).
  const double theta = state_.pose.z();
  const double theta_next = theta + dtheta;
  const Eigen::Vector2d x_cog = state_.pose.head<2>() + rotate(c, theta);
  const Eigen::Vector2d x_cog_next = x_cog + dt_s * rotate(u_next, theta_next);
  state_.pose.head<2>() = x_cog_next - rotate(c, theta_next);
  state_.pose.z() = theta_next;
  state_.twist.head<2>() = u_next - omega_next * zCross(c);
  state_.twist.z() = omega_next;
  for (int i = 0; i < kSimWheels; ++i) {
    if (mode[i] == WheelContact::kSlipping && slip_sign[i] * slip_next(i) <= 0.0) {
      // Cycling guard ended on a slip that reversed: the wheel has caught the floor.
      mode[i] = WheelContact::kSticking;
      wheel_next(i) -= slip_next(i) / p.wheels[i].radius_m;
      slip_next(i) = 0.0;
    }
  }
  state_.wheel_speed_rad_s = wheel_next;
  state_.wheel_angle_rad += dt_s * wheel_next;
  state_.contact = mode;

  report_.drive_force_N = force;
  report_.load_N = load;
  report_.slip_speed_mps = slip_next;
  for (int i = 0; i < kSimWheels; ++i) report_.slipping[i] = mode[i] == WheelContact::kSlipping;
  report_.cog_acceleration << (u_next - u_pred) / dt_s, (omega_next - omega) / dt_s;
  report_.friction_coefficient = mu;
  report_.active_set_iterations = iteration;

  if (!tipped_over_ && lift_wheel >= 0) {
    tipped_over_ = true;
    tip_wheel_ = lift_wheel;
    tip_cog_acceleration_ = lift_cog_acceleration;
  }
}

}  // namespace sim
}  // namespace kiwi_controller
