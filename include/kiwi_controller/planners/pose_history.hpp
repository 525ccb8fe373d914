// The robot's recent poses (odom) by time, to place a sensor reading at the pose it was
// taken at: a scan stamped 0.1 s ago seen from the pose of now is off by the distance
// driven since (5 cm at 0.5 m/s) — the whole margin a local planner keeps in a door.
// Fixed capacity, allocated once; the oldest pose is overwritten (ROS-free).
#pragma once

#include "kiwi_controller/planners/planner_limits.hpp"

#include <cstddef>
#include <vector>

namespace kiwi_controller {
namespace planners {

class PoseHistory {
 public:
  explicit PoseHistory(std::size_t capacity = 256);

  /// A pose at `stamp_s`; one older than the newest is ignored (odometry comes in order).
  void add(double stamp_s, const Pose2& pose);
  /// The pose at `stamp_s`: interpolated between the poses around it (heading on the
  /// shorter arc), the oldest or newest pose outside their span. False when empty.
  bool at(double stamp_s, Pose2& pose) const;
  std::size_t size() const { return size_; }

 private:
  struct Entry {
    double stamp_s = 0.0;
    Pose2 pose = Pose2::Zero();
  };
  const Entry& fromOldest(std::size_t i) const { return ring_[(head_ + ring_.size() - size_ + i) % ring_.size()]; }

  std::vector<Entry> ring_;
  std::size_t head_ = 0;  ///< where the next pose goes
  std::size_t size_ = 0;
};

/// `p` (base_link at `from`) in base_link at `to`; both poses in one frame.
Eigen::Vector2d reexpress(const Eigen::Vector2d& p, const Pose2& from, const Pose2& to);

}  // namespace planners
}  // namespace kiwi_controller
