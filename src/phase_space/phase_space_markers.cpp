#include "kiwi_controller/phase_space/phase_space_markers.hpp"
#include "kiwi_controller/phase_space/marker_color.hpp"

#include "kiwi_controller/core/design_metrics.hpp"
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/core/phase_space_mesh.hpp"
#include "kiwi_controller/core/polytope.hpp"

#include <geometry_msgs/Point.h>
#include <std_msgs/ColorRGBA.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace kiwi_controller {

const char* const PhaseSpaceMarkerBuilder::kNamespaces[] = {
    "velocity_space", "accel_all", "accel_slip", "accel_torque", "accel_tip", "requested", "limited",
    "wheel_forces",   "axes"};

namespace {

enum Cell { kVelocityCell = 0, kAllCell, kSlipCell, kTorqueCell, kTipCell, kWheelCell };
constexpr int kSpaceCount = 5;

// The layout at scale 1 [m].
constexpr double kTextHeight_m = 0.24;
constexpr double kMeshRadius_m = 1.1;
constexpr double kAxisLength_m = 1.05 * kMeshRadius_m;  // each axis's half-length
constexpr double kPad_m = 0.12;                        // between a cell's content and its edge
constexpr double kGap_m = 0.1;                         // between texts and what they label
constexpr double kLinePitch = 1.3;                     // text lines, in character heights

// rviz's font (ogre_media/fonts: Liberation Sans, size 18, resolution 96 → 24 px per em):
// the advance of each printable ASCII glyph in pixels (the font's hmtx at 24 ppem), and
// the height Ogre's font texture gives every glyph (max over the glyphs of 2·rows −
// bearingY: 28 px, as test/phase_space/measure_rviz_text.py measures on rviz's rendering).
// MovableText draws a glyph advance/height × the character height wide, a space as an 'A'.
constexpr int kGlyphAdvance_px[95] = {
    7,  7,  9,  13, 13, 21, 16, 5,  8,  8,  9,  14, 7,  8,  7,  7,   //  !"#$%&'()*+,-./
    13, 13, 13, 13, 13, 13, 13, 13, 13, 13, 7,  7,  14, 14, 14, 13,  // 0-9 :;<=>?
    24, 16, 16, 17, 17, 16, 15, 19, 17, 7,  12, 16, 13, 20, 17, 19,  // @A-O
    16, 19, 17, 16, 15, 17, 16, 23, 16, 16, 15, 7,  7,  7,  11, 13,  // P-Z [\]^_
    8,  13, 13, 12, 13, 13, 7,  13, 13, 5,  5,  12, 5,  20, 13, 13,  // `a-o
    13, 13, 8,  12, 7,  13, 12, 17, 12, 12, 12, 8,  6,  8,  14};     // p-z {|}~
constexpr double kGlyphBoxHeight_px = 28.0;

// Viridis at t ∈ [0, 1] (five control points, linear in between): dark = close to the
// origin, bright = far, like the grey shading of Figs. 13 and 19.
std_msgs::ColorRGBA viridis(double t, float alpha) {
  static const std::array<std::array<float, 3>, 5> kStops{{{0.267f, 0.005f, 0.329f},
                                                           {0.230f, 0.322f, 0.546f},
                                                           {0.128f, 0.567f, 0.551f},
                                                           {0.369f, 0.789f, 0.383f},
                                                           {0.993f, 0.906f, 0.144f}}};
  const double x = std::clamp(t, 0.0, 1.0) * (kStops.size() - 1);
  const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(x), kStops.size() - 2);
  const float f = static_cast<float>(x - i);
  return rgba(kStops[i][0] + f * (kStops[i + 1][0] - kStops[i][0]), kStops[i][1] + f * (kStops[i + 1][1] - kStops[i][1]),
              kStops[i][2] + f * (kStops[i + 1][2] - kStops[i][2]), alpha);
}

geometry_msgs::Point point(const Eigen::Vector3d& p) {
  geometry_msgs::Point q;
  q.x = p.x();
  q.y = p.y();
  q.z = p.z();
  return q;
}

visualization_msgs::Marker baseMarker(const std::string& frame_id, const std::string& ns, int id, int type) {
  visualization_msgs::Marker m;
  m.header.frame_id = frame_id;
  m.ns = ns;
  m.id = id;
  m.type = type;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = m.scale.z = 1.0;
  m.color = rgba(1.0f, 1.0f, 1.0f, 1.0f);
  return m;
}

std::string format(const char* pattern, double a, double b = 0.0, double c = 0.0) {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer, pattern, a, b, c);
  return buffer;
}

std::string reserveText(double reserve) {
  return std::isfinite(reserve) ? format("%.2f", reserve) : std::string("inf");
}

double farthestVertex(const Polytope& polytope) {
  double farthest = 0.0;
  for (const auto& v : polytope.vertices) farthest = std::max(farthest, v.norm());
  return farthest;
}

// The axes' end labels of a space cell: the value at the end of each axis.
std::array<std::string, 3> axisLabels(bool velocity, double linear_end, double angular_end) {
  if (velocity)
    return {format("vx %.2f m/s", linear_end), format("vy %.2f m/s", linear_end),
            format("omega %.2f rad/s", angular_end)};
  return {format("dvx/dt %.2f m/s^2", linear_end), format("dvy/dt %.2f m/s^2", linear_end),
          format("xi %.2f rad/s^2", angular_end)};
}

// Centre of a text box of `size` on the ray through `end` (2-D, from the mesh centre),
// as close to the centre as it can be while the whole box stays `clear_radius` away from
// it (outside the disc that holds the mesh, its axes and the vectors).
Eigen::Vector2d labelBeyond(const Eigen::Vector2d& end, const Eigen::Vector2d& size, double clear_radius) {
  const Eigen::Vector2d direction = end.norm() > 1e-9 ? Eigen::Vector2d(end.normalized()) : Eigen::Vector2d(0.0, -1.0);
  auto clearance = [&](double distance) {  // from the centre to the box's nearest point
    const Eigen::Vector2d centre = distance * direction;
    const Eigen::Vector2d nearest = Eigen::Vector2d::Zero().cwiseMax(centre - 0.5 * size).cwiseMin(centre + 0.5 * size);
    return nearest.norm();
  };
  double lo = 0.0, hi = clear_radius + size.norm();  // clearance(hi) ≥ clear_radius
  for (int i = 0; i < 50; ++i) {
    const double mid = 0.5 * (lo + hi);
    (clearance(mid) >= clear_radius ? hi : lo) = mid;
  }
  return hi * direction;
}

struct Box {
  Eigen::Vector2d lo{1e18, 1e18}, hi{-1e18, -1e18};
  void add(const Eigen::Vector2d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  void add(const Eigen::Vector2d& centre, const Eigen::Vector2d& size) {
    add(centre - 0.5 * size);
    add(centre + 0.5 * size);
  }
};

// The strings of a cell's title and value lines, shared by the layout (with the widest
// values) and build().
std::string spaceTitle(int cell, bool empty, double reserve, bool projected) {
  static const char* const kTitles[kSpaceCount] = {"velocity", "acceleration", "slip", "torque", "tip-over"};
  if (empty) return std::string(kTitles[cell]) + ": empty at this speed";
  return std::string(kTitles[cell]) + (cell == kVelocityCell ? ": lambda " : ": sigma ") + reserveText(reserve) +
         (cell == kAllCell && projected ? ", projected" : "");
}

// An acceleration in at most five characters: 0.1 resolution below 100, whole numbers
// below 1000, beyond that ">999" (a step in cmd_vel over one 10 ms cycle asks for thousands).
std::string compactNumber(double v) {
  if (!std::isfinite(v) || std::abs(v) >= 999.5) return v > 0 ? ">999" : "<-999";
  return format(std::abs(v) < 99.95 ? "%.1f" : "%.0f", v);
}

// "requested 0.90 m/s, 0.30 rad/s" (velocity) or "limited 1.2 m/s^2, 0.3 rad/s^2".
std::string vectorLine(bool requested, bool velocity, double linear, double angular, bool cut) {
  const std::string what = requested ? "requested " : "limited ";
  const std::string tail = cut ? " (cut)" : "";
  if (velocity) return what + format("%.2f m/s, %.2f rad/s", linear, angular) + tail;
  return what + compactNumber(linear) + " m/s^2, " + compactNumber(angular) + " rad/s^2" + tail;
}

std::string wheelLine(int wheel, double drive_N, double load_N) {
  return format("wheel %.0f: drive %.1f N, load %.1f N", wheel + 1.0, drive_N, load_N);
}

}  // namespace

Eigen::Vector2d rvizTextSize(const std::string& text, double char_height_m) {
  const double space = kGlyphAdvance_px['A' - 32];
  double widest = 0.0, line = 0.0;
  int lines = 1;
  for (const char ch : text) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (c == '\n') {
      widest = std::max(widest, line);
      line = 0.0;
      ++lines;
    } else if (c == ' ') {
      line += space;
    } else {
      line += (c > 32 && c < 127) ? kGlyphAdvance_px[c - 32] : kGlyphAdvance_px['@' - 32];
    }
  }
  widest = std::max(widest, line);
  return Eigen::Vector2d(widest / kGlyphBoxHeight_px * char_height_m, lines * char_height_m);
}

std::string validatePhaseSpaceMarkerOptions(const PhaseSpaceMarkerOptions& o, const std::string& prefix) {
  auto number = [](double v) { return format("%g", v); };
  auto within = [&](const char* name, double v, double lo, double hi) -> std::string {
    if (std::isfinite(v) && v >= lo && v <= hi) return {};
    return prefix + name + ": must be within " + number(lo) + ".." + number(hi) + " (got " + number(v) + ")";
  };
  if (o.frame_id.empty()) return prefix + "frame: must not be empty";
  if (o.robot_frame_id.empty()) return prefix + "robot_frame: must not be empty";
  if (!o.origin_m.allFinite()) return prefix + "origin_m: must be 3 finite numbers";
  for (const std::string& e :
       {within("columns", o.columns, 1, kSpaceCount + 1), within("scale", o.scale, 0.01, 100.0),
        within("view_azimuth_deg", o.view_azimuth_deg, -360.0, 360.0),
        within("view_elevation_deg", o.view_elevation_deg, -90.0, 90.0),
        within("wheel_force_display_m_per_N", o.wheel_force_display_m_per_N, 0.0, 10.0),
        within("shading_subdivisions", o.shading_subdivisions, 1, 32), within("mesh_alpha", o.mesh_alpha, 0.01, 1.0)})
    if (!e.empty()) return e;
  return {};
}

namespace {

// A polytope as a TRIANGLE_LIST around `centre`: its points (normalised coordinates)
// times `display_scale`, turned by `to_frame`. scale 1,1,1 and color.a > 0 are needed for
// rviz to draw it even with per-vertex colours. An empty polytope becomes a DELETE.
void fillMesh(const Polytope& polytope, const Eigen::Vector3d& centre, const Eigen::Matrix3d& to_frame,
              double display_scale, int subdivisions, float alpha, visualization_msgs::Marker& marker) {
  marker.type = visualization_msgs::Marker::TRIANGLE_LIST;
  marker.points.clear();
  marker.colors.clear();
  const TriangleMesh mesh = buildPhaseSpaceMesh(polytope, subdivisions);
  if (mesh.triangles.empty()) {
    marker.action = visualization_msgs::Marker::DELETE;
    return;
  }
  marker.action = visualization_msgs::Marker::ADD;
  marker.pose.position = point(centre);
  marker.color.a = alpha;
  const auto [lo, hi] = std::minmax_element(mesh.vertex_distance.begin(), mesh.vertex_distance.end());
  const double span = std::max(*hi - *lo, 1e-12);
  for (const auto& t : mesh.triangles)
    for (int corner : t) {
      marker.points.push_back(point(to_frame * (display_scale * mesh.vertices[corner])));
      marker.colors.push_back(viridis((mesh.vertex_distance[corner] - *lo) / span, alpha));
    }
}

visualization_msgs::Marker arrow(const std::string& frame_id, const std::string& ns, int id, const Eigen::Vector3d& from,
                                 const Eigen::Vector3d& to, const std_msgs::ColorRGBA& colour, double shaft_m) {
  visualization_msgs::Marker m = baseMarker(frame_id, ns, id, visualization_msgs::Marker::ARROW);
  m.points = {point(from), point(to)};
  m.scale.x = shaft_m;        // shaft diameter
  m.scale.y = 2.0 * shaft_m;  // head diameter
  m.scale.z = 0.0;            // rviz's default head length
  m.color = colour;
  return m;
}

visualization_msgs::Marker text(const std::string& frame_id, const std::string& ns, int id, const Eigen::Vector3d& at,
                                const std::string& content, double height_m, const std_msgs::ColorRGBA& colour) {
  visualization_msgs::Marker m = baseMarker(frame_id, ns, id, visualization_msgs::Marker::TEXT_VIEW_FACING);
  m.pose.position = point(at);
  m.scale.x = m.scale.y = m.scale.z = height_m;
  m.text = content;
  m.color = colour;
  return m;
}

// The acceleration sets at a twist: slip, all, torque, tip-over (cut in ξ where the slip
// space ends: it is a prism along ξ, Fig. 20), as polytopes in normalised coordinates.
std::array<Polytope, kSpaceCount> accelerationPolytopes(const RobotModel& model, const Twist& twist, double sa) {
  const double friction = model.params.usableFriction();
  auto set = [&](bool slip, bool tip, bool torque) {
    HalfSpaceSet out;
    AccelerationSets which;
    which.slip = slip;
    which.tip_over = tip;
    which.torque = torque;
    buildAccelerationSpace(model, twist, friction, which, out);
    return out;
  };
  const Eigen::Vector3d normalise(1.0, 1.0, sa);
  std::array<Polytope, kSpaceCount> out;
  const HalfSpaceSet slip = set(true, false, false);
  const Polytope slip_si = buildPolytope(slip);
  const double xi_cut = slip_si.bounded ? maxAbsAngular(slip_si) : 1.0 / sa;
  out[kSlipCell] = buildPolytope(slip, normalise);
  out[kAllCell] = buildPolytope(set(true, true, true), normalise);
  out[kTorqueCell] = buildPolytope(set(false, false, true), normalise);
  out[kTipCell] = buildPolytope(clipAngular(set(false, true, false), xi_cut), normalise);
  return out;
}

// The display scale that puts a polytope's farthest vertex at `radius`; 0 when it is empty.
double fitScale(const Polytope& polytope, double radius) {
  const double farthest = polytope.bounded ? farthestVertex(polytope) : 0.0;
  return farthest > 0.0 ? radius / farthest : 0.0;
}

}  // namespace

PhaseSpaceMarkerBuilder::PhaseSpaceMarkerBuilder(const RobotModel& model, PhaseSpaceMarkerOptions options)
    : model_(model), options_(std::move(options)) {
  velocity_angular_scale_m_ = kiwi_controller::velocityAngularScale(model_);
  acceleration_angular_scale_m_ = model_.has_dynamics ? kiwi_controller::accelerationAngularScale(model_) : 1.0;
  const double s = options_.scale;
  const double radius = kMeshRadius_m * s;
  axis_length_m_ = kAxisLength_m * s;

  // The canvas in frame_id, and the view that turns a space's display coordinates onto it:
  // rows = the canvas's right, up and towards-the-viewer directions in display coordinates.
  if (options_.flat) {
    right_ = Eigen::Vector3d::UnitX(), up_ = Eigen::Vector3d::UnitY(), normal_ = Eigen::Vector3d::UnitZ();
  } else {
    right_ = Eigen::Vector3d::UnitY(), up_ = Eigen::Vector3d::UnitZ(), normal_ = Eigen::Vector3d::UnitX();
  }
  const double az = options_.view_azimuth_deg * M_PI / 180.0, el = options_.view_elevation_deg * M_PI / 180.0;
  Eigen::Matrix3d& view = view_;
  view.row(0) << -std::sin(az), std::cos(az), 0.0;
  view.row(1) << -std::sin(el) * std::cos(az), -std::sin(el) * std::sin(az), std::cos(el);
  view.row(2) << std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el);
  Eigen::Matrix3d canvas;
  canvas << right_, up_, normal_;
  display_to_frame_ = canvas * view;

  // Display scales, fitted to the cells: the acceleration spaces at rest.
  HalfSpaceSet velocity;
  buildVelocitySpace(model_, velocity);
  const Polytope velocity_polytope = buildPolytope(velocity, Eigen::Vector3d(1.0, 1.0, velocity_angular_scale_m_));
  display_scale_.fill(0.0);
  display_scale_[kVelocityCell] = fitScale(velocity_polytope, radius);
  if (model_.has_dynamics) {
    const auto at_rest = accelerationPolytopes(model_, Twist::Zero(), acceleration_angular_scale_m_);
    double shared = 0.0;  // all, slip and torque at one scale, so they compare
    for (int cell : {kAllCell, kSlipCell, kTorqueCell}) {
      const double k = fitScale(at_rest[cell], radius);
      if (k > 0.0) shared = shared > 0.0 ? std::min(shared, k) : k;
    }
    for (int cell : {kAllCell, kSlipCell, kTorqueCell}) display_scale_[cell] = shared;
    display_scale_[kTipCell] = fitScale(at_rest[kTipCell], radius);
  }

  // The layout. Around a mesh centre: the axes, the meshes (within the axes' disc) and the
  // axis labels at their widest values; above it the title, below it two lines of values.
  const double t = kTextHeight_m * s, gap = kGap_m * s, pad = kPad_m * s;
  Box content;
  content.add(Eigen::Vector2d(-axis_length_m_, -axis_length_m_));
  content.add(Eigen::Vector2d(axis_length_m_, axis_length_m_));
  for (bool velocity_cell : {true, false}) {
    const auto labels = axisLabels(velocity_cell, 88.88, 88.88);
    for (int axis = 0; axis < 3; ++axis) {
      const Eigen::Vector2d end = axis_length_m_ * (view * Eigen::Vector3d::Unit(axis)).head<2>();
      const Eigen::Vector2d size = rvizTextSize(labels[axis], t);
      content.add(labelBeyond(end, size, axis_length_m_ + gap), size);
    }
  }
  double text_width = 0.0;
  for (int cell = 0; cell < kSpaceCount; ++cell)
    for (bool empty : {false, true})
      text_width = std::max(text_width, rvizTextSize(spaceTitle(cell, empty, 88.88, true), t).x());
  // Widest values: 88.88 m/s and rad/s, accelerations of five characters, wheel forces of a
  // heavy robot.
  text_width = std::max(text_width, rvizTextSize(vectorLine(true, true, 88.88, -88.88, true), t).x());
  text_width = std::max(text_width, rvizTextSize(vectorLine(true, false, -1e9, -1e9, true), t).x());
  text_width = std::max(text_width, rvizTextSize(wheelLine(0, -999.9, -9999.9), t).x());
  const Eigen::Vector2d content_size = content.hi - content.lo;
  layout_.text_height_m = t;
  layout_.mesh_radius_m = radius;
  layout_.cell_width_m = std::max(content_size.x(), text_width) + 2.0 * pad;
  layout_.cell_height_m = pad + t + gap + content_size.y() + gap + (1.0 + kLinePitch) * t + pad;
  // Mesh centre from the cell's top-left corner: the content centred across the cell.
  mesh_offset_ = Eigen::Vector2d(0.5 * layout_.cell_width_m - 0.5 * (content.lo.x() + content.hi.x()),
                                 -(pad + t + gap) - content.hi.y());

  velocity_mesh_ = baseMarker(options_.frame_id, kNamespaces[kVelocityCell], 0, visualization_msgs::Marker::TRIANGLE_LIST);
  fillMesh(velocity_polytope, cellCentre(kVelocityCell), display_to_frame_, display_scale_[kVelocityCell],
           options_.shading_subdivisions, options_.mesh_alpha, velocity_mesh_);
}

Eigen::Vector3d PhaseSpaceMarkerBuilder::onCanvas(int cell, double u, double v, double depth) const {
  const int column = cell % options_.columns, row = cell / options_.columns;
  const double cu = column * layout_.cell_width_m + u, cv = -row * layout_.cell_height_m + v;
  return options_.origin_m + cu * right_ + cv * up_ + depth * normal_;
}

Eigen::Vector3d PhaseSpaceMarkerBuilder::cellCentre(int cell) const {
  return onCanvas(cell, mesh_offset_.x(), mesh_offset_.y(), 0.0);
}

void PhaseSpaceMarkerBuilder::build(const Twist& measured_twist, const Twist& requested_twist,
                                    const LimiterOutput& limiter, const Eigen::Vector3d& drive_force_N,
                                    const Eigen::Vector3d& load_N, const ros::Time& stamp,
                                    visualization_msgs::MarkerArray& out) const {
  out.markers.clear();
  const std::string& frame = options_.frame_id;
  const double sv = velocity_angular_scale_m_, sa = acceleration_angular_scale_m_;
  const double t = layout_.text_height_m, gap = kGap_m * options_.scale, pad = kPad_m * options_.scale;
  const double L = axis_length_m_;
  const double text_depth = 1.2 * L;  // in front of the meshes
  std::array<double, kSpaceCount> scale = display_scale_;
  std::array<bool, kSpaceCount> drawn{};

  // ---- Meshes: φ_v (constant) and φ_a at the measured twist --------------------------------
  out.markers.push_back(velocity_mesh_);
  drawn[kVelocityCell] = velocity_mesh_.action == visualization_msgs::Marker::ADD;
  if (model_.has_dynamics) {
    const auto spaces = accelerationPolytopes(model_, measured_twist, sa);
    // A space larger than at rest (turning terms shift it) is drawn smaller so that it stays
    // within its axes: all, slip and torque together; the axis labels give the new scale.
    auto shrink = [&](int cell) {
      const double farthest = spaces[cell].bounded ? farthestVertex(spaces[cell]) : 0.0;
      return farthest * scale[cell] > layout_.mesh_radius_m ? layout_.mesh_radius_m / (farthest * scale[cell]) : 1.0;
    };
    const double shared = std::min({shrink(kAllCell), shrink(kSlipCell), shrink(kTorqueCell)});
    for (int cell : {kAllCell, kSlipCell, kTorqueCell}) scale[cell] *= shared;
    scale[kTipCell] *= shrink(kTipCell);
    for (int cell = kAllCell; cell < kSpaceCount; ++cell) {
      visualization_msgs::Marker m = baseMarker(frame, kNamespaces[cell], 0, visualization_msgs::Marker::TRIANGLE_LIST);
      fillMesh(spaces[cell], cellCentre(cell), display_to_frame_, scale[cell], options_.shading_subdivisions,
               options_.mesh_alpha, m);
      drawn[cell] = m.action == visualization_msgs::Marker::ADD;
      out.markers.push_back(m);
    }
  }

  // ---- Requested and limited vectors, and their values below the mesh -----------------------
  const std_msgs::ColorRGBA requested_colour = rgba(1.0f, 0.25f, 0.25f, 1.0f);
  const std_msgs::ColorRGBA limited_colour = rgba(0.2f, 0.9f, 0.3f, 1.0f);
  const std_msgs::ColorRGBA label_colour = rgba(1.0f, 1.0f, 1.0f, 1.0f);
  const std_msgs::ColorRGBA axis_colour = rgba(0.8f, 0.8f, 0.8f, 1.0f);
  // A request far outside a space (a step in cmd_vel asks for Δv/dt) is drawn to the end
  // of the axes, and its line says "(cut)".
  // On a flat panel (seen from straight above, where depth does not show) the vectors are
  // drawn in front of the meshes, which would hide them; upright, where they are.
  const Eigen::Vector3d arrow_lift = options_.flat ? Eigen::Vector3d(1.1 * L * normal_) : Eigen::Vector3d::Zero();
  auto vectorArrow = [&](const char* ns, int id, int cell, const Eigen::Vector3d& normalised, bool& cut) {
    Eigen::Vector3d tip = scale[cell] * normalised;
    cut = tip.norm() > L;
    if (cut) tip *= L / tip.norm();
    const Eigen::Vector3d from = cellCentre(cell) + arrow_lift;
    return arrow(frame, ns, id, from, from + display_to_frame_ * tip, ns[0] == 'r' ? requested_colour : limited_colour,
                 0.04 * options_.scale);
  };
  const double first_line_v = -layout_.cell_height_m + pad + kLinePitch * t + 0.5 * t;
  auto valueLine = [&](const char* ns, int id, int cell, int line, const std::string& content,
                       const std_msgs::ColorRGBA& colour) {
    return text(frame, ns, id, onCanvas(cell, 0.5 * layout_.cell_width_m, first_line_v - line * kLinePitch * t, text_depth),
                content, t, colour);
  };
  bool cut = false;
  const Eigen::Vector3d requested_twist_n(requested_twist.x(), requested_twist.y(), sv * requested_twist.z());
  const Eigen::Vector3d limited_twist_n(limiter.limited_twist.x(), limiter.limited_twist.y(), sv * limiter.limited_twist.z());
  out.markers.push_back(vectorArrow("requested", 0, kVelocityCell, requested_twist_n, cut));
  out.markers.push_back(valueLine("requested", 2, kVelocityCell, 0,
                                  vectorLine(true, true, requested_twist.head<2>().norm(), requested_twist.z(), cut),
                                  requested_colour));
  out.markers.push_back(vectorArrow("limited", 0, kVelocityCell, limited_twist_n, cut));
  out.markers.push_back(valueLine("limited", 2, kVelocityCell, 1,
                                  vectorLine(false, true, limiter.limited_twist.head<2>().norm(), limiter.limited_twist.z(), cut),
                                  limited_colour));
  if (model_.has_dynamics) {
    const Eigen::Vector3d requested_accel_n(limiter.requested_accel.x(), limiter.requested_accel.y(), sa * limiter.requested_accel.z());
    const Eigen::Vector3d limited_accel_n(limiter.limited_accel.x(), limiter.limited_accel.y(), sa * limiter.limited_accel.z());
    out.markers.push_back(vectorArrow("requested", 1, kAllCell, requested_accel_n, cut));
    out.markers.push_back(valueLine("requested", 3, kAllCell, 0,
                                    vectorLine(true, false, limiter.requested_accel.head<2>().norm(),
                                               limiter.requested_accel.z(), cut),
                                    requested_colour));
    out.markers.push_back(vectorArrow("limited", 1, kAllCell, limited_accel_n, cut));
    out.markers.push_back(valueLine("limited", 3, kAllCell, 1,
                                    vectorLine(false, false, limiter.limited_accel.head<2>().norm(),
                                               limiter.limited_accel.z(), cut),
                                    limited_colour));
  }

  // ---- Wheel drive forces: arrows at the wheels (z = 0 is the floor), and in the panel's
  // last cell a diagram of the robot (front up) with the same arrows and each wheel's values.
  const int wheels = model_.has_dynamics ? std::min(model_.wheel_count, 3) : 0;
  // The diagram between the title and the three lines: the base drawn with radius `rho`, a
  // drive force of a third of the robot's weight times μ (a wheel's share at the slip
  // limit) as long as rho, arrows cut at 1.2 rho (so within 1.6 rho of the centre).
  const double lines_top_v = first_line_v + kLinePitch * t + 0.5 * t + gap;
  const double diagram_top_v = -pad - t - gap;
  const double rho = 0.5 * (diagram_top_v - lines_top_v) / 1.6;
  const Eigen::Vector2d diagram_centre(0.5 * layout_.cell_width_m, 0.5 * (diagram_top_v + lines_top_v));
  double base_radius_m = 0.0;
  for (int i = 0; i < wheels; ++i) base_radius_m = std::max(base_radius_m, model_.params.wheels[i].contact_m.norm());
  const double share_N = model_.params.usableFriction() * model_.params.mass_kg * model_.params.gravity_mps2 / 3.0;
  // Robot (x forward, y left) → canvas (right, up) with the front up.
  auto diagramPoint = [&](const Eigen::Vector2d& robot) {
    const Eigen::Vector2d c = diagram_centre + Eigen::Vector2d(-robot.y(), robot.x());
    return onCanvas(kWheelCell, c.x(), c.y(), 0.0);
  };
  if (wheels > 0) {
    visualization_msgs::Marker base = baseMarker(frame, "wheel_forces", 30, visualization_msgs::Marker::LINE_STRIP);
    base.scale.x = 0.015 * options_.scale;
    base.color = axis_colour;
    for (int k = 0; k <= 48; ++k)
      base.points.push_back(point(diagramPoint(rho * Eigen::Vector2d(std::cos(k * M_PI / 24), std::sin(k * M_PI / 24)))));
    out.markers.push_back(base);
  }
  for (int i = 0; i < wheels; ++i) {
    const WheelParams& w = model_.params.wheels[i];
    const Eigen::Vector3d contact(w.contact_m.x(), w.contact_m.y(), 0.05);
    const Eigen::Vector3d direction(w.drive_direction.x(), w.drive_direction.y(), 0.0);
    const bool lifting = load_N[i] <= 0.0;
    const std_msgs::ColorRGBA colour = lifting ? rgba(1.0f, 0.2f, 0.2f, 1.0f) : rgba(1.0f, 0.6f, 0.0f, 1.0f);
    out.markers.push_back(arrow(options_.robot_frame_id, "wheel_forces", i, contact,
                                contact + options_.wheel_force_display_m_per_N * drive_force_N[i] * direction, colour, 0.03));
    const Eigen::Vector2d at = rho / base_radius_m * w.contact_m;
    double length = share_N > 0.0 ? rho * drive_force_N[i] / share_N : 0.0;
    length = std::clamp(length, -1.2 * rho, 1.2 * rho);
    out.markers.push_back(arrow(frame, "wheel_forces", 40 + i, diagramPoint(at),
                                diagramPoint(at + length * w.drive_direction), colour, 0.04 * options_.scale));
    out.markers.push_back(text(frame, "wheel_forces", 50 + i, diagramPoint(0.6 * at) + text_depth * normal_,
                               format("%.0f", i + 1.0), t, colour));
    out.markers.push_back(text(frame, "wheel_forces", 10 + i,
                               onCanvas(kWheelCell, 0.5 * layout_.cell_width_m, first_line_v + (1 - i) * kLinePitch * t,
                                        text_depth),
                               wheelLine(i, drive_force_N[i], load_N[i]), t, colour));
  }
  if (wheels > 0)
    out.markers.push_back(text(frame, "wheel_forces", 20,
                               onCanvas(kWheelCell, 0.5 * layout_.cell_width_m, -pad - 0.5 * t, text_depth),
                               "wheel drive forces (front up)", t, label_colour));

  // ---- Axes, their end values, titles --------------------------------------------------------
  const Reserves& r = limiter.reserves;
  const double reserves[kSpaceCount] = {r.lambda, r.sigma, r.sigma_slip, r.sigma_torque, r.sigma_tip};
  for (int cell = 0; cell < kSpaceCount; ++cell) {
    if (cell != kVelocityCell && !model_.has_dynamics) continue;
    const bool velocity = cell == kVelocityCell;
    const Eigen::Vector3d o = cellCentre(cell);
    visualization_msgs::Marker lines = baseMarker(frame, "axes", cell, visualization_msgs::Marker::LINE_LIST);
    lines.scale.x = 0.012 * options_.scale;  // line width
    lines.color = axis_colour;
    for (int axis = 0; axis < 3; ++axis) {
      lines.points.push_back(point(o - L * display_to_frame_.col(axis)));
      lines.points.push_back(point(o + L * display_to_frame_.col(axis)));
    }
    out.markers.push_back(lines);
    const double k = scale[cell] > 0.0 ? scale[cell] : 1.0;
    const auto labels = axisLabels(velocity, L / k, L / (k * (velocity ? sv : sa)));
    for (int axis = 0; axis < 3; ++axis) {
      const Eigen::Vector2d end = L * (view_ * Eigen::Vector3d::Unit(axis)).head<2>();
      const Eigen::Vector2d at = mesh_offset_ + labelBeyond(end, rvizTextSize(labels[axis], t), L + gap);
      out.markers.push_back(text(frame, "axes", 10 + 3 * cell + axis, onCanvas(cell, at.x(), at.y(), text_depth),
                                 labels[axis], t, axis_colour));
    }
    const std::string title = spaceTitle(cell, !drawn[cell], reserves[cell], limiter.projected);
    out.markers.push_back(text(frame, "axes", 100 + cell,
                               onCanvas(cell, 0.5 * layout_.cell_width_m, -pad - 0.5 * t, text_depth), title, t,
                               label_colour));
  }
  for (auto& m : out.markers) m.header.stamp = stamp;
}

void buildPhaseSpaceMarkers(const RobotModel& model, const Twist& measured_twist, const Twist& requested_twist,
                            const LimiterOutput& limiter, const Eigen::Vector3d& drive_force_N,
                            const Eigen::Vector3d& load_N, const ros::Time& stamp,
                            visualization_msgs::MarkerArray& out) {
  PhaseSpaceMarkerBuilder(model).build(measured_twist, requested_twist, limiter, drive_force_N, load_N, stamp, out);
}

}  // namespace kiwi_controller

namespace kiwi_controller {

const char* const kCogMarkerNamespace = "cog";

void appendCogMarkers(const Eigen::Vector3d& cog_m, bool supported, const std::string& frame_id,
                      const ros::Time& stamp, visualization_msgs::MarkerArray& out) {
  const std_msgs::ColorRGBA colour = supported ? rgba(0.1f, 0.85f, 0.2f, 1.0f) : rgba(0.95f, 0.1f, 0.1f, 1.0f);
  visualization_msgs::Marker sphere = baseMarker(frame_id, kCogMarkerNamespace, 0, visualization_msgs::Marker::SPHERE);
  sphere.header.stamp = stamp;
  sphere.pose.position = point(cog_m);
  sphere.scale.x = sphere.scale.y = sphere.scale.z = 0.08;
  sphere.color = colour;
  out.markers.push_back(sphere);
  // Its projection on the floor (z = 0 in base_link), where the support polygon is.
  visualization_msgs::Marker disc = baseMarker(frame_id, kCogMarkerNamespace, 1, visualization_msgs::Marker::CYLINDER);
  disc.header.stamp = stamp;
  disc.pose.position = point(Eigen::Vector3d(cog_m.x(), cog_m.y(), 0.002));
  disc.scale.x = disc.scale.y = 0.08;
  disc.scale.z = 0.004;
  disc.color = colour;
  out.markers.push_back(disc);
  visualization_msgs::Marker plumb = baseMarker(frame_id, kCogMarkerNamespace, 2, visualization_msgs::Marker::LINE_LIST);
  plumb.header.stamp = stamp;
  plumb.scale.x = 0.01;
  plumb.color = colour;
  plumb.points.push_back(point(cog_m));
  plumb.points.push_back(point(Eigen::Vector3d(cog_m.x(), cog_m.y(), 0.0)));
  out.markers.push_back(plumb);
}

}  // namespace kiwi_controller
