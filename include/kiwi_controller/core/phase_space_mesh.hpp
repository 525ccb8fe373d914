// Triangle meshes of the phase-space polytopes, for display (rviz markers, plots) and for
// export (STL, PLY). ROS-free; allocates (not on the control path).
#pragma once

#include "kiwi_controller/core/halfspaces.hpp"
#include "kiwi_controller/core/polytope.hpp"

#include <Eigen/Core>

#include <array>
#include <string>
#include <vector>

namespace kiwi_controller {

/// An indexed triangle mesh in the coordinates of the polytope it came from (buildPolytope
/// has already applied its axis scale). Triangles are counter-clockwise seen from outside,
/// so (b − a) × (c − a) is the outward normal; every edge is shared by exactly two triangles.
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;
  /// |vertex| — the length of the largest vector in that direction, the quantity the
  /// thesis's figures shade (Figs. 13, 19).
  std::vector<double> vertex_distance;
  /// The half-space row of each triangle's face.
  std::vector<int> triangle_row;
};

/// Fan-triangulates each (convex) face. `subdivisions` ≥ 1 splits every triangle into
/// subdivisions² smaller ones (shared edge points are shared vertices, so the mesh stays
/// watertight); only the shading needs it — the points stay on the faces, so volume and
/// area do not change. Empty for an unbounded polytope.
TriangleMesh buildPhaseSpaceMesh(const Polytope& polytope, int subdivisions = 1);

/// Enclosed volume by the divergence theorem, Σ a·(b × c)/6 over the triangles.
double meshVolume(const TriangleMesh& mesh);

/// Total area of the triangles.
double meshArea(const TriangleMesh& mesh);

/// True when every directed edge appears once and its reverse once (closed, consistently
/// oriented 2-manifold).
bool meshIsClosed(const TriangleMesh& mesh);

/// Adds the two rows |angular| ≤ limit to a copy of `set`. The tip-over space does not
/// depend on ξ (thesis Fig. 20): it is an infinite prism, which is cut this way to draw it.
HalfSpaceSet clipAngular(const HalfSpaceSet& set, double angular_limit);

/// Largest |angular coordinate| over the vertices of a polytope (0 when empty).
double maxAbsAngular(const Polytope& polytope);

/// ASCII STL (one "facet normal" per triangle, outward). `description` goes into the
/// "solid" line, the only place ASCII STL has for a comment.
std::string meshToStl(const TriangleMesh& mesh, const std::string& name, const std::string& description);

/// ASCII PLY with `comment` lines, vertices (x, y, z, distance) and faces. Coordinates are
/// written with 17 significant digits, so the file's volume equals the mesh's.
std::string meshToPly(const TriangleMesh& mesh, const std::vector<std::string>& comments);

}  // namespace kiwi_controller
