#include "kiwi_controller/sim/friction_map.hpp"

#include "kiwi_controller/common/format_number.hpp"

#include <algorithm>
#include <cmath>

namespace kiwi_controller {
namespace sim {
namespace {

constexpr double kEdgeToleranceM = 1e-9;

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

double distanceToSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

// Proper or touching intersection of segments ab and cd.
bool segmentsIntersect(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                       const Eigen::Vector2d& d) {
  const double d1 = cross(b - a, c - a), d2 = cross(b - a, d - a);
  const double d3 = cross(d - c, a - c), d4 = cross(d - c, b - c);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) return true;
  auto on = [](const Eigen::Vector2d& p, const Eigen::Vector2d& q, const Eigen::Vector2d& r) {
    return std::min(p.x(), q.x()) <= r.x() && r.x() <= std::max(p.x(), q.x()) && std::min(p.y(), q.y()) <= r.y() &&
           r.y() <= std::max(p.y(), q.y());
  };
  return (d1 == 0 && on(a, b, c)) || (d2 == 0 && on(a, b, d)) || (d3 == 0 && on(c, d, a)) || (d4 == 0 && on(c, d, b));
}

}  // namespace

bool pointInPolygon(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p, double tolerance_m) {
  const std::size_t n = polygon.size();
  bool inside = false;
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[j];
    if (distanceToSegment(p, a, b) <= tolerance_m) return true;
    // Crossing number: edges straddling the horizontal line through p, crossed to its right.
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      inside = !inside;
  }
  return inside;
}

std::string validateFrictionRegions(const std::vector<FrictionRegion>& regions) {
  for (std::size_t k = 0; k < regions.size(); ++k) {
    const std::string where = "sim.friction_regions[" + std::to_string(k) + "]";
    const FrictionRegion& r = regions[k];
    if (!(std::isfinite(r.mu) && r.mu > 0.0)) return where + ".mu: must be a finite number > 0" + gotValue(r.mu);
    const std::size_t n = r.polygon.size();
    if (n < 3) return where + ".polygon: needs >= 3 points (got " + std::to_string(n) + ")";
    double area2 = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!r.polygon[i].allFinite()) return where + ".polygon[" + std::to_string(i) + "]: must be finite";
      area2 += cross(r.polygon[i], r.polygon[(i + 1) % n]);
    }
    if (!(std::abs(area2) > 1e-12)) return where + ".polygon: has zero area";
    // Non-adjacent edges must not meet (a self-intersecting outline has no clear inside).
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = i + 1; j < n; ++j) {
        const bool adjacent = j == i + 1 || (i == 0 && j == n - 1);
        if (adjacent) {
          // Adjacent edges share a vertex; they must not fold back onto each other.
          const std::size_t shared = j == i + 1 ? j : i;
          const Eigen::Vector2d& s = r.polygon[shared];
          const Eigen::Vector2d& u = r.polygon[(shared + n - 1) % n];
          const Eigen::Vector2d& w = r.polygon[(shared + 1) % n];
          if ((u - s).squaredNorm() == 0.0 || (w - s).squaredNorm() == 0.0)
            return where + ".polygon: point " + std::to_string(shared) + " repeats its neighbour";
          if (cross(u - s, w - s) == 0.0 && (u - s).dot(w - s) > 0.0)
            return where + ".polygon: edges " + std::to_string(i) + " and " + std::to_string(j) + " overlap (self-intersecting)";
          continue;
        }
        if (segmentsIntersect(r.polygon[i], r.polygon[(i + 1) % n], r.polygon[j], r.polygon[(j + 1) % n]))
          return where + ".polygon: edges " + std::to_string(i) + " and " + std::to_string(j) + " cross (self-intersecting)";
      }
    }
  }
  return {};
}

FrictionMap::FrictionMap(const std::vector<FrictionRegion>& regions, double outside_mu) : outside_mu_(outside_mu) {
  regions_.reserve(regions.size());
  for (const FrictionRegion& r : regions) {
    Region g;
    g.polygon = r.polygon;
    g.mu = r.mu;
    g.lo = g.hi = r.polygon.front();
    for (const Eigen::Vector2d& p : r.polygon) {
      g.lo = g.lo.cwiseMin(p);
      g.hi = g.hi.cwiseMax(p);
    }
    g.lo.array() -= kEdgeToleranceM;
    g.hi.array() += kEdgeToleranceM;
    regions_.push_back(std::move(g));
  }
}

int FrictionMap::regionAt(const Eigen::Vector2d& p) const {
  for (int k = static_cast<int>(regions_.size()) - 1; k >= 0; --k) {  // the last listed wins
    const Region& r = regions_[k];
    if ((p.array() < r.lo.array()).any() || (p.array() > r.hi.array()).any()) continue;
    if (pointInPolygon(r.polygon, p, kEdgeToleranceM)) return k;
  }
  return -1;
}

double FrictionMap::muAt(const Eigen::Vector2d& p) const {
  const int k = regionAt(p);
  return k < 0 ? outside_mu_ : regions_[k].mu;
}

void FrictionMap::wheelFriction(const RobotModel& model, const Eigen::Vector3d& pose, Eigen::Vector3d& mu) const {
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector2d& p = model.params.wheels[i].contact_m;
    mu(i) = muAt(Eigen::Vector2d(pose.x() + c * p.x() - s * p.y(), pose.y() + s * p.x() + c * p.y()));
  }
}

}  // namespace sim
}  // namespace kiwi_controller
