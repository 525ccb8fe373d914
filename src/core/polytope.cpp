#include "kiwi_controller/core/polytope.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace kiwi_controller {

namespace {

struct Plane {
  Eigen::Vector3d normal;  // unit
  double offset;
  int row;
};

}  // namespace

Polytope buildPolytope(const HalfSpaceSet& set, const Eigen::Vector3d& axis_scale) {
  Polytope poly;
  // In scaled coordinates y = S x the row n·x ≤ b reads (n / S)·y ≤ b; normalise it.
  std::vector<Plane> planes;
  for (int j = 0; j < set.size; ++j) {
    const Eigen::Vector3d n = set.normal[j].cwiseQuotient(axis_scale);
    const double norm = n.norm();
    if (norm == 0.0) continue;
    const Plane plane{n / norm, set.offset[j] / norm, j};
    bool duplicate = false;
    for (const Plane& q : planes)
      duplicate |= (q.normal - plane.normal).norm() < 1e-12 && std::abs(q.offset - plane.offset) < 1e-12;
    if (!duplicate) planes.push_back(plane);
  }
  const int m = static_cast<int>(planes.size());
  double length_scale = 0.0;
  for (const Plane& p : planes) length_scale = std::max(length_scale, std::abs(p.offset));
  const double tolerance = 1e-9 * std::max(length_scale, 1e-12);

  auto inside = [&](const Eigen::Vector3d& y) {
    for (const Plane& p : planes)
      if (p.normal.dot(y) - p.offset > tolerance) return false;
    return true;
  };
  for (int i = 0; i < m; ++i)
    for (int j = i + 1; j < m; ++j)
      for (int k = j + 1; k < m; ++k) {
        Eigen::Matrix3d a;
        a << planes[i].normal.transpose(), planes[j].normal.transpose(), planes[k].normal.transpose();
        if (std::abs(a.determinant()) < 1e-12) continue;
        const Eigen::Vector3d y = a.partialPivLu().solve(
            Eigen::Vector3d(planes[i].offset, planes[j].offset, planes[k].offset));
        if (!inside(y)) continue;
        bool known = false;
        for (const auto& v : poly.vertices) known |= (v - y).norm() < 10 * tolerance;
        if (!known) poly.vertices.push_back(y);
      }
  if (poly.vertices.size() < 4) return poly;

  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& v : poly.vertices) centre += v;
  centre /= static_cast<double>(poly.vertices.size());

  for (const Plane& plane : planes) {
    std::vector<int> on_plane;
    for (int v = 0; v < static_cast<int>(poly.vertices.size()); ++v)
      if (std::abs(plane.normal.dot(poly.vertices[v]) - plane.offset) <= 10 * tolerance) on_plane.push_back(v);
    if (on_plane.size() < 3) continue;
    Eigen::Vector3d face_centre = Eigen::Vector3d::Zero();
    for (int v : on_plane) face_centre += poly.vertices[v];
    face_centre /= static_cast<double>(on_plane.size());
    // Order counter-clockwise about the outward normal.
    const Eigen::Vector3d u = (poly.vertices[on_plane[0]] - face_centre).normalized();
    const Eigen::Vector3d w = plane.normal.cross(u);
    std::sort(on_plane.begin(), on_plane.end(), [&](int a, int b) {
      const Eigen::Vector3d da = poly.vertices[a] - face_centre, db = poly.vertices[b] - face_centre;
      return std::atan2(da.dot(w), da.dot(u)) < std::atan2(db.dot(w), db.dot(u));
    });
    double area = 0.0;
    for (std::size_t k = 0; k < on_plane.size(); ++k) {
      const Eigen::Vector3d& a = poly.vertices[on_plane[k]];
      const Eigen::Vector3d& b = poly.vertices[on_plane[(k + 1) % on_plane.size()]];
      area += 0.5 * (a - face_centre).cross(b - face_centre).dot(plane.normal);
    }
    if (area <= 0.0) continue;
    poly.faces.push_back(on_plane);
    poly.face_row.push_back(plane.row);
    poly.surface_area += area;
    // Pyramid from the centroid over this face.
    poly.volume += area * (plane.offset - plane.normal.dot(centre)) / 3.0;
  }
  // A closed surface has Σ A_f n_f = 0; an unbounded set leaves faces open.
  Eigen::Vector3d closure = Eigen::Vector3d::Zero();
  for (std::size_t f = 0; f < poly.faces.size(); ++f) {
    const auto& face = poly.faces[f];
    for (std::size_t k = 0; k < face.size(); ++k)
      closure += 0.5 * poly.vertices[face[k]].cross(poly.vertices[face[(k + 1) % face.size()]]);
  }
  poly.bounded = poly.volume > 0.0 && poly.faces.size() >= 4 &&
                 closure.norm() <= 1e-7 * poly.surface_area;
  if (!poly.bounded) poly.volume = poly.surface_area = 0.0;
  return poly;
}

double sphericity(double volume, double surface_area) {
  if (!(volume > 0.0) || !(surface_area > 0.0)) return 0.0;
  return std::cbrt(M_PI) * std::pow(6.0 * volume, 2.0 / 3.0) / surface_area;
}

Polygon2 sectionAtZeroAngular(const HalfSpaceSet& set) {
  Polygon2 polygon;
  struct Line {
    Eigen::Vector2d normal;
    double offset;
    int row;
  };
  std::vector<Line> lines;
  for (int j = 0; j < set.size; ++j) {
    const Eigen::Vector2d n = set.normal[j].head<2>();
    const double norm = n.norm();
    if (norm < 1e-12) continue;  // a row on ξ alone does not cut the section
    lines.push_back({n / norm, set.offset[j] / norm, j});
  }
  double length_scale = 0.0;
  for (const Line& l : lines) length_scale = std::max(length_scale, std::abs(l.offset));
  const double tolerance = 1e-9 * std::max(length_scale, 1e-12);
  std::vector<Eigen::Vector2d> points;
  std::vector<std::pair<int, int>> point_rows;
  for (std::size_t i = 0; i < lines.size(); ++i)
    for (std::size_t j = i + 1; j < lines.size(); ++j) {
      Eigen::Matrix2d a;
      a << lines[i].normal.transpose(), lines[j].normal.transpose();
      if (std::abs(a.determinant()) < 1e-12) continue;
      const Eigen::Vector2d p = a.inverse() * Eigen::Vector2d(lines[i].offset, lines[j].offset);
      bool ok = true;
      for (const Line& l : lines) ok &= l.normal.dot(p) - l.offset <= tolerance;
      if (!ok) continue;
      bool known = false;
      for (const auto& q : points) known |= (q - p).norm() < 10 * tolerance;
      if (!known) points.push_back(p);
    }
  if (points.size() < 3) return polygon;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& p : points) centre += p;
  centre /= static_cast<double>(points.size());
  std::sort(points.begin(), points.end(), [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return std::atan2(a.y() - centre.y(), a.x() - centre.x()) < std::atan2(b.y() - centre.y(), b.x() - centre.x());
  });
  polygon.vertices = points;
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Eigen::Vector2d mid = 0.5 * (points[k] + points[(k + 1) % points.size()]);
    int row = -1;
    double best = kUnbounded;
    for (const Line& l : lines) {
      const double gap = std::abs(l.normal.dot(mid) - l.offset);
      if (gap < best) {
        best = gap;
        row = l.row;
      }
    }
    polygon.edge_row.push_back(row);
  }
  return polygon;
}

}  // namespace kiwi_controller
