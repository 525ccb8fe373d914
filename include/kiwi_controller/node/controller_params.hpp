// Parameters of kiwi_controller_node (docs/node.md): the node's own, each checked with its
// own message, and the robot's, from the URDF (robot_description) and the robot YAML
// (~robot), YAML overriding URDF, with a record of where each value came from.
#pragma once

#include "kiwi_controller/core/robot_config.hpp"
#include "kiwi_controller/estimation/slip_estimator.hpp"
#include "kiwi_controller/master/bus_load.hpp"
#include "kiwi_controller/master/can_master.hpp"
#include "kiwi_controller/master/drive_commissioning.hpp"
#include "kiwi_controller/master/drive_controller.hpp"
#include "kiwi_controller/phase_space/phase_space_markers.hpp"

#include <ros/node_handle.h>

#include <array>
#include <map>
#include <string>
#include <vector>

namespace kiwi_controller {

/// The node's parameters. Each field's name is its ROS parameter's (`~control_rate_hz`);
/// the master's and the drive controller's are their own structs, defaults included.
struct NodeParams {
  /// control_rate_hz, cmd_vel_timeout_s, absurd_command_factor, tracking_tolerance_mps
  master::DriveControllerConfig drive;
  /// node_ids, heartbeat_timeout_s, fault_reset_retry_s, drive_profile (profile),
  /// feedback_tpdo2_divider (tpdo2_sync_divider); per wheel
  /// the parameters encoder_counts_per_rev, motor_direction and drive_velocity_unit_rad_s (scaling[i]). The robot's wheel radius and
  /// gear ratio are added by makeMasterConfig.
  master::MasterConfig master;
  std::string can_interface = "can0";
  /// The bus's bitrate [bit/s] for the bus-load check (master/bus_load.hpp); 0 = not checked.
  /// A `?bitrate=` in can_interface sets it (bitrateFromInterface).
  double can_bitrate_bps = 1e6;
  double can_bus_load_limit = 0.8;             ///< refuse a worst-case load above this fraction
  /// Every frame on the bus a CAN FD frame with bit-rate switch (can/fd_framing_transport.h);
  /// the bus-load check then counts FD frames with the data phase at can_data_bitrate_bps.
  bool can_fd = false;
  /// With can_fd: the data phase's bitrate [bit/s] (can_bitrate_bps..8 M). A `?bitrate=` in
  /// can_interface sets it when not set: `&dbitrate=`'s, else the bitrate (no data phase
  /// of its own) (dataBitrateFromInterface).
  double can_data_bitrate_bps = 4e6;
  /// Identify and configure the drives by SDO before the loop starts (master/drive_commissioning.hpp):
  /// drive_heartbeat_period_ms, drive_sdo_timeout_s, drive_boot_timeout_s, drive_vendor_ids,
  /// drive_product_codes. false = no SDO (drives without an SDO server).
  bool drive_commissioning = true;
  master::CommissioningConfig commissioning;
  double publish_rate_hz = 50.0;               ///< odom, tf, wheel_states
  double limits_publish_rate_hz = 50.0;        ///< 0 = every control cycle
  std::string odom_frame = "odom";
  std::string base_frame = "base_link";
  bool publish_tf = true;
  /// The limiter's mass, CoG and I_z follow the URDF's moving joints (joint_states) and the
  /// payloads (kiwi_controller/payload); false = the start-up model throughout.
  bool live_mass_properties = true;
  /// The IMU slip detector's friction estimate lowers the limiter's μ (docs/estimation.md);
  /// false = the configured μ throughout (the detector still runs and reports).
  bool friction_estimation = true;
  /// μ̂'s climb back towards the configured μ while no slip is seen [1/s].
  double friction_recovery_rate_per_s = 0.02;
  double imu_timeout_s = 0.05;                 ///< no IMU sample for longer: stale, encoder-only
  std::array<double, 6> pose_covariance_diagonal{{1e-3, 1e-3, 1e6, 1e6, 1e6, 1e-2}};
  std::array<double, 6> twist_covariance_diagonal{{1e-3, 1e-3, 1e6, 1e6, 1e6, 1e-2}};
  int realtime_priority = 0;                   ///< SCHED_FIFO priority of the loop; 0 = none
  bool lock_memory = true;                     ///< mlockall(MCL_CURRENT | MCL_FUTURE) at start-up
  int loop_cpu = -1;                           ///< pin the control loop to this CPU; -1 = any
  double busy_wait_us = 0.0;                   ///< spin this long before each deadline
  double phase_space_rate_hz = 5.0;            ///< kiwi_controller/phase_space (only while subscribed); 0 = off
  /// Where the phase-space panel is drawn: phase_space_frame, phase_space_origin_m,
  /// phase_space_flat, phase_space_columns, phase_space_scale (robot_frame_id = base_frame).
  PhaseSpaceMarkerOptions phase_space;
  std::vector<std::string> wheel_joints = {"wheel_1_joint", "wheel_2_joint", "wheel_3_joint"};
  std::string timing_report_path;              ///< written at shutdown when set
};

struct NodeParamsResult {
  NodeParams params;
  std::vector<std::string> errors;     ///< one line per bad parameter
  std::vector<std::string> log_lines;  ///< "control_rate_hz = 100 Hz (default)", for the start-up log
  bool ok() const { return errors.empty(); }
};

/// Reads every node parameter from the private handle `pnh`: types and list lengths are
/// checked here, ranges by validate(). A parameter set under its name from before the units
/// were in the names (`control_rate`) is refused with its new name.
NodeParamsResult loadNodeParams(const ros::NodeHandle& pnh);

/// A `?bitrate=N` in a udp:// can_interface is the bus's bitrate (the userspace bus models it,
/// docs/can_transport.md), so the start-up bus-load check uses it too: can_bitrate_bps takes
/// N when it was not set; set to another value (0 included) it is refused. Returns the
/// reason (without the parameter's name), "" when they agree or the interface has no bitrate.
std::string bitrateFromInterface(const std::string& can_interface, bool can_bitrate_bps_set, double& can_bitrate_bps);
/// The same for can_data_bitrate_bps and the URL's data phase: `&dbitrate=D` (D), or a
/// `?bitrate=N` without one (N: BRS frames' data at the bitrate).
std::string dataBitrateFromInterface(const std::string& can_interface, bool can_data_bitrate_bps_set,
                                     double& can_data_bitrate_bps);

/// The range checks, each in one place: the drive controller's (master::validate), then the
/// node's own fields. One line per bad parameter, "control_rate_hz: must be …" (the
/// parameter's name without the node's namespace); empty when all are usable.
std::vector<std::string> validate(const NodeParams& params);

/// The start-up friction settings: the robot's μ and friction_safety, the node's
/// friction_estimation and friction_recovery_rate_per_s.
estimation::FrictionSettings makeFrictionSettings(const NodeParams& node, const RobotParams& robot);
/// The estimator's tuning: its defaults with the node's imu_timeout_s.
estimation::EstimatorConfig makeEstimatorConfig(const NodeParams& node);
/// estimation::validateFrictionSettings of makeFrictionSettings (the check dynamic_reconfigure
/// uses too); empty when usable.
std::string validateFriction(const NodeParams& node, const RobotParams& robot);

/// master::validate of the master's whole configuration (makeMasterConfig), its field named
/// as the node's parameter ("scaling[1].direction: …" → "motor_direction[1]: …"); empty
/// when usable.
std::string validateMaster(const master::MasterConfig& config);

struct RobotParamsResult {
  RobotParams params;
  std::string error;                   ///< one line naming the parameter, or empty
  std::vector<std::string> log_lines;  ///< where each robot value came from
  bool ok() const { return error.empty(); }
};

/// Robot parameters from `urdf_xml` (empty: none) and the robot YAML tree `yaml_flat`
/// (keys "robot.…", empty: none). `yaml_param_name` is the resolved ~robot name for
/// messages ("/kiwi_controller/robot"). Values in the YAML override the URDF's.
RobotParamsResult mergeRobotParams(const std::string& urdf_xml, const FlatConfig& yaml_flat,
                                   const std::string& yaml_param_name, const std::vector<std::string>& wheel_joints,
                                   const std::string& base_link);

/// Reads robot_description (through `nh`) and ~robot (through `pnh`) and merges them.
RobotParamsResult loadRobotParams(const ros::NodeHandle& nh, const ros::NodeHandle& pnh,
                                  const std::vector<std::string>& wheel_joints, const std::string& base_link);

/// The master's configuration: the node's, with the robot's wheel radii and gear ratio and
/// a feedback timeout of five control periods (at least 20 ms).
master::MasterConfig makeMasterConfig(const NodeParams& node, const RobotParams& robot);

/// The cyclic frames the node's configuration puts on the bus, for the bus-load check
/// (master/bus_load.hpp): one RPDO1 (and with force limits one RPDO3) per wheel, SYNC, the
/// amplifiers' TPDO1 and TPDO2 on every SYNC, their 100 ms heartbeats.
master::BusTrafficConfig makeBusTraffic(const NodeParams& node, const master::MasterConfig& master);
/// The master sends the force budget each cycle (force_limits and a rated torque for every wheel).
bool forceBudgetOn(const NodeParams& node, const master::MasterConfig& master);

}  // namespace kiwi_controller
