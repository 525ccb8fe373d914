#include "kiwi_controller/planners/obstacle_memory.hpp"

#include "kiwi_controller/common/field_check.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace kiwi_controller {
namespace planners {

namespace {

constexpr double kTwoPi = 6.28318530717958647692;

/// How far beam k is known to be free [m]: its range, range_max for "nothing within range"
/// (+inf, or a finite value beyond range_max), 0 for an invalid reading.
double freeRange(const world::LaserParams& laser, float range) {
  if (std::isnan(range)) return 0.0;
  if (std::isinf(range)) return range > 0.0f ? laser.range_max_m : 0.0;
  if (range < laser.range_min_m) return 0.0;
  return std::min(static_cast<double>(range), laser.range_max_m);
}

}  // namespace

std::string validate(const ObstacleMemoryParams& p) {
  return checkFields("obstacle_memory/", {nonNegative("persistence_s", p.persistence_s),
      positive("cell_size_m", p.cell_size_m), inRange("max_points", p.max_points, 1, 1 << 24),
      nonNegative("clear_range_margin_m", p.clear_range_margin_m),
      nonNegative("footprint_clear_radius_m", p.footprint_clear_radius_m)});
}

ObstacleMemory::ObstacleMemory(const ObstacleMemoryParams& params) : params_(params) {
  points_.reserve(static_cast<std::size_t>(std::max(1, params_.max_points)));
}

void ObstacleMemory::clear() {
  points_.clear();
  latest_stamp_s_ = -1e300;
}

std::uint64_t ObstacleMemory::keyOf(const Eigen::Vector2d& p) const {
  const auto ix = static_cast<std::int64_t>(std::floor(p.x() / params_.cell_size_m));
  const auto iy = static_cast<std::int64_t>(std::floor(p.y() / params_.cell_size_m));
  return (static_cast<std::uint64_t>(ix) << 32) ^ (static_cast<std::uint64_t>(iy) & 0xffffffffULL);
}

void ObstacleMemory::rebuildIndex() {
  // Table at least twice the largest content it will hold (grows rarely, then stays).
  const std::size_t need = 2 * std::max(points_.capacity(), static_cast<std::size_t>(16));
  if (table_.size() < need) {
    table_bits_ = 4;
    while ((std::size_t(1) << table_bits_) < need) ++table_bits_;
    table_.resize(std::size_t(1) << table_bits_);
  }
  std::fill(table_.begin(), table_.end(), -1);
  const std::size_t mask = table_.size() - 1;
  for (std::size_t i = 0; i < points_.size(); ++i) {
    std::size_t h = static_cast<std::size_t>((points_[i].key * 0x9E3779B97F4A7C15ULL) >> (64 - table_bits_));
    while (table_[h] >= 0) h = (h + 1) & mask;
    table_[h] = static_cast<std::int32_t>(i);
  }
}

void ObstacleMemory::compact() {
  std::size_t k = 0;
  for (std::size_t i = 0; i < points_.size(); ++i)
    if (!dead_[i]) points_[k++] = points_[i];
  points_.resize(k);
}

std::string ObstacleMemory::addScan(double stamp_s, const Pose2& pose, const world::LaserParams& laser,
                                    const std::vector<float>& ranges) {
  if (!std::isfinite(stamp_s)) return "stamp_s: must be finite";
  if (!pose.allFinite()) return "robot_pose_odom: must be finite";
  // The fields used here, checked without building a message (no allocation per scan).
  if (laser.beam_count < 2 || !(laser.angle_max_rad > laser.angle_min_rad) ||
      !(laser.range_max_m > laser.range_min_m) || !(laser.range_min_m >= 0.0) ||
      !(laser.angle_max_rad - laser.angle_min_rad <= kTwoPi + 1e-9)) {
    const std::string laser_error = laser.validate();
    return laser_error.empty() ? "laser: invalid" : laser_error;
  }
  if (ranges.size() != static_cast<std::size_t>(laser.beam_count)) {
    std::ostringstream out;
    out << "ranges: " << ranges.size() << " values for laser.beam_count " << laser.beam_count;
    return out.str();
  }
  if (stamp_s < latest_stamp_s_) points_.clear();  // time went back: nothing remembered is valid
  latest_stamp_s_ = stamp_s;
  expire(stamp_s);

  // The laser in odom.
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  const Eigen::Vector2d robot_xy = pose.head<2>();
  const Eigen::Vector2d origin =
      robot_xy + Eigen::Vector2d(c * laser.mount_xy_m.x() - s * laser.mount_xy_m.y(),
                                 s * laser.mount_xy_m.x() + c * laser.mount_xy_m.y());
  const double heading = pose.z() + laser.mount_yaw_rad;
  const int n = laser.beam_count;
  const double inc = laser.angleIncrement();
  // A full circle: the gap between the last and the first beam is about one increment.
  const bool wraps = kTwoPi - (laser.angle_max_rad - laser.angle_min_rad) <= 1.5 * inc;

  // Clearing: a point inside the field of view that both neighbouring beams pass through.
  dead_.assign(points_.size(), 0);
  bool any_dead = false;
  const double foot2 = params_.footprint_clear_radius_m * params_.footprint_clear_radius_m;
  const double max_free = laser.range_max_m - params_.clear_range_margin_m;
  const double max_free2 = max_free > 0.0 ? max_free * max_free : 0.0;
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const Eigen::Vector2d& p = points_[i].odom;
    if (foot2 > 0.0 && (p - robot_xy).squaredNorm() < foot2) {
      dead_[i] = any_dead = true;
      continue;
    }
    const Eigen::Vector2d d = p - origin;
    const double rho2 = d.squaredNorm();
    if (rho2 >= max_free2) continue;  // beyond what any beam can clear
    const double rho = std::sqrt(rho2);
    if (rho <= laser.range_min_m) continue;  // too close to be seen
    double u = std::fmod(std::atan2(d.y(), d.x()) - heading - laser.angle_min_rad, kTwoPi);
    if (u < 0.0) u += kTwoPi;
    u /= inc;
    int b0, b1;
    if (u <= n - 1) {
      b0 = static_cast<int>(std::floor(u));
      b1 = std::min(b0 + 1, n - 1);
    } else if (wraps) {
      b0 = n - 1;
      b1 = 0;
    } else {
      continue;  // blind sector: kept
    }
    const double free_m = std::min(freeRange(laser, ranges[b0]), freeRange(laser, ranges[b1]));
    if (rho < free_m - params_.clear_range_margin_m) dead_[i] = any_dead = true;
  }
  if (any_dead) compact();

  // Insertion, one point per cell: a new hit replaces the cell's older point.
  const std::size_t want = static_cast<std::size_t>(params_.max_points) + ranges.size();
  if (points_.capacity() < want) points_.reserve(want);
  rebuildIndex();
  dead_.assign(points_.size(), 0);
  dead_.reserve(want);
  const std::size_t mask = table_.size() - 1;
  any_dead = false;
  for (int k = 0; k < n; ++k) {
    const float r = ranges[k];
    if (!std::isfinite(r) || r < laser.range_min_m || r > laser.range_max_m) continue;
    const double a = heading + laser.angle_min_rad + k * inc;
    Point q;
    q.odom = origin + static_cast<double>(r) * Eigen::Vector2d(std::cos(a), std::sin(a));
    if (foot2 > 0.0 && (q.odom - robot_xy).squaredNorm() < foot2) continue;
    q.stamp_s = stamp_s;
    q.key = keyOf(q.odom);
    std::size_t h = static_cast<std::size_t>((q.key * 0x9E3779B97F4A7C15ULL) >> (64 - table_bits_));
    while (table_[h] >= 0 && points_[table_[h]].key != q.key) h = (h + 1) & mask;
    if (table_[h] >= 0) dead_[table_[h]] = any_dead = true;
    table_[h] = static_cast<std::int32_t>(points_.size());
    points_.push_back(q);
    dead_.push_back(0);
  }
  if (any_dead) compact();

  // Bound: the oldest go first.
  if (points_.size() > static_cast<std::size_t>(params_.max_points))
    points_.erase(points_.begin(), points_.begin() + (points_.size() - params_.max_points));
  return std::string();
}

void ObstacleMemory::expire(double now_s) {
  const double oldest = now_s - params_.persistence_s;
  std::size_t k = 0;
  while (k < points_.size() && points_[k].stamp_s < oldest) ++k;  // stamps never decrease
  if (k > 0) points_.erase(points_.begin(), points_.begin() + k);
}

void ObstacleMemory::pointsInBase(const Pose2& pose, double max_distance_m, std::vector<Eigen::Vector2d>& out) const {
  out.clear();
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  const double max2 = max_distance_m * max_distance_m;
  for (const Point& p : points_) {
    const Eigen::Vector2d d = p.odom - pose.head<2>();
    if (d.squaredNorm() > max2) continue;
    out.emplace_back(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
  }
}

void ObstacleMemory::pointsInOdom(std::vector<Eigen::Vector2d>& out) const {
  out.clear();
  for (const Point& p : points_) out.push_back(p.odom);
}

}  // namespace planners
}  // namespace kiwi_controller
