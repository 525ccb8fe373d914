// The friction estimate in rviz: the text (μ in use / configured, "slip", encoder-only) with
// its colour, and the slip events on the path — a ring of fixed size, an event per rising
// edge of the detector even when it rose and fell between two looks.
#include "kiwi_controller/phase_space/friction_markers.hpp"

#include <gtest/gtest.h>

namespace kc = kiwi_controller;
namespace est = kiwi_controller::estimation;
using visualization_msgs::Marker;

namespace {

est::EstimatorStatus status(double in_use, double configured, bool slip, std::uint64_t detections,
                            est::ImuState imu = est::ImuState::kOk) {
  est::EstimatorStatus s;
  s.imu = imu;
  s.friction_configured = configured;
  s.friction_estimate = in_use;
  s.friction_in_use = in_use;
  s.slip_detected = slip;
  s.detections = detections;
  return s;
}

}  // namespace

TEST(FrictionMarkers, TextSaysMuInUseAgainstConfigured) {
  EXPECT_EQ(kc::frictionText(status(0.26, 0.26, false, 0)), "mu 0.260 / 0.260");
  EXPECT_EQ(kc::frictionText(status(0.118, 0.26, true, 1)), "mu 0.118 / 0.260\nslip");
  EXPECT_EQ(kc::frictionText(status(0.26, 0.26, false, 0, est::ImuState::kNone)), "mu 0.260 / 0.260\nencoder-only: no IMU");
  EXPECT_EQ(kc::frictionText(status(0.2, 0.26, false, 3, est::ImuState::kStale)), "mu 0.200 / 0.260\nencoder-only: IMU stale");

  kc::FrictionMarkerOptions o;
  Marker m;
  kc::buildFrictionText(status(0.26, 0.26, false, 0), o, ros::Time(7, 0), m);
  EXPECT_EQ(m.ns, "friction");
  EXPECT_EQ(m.id, 0);
  EXPECT_EQ(m.type, Marker::TEXT_VIEW_FACING);
  EXPECT_EQ(m.action, Marker::ADD);
  EXPECT_EQ(m.header.frame_id, "base_link");
  EXPECT_EQ(m.header.stamp, ros::Time(7, 0));
  EXPECT_EQ(m.pose.position.x, 0.0);
  EXPECT_EQ(m.pose.position.z, 1.3);
  EXPECT_EQ(m.pose.orientation.w, 1.0);
  EXPECT_EQ(m.scale.z, 0.2);
  // White at the configured μ, orange while lowered, red while slipping.
  EXPECT_EQ(m.color.r, 1.0f);
  EXPECT_EQ(m.color.g, 1.0f);
  EXPECT_EQ(m.color.b, 1.0f);
  EXPECT_EQ(m.color.a, 1.0f);
  kc::buildFrictionText(status(0.2, 0.26, false, 1), o, ros::Time(7, 0), m);
  EXPECT_EQ(m.color.r, 1.0f);
  EXPECT_EQ(m.color.g, 0.6f);
  EXPECT_EQ(m.color.b, 0.0f);
  kc::buildFrictionText(status(0.2, 0.26, true, 1), o, ros::Time(7, 0), m);
  EXPECT_GT(m.color.r, 0.9f);
  EXPECT_LT(m.color.g, 0.2f);
  EXPECT_EQ(m.text, "mu 0.200 / 0.260\nslip");
  // Back within rounding of the configured μ: white again.
  kc::buildFrictionText(status(0.26 * (1.0 - 1e-9), 0.26, false, 1), o, ros::Time(7, 0), m);
  EXPECT_EQ(m.color.g, 1.0f);
}

TEST(FrictionMarkers, SlipEventsAreRedSpheresWhereTheDetectorRose) {
  kc::SlipEventTrail trail(4);
  kc::FrictionMarkerOptions o;
  Marker m;
  kc::buildSlipEventMarker(trail, o, ros::Time(0, 0), m);
  EXPECT_EQ(m.ns, "slip_events");
  EXPECT_EQ(m.action, Marker::DELETE);  // none yet
  EXPECT_TRUE(m.points.empty());

  // No slip: nothing. Rise at (1, 2): one event; held: still one; fall and rise: two.
  EXPECT_FALSE(trail.update(status(0.26, 0.26, false, 0), 0.5, 0.0, 1.0));
  EXPECT_TRUE(trail.update(status(0.12, 0.26, true, 1), 1.0, 2.0, 2.0));
  EXPECT_FALSE(trail.update(status(0.12, 0.26, true, 1), 1.1, 2.0, 2.1));
  EXPECT_FALSE(trail.update(status(0.12, 0.26, false, 1), 1.2, 2.0, 2.2));
  EXPECT_TRUE(trail.update(status(0.12, 0.26, true, 2), 1.5, 2.5, 2.5));
  ASSERT_EQ(trail.size(), 2u);
  EXPECT_EQ(trail.total(), 2u);
  // A rise and fall between two looks (the count moved, slip_detected did not): an event at
  // the pose of the look.
  EXPECT_TRUE(trail.update(status(0.12, 0.26, false, 3), 3.0, -1.0, 3.0));
  EXPECT_EQ(trail.size(), 3u);
  EXPECT_EQ(trail.at(2).x_m, 3.0);
  EXPECT_EQ(trail.at(2).y_m, -1.0);
  EXPECT_EQ(trail.at(2).stamp_s, 3.0);

  kc::buildSlipEventMarker(trail, o, ros::Time(9, 0), m);
  EXPECT_EQ(m.ns, "slip_events");
  EXPECT_EQ(m.id, 0);
  EXPECT_EQ(m.type, Marker::SPHERE_LIST);
  EXPECT_EQ(m.action, Marker::ADD);
  EXPECT_EQ(m.header.frame_id, "odom");
  EXPECT_EQ(m.header.stamp, ros::Time(9, 0));
  EXPECT_EQ(m.scale.x, 0.12);
  EXPECT_EQ(m.scale.y, 0.12);
  EXPECT_EQ(m.scale.z, 0.12);
  EXPECT_GT(m.color.r, 0.9f);
  EXPECT_LT(m.color.g, 0.2f);
  EXPECT_LT(m.color.b, 0.2f);
  EXPECT_GT(m.color.a, 0.5f);
  ASSERT_EQ(m.points.size(), 3u);
  const double xs[] = {1.0, 1.5, 3.0}, ys[] = {2.0, 2.5, -1.0};
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(m.points[i].x, xs[i]);
    EXPECT_EQ(m.points[i].y, ys[i]);
    EXPECT_EQ(m.points[i].z, 0.06);
  }
}

TEST(FrictionMarkers, RingKeepsTheLastEventsWithoutGrowing) {
  kc::SlipEventTrail trail(4);
  const std::size_t capacity = trail.capacity();
  for (int k = 1; k <= 10; ++k) {
    trail.update(status(0.12, 0.26, true, k), k, 0.0, k);
    trail.update(status(0.12, 0.26, false, k), k + 0.5, 0.0, k + 0.5);
  }
  EXPECT_EQ(trail.capacity(), capacity);
  ASSERT_EQ(trail.size(), 4u);
  EXPECT_EQ(trail.total(), 10u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(trail.at(i).x_m, 7.0 + i);  // the last four, oldest first
  // Several rises between two looks count by the counter; one sphere for them.
  EXPECT_TRUE(trail.update(status(0.12, 0.26, false, 13), 20.0, 0.0, 20.0));
  EXPECT_EQ(trail.total(), 13u);
  EXPECT_EQ(trail.at(3).x_m, 20.0);
  // A new estimator (count back to 0) is a restart, not an event; its first rise is.
  EXPECT_FALSE(trail.update(status(0.26, 0.26, false, 0), 21.0, 0.0, 21.0));
  EXPECT_TRUE(trail.update(status(0.12, 0.26, true, 1), 22.0, 0.0, 22.0));
  EXPECT_EQ(trail.total(), 14u);

  visualization_msgs::MarkerArray array;
  kc::buildFrictionMarkers(status(0.12, 0.26, true, 1), trail, kc::FrictionMarkerOptions{}, ros::Time(0, 0), array);
  ASSERT_EQ(array.markers.size(), 2u);
  EXPECT_EQ(array.markers[0].ns, "friction");
  EXPECT_EQ(array.markers[1].ns, "slip_events");
  EXPECT_EQ(array.markers[1].points.size(), 4u);
  EXPECT_EQ(array.markers[1].points.back().x, 22.0);
}

TEST(FrictionMarkers, BadOptionsNameTheirField) {
  EXPECT_EQ(kc::SlipEventTrail::validate(1), "");
  EXPECT_EQ(kc::SlipEventTrail::validate(0), "slip_event_capacity: must be >= 1");
  kc::FrictionMarkerOptions o;
  EXPECT_EQ(kc::validateFrictionMarkerOptions(o), "");
  o.text_height_m = 0.0;
  EXPECT_EQ(kc::validateFrictionMarkerOptions(o, "friction_"), "friction_text_height_m: must be > 0 (got 0)");
  o = kc::FrictionMarkerOptions{};
  o.path_frame_id.clear();
  EXPECT_EQ(kc::validateFrictionMarkerOptions(o), "path_frame: must not be empty");
  o = kc::FrictionMarkerOptions{};
  o.event_diameter_m = NAN;
  EXPECT_EQ(kc::validateFrictionMarkerOptions(o), "event_diameter_m: must be > 0 (got nan)");
}
