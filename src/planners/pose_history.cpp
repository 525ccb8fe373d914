#include "kiwi_controller/planners/pose_history.hpp"

#include <algorithm>
#include <cmath>

namespace kiwi_controller {
namespace planners {

PoseHistory::PoseHistory(std::size_t capacity) : ring_(std::max<std::size_t>(capacity, 2)) {}

void PoseHistory::add(double stamp_s, const Pose2& pose) {
  if (size_ > 0 && stamp_s < fromOldest(size_ - 1).stamp_s) return;
  ring_[head_] = Entry{stamp_s, pose};
  head_ = (head_ + 1) % ring_.size();
  size_ = std::min(size_ + 1, ring_.size());
}

bool PoseHistory::at(double stamp_s, Pose2& pose) const {
  if (size_ == 0) return false;
  const Entry& newest = fromOldest(size_ - 1);
  if (stamp_s >= newest.stamp_s || size_ == 1) {
    pose = newest.pose;
    return true;
  }
  // From the newest back: a scan is younger than most of the history.
  for (std::size_t i = size_ - 1; i > 0; --i) {
    const Entry &a = fromOldest(i - 1), &b = fromOldest(i);
    if (stamp_s < a.stamp_s) continue;
    const double span = b.stamp_s - a.stamp_s;
    const double f = span > 0.0 ? (stamp_s - a.stamp_s) / span : 1.0;
    const double turn = std::atan2(std::sin(b.pose.z() - a.pose.z()), std::cos(b.pose.z() - a.pose.z()));
    pose = Pose2(a.pose.x() + f * (b.pose.x() - a.pose.x()), a.pose.y() + f * (b.pose.y() - a.pose.y()),
                 a.pose.z() + f * turn);
    return true;
  }
  pose = fromOldest(0).pose;
  return true;
}

Eigen::Vector2d reexpress(const Eigen::Vector2d& p, const Pose2& from, const Pose2& to) {
  const double cf = std::cos(from.z()), sf = std::sin(from.z());
  const Eigen::Vector2d world = from.head<2>() + Eigen::Vector2d(cf * p.x() - sf * p.y(), sf * p.x() + cf * p.y());
  const Eigen::Vector2d d = world - to.head<2>();
  const double ct = std::cos(to.z()), st = std::sin(to.z());
  return Eigen::Vector2d(ct * d.x() + st * d.y(), -st * d.x() + ct * d.y());
}

}  // namespace planners
}  // namespace kiwi_controller
