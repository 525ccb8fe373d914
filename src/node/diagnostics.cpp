#include "kiwi_controller/node/diagnostics.hpp"

#include "kiwi_controller/common/format_number.hpp"

#include <cstdio>

namespace kiwi_controller {
namespace node {

namespace {

using diagnostic_msgs::DiagnosticStatus;

std::string slashed(long a, long b) { return std::to_string(a) + " / " + std::to_string(b); }
std::string slashed(long a, long b, long c) { return slashed(a, b) + " / " + std::to_string(c); }

std::string hex(const char* format, unsigned value) {
  char text[16];
  std::snprintf(text, sizeof text, format, value);
  return text;
}

}  // namespace

double CycleRateMeter::update(std::uint64_t cycles, double now_s) {
  const double rate =
      last_time_s_ > 0 && now_s > last_time_s_ ? static_cast<double>(cycles - last_cycles_) / (now_s - last_time_s_) : 0.0;
  last_cycles_ = cycles;
  last_time_s_ = now_s;
  return rate;
}

void diagnoseLoop(const LoopDiagnostics& in, diagnostic_updater::DiagnosticStatusWrapper& st) {
  const loop::LoopSummary& l = in.loop;
  if (l.late_fraction > kLateFractionWarn) st.summary(DiagnosticStatus::WARN, "cycles start late");
  else st.summary(DiagnosticStatus::OK, "running");
  st.add("target rate [Hz]", in.target_rate_hz);
  st.add("measured rate [Hz]", in.measured_rate_hz);
  st.add("cycles", l.cycles);
  st.add("overruns (deadlines skipped)", l.skipped);
  st.add("cycles starting > 250 us late", l.late_250us);
  st.add("lateness p50/p99/max [us]", slashed(l.lateness.p50_us, l.lateness.p99_us, l.lateness.max_us));
  st.add("work p50/p99/max [us]", slashed(l.work.p50_us, l.work.p99_us, l.work.max_us));
  st.add("cmd_vel to CAN p50/p99 [us]", slashed(l.cmd_latency.p50_us, l.cmd_latency.p99_us));
  st.add("SCHED_FIFO", in.realtime.sched_fifo ? "yes" : "no");
  st.add("memory locked (mlockall)", in.memory_locked ? "yes" : "no");
  st.add("pinned to CPU", in.realtime.pinned_cpu >= 0 ? std::to_string(in.realtime.pinned_cpu) : std::string("no"));
  st.add("busy wait [us]", in.busy_wait_us);
  st.add("phase-space messages published", in.phase_space_published);
}

void diagnoseBus(const NodeSnapshot& s, const std::string& interface, const can::TransportStats& transport,
                 diagnostic_updater::DiagnosticStatusWrapper& st) {
  if (!s.valid) {
    st.summary(DiagnosticStatus::WARN, "no cycle yet");
    return;
  }
  if (s.result.bus_state == master::BusState::kFault) {
    std::string why;
    master::CanMaster::describeFault(s.wheels.data(), s.wheel_count, s.transport_fault, why);
    st.summary(DiagnosticStatus::ERROR, "fault: " + why);
  } else if (s.result.bus_state == master::BusState::kStarting) {
    st.summary(DiagnosticStatus::WARN, "starting: drives not all Operation enabled");
  } else {
    st.summary(DiagnosticStatus::OK, "operational");
  }
  st.add("interface", interface);
  st.add("bus state", master::toString(s.result.bus_state));
  st.add("frames received", s.rx.frames);
  st.add("frames ignored (bad flags/unknown id/bad dlc/bad value)",
         std::to_string(s.rx.bad_flags) + "/" + std::to_string(s.rx.unknown_id) + "/" + std::to_string(s.rx.bad_dlc) +
             "/" + std::to_string(s.rx.bad_value));
  st.add("SYNC sent", s.tx.sync);
  st.add("RPDO1 sent", s.tx.rpdo1);
  st.add("NMT sent", s.tx.nmt);
  st.add("send errors", s.tx.send_errors);
  st.add("transport bus-off", transport.bus_off ? "yes" : "no");
}

void diagnoseCommand(const NodeSnapshot& s, std::uint64_t rejected_commands,
                     diagnostic_updater::DiagnosticStatusWrapper& st) {
  const master::DriveMode mode = s.valid ? s.result.mode : master::DriveMode::kStarting;
  const bool fine = mode == master::DriveMode::kDriving || mode == master::DriveMode::kWaitingForCommand ||
                    mode == master::DriveMode::kTimeoutStop;
  const bool error = mode == master::DriveMode::kFaultStop || mode == master::DriveMode::kSupportStop;
  const int level = error                                  ? DiagnosticStatus::ERROR
                    : fine                                 ? DiagnosticStatus::OK
                                                           : DiagnosticStatus::WARN;
  st.summary(level, master::toString(mode));
  st.add("mode", master::toString(mode));
  st.add("commands rejected (NaN/Inf/absurd)", rejected_commands);
  st.add("command age [s]", s.result.command_age_s);
  st.add("lambda", s.result.limiter.reserves.lambda);
  st.add("sigma", s.result.limiter.reserves.sigma);
  st.add("odometry x, y [m], yaw [rad]",
         std::to_string(s.odom.x_m) + ", " + std::to_string(s.odom.y_m) + ", " + std::to_string(s.odom.yaw_rad));
}

void diagnoseWheel(const master::WheelFeedback& w, diagnostic_updater::DiagnosticStatusWrapper& st,
                   const master::DriveIdentity* identity) {
  static const char* const kStates[] = {"Not ready to switch on", "Switch on disabled", "Ready to switch on",
                                        "Switched on", "Operation enabled", "Quick stop active",
                                        "Fault reaction active", "Fault"};
  const char* state = w.has_tpdo1 ? kStates[w.drive_state] : "no feedback";
  if (w.faults != master::kFaultNone) st.summary(DiagnosticStatus::ERROR, std::string("fault, ") + state);
  else if (w.has_tpdo1 && w.drive_state == KIWI_CO402_OPERATION_ENABLED) st.summary(DiagnosticStatus::OK, state);
  else st.summary(DiagnosticStatus::WARN, state);
  st.add("drive state", state);
  st.add("statusword", hex("0x%04X", w.statusword));
  st.add("fault bits", hex("0x%02X", w.fault_bits));
  st.add("last EMCY code", hex("0x%04X", w.last_emcy_code));
  st.add("EMCY count", w.emcy_count);
  st.add("NMT state (heartbeat)", hex("0x%02X", w.nmt_state));
  st.add("heartbeat lost", (w.faults & master::kFaultHeartbeatLost) ? "yes" : "no");
  st.add("fault resets sent", w.fault_resets_sent);
  st.add("reference [m/s]", w.reference_rim_speed_mps);
  st.add("measured [m/s]", w.rim_speed_mps);
  st.add("current [A]", w.current_A);
  st.add("bus voltage [V]", w.bus_voltage_V);
  st.add("target velocity sent [drive unit]", w.target_velocity_sent);  // 0x60FF as on the wire
  // A drive that booted again while the node ran (CanMaster::enableRecommissioning)
  st.add("re-commissioned", w.recommissionings);
  st.add("re-commissioning", w.recommissioning ? "in progress" : "no");
  st.add("re-commissioning failures", w.recommission_failures);
  if (w.recommission_failures != 0) st.add("re-commissioning error", std::string(w.recommission_error));
  if (identity != nullptr && identity->identified) {
    // After a re-commissioning what it read: 0x1018 and the device name 0x1008.
    const bool again = w.recommissionings > 0;
    st.add("identity read at", again ? "re-commissioning " + std::to_string(w.recommissionings) : std::string("start-up"));
    st.add("device name", again ? std::string(w.recommissioned_device_name) : identity->device_name);
    st.add("device type", hex("0x%08X", identity->device_type));
    st.add("vendor id", hex("0x%08X", again ? w.recommissioned_vendor_id : identity->vendor_id));
    st.add("product code", hex("0x%08X", again ? w.recommissioned_product_code : identity->product_code));
    st.add("revision", hex("0x%08X", again ? w.recommissioned_revision : identity->revision));
    st.add("serial number", hex("0x%08X", again ? w.recommissioned_serial : identity->serial));
    st.add("heartbeat period [ms]", identity->heartbeat_period_ms);
    if (identity->supported_modes != 0) st.add("supported drive modes", hex("0x%08X", identity->supported_modes));
  }
}

const char* toString(estimation::ImuState state) {
  switch (state) {
    case estimation::ImuState::kNone: return "none";
    case estimation::ImuState::kOk: return "ok";
    case estimation::ImuState::kStale: return "stale";
  }
  return "?";
}

void diagnoseFriction(const FrictionDiagnostics& in, diagnostic_updater::DiagnosticStatusWrapper& st) {
  const estimation::EstimatorStatus& e = in.estimator;
  const std::string in_use = "mu in use " + formatNumber(e.friction_in_use) + " (configured " +
                             formatNumber(e.friction_configured) + ", estimate " + formatNumber(e.friction_estimate) + ")";
  if (!in.use_imu) {
    st.summary(DiagnosticStatus::OK, "use_imu false: encoder-only limits, " + in_use);
  } else if (e.imu == estimation::ImuState::kOk) {
    if (e.slip_detected) st.summary(DiagnosticStatus::WARN, "slip detected: " + in_use);
    else if (!in.settings.friction_estimation) st.summary(DiagnosticStatus::OK, "friction_estimation false: " + in_use);
    else st.summary(DiagnosticStatus::OK, "IMU ok: " + in_use);
  } else if (in.imu.last_was_refused) {
    st.summary(DiagnosticStatus::WARN, "IMU samples refused (" + in.imu.last_refusal + "): encoder-only limits");
  } else if (e.imu == estimation::ImuState::kStale) {
    st.summary(DiagnosticStatus::WARN, "IMU stale: encoder-only limits");
  } else {
    st.summary(DiagnosticStatus::WARN, "no IMU: encoder-only limits");
  }
  st.add("mu configured", e.friction_configured);
  st.add("mu estimate", e.friction_estimate);
  st.add("mu in use (before friction_safety)", e.friction_in_use);
  st.add("friction_safety", in.settings.friction_safety);
  st.add("mu usable (in use x friction_safety)", e.friction_in_use * in.settings.friction_safety);
  st.add("friction estimation", in.settings.friction_estimation ? "on" : "off");
  st.add("recovery rate [1/s]", in.settings.friction_recovery_rate_per_s);
  st.add("slip detected", e.slip_detected ? "yes" : "no");
  std::string wheels;
  for (int i = 0; i < 8; ++i)
    if (e.slipping_wheels & (1u << i)) wheels += (wheels.empty() ? "" : ", ") + std::to_string(i + 1);
  st.add("slipping wheels", !wheels.empty() ? wheels : e.slip_detected ? std::string("not attributable") : std::string("none"));
  st.add("slip detections", e.detections);
  st.add("detector armed", e.armed ? "yes" : "no");  // warmed up and consistent: it may flag slips
  st.add("IMU", in.use_imu ? toString(e.imu) : "off (use_imu false)");
  st.add("IMU samples received", in.imu.received);
  st.add("IMU samples used", e.samples_used);
  st.add("IMU samples refused (node checks)", in.imu.refused);
  st.add("IMU samples refused (estimator)", e.samples_refused);
  st.add("IMU mount", in.imu.mount.empty() ? std::string("none yet") : in.imu.mount);
  st.add("IMU last refusal", in.imu.last_refusal.empty() ? std::string("none") : in.imu.last_refusal);
}

std::string wheelStatusName(int i, int node_id) {
  return "wheel " + std::to_string(i + 1) + " amplifier (node " + std::to_string(node_id) + ")";
}

}  // namespace node
}  // namespace kiwi_controller
