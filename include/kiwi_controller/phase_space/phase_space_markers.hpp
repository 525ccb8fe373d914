// rviz markers of the phase spaces (thesis Figs. 13, 19, 20, 30): the velocity space and the
// acceleration spaces at the measured twist as meshes shaded by the distance from the
// origin, the requested and limited vectors, and each wheel's drive force and load.
#pragma once

#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/core/robot_model.hpp"

#include <ros/time.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Core>

#include <string>

namespace kiwi_controller {

/// Where and how large the spaces are drawn. Each space is drawn around its own origin in
/// `frame_id`; they stand in a row along +y, above the robot, in the order velocity,
/// accel_all, accel_slip, accel_torque, accel_tip. The tip-over space (several times larger
/// than the others) is drawn shrunk to the slip space's size; its title gives the factor.
///
/// Display coordinates: a velocity (v_x, v_y, ω) is drawn at
///   origin + velocity_display_m_per_mps · (v_x, v_y, s_v·ω),
/// an acceleration (v̇_x, v̇_y, ξ) at origin + acceleration_display_m_per_mps2 · (v̇_x, v̇_y, s_a·ξ),
/// with s_v = velocityAngularScale and s_a = accelerationAngularScale [m]: the thesis's Ψ
/// normalisation, in which a regular kiwi's velocity space is a cube (§4.9.3). The scales
/// are written on the angular axes.
struct PhaseSpaceMarkerOptions {
  std::string frame_id = "base_link";
  double velocity_display_m_per_mps = 1.0;
  double acceleration_display_m_per_mps2 = 1.0;
  Eigen::Vector3d first_origin_m{0.0, -5.0, 1.6};  ///< origin of the velocity space
  double spacing_m = 2.5;                          ///< between neighbouring spaces, along +y
  double wheel_force_display_m_per_N = 0.02;       ///< drive-force arrows at the wheels
  int shading_subdivisions = 6;                    ///< per face triangle, for smooth shading
  float mesh_alpha = 0.85f;
};

/// Caches what is constant for a robot (the angular scales, the velocity-space mesh), so
/// a node can call build() at its display rate. Allocates; not for the control loop.
class PhaseSpaceMarkerBuilder {
 public:
  explicit PhaseSpaceMarkerBuilder(const RobotModel& model, PhaseSpaceMarkerOptions options = {});

  /// `measured_twist`: the body twist the acceleration spaces are built at (torque limits
  /// at the current rim speeds, turning terms); `requested_twist`: cmd_vel before limiting;
  /// `limiter`: the step's output (requested/limited twist rate, limited twist, reserves);
  /// `drive_force_N`, `load_N`: each wheel's forces (wheelForces at the limited rate).
  /// Replaces `out`'s markers. Spaces that are empty at this twist get a DELETE marker.
  void build(const Twist& measured_twist, const Twist& requested_twist, const LimiterOutput& limiter,
             const Eigen::Vector3d& drive_force_N, const Eigen::Vector3d& load_N, const ros::Time& stamp,
             visualization_msgs::MarkerArray& out) const;

  double velocityAngularScale() const { return velocity_angular_scale_m_; }
  double accelerationAngularScale() const { return acceleration_angular_scale_m_; }
  const PhaseSpaceMarkerOptions& options() const { return options_; }

  /// The namespaces build() uses, one per element.
  static const char* const kNamespaces[];
  static constexpr int kNamespaceCount = 9;

 private:
  RobotModel model_;
  PhaseSpaceMarkerOptions options_;
  double velocity_angular_scale_m_ = 1.0;
  double acceleration_angular_scale_m_ = 1.0;
  visualization_msgs::Marker velocity_mesh_;  ///< constant; restamped per build
  double velocity_extent_ = 1.0;              ///< largest |display coordinate| of the velocity mesh
};

/// One-shot convenience (computes the angular scales every call; prefer the builder).
void buildPhaseSpaceMarkers(const RobotModel& model, const Twist& measured_twist, const Twist& requested_twist,
                            const LimiterOutput& limiter, const Eigen::Vector3d& drive_force_N,
                            const Eigen::Vector3d& load_N, const ros::Time& stamp,
                            visualization_msgs::MarkerArray& out);

}  // namespace kiwi_controller
