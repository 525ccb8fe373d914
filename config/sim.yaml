# Simulator parameters that are not in the robot YAML (kiwi_sim node: ~sim; kiwi_slip_test:
# --sim). All keys are optional; the values below are the defaults. Physical robot data
# (geometry, mass, inertia, CoG, friction, motor R, kφ, gear, voltage, current limit) come
# from the robot YAML (config/ethon.yaml). See docs/simulator.md.
sim:
  wheel_inertia_kgm2: 1.5e-3     # one wheel + rotor (× gear²) about the axle: a 1 kg, 5 cm omniwheel ≈ 1.25e-3, rotor ≈ 2.5e-4
  physics_rate_hz: 1000          # rigid-body step = amplifier control rate (1000..3000)
  pwm_rate_hz: 20000             # amplifier current loop; electrical sub-steps per physics step = pwm / physics
  motor_inductance_H: 2.0e-3     # armature L (L/R = 1.3 ms with R = 1.5 ohm)
  encoder_counts_per_rev: 16384  # quadrature increments per motor revolution (4096-line encoder)
  first_node_id: 1               # wheel i has CANopen node id first_node_id + i - 1
  initial_pose: [0.0, 0.0, 0.0]  # x, y [m], theta [rad] in odom
  battery:
    open_circuit_voltage_V: 25.2   # 6S Li-ion, full
    internal_resistance_ohm: 0.05  # V_bus = V_oc - R_int * I_supply
  amplifier:
    current_loop_bandwidth_rad_s: 3000  # kp = L*wc, ki = R*wc
    velocity_kp_A_per_rad_s: 8.0        # motor-shaft velocity PI (crossover ~ kp*kphi/J_eff = 25 rad/s for Ethon)
    velocity_ki_A_per_rad: 80.0
    current_limit_A: 0.0                # 0 = robot motor.current_limit (stall current V/R when that is 0 too)
    overcurrent_trip_factor: 1.5        # trip at 1.5 x the current limit
    rpdo_timeout_ms: 100                # amplifier watchdog (0 = off)
