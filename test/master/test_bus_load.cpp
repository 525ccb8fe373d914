// Bus load of the master's configurations (master/bus_load.hpp): the frame lengths of CAN
// 2.0A, the count for today's mapping, the refusal line and the highest rate.
#include "kiwi_controller/master/bus_load.hpp"
#include "kiwi_controller/master/can_master.hpp"
#include "kiwi_controller/can/wire_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

using namespace kiwi_controller::master;

TEST(BusLoad, ClassicFrameBitsWithAndWithoutStuffing) {
  EXPECT_EQ(classicFrameBits(0, false), 47);
  EXPECT_EQ(classicFrameBits(8, false), 111);
  EXPECT_EQ(classicFrameBits(0, true), 55);   // + ⌊33/4⌋ = 8
  EXPECT_EQ(classicFrameBits(7, true), 125);  // 103 + ⌊89/4⌋ = 22
  EXPECT_EQ(classicFrameBits(8, true), 135);  // 111 + ⌊97/4⌋ = 24
  EXPECT_EQ(classicFrameBits(12, true), 135) << "a classical frame carries at most 8 bytes";
}

TEST(BusLoad, TodaysMappingAt1kHzDoesNotFitOneMegabit) {
  BusTrafficConfig c;
  c.control_rate_hz = 1000.0;
  c.force_budget = false;
  c.heartbeat_period_s = 0.0;
  const BusLoad load = computeBusLoad(c, 1e6, 0.8);
  // 3 RPDO1 (7 B), SYNC, 3 TPDO1 and 3 TPDO2 (8 B): 1022 bits, 1240 with worst-case stuffing.
  EXPECT_DOUBLE_EQ(load.bits_per_cycle_nominal, 1022.0);
  EXPECT_DOUBLE_EQ(load.bits_per_cycle_worst, 1240.0);
  EXPECT_NEAR(load.load_nominal, 1.022, 1e-12);
  EXPECT_NEAR(load.load_worst, 1.240, 1e-12);
  EXPECT_DOUBLE_EQ(load.frames_per_s, 10000.0);
  EXPECT_DOUBLE_EQ(load.max_control_rate_hz, 645.0);  // ⌊800000 / 1240⌋
  EXPECT_NEAR(computeBusLoad(c, 500e3, 0.8).load_worst, 2.48, 1e-12);
}

TEST(BusLoad, HeartbeatsAndForceBudgetAddTheirFrames) {
  BusTrafficConfig c;  // 100 Hz, force budget, 100 ms heartbeats
  const BusLoad load = computeBusLoad(c, 1e6, 0.8);
  EXPECT_DOUBLE_EQ(load.bits_per_cycle_worst, 1240.0 + 3 * classicFrameBits(6, true));
  const double heartbeat_bits_per_s = 30.0 * classicFrameBits(1, true);
  EXPECT_DOUBLE_EQ(load.bits_per_s_worst, 100.0 * load.bits_per_cycle_worst + heartbeat_bits_per_s);
  EXPECT_DOUBLE_EQ(load.frames_per_s, 100.0 * 13 + 30.0);
  EXPECT_DOUBLE_EQ(load.max_control_rate_hz, std::floor((800000.0 - heartbeat_bits_per_s) / load.bits_per_cycle_worst));
}

TEST(BusLoad, StatusDividerAndStandardProfile) {
  BusTrafficConfig c;
  c.force_budget = false;
  c.heartbeat_period_s = 0.0;
  c.status_pdo_sync_divider = 10;
  EXPECT_DOUBLE_EQ(computeBusLoad(c, 1e6, 0.8).bits_per_cycle_worst, 3 * 125 + 55 + 3 * 135 + 0.3 * 135);
  c.status_pdo_sync_divider = 1;
  c.profile = DriveProfile::kCia402;  // RPDO 6 B; TPDO1 6 B; TPDO2 4 B
  EXPECT_DOUBLE_EQ(computeBusLoad(c, 1e6, 0.8).bits_per_cycle_worst,
                   3 * classicFrameBits(6, true) + 55 + 3 * classicFrameBits(6, true) + 3 * classicFrameBits(4, true));
  DriveProfile p = DriveProfile::kKiwi;
  EXPECT_TRUE(parseDriveProfile("cia402", p));
  EXPECT_EQ(p, DriveProfile::kCia402);
  EXPECT_FALSE(parseDriveProfile("CiA402", p));
}

TEST(BusLoad, RefusalNamesRateBitrateAndLoad) {
  BusTrafficConfig c;
  c.control_rate_hz = 1000.0;
  c.force_budget = false;
  c.heartbeat_period_s = 0.0;
  EXPECT_EQ(checkBusLoad(c, 1e6, 0.8),
            "control_rate_hz 1000 Hz on a 1000 kbit/s bus: worst-case load 124.0 % exceeds can_bus_load_limit "
            "80.0 % (at most 645 Hz fit, kiwi profile)");
  c.control_rate_hz = 645.0;
  EXPECT_EQ(checkBusLoad(c, 1e6, 0.8), "");
  c.control_rate_hz = 646.0;
  EXPECT_NE(checkBusLoad(c, 1e6, 0.8), "");
  EXPECT_EQ(checkBusLoad(c, 0.0, 0.8), "") << "bitrate 0: not checked";
  EXPECT_EQ(describeBusLoad(c, 0.0, 0.8).find("not checked") != std::string::npos, true);
}

TEST(BusLoad, DocumentedTableIsTheToolsOutput) {
  std::ifstream in(std::string(KIWI_SOURCE_DIR) + "/docs/can_protocol.md");
  ASSERT_TRUE(in.good());
  std::stringstream all;
  all << in.rdbuf();
  const std::string text = all.str(), begin = "<!-- bus-load-table:begin -->\n", end = "<!-- bus-load-table:end -->";
  const std::size_t b = text.find(begin), e = text.find(end);
  ASSERT_NE(b, std::string::npos);
  ASSERT_NE(e, std::string::npos);
  EXPECT_EQ(text.substr(b + begin.size(), e - b - begin.size()), busLoadTableMarkdown(0.8))
      << "regenerate the table with kiwi_bus_load --table";
}

// The node's default (TPDO2 on every 10th SYNC, MasterConfig::tpdo2_sync_divider) by hand:
// frame bits with worst-case stuffing 6 B = 115, 4 B = 95, 7 B = 125, 8 B = 135, SYNC 55,
// heartbeat 65; 30 heartbeats a second; 80 % of 1 Mbit/s.
TEST(BusLoad, TheDefaultTpdo2DividerByHandInBothProfiles) {
  BusTrafficConfig c;  // force budget, 100 ms heartbeats
  c.status_pdo_sync_divider = 10;
  c.profile = DriveProfile::kCia402;
  // 3 RPDO1 + 3 RPDO2 (6 B) + SYNC + 3 TPDO1 (6 B) + 3/10 TPDO2 (4 B)
  BusLoad load = computeBusLoad(c, 1e6, 0.8);
  EXPECT_DOUBLE_EQ(load.bits_per_cycle_worst, 3 * 115 + 3 * 115 + 55 + 3 * 115 + 0.3 * 95);  // 1118.5
  EXPECT_DOUBLE_EQ(load.max_control_rate_hz, 713.0);  // ⌊(800000 − 30 · 65) / 1118.5⌋ = ⌊713.5⌋
  EXPECT_DOUBLE_EQ(load.frames_per_s, 100.0 * (3 + 3 + 1 + 3 + 0.3) + 30.0);
  c.profile = DriveProfile::kKiwi;
  load = computeBusLoad(c, 1e6, 0.8);
  EXPECT_DOUBLE_EQ(load.bits_per_cycle_worst, 3 * 125 + 3 * 115 + 55 + 3 * 135 + 0.3 * 135);  // 1220.5
  EXPECT_DOUBLE_EQ(load.max_control_rate_hz, 653.0);  // ⌊798050 / 1220.5⌋ = ⌊653.9⌋; 503 at divider 1
  c.control_rate_hz = 500.0;  // 61.2 % instead of 79.4 % on every SYNC
  EXPECT_NEAR(computeBusLoad(c, 1e6, 0.8).load_worst, (500.0 * 1220.5 + 1950.0) / 1e6, 1e-12);
  c.status_pdo_sync_divider = 1;
  EXPECT_NEAR(computeBusLoad(c, 1e6, 0.8).load_worst, (500.0 * 1585.0 + 1950.0) / 1e6, 1e-12);
  EXPECT_EQ(MasterConfig().tpdo2_sync_divider, 10);
}

// CAN FD (planning only): 33 nominal-rate bits + (33 + 8n + ⌊(4 + 8n)/4⌋) data-phase bits
// worst case, at 4 × the bitrate; the default configuration then fits 1 kHz at 1 Mbit/s.
TEST(BusLoad, CanFdFrameLengthAndTheDefaultAt1MbitWithA4MbitDataPhase) {
  EXPECT_DOUBLE_EQ(fdFrameBits(8, 4.0, true), 33 + (33 + 64 + 17) / 4.0);  // 61.5
  EXPECT_DOUBLE_EQ(fdFrameBits(0, 4.0, true), 33 + (33 + 1) / 4.0);       // 41.5
  EXPECT_DOUBLE_EQ(fdFrameBits(8, 4.0, false), 29 + (33 + 64) / 4.0);     // 53.25
  EXPECT_DOUBLE_EQ(fdFrameBits(8, 1.0, true), 33 + 33 + 64 + 17);         // 147 > classical 135
  BusTrafficConfig c;  // kiwi, force budget
  c.status_pdo_sync_divider = 10;
  c.fd_data_ratio = 4.0;
  const BusLoad load = computeBusLoad(c, 1e6, 0.8);
  // 3 RPDO1 (7 B) 59 + 3 RPDO3 (6 B) 56.5 + SYNC 41.5 + 3 TPDO1 61.5 + 0.3 TPDO2 61.5
  EXPECT_DOUBLE_EQ(load.bits_per_cycle_worst, 3 * 59.0 + 3 * 56.5 + 41.5 + 3 * 61.5 + 0.3 * 61.5);  // 590.95
  EXPECT_DOUBLE_EQ(load.max_control_rate_hz, 1351.0);  // ⌊(800000 − 30 · 44) / 590.95⌋
  c.control_rate_hz = 1000.0;
  EXPECT_EQ(checkBusLoad(c, 1e6, 0.8), "");
}

// The planning figure and the wire model that times FD frames on the buses
// (can::fdFrameBits) split the bits differently (the CRC delimiter, one stuff bit) but agree
// with worst-case stuffing: 33 nominal + 34 + 10n data-phase bits for the FD lengths up to 16.
TEST(BusLoad, CanFdPlanningFigureAgreesWithTheWireModel) {
  for (int n : {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16}) {
    const kiwi_controller::can::FrameBits bits = kiwi_controller::can::fdFrameBits(n, false, true, true);
    EXPECT_EQ(bits.nominal, 33) << n;
    EXPECT_EQ(bits.data, 34 + 10 * n) << n;
    for (double ratio : {1.0, 4.0, 8.0})
      EXPECT_DOUBLE_EQ(fdFrameBits(n, ratio, true), 33 + (34 + 10 * n) / ratio) << n << " at " << ratio;
  }
}
