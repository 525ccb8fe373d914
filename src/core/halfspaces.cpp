#include "kiwi_controller/core/halfspaces.hpp"

#include <algorithm>

namespace kiwi_controller {

const char* constraintName(ConstraintKind kind) {
  switch (kind) {
    case ConstraintKind::kRimSpeed: return "rim_speed";
    case ConstraintKind::kSlipForward: return "slip_forward";
    case ConstraintKind::kSlipBackward: return "slip_backward";
    case ConstraintKind::kTipOver: return "tip_over";
    case ConstraintKind::kTorqueDrive: return "torque_drive";
    case ConstraintKind::kTorqueBrake: return "torque_brake";
    case ConstraintKind::kNone: break;
  }
  return "none";
}

double HalfSpaceSet::violation(const Eigen::Vector3d& x, int first, int last) const {
  if (last < 0) last = size;
  double worst = -kUnbounded;
  for (int j = first; j < last; ++j) worst = std::max(worst, normal[j].dot(x) - offset[j]);
  return worst;
}

RayResult castRay(const HalfSpaceSet& set, const Eigen::Vector3d& direction, int first, int last) {
  if (last < 0) last = set.size;
  RayResult result;
  double lower = 0.0;  // t must also satisfy the rows the ray moves away from
  for (int j = first; j < last; ++j) {
    const double rate = set.normal[j].dot(direction);
    const double b = set.offset[j];
    if (rate > 0.0) {
      const double t = b / rate;
      if (t < result.scale) {
        result.scale = t;
        result.binding_row = j;
      }
    } else if (rate < 0.0) {
      lower = std::max(lower, b / rate);
    } else if (b < 0.0) {
      result.entered = false;  // parallel and violated: never inside
    }
  }
  if (!result.entered || result.scale < lower) {
    result.entered = false;
    result.scale = 0.0;
  }
  return result;
}

}  // namespace kiwi_controller
