# test/sim/kiwi_sim_imu.test: an IMU at a yawed offset mount and a wet patch under the robot.
sim:
  friction_regions:
    - {polygon: [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]], mu: 0.12}
    - {polygon: [[0.5, -0.5], [2.0, 0.0], [0.5, 0.5]], mu: 0.4}
  imu:
    enabled: true
    rate_hz: 200
    frame_id: imu_link
    mount_xyz: [0.1, 0.05, 0.15]
    mount_rpy: [0.0, 0.0, 0.5]
    seed: 7
    accel_bias_initial_mps2: 0.049  # 5 mg (the part's is 20 mg): |a_z - g| < 0.1 holds for any seed
