// --help and -h for every executable of the package: the usage text on stdout, exit 0.
// Checked first thing in main(), so a ROS node answers before ros::init (no master needed):
//   if (kiwi_controller::cli::printHelpIfAsked(argc, argv, kUsage)) return 0;
// A usage text starts with a line "usage: <executable> …".
#pragma once

#include <cstdio>
#include <cstring>

namespace kiwi_controller {
namespace cli {

/// True when one of argv[first…] is --help or -h.
inline bool helpAsked(int argc, char** argv, int first = 1) {
  for (int i = first; i < argc; ++i)
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) return true;
  return false;
}

/// Prints `usage` on stdout and returns true when help is asked (the caller returns 0).
inline bool printHelpIfAsked(int argc, char** argv, const char* usage, int first = 1) {
  if (!helpAsked(argc, argv, first)) return false;
  std::fputs(usage, stdout);
  return true;
}

}  // namespace cli
}  // namespace kiwi_controller
