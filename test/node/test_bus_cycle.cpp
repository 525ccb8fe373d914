// The control cycle as a bus endpoint with the bitrate model sees it (test/node/
// tpdo_divider_bitrate.test; docs/can_protocol.md, "Bus load"): launch/simulated_robot.launch
// on `udp://…?bitrate=N`, the node at `~control_rate_hz`. Once every amplifier reports
// Operation enabled, for `~duration_s` this endpoint counts the SYNCs, each wheel's TPDO1 and
// TPDO2, and the latency from each SYNC to the cycle's last TPDO1 (both at their wire end
// time). With `~expect_fit` true it asserts a cycle that fits: feedback every cycle (TPDO1
// count = SYNC count per wheel, ± 3 and the SYNCs of the window's last max-latency seconds,
// whose answers are still in flight), TPDO2 on every `~tpdo2_divider`-th SYNC (likewise) and the median SYNC → third TPDO1 within one control period;
// false only prints the figures (the measurement of a configuration that does not fit).
// `~report_path` appends the figures' line to that file. `~can_fd` true: the endpoint reads
// through FdFramingTransport, and a cycle that fits also has every frame it heard a CAN FD
// frame (none classical). `~drive_profile` cia402: the drives' TPDO1 is the standard layout
// the node maps (0x6041, 0x606C: 6 bytes, the statusword first), TPDO2 the position.
#include "kiwi_controller/can/fd_framing_transport.h"
#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/can/udp_bus_transport.h"
#include "kiwi_protocol/kiwi_canopen.h"

#include <gtest/gtest.h>
#include <ros/ros.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <vector>

using namespace kiwi_controller;

namespace {

double nowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return -1.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5))];
}

// The SYNCs sent within `latency_s` of the window's end: their answers may come after it.
long syncsInFlight(const std::vector<double>& sync_times_s, double end_s, double latency_s) {
  return std::count_if(sync_times_s.begin(), sync_times_s.end(),
                       [&](double t) { return t > end_s - std::max(latency_s, 0.0); });
}

}  // namespace

TEST(BusCycle, FeedbackEveryCycleAtTheBitrate) {
  ros::NodeHandle pnh("~");
  std::string interface;
  double rate_hz = 0.0, duration_s = 3.0;
  int divider = 10;
  bool expect_fit = true, can_fd = false;
  // The SYNCs the node must put out, a fraction of rate × duration: the node's own loop, not
  // the bus, sets it (its cycles start late on a loaded machine); 0.9 unless the .test says.
  double min_sync_fraction = 0.9;
  ASSERT_TRUE(pnh.getParam("can_interface", interface));
  ASSERT_TRUE(pnh.getParam("control_rate_hz", rate_hz));
  pnh.getParam("duration_s", duration_s);
  pnh.getParam("tpdo2_divider", divider);
  pnh.getParam("expect_fit", expect_fit);
  pnh.getParam("can_fd", can_fd);
  pnh.getParam("min_sync_fraction", min_sync_fraction);
  std::string profile = "kiwi";
  pnh.getParam("drive_profile", profile);
  ASSERT_TRUE(profile == "kiwi" || profile == "cia402") << "~drive_profile '" << profile << "': kiwi or cia402";
  const bool cia402 = profile == "cia402";
  std::string error;
  std::unique_ptr<can::Transport> bus = can::openFramedTransport(interface, can_fd, &error);
  ASSERT_TRUE(bus) << error;
  kiwi_can_frame_t f;
  // Wait (wall clock, 30 s) until all three statuswords say Operation enabled.
  bool enabled[3] = {false, false, false};
  for (const double end = nowS() + 30.0; nowS() < end && !(enabled[0] && enabled[1] && enabled[2]);) {
    if (bus->receive(f, std::chrono::milliseconds(20)) != can::Status::kOk) continue;
    kiwi_co_tpdo1_t t;
    for (std::uint8_t n = 1; n <= 3; ++n) {
      std::uint16_t statusword = 0;
      if (cia402) {
        if (f.id != static_cast<std::uint32_t>(KIWI_CO_COB_TPDO1 + n) || f.dlc != 6) continue;  // 0x6041 (16), 0x606C (32)
        statusword = kiwi_co_get_u16(&f.data[0]);
      } else if (kiwi_co_tpdo1_decode(&f, n, &t) == KIWI_CO_OK) {
        statusword = t.statusword;
      } else {
        continue;
      }
      enabled[n - 1] = kiwi_co402_state_from_statusword(statusword) == KIWI_CO402_OPERATION_ENABLED;
    }
  }
  ASSERT_TRUE(enabled[0] && enabled[1] && enabled[2]) << "the drives did not reach Operation enabled in 30 s";
  const auto* framed = dynamic_cast<const can::FdFramingTransport*>(bus.get());
  const auto* udp = dynamic_cast<const can::UdpBusTransport*>(framed ? &framed->inner() : bus.get());
  const can::UdpBusStats before = udp ? udp->udpStats() : can::UdpBusStats{};
  const can::FdFramingStats fd_before = framed ? framed->fdFramingStats() : can::FdFramingStats{};
  long syncs = 0, tpdo1[3] = {0, 0, 0}, tpdo2[3] = {0, 0, 0}, late = 0, missing = 0;
  std::vector<double> latency_s, sync_times_s;
  double sync_s = -1.0;
  int seen = 0;  // TPDO1s since the last SYNC
  const double start_s = nowS();
  while (nowS() - start_s < duration_s) {
    if (bus->receive(f, std::chrono::milliseconds(5)) != can::Status::kOk) continue;
    const double t = nowS();
    if (f.id == KIWI_CO_COB_SYNC) {
      if (sync_s >= 0 && seen < 3) ++missing;
      ++syncs;
      sync_times_s.push_back(t);
      sync_s = t;
      seen = 0;
    } else if (f.id >= KIWI_CO_COB_TPDO1 + 1 && f.id <= KIWI_CO_COB_TPDO1 + 3) {
      ++tpdo1[f.id - KIWI_CO_COB_TPDO1 - 1];
      if (sync_s >= 0 && ++seen == 3) {
        latency_s.push_back(t - sync_s);
        late += t - sync_s > 1.0 / rate_hz;
      }
    } else if (f.id >= KIWI_CO_COB_TPDO2 + 1 && f.id <= KIWI_CO_COB_TPDO2 + 3) {
      ++tpdo2[f.id - KIWI_CO_COB_TPDO2 - 1];
    }
  }
  const double elapsed_s = nowS() - start_s;
  const can::UdpBusStats after = udp ? udp->udpStats() : can::UdpBusStats{};
  const can::FdFramingStats fd_after = framed ? framed->fdFramingStats() : can::FdFramingStats{};
  const unsigned long long fd_heard = fd_after.fd_frames_received - fd_before.fd_frames_received;
  const unsigned long long classical_heard = fd_after.classical_frames_received - fd_before.classical_frames_received;
  char summary[800];
  std::snprintf(summary, sizeof summary,
                "bus cycle on %s at %g Hz for %.2f s: %ld SYNC (%.1f/s), TPDO1 %ld/%ld/%ld, TPDO2 %ld/%ld/%ld, "
                "cycles without all 3 TPDO1 before the next SYNC %ld, SYNC -> 3rd TPDO1 p50/p99/max %.0f/%.0f/%.0f us, "
                "later than one period %ld; wire model: %llu frames offered, %llu dropped (queue full)%s%s",
                interface.c_str(), rate_hz, elapsed_s, syncs, syncs / elapsed_s, tpdo1[0], tpdo1[1], tpdo1[2], tpdo2[0],
                tpdo2[1], tpdo2[2], missing, percentile(latency_s, 0.5) * 1e6, percentile(latency_s, 0.99) * 1e6,
                percentile(latency_s, 1.0) * 1e6, late,
                static_cast<unsigned long long>(after.wire_frames_offered - before.wire_frames_offered),
                static_cast<unsigned long long>(after.wire_overflow_dropped - before.wire_overflow_dropped),
                cia402 ? "; drive profile cia402" : "", framed ? "; CAN FD framing" : "");
  if (framed) {
    const std::size_t used = std::strlen(summary);
    std::snprintf(summary + used, sizeof summary - used, ": %llu FD frames, %llu classical heard", fd_heard,
                  classical_heard);
  }
  std::printf("%s\n", summary);
  std::fflush(stdout);
  std::string report_path;
  if (pnh.getParam("report_path", report_path) && !report_path.empty()) {
    if (FILE* out = std::fopen(report_path.c_str(), "a")) {
      std::fprintf(out, "%s\n", summary);
      std::fclose(out);
    }
  }
  if (!expect_fit) return;
  EXPECT_GT(syncs, static_cast<long>(min_sync_fraction * rate_hz * duration_s)) << summary;
  // The window's end cuts the answers still in flight: the SYNCs of its last max-latency
  // seconds (a loaded machine delays a few by several periods); its start cuts one at most.
  const long in_flight = syncsInFlight(sync_times_s, start_s + elapsed_s, percentile(latency_s, 1.0));
  for (int i = 0; i < 3; ++i) {
    // feedback every cycle: one TPDO1 per SYNC
    EXPECT_NEAR(tpdo1[i], syncs, 3 + in_flight) << "wheel " << i + 1 << ", in flight " << in_flight << ": " << summary;
    EXPECT_NEAR(tpdo2[i], static_cast<double>(syncs) / divider, 3 + in_flight / divider)
        << "wheel " << i + 1 << ", in flight " << in_flight << ": " << summary;
  }
  // The cycle's TPDO1s normally come within the period; the simulator answers a SYNC at its
  // next 1 ms tick, so on a loaded machine a few may come after the next SYNC.
  EXPECT_LT(percentile(latency_s, 0.5), 1.0 / rate_hz) << summary;
  if (can_fd) {  // the whole stack framed: what the endpoint heard was FD, the cycle's frames at least
    EXPECT_EQ(classical_heard, 0u) << summary;
    EXPECT_GE(fd_heard, static_cast<unsigned long long>(4 * syncs)) << summary;
  }
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "kiwi_bus_cycle_test");
  ros::NodeHandle nh;
  const int rc = RUN_ALL_TESTS();
  ros::shutdown();
  return rc;
}
