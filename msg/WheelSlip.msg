# Simulator ground truth per wheel (index i = wheel i+1).
std_msgs/Header header
bool[] slipping               # the contact force hit mu * load
float64[] slip_speed_mps      # contact speed along the drive direction minus rim speed
float64[] drive_force_N       # friction force along the drive direction
float64[] load_N              # normal force
bool tipped_over              # a wheel load reached zero
