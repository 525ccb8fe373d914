// CanMaster over SocketCAN (KIWI_CAN_TEST_IFACE, default vcan0) to three firmware
// amplifiers on their own CAN socket, in real time at 1 kHz (sim::RealtimeAmplifierBank). ROS-free; run by
// test/can/run_socketcan_test.sh on the host's vcan0 or inside the qemu VM (it prints which).
#include "kiwi_controller/master/can_master.hpp"
#include "kiwi_controller/loop/loop_timing.hpp"
#include "kiwi_controller/sim/amplifier_bank.hpp"
#include "support/amplifier_rig.hpp"

#include <gtest/gtest.h>

#include <cstdlib>

using namespace kiwi_controller;
using namespace kiwi_controller::master;

namespace {
std::string interfaceName() {
  const char* env = std::getenv("KIWI_CAN_TEST_IFACE");
  return env ? env : "vcan0";
}
}  // namespace

TEST(MasterOverSocketCan, EnablesDrivesTracksReferencesAndRecoversFromAFault) {
  const std::string iface = interfaceName();
  std::string error;
  auto master_end = can::openTransport(iface, &error);
  ASSERT_TRUE(master_end) << iface << ": " << error;
  auto amps_end = can::openTransport(iface, &error);
  ASSERT_TRUE(amps_end) << iface << ": " << error;
  std::printf("master over SocketCAN: %s\n", master_end->describe().c_str());
  auto amps = sim::RealtimeAmplifierBank::start(sim::firmwareReferenceBank(3), std::move(amps_end), &error);
  ASSERT_TRUE(amps) << error;
  CanMaster master(kiwi_test::rigMasterConfig(), *master_end);
  PeriodicSchedule schedule(0.001);
  double refs[3] = {0, 0, 0};
  auto runFor = [&](double seconds, const std::function<bool()>& done) {
    const double end = monotonicNow_s() + seconds;
    while (monotonicNow_s() < end) {
      const double t = schedule.waitNext();
      master.poll(t);
      master.sendCycle(t, refs);
      if (done && done()) return true;
    }
    return false;
  };
  // The amplifiers' own clock: it counts their control periods, and falls behind the wall
  // clock by the periods a loaded machine (the VM is emulated) made their thread skip.
  auto amplifierTime_s = [&] {
    std::int64_t ns = 0;
    amps->with([&](sim::AmplifierBank& a) { ns = a.timeNs(); });
    return 1e-9 * static_cast<double>(ns);
  };
  const double start = monotonicNow_s();
  ASSERT_TRUE(runFor(2.0, [&] { return master.allOperational(); }));
  std::printf("operational after %.1f ms\n", (monotonicNow_s() - start) * 1e3);
  refs[0] = 0.5;
  refs[1] = -0.25;
  // 0.5 s of the amplifiers' time for the velocity loops to settle.
  const double settle_from_s = amplifierTime_s(), settle_wall_s = monotonicNow_s();
  ASSERT_TRUE(runFor(10.0, [&] { return amplifierTime_s() - settle_from_s >= 0.5; }));
  std::printf("0.5 s of amplifier time in %.3f s of wall time\n", monotonicNow_s() - settle_wall_s);
  EXPECT_EQ(master.wheel(0).target_mrad_s_sent, 200000);
  EXPECT_NEAR(master.wheel(0).rim_speed_mps, 0.5, 0.01);
  EXPECT_NEAR(master.wheel(1).rim_speed_mps, -0.25, 0.01);
  EXPECT_EQ(master.rxCounters().ignored(), 0u);
  // Over-current on amplifier 2 → EMCY → fault; cause gone → fault reset → operational.
  amps->with([](sim::AmplifierBank& a) { a.overrideCurrentSensor(1, 10.0f); });
  ASSERT_TRUE(runFor(0.5, [&] { return master.anyFault(); }));
  EXPECT_EQ(master.wheel(1).last_emcy_code, KIWI_CO_EMCY_OVERCURRENT);
  EXPECT_TRUE(master.wheel(1).faults & kFaultEmcy);
  amps->with([](sim::AmplifierBank& a) { a.releaseCurrentSensor(1); });
  ASSERT_TRUE(runFor(2.0, [&] { return master.allOperational(); }));
  EXPECT_EQ(master.wheel(1).last_emcy_code, KIWI_CO_EMCY_NO_ERROR);
  EXPECT_GE(master.wheel(1).fault_resets_sent, 1u);
}
