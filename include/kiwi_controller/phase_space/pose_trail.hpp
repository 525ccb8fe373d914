// The trajectory of a run kept for display as a line (nav_msgs/Path in rviz) instead of a
// pile of odometry arrows. ROS-free, header-only (the demo summary node uses it without
// linking the marker library).
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

namespace kiwi_controller {

struct TrailPose {
  double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;
  double stamp_s = 0.0;
};

/// Keeps a pose whenever the robot has moved at least spacing_m() from the last one kept.
/// Bounded: when max_poses are kept, every second pose is dropped (0, 2, 4, … stay) and the
/// spacing doubles before the new pose goes in, so the whole run stays, only coarser.
class PoseTrail {
 public:
  /// `min_spacing_m` > 0, `max_poses` ≥ 4 (checked by validate()).
  PoseTrail(double min_spacing_m, std::size_t max_poses) : spacing_m_(min_spacing_m), max_poses_(max_poses) {
    poses_.reserve(max_poses);
  }

  /// Empty when usable, else one line naming the parameter.
  static std::string validate(double min_spacing_m, std::size_t max_poses) {
    if (!(std::isfinite(min_spacing_m) && min_spacing_m > 0.0)) return "min_spacing_m: must be > 0";
    if (max_poses < 4) return "max_poses: must be >= 4";
    return {};
  }

  /// True when the pose was kept (the first one always is).
  bool add(const TrailPose& pose) {
    if (!poses_.empty() && std::hypot(pose.x_m - poses_.back().x_m, pose.y_m - poses_.back().y_m) < spacing_m_)
      return false;
    if (poses_.size() == max_poses_) {
      // Keep 0, 2, 4, …: neighbours at least twice the spacing apart.
      std::size_t kept = 0;
      for (std::size_t i = 0; i < poses_.size(); i += 2) poses_[kept++] = poses_[i];
      poses_.resize(kept);
      spacing_m_ *= 2.0;
    }
    poses_.push_back(pose);
    ++version_;
    return true;
  }

  const std::vector<TrailPose>& poses() const { return poses_; }
  double spacing_m() const { return spacing_m_; }
  /// Changes with every kept pose (a publisher sends only when it changed).
  std::size_t version() const { return version_; }

 private:
  double spacing_m_;
  std::size_t max_poses_;
  std::vector<TrailPose> poses_;
  std::size_t version_ = 0;
};

}  // namespace kiwi_controller
