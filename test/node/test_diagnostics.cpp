// The node's diagnostic statuses as functions of a snapshot and the loop's statistics,
// without a roscore: levels, messages and key values for a fault, a starting bus, late
// cycles, the drive modes and an amplifier's state.
#include "kiwi_controller/node/diagnostics.hpp"

#include <gtest/gtest.h>

#include <cstdio>

using namespace kiwi_controller;
using namespace kiwi_controller::node;
using diagnostic_msgs::DiagnosticStatus;

namespace {

std::string value(const diagnostic_updater::DiagnosticStatusWrapper& st, const std::string& key) {
  for (const auto& kv : st.values)
    if (kv.key == key) return kv.value;
  ADD_FAILURE() << "no key '" << key << "' in '" << st.message << "'";
  return "";
}

NodeSnapshot operational() {
  NodeSnapshot s;
  s.valid = true;
  s.wheel_count = 3;
  s.result.bus_state = master::BusState::kOperational;
  s.result.mode = master::DriveMode::kDriving;
  for (int i = 0; i < 3; ++i) {
    s.wheels[i].node_id = static_cast<std::uint8_t>(i + 1);
    s.wheels[i].has_tpdo1 = true;
    s.wheels[i].drive_state = KIWI_CO402_OPERATION_ENABLED;
  }
  s.rx.frames = 1234;
  s.rx.bad_flags = 1;
  s.rx.unknown_id = 2;
  s.rx.bad_dlc = 3;
  s.rx.bad_value = 4;
  s.tx.sync = 400;
  s.tx.rpdo1 = 1200;
  s.tx.nmt = 3;
  s.tx.send_errors = 5;
  return s;
}

}  // namespace

TEST(NodeDiagnostics, BusOperationalStartingFaultAndNoCycleYet) {
  can::TransportStats transport;
  diagnostic_updater::DiagnosticStatusWrapper ok;
  diagnoseBus(operational(), "udp://239.255.0.1:30000", transport, ok);
  EXPECT_EQ(ok.level, DiagnosticStatus::OK);
  EXPECT_EQ(ok.message, "operational");
  EXPECT_EQ(value(ok, "interface"), "udp://239.255.0.1:30000");
  EXPECT_EQ(value(ok, "bus state"), "operational");
  EXPECT_EQ(value(ok, "frames received"), "1234");
  EXPECT_EQ(value(ok, "frames ignored (bad flags/unknown id/bad dlc/bad value)"), "1/2/3/4");
  EXPECT_EQ(value(ok, "SYNC sent"), "400");
  EXPECT_EQ(value(ok, "RPDO1 sent"), "1200");
  EXPECT_EQ(value(ok, "NMT sent"), "3");
  EXPECT_EQ(value(ok, "send errors"), "5");
  EXPECT_EQ(value(ok, "transport bus-off"), "no");

  NodeSnapshot starting = operational();
  starting.result.bus_state = master::BusState::kStarting;
  transport.bus_off = true;
  diagnostic_updater::DiagnosticStatusWrapper st;
  diagnoseBus(starting, "can0", transport, st);
  EXPECT_EQ(st.level, DiagnosticStatus::WARN);
  EXPECT_EQ(st.message, "starting: drives not all Operation enabled");
  EXPECT_EQ(value(st, "bus state"), "starting");
  EXPECT_EQ(value(st, "transport bus-off"), "yes");

  NodeSnapshot fault = operational();
  fault.result.bus_state = master::BusState::kFault;
  fault.wheels[1].faults = master::kFaultEmcy | master::kFaultBits;
  fault.wheels[1].last_emcy_code = 0x2310;
  fault.wheels[1].fault_bits = 0x01;
  diagnostic_updater::DiagnosticStatusWrapper error;
  diagnoseBus(fault, "can0", can::TransportStats(), error);
  EXPECT_EQ(error.level, DiagnosticStatus::ERROR);
  EXPECT_EQ(error.message, "fault: wheel 2 (node 2): EMCY fault bits set EMCY 0x2310 fault bits 0x01");
  EXPECT_EQ(value(error, "bus state"), "fault");

  NodeSnapshot bus_off = operational();
  bus_off.result.bus_state = master::BusState::kFault;
  bus_off.transport_fault = master::kTransportBusOff;
  diagnostic_updater::DiagnosticStatusWrapper off;
  diagnoseBus(bus_off, "can0", can::TransportStats(), off);
  EXPECT_EQ(off.level, DiagnosticStatus::ERROR);
  EXPECT_EQ(off.message, "fault: CAN transport: bus-off");

  diagnostic_updater::DiagnosticStatusWrapper none;
  diagnoseBus(NodeSnapshot(), "can0", can::TransportStats(), none);
  EXPECT_EQ(none.level, DiagnosticStatus::WARN);
  EXPECT_EQ(none.message, "no cycle yet");
  EXPECT_TRUE(none.values.empty());
}

TEST(NodeDiagnostics, LoopWarnsAboveOnePermilleLateAndReportsWhatTookEffect) {
  LoopDiagnostics d;
  d.loop.cycles = 10000;
  d.loop.late_250us = 12;
  d.loop.skipped = 9;
  d.loop.late_fraction = 21.0 / 10009.0;  // > 0.1 %
  d.loop.lateness = {10000, 0, 39, 259, 5233};
  d.loop.work = {10000, 14, 55, 300, 1316};
  d.loop.cmd_latency = {500, 480, 966, 1000, 1020};
  d.target_rate_hz = 1000.0;
  d.measured_rate_hz = 999.5;
  d.realtime.sched_fifo = true;
  d.realtime.pinned_cpu = 1;
  d.memory_locked = true;
  d.busy_wait_us = 100.0;
  d.phase_space_published = 42;
  diagnostic_updater::DiagnosticStatusWrapper late;
  diagnoseLoop(d, late);
  EXPECT_EQ(late.level, DiagnosticStatus::WARN);
  EXPECT_EQ(late.message, "cycles start late");
  EXPECT_EQ(value(late, "target rate [Hz]"), "1000");
  EXPECT_EQ(value(late, "measured rate [Hz]"), "999.5");
  EXPECT_EQ(value(late, "cycles"), "10000");
  EXPECT_EQ(value(late, "overruns (deadlines skipped)"), "9");
  EXPECT_EQ(value(late, "cycles starting > 250 us late"), "12");
  EXPECT_EQ(value(late, "lateness p50/p99/max [us]"), "0 / 39 / 5233");
  EXPECT_EQ(value(late, "work p50/p99/max [us]"), "14 / 55 / 1316");
  EXPECT_EQ(value(late, "cmd_vel to CAN p50/p99 [us]"), "480 / 966");
  EXPECT_EQ(value(late, "SCHED_FIFO"), "yes");
  EXPECT_EQ(value(late, "memory locked (mlockall)"), "yes");
  EXPECT_EQ(value(late, "pinned to CPU"), "1");
  EXPECT_EQ(value(late, "busy wait [us]"), "100");
  EXPECT_EQ(value(late, "phase-space messages published"), "42");

  d.loop.late_fraction = 0.0009;  // within the target
  d.realtime = loop::RealtimeStatus();
  d.memory_locked = false;
  diagnostic_updater::DiagnosticStatusWrapper fine;
  diagnoseLoop(d, fine);
  EXPECT_EQ(fine.level, DiagnosticStatus::OK);
  EXPECT_EQ(fine.message, "running");
  EXPECT_EQ(value(fine, "SCHED_FIFO"), "no");
  EXPECT_EQ(value(fine, "memory locked (mlockall)"), "no");
  EXPECT_EQ(value(fine, "pinned to CPU"), "no");
}

TEST(NodeDiagnostics, CommandLevelFollowsTheDriveMode) {
  struct Case {
    master::DriveMode mode;
    int level;
    const char* text;
  };
  const Case cases[] = {
      {master::DriveMode::kDriving, DiagnosticStatus::OK, "driving"},
      {master::DriveMode::kWaitingForCommand, DiagnosticStatus::OK, "waiting for a fresh command"},
      {master::DriveMode::kTimeoutStop, DiagnosticStatus::OK, "cmd_vel timeout stop"},
      {master::DriveMode::kStarting, DiagnosticStatus::WARN, "starting"},
      {master::DriveMode::kFaultStop, DiagnosticStatus::ERROR, "fault stop"},
      {master::DriveMode::kSupportStop, DiagnosticStatus::ERROR, "CoG outside the support polygon: stop"},
  };
  for (const Case& c : cases) {
    NodeSnapshot s = operational();
    s.result.mode = c.mode;
    s.result.command_age_s = 0.25;
    s.result.limiter.reserves.lambda = 0.5;
    s.odom.x_m = 1.0;
    diagnostic_updater::DiagnosticStatusWrapper st;
    diagnoseCommand(s, 7, st);
    EXPECT_EQ(st.level, c.level) << c.text;
    EXPECT_EQ(st.message, c.text);
    EXPECT_EQ(value(st, "mode"), c.text);
    EXPECT_EQ(value(st, "commands rejected (NaN/Inf/absurd)"), "7");
    EXPECT_EQ(value(st, "command age [s]"), "0.25");
    EXPECT_EQ(value(st, "lambda"), "0.5");
    EXPECT_EQ(value(st, "odometry x, y [m], yaw [rad]"), "1.000000, 0.000000, 0.000000");
  }
  diagnostic_updater::DiagnosticStatusWrapper before;
  diagnoseCommand(NodeSnapshot(), 0, before);  // no cycle yet: starting
  EXPECT_EQ(before.level, DiagnosticStatus::WARN);
  EXPECT_EQ(before.message, "starting");
}

TEST(NodeDiagnostics, AmplifierFaultEnabledAndNoFeedback) {
  master::WheelFeedback w;
  w.has_tpdo1 = true;
  w.drive_state = KIWI_CO402_FAULT;
  w.statusword = 0x0218;
  w.faults = master::kFaultDriveState | master::kFaultHeartbeatLost;
  w.fault_bits = 0x04;
  w.last_emcy_code = 0x2310;
  w.emcy_count = 2;
  w.nmt_state = 0x05;
  w.fault_resets_sent = 3;
  w.reference_rim_speed_mps = 0.25;
  w.current_A = 10.5;
  diagnostic_updater::DiagnosticStatusWrapper fault;
  diagnoseWheel(w, fault);
  EXPECT_EQ(fault.level, DiagnosticStatus::ERROR);
  EXPECT_EQ(fault.message, "fault, Fault");
  EXPECT_EQ(value(fault, "drive state"), "Fault");
  EXPECT_EQ(value(fault, "statusword"), "0x0218");
  EXPECT_EQ(value(fault, "fault bits"), "0x04");
  EXPECT_EQ(value(fault, "last EMCY code"), "0x2310");
  EXPECT_EQ(value(fault, "EMCY count"), "2");
  EXPECT_EQ(value(fault, "NMT state (heartbeat)"), "0x05");
  EXPECT_EQ(value(fault, "heartbeat lost"), "yes");
  EXPECT_EQ(value(fault, "fault resets sent"), "3");
  EXPECT_EQ(value(fault, "reference [m/s]"), "0.25");
  EXPECT_EQ(value(fault, "current [A]"), "10.5");

  w.faults = master::kFaultNone;
  w.drive_state = KIWI_CO402_OPERATION_ENABLED;
  w.statusword = 0x0637;
  diagnostic_updater::DiagnosticStatusWrapper enabled;
  diagnoseWheel(w, enabled);
  EXPECT_EQ(enabled.level, DiagnosticStatus::OK);
  EXPECT_EQ(enabled.message, "Operation enabled");
  EXPECT_EQ(value(enabled, "heartbeat lost"), "no");
  for (const auto& kv : enabled.values) EXPECT_NE(kv.key, "vendor id") << "no identity without commissioning";

  // The identity the start-up commissioning read (0x1000, 0x1018, 0x1008) and the 0x1017 written.
  master::DriveIdentity identity;
  identity.identified = true;
  identity.device_type = 0x00020192;
  identity.vendor_id = 0x4B495749;
  identity.product_code = 0x402;
  identity.revision = 0x00010002;
  identity.serial = 1002;
  identity.device_name = "kiwi_servo";
  identity.heartbeat_period_ms = 100;
  diagnostic_updater::DiagnosticStatusWrapper identified;
  diagnoseWheel(w, identified, &identity);
  EXPECT_EQ(value(identified, "device name"), "kiwi_servo");
  EXPECT_EQ(value(identified, "device type"), "0x00020192");
  EXPECT_EQ(value(identified, "vendor id"), "0x4B495749");
  EXPECT_EQ(value(identified, "product code"), "0x00000402");
  EXPECT_EQ(value(identified, "revision"), "0x00010002");
  EXPECT_EQ(value(identified, "serial number"), "0x000003EA");
  EXPECT_EQ(value(identified, "heartbeat period [ms]"), "100");

  w.drive_state = KIWI_CO402_SWITCHED_ON;
  diagnostic_updater::DiagnosticStatusWrapper switched_on;
  diagnoseWheel(w, switched_on);
  EXPECT_EQ(switched_on.level, DiagnosticStatus::WARN);
  EXPECT_EQ(switched_on.message, "Switched on");

  diagnostic_updater::DiagnosticStatusWrapper silent;
  diagnoseWheel(master::WheelFeedback(), silent);
  EXPECT_EQ(silent.level, DiagnosticStatus::WARN);
  EXPECT_EQ(silent.message, "no feedback");
}

TEST(NodeDiagnostics, WheelCountsReCommissioningsAndNamesTheRefusal) {
  master::WheelFeedback w;
  w.node_id = 2;
  w.has_tpdo1 = true;
  w.drive_state = KIWI_CO402_OPERATION_ENABLED;
  diagnostic_updater::DiagnosticStatusWrapper never;
  diagnoseWheel(w, never);
  EXPECT_EQ(value(never, "re-commissioned"), "0");
  EXPECT_EQ(value(never, "re-commissioning"), "no");
  EXPECT_EQ(value(never, "re-commissioning failures"), "0");
  for (const auto& kv : never.values) EXPECT_NE(kv.key, "re-commissioning error");

  w.recommissionings = 2;
  w.recommissioning = true;
  w.drive_state = KIWI_CO402_NOT_READY_TO_SWITCH_ON;
  w.faults = master::kFaultRestarted;
  diagnostic_updater::DiagnosticStatusWrapper running;
  diagnoseWheel(w, running);
  EXPECT_EQ(running.level, DiagnosticStatus::ERROR);
  EXPECT_EQ(value(running, "re-commissioned"), "2");
  EXPECT_EQ(value(running, "re-commissioning"), "in progress");

  w.recommissioning = false;
  w.recommission_failures = 1;
  w.faults = master::kFaultRestarted | master::kFaultRecommissioning;
  std::snprintf(w.recommission_error, sizeof w.recommission_error, "%s",
                "node 2: identity 0x1018:01 (vendor id) = 0x4B495749, at start-up 0x12345678");
  diagnostic_updater::DiagnosticStatusWrapper refused;
  diagnoseWheel(w, refused);
  EXPECT_EQ(refused.level, DiagnosticStatus::ERROR);
  EXPECT_EQ(value(refused, "re-commissioning failures"), "1");
  EXPECT_EQ(value(refused, "re-commissioning error"),
            "node 2: identity 0x1018:01 (vendor id) = 0x4B495749, at start-up 0x12345678");
}

// The identity shown is the start-up's until a re-commissioning read it again: then its
// numbers (a swapped drive of the same vendor and product has its own serial).
TEST(NodeDiagnostics, WheelIdentityFollowsTheLastReCommissioning) {
  master::DriveIdentity start_up;
  start_up.identified = true;
  start_up.device_name = "kiwi_servo";
  start_up.vendor_id = 0x4B495749;
  start_up.product_code = 0x1;
  start_up.revision = 0x00010001;
  start_up.serial = 17;
  master::WheelFeedback w;
  w.node_id = 2;
  diagnostic_updater::DiagnosticStatusWrapper before;
  diagnoseWheel(w, before, &start_up);
  EXPECT_EQ(value(before, "identity read at"), "start-up");
  EXPECT_EQ(value(before, "serial number"), "0x00000011");
  EXPECT_EQ(value(before, "revision"), "0x00010001");
  w.recommissionings = 1;
  w.recommissioned_vendor_id = 0x4B495749;
  w.recommissioned_product_code = 0x1;
  w.recommissioned_revision = 0x00010002;
  w.recommissioned_serial = 42;
  std::snprintf(w.recommissioned_device_name, sizeof w.recommissioned_device_name, "%s", "kiwi_servo");
  diagnostic_updater::DiagnosticStatusWrapper after;
  diagnoseWheel(w, after, &start_up);
  EXPECT_EQ(value(after, "identity read at"), "re-commissioning 1");
  EXPECT_EQ(value(after, "vendor id"), "0x4B495749");
  EXPECT_EQ(value(after, "revision"), "0x00010002");
  EXPECT_EQ(value(after, "serial number"), "0x0000002A");
  EXPECT_EQ(value(after, "device name"), "kiwi_servo");
}

// The device name 0x1008 too: the start-up's until a re-commissioning, then the one it read
// (another drive's, or none from a drive without 0x1008).
TEST(NodeDiagnostics, WheelDeviceNameIsTheReCommissioningsOne) {
  master::DriveIdentity start_up;
  start_up.identified = true;
  start_up.device_name = "kiwi_servo";
  master::WheelFeedback w;
  w.node_id = 2;
  diagnostic_updater::DiagnosticStatusWrapper before;
  diagnoseWheel(w, before, &start_up);
  EXPECT_EQ(value(before, "device name"), "kiwi_servo");
  w.recommissionings = 1;
  std::snprintf(w.recommissioned_device_name, sizeof w.recommissioned_device_name, "%s", "kiwi_servo rev B");
  diagnostic_updater::DiagnosticStatusWrapper after;
  diagnoseWheel(w, after, &start_up);
  EXPECT_EQ(value(after, "identity read at"), "re-commissioning 1");
  EXPECT_EQ(value(after, "device name"), "kiwi_servo rev B");
  w.recommissionings = 2;
  w.recommissioned_device_name[0] = '\0';
  diagnostic_updater::DiagnosticStatusWrapper none;
  diagnoseWheel(w, none, &start_up);
  EXPECT_EQ(value(none, "device name"), "");
}

TEST(NodeDiagnostics, StatusNamesAndTheMeasuredRate) {
  EXPECT_EQ(wheelStatusName(0, 1), "wheel 1 amplifier (node 1)");
  EXPECT_EQ(wheelStatusName(2, 17), "wheel 3 amplifier (node 17)");
  CycleRateMeter meter;
  EXPECT_EQ(meter.update(100, 10.0), 0.0);  // nothing to compare with yet
  EXPECT_DOUBLE_EQ(meter.update(1100, 11.0), 1000.0);
  EXPECT_DOUBLE_EQ(meter.update(1600, 12.0), 500.0);
}

TEST(Diagnostics, WheelShowsTheRawTargetAndTheCia402Modes) {
  master::WheelFeedback w;
  w.node_id = 2;
  w.has_tpdo1 = true;
  w.drive_state = KIWI_CO402_OPERATION_ENABLED;
  w.target_velocity_sent = -955;  // rpm of a foreign drive
  master::DriveIdentity id;
  id.identified = true;
  id.vendor_id = 0xABC;
  id.supported_modes = 0x385;
  diagnostic_updater::DiagnosticStatusWrapper st;
  diagnoseWheel(w, st, &id);
  EXPECT_EQ(value(st, "target velocity sent [drive unit]"), "-955");
  EXPECT_EQ(value(st, "vendor id"), "0x00000ABC");
  EXPECT_EQ(value(st, "supported drive modes"), "0x00000385");
  // the kiwi profile reads no 0x6502: no such key
  id.supported_modes = 0;
  diagnostic_updater::DiagnosticStatusWrapper kiwi;
  diagnoseWheel(w, kiwi, &id);
  for (const auto& kv : kiwi.values) EXPECT_NE(kv.key, "supported drive modes");
}

namespace {

// Ethon's friction (config/ethon.yaml) with the IMU delivering.
FrictionDiagnostics frictionOk() {
  FrictionDiagnostics d;
  d.settings.friction_coefficient = 0.26;
  d.settings.friction_safety = 0.58;
  d.settings.friction_recovery_rate_per_s = 0.02;
  d.settings.friction_estimation = true;
  d.estimator.imu = estimation::ImuState::kOk;
  d.estimator.friction_configured = 0.26;
  d.estimator.friction_estimate = 0.26;
  d.estimator.friction_in_use = 0.26;
  d.estimator.samples_used = 4000;
  d.estimator.samples_refused = 3;
  d.imu.received = 4010;
  d.imu.accepted = 4003;
  d.imu.refused = 7;
  d.imu.last_refusal = "angular_velocity.z is nan";
  d.imu.mount = "'imu_link' at (0.1, 0.05, 0.15) m";
  return d;
}

}  // namespace

TEST(NodeDiagnostics, FrictionOkWithTheImuAndItsNumbers) {
  diagnostic_updater::DiagnosticStatusWrapper st;
  diagnoseFriction(frictionOk(), st);
  EXPECT_EQ(st.level, DiagnosticStatus::OK);
  EXPECT_EQ(st.message, "IMU ok: mu in use 0.26 (configured 0.26, estimate 0.26)");
  EXPECT_EQ(value(st, "mu configured"), "0.26");
  EXPECT_EQ(value(st, "mu estimate"), "0.26");
  EXPECT_EQ(value(st, "mu in use (before friction_safety)"), "0.26");
  EXPECT_EQ(value(st, "friction_safety"), "0.58");
  EXPECT_EQ(value(st, "mu usable (in use x friction_safety)"), "0.1508");
  EXPECT_EQ(value(st, "friction estimation"), "on");
  EXPECT_EQ(value(st, "recovery rate [1/s]"), "0.02");
  EXPECT_EQ(value(st, "slip detected"), "no");
  EXPECT_EQ(value(st, "slipping wheels"), "none");
  EXPECT_EQ(value(st, "slip detections"), "0");
  EXPECT_EQ(value(st, "IMU"), "ok");
  EXPECT_EQ(value(st, "IMU samples received"), "4010");
  EXPECT_EQ(value(st, "IMU samples used"), "4000");
  EXPECT_EQ(value(st, "IMU samples refused (node checks)"), "7");
  EXPECT_EQ(value(st, "IMU samples refused (estimator)"), "3");
  EXPECT_EQ(value(st, "IMU last refusal"), "angular_velocity.z is nan");
  EXPECT_EQ(value(st, "IMU mount"), "'imu_link' at (0.1, 0.05, 0.15) m");

  FrictionDiagnostics off = frictionOk();
  off.settings.friction_estimation = false;
  diagnostic_updater::DiagnosticStatusWrapper fixed;
  diagnoseFriction(off, fixed);
  EXPECT_EQ(fixed.level, DiagnosticStatus::OK);
  EXPECT_EQ(fixed.message, "friction_estimation false: mu in use 0.26 (configured 0.26, estimate 0.26)");
  EXPECT_EQ(value(fixed, "friction estimation"), "off");
}

TEST(NodeDiagnostics, FrictionWarnsWhileSlipIsDetected) {
  FrictionDiagnostics d = frictionOk();
  d.estimator.slip_detected = true;
  d.estimator.slipping_wheels = 0b101;
  d.estimator.detections = 2;
  d.estimator.friction_estimate = 0.12;
  d.estimator.friction_in_use = 0.12;
  diagnostic_updater::DiagnosticStatusWrapper st;
  diagnoseFriction(d, st);
  EXPECT_EQ(st.level, DiagnosticStatus::WARN);
  EXPECT_EQ(st.message, "slip detected: mu in use 0.12 (configured 0.26, estimate 0.12)");
  EXPECT_EQ(value(st, "mu usable (in use x friction_safety)"), "0.0696");
  EXPECT_EQ(value(st, "slip detected"), "yes");
  EXPECT_EQ(value(st, "slipping wheels"), "1, 3");
  EXPECT_EQ(value(st, "slip detections"), "2");

  d.estimator.slipping_wheels = 0;  // seen by the body's motion, no wheel to blame
  diagnostic_updater::DiagnosticStatusWrapper body;
  diagnoseFriction(d, body);
  EXPECT_EQ(body.level, DiagnosticStatus::WARN);
  EXPECT_EQ(value(body, "slipping wheels"), "not attributable");
}

TEST(NodeDiagnostics, FrictionSaysEncoderOnlyWithoutAUsableImu) {
  // Stale: samples stopped.
  FrictionDiagnostics stale = frictionOk();
  stale.estimator.imu = estimation::ImuState::kStale;
  diagnostic_updater::DiagnosticStatusWrapper st;
  diagnoseFriction(stale, st);
  EXPECT_EQ(st.level, DiagnosticStatus::WARN);
  EXPECT_EQ(st.message, "IMU stale: encoder-only limits");
  EXPECT_EQ(value(st, "IMU"), "stale");

  // Samples still arrive, the node refuses them: the reason in the summary.
  FrictionDiagnostics refused = stale;
  refused.imu.last_was_refused = true;
  refused.imu.last_refusal = "linear_acceleration.z is 156.906 m/s^2, at the full scale (imu_accel_range_mps2 156.906)";
  diagnostic_updater::DiagnosticStatusWrapper r;
  diagnoseFriction(refused, r);
  EXPECT_EQ(r.level, DiagnosticStatus::WARN);
  EXPECT_EQ(r.message,
            "IMU samples refused (linear_acceleration.z is 156.906 m/s^2, at the full scale (imu_accel_range_mps2 "
            "156.906)): encoder-only limits");

  // Refused from the first sample: the estimator never had one.
  FrictionDiagnostics never = refused;
  never.estimator.imu = estimation::ImuState::kNone;
  never.estimator.samples_used = 0;
  diagnostic_updater::DiagnosticStatusWrapper n;
  diagnoseFriction(never, n);
  EXPECT_EQ(n.level, DiagnosticStatus::WARN);
  EXPECT_EQ(n.message.substr(0, 22), "IMU samples refused (l");
  EXPECT_EQ(value(n, "IMU"), "none");

  // Nothing on imu/data at all.
  FrictionDiagnostics none;
  none.settings = frictionOk().settings;
  none.estimator.friction_configured = none.estimator.friction_estimate = none.estimator.friction_in_use = 0.26;
  diagnostic_updater::DiagnosticStatusWrapper a;
  diagnoseFriction(none, a);
  EXPECT_EQ(a.level, DiagnosticStatus::WARN);
  EXPECT_EQ(a.message, "no IMU: encoder-only limits");
  EXPECT_EQ(value(a, "IMU samples received"), "0");
  EXPECT_EQ(value(a, "IMU last refusal"), "none");
  EXPECT_EQ(value(a, "IMU mount"), "none yet");

  // use_imu false: encoder-only by choice, OK.
  none.use_imu = false;
  diagnostic_updater::DiagnosticStatusWrapper off;
  diagnoseFriction(none, off);
  EXPECT_EQ(off.level, DiagnosticStatus::OK);
  EXPECT_EQ(off.message, "use_imu false: encoder-only limits, mu in use 0.26 (configured 0.26, estimate 0.26)");
  EXPECT_EQ(value(off, "IMU"), "off (use_imu false)");
}
