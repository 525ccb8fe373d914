#include "kiwi_controller/phase_space/friction_markers.hpp"
#include "kiwi_controller/phase_space/marker_color.hpp"

#include <geometry_msgs/Point.h>

#include <cmath>
#include <cstdio>

namespace kiwi_controller {

const char* const kFrictionTextNamespace = "friction";
const char* const kSlipEventNamespace = "slip_events";

namespace {

void header(const std::string& frame_id, const char* ns, int type, const ros::Time& stamp,
            visualization_msgs::Marker& m) {
  m.header.frame_id = frame_id;
  m.header.stamp = stamp;
  m.ns = ns;
  m.id = 0;
  m.type = type;
  m.action = visualization_msgs::Marker::ADD;
  m.pose = geometry_msgs::Pose();
  m.pose.orientation.w = 1.0;
  m.lifetime = ros::Duration(0.0);
  m.frame_locked = false;
  m.points.clear();
  m.colors.clear();
  m.text.clear();
}

std::string number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", v);
  return buffer;
}

}  // namespace

std::string validateFrictionMarkerOptions(const FrictionMarkerOptions& o, const std::string& prefix) {
  auto positive = [&](const char* name, double v) -> std::string {
    if (std::isfinite(v) && v > 0.0) return {};
    return prefix + name + ": must be > 0 (got " + number(v) + ")";
  };
  if (o.text_frame_id.empty()) return prefix + "text_frame: must not be empty";
  if (o.path_frame_id.empty()) return prefix + "path_frame: must not be empty";
  if (!o.text_position_m.allFinite()) return prefix + "text_position_m: must be 3 finite numbers";
  for (const std::string& e : {positive("text_height_m", o.text_height_m), positive("event_diameter_m", o.event_diameter_m)})
    if (!e.empty()) return e;
  if (!std::isfinite(o.event_height_m)) return prefix + "event_height_m: must be finite (got " + number(o.event_height_m) + ")";
  return {};
}

std::string frictionText(const estimation::EstimatorStatus& status) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "mu %.3f / %.3f", status.friction_in_use, status.friction_configured);
  std::string text = buffer;
  if (status.slip_detected) text += "\nslip";
  if (status.imu == estimation::ImuState::kNone) text += "\nencoder-only: no IMU";
  if (status.imu == estimation::ImuState::kStale) text += "\nencoder-only: IMU stale";
  return text;
}

void buildFrictionText(const estimation::EstimatorStatus& status, const FrictionMarkerOptions& options,
                       const ros::Time& stamp, visualization_msgs::Marker& out) {
  header(options.text_frame_id, kFrictionTextNamespace, visualization_msgs::Marker::TEXT_VIEW_FACING, stamp, out);
  out.pose.position.x = options.text_position_m.x();
  out.pose.position.y = options.text_position_m.y();
  out.pose.position.z = options.text_position_m.z();
  out.scale.x = out.scale.y = out.scale.z = options.text_height_m;
  out.text = frictionText(status);
  // Lowered: below the configured μ by more than rounding (μ̂ recovers continuously).
  const bool lowered = status.friction_in_use < status.friction_configured * (1.0 - 1e-6);
  if (status.slip_detected)
    out.color = rgba(0.95f, 0.1f, 0.1f, 1.0f);
  else if (lowered)
    out.color = rgba(1.0f, 0.6f, 0.0f, 1.0f);
  else
    out.color = rgba(1.0f, 1.0f, 1.0f, 1.0f);
}

void buildSlipEventMarker(const SlipEventTrail& trail, const FrictionMarkerOptions& options, const ros::Time& stamp,
                          visualization_msgs::Marker& out) {
  header(options.path_frame_id, kSlipEventNamespace, visualization_msgs::Marker::SPHERE_LIST, stamp, out);
  out.scale.x = out.scale.y = out.scale.z = options.event_diameter_m;
  out.color = rgba(0.95f, 0.1f, 0.1f, 0.9f);
  if (trail.size() == 0) {
    out.action = visualization_msgs::Marker::DELETE;  // rviz keeps nothing of an empty list
    return;
  }
  out.points.resize(trail.size());
  for (std::size_t i = 0; i < trail.size(); ++i) {
    out.points[i].x = trail.at(i).x_m;
    out.points[i].y = trail.at(i).y_m;
    out.points[i].z = options.event_height_m;
  }
}

void buildFrictionMarkers(const estimation::EstimatorStatus& status, const SlipEventTrail& trail,
                          const FrictionMarkerOptions& options, const ros::Time& stamp,
                          visualization_msgs::MarkerArray& out) {
  out.markers.resize(2);
  buildFrictionText(status, options, stamp, out.markers[0]);
  buildSlipEventMarker(trail, options, stamp, out.markers[1]);
}

}  // namespace kiwi_controller
