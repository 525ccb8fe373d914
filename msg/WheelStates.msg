# Per wheel (index i = wheel i+1): references sent and feedback received over CAN.
std_msgs/Header header
float64[] reference_velocity_mps   # rim speed reference
float64[] measured_velocity_mps    # rim speed from the encoder
float64[] position_rad             # wheel angle from the encoder
float64[] current_A                # motor current
float64[] bus_voltage_V            # amplifier's DC bus
uint16[] statusword                # CiA 402 statusword (0x6041)
uint32[] fault_bits                # amplifier fault bits (docs/can_protocol.md)
uint8[] nmt_state                  # last heartbeat's NMT state
# The force budget sent with the last cycle (RPDO3, docs/node.md "Force limits"), rim forces
# along the drive direction [N]; all 0 with ~force_limits false.
float64[] planned_force_N          # the plan's drive force (the amplifier's torque feed-forward)
float64[] force_min_N              # the clamp's lower end (<= 0)
float64[] force_max_N              # the clamp's upper end (>= 0)
