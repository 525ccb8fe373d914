// The hand-off of the loop's latest results to other threads (publisher, diagnostics,
// phase-space display) without the loop ever waiting: the loop try-locks and, when a
// reader is copying, skips that cycle's copy (the next cycle writes a newer one).
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>

namespace kiwi_controller {
namespace loop {

/// One shared copy of T. T should be fixed-size (no heap members), so that the loop's copy
/// into it does not allocate.
template <typename T>
class SnapshotExchange {
 public:
  /// The loop's side: `fill(T&)` updates the shared copy unless a reader holds it; then
  /// nothing is written and false is returned. Never blocks.
  template <typename Fill>
  bool tryPublish(Fill&& fill) {
    std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
    if (!lock.owns_lock()) {
      skipped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    fill(value_);
    published_.fetch_add(1, std::memory_order_relaxed);
    return true;
  }

  /// A reader's side: a consistent copy of the latest published value (T{} before the
  /// first). Waits only for another reader's copy or the loop's write.
  void read(T& out) const {
    std::lock_guard<std::mutex> lock(mutex_);
    out = value_;
  }

  std::uint64_t published() const { return published_.load(std::memory_order_relaxed); }
  /// tryPublish calls that found a reader copying.
  std::uint64_t skipped() const { return skipped_.load(std::memory_order_relaxed); }

 private:
  mutable std::mutex mutex_;
  T value_{};
  std::atomic<std::uint64_t> published_{0}, skipped_{0};
};

}  // namespace loop
}  // namespace kiwi_controller
