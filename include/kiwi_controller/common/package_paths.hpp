// Where the package's files are at run time, found from the running executable so that an
// install space works wherever it is put: executables are in <prefix>/lib/kiwi_controller/,
// their data in <prefix>/share/kiwi_controller/ (the devel space links its
// share/kiwi_controller/config to the source tree's config/; top-level CMakeLists.txt).
#pragma once

#include <filesystem>
#include <string>
#include <system_error>

namespace kiwi_controller {

// The directory of the running executable (/proc/self/exe); empty if it cannot be read.
inline std::filesystem::path executableDir() {
  std::error_code error;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", error);
  return error ? std::filesystem::path() : exe.parent_path();
}

// <prefix>/share/kiwi_controller/<relative> of the prefix the running executable is in.
inline std::filesystem::path packageDataPath(const std::string& relative) {
  return executableDir().parent_path().parent_path() / "share" / "kiwi_controller" / relative;
}

}  // namespace kiwi_controller
