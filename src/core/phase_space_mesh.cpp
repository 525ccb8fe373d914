#include "kiwi_controller/core/phase_space_mesh.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <utility>

namespace kiwi_controller {

namespace {

// A point of a subdivided triangle as integer barycentric weights over the polytope's
// vertex indices; sorted, so the same edge point from two triangles has the same key.
using WeightKey = std::vector<std::pair<int, int>>;

std::string formatNumber(double value) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", value);
  return buffer;
}

}  // namespace

TriangleMesh buildPhaseSpaceMesh(const Polytope& polytope, int subdivisions) {
  TriangleMesh mesh;
  if (!polytope.bounded) return mesh;
  const int k = std::max(1, subdivisions);
  std::map<WeightKey, int> index_of;
  auto vertexFor = [&](const std::array<int, 3>& corner, const std::array<int, 3>& weight) {
    WeightKey key;
    for (int c = 0; c < 3; ++c)
      if (weight[c] != 0) key.emplace_back(corner[c], weight[c]);
    std::sort(key.begin(), key.end());
    const auto found = index_of.find(key);
    if (found != index_of.end()) return found->second;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (const auto& [vertex, w] : key) p += static_cast<double>(w) * polytope.vertices[vertex];
    p /= static_cast<double>(k);
    // Exact copies of the corners (no rounding by the division above).
    if (key.size() == 1) p = polytope.vertices[key[0].first];
    const int index = static_cast<int>(mesh.vertices.size());
    mesh.vertices.push_back(p);
    mesh.vertex_distance.push_back(p.norm());
    index_of.emplace(std::move(key), index);
    return index;
  };
  for (std::size_t f = 0; f < polytope.faces.size(); ++f) {
    const std::vector<int>& face = polytope.faces[f];
    for (std::size_t t = 1; t + 1 < face.size(); ++t) {
      const std::array<int, 3> corner{face[0], face[t], face[t + 1]};
      // Grid point (i, j) = weights (k − i − j, i, j); two triangles per cell keep the
      // orientation of the corner triangle.
      for (int i = 0; i < k; ++i)
        for (int j = 0; i + j < k; ++j) {
          const int a = vertexFor(corner, {k - i - j, i, j});
          const int b = vertexFor(corner, {k - i - j - 1, i + 1, j});
          const int c = vertexFor(corner, {k - i - j - 1, i, j + 1});
          mesh.triangles.push_back({a, b, c});
          mesh.triangle_row.push_back(polytope.face_row[f]);
          if (i + j + 1 < k) {
            const int d = vertexFor(corner, {k - i - j - 2, i + 1, j + 1});
            mesh.triangles.push_back({b, d, c});
            mesh.triangle_row.push_back(polytope.face_row[f]);
          }
        }
    }
  }
  return mesh;
}

double meshVolume(const TriangleMesh& mesh) {
  double six_volume = 0.0;
  for (const auto& t : mesh.triangles)
    six_volume += mesh.vertices[t[0]].dot(mesh.vertices[t[1]].cross(mesh.vertices[t[2]]));
  return six_volume / 6.0;
}

double meshArea(const TriangleMesh& mesh) {
  double area = 0.0;
  for (const auto& t : mesh.triangles)
    area += 0.5 * (mesh.vertices[t[1]] - mesh.vertices[t[0]]).cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]).norm();
  return area;
}

bool meshIsClosed(const TriangleMesh& mesh) {
  if (mesh.triangles.empty()) return false;
  std::set<std::pair<int, int>> directed;
  for (const auto& t : mesh.triangles)
    for (int e = 0; e < 3; ++e)
      if (!directed.emplace(t[e], t[(e + 1) % 3]).second) return false;  // an edge used twice the same way
  for (const auto& edge : directed)
    if (!directed.count({edge.second, edge.first})) return false;
  return true;
}

HalfSpaceSet clipAngular(const HalfSpaceSet& set, double angular_limit) {
  HalfSpaceSet clipped = set;
  clipped.add(Eigen::Vector3d(0.0, 0.0, 1.0), angular_limit, ConstraintKind::kNone, -1);
  clipped.add(Eigen::Vector3d(0.0, 0.0, -1.0), angular_limit, ConstraintKind::kNone, -1);
  return clipped;
}

double maxAbsAngular(const Polytope& polytope) {
  double limit = 0.0;
  for (const auto& v : polytope.vertices) limit = std::max(limit, std::abs(v.z()));
  return limit;
}

std::string meshToStl(const TriangleMesh& mesh, const std::string& name, const std::string& description) {
  std::string out = "solid " + name + " " + description + "\n";
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices[t[0]];
    const Eigen::Vector3d& b = mesh.vertices[t[1]];
    const Eigen::Vector3d& c = mesh.vertices[t[2]];
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    out += "  facet normal " + formatNumber(n.x()) + " " + formatNumber(n.y()) + " " + formatNumber(n.z()) +
           "\n    outer loop\n";
    for (const Eigen::Vector3d* p : {&a, &b, &c})
      out += "      vertex " + formatNumber(p->x()) + " " + formatNumber(p->y()) + " " + formatNumber(p->z()) + "\n";
    out += "    endloop\n  endfacet\n";
  }
  return out + "endsolid " + name + "\n";
}

std::string meshToPly(const TriangleMesh& mesh, const std::vector<std::string>& comments) {
  std::string out = "ply\nformat ascii 1.0\n";
  for (const std::string& c : comments) out += "comment " + c + "\n";
  out += "element vertex " + std::to_string(mesh.vertices.size()) +
         "\nproperty double x\nproperty double y\nproperty double z\nproperty double distance\n"
         "element face " + std::to_string(mesh.triangles.size()) +
         "\nproperty list uchar int vertex_indices\nend_header\n";
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
    out += formatNumber(mesh.vertices[i].x()) + " " + formatNumber(mesh.vertices[i].y()) + " " +
           formatNumber(mesh.vertices[i].z()) + " " + formatNumber(mesh.vertex_distance[i]) + "\n";
  for (const auto& t : mesh.triangles)
    out += "3 " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " + std::to_string(t[2]) + "\n";
  return out;
}

}  // namespace kiwi_controller
