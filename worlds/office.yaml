# An office the planners were not tuned on (frame map, metres): 14 m × 9 m (x −1..13,
# y −4.5..4.5), a corridor along x (walls on y = ±0.9, 1.7 m clear) with pilasters narrowing
# it to 1.55 m, three rooms on each side through doorways 0.9–1.1 m clear (one more door
# between the two western north rooms), desks, columns, a round table. Walls are 0.1 m
# thick, centred on their lines; a wall piece reaches 0.05 m past its end points, so a door's
# clear width is the gap between the pieces' end points minus 0.1 m. The map's (0, 0) is
# free (the corridor's west end), where the simulator starts the robot unless told otherwise.
world:
  obstacles:
    - {type: polyline, name: outer_walls, points: [[-1, -4.5], [13, -4.5], [13, 4.5], [-1, 4.5]], closed: true, thickness: 0.1}
    # Corridor, north side: doors of 1.0 (x 1.0–2.0), 0.9 (5.55–6.45), 1.1 m (9.95–11.05).
    - {type: segment, name: corridor_north_1, from: [-1.0, 0.9], to: [0.95, 0.9], thickness: 0.1}
    - {type: segment, name: corridor_north_2, from: [2.05, 0.9], to: [5.5, 0.9], thickness: 0.1}
    - {type: segment, name: corridor_north_3, from: [6.5, 0.9], to: [9.9, 0.9], thickness: 0.1}
    - {type: segment, name: corridor_north_4, from: [11.1, 0.9], to: [13.0, 0.9], thickness: 0.1}
    # Corridor, south side: doors of 1.1 (x 1.95–3.05), 0.9 (6.05–6.95), 1.0 m (10.5–11.5).
    - {type: segment, name: corridor_south_1, from: [-1.0, -0.9], to: [1.9, -0.9], thickness: 0.1}
    - {type: segment, name: corridor_south_2, from: [3.1, -0.9], to: [6.0, -0.9], thickness: 0.1}
    - {type: segment, name: corridor_south_3, from: [7.0, -0.9], to: [10.45, -0.9], thickness: 0.1}
    - {type: segment, name: corridor_south_4, from: [11.55, -0.9], to: [13.0, -0.9], thickness: 0.1}
    # Room walls; the wall between north rooms 1 and 2 has a 0.9 m door (y 3.0–3.9).
    - {type: segment, name: wall_n12_a, from: [3.5, 0.9], to: [3.5, 2.95], thickness: 0.1}
    - {type: segment, name: wall_n12_b, from: [3.5, 3.95], to: [3.5, 4.5], thickness: 0.1}
    - {type: segment, name: wall_n23, from: [8.0, 0.9], to: [8.0, 4.5], thickness: 0.1}
    - {type: segment, name: wall_s12, from: [4.0, -0.9], to: [4.0, -4.5], thickness: 0.1}
    - {type: segment, name: wall_s23, from: [9.0, -0.9], to: [9.0, -4.5], thickness: 0.1}
    # Pilasters (0.3 m square) standing 0.15 m into the corridor.
    - {type: box, name: pilaster_north, center: [3.75, 0.85], size: [0.3, 0.3], yaw_deg: 0}
    - {type: box, name: pilaster_south, center: [8.5, -0.85], size: [0.3, 0.3], yaw_deg: 0}
    # North room 1 (meeting room).
    - {type: box, name: meeting_table, center: [1.2, 3.2], size: [1.6, 0.9], yaw_deg: 0}
    - {type: circle, name: chair_n1_a, center: [0.7, 2.45], radius: 0.22}
    - {type: circle, name: chair_n1_b, center: [1.7, 2.45], radius: 0.22}
    # North room 2 (open plan): two columns, desks along the north wall.
    - {type: circle, name: column_n2_a, center: [5.0, 2.4], radius: 0.2}
    - {type: circle, name: column_n2_b, center: [6.8, 2.4], radius: 0.2}
    - {type: box, name: desk_n2_a, center: [5.0, 4.0], size: [1.4, 0.7], yaw_deg: 0}
    - {type: box, name: desk_n2_b, center: [6.6, 4.0], size: [1.4, 0.7], yaw_deg: 0}
    # North room 3: desks, a turned desk, a cabinet.
    - {type: box, name: desk_n3_a, center: [9.4, 3.8], size: [1.4, 0.7], yaw_deg: 0}
    - {type: box, name: desk_n3_b, center: [11.9, 3.8], size: [1.4, 0.7], yaw_deg: 0}
    - {type: box, name: desk_n3_turned, center: [10.5, 2.4], size: [1.2, 0.6], yaw_deg: 20}
    - {type: box, name: cabinet_n3, center: [12.6, 1.6], size: [0.6, 0.9], yaw_deg: 0}
    # South room 1: two columns, desks along the south wall.
    - {type: circle, name: column_s1_a, center: [0.5, -2.2], radius: 0.25}
    - {type: circle, name: column_s1_b, center: [2.5, -2.2], radius: 0.25}
    - {type: box, name: desk_s1_a, center: [0.8, -4.0], size: [1.6, 0.7], yaw_deg: 0}
    - {type: box, name: desk_s1_b, center: [3.0, -4.0], size: [1.2, 0.7], yaw_deg: 0}
    # South room 2 (storage): a shelf block, a plant.
    - {type: box, name: shelf_s2, center: [5.0, -3.2], size: [0.8, 2.0], yaw_deg: 0}
    - {type: circle, name: plant_s2, center: [8.3, -1.6], radius: 0.3}
    # South room 3 (kitchen): a round table, a counter, a bin.
    - {type: circle, name: round_table, center: [10.8, -3.0], radius: 0.5}
    - {type: box, name: counter, center: [12.6, -2.7], size: [0.6, 2.0], yaw_deg: 0}
    - {type: circle, name: bin_s3, center: [9.5, -4.1], radius: 0.2}
laser:
  fov_deg: 360
  beam_count: 360
  range_min: 0.05
  range_max: 8.0
  noise_stddev: 0.005   # [m]
  seed: 1
  mount: [0.0, 0.0, 0.0]   # x, y [m], yaw [deg] in base_link
robot_radius: 0.35      # footprint circle for collisions [m]
