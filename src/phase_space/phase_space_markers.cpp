#include "kiwi_controller/phase_space/phase_space_markers.hpp"

#include "kiwi_controller/core/design_metrics.hpp"
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/core/phase_space_mesh.hpp"
#include "kiwi_controller/core/polytope.hpp"

#include <geometry_msgs/Point.h>
#include <std_msgs/ColorRGBA.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

namespace kiwi_controller {

const char* const PhaseSpaceMarkerBuilder::kNamespaces[] = {
    "velocity_space", "accel_all", "accel_slip", "accel_torque", "accel_tip", "requested", "limited",
    "wheel_forces",   "axes"};

namespace {

enum SpaceSlot { kVelocitySlot = 0, kAllSlot, kSlipSlot, kTorqueSlot, kTipSlot, kSlotCount };

constexpr double kTextHeight_m = 0.18;

std_msgs::ColorRGBA rgba(float r, float g, float b, float a) {
  std_msgs::ColorRGBA c;
  c.r = r;
  c.g = g;
  c.b = b;
  c.a = a;
  return c;
}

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

// A polytope as a TRIANGLE_LIST around `origin`, its points scaled by `display_scale`
// (the polytope is already in normalised coordinates). scale 1,1,1 and color.a > 0 are
// needed for rviz to draw it even with per-vertex colours. Returns the largest |point|
// (in display metres, from the origin), 0 for an empty polytope.
double fillMesh(const Polytope& polytope, const Eigen::Vector3d& origin, double display_scale, int subdivisions,
                float alpha, visualization_msgs::Marker& marker) {
  marker.type = visualization_msgs::Marker::TRIANGLE_LIST;
  marker.points.clear();
  marker.colors.clear();
  const TriangleMesh mesh = buildPhaseSpaceMesh(polytope, subdivisions);
  if (mesh.triangles.empty()) {
    marker.action = visualization_msgs::Marker::DELETE;
    return 0.0;
  }
  marker.action = visualization_msgs::Marker::ADD;
  marker.pose.position = point(origin);
  marker.color.a = alpha;
  const auto [lo, hi] = std::minmax_element(mesh.vertex_distance.begin(), mesh.vertex_distance.end());
  const double span = std::max(*hi - *lo, 1e-12);
  for (const auto& t : mesh.triangles)
    for (int corner : t) {
      marker.points.push_back(point(display_scale * mesh.vertices[corner]));
      marker.colors.push_back(viridis((mesh.vertex_distance[corner] - *lo) / span, alpha));
    }
  return display_scale * *hi;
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
                                const std::string& content, const std_msgs::ColorRGBA& colour) {
  visualization_msgs::Marker m = baseMarker(frame_id, ns, id, visualization_msgs::Marker::TEXT_VIEW_FACING);
  m.pose.position = point(at);
  m.scale.x = m.scale.y = m.scale.z = kTextHeight_m;
  m.text = content;
  m.color = colour;
  return m;
}

std::string reserveText(double reserve) {
  return std::isfinite(reserve) ? format("%.2f", reserve) : std::string("inf");
}

}  // namespace

PhaseSpaceMarkerBuilder::PhaseSpaceMarkerBuilder(const RobotModel& model, PhaseSpaceMarkerOptions options)
    : model_(model), options_(std::move(options)) {
  velocity_angular_scale_m_ = kiwi_controller::velocityAngularScale(model_);
  acceleration_angular_scale_m_ = model_.has_dynamics ? kiwi_controller::accelerationAngularScale(model_) : 1.0;
  HalfSpaceSet velocity;
  buildVelocitySpace(model_, velocity);
  velocity_mesh_ = baseMarker(options_.frame_id, kNamespaces[kVelocitySlot], 0, visualization_msgs::Marker::TRIANGLE_LIST);
  velocity_extent_ = fillMesh(buildPolytope(velocity, Eigen::Vector3d(1.0, 1.0, velocity_angular_scale_m_)),
                              options_.first_origin_m, options_.velocity_display_m_per_mps,
                              options_.shading_subdivisions, options_.mesh_alpha, velocity_mesh_);
}

void PhaseSpaceMarkerBuilder::build(const Twist& measured_twist, const Twist& requested_twist,
                                    const LimiterOutput& limiter, const Eigen::Vector3d& drive_force_N,
                                    const Eigen::Vector3d& load_N, const ros::Time& stamp,
                                    visualization_msgs::MarkerArray& out) const {
  out.markers.clear();
  const std::string& frame = options_.frame_id;
  auto originOf = [&](int slot) {
    return Eigen::Vector3d(options_.first_origin_m + Eigen::Vector3d(0.0, options_.spacing_m * slot, 0.0));
  };
  const double sv = velocity_angular_scale_m_, sa = acceleration_angular_scale_m_;
  const double kv = options_.velocity_display_m_per_mps, ka = options_.acceleration_display_m_per_mps2;
  std::array<double, kSlotCount> extent{};
  double tip_display_factor = 1.0;

  // ---- Meshes: φ_v (constant) and φ_a at the measured twist --------------------------------
  out.markers.push_back(velocity_mesh_);
  extent[kVelocitySlot] = velocity_extent_;
  if (model_.has_dynamics) {
    const double friction = model_.params.usableFriction();
    auto accelerationSet = [&](bool slip, bool tip, bool torque) {
      HalfSpaceSet set;
      AccelerationSets which;
      which.slip = slip;
      which.tip_over = tip;
      which.torque = torque;
      buildAccelerationSpace(model_, measured_twist, friction, which, set);
      return set;
    };
    const Eigen::Vector3d normalise(1.0, 1.0, sa);
    const HalfSpaceSet slip = accelerationSet(true, false, false);
    // The tip-over space is a prism along ξ (Fig. 20); it is cut where the slip space ends.
    const Polytope slip_si = buildPolytope(slip);
    const double xi_cut = slip_si.bounded ? maxAbsAngular(slip_si) : 1.0 / sa;
    const std::array<std::pair<int, HalfSpaceSet>, 4> spaces{{{kSlipSlot, slip},
                                                              {kAllSlot, accelerationSet(true, true, true)},
                                                              {kTorqueSlot, accelerationSet(false, false, true)},
                                                              {kTipSlot, clipAngular(accelerationSet(false, true, false), xi_cut)}}};
    for (const auto& [slot, set] : spaces) {
      const Polytope polytope = buildPolytope(set, normalise);
      // The tip-over limits lie several times farther out than the others (load transfer
      // tips the robot only at several m/s²): that space alone is drawn smaller, to the
      // size of the slip space, and its title says by how much.
      double scale = ka;
      if (slot == kTipSlot && polytope.bounded && extent[kSlipSlot] > 0.0) {
        double farthest = 0.0;
        for (const auto& v : polytope.vertices) farthest = std::max(farthest, v.norm());
        scale = std::min(ka, 1.3 * extent[kSlipSlot] / farthest);
      }
      tip_display_factor = slot == kTipSlot ? scale / ka : tip_display_factor;
      visualization_msgs::Marker m = baseMarker(frame, kNamespaces[slot], 0, visualization_msgs::Marker::TRIANGLE_LIST);
      extent[slot] = fillMesh(polytope, originOf(slot), scale, options_.shading_subdivisions, options_.mesh_alpha, m);
      out.markers.push_back(m);
    }
  }

  // ---- Requested and limited vectors ------------------------------------------------------
  const std_msgs::ColorRGBA requested_colour = rgba(0.9f, 0.1f, 0.1f, 1.0f);
  const std_msgs::ColorRGBA limited_colour = rgba(0.1f, 0.85f, 0.2f, 1.0f);
  const std_msgs::ColorRGBA label_colour = rgba(1.0f, 1.0f, 1.0f, 1.0f);
  // A request far outside a space (a step in cmd_vel asks for Δv/dt) is drawn at most
  // 1.5× the space's size, and its length written next to it.
  auto vectorArrow = [&](const char* ns, int id, int slot, const Eigen::Vector3d& normalised, double display_scale,
                         const std_msgs::ColorRGBA& colour, bool& clipped) {
    Eigen::Vector3d tip = display_scale * normalised;
    const double limit = 1.5 * std::max(extent[slot], 0.2);
    clipped = tip.norm() > limit;
    if (clipped) tip *= limit / tip.norm();
    return arrow(frame, ns, id, originOf(slot), originOf(slot) + tip, colour, 0.04);
  };
  bool clipped = false;
  const Eigen::Vector3d requested_twist_n(requested_twist.x(), requested_twist.y(), sv * requested_twist.z());
  const Eigen::Vector3d limited_twist_n(limiter.limited_twist.x(), limiter.limited_twist.y(), sv * limiter.limited_twist.z());
  const Eigen::Vector3d requested_accel_n(limiter.requested_accel.x(), limiter.requested_accel.y(), sa * limiter.requested_accel.z());
  const Eigen::Vector3d limited_accel_n(limiter.limited_accel.x(), limiter.limited_accel.y(), sa * limiter.limited_accel.z());
  out.markers.push_back(vectorArrow("requested", 0, kVelocitySlot, requested_twist_n, kv, requested_colour, clipped));
  out.markers.push_back(text(frame, "requested", 2, originOf(kVelocitySlot) + Eigen::Vector3d(0, 0, -extent[kVelocitySlot] - 0.3),
                             format("requested |v| %.2f m/s, omega %.2f rad/s", requested_twist.head<2>().norm(),
                                    requested_twist.z()) + (clipped ? " (arrow shortened)" : ""),
                             requested_colour));
  out.markers.push_back(vectorArrow("requested", 1, kAllSlot, requested_accel_n, ka, requested_colour, clipped));
  out.markers.push_back(text(frame, "requested", 3, originOf(kAllSlot) + Eigen::Vector3d(0, 0, -extent[kAllSlot] - 0.3),
                             format("requested |a| %.2f m/s^2, xi %.2f rad/s^2", limiter.requested_accel.head<2>().norm(),
                                    limiter.requested_accel.z()) + (clipped ? " (arrow shortened)" : ""),
                             requested_colour));
  out.markers.push_back(vectorArrow("limited", 0, kVelocitySlot, limited_twist_n, kv, limited_colour, clipped));
  out.markers.push_back(vectorArrow("limited", 1, kAllSlot, limited_accel_n, ka, limited_colour, clipped));
  const Reserves& r = limiter.reserves;
  out.markers.push_back(text(frame, "limited", 2, originOf(kAllSlot) + Eigen::Vector3d(0, 0, -extent[kAllSlot] - 0.5),
                             "limited: lambda " + reserveText(r.lambda) + ", sigma " + reserveText(r.sigma) +
                                 (limiter.projected ? " (projected)" : ""),
                             limited_colour));

  // ---- Wheel drive forces and loads at the wheels (z = 0 is the floor) -----------------------
  const int wheels = std::min(model_.wheel_count, 3);
  for (int i = 0; i < wheels; ++i) {
    const WheelParams& w = model_.params.wheels[i];
    const Eigen::Vector3d contact(w.contact_m.x(), w.contact_m.y(), 0.05);
    const Eigen::Vector3d direction(w.drive_direction.x(), w.drive_direction.y(), 0.0);
    const bool lifting = load_N[i] <= 0.0;
    const std_msgs::ColorRGBA colour = lifting ? rgba(1.0f, 0.2f, 0.2f, 1.0f) : rgba(1.0f, 0.6f, 0.0f, 1.0f);
    out.markers.push_back(arrow(frame, "wheel_forces", i, contact,
                                contact + options_.wheel_force_display_m_per_N * drive_force_N[i] * direction, colour, 0.03));
    out.markers.push_back(text(frame, "wheel_forces", 10 + i, contact + Eigen::Vector3d(0, 0, 0.25),
                               format("wheel %.0f: drive %.1f N, load %.1f N", i + 1.0, drive_force_N[i], load_N[i]),
                               colour));
  }

  // ---- Axes, labels, titles, and the angular axes' scales -------------------------------------
  const char* titles[kSlotCount] = {"velocity space", "acceleration: slip + tip-over + torque", "wheel slip",
                                    "motor torque at the current speed", "tip-over (cut in xi)"};
  const double reserves[kSlotCount] = {r.lambda, r.sigma, r.sigma_slip, r.sigma_torque, r.sigma_tip};
  const std_msgs::ColorRGBA axis_colour = rgba(0.85f, 0.85f, 0.85f, 1.0f);
  for (int slot = 0; slot < kSlotCount; ++slot) {
    if (slot != kVelocitySlot && !model_.has_dynamics) continue;
    const bool velocity = slot == kVelocitySlot;
    const double length = 1.15 * std::max(extent[slot], 0.2);
    const Eigen::Vector3d o = originOf(slot);
    visualization_msgs::Marker lines = baseMarker(frame, "axes", slot, visualization_msgs::Marker::LINE_LIST);
    lines.scale.x = 0.012;  // line width
    lines.color = axis_colour;
    for (int axis = 0; axis < 3; ++axis) {
      lines.points.push_back(point(o - length * Eigen::Vector3d::Unit(axis)));
      lines.points.push_back(point(o + length * Eigen::Vector3d::Unit(axis)));
    }
    out.markers.push_back(lines);
    const double shown = slot == kTipSlot ? tip_display_factor : 1.0;  // display metres per unit, relative
    const std::string labels[3] = {
        velocity ? "vx [m/s]" : "dvx/dt [m/s^2]", velocity ? "vy [m/s]" : "dvy/dt [m/s^2]",
        (velocity ? format("omega x %.3f m [m/s]", sv) : format("xi x %.3f m [m/s^2]", sa))};
    const std::string scale_note = shown < 1.0 ? format(", drawn at %.2fx", shown) : std::string();
    for (int axis = 0; axis < 3; ++axis)
      out.markers.push_back(text(frame, "axes", 10 + 3 * slot + axis, o + (length + 0.12) * Eigen::Vector3d::Unit(axis),
                                 labels[axis], axis_colour));
    out.markers.push_back(text(frame, "axes", 100 + slot, o + Eigen::Vector3d(0, 0, length + 0.35),
                               std::string(titles[slot]) + (velocity ? " (lambda " : " (sigma ") +
                                   reserveText(reserves[slot]) + scale_note + ")",
                               label_colour));
  }
  for (auto& m : out.markers) {
    m.header.stamp = stamp;
    m.header.frame_id = frame;
  }
}

void buildPhaseSpaceMarkers(const RobotModel& model, const Twist& measured_twist, const Twist& requested_twist,
                            const LimiterOutput& limiter, const Eigen::Vector3d& drive_force_N,
                            const Eigen::Vector3d& load_N, const ros::Time& stamp,
                            visualization_msgs::MarkerArray& out) {
  PhaseSpaceMarkerBuilder(model).build(measured_twist, requested_twist, limiter, drive_force_N, load_N, stamp, out);
}

}  // namespace kiwi_controller
