// kiwi_design as a user runs it: exit codes, JSON keys and values, one-line errors.
#include "support/cli_run.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <regex>
#include <string>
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
        BadInput{"UnknownCommand", "plott --config " + kEthon, "unknown command 'plott'"}),
    [](const ::testing::TestParamInfo<BadInput>& info) { return std::string(info.param.name); });
