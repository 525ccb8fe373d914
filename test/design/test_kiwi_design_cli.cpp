// kiwi_design as a user runs it: exit codes, JSON keys and values, one-line errors.
#include "support/cli_run.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <regex>
#include <string>
#include <vector>
#include <sys/wait.h>

using namespace kiwi_cli_test;

namespace {

std::array<double, 3> triple(const std::string& json, const std::string& key) {
  const std::regex pattern("\"" + key + "\": \\[([^,]+), ([^,]+), ([^\\]]+)\\]");
  std::smatch m;
  if (!std::regex_search(json, m, pattern)) {
    ADD_FAILURE() << "no list " << key;
    return {NAN, NAN, NAN};
  }
  return {std::stod(m[1]), std::stod(m[2]), std::stod(m[3])};
}


std::string writeTemp(const std::string& name, const std::string& text) {
  const std::string path = testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

}  // namespace

TEST(KiwiDesignCli, ReservesOfEthon) {
  const CliRun r = run("reserves --config " + kEthon + " --velocity 0.5 0 0 --accel 0.2 0 0");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.err.empty());
  // 0.5 m/s along x: rim speeds (0.5, −0.25, −0.25), λ = 1 / 0.5.
  EXPECT_NEAR(number(r.out, "lambda"), 2.0, 1e-9);
  const auto speeds = triple(r.out, "wheel_speeds");
  EXPECT_NEAR(speeds[0], 0.5, 1e-9);
  EXPECT_NEAR(speeds[1], -0.25, 1e-9);
  EXPECT_NEAR(speeds[2], -0.25, 1e-9);
  const double sigma = number(r.out, "sigma");
  EXPECT_DOUBLE_EQ(sigma, std::min({number(r.out, "sigma_slip"), number(r.out, "sigma_torque"),
                                    number(r.out, "sigma_tip")}));
  EXPECT_GT(sigma, 1.0);  // 0.2 m/s² is well inside
  // Feasible: the limiter passes the request through: v + a·dt.
  const auto v = triple(r.out, "limited_velocity");
  EXPECT_NEAR(v[0], 0.5 + 0.2 * 0.01, 1e-9);
  const auto a = triple(r.out, "limited_accel");
  EXPECT_NEAR(a[0], 0.2, 1e-9);
}

TEST(KiwiDesignCli, TurningReserveOfATightTurn) {
  // 1 m/s on a 0.63 m radius needs more friction than Ethon's safe μ: λ_turn < 1, while
  // driving straight only the motors' no-load speed (6 m/s) ends it.
  const CliRun turn = run("reserves --config " + kEthon + " --velocity 1.0 0 1.6 --accel 0 0 0");
  ASSERT_EQ(turn.exit_code, 0) << turn.err;
  const double s = number(turn.out, "lambda_turn");
  EXPECT_GT(s, 0.5);
  EXPECT_LT(s, 1.0);
  EXPECT_NE(turn.out.find("\"constraint\": \"slip_"), std::string::npos);
  const CliRun straight = run("reserves --config " + kEthon + " --velocity 1.0 0 0 --accel 0 0 0");
  EXPECT_NEAR(number(straight.out, "lambda_turn"), 6.0, 1e-9);
}

TEST(KiwiDesignCli, ReservesScaleAnInfeasibleRequest) {
  const CliRun r = run("reserves --config " + kEthon + " --velocity 0 0 0 --accel 5 0 0 --dt 0.01");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const double sigma = number(r.out, "sigma");
  EXPECT_LT(sigma, 1.0);
  EXPECT_NEAR(triple(r.out, "limited_accel")[0], 5.0 * sigma, 1e-6);
  EXPECT_NEAR(triple(r.out, "limited_accel")[1], 0.0, 1e-9);
}

TEST(KiwiDesignCli, ReportOfEthon) {
  const CliRun r = run("report --config " + kEthon);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Golden numbers of config/ethon.yaml (exact polytope geometry; docs/design_tool.md).
  const double a_min = number(r.out, "accel_min");
  EXPECT_NEAR(number(r.out, "accel_min_dir_deg"), 251.1505948, 1e-6);
  EXPECT_NEAR(number(r.out, "accel_max_dir_deg"), 331.4724275, 1e-6);
  EXPECT_NEAR(number(r.out, "braking_distance"), 1.0 / (2 * a_min), 1e-6);
  EXPECT_NEAR(number(r.out, "circular_path_marginal_distance"), 6.343 * 0.30, 1e-3);
  EXPECT_NEAR(number(r.out, "travel_time_ratio_1m"), 0.893, 5e-4);
  EXPECT_NEAR(number(r.out, "psi_velocity"), 0.8059959770, 1e-8);  // a regular kiwi's φ_v is a cube
  EXPECT_NEAR(number(r.out, "psi_acceleration_slip"), 0.795375797, 1e-8);
  EXPECT_NEAR(a_min, 0.6218473937, 1e-8);
  EXPECT_NEAR(number(r.out, "accel_max"), 1.037584215, 1e-8);
  EXPECT_NEAR(number(r.out, "climb_angle_deg"), 6.037613564, 1e-7);
  const CliRun v2 = run("report --config " + kEthon + " --v0 2");
  EXPECT_NEAR(number(v2.out, "braking_distance"), 4.0 / (2 * a_min), 1e-6);
}

// config/ethon_arm.urdf's whole body at (shoulder, elbow), by hand: 37 kg at (−0.02, 0.02,
// 0.35), the 4 kg upper arm's CoM 0.15 m along the shoulder's heading at z 0.6, the 4 kg
// forearm's 0.15 m from the elbow (0.3 m out) along (cos s cos e, sin s cos e, −sin e).
std::array<double, 3> ethonArmCog(double s, double e) {
  const double ux = 0.1 + 0.15 * std::cos(s), uy = 0.15 * std::sin(s), uz = 0.6;
  const double fx = 0.1 + 0.3 * std::cos(s) + 0.15 * std::cos(s) * std::cos(e);
  const double fy = 0.3 * std::sin(s) + 0.15 * std::sin(s) * std::cos(e);
  const double fz = 0.6 - 0.15 * std::sin(e);
  return {(37 * -0.02 + 4 * ux + 4 * fx) / 45, (37 * 0.02 + 4 * uy + 4 * fy) / 45, (37 * 0.35 + 4 * uz + 4 * fz) / 45};
}

// Braking from forward drive tips over the edge wheel 1 – wheel 3 (0.866 x + 0.5 y = 0.15):
// the loads' centre moves forward by h a / g, so a = g ((0.15 − 0.5 c_y) / cos 30° − c_x) / h.
double tipBrakingByHand(const std::array<double, 3>& c) {
  return 9.81 * ((0.15 - 0.5 * c[1]) / std::cos(M_PI / 6) - c[0]) / c[2];
}

const std::string kEthonArm = std::string(KIWI_SOURCE_DIR) + "/config/ethon_arm.urdf";

TEST(KiwiDesignCli, ReportOfOneArmConfiguration) {
  const CliRun r = run("report --config " + kEthon + " --urdf " + kEthonArm +
                       " --joint shoulder_yaw_joint=0.5 --joint elbow_joint=-1.0");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NEAR(number(r.out, "shoulder_yaw_joint"), 0.5, 1e-12);
  EXPECT_NEAR(number(r.out, "elbow_joint"), -1.0, 1e-12);
  EXPECT_NEAR(number(r.out, "mass"), 45.0, 1e-9);
  const auto cog = triple(r.out, "cog");
  const auto hand = ethonArmCog(0.5, -1.0);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(cog[k], hand[k], 1e-9) << k;
  EXPECT_NEAR(number(r.out, "tip_over_braking_decel"), tipBrakingByHand(hand), 1e-8);
  // The report's figures for that robot: braking distance from 1 m/s at its accel_min.
  EXPECT_NEAR(number(r.out, "braking_distance"), 1.0 / (2 * number(r.out, "accel_min")), 1e-6);
  // At q = 0 the I_z of test/urdf_model (21.40628444).
  const CliRun zero = run("report --config " + kEthon + " --urdf " + kEthonArm + " --joint elbow_joint=0");
  ASSERT_EQ(zero.exit_code, 0) << zero.err;
  EXPECT_NEAR(number(zero.out, "inertia_z"), 21.4062844444444, 1e-8);
}

TEST(KiwiDesignCli, SweepOfTheElbowLowersTheTipOverBrakingWhenStretched) {
  const CliRun r = run("report --config " + kEthon + " --urdf " + kEthonArm + " --sweep-joint elbow_joint:-1.5:1.5:7");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // One object per configuration, in sweep order: elbow −1.5, −1, …, 1.5.
  std::vector<double> elbow, tip;
  const std::regex elbow_re("\"elbow_joint\": (-?[0-9.eE+-]+)"), tip_re("\"tip_over_braking_decel\": (-?[0-9.eE+-]+)");
  for (std::sregex_iterator it(r.out.begin(), r.out.end(), elbow_re), end; it != end; ++it) elbow.push_back(std::stod((*it)[1]));
  for (std::sregex_iterator it(r.out.begin(), r.out.end(), tip_re), end; it != end; ++it) tip.push_back(std::stod((*it)[1]));
  ASSERT_EQ(elbow.size(), 7u);
  ASSERT_EQ(tip.size(), 7u);
  for (int i = 0; i < 7; ++i) {
    SCOPED_TRACE(i);
    EXPECT_NEAR(elbow[i], -1.5 + 0.5 * i, 1e-12);
    EXPECT_NEAR(tip[i], tipBrakingByHand(ethonArmCog(0.0, elbow[i])), 1e-8);
  }
  // Stretched forward (elbow 0): 2.712 m/s²; folded up (−1.5): 2.922; hanging down (+1.5): 3.126.
  EXPECT_NEAR(tip[3], 2.711975569, 1e-8);
  EXPECT_NEAR(tip[0], 2.921612992, 1e-8);
  EXPECT_NEAR(tip[6], 3.125510759, 1e-8);
  EXPECT_LT(tip[3], tip[0] - 0.2);
  EXPECT_LT(tip[3], tip[6] - 0.4);
  // Each object carries the plain report's figures too.
  EXPECT_NE(r.out.find("\"psi_velocity\""), std::string::npos);
  EXPECT_NE(r.out.find("\"configurations\""), std::string::npos);
}

class KiwiDesignCliBad : public ::testing::TestWithParam<BadInput> {};

TEST_P(KiwiDesignCliBad, ExitTwoWithOneLine) { expectRefusedWithOneLine(GetParam()); }

INSTANTIATE_TEST_SUITE_P(
    Cases, KiwiDesignCliBad,
    ::testing::Values(
        BadInput{"MissingFile", "report --config /nonexistent/robot.yaml", "/nonexistent/robot.yaml: cannot open"},
        BadInput{"UnknownKey", "report --config " + writeTemp("unknown.yaml", "robot:\n  masss: 3\n"), "unknown.yaml: robot."},
        BadInput{"BadValue",
                 "report --config " + writeTemp("bad.yaml", [] {
                   std::ifstream in(kEthon);
                   std::string t((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
                   return std::regex_replace(t, std::regex("mass: 37.0"), "mass: -37");
                 }()),
                 "robot.mass: must be a finite number > 0 (got -37)"},
        BadInput{"MissingVelocity", "reserves --config " + kEthon + " --accel 1 0 0", "missing --velocity"},
        BadInput{"ShortVelocity", "reserves --config " + kEthon + " --velocity 1 0 --accel 1 0 0",
                 "--velocity: expected 3 values, got 2"},
        BadInput{"NotANumber", "reserves --config " + kEthon + " --velocity 1 x 0 --accel 1 0 0",
                 "--velocity: 'x' is not a finite number"},
        BadInput{"UnknownOption", "report --config " + kEthon + " --frobnicate", "unknown option --frobnicate"},
        BadInput{"UnknownCommand", "plott --config " + kEthon, "unknown command 'plott'"},
        BadInput{"JointWithoutUrdf", "report --config " + kEthon + " --joint elbow_joint=1",
                 "--joint and --sweep-joint need --urdf"},
        BadInput{"UnknownJoint", "report --config " + kEthon + " --urdf " + kEthonArm + " --joint wrist=1",
                 "--joint: unknown joint 'wrist' (the URDF's moving joints: shoulder_yaw_joint, wheel_1_joint"},
        BadInput{"JointNotANumber", "report --config " + kEthon + " --urdf " + kEthonArm + " --joint elbow_joint=x",
                 "--joint elbow_joint: 'x' is not a finite number"},
        BadInput{"ShortSweep", "report --config " + kEthon + " --urdf " + kEthonArm + " --sweep-joint elbow_joint:-1:1",
                 "--sweep-joint: expected NAME:FROM:TO:STEPS, got 'elbow_joint:-1:1'"},
        BadInput{"SweepAndJoint",
                 "report --config " + kEthon + " --urdf " + kEthonArm +
                     " --joint elbow_joint=1 --sweep-joint elbow_joint:-1:1:3",
                 "--sweep-joint: elbow_joint is also given by --joint"},
        BadInput{"MissingUrdf", "report --config " + kEthon + " --urdf /nonexistent/arm.urdf",
                 "--urdf /nonexistent/arm.urdf: cannot read"}),
    [](const ::testing::TestParamInfo<BadInput>& info) { return std::string(info.param.name); });
