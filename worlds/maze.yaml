# A maze (written by make_maze.py; see its header): 8 x 8 cells of 1.3 m, corridors 1.2 m
# clear between 0.1 m walls, 10.4 m square (x, y -0.65..9.75), with a few loops. Frame
# map, metres. The map's (0, 0), the south-west cell, is free: the simulator starts the
# robot there unless told otherwise.
#
#   +---+---+---+---+---+---+---+---+
#   |                       |       |
#   +   +   +---+---+---+---+   +   +
#   |   |                       |   |
#   +   +---+   +---+---+---+   +   +
#   |   |                   |       |
#   +   +   +---+---+   +   +   +   +
#   |   |               |   |   |   |
#   +   +---+   +   +---+---+   +---+
#   |   |       |           |       |
#   +   +   +   +   +---+   +---+   +
#   |       |   |       |           |
#   +---+---+---+   +   +---+---+   +
#   |       |       |       |   |   |
#   +   +   +   +   +---+   +   +   +
#   |           |           |       |
#   +---+---+---+---+---+---+---+---+
world:
  obstacles:
    - {type: segment, name: h0_0, from: [-0.65, -0.65], to: [9.75, -0.65], thickness: 0.1}
    - {type: segment, name: h1_0, from: [4.55, 0.65], to: [5.85, 0.65], thickness: 0.1}
    - {type: segment, name: h2_0, from: [-0.65, 1.95], to: [3.25, 1.95], thickness: 0.1}
    - {type: segment, name: h2_1, from: [5.85, 1.95], to: [8.45, 1.95], thickness: 0.1}
    - {type: segment, name: h3_0, from: [4.55, 3.25], to: [5.85, 3.25], thickness: 0.1}
    - {type: segment, name: h3_1, from: [7.15, 3.25], to: [8.45, 3.25], thickness: 0.1}
    - {type: segment, name: h4_0, from: [0.65, 4.55], to: [1.95, 4.55], thickness: 0.1}
    - {type: segment, name: h4_1, from: [4.55, 4.55], to: [7.15, 4.55], thickness: 0.1}
    - {type: segment, name: h4_2, from: [8.45, 4.55], to: [9.75, 4.55], thickness: 0.1}
    - {type: segment, name: h5_0, from: [1.95, 5.85], to: [4.55, 5.85], thickness: 0.1}
    - {type: segment, name: h6_0, from: [0.65, 7.15], to: [1.95, 7.15], thickness: 0.1}
    - {type: segment, name: h6_1, from: [3.25, 7.15], to: [7.15, 7.15], thickness: 0.1}
    - {type: segment, name: h7_0, from: [1.95, 8.45], to: [7.15, 8.45], thickness: 0.1}
    - {type: segment, name: h8_0, from: [-0.65, 9.75], to: [9.75, 9.75], thickness: 0.1}
    - {type: segment, name: v0_0, from: [-0.65, -0.65], to: [-0.65, 9.75], thickness: 0.1}
    - {type: segment, name: v1_0, from: [0.65, 3.25], to: [0.65, 8.45], thickness: 0.1}
    - {type: segment, name: v2_0, from: [1.95, 0.65], to: [1.95, 3.25], thickness: 0.1}
    - {type: segment, name: v3_0, from: [3.25, -0.65], to: [3.25, 0.65], thickness: 0.1}
    - {type: segment, name: v3_1, from: [3.25, 1.95], to: [3.25, 4.55], thickness: 0.1}
    - {type: segment, name: v4_0, from: [4.55, 0.65], to: [4.55, 1.95], thickness: 0.1}
    - {type: segment, name: v5_0, from: [5.85, 1.95], to: [5.85, 3.25], thickness: 0.1}
    - {type: segment, name: v5_1, from: [5.85, 4.55], to: [5.85, 5.85], thickness: 0.1}
    - {type: segment, name: v6_0, from: [7.15, -0.65], to: [7.15, 1.95], thickness: 0.1}
    - {type: segment, name: v6_1, from: [7.15, 3.25], to: [7.15, 7.15], thickness: 0.1}
    - {type: segment, name: v6_2, from: [7.15, 8.45], to: [7.15, 9.75], thickness: 0.1}
    - {type: segment, name: v7_0, from: [8.45, 0.65], to: [8.45, 1.95], thickness: 0.1}
    - {type: segment, name: v7_1, from: [8.45, 4.55], to: [8.45, 5.85], thickness: 0.1}
    - {type: segment, name: v7_2, from: [8.45, 7.15], to: [8.45, 8.45], thickness: 0.1}
    - {type: segment, name: v8_0, from: [9.75, -0.65], to: [9.75, 9.75], thickness: 0.1}
laser:
  fov_deg: 360
  beam_count: 360
  range_min: 0.05
  range_max: 8.0
  noise_stddev: 0.005   # [m]
  seed: 1
  mount: [0.0, 0.0, 0.0]   # x, y [m], yaw [deg] in base_link
robot_radius: 0.35      # footprint circle for collisions [m]
