// Every rostest that names a fixed userspace bus (udp://GROUP:PORT in test/**/*.test[.in]) owns
// its port: catkin_make run_tests -jN runs rostests side by side, and a multicast socket bound to
// a port hears every group joined on that port on the host (IP_MULTICAST_ALL), so two tests on
// one port drive each other's amplifiers (a CI run once failed that way).
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <string>

#include "support/files.hpp"

namespace {

std::map<int, std::set<std::string>> rostestFilesByBusPort() {
  namespace fs = std::filesystem;
  const std::regex bus_url(R"(udp://[0-9]+\.[0-9]+\.[0-9]+\.[0-9]+:([0-9]+))");
  std::map<int, std::set<std::string>> files_by_port;
  const fs::path test_root = kiwi_test::sourcePath("test");
  for (const auto& entry : fs::recursive_directory_iterator(test_root)) {
    const std::string name = entry.path().filename().string();
    const bool is_rostest = name.size() > 5 && (name.rfind(".test") == name.size() - 5 ||
                                                 (name.size() > 8 && name.rfind(".test.in") == name.size() - 8));
    if (!entry.is_regular_file() || !is_rostest) continue;
    const std::string text = kiwi_test::readFile(entry.path().string());
    for (std::sregex_iterator it(text.begin(), text.end(), bus_url), end; it != end; ++it) {
      files_by_port[std::stoi((*it)[1].str())].insert(fs::relative(entry.path(), test_root).string());
    }
  }
  return files_by_port;
}

TEST(RostestBuses, EachFixedPortBelongsToOneTestFile) {
  const auto files_by_port = rostestFilesByBusPort();
  // The suite has dozens of bus-owning rostests; far fewer means the scan found nothing.
  EXPECT_GE(files_by_port.size(), 25u);
  for (const auto& [port, files] : files_by_port) {
    std::string listed;
    for (const auto& file : files) listed += " " + file;
    EXPECT_EQ(files.size(), 1u) << "udp port " << port << " is used by" << listed;
  }
}

}  // namespace
