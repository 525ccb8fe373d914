// printf into a std::string, for the command-line tools' reports (allocates: not for the loop).
#pragma once

#include <cstdarg>
#include <cstdio>
#include <string>

namespace kiwi_controller {

inline std::string stringPrintf(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
inline std::string stringPrintf(const char* fmt, ...) {
  va_list args, copy;
  va_start(args, fmt);
  va_copy(copy, args);
  std::string out(static_cast<std::size_t>(std::vsnprintf(nullptr, 0, fmt, copy)), '\0');
  va_end(copy);
  std::vsnprintf(&out[0], out.size() + 1, fmt, args);
  va_end(args);
  return out;
}

}  // namespace kiwi_controller
