# The robot's live limits at the current state (thesis §4, §5.4): what a local planner needs.
# Twists and rates are (x, y, z) = (v_x [m/s], v_y [m/s], omega [rad/s]) and their rates
# [m/s^2, m/s^2, rad/s^2], in base_link. Reserves are scale factors of the request; inf =
# unbounded (nothing limits that direction), 0 = not even a fraction of it is feasible.
std_msgs/Header header

geometry_msgs/Vector3 measured_twist
geometry_msgs/Vector3 requested_twist
geometry_msgs/Vector3 limited_twist
geometry_msgs/Vector3 requested_accel
geometry_msgs/Vector3 limited_accel

HalfSpace[] velocity_space       # constant
HalfSpace[] acceleration_space   # at measured_twist: slip, tip-over, torque

float64 lambda        # velocity reserve of requested_twist (eq. 4)
float64 lambda_turn   # turning reserve: largest scale of requested_twist the robot can hold
                      # while turning (friction, tip-over and motors supply omega x v - omega^2 c)
float64 sigma_slip    # friction reserve of requested_accel, exact (with load transfer)
float64 sigma_torque  # motor-torque reserve at the current rim speeds
float64 sigma_tip     # tip-over reserve
float64 sigma         # min(sigma_slip, sigma_torque, sigma_tip)

HalfSpace velocity_binding       # the limit that bounds lambda
HalfSpace turning_binding        # the limit that bounds lambda_turn (normal/offset unused)
HalfSpace acceleration_binding   # the limit that bounds sigma

float64 max_speed_in_commanded_direction  # min(lambda, lambda_turn) * |requested linear velocity| [m/s]
bool zero_accel_feasible  # false: turning faster than friction allows at this twist
bool projected            # the command was projected onto the limits, not scaled

# The mass properties of the model in use (live from the URDF's joints and the payloads when
# live_mass_properties is on; docs/node.md "Live mass properties").
float64 mass              # [kg]
geometry_msgs/Vector3 cog # [m] base_link: x, y from the geometric centre, z above the floor
float64 inertia_z         # [kg m^2] about the vertical through the CoG

# Friction (docs/estimation.md): the mu the limits above use, before friction_safety:
# min(configured mu, the estimate mu_hat learnt at a slip), the configured mu without an IMU
# or with friction_estimation off.
float64 friction_coefficient_in_use
bool slip_detected        # the IMU slip detector judges a wheel slipping this cycle
