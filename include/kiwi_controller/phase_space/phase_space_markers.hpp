// rviz markers of the phase spaces (thesis Figs. 13, 19, 20, 30): the velocity space and the
// acceleration spaces at the measured twist as meshes shaded by the distance from the
// origin, the requested and limited vectors, and each wheel's drive force and load.
#pragma once

#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/core/robot_model.hpp"

#include <ros/time.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Core>

#include <array>
#include <string>

namespace kiwi_controller {

/// Where and how large the phase spaces are drawn.
///
/// They form a panel: a grid of cells on a plane (the canvas) in `frame_id`, in the order
/// velocity space, acceleration with all limits, wheel slip, motor torque, tip-over, wheel
/// forces, `columns` cells to a row, starting at the panel's top-left corner `origin_m`.
/// Each space is a 3-D mesh turned so that the canvas, seen face on, shows it obliquely
/// (from azimuth view_azimuth_deg and elevation view_elevation_deg): a top-down view still
/// shows its shape. Titles, axis values and the vectors' values are texts on the canvas,
/// laid out so that none overlaps another or a mesh.
///  - flat: the canvas is frame_id's x–y plane, seen from +z (rviz TopDownOrtho, beside a
///    map): canvas right = +x, up = +y.
///  - upright (flat = false): the y–z plane, seen from +x: right = +y, up = +z.
/// The drive-force arrows stay at the wheels, in robot_frame_id; their values are in the
/// panel's last cell.
///
/// Each space is drawn at a constant scale fitted to its cell when the builder is made: the
/// acceleration spaces at rest, all limits, slip and torque at one scale so that they
/// compare; at a twist where one of them would leave its cell, those three are drawn
/// smaller together (the tip-over space on its own). An axis's label gives the value at its
/// end in the space's units, so it always tells the scale. The angular coordinate is drawn
/// multiplied by the thesis's Ψ normalisation (velocityAngularScale,
/// accelerationAngularScale, §4.9.3), so a regular kiwi's velocity space is a cube.
struct PhaseSpaceMarkerOptions {
  std::string frame_id = "base_link";        ///< the panel's frame
  std::string robot_frame_id = "base_link";  ///< the wheel-force arrows' frame (the robot's)
  /// Top-left corner of the panel in frame_id [m]. The default: upright behind the robot,
  /// above the floor, centred across it (config/kiwi.rviz's view).
  Eigen::Vector3d origin_m{-1.0, -5.45, 6.3};
  bool flat = false;                          ///< canvas on frame_id's x–y plane (else upright, facing +x)
  int columns = 3;                            ///< cells per row, 1..6
  double scale = 1.0;                         ///< size of the panel (cells, meshes, texts), relative to the layout's
  double view_azimuth_deg = -55.0;            ///< direction the meshes are seen from
  double view_elevation_deg = 25.0;
  double wheel_force_display_m_per_N = 0.02;  ///< arrows at the wheels [m per N]
  int shading_subdivisions = 6;               ///< per face triangle, for smooth shading
  float mesh_alpha = 0.85f;
};

/// Empty when the options are usable, else one line naming the field with `prefix` before
/// it ("phase_space_columns: must be within 1..6 (got 0)").
std::string validatePhaseSpaceMarkerOptions(const PhaseSpaceMarkerOptions& options, const std::string& prefix = "");

/// Size [m] (width, height) rviz gives a TEXT_VIEW_FACING marker with character height
/// `char_height_m`: its MovableText places each glyph's advance of the 18 pt / 96 dpi
/// Liberation Sans font, scaled by the font's line box, and a space as wide as an 'A'.
/// Lines split at '\n'. Characters outside printable ASCII count as '@' (the widest).
Eigen::Vector2d rvizTextSize(const std::string& text, double char_height_m);

/// The panel's layout [m]: the texts' character height, the largest distance of a mesh point
/// from its cell's centre, and the cells' pitch.
struct PhaseSpaceLayout {
  double text_height_m = 0.0;
  double mesh_radius_m = 0.0;
  double cell_width_m = 0.0;
  double cell_height_m = 0.0;
};

/// Caches what is constant for a robot (the angular scales, the display scales, the
/// velocity-space mesh, the layout), so a node can call build() at its display rate.
/// Allocates; not for the control loop.
class PhaseSpaceMarkerBuilder {
 public:
  /// `options` must pass validatePhaseSpaceMarkerOptions.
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
  /// Display metres per m/s of the velocity space, per m/s² of the acceleration spaces
  /// (all, slip, torque: one scale, so they compare), and of the tip-over space.
  double velocityDisplayScale() const { return display_scale_[0]; }
  double accelerationDisplayScale() const { return display_scale_[1]; }
  double tipOverDisplayScale() const { return display_scale_[4]; }
  const PhaseSpaceMarkerOptions& options() const { return options_; }
  /// The layout, scaled by options.scale.
  const PhaseSpaceLayout& layout() const { return layout_; }

  /// The namespaces build() uses, one per element.
  static const char* const kNamespaces[];
  static constexpr int kNamespaceCount = 9;
  static constexpr int kCellCount = 6;

 private:
  Eigen::Vector3d cellCentre(int cell) const;  ///< mesh centre of a cell, in frame_id
  Eigen::Vector3d onCanvas(int cell, double u, double v, double depth) const;  ///< cell-local → frame_id

  RobotModel model_;
  PhaseSpaceMarkerOptions options_;
  double velocity_angular_scale_m_ = 1.0;
  double acceleration_angular_scale_m_ = 1.0;
  std::array<double, 5> display_scale_{};  ///< per space cell [display m per unit]
  Eigen::Matrix3d view_;                   ///< a space's display coordinates → canvas (right, up, towards the viewer)
  Eigen::Matrix3d display_to_frame_;       ///< a space's display coordinates → frame_id directions
  Eigen::Vector3d right_, up_, normal_;    ///< the canvas's axes in frame_id
  PhaseSpaceLayout layout_;
  double axis_length_m_ = 1.0;             ///< half-length of each drawn axis
  Eigen::Vector2d mesh_offset_;            ///< mesh centre from the cell's top-left corner (u, v)
  visualization_msgs::Marker velocity_mesh_;  ///< constant; restamped per build
};

/// The namespace of appendCogMarkers' markers.
extern const char* const kCogMarkerNamespace;
/// Appends the robot's CoG (the model in use) as markers in `frame_id` (base_link): a sphere
/// at `cog_m`, a disc at its floor projection (z = 0) and the plumb line between; green
/// while `supported`, red when the CoG is outside the support polygon.
void appendCogMarkers(const Eigen::Vector3d& cog_m, bool supported, const std::string& frame_id,
                      const ros::Time& stamp, visualization_msgs::MarkerArray& out);

/// One-shot convenience (computes the angular scales every call; prefer the builder).
void buildPhaseSpaceMarkers(const RobotModel& model, const Twist& measured_twist, const Twist& requested_twist,
                            const LimiterOutput& limiter, const Eigen::Vector3d& drive_force_N,
                            const Eigen::Vector3d& load_N, const ros::Time& stamp,
                            visualization_msgs::MarkerArray& out);

}  // namespace kiwi_controller
