// kiwi_loop_floor as a user runs it: bad arguments refused with one line and exit 2; a short
// run at 1 kHz prints its JSON with the deadlines that passed and the calibrated work.
#include "support/cli_run.hpp"

using namespace kiwi_cli_test;

namespace {

CliRun runFloor(const std::string& args) { return runCommand(std::string(KIWI_LOOP_FLOOR_BIN) + " " + args); }

}  // namespace

TEST(LoopFloor, BadArgumentsAreRefusedWithOneLine) {
  expectRefusedWithOneLine(runFloor("fast"), "RATE_HZ must be a number in [1, 10000], got 'fast'");
  expectRefusedWithOneLine(runFloor("1000 0"), "SECONDS must be a number in [0.1, 3600], got '0'");
  expectRefusedWithOneLine(runFloor("1000 1 100"), "RT_PRIORITY must be a number in [0, 99], got '100'");
  expectRefusedWithOneLine(runFloor("1000 1 0 950 100"), "BUSY_WAIT_US + WORK_US must be less than one period");
  expectRefusedWithOneLine(runFloor("1000 1 0 0 15 7"), "at most 5 arguments, got '7'");
}

TEST(LoopFloor, ShortRunReportsEveryDeadlineAndTheFixedWork) {
  // Normal scheduling (priority 0) and no busy-wait: the test asserts counts, not timing.
  const CliRun r = runFloor("1000 0.5 0 0 20");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NEAR(number(r.out, "deadlines"), 500.0, 1.0);  // 0.5 s at 1 kHz: every one counted, run or skipped
  EXPECT_EQ(number(r.out, "rate_hz"), 1000.0);
  EXPECT_EQ(number(r.out, "work_us"), 20.0);
  // A skipped deadline counts as late: the on-time fraction is at most the share of
  // deadlines a cycle started for.
  const double deadlines = number(r.out, "deadlines"), skipped = number(r.out, "skipped");
  EXPECT_LE(skipped, deadlines);
  EXPECT_LE(number(r.out, "fraction_within_250us"), (deadlines - skipped) / deadlines + 1e-6);
  EXPECT_GE(number(r.out, "work_p50_us"), 1.0);  // the calibrated arithmetic really runs
  EXPECT_LE(number(r.out, "work_p50_us"), number(r.out, "work_p99_us"));
  EXPECT_NE(r.out.find("\"sched_fifo\": false"), std::string::npos) << r.out;
}
