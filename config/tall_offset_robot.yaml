# A taller, heavier kiwi base with its payload off-centre: the planner benchmark's second robot
# (issue: "a heavier robot whose CoG is higher and off-centre"), so the planners are not only
# checked on Ethon. Invented, not a real robot: 55 kg, CoG 0.55 m high and 6 cm off the
# centre (a tip-over reserve that binds in some directions), the same wheels and motors as
# Ethon's file, a geared motor for the mass. SI units, frame base_link (REP-103).
robot:
  layout: kiwi
  base_radius: 0.32         # [m]
  first_wheel_angle_deg: 90
  wheel_radius: 0.06        # [m]
  max_wheel_speed: 1.2      # rated rim speed [m/s]
  mass: 55.0                # [kg]
  inertia_z: 28.0           # about the CoG [kg m^2]
  cog: [0.05, -0.035, 0.55] # offset x, y [m]; height h [m]
  friction_coefficient: 0.45
  friction_safety: 0.6
  gravity: 9.81
  # 24 V, kφ 0.08 N m/A, gear 4: no-load rim speed ≈ 4.5 m/s, 8 A limit (≈ 43 N at the rim).
  motor: {voltage: 24.0, speed_constant: 0.08, armature_resistance: 0.6, gear_ratio: 4.0, current_limit: 8.0}
