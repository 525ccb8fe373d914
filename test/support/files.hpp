// Files in tests: the source tree's paths and whole-file reads.
#pragma once

#include <fstream>
#include <iterator>
#include <string>

#ifndef KIWI_SOURCE_DIR
#error "KIWI_SOURCE_DIR must be defined (test/CMakeLists.txt defines it for every test)"
#endif

namespace kiwi_test {

/// `relative` (e.g. "config/ethon.yaml") inside the package's source tree.
inline std::string sourcePath(const std::string& relative) { return std::string(KIWI_SOURCE_DIR) + "/" + relative; }

/// The whole file as bytes; empty when it cannot be read.
inline std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

}  // namespace kiwi_test
