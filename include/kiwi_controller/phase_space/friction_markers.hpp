// The friction estimate in rviz (docs/estimation.md): a text above the robot with the μ in
// use against the configured μ ("slip" while the detector sees it), and the slip events as
// red spheres on the path, where the detector rose. The events are kept in a fixed-size ring
// (SlipEventTrail, no allocation after construction); the markers are built from it by pure
// functions (they allocate: the node's marker thread, not the control loop).
#pragma once

#include "kiwi_controller/estimation/estimation_types.hpp"

#include <ros/time.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace kiwi_controller {

/// Where the detector rose: the robot's pose in the path's frame (odom) at that moment.
struct SlipEvent {
  double x_m = 0.0, y_m = 0.0;
  double stamp_s = 0.0;
  std::uint8_t slipping_wheels = 0;  ///< EstimatorStatus::slipping_wheels at the event
};

/// The last `capacity` slip events, oldest first; older ones are overwritten.
class SlipEventTrail {
 public:
  /// `capacity` ≥ 1 (validate()); the only allocation.
  explicit SlipEventTrail(std::size_t capacity) : ring_(capacity) {}

  /// Empty when usable, else one line naming the parameter.
  static std::string validate(std::size_t capacity) {
    return capacity >= 1 ? std::string() : std::string("slip_event_capacity: must be >= 1");
  }

  /// One look at the estimator (any rate: the node's marker thread reads the loop's latest
  /// snapshot). An event is kept at (x_m, y_m) when the detector's count of rising edges grew
  /// since the last look — so a slip that came and went between two looks still counts — or,
  /// with a count that did not move, when slip_detected rose. True when an event was kept.
  bool update(const estimation::EstimatorStatus& status, double x_m, double y_m, double stamp_s) {
    const bool rose = status.detections > last_detections_ ||
                      (status.detections == last_detections_ && status.slip_detected && !last_slip_);
    if (rose) {
      total_ += status.detections > last_detections_ ? status.detections - last_detections_ : 1;
      ring_[next_] = SlipEvent{x_m, y_m, stamp_s, status.slipping_wheels};
      next_ = (next_ + 1) % ring_.size();
      if (size_ < ring_.size()) ++size_;
      ++version_;
    }
    // A detector that was reset (a new estimator: the count went down) starts counting again.
    last_detections_ = status.detections;
    last_slip_ = status.slip_detected;
    return rose;
  }

  std::size_t size() const { return size_; }
  std::size_t capacity() const { return ring_.size(); }
  /// i = 0 is the oldest kept event.
  const SlipEvent& at(std::size_t i) const { return ring_[(next_ + ring_.size() - size_ + i) % ring_.size()]; }
  /// Rising edges seen in all (also those overwritten or between two looks).
  std::uint64_t total() const { return total_; }
  /// Changes with every kept event.
  std::uint64_t version() const { return version_; }

 private:
  std::vector<SlipEvent> ring_;
  std::size_t next_ = 0, size_ = 0;
  std::uint64_t last_detections_ = 0;
  bool last_slip_ = false;
  std::uint64_t total_ = 0, version_ = 0;
};

struct FrictionMarkerOptions {
  std::string text_frame_id = "base_link";            ///< the text moves with the robot
  Eigen::Vector3d text_position_m{0.0, 0.0, 1.3};     ///< above the robot, in text_frame_id
  double text_height_m = 0.2;
  std::string path_frame_id = "odom";                 ///< the frame of the events' poses
  double event_diameter_m = 0.12;
  double event_height_m = 0.06;                       ///< sphere centres above the floor
};

/// Empty when usable, else one line naming the field with `prefix` before it.
std::string validateFrictionMarkerOptions(const FrictionMarkerOptions& options, const std::string& prefix = "");

/// The namespaces: the text (id 0) and the events (one SPHERE_LIST, id 0).
extern const char* const kFrictionTextNamespace;  // "friction"
extern const char* const kSlipEventNamespace;     // "slip_events"

/// "mu 0.120 / 0.260" (in use / configured, before the safety factor), then a line "slip"
/// while slip is detected, and "encoder-only: no IMU" / "encoder-only: IMU stale" when the
/// estimator has no IMU to work with.
std::string frictionText(const estimation::EstimatorStatus& status);

/// The text marker: white while μ in use = configured, orange while lowered, red while slip
/// is detected.
void buildFrictionText(const estimation::EstimatorStatus& status, const FrictionMarkerOptions& options,
                       const ros::Time& stamp, visualization_msgs::Marker& out);

/// The events as one red SPHERE_LIST in path_frame_id, oldest first; DELETE while there are none.
void buildSlipEventMarker(const SlipEventTrail& trail, const FrictionMarkerOptions& options, const ros::Time& stamp,
                          visualization_msgs::Marker& out);

/// Both, replacing `out`'s markers: [0] the text, [1] the events.
void buildFrictionMarkers(const estimation::EstimatorStatus& status, const SlipEventTrail& trail,
                          const FrictionMarkerOptions& options, const ros::Time& stamp,
                          visualization_msgs::MarkerArray& out);

}  // namespace kiwi_controller
