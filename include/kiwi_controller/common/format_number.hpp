// Numbers in messages: one way to print a value a user wrote or a field holds, so every
// refusal line reads alike ("... (got 0.5)").
#pragma once

#include <cstdio>
#include <string>

namespace kiwi_controller {

/// `value` with `significant_digits` (printf %.*g: 6 = the usual short form, 17 = exact).
inline std::string formatNumber(double value, int significant_digits = 6) {
  char text[40];
  std::snprintf(text, sizeof text, "%.*g", significant_digits, value);
  return text;
}

/// " (got 0.5)": the rejected value at the end of a refusal line.
inline std::string gotValue(double value) { return " (got " + formatNumber(value) + ")"; }

}  // namespace kiwi_controller
