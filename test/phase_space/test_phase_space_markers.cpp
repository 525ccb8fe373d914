// The phase-space MarkerArray: one namespace per element, meshes rviz will draw (scale
// 1,1,1, color.a > 0, a colour per vertex, whole triangles), arrows for the vectors and
// wheel forces, axis labels that give the values at the axes' ends, and a panel layout in
// which no text overlaps another text or a mesh — checked on the boxes rviz gives the texts,
// seen face on (flat: from +z, as rviz's TopDownOrtho; upright: from +x), for Ethon and for
// a small fast robot with very different limits.
#include "support/ethon.hpp"
#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/phase_space/phase_space_markers.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace kc = kiwi_controller;
using visualization_msgs::Marker;

namespace {

// A 3 kg, 0.12 m racer with 4 m/s wheels, μ = 1 and a high, offset CoG: its velocity space
// reaches 33 rad/s, its acceleration spaces several times Ethon's.
kc::RobotModel racerModel() {
  kc::RobotParams p;
  p.wheels = kc::kiwiLayout(0.12, 90.0, 0.03, 4.0);
  p.mass_kg = 3.0;
  p.inertia_z_kgm2 = 0.02;
  p.cog_m = Eigen::Vector3d(0.03, -0.02, 0.25);
  p.friction_coefficient = 1.0;
  p.friction_safety = 1.0;
  p.motor.voltage_V = 12.0;
  p.motor.speed_constant_Vs_per_rad = 0.01;
  p.motor.armature_resistance_ohm = 0.5;
  p.motor.gear_ratio = 10.0;
  p.motor.current_limit_A = 3.0;
  return kiwi_test::buildOrDie(p);
}

// The navigation demo's placement: beside the 10 m × 8 m room, in map, seen from above.
kc::PhaseSpaceMarkerOptions besideTheRoom() {
  kc::PhaseSpaceMarkerOptions o;
  o.frame_id = "map";
  o.origin_m = Eigen::Vector3d(10.6, 9.8, 0.0);
  o.flat = true;
  o.columns = 2;
  o.scale = 1.0;
  return o;
}

struct Scene {
  kc::RobotModel model;
  kc::LimiterOutput output;
  visualization_msgs::MarkerArray markers;
  kc::PhaseSpaceMarkerBuilder builder;
  Scene(const kc::RobotModel& robot, const kc::PhaseSpaceMarkerOptions& options, const kc::Twist& measured,
        const kc::Twist& requested)
      : model(robot), builder(robot, options) {
    kc::LimiterWorkspace workspace(model);
    kc::LimiterInput input;
    input.measured_twist = measured;
    input.requested_twist = requested;
    kc::limiterStep(model, input, workspace, output);
    Eigen::Vector3d drive, load;
    kc::wheelForces(model, kc::cogAcceleration(model, measured, output.limited_accel), drive, load);
    builder.build(measured, requested, output, drive, load, ros::Time(12, 5), markers);
  }
  Scene(const kc::Twist& measured, const kc::Twist& requested)
      : Scene(kiwi_test::ethonModel(), kc::PhaseSpaceMarkerOptions{}, measured, requested) {}
  std::map<std::string, std::vector<const Marker*>> byNamespace() const {
    std::map<std::string, std::vector<const Marker*>> out;
    for (const auto& m : markers.markers) out[m.ns].push_back(&m);
    return out;
  }
};

// What a viewer facing the canvas sees of a point: flat from +z (x right, y up), upright
// from +x (y right, z up).
Eigen::Vector2d seen(const kc::PhaseSpaceMarkerOptions& o, const geometry_msgs::Point& p) {
  return o.flat ? Eigen::Vector2d(p.x, p.y) : Eigen::Vector2d(p.y, p.z);
}

struct Rect {
  Eigen::Vector2d lo, hi;
  std::string what;
  bool overlaps(const Rect& o) const {
    return lo.x() < o.hi.x() && o.lo.x() < hi.x() && lo.y() < o.hi.y() && o.lo.y() < hi.y();
  }
  bool contains(const Eigen::Vector2d& p) const {
    return p.x() > lo.x() && p.x() < hi.x() && p.y() > lo.y() && p.y() < hi.y();
  }
};

std::vector<Rect> textBoxes(const Scene& s) {
  std::vector<Rect> out;
  for (const auto& m : s.markers.markers) {
    if (m.type != Marker::TEXT_VIEW_FACING) continue;
    const Eigen::Vector2d centre = seen(s.builder.options(), m.pose.position);
    const Eigen::Vector2d half = 0.5 * kc::rvizTextSize(m.text, m.scale.z);
    out.push_back({centre - half, centre + half, m.ns + "/" + std::to_string(m.id) + " \"" + m.text + "\""});
  }
  return out;
}

// Every point a space cell draws (mesh vertices, arrow ends, axis ends), by cell.
std::map<int, std::vector<Eigen::Vector2d>> drawnPoints(const Scene& s) {
  std::map<int, std::vector<Eigen::Vector2d>> out;
  const auto& o = s.builder.options();
  for (const auto& m : s.markers.markers) {
    if (m.action != Marker::ADD || m.type == Marker::TEXT_VIEW_FACING) continue;
    if (m.ns == "wheel_forces" && m.id < 3) continue;  // the arrows at the robot's wheels
    int cell = -1;
    for (int k = 0; k < 5; ++k)
      if (m.ns == kc::PhaseSpaceMarkerBuilder::kNamespaces[k]) cell = k;
    if (m.ns == "axes") cell = m.id;
    if (m.ns == "requested" || m.ns == "limited") cell = m.id;  // arrow 0: velocity, 1: all
    if (m.ns == "wheel_forces") cell = 5;                          // the diagram
    if (cell < 0) continue;
    for (const auto& p : m.points) {
      geometry_msgs::Point q = p;
      q.x += m.pose.position.x;
      q.y += m.pose.position.y;
      q.z += m.pose.position.z;
      out[cell].push_back(seen(o, q));
    }
  }
  return out;
}

// The cell rectangle of the layout: columns along "right", rows downwards.
Rect cellRect(const Scene& s, int cell) {
  const auto& o = s.builder.options();
  const auto& l = s.builder.layout();
  const Eigen::Vector2d corner = o.flat ? Eigen::Vector2d(o.origin_m.x(), o.origin_m.y())
                                        : Eigen::Vector2d(o.origin_m.y(), o.origin_m.z());
  const Eigen::Vector2d top_left = corner + Eigen::Vector2d((cell % o.columns) * l.cell_width_m,
                                                            -(cell / o.columns) * l.cell_height_m);
  return {top_left - Eigen::Vector2d(0.0, l.cell_height_m), top_left + Eigen::Vector2d(l.cell_width_m, 0.0),
          "cell " + std::to_string(cell)};
}

void expectReadableLayout(const Scene& s) {
  const std::vector<Rect> boxes = textBoxes(s);
  ASSERT_GE(boxes.size(), 20u);
  for (std::size_t i = 0; i < boxes.size(); ++i)
    for (std::size_t j = i + 1; j < boxes.size(); ++j)
      EXPECT_FALSE(boxes[i].overlaps(boxes[j])) << boxes[i].what << " overlaps " << boxes[j].what;
  const auto points = drawnPoints(s);
  ASSERT_EQ(points.size(), 6u);
  for (const auto& [cell, list] : points) {
    const Rect own = cellRect(s, cell);
    for (const auto& p : list) {
      ASSERT_TRUE(own.contains(p)) << "cell " << cell << " draws (" << p.transpose() << ") outside its cell";
      for (const auto& b : boxes) ASSERT_FALSE(b.contains(p)) << b.what << " covers a point of cell " << cell;
    }
  }
  // Each text inside one cell of the panel (so the panel's corner and size place all of it).
  for (const auto& b : boxes) {
    bool inside = false;
    for (int cell = 0; cell < kc::PhaseSpaceMarkerBuilder::kCellCount; ++cell) {
      const Rect r = cellRect(s, cell);
      inside |= b.lo.x() >= r.lo.x() && b.hi.x() <= r.hi.x() && b.lo.y() >= r.lo.y() && b.hi.y() <= r.hi.y();
    }
    EXPECT_TRUE(inside) << b.what << " is not inside one cell";
  }
}

struct Case {
  const char* name;
  kc::Twist measured, requested;
};
const Case kCases[] = {
    {"at rest", kc::Twist::Zero(), kc::Twist::Zero()},
    {"cruising", kc::Twist(0.5, 0.1, 0.3), kc::Twist(0.9, 0.0, 0.3)},
    {"step far outside", kc::Twist::Zero(), kc::Twist(-30.0, 20.0, -40.0)},
    {"fast turn, reversing", kc::Twist(0.8, -0.3, 1.2), kc::Twist(-0.9, 0.4, -2.0)},
};

}  // namespace

TEST(PhaseSpaceMarkers, EveryElementHasItsNamespaceAndFrame) {
  kc::PhaseSpaceMarkerOptions options;
  options.frame_id = "panel";
  options.robot_frame_id = "robot";
  const Scene scene(kiwi_test::ethonModel(), options, kc::Twist(0.5, 0.1, 0.3), kc::Twist(0.9, 0.0, 0.3));
  const auto ns = scene.byNamespace();
  for (int k = 0; k < kc::PhaseSpaceMarkerBuilder::kNamespaceCount; ++k)
    EXPECT_TRUE(ns.count(kc::PhaseSpaceMarkerBuilder::kNamespaces[k])) << kc::PhaseSpaceMarkerBuilder::kNamespaces[k];
  EXPECT_EQ(ns.size(), static_cast<std::size_t>(kc::PhaseSpaceMarkerBuilder::kNamespaceCount));
  std::set<std::pair<std::string, int>> ids;
  int at_robot = 0;
  for (const auto& m : scene.markers.markers) {
    EXPECT_TRUE(ids.emplace(m.ns, m.id).second) << "duplicate " << m.ns << "/" << m.id;
    // Only the wheel-force arrows are drawn at the robot; everything else is on the panel.
    const bool wheel_arrow = m.ns == "wheel_forces" && m.type == Marker::ARROW && m.id < 3;
    EXPECT_EQ(m.header.frame_id, wheel_arrow ? "robot" : "panel") << m.ns << "/" << m.id;
    at_robot += wheel_arrow;
    EXPECT_EQ(m.header.stamp, ros::Time(12, 5));
  }
  EXPECT_EQ(at_robot, 3);
  // The diagram: the base, an arrow and a number per wheel.
  int diagram_arrows = 0;
  for (const Marker* m : ns.at("wheel_forces")) diagram_arrows += m->type == Marker::ARROW && m->header.frame_id == "panel";
  EXPECT_EQ(diagram_arrows, 3);
}

TEST(PhaseSpaceMarkers, MeshesAreDrawableAndShaded) {
  const Scene scene(kc::Twist(0.5, 0.1, 0.3), kc::Twist(0.9, 0.0, 0.3));
  const auto ns = scene.byNamespace();
  for (const char* name : {"velocity_space", "accel_all", "accel_slip", "accel_torque", "accel_tip"}) {
    SCOPED_TRACE(name);
    ASSERT_EQ(ns.at(name).size(), 1u);
    const Marker& m = *ns.at(name)[0];
    EXPECT_EQ(m.type, Marker::TRIANGLE_LIST);
    EXPECT_EQ(m.action, Marker::ADD);
    EXPECT_EQ(m.scale.x, 1.0);
    EXPECT_EQ(m.scale.y, 1.0);
    EXPECT_EQ(m.scale.z, 1.0);
    EXPECT_GT(m.color.a, 0.0f);
    ASSERT_GT(m.points.size(), 12u * 3u);
    EXPECT_EQ(m.points.size() % 3, 0u);
    ASSERT_EQ(m.colors.size(), m.points.size());
    // Shaded by distance: the colours span dark (near) to bright (far).
    float darkest = 3.0f, brightest = 0.0f;
    for (const auto& c : m.colors) {
      darkest = std::min(darkest, c.r + c.g + c.b);
      brightest = std::max(brightest, c.r + c.g + c.b);
      EXPECT_GT(c.a, 0.0f);
    }
    EXPECT_GT(brightest - darkest, 1.0f);
  }
}

TEST(PhaseSpaceMarkers, VectorsAndWheelForces) {
  const Scene scene(kc::Twist(0.5, 0.1, 0.3), kc::Twist(0.9, 0.0, 0.3));
  const auto ns = scene.byNamespace();
  for (const char* name : {"requested", "limited"}) {
    int arrows = 0, lines = 0;
    for (const Marker* m : ns.at(name)) {
      arrows += m->type == Marker::ARROW && m->points.size() == 2;
      lines += m->type == Marker::TEXT_VIEW_FACING && m->text.rfind(name, 0) == 0;
    }
    EXPECT_EQ(arrows, 2) << name;  // one in the velocity space, one in the acceleration space
    EXPECT_EQ(lines, 2) << name;
  }
  int wheel_arrows = 0, wheel_texts = 0;
  for (const Marker* m : ns.at("wheel_forces")) {
    wheel_arrows += m->type == Marker::ARROW;
    wheel_texts += m->type == Marker::TEXT_VIEW_FACING && m->text.find("load") != std::string::npos;
  }
  EXPECT_EQ(wheel_arrows, 6);  // at the wheels and in the diagram
  EXPECT_EQ(wheel_texts, 3);
}

// The labels at the axes' ends give the values there. Checked against the display scale
// recovered from an arrow of a known vector: |arrow| = k · |(v_x, v_y, s·ω)|.
TEST(PhaseSpaceMarkers, AxisLabelsGiveTheValueAtTheAxisEnd) {
  for (const bool racer : {false, true}) {
    SCOPED_TRACE(racer ? "racer" : "Ethon");
    const kc::Twist request(0.4, -0.2, 0.5);  // inside both velocity spaces
    const Scene scene(racer ? racerModel() : kiwi_test::ethonModel(), kc::PhaseSpaceMarkerOptions{}, kc::Twist::Zero(),
                      request);
    const double sv = scene.builder.velocityAngularScale();
    ASSERT_GE(scene.output.reserves.lambda, 1.0);
    const auto ns = scene.byNamespace();
    double arrow_m = -1.0, axis_half_m = -1.0;
    std::string vx_label, omega_label;
    for (const Marker* m : ns.at("requested"))
      if (m->type == Marker::ARROW && m->id == 0)
        arrow_m = std::hypot(m->points[1].x - m->points[0].x, m->points[1].y - m->points[0].y,
                             m->points[1].z - m->points[0].z);
    for (const Marker* m : ns.at("axes")) {
      if (m->type == Marker::LINE_LIST && m->id == 0)
        axis_half_m = 0.5 * std::hypot(m->points[1].x - m->points[0].x, m->points[1].y - m->points[0].y,
                                       m->points[1].z - m->points[0].z);
      if (m->id == 10) vx_label = m->text;
      if (m->id == 12) omega_label = m->text;
    }
    ASSERT_GT(arrow_m, 0.0);
    ASSERT_GT(axis_half_m, 0.0);
    const double k = arrow_m / Eigen::Vector3d(request.x(), request.y(), sv * request.z()).norm();
    double vx_end = 0.0, omega_end = 0.0;
    ASSERT_EQ(std::sscanf(vx_label.c_str(), "vx %lf m/s", &vx_end), 1) << vx_label;
    ASSERT_EQ(std::sscanf(omega_label.c_str(), "omega %lf rad/s", &omega_end), 1) << omega_label;
    EXPECT_NEAR(vx_end, axis_half_m / k, 0.006);
    EXPECT_NEAR(omega_end, axis_half_m / (k * sv), 0.006);
  }
}

TEST(PhaseSpaceMarkers, LimitedTwistArrowEndsInsideTheVelocitySpace) {
  // A request outside φ_v: the limited arrow is λ-scaled onto the boundary, the requested one is longer.
  const Scene scene(kc::Twist::Zero(), kc::Twist(3.0, 0.0, 0.0));
  const auto ns = scene.byNamespace();
  auto length = [&](const char* name, int id) {
    for (const Marker* m : ns.at(name))
      if (m->id == id && m->type == Marker::ARROW) {
        const auto& a = m->points[0];
        const auto& b = m->points[1];
        return std::hypot(b.x - a.x, b.y - a.y, b.z - a.z);
      }
    return -1.0;
  };
  EXPECT_GT(length("requested", 0), length("limited", 0));
  EXPECT_GT(length("limited", 0), 0.0);
}

// The texts' boxes (rviz's character widths) do not overlap each other, no text covers a
// mesh, arrow or axis, and each space stays in its cell — beside the room (flat, two
// columns) and in the default upright panel, for both robots, at rest and moving.
TEST(PhaseSpaceMarkers, LabelsDoNotOverlap) {
  for (const bool racer : {false, true})
    for (const bool flat : {true, false})
      for (const Case& c : kCases) {
        SCOPED_TRACE(std::string(racer ? "racer, " : "Ethon, ") + (flat ? "beside the room, " : "upright, ") + c.name);
        const Scene scene(racer ? racerModel() : kiwi_test::ethonModel(),
                          flat ? besideTheRoom() : kc::PhaseSpaceMarkerOptions{}, c.measured, c.requested);
        expectReadableLayout(scene);
      }
}

// The demo's placement keeps the whole panel outside the room (x ≥ 10.5 m in map).
TEST(PhaseSpaceMarkers, BesideTheRoomStaysOutOfTheRoom) {
  const Scene scene(kiwi_test::ethonModel(), besideTheRoom(), kc::Twist(0.5, 0.1, 0.3), kc::Twist(0.9, 0.0, 0.3));
  int drawn = 0;
  for (const auto& m : scene.markers.markers) {
    if (m.header.frame_id != "map") continue;
    if (m.points.empty()) {
      EXPECT_GE(m.pose.position.x, 10.5) << m.ns << "/" << m.id;
    }
    for (const auto& p : m.points) EXPECT_GE(m.pose.position.x + p.x, 10.5) << m.ns << "/" << m.id;
    ++drawn;
  }
  EXPECT_GT(drawn, 30);
}

TEST(PhaseSpaceMarkers, ScaleGrowsTheWholePanel) {
  kc::PhaseSpaceMarkerOptions unit, big;
  unit.scale = 1.0;
  big.scale = 2.0;
  const kc::PhaseSpaceMarkerBuilder one(kiwi_test::ethonModel(), unit), two(kiwi_test::ethonModel(), big);
  EXPECT_NEAR(two.layout().cell_width_m, 2.0 * one.layout().cell_width_m, 1e-9);
  EXPECT_NEAR(two.layout().cell_height_m, 2.0 * one.layout().cell_height_m, 1e-9);
  EXPECT_NEAR(two.layout().text_height_m, 2.0 * one.layout().text_height_m, 1e-12);
  EXPECT_NEAR(two.velocityDisplayScale(), 2.0 * one.velocityDisplayScale(), 1e-9);
}

// rviz's text widths, measured on its rendering (test/phase_space/measure_rviz_text.py:
// TEXT_VIEW_FACING markers 0.5 m high in a TopDownOrtho view at 100 px/m under Xvfb; the
// width from the first to the last lit pixel column, which misses the first glyph's left
// and the last glyph's right side bearing, ≤ 2 px = 0.02 m each).
TEST(PhaseSpaceMarkers, TextSizeMatchesRviz) {
  struct Measured {
    const char* text;
    double width_m;
  };
  const Measured kMeasured[] = {{"requested 0.90 m/s, 0.30 rad/s", 6.380}, {"dvx/dt 1.80 m/s^2", 3.620},
                               {"velocity: lambda 3.51", 4.290}, {"wheel 1: drive -12.3 N, load 127.0 N", 7.860},
                               {"MMMM WWWW iiii", 3.940}};
  for (const Measured& m : kMeasured) {
    const Eigen::Vector2d size = kc::rvizTextSize(m.text, 0.5);
    EXPECT_NEAR(size.x(), m.width_m, 0.02 * m.width_m) << m.text;
    EXPECT_GE(size.x(), m.width_m - 0.005) << m.text << ": the box must hold what is drawn";
  }
  EXPECT_DOUBLE_EQ(kc::rvizTextSize("ab\nabcd", 0.3).y(), 0.6);
  EXPECT_DOUBLE_EQ(kc::rvizTextSize("ab\nabcd", 0.3).x(), kc::rvizTextSize("abcd", 0.3).x());
}

TEST(PhaseSpaceMarkers, BadOptionsNameTheirField) {
  struct Bad {
    const char* field;
    void (*spoil)(kc::PhaseSpaceMarkerOptions&);
  };
  const Bad kBad[] = {
      {"phase_space_frame:", [](kc::PhaseSpaceMarkerOptions& o) { o.frame_id.clear(); }},
      {"phase_space_robot_frame:", [](kc::PhaseSpaceMarkerOptions& o) { o.robot_frame_id.clear(); }},
      {"phase_space_origin_m:", [](kc::PhaseSpaceMarkerOptions& o) { o.origin_m.y() = NAN; }},
      {"phase_space_columns:", [](kc::PhaseSpaceMarkerOptions& o) { o.columns = 0; }},
      {"phase_space_columns:", [](kc::PhaseSpaceMarkerOptions& o) { o.columns = 7; }},
      {"phase_space_scale:", [](kc::PhaseSpaceMarkerOptions& o) { o.scale = 0.0; }},
      {"phase_space_scale:", [](kc::PhaseSpaceMarkerOptions& o) { o.scale = INFINITY; }},
      {"phase_space_view_elevation_deg:", [](kc::PhaseSpaceMarkerOptions& o) { o.view_elevation_deg = 91.0; }},
      {"phase_space_shading_subdivisions:", [](kc::PhaseSpaceMarkerOptions& o) { o.shading_subdivisions = 0; }},
      {"phase_space_mesh_alpha:", [](kc::PhaseSpaceMarkerOptions& o) { o.mesh_alpha = 0.0f; }},
  };
  EXPECT_EQ(kc::validatePhaseSpaceMarkerOptions(kc::PhaseSpaceMarkerOptions{}, "phase_space_"), "");
  EXPECT_EQ(kc::validatePhaseSpaceMarkerOptions(besideTheRoom(), "phase_space_"), "");
  for (const Bad& b : kBad) {
    kc::PhaseSpaceMarkerOptions o;
    b.spoil(o);
    const std::string error = kc::validatePhaseSpaceMarkerOptions(o, "phase_space_");
    EXPECT_EQ(error.rfind(b.field, 0), 0u) << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  }
}

// The CoG of the model in use: a sphere at it, a disc at its floor projection, the plumb line
// between, in the given frame; green while supported, red outside the support polygon.
TEST(PhaseSpaceMarkers, CogSphereAndItsFloorProjection) {
  visualization_msgs::MarkerArray out;
  const Eigen::Vector3d cog(-0.74 / 57.0, 0.74 / 57.0, 28.95 / 57.0);
  kc::appendCogMarkers(cog, true, "base_link", ros::Time(0, 0), out);
  ASSERT_EQ(out.markers.size(), 3u);
  for (const auto& m : out.markers) {
    EXPECT_EQ(m.ns, kc::kCogMarkerNamespace);
    EXPECT_EQ(m.header.frame_id, "base_link");
    EXPECT_EQ(m.action, visualization_msgs::Marker::ADD);
    EXPECT_GT(m.color.a, 0.0f);
    EXPECT_GT(m.color.g, 0.5f);  // green: supported
    EXPECT_LT(m.color.r, 0.5f);
  }
  const auto& sphere = out.markers[0];
  EXPECT_EQ(sphere.type, visualization_msgs::Marker::SPHERE);
  EXPECT_EQ(sphere.pose.position.x, cog.x());
  EXPECT_EQ(sphere.pose.position.y, cog.y());
  EXPECT_EQ(sphere.pose.position.z, cog.z());
  EXPECT_EQ(sphere.scale.x, 0.08);
  const auto& disc = out.markers[1];
  EXPECT_EQ(disc.type, visualization_msgs::Marker::CYLINDER);
  EXPECT_EQ(disc.pose.position.x, cog.x());
  EXPECT_EQ(disc.pose.position.y, cog.y());
  EXPECT_EQ(disc.pose.position.z, 0.002);  // on the floor (base_link z = 0), just above it
  const auto& plumb = out.markers[2];
  EXPECT_EQ(plumb.type, visualization_msgs::Marker::LINE_LIST);
  ASSERT_EQ(plumb.points.size(), 2u);
  EXPECT_EQ(plumb.points[0].z, cog.z());
  EXPECT_EQ(plumb.points[1].z, 0.0);
  EXPECT_EQ(plumb.points[1].x, cog.x());
  EXPECT_NE(out.markers[0].id, out.markers[1].id);
  EXPECT_NE(out.markers[1].id, out.markers[2].id);

  visualization_msgs::MarkerArray outside;
  kc::appendCogMarkers(Eigen::Vector3d(0.84, 0.003, 0.2), false, "base_link", ros::Time(0, 0), outside);
  ASSERT_EQ(outside.markers.size(), 3u);
  for (const auto& m : outside.markers) {
    EXPECT_GT(m.color.r, 0.5f);  // red: outside the support polygon
    EXPECT_LT(m.color.g, 0.5f);
  }
}
