# One limit of a phase space: normal · x <= offset.
# x is a body twist (v_x [m/s], v_y [m/s], omega [rad/s]) in the velocity space, or its rate
# (dv_x/dt, dv_y/dt [m/s^2], xi [rad/s^2]) in the acceleration space; frame base_link.
uint8 RIM_SPEED=0       # |v_drive,i| <= v_max,i
uint8 SLIP_FORWARD=1    # F_drive,i <= mu F_load,i
uint8 SLIP_BACKWARD=2   # -F_drive,i <= mu F_load,i
uint8 TIP_OVER=3        # F_load,i >= 0
uint8 TORQUE_DRIVE=4    # F_drive,i <= motor's upper force at the current rim speed
uint8 TORQUE_BRAKE=5    # F_drive,i >= motor's lower force at the current rim speed
uint8 NONE=255

float64[3] normal
float64 offset
uint8 kind
uint8 wheel             # 1-based wheel number; 0 = none
