# Simulator parameters that are not in the robot YAML (kiwi_sim node: ~sim; kiwi_slip_test:
# --sim). All keys are optional; the values below are the defaults. Physical robot data
# (geometry, mass, inertia, CoG, friction, motor R, kφ, gear, voltage, current limit) come
# from the robot YAML (config/ethon.yaml). See docs/simulator.md.
sim:
  wheel_inertia_kgm2: 1.5e-3     # one wheel + rotor (× gear²) about the axle: a 1 kg, 5 cm omniwheel ≈ 1.25e-3, rotor ≈ 2.5e-4
  physics_rate_hz: 1000          # rigid-body step = amplifier control rate (1000..3000)
  pwm_rate_hz: 20000             # amplifier current loop; electrical sub-steps per physics step = pwm / physics
  motor_inductance_H: 2.0e-3     # armature L (L/R = 1.3 ms with R = 1.5 ohm)
  encoder_counts_per_rev: 16384  # quadrature increments per motor revolution (4096-line encoder)
  first_node_id: 1               # wheel i has CANopen node id first_node_id + i - 1
  initial_pose: [0.0, 0.0, 0.0]  # x, y [m], theta [rad] in odom
  battery:
    open_circuit_voltage_V: 25.2   # 6S Li-ion, full
    internal_resistance_ohm: 0.05  # V_bus = V_oc - R_int * I_supply
  amplifier:
    current_loop_bandwidth_rad_s: 3000  # kp = L*wc, ki = R*wc
    velocity_kp_A_per_rad_s: 8.0        # motor-shaft velocity PI (crossover ~ kp*kphi/J_eff = 25 rad/s for Ethon)
    velocity_ki_A_per_rad: 80.0
    current_limit_A: 0.0                # 0 = robot motor.current_limit (stall current V/R when that is 0 too)
    overcurrent_trip_factor: 1.5        # trip at 1.5 x the current limit
    rpdo_timeout_ms: 100                # amplifier watchdog (0 = off)
  # The floor's true mu by region, in odom [m] (docs/simulator.md, Floor friction): a wheel
  # uses the region its contact point is in; where regions overlap the LAST listed wins;
  # outside every polygon the robot YAML's friction_coefficient. Polygons: >= 3 points, no
  # crossing edges, either orientation; the boundary belongs to the region. Example:
  #   friction_regions:
  #     - {polygon: [[2.0, -1.0], [4.0, -1.0], [4.0, 1.0], [2.0, 1.0]], mu: 0.12}  # wet tiles
  #     - {polygon: [[3.0, -0.2], [3.5, -0.2], [3.5, 0.2]], mu: 0.5}               # a rug on them
  friction_regions: []
  # A MEMS IMU on the base (defaults: TDK ICM-42688-P, docs/simulator.md, IMU). kiwi_sim
  # publishes imu/data (sensor_msgs/Imu) and the static tf base_link -> frame_id.
  imu:
    enabled: true                 # false: no IMU, no imu/data (absent key: false)
    rate_hz: 200                  # must divide physics_rate_hz; box-car mean over each period
    frame_id: imu_link
    publish_tf: true              # false when robot_description already has the IMU's link
    mount_xyz: [0.10, 0.05, 0.15] # [m] in base_link
    mount_rpy: [0.0, 0.0, 0.0]    # [rad] roll, pitch, yaw (URDF convention)
    seed: 1                       # turn-on biases and noise; same seed -> same samples
    gyro_noise_density_rad_s_sqrt_hz: 4.887e-5      # 2.8 mdps/sqrt(Hz)
    gyro_bias_initial_rad_s: 8.727e-3               # +-0.5 deg/s, drawn uniformly per axis
    gyro_bias_random_walk_rad_s2_sqrt_hz: 3.0e-5    # not in the datasheet (docs/simulator.md)
    gyro_full_scale_rad_s: 34.907                   # +-2000 deg/s
    accel_noise_density_mps2_sqrt_hz: 6.865e-4      # 70 ug/sqrt(Hz)
    accel_bias_initial_mps2: 0.1961                 # +-20 mg, drawn uniformly per axis
    accel_bias_random_walk_mps3_sqrt_hz: 3.0e-4     # not in the datasheet (docs/simulator.md)
    accel_full_scale_mps2: 156.9                    # +-16 g
