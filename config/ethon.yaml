# The Ethon robot of the thesis (§5.5.3, eqs. 65–68). SI units, frame base_link (REP-103).
# Geometry, mass, inertia, CoG and friction are the thesis's; the thesis gives no wheel or
# motor data, so those below are chosen (plausible for a 37 kg direct-drive base) and
# marked "chosen".
robot:
  layout: kiwi              # three wheels 120° apart
  base_radius: 0.30         # r, geometric centre to wheel contact [m] (eq. 68)
  first_wheel_angle_deg: 90 # wheel 1 at (0, r); each drives along the clockwise tangent (Fig. 16)
  wheel_radius: 0.05        # [m] (chosen)
  max_wheel_speed: 1.0      # rated rim speed [m/s] (chosen)
  mass: 37.0                # [kg] (eq. 67)
  inertia_z: 20.0           # about the CoG [kg m^2] (eq. 67)
  cog: [-0.02, 0.02, 0.35]  # offset x, y [m] (eq. 65); height h [m] (eq. 68)
  friction_coefficient: 0.26  # measured μ (eq. 66)
  friction_safety: 0.58     # the limiter uses 58 % of μ (§5.5.4)
  gravity: 9.81             # [m/s^2]
  # Direct drive (the thesis's robot has no gearbox, §4.6). Chosen: a 24 V motor with
  # kφ = 0.2 N m/A and 1.5 Ω: no-load rim speed 6 m/s, stall force 64 N, and a 6 A
  # amplifier limit (24 N at the rim), so torque binds before slip in some directions.
  motor: {voltage: 24.0, speed_constant: 0.2, armature_resistance: 1.5, gear_ratio: 1.0, current_limit: 6.0, rated_torque: 1.2}
