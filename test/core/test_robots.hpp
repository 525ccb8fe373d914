// Robots and random states shared by the core tests.
#pragma once

#include "kiwi_controller/core/robot_model.hpp"
#include "support/ethon.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <random>

namespace kiwi_test {

using namespace kiwi_controller;

/// A random three-wheel robot: wheels near a circle, drive directions near the tangent,
/// CoG inside the support triangle, any height up to 2 r.
inline RobotParams randomThreeWheelRobot(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  RobotParams p;
  const double r = 0.1 + 0.5 * u(rng);
  const double first = 360.0 * u(rng);
  p.wheels = kiwiLayout(r, first, 0.03 + 0.07 * u(rng), 0.3 + 2.0 * u(rng));
  for (auto& w : p.wheels) {
    const double da = 0.3 * (u(rng) - 0.5), dr = 0.3 * (u(rng) - 0.5) * r;
    const Eigen::Rotation2Dd rot(da);
    w.contact_m = rot * w.contact_m * (1.0 + dr / r);
    const double de = 0.4 * (u(rng) - 0.5);
    w.drive_direction = Eigen::Rotation2Dd(de) * w.drive_direction;
  }
  p.mass_kg = 5.0 + 60.0 * u(rng);
  p.inertia_z_kgm2 = p.mass_kg * r * r * (0.2 + 0.8 * u(rng));
  // CoG: a convex combination of the contacts, shrunk towards their centroid.
  Eigen::Vector3d weights(u(rng) + 0.2, u(rng) + 0.2, u(rng) + 0.2);
  weights /= weights.sum();
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero(), c = Eigen::Vector2d::Zero();
  for (int i = 0; i < 3; ++i) {
    centroid += p.wheels[i].contact_m / 3.0;
    c += weights(i) * p.wheels[i].contact_m;
  }
  c = centroid + 0.6 * (c - centroid);
  p.cog_m = Eigen::Vector3d(c.x(), c.y(), 2.0 * r * u(rng));
  p.friction_coefficient = 0.1 + 0.9 * u(rng);
  p.friction_safety = 0.3 + 0.7 * u(rng);
  p.gravity_mps2 = 9.81;
  p.motor = MotorParams{12.0 + 36.0 * u(rng), 0.02 + 0.3 * u(rng), 0.2 + 2.0 * u(rng), 1.0 + 20.0 * u(rng) * (u(rng) < 0.5),
                        u(rng) < 0.5 ? 0.0 : 1.0 + 20.0 * u(rng)};
  return p;
}

/// Independent Newton–Euler balance, written with 3D cross products: column i (i < 3) is the
/// wrench (force, torque about the CoG) of 1 N of drive force at wheel i, column 3 + i that of
/// 1 N of load at wheel i.
inline Eigen::Matrix<double, 6, 6> wrenchPerContactForce(const RobotParams& p) {
  Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Zero();
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d r(p.wheels[i].contact_m.x() - p.cog_m.x(), p.wheels[i].contact_m.y() - p.cog_m.y(),
                            -p.cog_m.z());
    const Eigen::Vector3d e(p.wheels[i].drive_direction.x(), p.wheels[i].drive_direction.y(), 0.0);
    const Eigen::Vector3d z(0, 0, 1);
    a.block<3, 1>(0, i) = e;
    a.block<3, 1>(0, 3 + i) = z;
    a.block<3, 1>(3, i) = r.cross(e);
    a.block<3, 1>(3, 3 + i) = r.cross(z);
  }
  return a;
}

/// Uniform in a box of half-widths (a, a, a / r).
inline Twist randomTwist(std::mt19937_64& rng, double linear, double base_radius) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  return Twist(linear * u(rng), linear * u(rng), linear / base_radius * u(rng));
}

}  // namespace kiwi_test
