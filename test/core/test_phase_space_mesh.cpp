// The triangle meshes of the phase spaces are closed, outward, and measure what the exact
// polytope measures, with and without shading subdivision.
#include "support/ethon.hpp"
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/core/phase_space_mesh.hpp"
#include "kiwi_controller/core/polytope.hpp"
#include "kiwi_controller/core/robot_model.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>

namespace kc = kiwi_controller;

namespace {

}  // namespace

class PhaseSpaceMesh : public ::testing::TestWithParam<int> {};

TEST_P(PhaseSpaceMesh, ClosedOutwardAndExact) {
  const kc::RobotModel model = kiwi_test::ethonModel();
  kc::HalfSpaceSet velocity, slip;
  kc::buildVelocitySpace(model, velocity);
  kc::AccelerationSets slip_only;
  slip_only.tip_over = slip_only.torque = false;
  kc::buildAccelerationSpace(model, kc::Twist(0.4, -0.2, 0.5), model.params.usableFriction(), slip_only, slip);
  for (const kc::HalfSpaceSet* set : {&velocity, &slip}) {
    const kc::Polytope polytope = kc::buildPolytope(*set, Eigen::Vector3d(1.0, 1.0, 0.7));
    ASSERT_TRUE(polytope.bounded);
    const kc::TriangleMesh mesh = kc::buildPhaseSpaceMesh(polytope, GetParam());
    EXPECT_TRUE(kc::meshIsClosed(mesh));
    EXPECT_NEAR(kc::meshVolume(mesh), polytope.volume, 1e-12 * polytope.volume);
    EXPECT_NEAR(kc::meshArea(mesh), polytope.surface_area, 1e-12 * polytope.surface_area);
    ASSERT_EQ(mesh.vertex_distance.size(), mesh.vertices.size());
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
      EXPECT_DOUBLE_EQ(mesh.vertex_distance[i], mesh.vertices[i].norm());
    // Outward: each triangle's normal agrees with its face's half-space normal (scaled).
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      const auto& tri = mesh.triangles[t];
      const Eigen::Vector3d n = (mesh.vertices[tri[1]] - mesh.vertices[tri[0]])
                                    .cross(mesh.vertices[tri[2]] - mesh.vertices[tri[0]]);
      const Eigen::Vector3d row = set->normal[mesh.triangle_row[t]].cwiseQuotient(Eigen::Vector3d(1.0, 1.0, 0.7));
      EXPECT_GT(n.normalized().dot(row.normalized()), 1.0 - 1e-9);
    }
    const std::size_t fan_triangles = mesh.triangles.size() / (GetParam() * GetParam());
    EXPECT_EQ(mesh.triangles.size(), fan_triangles * GetParam() * GetParam());
  }
}

INSTANTIATE_TEST_SUITE_P(Subdivisions, PhaseSpaceMesh, ::testing::Values(1, 2, 5));

TEST(PhaseSpaceMeshTipOver, PrismIsCutAlongTheAngularAxis) {
  const kc::RobotModel model = kiwi_test::ethonModel();
  kc::HalfSpaceSet tip;
  kc::AccelerationSets tip_only;
  tip_only.slip = tip_only.torque = false;
  kc::buildAccelerationSpace(model, kc::Twist::Zero(), model.params.usableFriction(), tip_only, tip);
  EXPECT_FALSE(kc::buildPolytope(tip).bounded);  // a prism along ξ (thesis Fig. 20)
  const kc::Polytope cut = kc::buildPolytope(kc::clipAngular(tip, 2.0));
  ASSERT_TRUE(cut.bounded);
  EXPECT_NEAR(kc::maxAbsAngular(cut), 2.0, 1e-12);
  // Volume = section area × height 4.
  const kc::Polygon2 section = kc::sectionAtZeroAngular(tip);
  double area = 0.0;
  for (std::size_t k = 0; k < section.vertices.size(); ++k) {
    const auto& a = section.vertices[k];
    const auto& b = section.vertices[(k + 1) % section.vertices.size()];
    area += 0.5 * (a.x() * b.y() - a.y() * b.x());
  }
  EXPECT_NEAR(kc::meshVolume(kc::buildPhaseSpaceMesh(cut, 1)), 4.0 * area, 1e-9 * area);
}

TEST(PhaseSpaceMeshExport, PlyAndStlCarryHeaderAndEveryTriangle) {
  const kc::RobotModel model = kiwi_test::ethonModel();
  kc::HalfSpaceSet velocity;
  kc::buildVelocitySpace(model, velocity);
  const kc::TriangleMesh mesh = kc::buildPhaseSpaceMesh(kc::buildPolytope(velocity), 1);
  const std::string ply = kc::meshToPly(mesh, {"coordinates SI"});
  EXPECT_EQ(ply.rfind("ply\nformat ascii 1.0\ncomment coordinates SI\n", 0), 0u);
  EXPECT_NE(ply.find("element face " + std::to_string(mesh.triangles.size())), std::string::npos);
  const std::string stl = kc::meshToStl(mesh, "velocity_space", "SI");
  std::size_t facets = 0;
  for (std::size_t at = stl.find("facet normal"); at != std::string::npos; at = stl.find("facet normal", at + 1)) ++facets;
  EXPECT_EQ(facets, mesh.triangles.size());
  EXPECT_TRUE(kc::buildPhaseSpaceMesh(kc::Polytope{}, 1).triangles.empty());
}
