// Parameters renamed with their unit (scan_rate → scan_rate_hz, …): refuseRenamedParams
// itself, then each node of the navigation demo run as a process with an old name set. An old
// name must stop the node (exit 1) with one stderr line naming the new name; it must not be
// ignored while the default applies. A bad value under the new name is refused by that name,
// which shows the new name is the one read.
#include "kiwi_controller/ros_common/renamed_params.hpp"
#include "support/cli_run.hpp"

#include <gtest/gtest.h>
#include <ros/ros.h>

#include <algorithm>
#include <map>
#include <string>

using namespace kiwi_controller;

namespace {

int namespaces = 0;

/// A fresh namespace on the master, so cases do not see each other's parameters.
std::string freshNamespace() { return "/renamed_" + std::to_string(namespaces++); }

/// Sets `params` (name relative to ns/node → value) and runs `binary` as ns/node.
kiwi_cli_test::CliRun runNode(const std::string& binary, const std::string& ns, const std::string& node,
                              const std::map<std::string, XmlRpc::XmlRpcValue>& params) {
  for (const auto& p : params) ros::param::set(ns + "/" + node + "/" + p.first, p.second);
  return kiwi_cli_test::runCommand("timeout 20 " + binary + " __ns:=" + ns + " __name:=" + node);
}

/// Exit 1 and exactly one stderr line, containing `expected`.
void expectOneLine(const kiwi_cli_test::CliRun& r, const std::string& expected) {
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find(expected), std::string::npos) << "expected '" << expected << "' in\n" << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

std::string renamedLine(const std::string& ns, const std::string& old_name, const std::string& new_name) {
  return ns + "/" + old_name + ": renamed, set " + ns + "/" + new_name + " instead";
}

}  // namespace

TEST(RefuseRenamedParams, EmptyWhenNoOldNameIsSetEvenWithTheNewOnes) {
  const std::string ns = freshNamespace();
  ros::NodeHandle nh(ns);
  nh.setParam("scan_rate_hz", 10.0);
  EXPECT_EQ(refuseRenamedParams(nh, {{"scan_rate", "scan_rate_hz"}}), "");
  EXPECT_EQ(refuseRenamedParams(nh, {}), "");
}

TEST(RefuseRenamedParams, NamesEachOldNameSetAndItsReplacementOnOneLine) {
  const std::string ns = freshNamespace();
  ros::NodeHandle nh(ns);
  nh.setParam("scan_rate", 10.0);
  EXPECT_EQ(refuseRenamedParams(nh, {{"scan_rate", "scan_rate_hz"}}), renamedLine(ns, "scan_rate", "scan_rate_hz"));
  // Also when the new name is set too (the old one would still be ignored), and every one set.
  nh.setParam("scan_rate_hz", 10.0);
  nh.setParam("timeout", 1.0);
  EXPECT_EQ(refuseRenamedParams(nh, {{"scan_rate", "scan_rate_hz"}, {"horizon", "horizon_s"}, {"timeout", "timeout_s"}}),
            renamedLine(ns, "scan_rate", "scan_rate_hz") + "; " + renamedLine(ns, "timeout", "timeout_s"));
  // A child handle resolves in its own namespace (the planners' ~dwa/ and ~nd/).
  ros::NodeHandle dwa(nh, "dwa");
  dwa.setParam("horizon", 1.6);
  EXPECT_EQ(refuseRenamedParams(dwa, {{"horizon", "horizon_s"}}), renamedLine(ns + "/dwa", "horizon", "horizon_s"));
}

TEST(RenamedParams, WorldSimRefusesScanRateAndReadsScanRateHz) {
  const std::string world = std::string(KIWI_SOURCE_DIR) + "/config/demo_world.yaml";
  std::string ns = freshNamespace();
  expectOneLine(runNode(KIWI_WORLD_SIM_BIN, ns, "kiwi_world_sim", {{"world_file", world}, {"scan_rate", 10.0}}),
                "kiwi_world_sim: " + renamedLine(ns + "/kiwi_world_sim", "scan_rate", "scan_rate_hz"));
  ns = freshNamespace();
  expectOneLine(runNode(KIWI_WORLD_SIM_BIN, ns, "kiwi_world_sim", {{"world_file", world}, {"scan_rate_hz", -1.0}}),
                "~scan_rate_hz: must be > 0 (got -1)");
}

TEST(RenamedParams, PlannersRefuseTheCommonOldNamesAndReadTheNewOnes) {
  const std::map<std::string, std::string> old_to_new = {{"control_rate", "control_rate_hz"},
                                                         {"scan_max_age", "scan_max_age_s"},
                                                         {"limits_max_age", "limits_max_age_s"},
                                                         {"goal_tolerance", "goal_tolerance_m"}};
  for (const auto& planner : {std::make_pair("kiwi_dwa_planner", KIWI_DWA_PLANNER_BIN),
                              std::make_pair("kiwi_nd_navigator", KIWI_ND_NAVIGATOR_BIN)}) {
    for (const auto& names : old_to_new) {
      const std::string ns = freshNamespace();
      expectOneLine(runNode(planner.second, ns, "kiwi_planner", {{names.first, 1.0}}),
                    std::string(planner.first) + ": " + renamedLine(ns + "/kiwi_planner", names.first, names.second));
    }
    expectOneLine(runNode(planner.second, freshNamespace(), "kiwi_planner", {{"goal_tolerance_m", 0.0}}),
                  std::string(planner.first) + ": ~goal_tolerance_m: must be > 0");
  }
}

TEST(RenamedParams, DwaRefusesItsOldNamesAndReadsTheNewOnes) {
  const std::map<std::string, std::string> old_to_new = {{"horizon", "horizon_s"},
                                                         {"sim_step", "sim_step_s"},
                                                         {"robot_radius", "robot_radius_m"},
                                                         {"safety_margin", "safety_margin_m"},
                                                         {"clearance_cap", "clearance_cap_m"}};
  for (const auto& names : old_to_new) {
    const std::string ns = freshNamespace();
    expectOneLine(runNode(KIWI_DWA_PLANNER_BIN, ns, "kiwi_planner", {{"dwa/" + names.first, 0.5}}),
                  "kiwi_dwa_planner: " + renamedLine(ns + "/kiwi_planner/dwa", names.first, names.second));
  }
  expectOneLine(runNode(KIWI_DWA_PLANNER_BIN, freshNamespace(), "kiwi_planner", {{"dwa/horizon_s", 0.01}}),
                "kiwi_dwa_planner: ~dwa/horizon_s: must be >= the control period (1 / control_rate_hz)");
  expectOneLine(runNode(KIWI_DWA_PLANNER_BIN, freshNamespace(), "kiwi_planner", {{"dwa/robot_radius_m", 0.0}}),
                "kiwi_dwa_planner: ~dwa/robot_radius_m: must be > 0");
}

TEST(RenamedParams, NdRefusesAllItsOldNamesOnOneLineAndReadsTheNewOnes) {
  const std::map<std::string, std::string> old_to_new = {
      {"robot_radius", "robot_radius_m"}, {"safety_margin", "safety_margin_m"}, {"ref_distance", "ref_distance_m"},
      {"speed_cap", "speed_cap_mps"},     {"t_ramp_min", "t_ramp_min_s"},       {"t_ramp_cap", "t_ramp_cap_s"},
      {"obstacle_max_age", "obstacle_max_age_s"}, {"nav_period", "nav_period_s"}};
  std::map<std::string, XmlRpc::XmlRpcValue> all_old;
  for (const auto& names : old_to_new) all_old["nd/" + names.first] = 0.5;
  const std::string ns = freshNamespace();
  const kiwi_cli_test::CliRun r = runNode(KIWI_ND_NAVIGATOR_BIN, ns, "kiwi_planner", all_old);
  for (const auto& names : old_to_new)
    expectOneLine(r, renamedLine(ns + "/kiwi_planner/nd", names.first, names.second));
  expectOneLine(runNode(KIWI_ND_NAVIGATOR_BIN, freshNamespace(), "kiwi_planner", {{"nd/nav_period_s", 0.0}}),
                "kiwi_nd_navigator: ~nd/nav_period_s: must be > 0");
  expectOneLine(runNode(KIWI_ND_NAVIGATOR_BIN, freshNamespace(), "kiwi_planner", {{"nd/robot_radius_m", 0.0}}),
                "kiwi_nd_navigator: ~nd/robot_radius_m: must be > 0");
}

TEST(RenamedParams, DemoSummaryRefusesTimeoutAndReportPeriod) {
  for (const auto& names : {std::make_pair("timeout", "timeout_s"), std::make_pair("report_period", "report_period_s")}) {
    const std::string ns = freshNamespace();
    expectOneLine(runNode(KIWI_DEMO_SUMMARY_BIN, ns, "kiwi_demo_summary", {{names.first, 1.0}}),
                  "kiwi_demo_summary: " + renamedLine(ns + "/kiwi_demo_summary", names.first, names.second));
  }
  // With the new name it runs: a 0.2 s timeout ends it with "result timeout", exit 1 — only
  // once a pose arrives, so without one the timeout(1) wrapper's 124 shows it ran and waited.
  const kiwi_cli_test::CliRun r = kiwi_cli_test::runCommand(
      "timeout 3 " + std::string(KIWI_DEMO_SUMMARY_BIN) + " __ns:=" + freshNamespace() +
      " __name:=kiwi_demo_summary _timeout_s:=0.2 _report_period_s:=100");
  EXPECT_EQ(r.exit_code, 124) << r.out << r.err;
  EXPECT_EQ(r.err, "");
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "kiwi_renamed_params_test");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
