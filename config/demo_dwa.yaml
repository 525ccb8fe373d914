# kiwi_dwa_planner parameters for the demo (docs/planners.md).
control_rate_hz: 10.0    # also the window's period dt
scan_max_age_s: 0.5      # older scans stop the robot
limits_max_age_s: 0.5
goal_tolerance_m: 0.15
laser_mount: [0.0, 0.0, 0.0]   # the scan frame in base_link: x, y [m], yaw [deg] (config/demo_world.yaml)
dwa:
  horizon_s: 1.6
  sim_step_s: 0.1
  samples_vx: 11
  samples_vy: 11
  samples_w: 7
  robot_radius_m: 0.35   # footprint (config/demo_world.yaml robot_radius)
  safety_margin_m: 0.08
  clearance_cap_m: 0.6
  weight_progress: 1.0
  weight_clearance: 0.3
  weight_speed: 0.2
  weight_overspeed: 3.0
  braking_fraction: 0.7
  braking_margin: 1.6    # × the proportional braking time
