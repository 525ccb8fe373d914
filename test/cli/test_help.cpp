// Every executable the package builds, each kiwi_design subcommand and each script answers
// --help and -h as a new user tries them: exit 0 and a usage on stdout whose line
// "usage: …" (any case) names it. KIWI_HELP_EXECUTABLES ('|'-separated $<TARGET_FILE:…> of
// every executable target in the default build) and KIWI_SOURCE_DIR come from CMake.
#include "support/cli_run.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <sstream>
#include <string>
#include <vector>

using namespace kiwi_cli_test;

namespace {

std::vector<std::string> split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::stringstream in(text);
  std::string part;
  while (std::getline(in, part, separator))
    if (!part.empty()) parts.push_back(part);
  return parts;
}

std::string baseName(const std::string& path) { return path.substr(path.find_last_of('/') + 1); }

/// The first line of `out` that starts with "usage:" in any case, or "".
std::string usageLine(const std::string& out) {
  for (const std::string& line : split(out, '\n')) {
    std::string head = line.substr(0, 6);
    std::transform(head.begin(), head.end(), head.begin(), [](unsigned char c) { return std::tolower(c); });
    if (head == "usage:") return line;
  }
  return "";
}

/// `command --help` and `command -h`: exit 0, a usage line on stdout that contains `name`.
/// No ROS master is reachable and a hang is cut at 30 s, so a node that ignored --help
/// and went on to ros::init fails instead of waiting.
void expectHelp(const std::string& command, const std::string& name) {
  for (const char* flag : {"--help", "-h"}) {
    SCOPED_TRACE(command + " " + flag);
    const CliRun r = runCommand("env ROS_MASTER_URI=http://127.0.0.1:9 timeout 30 " + command + " " + flag);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const std::string line = usageLine(r.out);
    EXPECT_FALSE(line.empty()) << "no line starting with \"usage:\" on stdout:\n" << r.out;
    EXPECT_NE(line.find(name), std::string::npos) << line;
  }
}

const std::vector<std::string> kExecutables = split(KIWI_HELP_EXECUTABLES, '|');

}  // namespace

TEST(Help, TheListHoldsTheUserFacingExecutables) {
  std::vector<std::string> names;
  for (const std::string& path : kExecutables) names.push_back(baseName(path));
  for (const char* expected : {"kiwi_design", "kiwi_controller_node", "kiwi_sim", "kiwi_slip_test",
                               "kiwi_planner_bench", "kiwi_loop_floor", "kiwi_amplifier_stack",
                               "kiwi_world_sim", "kiwi_dwa_planner", "kiwi_demo_summary"})
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
}

TEST(Help, EveryExecutable) {
  for (const std::string& path : kExecutables) expectHelp(path, baseName(path));
}

TEST(Help, EveryKiwiDesignSubcommand) {
  const std::string bin = KIWI_DESIGN_BIN;
  const std::vector<std::string> commands = {"reserves", "report", "plot", "mesh", "sweep"};
  for (const std::string& command : commands) expectHelp(bin + " " + command, "kiwi_design " + command);
  // The tool's own help names every subcommand.
  const CliRun r = runCommand(bin + " --help");
  for (const std::string& command : commands)
    EXPECT_NE(r.out.find("kiwi_design " + command), std::string::npos) << command << "\n" << r.out;
}

TEST(Help, EveryScript) {
  for (const char* script : {"scripts/demo.sh", "scripts/bench.sh", "scripts/perf_report.sh", "scripts/record_bags.sh",
                             "scripts/fuzz.sh", "scripts/make_images.sh", "scripts/setup.sh", "scripts/test.sh",
                             "scripts/lint.sh", "scripts/install_test.sh", "scripts/demo_runs.sh", "scripts/soak_report.sh",
                             "scripts/planner_bench_report.sh",
                             "test/node/benchmark.sh"})
    expectHelp("bash " + std::string(KIWI_SOURCE_DIR) + "/" + script, baseName(script));
}
