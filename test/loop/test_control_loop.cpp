// ControlLoop and LoopStats on a fake clock with a deterministic work: start lateness,
// late cycles (> 250 µs), deadlines skipped in a stall, the work's parts, the transport's
// share, cmd_vel → CAN latency, the busy-wait; one short run on the real clock; and the
// loop's run allocating nothing.
#include "fake_clock.hpp"
#include "kiwi_controller/loop/control_loop.hpp"
#include "kiwi_controller/loop/snapshot_exchange.hpp"
#include "support/count_allocations.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

using namespace kiwi_controller::loop;
using kiwi_loop_test::FakeClock;

namespace {

constexpr std::int64_t kUs = 1000;
constexpr std::int64_t kMs = 1000000;

// A work that takes `duration_ns(cycle)` of the fake clock, reports `parts` and stops the
// loop after `cycles` cycles.
class ScriptedWork final : public CycleWork {
 public:
  ScriptedWork(FakeClock& clock, int cycles) : clock_(clock), cycles_(cycles) {}
  void cycle(double start_s, CycleTiming& timing) override {
    starts_s.push_back(start_s);
    const int k = done_++;
    if (parts) parts(k, start_s, timing);
    clock_.advance_ns(duration_ns ? duration_ns(k) : 20 * kUs);
    if (done_ == cycles_) running = false;
  }
  void afterCycle(std::uint64_t cycles) override { last_after_cycle = cycles; }

  std::function<std::int64_t(int)> duration_ns;
  std::function<void(int, double, CycleTiming&)> parts;
  std::vector<double> starts_s;
  std::atomic<bool> running{true};
  std::uint64_t last_after_cycle = 0;

 private:
  FakeClock& clock_;
  int cycles_;
  int done_ = 0;
};

}  // namespace

TEST(ControlLoop, OnTimeCyclesAreCountedWithTheirWork) {
  FakeClock clock;
  ControlLoop loop({1000.0, 0.0}, clock);
  ScriptedWork work(clock, 10);
  work.starts_s.reserve(16);
  loop.run(work, work.running);
  const LoopStats& s = loop.stats();
  EXPECT_EQ(s.cycles(), 10u);
  EXPECT_EQ(s.late250us(), 0u);
  EXPECT_EQ(s.skipped(), 0u);
  EXPECT_EQ(s.deadlines(), 10u);
  EXPECT_DOUBLE_EQ(s.fractionWithin250us(), 1.0);
  EXPECT_EQ(s.lateness.max_us(), 0);
  EXPECT_EQ(s.work.percentile_us(0.5), 20);
  EXPECT_EQ(s.work.max_us(), 20);
  EXPECT_EQ(work.last_after_cycle, 10u);  // afterCycle sees this cycle counted
  // One period apart, the first one period after the loop started.
  ASSERT_EQ(work.starts_s.size(), 10u);
  EXPECT_NEAR(work.starts_s[0], 1.001, 1e-12);
  for (std::size_t k = 1; k < work.starts_s.size(); ++k) EXPECT_NEAR(work.starts_s[k] - work.starts_s[k - 1], 1e-3, 1e-12);
  // Nothing was reported: no parts, no commands; the own compute is the whole work.
  EXPECT_EQ(s.poll.count(), 0u);
  EXPECT_EQ(s.cmd_latency.count(), 0u);
  EXPECT_EQ(s.own_compute.percentile_us(0.99), 20);
  EXPECT_EQ(s.transport.max_us(), 0);
}

TEST(ControlLoop, ACycleStartingMoreThan250usLateCountsAsLate) {
  FakeClock clock;
  // Sleeps 2, 4 and 6 wake up 240, 260 and 900 µs late: two late cycles, one not.
  clock.wake_latency_ns = [](int sleep) {
    return sleep == 2 ? 240 * kUs : sleep == 4 ? 260 * kUs : sleep == 6 ? 900 * kUs : 0;
  };
  ControlLoop loop({1000.0, 0.0}, clock);
  ScriptedWork work(clock, 10);
  loop.run(work, work.running);
  const LoopStats& s = loop.stats();
  EXPECT_EQ(s.cycles(), 10u);
  EXPECT_EQ(s.late250us(), 2u);
  EXPECT_EQ(s.skipped(), 0u);
  EXPECT_DOUBLE_EQ(s.lateFraction(), 0.2);
  EXPECT_DOUBLE_EQ(s.fractionWithin250us(), 0.8);
  EXPECT_EQ(s.lateness.max_us(), 900);
  EXPECT_EQ(s.lateness.percentile_us(0.7), 0);
  EXPECT_EQ(s.lateness.percentile_us(0.8), 240);
  EXPECT_EQ(s.lateness.percentile_us(0.9), 260);
  const LoopSummary summary = s.summary();
  EXPECT_EQ(summary.late_250us, 2u);
  EXPECT_EQ(summary.lateness.max_us, 900);
  EXPECT_EQ(summary.work.p50_us, 20);
}

TEST(ControlLoop, AStallSkipsDeadlinesAndTheyCountAsLate) {
  FakeClock clock;
  ControlLoop loop({1000.0, 0.0}, clock);
  ScriptedWork work(clock, 10);
  // Cycle 3's work takes 2.5 ms: the next cycle runs for the deadline it missed, 1.5 ms
  // late, and the deadline after that is skipped (no cycle for it). Cycle 6 takes 1.2 ms:
  // the next starts 0.2 ms late (not late), nothing skipped. Cycle 8 takes 4.2 ms: the
  // next starts 3.2 ms late, three deadlines skipped.
  work.duration_ns = [](int k) { return k == 3 ? 2500 * kUs : k == 6 ? 1200 * kUs : k == 8 ? 4200 * kUs : 20 * kUs; };
  loop.run(work, work.running);
  const LoopStats& s = loop.stats();
  EXPECT_EQ(s.cycles(), 10u);
  EXPECT_EQ(s.skipped(), 4u);
  EXPECT_EQ(s.deadlines(), 14u);
  EXPECT_EQ(s.late250us(), 2u);
  EXPECT_DOUBLE_EQ(s.lateFraction(), 6.0 / 14.0);  // a skipped deadline counts as late
  EXPECT_DOUBLE_EQ(s.fractionWithin250us(), 8.0 / 14.0);
  EXPECT_EQ(s.lateness.percentile_us(0.7), 0);
  EXPECT_EQ(s.lateness.percentile_us(0.8), 200);
  EXPECT_EQ(s.lateness.percentile_us(0.9), 1500);
  EXPECT_EQ(s.lateness.max_us(), 3200);
  EXPECT_EQ(s.work.max_us(), 4200);
  ASSERT_EQ(work.starts_s.size(), 10u);
  EXPECT_NEAR(work.starts_s[4] - work.starts_s[3], 2.5e-3, 1e-9);  // right after the stall
  EXPECT_NEAR(work.starts_s[5] - work.starts_s[3], 3e-3, 1e-9);    // back on the grid
  EXPECT_NEAR(work.starts_s[7] - work.starts_s[6], 1.2e-3, 1e-9);
  EXPECT_NEAR(work.starts_s[8] - work.starts_s[6], 2e-3, 1e-9);
  EXPECT_NEAR(work.starts_s[9] - work.starts_s[8], 4.2e-3, 1e-9);
}

TEST(ControlLoop, TheWorksPartsTransportAndCommandLatencyAreRecorded) {
  FakeClock clock;
  ControlLoop loop({1000.0, 0.0}, clock);
  ScriptedWork work(clock, 4);
  work.duration_ns = [](int) { return 30 * kUs; };
  work.parts = [](int k, double start_s, CycleTiming& t) {
    t.poll_s = 6e-6;
    t.compute_s = 4e-6;
    t.send_s = 15e-6;
    t.transport_s = 17e-6;  // of poll + send: the master itself took 6 + 15 − 17 = 4 µs
    if (k == 1 || k == 3) t.command_receipt_s = start_s - 400e-6;  // new commands in cycles 1 and 3
  };
  loop.run(work, work.running);
  const LoopStats& s = loop.stats();
  EXPECT_EQ(s.poll.percentile_us(0.5), 6);
  EXPECT_EQ(s.compute.percentile_us(0.99), 4);
  EXPECT_EQ(s.send.max_us(), 15);
  EXPECT_EQ(s.transport.percentile_us(0.5), 17);
  EXPECT_EQ(s.master.percentile_us(0.5), 4);
  EXPECT_EQ(s.other.percentile_us(0.5), 5);  // 30 − 6 − 4 − 15: the rest of the work
  EXPECT_EQ(s.own_compute.percentile_us(0.99), 8);  // the parts' 25 µs, 17 of them in the transport
  EXPECT_EQ(s.cmd_latency.count(), 2u);
  EXPECT_EQ(s.cmd_latency.percentile_us(0.5), 430);  // receipt → the end of the cycle that wrote it
}

TEST(ControlLoop, TheBusyWaitAbsorbsAWakeUpShorterThanItself) {
  FakeClock clock;
  clock.read_step_ns = 1 * kUs;  // each look at the clock takes 1 µs: the spin ends
  // Woken 50 µs after the sleep's end (100 µs before the deadline) on even sleeps, 150 µs on odd ones.
  clock.wake_latency_ns = [](int sleep) { return sleep % 2 ? 150 * kUs : 50 * kUs; };
  ControlLoop loop({1000.0, 100e-6}, clock);
  ScriptedWork work(clock, 8);
  loop.run(work, work.running);
  const LoopStats& s = loop.stats();
  EXPECT_EQ(s.cycles(), 8u);
  // The spin ends on the deadline; the schedule's check and the start's read are the 2 µs.
  EXPECT_EQ(s.lateness.percentile_us(0.5), 2);
  EXPECT_EQ(s.lateness.max_us(), 52);  // woken 150 − 100 = 50 µs after the deadline, plus the reads
  EXPECT_EQ(s.late250us(), 0u);
}

namespace {

// Counts prepare() calls and the clock at each, and the order of prepare and cycle.
class PreparingWork final : public CycleWork {
 public:
  PreparingWork(FakeClock& clock, int cycles) : clock_(clock), cycles_(cycles) {}
  void cycle(double, CycleTiming&) override {
    order.push_back('c');
    clock_.advance_ns(20 * kUs);
    if (++done_ == cycles_) running = false;
  }
  void prepare() override {
    order.push_back('p');
    prepare_at_ns.push_back(clock_.peek_ns());
  }
  std::string order;
  std::vector<std::int64_t> prepare_at_ns;
  std::atomic<bool> running{true};

 private:
  FakeClock& clock_;
  int cycles_;
  int done_ = 0;
};

}  // namespace

TEST(ControlLoop, PrepareRunsOnceInEachBusyWaitThatHasTimeForIt) {
  FakeClock clock(0);
  clock.read_step_ns = 1 * kUs;
  // Woken on time on even sleeps; on odd ones 90 µs late, 10 µs before the deadline: too
  // little of the busy-wait left, no prepare.
  clock.wake_latency_ns = [](int sleep) { return sleep % 2 ? 90 * kUs : 0; };
  ControlLoop loop({1000.0, 100e-6}, clock);
  PreparingWork work(clock, 6);
  loop.run(work, work.running);
  EXPECT_EQ(work.order, "pccpccpcc");
  // (the loop's first cycles: prepare before cycle 1, 3, 5)
  ASSERT_EQ(work.prepare_at_ns.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    const std::int64_t deadline_ns = static_cast<std::int64_t>(2 * k + 1) * kMs;
    EXPECT_LT(work.prepare_at_ns[k], deadline_ns - 20 * kUs);  // inside the spin, 20 µs or more before it
    EXPECT_GE(work.prepare_at_ns[k], deadline_ns - 100 * kUs);
  }
  EXPECT_EQ(loop.stats().cycles(), 6u);
  EXPECT_EQ(loop.stats().late250us(), 0u);
}

TEST(ControlLoop, PrepareNeverRunsWithoutABusyWait) {
  FakeClock clock(0);
  ControlLoop loop({1000.0, 0.0}, clock);
  PreparingWork work(clock, 4);
  loop.run(work, work.running);
  EXPECT_EQ(work.order, "cccc");
}

TEST(ControlLoop, StopsAtTheGivenTimeAndCountsEveryDeadlineOnTheRealClock) {
  // The real clock, normal scheduling: counts, not timing.
  ControlLoop loop({1000.0, 0.0});
  struct Nothing final : CycleWork {
    void cycle(double, CycleTiming&) override {}
  } nothing;
  const std::atomic<bool> keep_running{true};
  const double start_s = monotonicNow_s();
  loop.run(nothing, keep_running, start_s + 0.2);
  EXPECT_NEAR(static_cast<double>(loop.stats().deadlines()), 200.0, 1.0);
  EXPECT_GE(monotonicNow_s() - start_s, 0.2);
}

TEST(ControlLoop, RunningAllocatesNothing) {
  struct Payload {
    double values[32];
    std::uint64_t cycles;
  };
  FakeClock clock;
  clock.wake_latency_ns = [](int sleep) { return sleep % 7 == 0 ? 3 * kMs : 10 * kUs; };  // stalls too
  ControlLoop loop({1000.0, 0.0}, clock);
  SnapshotExchange<Payload> exchange;
  struct PublishingWork final : CycleWork {
    PublishingWork(FakeClock& c, SnapshotExchange<Payload>& e) : clock(c), exchange(e) {}
    void cycle(double start_s, CycleTiming& t) override {
      clock.advance_ns(25 * kUs);
      t.poll_s = t.send_s = 5e-6;
      t.command_receipt_s = start_s - 1e-4;
      if (++n == 2000) running = false;
    }
    void afterCycle(std::uint64_t cycles) override {
      exchange.tryPublish([&](Payload& p) {
        for (double& v : p.values) v = static_cast<double>(cycles);
        p.cycles = cycles;
      });
    }
    FakeClock& clock;
    SnapshotExchange<Payload>& exchange;
    std::atomic<bool> running{true};
    int n = 0;
  } work(clock, exchange);
  EXPECT_EQ(kiwi_test::allocationsDuring([&] { loop.run(work, work.running); }), 0);
  EXPECT_EQ(loop.stats().cycles(), 2000u);
  EXPECT_GT(loop.stats().skipped(), 0u);
  Payload p{};
  exchange.read(p);
  EXPECT_EQ(p.cycles, 2000u);
  // The hook does count: a vector's growth is seen.
  EXPECT_GE(kiwi_test::allocationsDuring([] {
              std::vector<double> grown(100, 1.0);
              EXPECT_EQ(grown.size(), 100u);
            }),
            1);
}
