// kiwi_test_master_bus_run CAN_INTERFACE [options]: the master's start-up and driving on a
// live bus, ROS-free, for the bus-trace test (test/can/bus_trace_test.sh: candump records
// what this and kiwi_amplifier_stack put on vcan0, test/can/canopen_trace_check.py decodes it).
//   1. runCommissioning (0x1000, 0x1018:01..04, 0x1008, 0x1017 = heartbeat period);
//   2. CiA 301 dynamic PDO mapping of RPDO1 and TPDO1 by SDO, to the layout the master's
//      codec uses (the library keeps the amplifiers' default mapping and writes none);
//   3. CanMaster cycles at RATE: NMT start, enable, then one reference per wheel for DRIVE
//      seconds; the drives are then parked (Switched on) and sent to Pre-operational.
// Exit 0 when every step passed and each wheel tracked its reference; 1 otherwise (one
// line naming the failed step); 2 for bad arguments.
#include "kiwi_controller/common/cli_help.hpp"
#include "kiwi_controller/loop/loop_timing.hpp"
#include "kiwi_controller/master/can_master.hpp"
#include "kiwi_controller/master/drive_commissioning.hpp"
#include "kiwi_controller/master/sdo_client.hpp"
#include "kiwi_protocol/kiwi_canopen.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

using namespace kiwi_controller;
using namespace kiwi_controller::master;

namespace {

const char* const kUsage =
    "usage: kiwi_test_master_bus_run CAN_INTERFACE [--rate-hz HZ] [--drive-s S] [--heartbeat-ms MS]\n"
    "  The master (nodes 1-3) on CAN_INTERFACE (\"vcan0\", \"udp://...\"): SDO commissioning, PDO\n"
    "  mapping of RPDO1/TPDO1, then SYNC at HZ (default 100) with wheel references 0.3, -0.2,\n"
    "  0.1 m/s for S seconds (default 2), heartbeat period MS (default 50) written to 0x1017.\n"
    "  Exit 0 passed, 1 a step failed, 2 bad arguments. Used by test/can/bus_trace_test.sh.\n";

constexpr double kRefs_mps[3] = {0.3, -0.2, 0.1};
constexpr double kOperationalTimeout_s = 3.0;
constexpr double kTrackingTolerance_mps = 0.015;  // 5 % of the largest reference

bool parseOption(const char* name, const char* text, double low, double high, double& out) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !(v >= low && v <= high)) {
    std::fprintf(stderr, "kiwi_test_master_bus_run: %s '%s': must be a number within %g..%g\n", name, text, low, high);
    return false;
  }
  out = v;
  return true;
}

/// One PDO's CiA 301 remapping: COB-ID bit 31 set (PDO invalid), [transmission type],
/// count 0, the entries, the count, COB-ID bit 31 cleared. Empty when every transfer was
/// confirmed, else the failed transfer's description.
std::string mapPdo(can::Transport& transport, std::uint8_t node, std::uint16_t comm_index, std::uint16_t map_index,
                   const std::vector<std::uint32_t>& entries, int transmission_type) {
  SdoClient sdo(0.5);
  auto now = [] { return monotonicNow_s(); };
  auto dropOther = [](const kiwi_can_frame_t&) {};  // heartbeats while commissioning
  auto download = [&](std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::size_t size) {
    sdo.startDownloadU32(node, index, sub, value, size, now());
    return runSdoTransfer(sdo, transport, now, dropOther) == SdoState::kDone;
  };
  sdo.startUpload(node, comm_index, 1, now());
  if (runSdoTransfer(sdo, transport, now, dropOther) != SdoState::kDone) return sdo.describe();
  const std::uint32_t cob_id = sdo.valueU32();
  if (!download(comm_index, 1, cob_id | 0x80000000u, 4)) return sdo.describe();
  if (transmission_type >= 0 && !download(comm_index, 2, std::uint32_t(transmission_type), 1)) return sdo.describe();
  if (!download(map_index, 0, 0, 1)) return sdo.describe();
  for (std::size_t k = 0; k < entries.size(); ++k)
    if (!download(map_index, std::uint8_t(k + 1), entries[k], 4)) return sdo.describe();
  if (!download(map_index, 0, std::uint32_t(entries.size()), 1)) return sdo.describe();
  if (!download(comm_index, 1, cob_id & ~0x80000000u, 4)) return sdo.describe();
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  if (cli::printHelpIfAsked(argc, argv, kUsage)) return 0;
  if (argc < 2 || argc % 2 != 0) {
    std::fputs(kUsage, stderr);
    return 2;
  }
  double rate_hz = 100.0, drive_s = 2.0, heartbeat_ms = 50.0;
  for (int i = 2; i < argc; i += 2) {
    const char* name = argv[i];
    bool ok = false;
    if (!std::strcmp(name, "--rate-hz")) ok = parseOption(name, argv[i + 1], 10.0, 1000.0, rate_hz);
    else if (!std::strcmp(name, "--drive-s")) ok = parseOption(name, argv[i + 1], 0.5, 60.0, drive_s);
    else if (!std::strcmp(name, "--heartbeat-ms")) ok = parseOption(name, argv[i + 1], 10.0, 1000.0, heartbeat_ms);
    else std::fprintf(stderr, "kiwi_test_master_bus_run: unknown option '%s'\n", name);
    if (!ok) return 2;
  }

  // The firmware reference motors' rig (test/support/amplifier_rig.hpp): gear 20, 5 cm wheels.
  MasterConfig config;
  config.node_ids = {1, 2, 3};
  WheelScaling scaling;
  scaling.wheel_radius_m = 0.05;
  scaling.gear_ratio = 20.0;
  scaling.encoder_counts_per_rev = 4096;
  config.scaling = {scaling, scaling, scaling};
  // Generous supervision: this checks the protocol, and in an emulated VM the amplifiers'
  // clock (heartbeats) falls behind the wall clock when the host is loaded.
  config.heartbeat_timeout_s = 1.0;
  CommissioningConfig commissioning;
  commissioning.heartbeat_period_ms = static_cast<std::uint16_t>(std::lround(heartbeat_ms));
  commissioning.boot_timeout_s = 5.0;
  std::string error = validate(config);
  if (error.empty()) error = validate(commissioning, config.node_ids.size(), config.heartbeat_timeout_s);
  if (!error.empty()) {
    std::fprintf(stderr, "kiwi_test_master_bus_run: %s\n", error.c_str());
    return 2;
  }
  auto transport = can::openTransport(argv[1], &error);
  if (!transport) {
    std::fprintf(stderr, "kiwi_test_master_bus_run: %s: %s\n", argv[1], error.c_str());
    return 1;
  }
  std::printf("master bus run on %s, %g Hz\n", transport->describe().c_str(), rate_hz);

  // 1. Identification and heartbeat period.
  const double start_s = monotonicNow_s();
  DriveCommissioner commissioner(config, commissioning);
  error = runCommissioning(commissioner, *transport, [] { return monotonicNow_s(); });
  if (!error.empty()) {
    std::fprintf(stderr, "kiwi_test_master_bus_run: commissioning: %s\n", error.c_str());
    return 1;
  }
  for (int i = 0; i < commissioner.wheelCount(); ++i)
    std::printf("%s\n", describeIdentity(config.node_ids[i], commissioner.identity(i)).c_str());

  // 2. PDO mapping: RPDO1 = controlword, target velocity, mode; TPDO1 = position, velocity,
  //    statusword on every SYNC (docs/can_protocol.md, the frames the master decodes).
  for (std::uint8_t node : config.node_ids) {
    error = mapPdo(*transport, node, 0x1400, 0x1600, {0x60400010, 0x60FF0020, 0x60600008}, -1);
    // The velocity is the 16-bit manufacturer form 0x2004 (0.1 rad/s): 0x606C is INTEGER32.
    if (error.empty())
      error = mapPdo(*transport, node, 0x1800, 0x1A00, {KIWI_CO_MAP_TPDO1_1, KIWI_CO_MAP_TPDO1_2, KIWI_CO_MAP_TPDO1_3}, 1);
    if (!error.empty()) {
      std::fprintf(stderr, "kiwi_test_master_bus_run: PDO mapping: %s\n", error.c_str());
      return 1;
    }
  }
  std::printf("commissioned and mapped in %.0f ms\n", (monotonicNow_s() - start_s) * 1e3);

  // 3. Cyclic operation.
  CanMaster master(config, *transport);
  PeriodicSchedule schedule(1.0 / rate_hz);
  double refs[3] = {0, 0, 0};
  auto cycle = [&](bool drive_enabled) {
    const double t = schedule.waitNext();
    master.poll(t);
    master.sendCycle(t, refs, drive_enabled);
    return t;
  };
  const double loop_start_s = monotonicNow_s();
  while (!master.allOperational()) {
    if (cycle(true) - loop_start_s > kOperationalTimeout_s) {
      std::string fault;
      master.describeFault(fault);
      std::fprintf(stderr, "kiwi_test_master_bus_run: not every drive Operation enabled after %g s (%s)%s%s\n",
                   kOperationalTimeout_s, toString(master.busState()), fault.empty() ? "" : ": ", fault.c_str());
      return 1;
    }
  }
  std::printf("operational after %.0f ms of cycles\n", (monotonicNow_s() - loop_start_s) * 1e3);
  for (int i = 0; i < 3; ++i) refs[i] = kRefs_mps[i];
  const double drive_end_s = monotonicNow_s() + drive_s;
  while (cycle(true) < drive_end_s) {
    if (master.anyFault()) {
      std::string fault;
      master.describeFault(fault);
      std::fprintf(stderr, "kiwi_test_master_bus_run: fault while driving: %s\n", fault.c_str());
      return 1;
    }
  }
  int result = 0;
  for (int i = 0; i < 3; ++i) {
    const WheelFeedback& w = master.wheel(i);
    std::printf("wheel %d (node %d): reference %.3f m/s, rim speed %.4f m/s, target %d mrad/s, %u TPDO1\n", i + 1,
                w.node_id, refs[i], w.rim_speed_mps, int(w.target_mrad_s_sent), unsigned(w.tpdo1_count));
    if (!(std::fabs(w.rim_speed_mps - refs[i]) <= kTrackingTolerance_mps)) {
      std::fprintf(stderr, "kiwi_test_master_bus_run: wheel %d rim speed %.4f m/s, reference %.3f m/s (tolerance %.3f)\n",
                   i + 1, w.rim_speed_mps, refs[i], kTrackingTolerance_mps);
      result = 1;
    }
  }
  // Park (Switched on, motors unpowered) for 0.1 s, then every node to Pre-operational.
  for (double& r : refs) r = 0.0;
  const double park_end_s = monotonicNow_s() + 0.1;
  while (cycle(false) < park_end_s) {
  }
  kiwi_can_frame_t frame;
  kiwi_co_nmt_encode(&frame, KIWI_CO_NMT_ENTER_PRE_OPERATIONAL, 0);
  if (transport->send(frame) != can::Status::kOk) {
    std::fprintf(stderr, "kiwi_test_master_bus_run: NMT enter pre-operational not sent\n");
    result = 1;
  }
  const TxCounters& tx = master.txCounters();
  const RxCounters& rx = master.rxCounters();
  std::printf("master tx: sync %llu rpdo1 %llu nmt %llu send_errors %llu; rx: frames %llu ignored %llu; overruns %llu\n",
              (unsigned long long)tx.sync, (unsigned long long)tx.rpdo1, (unsigned long long)tx.nmt,
              (unsigned long long)tx.send_errors, (unsigned long long)rx.frames, (unsigned long long)rx.ignored(),
              (unsigned long long)schedule.overruns());
  if (tx.send_errors != 0 || rx.ignored() != 0) {
    std::fprintf(stderr, "kiwi_test_master_bus_run: %llu send errors, %llu received frames ignored (0 expected)\n",
                 (unsigned long long)tx.send_errors, (unsigned long long)rx.ignored());
    result = 1;
  }
  // The machine-readable line bus_trace_test.sh passes to the decoder.
  std::printf("MASTER_SYNC_COUNT=%llu\n", (unsigned long long)tx.sync);
  return result;
}
