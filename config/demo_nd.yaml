# kiwi_nd_navigator parameters for the demo (units in docs/planners.md).
control_rate: 10.0       # [Hz] cmd_vel from the holonomic command follower
scan_max_age: 0.5        # [s]
limits_max_age: 0.5      # [s]
goal_tolerance: 0.15     # [m]
laser_mount: [0.0, 0.0, 0.0]
nd:
  robot_radius: 0.35     # [m]
  safety_margin: 0.15    # [m] added to the PTG's robot radius (0.08 grazed obstacles)
  ref_distance: 3.0      # [m]
  num_paths: 61
  speed_cap: 1.5         # [m/s] V_MAX cap; expr_V gives the direction-dependent limit below it
  angular_fraction: 0.15 # W_MAX / pure-rotation reserve
  t_ramp_min: 0.2        # [s]
  t_ramp_cap: 4.0        # [s]
  obstacle_max_age: 0.5  # [s]
  nav_period: 0.2        # [s] between MRPT navigation steps
  mrpt_time_log: false   # true: MRPT's time-logger reports (printed when the navigator ends)
