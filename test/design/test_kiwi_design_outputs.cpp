// kiwi_design plot / mesh / sweep as a user runs them: the files exist and are what they
// claim (valid, non-blank PNGs; closed meshes whose volume is the report's), the sweep's
// table has the requested rows, and bad input exits 2 with one line.
#include "support/files.hpp"
#include "support/cli_run.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <vector>

using namespace kiwi_cli_test;

using kiwi_test::readFile;

namespace {

// The JSON object of `name` in the mesh command's summary.
std::string section(const std::string& json, const std::string& name) {
  const auto start = json.find("\"" + name + "\": {");
  if (start == std::string::npos) return {};
  return json.substr(start, json.find('}', start) - start);
}

struct Triangles {
  std::vector<std::array<Eigen::Vector3d, 3>> corners;
  std::vector<Eigen::Vector3d> stated_normals;  // STL only
  std::vector<std::string> header;              // PLY comments / STL solid line
};

Triangles parsePly(const std::string& path) {
  std::istringstream in(readFile(path));
  Triangles t;
  std::string line;
  int vertices = -1, faces = -1;
  std::getline(in, line);
  EXPECT_EQ(line, "ply");
  while (std::getline(in, line) && line != "end_header") {
    if (line.rfind("comment ", 0) == 0) t.header.push_back(line.substr(8));
    if (std::sscanf(line.c_str(), "element vertex %d", &vertices) == 1) continue;
    std::sscanf(line.c_str(), "element face %d", &faces);
  }
  EXPECT_GT(vertices, 3);
  EXPECT_GT(faces, 3);
  std::vector<Eigen::Vector3d> points(std::max(vertices, 0));
  for (auto& p : points) {
    double distance;
    in >> p.x() >> p.y() >> p.z() >> distance;
    EXPECT_NEAR(distance, p.norm(), 1e-12 * std::max(1.0, distance));
  }
  for (int f = 0; f < faces; ++f) {
    int count, a, b, c;
    in >> count >> a >> b >> c;
    EXPECT_EQ(count, 3);
    t.corners.push_back({points.at(a), points.at(b), points.at(c)});
  }
  EXPECT_TRUE(static_cast<bool>(in));
  return t;
}

Triangles parseStl(const std::string& path) {
  std::istringstream in(readFile(path));
  Triangles t;
  std::string line, word;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("solid ", 0), 0u);
  t.header.push_back(line);
  while (in >> word) {
    if (word == "facet") {
      Eigen::Vector3d n;
      in >> word >> n.x() >> n.y() >> n.z();
      t.stated_normals.push_back(n);
      std::array<Eigen::Vector3d, 3> corners;
      in >> word >> word;  // outer loop
      for (auto& p : corners) in >> word >> p.x() >> p.y() >> p.z();
      t.corners.push_back(corners);
    }
  }
  return t;
}

// Divergence theorem over the triangles; positive only for outward-facing triangles.
double volume(const Triangles& t) {
  double six_volume = 0.0;
  for (const auto& c : t.corners) six_volume += c[0].dot(c[1].cross(c[2]));
  return six_volume / 6.0;
}

// Closed: every edge (by its endpoints' coordinates) is used once in each direction.
bool closed(const Triangles& t) {
  std::map<std::pair<std::array<double, 3>, std::array<double, 3>>, int> edges;
  auto key = [](const Eigen::Vector3d& p) { return std::array<double, 3>{p.x(), p.y(), p.z()}; };
  for (const auto& c : t.corners)
    for (int e = 0; e < 3; ++e) ++edges[{key(c[e]), key(c[(e + 1) % 3])}];
  for (const auto& [edge, count] : edges) {
    if (count != 1) return false;
    const auto reverse = edges.find({edge.second, edge.first});
    if (reverse == edges.end() || reverse->second != 1) return false;
  }
  return !edges.empty();
}

std::string freshDir(const std::string& name) {
  const std::string dir = testing::TempDir() + name;
  std::system(("rm -rf '" + dir + "'").c_str());
  return dir;
}

}  // namespace

TEST(KiwiDesignPlot, WritesValidNonBlankPngs) {
  const std::string dir = freshDir("kiwi_design_plot");
  const CliRun r = run("plot --config " + kEthon + " --out " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* name : {"section_slip", "section_tip_over", "section_torque", "section_all",
                           "section_slip_vs_cog_height", "velocity_polar", "psi_vs_cog_height", "velocity_space_3d",
                           "acceleration_spaces_3d"}) {
    SCOPED_TRACE(name);
    const std::string path = dir + "/" + name + ".png";
    const std::string bytes = readFile(path);
    ASSERT_GT(bytes.size(), 33u) << path << " missing or truncated";
    EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    EXPECT_EQ(bytes.substr(12, 4), "IHDR");
    auto be32 = [&](int offset) {
      return (static_cast<unsigned>(static_cast<unsigned char>(bytes[offset])) << 24) |
             (static_cast<unsigned>(static_cast<unsigned char>(bytes[offset + 1])) << 16) |
             (static_cast<unsigned>(static_cast<unsigned char>(bytes[offset + 2])) << 8) |
             static_cast<unsigned>(static_cast<unsigned char>(bytes[offset + 3]));
    };
    const unsigned width = be32(16), height = be32(20);
    EXPECT_GE(width, 600u);
    EXPECT_GE(height, 550u);
    EXPECT_EQ(bytes.substr(bytes.size() - 8, 4), "IEND");
    // Not blank: many colours (anti-aliased lines, shading) and some ink.
    const CliRun stats = runCommand("/usr/bin/python3 " + std::string(KIWI_SOURCE_DIR) + "/test/support/png_stats.py " + path);
    ASSERT_EQ(stats.exit_code, 0) << stats.err;
    unsigned w = 0, h = 0, colours = 0;
    double ink = 0.0;
    ASSERT_EQ(std::sscanf(stats.out.c_str(), "%u %u %u %lf", &w, &h, &colours, &ink), 4) << stats.out;
    EXPECT_EQ(w, width);
    EXPECT_EQ(h, height);
    EXPECT_GT(colours, 200u);
    EXPECT_GT(ink, 0.03);
  }
}

TEST(KiwiDesignMesh, FilesAreClosedAndHoldTheReportsVolumes) {
  const std::string dir = freshDir("kiwi_design_mesh");
  const CliRun mesh = run("mesh --config " + kEthon + " --out " + dir);
  ASSERT_EQ(mesh.exit_code, 0) << mesh.err;
  const CliRun report = run("report --config " + kEthon);
  ASSERT_EQ(report.exit_code, 0) << report.err;
  const std::map<std::string, double> expected{
      {"velocity_space", number(report.out, "velocity_space_volume")},
      {"accel_slip", number(report.out, "slip_space_volume")},
      {"accel_tip_over", number(section(mesh.out, "accel_tip_over"), "volume")},
      {"accel_torque", number(section(mesh.out, "accel_torque"), "volume")},
      {"accel_all", number(section(mesh.out, "accel_all"), "volume")}};
  for (const auto& [name, volume_expected] : expected) {
    SCOPED_TRACE(name);
    ASSERT_GT(volume_expected, 0.0);
    const Triangles ply = parsePly(dir + "/" + name + ".ply");
    const Triangles stl = parseStl(dir + "/" + name + ".stl");
    EXPECT_TRUE(closed(ply));
    EXPECT_TRUE(closed(stl));
    EXPECT_NEAR(volume(ply), volume_expected, 1e-9 * volume_expected);
    EXPECT_NEAR(volume(stl), volume_expected, 1e-9 * volume_expected);
    for (std::size_t i = 0; i < stl.corners.size(); ++i) {
      const auto& c = stl.corners[i];
      const Eigen::Vector3d n = (c[1] - c[0]).cross(c[2] - c[0]).normalized();
      EXPECT_GT(n.dot(stl.stated_normals[i]), 1.0 - 1e-9);  // the stated normal is the outward one
      EXPECT_GT(n.dot((c[0] + c[1] + c[2]) / 3.0), 0.0);     // origin inside at rest: faces face away
    }
    bool says_coordinates = false;
    for (const auto& h : ply.header) says_coordinates |= h.find("Psi-normalised") != std::string::npos;
    EXPECT_TRUE(says_coordinates);
  }
  // The slip space and the velocity space report the volumes of the report (Ψ coordinates).
  EXPECT_NEAR(number(section(mesh.out, "accel_slip"), "volume"), number(report.out, "slip_space_volume"), 1e-9);
  // In SI the angular axis is not stretched: volume / scale.
  const std::string si_dir = freshDir("kiwi_design_mesh_si");
  ASSERT_EQ(run("mesh --config " + kEthon + " --out " + si_dir + " --units si --format ply").exit_code, 0);
  const double scale = number(report.out, "acceleration_angular_scale");
  EXPECT_NEAR(volume(parsePly(si_dir + "/accel_slip.ply")) * scale, number(report.out, "slip_space_volume"),
              1e-8 * number(report.out, "slip_space_volume"));
}

TEST(KiwiDesignSweep, RowsFollowTheRequestedValues) {
  const CliRun r = run("sweep --config " + kEthon + " --param cog.z --from 0.05 --to 0.35 --steps 7");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << "no progress bar when stderr is not a terminal: " << r.err;
  std::istringstream in(r.out);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("cog.z,psi_velocity,psi_acceleration_slip,accel_min,", 0), 0u) << header;
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::stringstream cells_in(line);
    for (std::string cell; std::getline(cells_in, cell, ',');) cells.push_back(cell);
    rows.push_back(cells);
  }
  ASSERT_EQ(rows.size(), 7u);
  const std::size_t columns = std::count(header.begin(), header.end(), ',') + 1;
  for (int i = 0; i < 7; ++i) {
    EXPECT_EQ(rows[i].size(), columns);
    EXPECT_NEAR(std::stod(rows[i][0]), 0.05 + 0.05 * i, 1e-15);
  }
  // The last row is the configured robot (h = 0.35 m): the report's golden Ψ.
  EXPECT_NEAR(std::stod(rows[6][2]), 0.795375797, 1e-8);
  // A lower CoG is more direction-independent (Thesis 3, in this range).
  for (int i = 1; i < 7; ++i) EXPECT_LT(std::stod(rows[i][2]), std::stod(rows[i - 1][2]));
}

TEST(KiwiDesignSweep, AnyNumericKey) {
  const CliRun r = run("sweep --config " + kEthon + " --param motor.voltage --from 12 --to 24 --steps 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("motor.voltage,", 0), 0u);
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 3);
}

class KiwiDesignOutputsBad : public ::testing::TestWithParam<BadInput> {};

TEST_P(KiwiDesignOutputsBad, ExitTwoWithOneLine) { expectRefusedWithOneLine(GetParam()); }

INSTANTIATE_TEST_SUITE_P(
    Cases, KiwiDesignOutputsBad,
    ::testing::Values(
        BadInput{"SweepUnknownKey", "sweep --config " + kEthon + " --param masss --from 1 --to 2 --steps 3",
                 "--param masss: not a numeric key"},
        BadInput{"SweepListKey", "sweep --config " + kEthon + " --param cog --from 1 --to 2 --steps 3", "--param cog:"},
        BadInput{"SweepBadRange", "sweep --config " + kEthon + " --param mass --from -5 --to 10 --steps 4",
                 "--param mass = -5: "},
        BadInput{"SweepOneStep", "sweep --config " + kEthon + " --param mass --from 1 --to 2 --steps 1",
                 "--steps: must be an integer"},
        BadInput{"SweepFractionalSteps", "sweep --config " + kEthon + " --param mass --from 1 --to 2 --steps 2.5",
                 "--steps: must be an integer"},
        BadInput{"SweepNotANumber", "sweep --config " + kEthon + " --param mass --from one --to 2 --steps 3",
                 "--from: 'one' is not a finite number"},
        BadInput{"SweepMissingParam", "sweep --config " + kEthon + " --from 1 --to 2 --steps 3", "missing --param"},
        BadInput{"MeshBadUnits", "mesh --config " + kEthon + " --out /tmp/x --units furlongs", "--units: expected"},
        BadInput{"MeshBadFormat", "mesh --config " + kEthon + " --out /tmp/x --format obj", "--format: expected"},
        BadInput{"MeshMissingOut", "mesh --config " + kEthon, "missing --out"},
        BadInput{"PlotUnwritableOut", "plot --config " + kEthon + " --out /proc/kiwi_plots", "cannot create"},
        BadInput{"PlotMissingConfig", "plot --config /nonexistent.yaml --out /tmp/x", "/nonexistent.yaml: cannot open"}),
    [](const ::testing::TestParamInfo<BadInput>& info) { return std::string(info.param.name); });
