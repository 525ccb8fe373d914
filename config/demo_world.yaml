# A cluttered 10 m × 8 m room for the planner demo and benchmark (frame map, metres).
# Walls are 0.1 m thick (centred on their lines). Passages between furniture are at least 1.3 m wide (robot footprint 0.70 m).
world:
  obstacles:
    - {type: polyline, name: walls, points: [[0, 0], [10, 0], [10, 8], [0, 8]], closed: true, thickness: 0.1}
    - {type: segment, name: partition, from: [5.0, 0.0], to: [5.0, 2.2], thickness: 0.1}
    - {type: polyline, name: shelf, points: [[1.5, 8.0], [1.5, 7.0], [2.6, 7.0]], thickness: 0.05}
    - {type: box, name: dining_table, center: [3.0, 5.5], size: [1.6, 0.9], yaw_deg: 0}
    - {type: circle, name: chair_south, center: [3.0, 4.75], radius: 0.2}
    - {type: box, name: desk, center: [7.2, 2.6], size: [1.2, 1.2], yaw_deg: 30}
    - {type: box, name: sofa, center: [8.2, 6.4], size: [2.0, 0.8], yaw_deg: -20}
    - {type: circle, name: pillar, center: [5.0, 4.2], radius: 0.3}
    - {type: circle, name: bin, center: [2.2, 2.6], radius: 0.25}
    - {type: circle, name: plant, center: [5.8, 6.9], radius: 0.35}
laser:
  fov_deg: 360
  beam_count: 360
  range_min: 0.05
  range_max: 8.0
  noise_stddev: 0.005   # [m]
  seed: 1
  mount: [0.0, 0.0, 0.0]   # x, y [m], yaw [deg] in base_link
robot_radius: 0.35      # footprint circle for collisions [m]
