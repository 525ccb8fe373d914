# kiwi_dwa_planner parameters for the demo (units in docs/planners.md).
control_rate: 10.0       # [Hz]; also the window's period dt
scan_max_age: 0.5        # [s] older scans stop the robot
limits_max_age: 0.5      # [s]
goal_tolerance: 0.15     # [m]
laser_mount: [0.0, 0.0, 0.0]   # the scan frame in base_link: x, y [m], yaw [deg] (config/demo_world.yaml)
dwa:
  horizon: 1.6           # [s]
  sim_step: 0.1          # [s]
  samples_vx: 11
  samples_vy: 11
  samples_w: 7
  robot_radius: 0.35     # [m] footprint (config/demo_world.yaml robot_radius)
  safety_margin: 0.08    # [m]
  clearance_cap: 0.6     # [m]
  weight_progress: 1.0
  weight_clearance: 0.3
  weight_speed: 0.2
  weight_overspeed: 3.0
  braking_fraction: 0.7
  braking_margin: 1.6
