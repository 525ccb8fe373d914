# kiwi_nd_navigator parameters for the demo (docs/planners.md).
control_rate_hz: 10.0    # cmd_vel from the holonomic command follower
scan_max_age_s: 0.5
limits_max_age_s: 0.5
goal_tolerance_m: 0.15
laser_mount: [0.0, 0.0, 0.0]
nd:
  robot_radius_m: 0.35
  safety_margin_m: 0.15  # added to the PTG's robot radius where the way is wide (0.08 grazed obstacles)
  min_safety_margin_m: 0.03  # the margin left in a narrow passage (at most the global path's 0.03)
  passage_slack_m: 0.03  # the PTG's shape stays this much inside the path's clearance ahead
  ref_distance_m: 3.0
  num_paths: 61
  speed_cap_mps: 1.5     # V_MAX cap; expr_V gives the direction-dependent limit below it
  angular_fraction: 0.15 # W_MAX / pure-rotation reserve
  t_ramp_min_s: 0.2
  t_ramp_cap_s: 4.0
  obstacle_max_age_s: 0.5
  nav_period_s: 0.2      # between MRPT navigation steps
  mrpt_time_log: false   # true: MRPT's time-logger reports (printed when the navigator ends)
