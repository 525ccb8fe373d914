// Every limit is a half-space n·x ≤ b in (x, y, angular) coordinates, so every phase space
// is a convex polytope and every reserve multiplier is a closed-form ray cast.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <limits>

namespace kiwi_controller {

enum class ConstraintKind : std::uint8_t {
  kRimSpeed,      ///< |v_drive,i| ≤ v_max,i (velocity space)
  kSlipForward,   ///< F_drive,i ≤ μ F_load,i
  kSlipBackward,  ///< −F_drive,i ≤ μ F_load,i
  kTipOver,       ///< F_load,i ≥ 0
  kTorqueDrive,   ///< F_drive,i ≤ the motor's upper force at the current rim speed
  kTorqueBrake,   ///< F_drive,i ≥ the motor's lower force at the current rim speed
  kNone
};

const char* constraintName(ConstraintKind kind);

struct ConstraintTag {
  ConstraintKind kind = ConstraintKind::kNone;
  std::int8_t wheel = -1;  ///< 0-based wheel index; -1 for none
};

/// Fixed-capacity set of half-spaces; no allocation.
struct HalfSpaceSet {
  static constexpr int kMaxRows = 40;
  std::array<Eigen::Vector3d, kMaxRows> normal;
  std::array<double, kMaxRows> offset;
  std::array<ConstraintTag, kMaxRows> tag;
  int size = 0;

  void clear() { size = 0; }
  void add(const Eigen::Vector3d& n, double b, ConstraintKind kind, int wheel) {
    normal[size] = n;
    offset[size] = b;
    tag[size] = ConstraintTag{kind, static_cast<std::int8_t>(wheel)};
    ++size;
  }
  /// Largest violation max_j (n_j·x − b_j); ≤ 0 inside.
  double violation(const Eigen::Vector3d& x, int first = 0, int last = -1) const;
  bool contains(const Eigen::Vector3d& x, double tolerance = 1e-9) const {
    return violation(x) <= tolerance;
  }
};

constexpr double kUnbounded = std::numeric_limits<double>::infinity();

/// The largest t ≥ 0 with t·direction inside rows [first, last) of the set, and the row
/// that stops it. t = kUnbounded when nothing bounds the ray (or direction = 0); t = 0
/// with `entered` false when no t ≥ 0 is inside (the origin lies outside and the ray
/// misses the set).
struct RayResult {
  double scale = kUnbounded;
  int binding_row = -1;
  bool entered = true;
};
RayResult castRay(const HalfSpaceSet& set, const Eigen::Vector3d& direction, int first = 0,
                  int last = -1);

}  // namespace kiwi_controller
