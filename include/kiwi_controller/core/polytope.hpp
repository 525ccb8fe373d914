// Exact geometry of bounded convex polytopes given by half-spaces: vertices, faces, volume,
// surface area (used for Ψ, eq. 62), and the polygon of a plane section. Not on the
// control path; allocates.
#pragma once

#include "kiwi_controller/core/halfspaces.hpp"

#include <Eigen/Core>

#include <vector>

namespace kiwi_controller {

struct Polytope {
  std::vector<Eigen::Vector3d> vertices;
  /// Each face: vertex indices counter-clockwise seen from outside, and its row.
  std::vector<std::vector<int>> faces;
  std::vector<int> face_row;
  double volume = 0.0;
  double surface_area = 0.0;
  bool bounded = false;  ///< false when the half-spaces do not enclose a volume
};

/// `axis_scale` multiplies each coordinate before the geometry is measured (e.g. the
/// angular axis's normalisation for Ψ).
Polytope buildPolytope(const HalfSpaceSet& set,
                       const Eigen::Vector3d& axis_scale = Eigen::Vector3d::Ones());

/// Sphericity Ψ = π^(1/3) (6V)^(2/3) / A (eq. 62); 0 for a degenerate body.
double sphericity(double volume, double surface_area);

/// The section of the set with the plane z = 0, as a convex polygon (counter-clockwise).
struct Polygon2 {
  std::vector<Eigen::Vector2d> vertices;
  std::vector<int> edge_row;  ///< the row of the edge from vertex k to k+1
};
Polygon2 sectionAtZeroAngular(const HalfSpaceSet& set);

}  // namespace kiwi_controller
