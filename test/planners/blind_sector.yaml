# A 270° laser (SICK TiM / Hokuyo UST class, forward-facing) and a goal behind the robot: a crate
# stands in the robot's blind sector between it and the goal. The global path on the map goes
# around the crate; the obstacle memory keeps the crate once the robot has seen it while it
# drives past. Frame map, metres.
world:
  obstacles:
    - {type: polyline, name: walls, points: [[0, 0], [7, 0], [7, 4.5], [0, 4.5]], closed: true, thickness: 0.1}
    - {type: box, name: crate, center: [3.3, 2.2], size: [0.6, 1.6], yaw_deg: 0}
laser:
  fov_deg: 270
  beam_count: 541      # 0.5° apart over 270°
  range_min: 0.05
  range_max: 8.0
  noise_stddev: 0.005
  seed: 4
  mount: [0.0, 0.0, 0.0]
robot_radius: 0.35
start: [4.6, 2.2, 0.0]   # facing +x, away from the crate and the goal
goals:
  - [1.4, 2.2, 0]
