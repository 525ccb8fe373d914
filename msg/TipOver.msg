# Simulator event: a wheel load reached zero (the robot starts to tip).
std_msgs/Header header
uint8 wheel                   # 1-based wheel that lifted
geometry_msgs/Vector3 cog_acceleration  # body-frame CoG acceleration at that moment [m/s^2]
