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
