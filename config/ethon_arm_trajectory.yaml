# The simulated arm of config/ethon_arm.urdf (launch/mobile_manipulator.launch): kiwi_sim's
# ~arm_trajectory, waypoints {t: seconds after the simulation's start, positions: {joint: rad}},
# linear in between, held before the first and after the last; a joint not named keeps the
# previous waypoint's position (docs/simulator.md, "Arm and payloads").
arm_trajectory:
  - {t: 0.0, positions: {shoulder_yaw_joint: 0.0, elbow_joint: 0.0}}    # stretched forward, 0.6 m
  - {t: 4.0, positions: {shoulder_yaw_joint: 1.5708}}                    # swung to the left
  - {t: 8.0, positions: {elbow_joint: -1.5708}}                          # forearm up (folded)
  - {t: 12.0, positions: {shoulder_yaw_joint: -1.5708, elbow_joint: 0.0}}  # stretched to the right
  - {t: 16.0, positions: {shoulder_yaw_joint: 0.0}}                      # forward again, then held
