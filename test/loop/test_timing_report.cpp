// The timing report's JSON (the keys test/node/benchmark.sh and scripts/perf_report.sh
// read, with the values of a scripted set of cycles), its summary line, and TimedTransport.
#include "fake_clock.hpp"
#include "kiwi_controller/loop/timed_transport.hpp"
#include "kiwi_controller/loop/timing_report.hpp"
#include "support/cli_run.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace kiwi_controller;
using kiwi_cli_test::number;

namespace {

// 100 cycles of 1 ms: 97 on time, 2 late (300, 700 µs), deadlines skipped 3 in all; the
// work 20 µs (the last 60 µs) of which 12 µs in the transport; a new command in every
// tenth cycle, received 500 µs before its cycle started.
void script(loop::LoopStats& stats) {
  for (int k = 0; k < 100; ++k) {
    const double deadline = 10.0 + 1e-3 * k;
    const double start = deadline + (k == 40 ? 300e-6 : k == 80 ? 700e-6 : 0.0);
    const double end = start + (k == 99 ? 60e-6 : 20e-6);
    loop::CycleTiming t;
    t.poll_s = 5e-6;
    t.compute_s = 3e-6;
    t.send_s = 11e-6;
    t.transport_s = 12e-6;
    if (k % 10 == 0) t.command_receipt_s = start - 500e-6;
    stats.record(deadline, start, end, t, k >= 80 ? 3 : 0);
  }
}

}  // namespace

TEST(TimingReport, EveryKeyTheBenchmarkReadsWithItsValue) {
  auto stats = std::make_unique<loop::LoopStats>();
  script(*stats);
  loop::LoopRunInfo info;
  info.rate_hz = 1000.0;
  info.busy_wait_s = 100e-6;
  info.memory_locked = true;
  info.realtime.sched_fifo = true;
  info.realtime.pinned_cpu = 1;
  const std::string json = loop::timingReport(*stats, info).line();
  EXPECT_EQ(json.find('\n'), std::string::npos) << json;  // one line
  EXPECT_EQ(json.front(), '{');
  EXPECT_EQ(json.back(), '}');
  EXPECT_EQ(number(json, "control_rate_hz"), 1000.0);
  EXPECT_EQ(number(json, "cycles"), 100.0);
  EXPECT_EQ(number(json, "deadlines_skipped"), 3.0);
  EXPECT_EQ(number(json, "late_250us"), 2.0);
  EXPECT_NEAR(number(json, "fraction_within_250us"), 98.0 / 103.0, 1e-9);  // 2 late + 3 skipped of 103 (10 digits)
  EXPECT_EQ(number(json, "lateness_p50_us"), 0.0);
  EXPECT_EQ(number(json, "lateness_p99_us"), 300.0);
  EXPECT_EQ(number(json, "lateness_p999_us"), 700.0);
  EXPECT_EQ(number(json, "lateness_max_us"), 700.0);
  EXPECT_EQ(number(json, "work_p50_us"), 20.0);
  EXPECT_EQ(number(json, "work_p99_us"), 20.0);
  EXPECT_EQ(number(json, "work_max_us"), 60.0);
  EXPECT_EQ(number(json, "cmd_latency_count"), 10.0);
  EXPECT_EQ(number(json, "cmd_latency_p50_us"), 520.0);
  EXPECT_EQ(number(json, "cmd_latency_p99_us"), 520.0);
  EXPECT_EQ(number(json, "cmd_latency_max_us"), 520.0);
  EXPECT_GT(number(json, "max_rss_kB"), 100.0);
  EXPECT_NE(json.find("\"sched_fifo\": true"), std::string::npos) << json;
  EXPECT_NE(json.find("\"memory_locked\": true"), std::string::npos) << json;
  EXPECT_EQ(number(json, "loop_cpu"), 1.0);
  EXPECT_EQ(number(json, "busy_wait_us"), 100.0);
  EXPECT_EQ(number(json, "poll_p50_us"), 5.0);
  EXPECT_EQ(number(json, "poll_p99_us"), 5.0);
  EXPECT_EQ(number(json, "compute_p50_us"), 3.0);
  EXPECT_EQ(number(json, "compute_p99_us"), 3.0);
  EXPECT_EQ(number(json, "send_p50_us"), 11.0);
  EXPECT_EQ(number(json, "send_p99_us"), 11.0);
  // The transport apart from what the cycle computes itself.
  EXPECT_EQ(number(json, "transport_p50_us"), 12.0);
  EXPECT_EQ(number(json, "transport_p99_us"), 12.0);
  EXPECT_EQ(number(json, "transport_max_us"), 12.0);
  EXPECT_EQ(number(json, "master_p50_us"), 4.0);  // 5 + 11 − 12
  EXPECT_EQ(number(json, "master_p99_us"), 4.0);
  EXPECT_EQ(number(json, "other_p50_us"), 1.0);  // 20 − 5 − 3 − 11: apart from the own compute
  EXPECT_EQ(number(json, "other_p99_us"), 1.0);
  EXPECT_EQ(number(json, "other_max_us"), 41.0);  // the last cycle's 60 µs of work
  EXPECT_EQ(number(json, "own_compute_p50_us"), 7.0);  // 5 + 3 + 11 − 12: limiter and master
  EXPECT_EQ(number(json, "own_compute_p99_us"), 7.0);
  EXPECT_EQ(number(json, "own_compute_p999_us"), 7.0);
  EXPECT_EQ(number(json, "own_compute_max_us"), 7.0);
}

TEST(TimingReport, BeforeAnyCycleTheFractionIsNullAndPercentilesMinusOne) {
  auto stats = std::make_unique<loop::LoopStats>();
  const std::string json = loop::timingReport(*stats, loop::LoopRunInfo()).line();
  EXPECT_NE(json.find("\"fraction_within_250us\": null"), std::string::npos) << json;
  EXPECT_EQ(number(json, "cycles"), 0.0);
  EXPECT_EQ(number(json, "lateness_p99_us"), -1.0);
  EXPECT_EQ(number(json, "loop_cpu"), -1.0);
  EXPECT_NE(json.find("\"sched_fifo\": false"), std::string::npos) << json;
}

TEST(TimingReport, TheSummaryLineHasTheSameNumbers) {
  auto stats = std::make_unique<loop::LoopStats>();
  script(*stats);
  const std::string line = loop::timingSummary(*stats, 1000.0);
  EXPECT_EQ(line,
            "timing: rate 1000 Hz, cycles 100, start lateness p50 0 us p99 300 us p99.9 700 us max 700 us, "
            "within 250 us 95.1456 %, work p50 20 us p99 20 us max 60 us (own compute p99 7 us), "
            "cmd_vel->CAN n 10 p50 520 us p99 520 us max 520 us");
}

namespace {

// A transport whose calls take scripted time on the fake clock.
class SlowTransport final : public can::Transport {
 public:
  explicit SlowTransport(kiwi_loop_test::FakeClock& clock) : clock_(clock) {}
  can::Status send(const kiwi_can_frame_t& frame) override {
    clock_.advance_ns(7000);
    last_sent = frame;
    return can::Status::kNoBufferSpace;
  }
  can::Status receive(kiwi_can_frame_t& out, std::chrono::microseconds) override {
    clock_.advance_ns(3000);
    out = can::makeFrame(0x181, 0, 0);
    return can::Status::kOk;
  }
  int pollFd() const override { return 17; }
  std::string describe() const override { return "slow"; }
  kiwi_can_frame_t last_sent{};

 private:
  kiwi_loop_test::FakeClock& clock_;
};

}  // namespace

TEST(TimedTransport, ForwardsEverythingAndAddsUpTheTimeInside) {
  kiwi_loop_test::FakeClock clock;
  SlowTransport inner(clock);
  loop::TimedTransport timed(inner, clock);
  EXPECT_EQ(timed.describe(), "slow");
  EXPECT_EQ(timed.pollFd(), 17);
  const kiwi_can_frame_t frame = can::makeFrame(0x201, 0, 0);
  EXPECT_EQ(timed.send(frame), can::Status::kNoBufferSpace);  // the inner status, unchanged
  EXPECT_EQ(inner.last_sent.id, 0x201u);
  kiwi_can_frame_t got{};
  EXPECT_EQ(timed.receive(got, std::chrono::microseconds(0)), can::Status::kOk);
  EXPECT_EQ(got.id, 0x181u);
  clock.advance_ns(50000);  // time outside the transport is not counted
  EXPECT_NEAR(timed.takeSpent_s(), 10e-6, 1e-12);
  EXPECT_EQ(timed.takeSpent_s(), 0.0);  // taken: counted afresh
}

TEST(TimedTransport, TimesABatchAsOneCallAndForwardsEachStatus) {
  kiwi_loop_test::FakeClock clock;
  SlowTransport inner(clock);
  loop::TimedTransport timed(inner, clock);
  const kiwi_can_frame_t frames[3] = {can::makeFrame(0x201, 0, 0), can::makeFrame(0x202, 0, 0), can::makeFrame(0x80, 0, 0)};
  can::Status statuses[3] = {can::Status::kOk, can::Status::kOk, can::Status::kOk};
  // The default batch sends frame by frame through the inner transport's send().
  EXPECT_EQ(timed.sendBatch(frames, 3, statuses), 0);
  for (const can::Status status : statuses) EXPECT_EQ(status, can::Status::kNoBufferSpace);
  EXPECT_EQ(inner.last_sent.id, 0x80u);
  kiwi_can_frame_t got[4]{};
  EXPECT_EQ(timed.receiveBatch(got, 1), 1);  // capped at the capacity
  EXPECT_EQ(got[0].id, 0x181u);
  clock.advance_ns(50000);
  // Three sends (7 us each) and one receive (3 us), all inside the two timed calls.
  EXPECT_NEAR(timed.takeSpent_s(), 3 * 7e-6 + 3e-6, 1e-12);
}
