// The phase-space MarkerArray: one namespace per element, meshes rviz will draw (scale
// 1,1,1, color.a > 0, a colour per vertex, whole triangles), arrows for the vectors and
// wheel forces, texts with the angular scales.
#include "support/ethon.hpp"
#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/phase_space/phase_space_markers.hpp"

#include <gtest/gtest.h>

#include <map>
#include <set>
#include <string>

namespace kc = kiwi_controller;
using visualization_msgs::Marker;

namespace {

struct Scene {
  kc::RobotModel model = kiwi_test::ethonModel();
  kc::LimiterOutput output;
  visualization_msgs::MarkerArray markers;
  kc::PhaseSpaceMarkerBuilder builder{model};
  Scene(const kc::Twist& measured, const kc::Twist& requested) {
    kc::LimiterWorkspace workspace(model);
    kc::LimiterInput input;
    input.measured_twist = measured;
    input.requested_twist = requested;
    kc::limiterStep(model, input, workspace, output);
    Eigen::Vector3d drive, load;
    kc::wheelForces(model, kc::cogAcceleration(model, measured, output.limited_accel), drive, load);
    builder.build(measured, requested, output, drive, load, ros::Time(12, 5), markers);
  }
  std::map<std::string, std::vector<const Marker*>> byNamespace() const {
    std::map<std::string, std::vector<const Marker*>> out;
    for (const auto& m : markers.markers) out[m.ns].push_back(&m);
    return out;
  }
};

}  // namespace

TEST(PhaseSpaceMarkers, EveryElementHasItsNamespace) {
  const Scene scene(kc::Twist(0.5, 0.1, 0.3), kc::Twist(0.9, 0.0, 0.3));
  const auto ns = scene.byNamespace();
  for (int k = 0; k < kc::PhaseSpaceMarkerBuilder::kNamespaceCount; ++k)
    EXPECT_TRUE(ns.count(kc::PhaseSpaceMarkerBuilder::kNamespaces[k])) << kc::PhaseSpaceMarkerBuilder::kNamespaces[k];
  EXPECT_EQ(ns.size(), static_cast<std::size_t>(kc::PhaseSpaceMarkerBuilder::kNamespaceCount));
  std::set<std::pair<std::string, int>> ids;
  for (const auto& m : scene.markers.markers) {
    EXPECT_TRUE(ids.emplace(m.ns, m.id).second) << "duplicate " << m.ns << "/" << m.id;
    EXPECT_EQ(m.header.frame_id, "base_link");
    EXPECT_EQ(m.header.stamp, ros::Time(12, 5));
  }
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

TEST(PhaseSpaceMarkers, VectorsWheelForcesAndScaleLabels) {
  const Scene scene(kc::Twist(0.5, 0.1, 0.3), kc::Twist(0.9, 0.0, 0.3));
  const auto ns = scene.byNamespace();
  for (const char* name : {"requested", "limited"}) {
    int arrows = 0;
    for (const Marker* m : ns.at(name)) arrows += m->type == Marker::ARROW && m->points.size() == 2;
    EXPECT_EQ(arrows, 2) << name;  // one in the velocity space, one in the acceleration space
  }
  int wheel_arrows = 0, wheel_texts = 0;
  for (const Marker* m : ns.at("wheel_forces")) {
    wheel_arrows += m->type == Marker::ARROW;
    wheel_texts += m->type == Marker::TEXT_VIEW_FACING && m->text.find("load") != std::string::npos;
  }
  EXPECT_EQ(wheel_arrows, 3);
  EXPECT_EQ(wheel_texts, 3);
  char velocity_scale[32], acceleration_scale[32];
  std::snprintf(velocity_scale, sizeof velocity_scale, "omega x %.3f m", scene.builder.velocityAngularScale());
  std::snprintf(acceleration_scale, sizeof acceleration_scale, "xi x %.3f m", scene.builder.accelerationAngularScale());
  bool has_velocity_scale = false, has_acceleration_scale = false;
  for (const Marker* m : ns.at("axes")) {
    has_velocity_scale |= m->text.find(velocity_scale) != std::string::npos;
    has_acceleration_scale |= m->text.find(acceleration_scale) != std::string::npos;
  }
  EXPECT_TRUE(has_velocity_scale) << velocity_scale;
  EXPECT_TRUE(has_acceleration_scale) << acceleration_scale;
}

TEST(PhaseSpaceMarkers, LimitedTwistArrowEndsInsideTheVelocitySpace) {
  // A request outside φ_v: the limited arrow is λ-scaled onto the boundary, the requested one is longer.
  const Scene scene(kc::Twist::Zero(), kc::Twist(3.0, 0.0, 0.0));
  const auto ns = scene.byNamespace();
  auto length = [&](const char* name, int id) {
    for (const Marker* m : ns.at(name))
      if (m->id == id) {
        const auto& a = m->points[0];
        const auto& b = m->points[1];
        return std::hypot(b.x - a.x, b.y - a.y, b.z - a.z);
      }
    return -1.0;
  };
  EXPECT_GT(length("requested", 0), length("limited", 0));
  EXPECT_GT(length("limited", 0), 0.0);
}
