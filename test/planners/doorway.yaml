# Two rooms joined by one 1.0 m doorway (world, laser and goals in one file; frame map, metres).
# The goal is straight across the wall from the start: a local planner alone runs into the
# wall's local minimum, the global path leads through the door.
world:
  obstacles:
    - {type: polyline, name: walls, points: [[0, 0], [7, 0], [7, 4.5], [0, 4.5]], closed: true, thickness: 0.1}
    - {type: segment, name: wall_south, from: [3.5, 0.0], to: [3.5, 2.8], thickness: 0.1}
    - {type: segment, name: wall_north, from: [3.5, 3.8], to: [3.5, 4.5], thickness: 0.1}
laser:
  fov_deg: 360
  beam_count: 360
  range_min: 0.05
  range_max: 8.0
  noise_stddev: 0.005
  seed: 3
  mount: [0.0, 0.0, 0.0]
robot_radius: 0.35
start: [1.5, 1.2, 0.0]
goals:
  - [5.5, 1.2, 0]
