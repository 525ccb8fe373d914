# kiwi_controller_node parameters (docs/node.md), loaded into the node's private namespace.
# Units are in the names (_hz, _s, _mps, _us); the names without them are refused.
control_rate_hz: 100.0       # [Hz] control loop, SYNC and RPDO rate
cmd_vel_timeout_s: 0.5       # [s] older cmd_vel -> stop at the largest safe deceleration
absurd_command_factor: 10.0  # cmd_vel beyond this x the robot's top speed is rejected
tracking_tolerance_mps: 0.05 # [m/s rim] measured twist used by the limiter beyond this deviation
force_limits: true           # each wheel's force budget to its amplifier (RPDO3); false = speeds only
force_limit_friction_fraction: 0.9 # clamp at 0.9 mu x load for every force combination (docs/node.md)
fault_aware_braking: true    # a fault stop asks no force of an unpowered wheel and stops the powered rims (docs/node.md, Force limits)
can_fd: false                # true: every frame a CAN FD frame with bit-rate switch (docs/node.md); the bus must carry FD
node_ids: [1, 2, 3]          # CANopen node id of wheel 1, 2, 3
heartbeat_timeout_s: 0.3     # [s] no heartbeat for longer -> fault (3 x the 100 ms period)
fault_reset_retry_s: 0.2     # [s] fault reset edge retried at this period while in Fault
encoder_counts_per_rev: 16384 # quadrature increments per motor revolution (a 4096-line encoder); must match the amplifiers (config/sim.yaml in simulation)
motor_direction: [1, 1, 1]   # -1 for a motor mounted reversed
publish_rate_hz: 50.0        # [Hz] odom, tf, wheel_states
limits_publish_rate_hz: 50.0 # [Hz] kiwi_controller/limits; 0 = every control cycle
odom_frame: odom
base_frame: base_link
publish_tf: true
# Diagonal of the odometry covariances (x, y, z, roll, pitch, yaw); planar robot: z, roll
# and pitch are not estimated (1e6). See docs/node.md "Odometry".
pose_covariance_diagonal: [0.001, 0.001, 1000000.0, 1000000.0, 1000000.0, 0.01]
twist_covariance_diagonal: [0.001, 0.001, 1000000.0, 1000000.0, 1000000.0, 0.01]
realtime_priority: 0         # SCHED_FIFO priority of the control loop (0 = normal)
lock_memory: true            # mlockall: the loop's pages stay resident (docs/node.md "Timing")
loop_cpu: -1                 # pin the control loop to this CPU (-1 = any; no gain measured on the 2-core VM)
busy_wait_us: 100            # [us] spin before each deadline: absorbs the wake-up latency; costs 100 us of CPU per period
phase_space_rate_hz: 5.0     # [Hz] kiwi_controller/phase_space markers, only while subscribed (0 = off)
wheel_joints: [wheel_1_joint, wheel_2_joint, wheel_3_joint]

# The robot values a URDF has no element for (used with robot_description from
# config/ethon.urdf, which gives the wheel layout, wheel radius, mass, inertia and CoG).
# Same values as config/ethon.yaml.
robot:
  max_wheel_speed: 1.0
  friction_coefficient: 0.26
  friction_safety: 0.58
  gravity: 9.81
  motor: {voltage: 24.0, speed_constant: 0.2, armature_resistance: 1.5, gear_ratio: 1.0, current_limit: 6.0, rated_torque: 1.2}
