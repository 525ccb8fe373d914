// SnapshotExchange: the loop's try-lock write never waits for a reader (it skips, and
// says so), readers always get one whole snapshot, never a mix of two.
#include "kiwi_controller/loop/snapshot_exchange.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

using kiwi_controller::loop::SnapshotExchange;

namespace {

// A value whose copy can be held open by the test: a reader copying it blocks in the copy.
std::atomic<bool> g_hold_copy{false};
std::atomic<bool> g_copying{false};

struct Held {
  int value = 0;
  Held() = default;
  Held(const Held& other) = default;
  Held& operator=(const Held& other) {
    g_copying = true;
    while (g_hold_copy) std::this_thread::yield();
    value = other.value;
    g_copying = false;
    return *this;
  }
};

}  // namespace

TEST(SnapshotExchange, PublishedValueIsWhatReadersGet) {
  SnapshotExchange<int> exchange;
  int out = -1;
  exchange.read(out);
  EXPECT_EQ(out, 0);  // T{} before the first publish
  EXPECT_TRUE(exchange.tryPublish([](int& v) { v = 42; }));
  exchange.read(out);
  EXPECT_EQ(out, 42);
  EXPECT_EQ(exchange.published(), 1u);
  EXPECT_EQ(exchange.skipped(), 0u);
}

TEST(SnapshotExchange, TheWriterSkipsInsteadOfWaitingWhileAReaderCopies) {
  SnapshotExchange<Held> exchange;
  ASSERT_TRUE(exchange.tryPublish([](Held& h) { h.value = 1; }));
  g_hold_copy = true;
  Held out;
  std::thread reader([&] { exchange.read(out); });
  while (!g_copying) std::this_thread::yield();  // the reader is inside its copy, holding the lock
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(exchange.tryPublish([](Held& h) { h.value = 2; }));
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(100));  // returned at once
  EXPECT_EQ(exchange.skipped(), 1u);
  g_hold_copy = false;
  reader.join();
  EXPECT_EQ(out.value, 1);  // the reader got the value from before the skipped write
  EXPECT_TRUE(exchange.tryPublish([](Held& h) { h.value = 3; }));
  exchange.read(out);
  EXPECT_EQ(out.value, 3);
  EXPECT_EQ(exchange.published(), 2u);
}

TEST(SnapshotExchange, ReadersNeverSeeAHalfWrittenSnapshot) {
  struct Wide {
    std::uint64_t words[256];
  };
  SnapshotExchange<Wide> exchange;
  std::atomic<bool> done{false};
  std::atomic<long> torn{0}, reads{0};
  auto readLoop = [&] {
    Wide w;
    while (!done) {
      exchange.read(w);
      for (std::uint64_t x : w.words)
        if (x != w.words[0]) {
          ++torn;
          break;
        }
      ++reads;
    }
  };
  std::thread a(readLoop), b(readLoop);
  const std::uint64_t attempts = 200000;
  for (std::uint64_t i = 1; i <= attempts; ++i)
    exchange.tryPublish([i](Wide& w) {
      for (std::uint64_t& x : w.words) x = i;
    });
  done = true;
  a.join();
  b.join();
  EXPECT_EQ(torn.load(), 0);
  EXPECT_GT(reads.load(), 0);
  EXPECT_EQ(exchange.published() + exchange.skipped(), attempts);  // every write either done or skipped
  EXPECT_GT(exchange.published(), 0u);
}
