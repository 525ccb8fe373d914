// Waiting on a condition in tests, with a wall-clock limit: a condition instead of a
// sleep, and wall time so it also works while /clock (sim time) stands still.
#pragma once

#include <chrono>
#include <functional>
#include <thread>

namespace kiwi_test {

/// Polls `done` every 5 ms until it holds or `wall_timeout_s` passed; returns its last value.
inline bool waitFor(double wall_timeout_s, const std::function<bool()>& done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(wall_timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return done();
}

}  // namespace kiwi_test
