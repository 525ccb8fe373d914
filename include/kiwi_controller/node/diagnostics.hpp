// The node's /diagnostics, as functions of the loop's statistics and the snapshot (no ROS
// master, no updater): "control loop", "CAN bus", "command", "friction" and one per amplifier.
#pragma once

#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/estimation/estimation_types.hpp"
#include "kiwi_controller/loop/control_loop.hpp"
#include "kiwi_controller/master/drive_commissioning.hpp"
#include "kiwi_controller/loop/realtime.hpp"
#include "kiwi_controller/node/drive_cycle.hpp"
#include "kiwi_controller/node/imu_input.hpp"

#include <diagnostic_updater/DiagnosticStatusWrapper.h>

#include <cstdint>
#include <string>

namespace kiwi_controller {
namespace node {

/// A loop's late fraction above this (0.1 % of deadlines) makes "control loop" WARN.
constexpr double kLateFractionWarn = 0.001;

/// What "control loop" reports.
struct LoopDiagnostics {
  loop::LoopSummary loop;
  double target_rate_hz = 0.0;
  double measured_rate_hz = 0.0;
  loop::RealtimeStatus realtime;  ///< as it took effect (pinned_cpu −1 = not pinned)
  bool memory_locked = false;
  double busy_wait_us = 0.0;
  std::uint64_t phase_space_published = 0;
};

/// Cycles per second between two calls (0 on the first).
class CycleRateMeter {
 public:
  double update(std::uint64_t cycles, double now_s);

 private:
  std::uint64_t last_cycles_ = 0;
  double last_time_s_ = -1.0;
};

void diagnoseLoop(const LoopDiagnostics& in, diagnostic_updater::DiagnosticStatusWrapper& st);
/// ERROR naming the faulted wheel, WARN while starting or before the first cycle, else OK.
void diagnoseBus(const NodeSnapshot& s, const std::string& interface, const can::TransportStats& transport,
                 diagnostic_updater::DiagnosticStatusWrapper& st);
/// The drive mode: ERROR in fault stop and support stop, OK driving / waiting / timeout stop, else WARN.
void diagnoseCommand(const NodeSnapshot& s, std::uint64_t rejected_commands, diagnostic_updater::DiagnosticStatusWrapper& st);
/// One amplifier: ERROR with a fault, OK in Operation enabled, else WARN.
/// With `identity` (from the start-up commissioning) also the drive's identity objects.
void diagnoseWheel(const master::WheelFeedback& w, diagnostic_updater::DiagnosticStatusWrapper& st,
                   const master::DriveIdentity* identity = nullptr);
/// What "friction" reports: the estimator's state from the loop, the settings in use (the
/// YAML's or the last valid dynamic_reconfigure set) and what the node did with imu/data
/// (`imu.last_was_refused` only while messages still arrive: a topic that stopped is stale).
struct FrictionDiagnostics {
  bool use_imu = true;
  estimation::EstimatorStatus estimator;
  estimation::FrictionSettings settings;
  ImuInputStats imu;
};

/// WARN while slip is detected, and whenever the limits are encoder-only although an IMU
/// was asked for: no IMU, a stale one, or its samples refused ("IMU stale: encoder-only
/// limits"); else OK (use_imu false: OK, encoder-only by choice).
void diagnoseFriction(const FrictionDiagnostics& in, diagnostic_updater::DiagnosticStatusWrapper& st);
/// "none", "ok", "stale".
const char* toString(estimation::ImuState state);

/// "wheel 1 amplifier (node 1)": the name of wheel i's (0-based) status.
std::string wheelStatusName(int i, int node_id);

}  // namespace node
}  // namespace kiwi_controller
