// The floor's true friction coefficient by region (`sim.friction_regions`). ROS-free.
//
// A region is a simple polygon in odom [m] with its μ. A point inside several regions takes
// the LAST listed one's μ (later entries paint over earlier ones); outside every region the
// robot YAML's μ. The boundary belongs to the region (a point within 1e-9 m of an edge is
// inside). Polygons must have >= 3 points, a non-zero area and no crossing edges.
#pragma once

#include "kiwi_controller/core/robot_model.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace kiwi_controller {
namespace sim {

struct FrictionRegion {
  std::vector<Eigen::Vector2d> polygon;  ///< vertices in odom [m], either orientation
  double mu = 0.0;                       ///< true Coulomb friction coefficient inside
};

/// Empty when every region is valid, else one line naming the first bad one
/// ("sim.friction_regions[1].polygon: needs >= 3 points (got 2)").
std::string validateFrictionRegions(const std::vector<FrictionRegion>& regions);

class FrictionMap {
 public:
  FrictionMap() = default;
  /// `regions` must be valid (validateFrictionRegions); `outside_mu` = the robot YAML's μ.
  FrictionMap(const std::vector<FrictionRegion>& regions, double outside_mu);

  bool empty() const { return regions_.empty(); }
  double outsideMu() const { return outside_mu_; }
  /// Index of the region that decides μ at `point_odom` (the last listed containing it), −1
  /// outside all. No allocation.
  int regionAt(const Eigen::Vector2d& point_odom) const;
  double muAt(const Eigen::Vector2d& point_odom) const;
  /// Each wheel's μ at its contact point pose ⊕ p_i (pose of base_link in odom). No allocation.
  void wheelFriction(const RobotModel& model, const Eigen::Vector3d& pose, Eigen::Vector3d& mu) const;

 private:
  struct Region {
    std::vector<Eigen::Vector2d> polygon;
    Eigen::Vector2d lo, hi;  // bounding box, widened by the edge tolerance
    double mu;
  };
  std::vector<Region> regions_;
  double outside_mu_ = 0.0;
};

/// True when `p` is inside the closed polygon or within `tolerance_m` of its boundary.
bool pointInPolygon(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p,
                    double tolerance_m = 1e-9);

}  // namespace sim
}  // namespace kiwi_controller
