// The node's range checks without a roscore: each in one place (the drive controller's and
// the master's validate, the node's own fields), one line naming the parameter; the
// defaults are the master's structs'; the master's configuration from node + robot.
#include "kiwi_controller/node/controller_params.hpp"
#include "support/ethon_model.hpp"

#include <gtest/gtest.h>

#include <functional>

using namespace kiwi_controller;

TEST(NodeValidate, DefaultsAreTheMastersAndPass) {
  const NodeParams p;
  const master::MasterConfig m;
  const master::DriveControllerConfig d;
  EXPECT_EQ(p.master.node_ids, (std::vector<std::uint8_t>{1, 2, 3}));
  EXPECT_EQ(p.master.node_ids, m.node_ids);
  ASSERT_EQ(p.master.scaling.size(), 3u);
  EXPECT_EQ(p.master.scaling[2].encoder_counts_per_rev, 4096.0);
  EXPECT_EQ(p.master.scaling[2].direction, 1.0);
  EXPECT_EQ(p.master.heartbeat_timeout_s, 0.3);
  EXPECT_EQ(p.master.profile, master::DriveProfile::kKiwi);
  EXPECT_EQ(p.master.scaling[0].velocity_unit_rad_s, 0.001);
  EXPECT_EQ(p.master.fault_reset_retry_s, 0.2);
  EXPECT_EQ(p.drive.control_rate_hz, d.control_rate_hz);
  EXPECT_EQ(p.drive.control_rate_hz, 100.0);
  EXPECT_EQ(p.drive.cmd_vel_timeout_s, 0.5);
  EXPECT_EQ(p.drive.absurd_command_factor, 10.0);
  EXPECT_EQ(p.drive.tracking_tolerance_mps, 0.05);
  EXPECT_TRUE(validate(p).empty());
  EXPECT_EQ(validateMaster(p.master), "");
  EXPECT_TRUE(p.friction_estimation);
  EXPECT_EQ(p.friction_recovery_rate_per_s, 0.02);
  EXPECT_EQ(p.imu_timeout_s, 0.05);
}

TEST(NodeValidate, FrictionSettingsComeFromTheRobotAndTheNodeWithOneCheck) {
  NodeParams node;
  node.friction_recovery_rate_per_s = 0.05;
  node.friction_estimation = false;
  node.imu_timeout_s = 0.08;
  RobotParams robot;
  robot.friction_coefficient = 0.26;
  robot.friction_safety = 0.58;
  const estimation::FrictionSettings s = makeFrictionSettings(node, robot);
  EXPECT_EQ(s.friction_coefficient, 0.26);
  EXPECT_EQ(s.friction_safety, 0.58);
  EXPECT_EQ(s.friction_recovery_rate_per_s, 0.05);
  EXPECT_FALSE(s.friction_estimation);
  EXPECT_EQ(makeEstimatorConfig(node).imu_timeout_s, 0.08);
  EXPECT_EQ(validateFriction(node, robot), "");
  robot.friction_safety = 1.2;
  EXPECT_EQ(validateFriction(node, robot),
            "friction_safety: must be within (0, 1], the fraction of mu the limiter may use (got 1.2)");
}

TEST(NodeValidate, EachBadValueGivesOneLineNamingItsParameter) {
  struct Case {
    std::function<void(NodeParams&)> edit;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {[](NodeParams& p) { p.drive.control_rate_hz = 0; }, "control_rate_hz: must be within 1..2000 Hz (got 0)"},
      {[](NodeParams& p) { p.drive.control_rate_hz = 2500; }, "control_rate_hz: must be within 1..2000 Hz (got 2500)"},
      {[](NodeParams& p) { p.drive.control_rate_hz = NAN; }, "control_rate_hz: must be within 1..2000 Hz (got nan)"},
      {[](NodeParams& p) { p.drive.cmd_vel_timeout_s = -0.5; }, "cmd_vel_timeout_s: must be > 0 s (got -0.5)"},
      {[](NodeParams& p) { p.drive.cmd_vel_timeout_s = 0.001; },
       "cmd_vel_timeout_s: must be at least two control periods (0.02 s at control_rate_hz 100) (got 0.001)"},
      {[](NodeParams& p) { p.drive.tracking_tolerance_mps = -1; }, "tracking_tolerance_mps: must be >= 0 m/s (got -1)"},
      {[](NodeParams& p) { p.drive.absurd_command_factor = 0.5; }, "absurd_command_factor: must be >= 1 (got 0.5)"},
      {[](NodeParams& p) { p.publish_rate_hz = 0; }, "publish_rate_hz: must be within 0.1..1000 Hz (got 0)"},
      {[](NodeParams& p) { p.limits_publish_rate_hz = -1; }, "limits_publish_rate_hz: must be within 0..2000 Hz (got -1)"},
      {[](NodeParams& p) { p.phase_space_rate_hz = 101; }, "phase_space_rate_hz: must be within 0..100 Hz (got 101)"},
      {[](NodeParams& p) { p.realtime_priority = 100; }, "realtime_priority: must be within 0..99 (SCHED_FIFO) (got 100)"},
      {[](NodeParams& p) { p.loop_cpu = -2; }, "loop_cpu: must be within -1..1023 (got -2)"},
      {[](NodeParams& p) { p.busy_wait_us = 1001; }, "busy_wait_us: must be within 0..1000 us (got 1001)"},
      {[](NodeParams& p) {
         p.drive.control_rate_hz = 2000;
         p.drive.cmd_vel_timeout_s = 0.5;
         p.busy_wait_us = 600;
       },
       "busy_wait_us: must be shorter than one control period (500 us) (got 600)"},
      {[](NodeParams& p) { p.pose_covariance_diagonal[5] = -1; }, "pose_covariance_diagonal[5]: must be >= 0 (got -1)"},
      {[](NodeParams& p) { p.wheel_joints.pop_back(); }, "wheel_joints: expected 3 names, a kiwi robot's (got 2)"},
      {[](NodeParams& p) { p.friction_recovery_rate_per_s = -0.1; },
       "friction_recovery_rate_per_s: must be within [0, 10] 1/s (got -0.1)"},
      {[](NodeParams& p) { p.imu_timeout_s = 0.0; }, "imu_timeout_s: must be within 0.005..1 s (got 0)"},
      {[](NodeParams& p) {
         p.master.profile = master::DriveProfile::kCia402;
         p.drive_commissioning = false;
       },
       "drive_profile: 'cia402' needs drive_commissioning true (its PDOs are mapped by SDO at start-up)"},
  };
  for (const Case& c : cases) {
    NodeParams p;
    c.edit(p);
    const std::vector<std::string> errors = validate(p);
    ASSERT_EQ(errors.size(), 1u) << c.expected;
    EXPECT_EQ(errors[0], c.expected);
  }
  // Two bad parameters: two lines, the drive controller's first.
  NodeParams two;
  two.drive.control_rate_hz = -5;
  two.publish_rate_hz = -5;
  EXPECT_EQ(validate(two), (std::vector<std::string>{"control_rate_hz: must be within 1..2000 Hz (got -5)",
                                                     "publish_rate_hz: must be within 0.1..1000 Hz (got -5)"}));
}

TEST(NodeValidate, MasterErrorsNameTheNodesParameters) {
  struct Case {
    std::function<void(master::MasterConfig&)> edit;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {[](master::MasterConfig& m) { m.node_ids = {1, 1, 3}; }, "node_ids[1]: 1 used twice"},
      {[](master::MasterConfig& m) { m.node_ids[2] = 128; }, "node_ids[2]: 128 outside 1..127"},
      {[](master::MasterConfig& m) { m.heartbeat_timeout_s = 0; }, "heartbeat_timeout_s: must be within 0.01..10 s (got 0)"},
      {[](master::MasterConfig& m) { m.fault_reset_retry_s = 20; }, "fault_reset_retry_s: must be within 0.01..10 s (got 20)"},
      {[](master::MasterConfig& m) {
         for (auto& s : m.scaling) s.encoder_counts_per_rev = 0.5;
       },
       "encoder_counts_per_rev: must be an integer >= 1 (got 0.5)"},
      {[](master::MasterConfig& m) { m.scaling[1].direction = 2; }, "motor_direction[1]: must be +1 or -1 (got 2)"},
      {[](master::MasterConfig& m) {
         m.profile = master::DriveProfile::kCia402;
         m.scaling[2].velocity_unit_rad_s = -1;
       },
       "drive_velocity_unit_rad_s[2]: must be within 1e-9..1000 rad/s per unit (got -1)"},
      {[](master::MasterConfig& m) { m.scaling[0].velocity_unit_rad_s = 0.10471975511965977; },
       "drive_velocity_unit_rad_s[0]: the kiwi profile's 0x60FF is 0.001 rad/s (set the cia402 profile for another unit) "
       "(got 0.10472)"},
  };
  for (const Case& c : cases) {
    NodeParams p;
    c.edit(p.master);
    EXPECT_EQ(validateMaster(p.master), c.expected);
  }
}

TEST(NodeValidate, MasterConfigTakesTheRobotsRadiusAndGearAndFiveControlPeriods) {
  const RobotModel model = kiwi_test::ethonModel();
  NodeParams p;
  p.master.scaling[0].direction = -1;
  p.master.heartbeat_timeout_s = 0.5;
  p.drive.control_rate_hz = 1000;
  master::MasterConfig m = makeMasterConfig(p, model.params);
  ASSERT_EQ(m.scaling.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(m.scaling[i].wheel_radius_m, model.params.wheels[i].radius_m);
    EXPECT_EQ(m.scaling[i].gear_ratio, model.params.motor.gear_ratio);
  }
  EXPECT_EQ(m.scaling[0].direction, -1.0);
  EXPECT_EQ(m.heartbeat_timeout_s, 0.5);
  EXPECT_DOUBLE_EQ(m.feedback_timeout_s, 0.02);  // 5 ms, raised to the 20 ms floor
  p.drive.control_rate_hz = 100;
  EXPECT_DOUBLE_EQ(makeMasterConfig(p, model.params).feedback_timeout_s, 0.05);
  EXPECT_EQ(validateMaster(m), "");
}

TEST(NodeValidate, BitrateComesFromTheInterfaceOrMustAgreeWithIt) {
  const std::string url = "udp://239.255.0.1:30000?bitrate=125000";
  double bps = 1e6;  // the default, not set: the interface's bitrate is taken
  EXPECT_EQ(bitrateFromInterface(url, false, bps), "");
  EXPECT_EQ(bps, 125000.0);
  bps = 125000.0;  // set to the same value: fine
  EXPECT_EQ(bitrateFromInterface(url, true, bps), "");
  EXPECT_EQ(bps, 125000.0);
  bps = 250000.0;  // set to another value: refused, the value kept
  EXPECT_EQ(bitrateFromInterface(url, true, bps),
            "250000 bit/s disagrees with can_interface 'udp://239.255.0.1:30000?bitrate=125000' (125000 bit/s): set one "
            "of them, or both the same");
  EXPECT_EQ(bps, 250000.0);
  bps = 0.0;  // "not checked" on a bus that has a bitrate: refused too
  EXPECT_EQ(bitrateFromInterface(url, true, bps),
            "0 bit/s disagrees with can_interface 'udp://239.255.0.1:30000?bitrate=125000' (125000 bit/s): set one of "
            "them, or both the same");
  bps = 1e6;
  EXPECT_EQ(bitrateFromInterface(url, true, bps),
            "1000000 bit/s disagrees with can_interface 'udp://239.255.0.1:30000?bitrate=125000' (125000 bit/s): set "
            "one of them, or both the same");
  bps = 125000.5;
  EXPECT_EQ(bitrateFromInterface(url, true, bps),
            "125000.5 bit/s disagrees with can_interface 'udp://239.255.0.1:30000?bitrate=125000' (125000 bit/s): set "
            "one of them, or both the same");
  // No bitrate in the interface, SocketCAN, or a URL openTransport will refuse: unchanged.
  for (const std::string other : {"udp://239.255.0.1:30000", "can0", "udp://239.255.0.1:30000?bitrate=abc"}) {
    bps = 500000.0;
    EXPECT_EQ(bitrateFromInterface(other, true, bps), "") << other;
    EXPECT_EQ(bitrateFromInterface(other, false, bps), "") << other;
    EXPECT_EQ(bps, 500000.0) << other;
  }
}

// can_fd: the data phase's bitrate from `&dbitrate=` (or the bitrate without one) or agreeing
// with it; its range; the start-up check with FD frames: 1 kHz with the force budget refused
// on classical 1 Mbit/s (122.2 %, at most 653 Hz), within 80 % as CAN FD at 1 / 4 Mbit/s
// (59.2 %, at most 1351 Hz); the line names the FD bus.
TEST(NodeValidate, CanFdDataBitrateAndTheFdBusLoadCheck) {
  double dbps = 4e6;
  EXPECT_EQ(dataBitrateFromInterface("udp://239.255.0.1:30000?bitrate=500000&dbitrate=2000000", false, dbps), "");
  EXPECT_EQ(dbps, 2e6);
  EXPECT_EQ(dataBitrateFromInterface("udp://239.255.0.1:30000?bitrate=500000", false, dbps), "");
  EXPECT_EQ(dbps, 5e5) << "no data phase of its own: BRS frames' data at the bitrate";
  dbps = 4e6;
  EXPECT_EQ(dataBitrateFromInterface("udp://239.255.0.1:30000?bitrate=1000000&dbitrate=2000000", true, dbps),
            "4000000 bit/s disagrees with can_interface 'udp://239.255.0.1:30000?bitrate=1000000&dbitrate=2000000' "
            "(data phase 2000000 bit/s): set one of them, or both the same");
  EXPECT_EQ(dataBitrateFromInterface("udp://239.255.0.1:30000?bitrate=1000000&dbitrate=4000000", true, dbps), "");
  for (const std::string other : {"udp://239.255.0.1:30000", "can0", "udp://239.255.0.1:30000?bitrate=abc"}) {
    dbps = 3e6;
    EXPECT_EQ(dataBitrateFromInterface(other, false, dbps), "") << other;
    EXPECT_EQ(dbps, 3e6) << other;
  }

  NodeParams p;
  EXPECT_FALSE(p.can_fd);
  EXPECT_EQ(p.can_data_bitrate_bps, 4e6);
  p.can_fd = true;
  EXPECT_TRUE(validate(p).empty());
  for (const double bad : {5e5, 9e6}) {
    p.can_data_bitrate_bps = bad;
    const std::vector<std::string> errors = validate(p);
    ASSERT_EQ(errors.size(), 1u) << bad;
    EXPECT_EQ(errors[0], "can_data_bitrate_bps: must be within can_bitrate_bps (1000000)..8000000 bit/s with can_fd (got " +
                             std::string(bad < 1e6 ? "500000" : "9000000") + ")");
  }
  p.can_fd = false;  // not checked without can_fd
  EXPECT_TRUE(validate(p).empty());

  const RobotModel model = kiwi_test::ethonModel();
  NodeParams q;  // the defaults again
  q.drive.control_rate_hz = 1000;
  const master::MasterConfig m = makeMasterConfig(q, model.params);
  const master::BusTrafficConfig classical = makeBusTraffic(q, m);
  EXPECT_EQ(classical.fd_data_ratio, 0.0);
  EXPECT_EQ(master::checkBusLoad(classical, q.can_bitrate_bps, q.can_bus_load_limit),
            "control_rate_hz 1000 Hz on a 1000 kbit/s bus: worst-case load 122.2 % exceeds can_bus_load_limit 80.0 % "
            "(at most 653 Hz fit, kiwi profile)");
  q.can_fd = true;
  const master::BusTrafficConfig fd = makeBusTraffic(q, m);
  EXPECT_EQ(fd.fd_data_ratio, 4.0);
  EXPECT_EQ(master::checkBusLoad(fd, q.can_bitrate_bps, q.can_bus_load_limit), "");
  const master::BusLoad load = master::computeBusLoad(fd, q.can_bitrate_bps, q.can_bus_load_limit);
  EXPECT_NEAR(load.load_worst, 0.592, 0.0005);
  EXPECT_EQ(load.max_control_rate_hz, 1351.0);
  q.drive.control_rate_hz = 1400;
  EXPECT_EQ(master::checkBusLoad(makeBusTraffic(q, m), q.can_bitrate_bps, q.can_bus_load_limit),
            "control_rate_hz 1400 Hz on a 1000 kbit/s CAN FD (data phase 4000 kbit/s) bus: worst-case load 82.9 % "
            "exceeds can_bus_load_limit 80.0 % (at most 1351 Hz fit, kiwi profile)");
  q.can_bitrate_bps = 0;  // no bitrate: not checked, no ratio
  EXPECT_EQ(makeBusTraffic(q, m).fd_data_ratio, 0.0);
}
