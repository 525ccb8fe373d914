// Running a tool as a user does, for the CLI tests: the process's exit code, stdout and
// stderr, and the JSON numbers it printed. KIWI_DESIGN_BIN and KIWI_SOURCE_DIR come from CMake
// (the kiwi_design helpers need them; runCommand and number do not).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <regex>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace kiwi_cli_test {

struct CliRun {
  int exit_code = -1;
  std::string out, err;
};

inline CliRun runCommand(const std::string& command_line) {
  // One file per test process: the CLI and outputs tests may run at the same time.
  const std::string err_file = testing::TempDir() + "kiwi_cli_stderr_" + std::to_string(getpid()) + ".txt";
  const std::string command = command_line + " 2>" + err_file;
  CliRun r;
  FILE* pipe = popen(command.c_str(), "r");
  std::array<char, 4096> buffer{};
  std::size_t n;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) r.out.append(buffer.data(), n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream err(err_file);
  r.err.assign(std::istreambuf_iterator<char>(err), std::istreambuf_iterator<char>());
  return r;
}

#ifdef KIWI_DESIGN_BIN
/// kiwi_design with these arguments.
inline CliRun run(const std::string& args) { return runCommand(std::string(KIWI_DESIGN_BIN) + " " + args); }
#endif

/// The number printed for "key" (null = unbounded → infinity).
inline double number(const std::string& json, const std::string& key) {
  const std::regex pattern("\"" + key + "\": (-?[0-9.eE+-]+|null)");
  std::smatch m;
  if (!std::regex_search(json, m, pattern)) {
    ADD_FAILURE() << "no key " << key << " in\n" << json;
    return NAN;
  }
  return m[1] == "null" ? INFINITY : std::stod(m[1]);
}

/// A bad invocation: exit code 2, nothing on stdout, exactly one stderr line containing `expected`.
struct BadInput {
  const char* name;
  std::string args;
  std::string expected;
};

inline void expectRefusedWithOneLine(const CliRun& r, const std::string& expected) {
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_NE(r.err.find(expected), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

#if defined(KIWI_DESIGN_BIN) && defined(KIWI_SOURCE_DIR)
inline const std::string kEthon = std::string(KIWI_SOURCE_DIR) + "/config/ethon.yaml";

inline void expectRefusedWithOneLine(const BadInput& bad) { expectRefusedWithOneLine(run(bad.args), bad.expected); }
#endif

}  // namespace kiwi_cli_test
