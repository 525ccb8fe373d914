# The arm of mobile_manipulator_scenario_test.py (kiwi_sim's ~arm_trajectory, config/ethon_arm.urdf):
# held stretched forward for 6 s (the stack comes up, the drives are enabled; the drive starts
# when the arm starts to move, so the arm's phase in the drive is the same in every run), swings
# out to the right over 4 s, folds its forearm up and stretches it again, and returns forward.
arm_trajectory:
  - {t: 0.0, positions: {shoulder_yaw_joint: 0.0, elbow_joint: 0.0}}      # stretched forward, 0.6 m
  - {t: 6.0, positions: {shoulder_yaw_joint: 0.0, elbow_joint: 0.0}}      # starts to swing
  - {t: 10.0, positions: {shoulder_yaw_joint: -1.5708}}                    # stretched to the right
  - {t: 14.0, positions: {elbow_joint: -1.5708}}                           # held right, forearm up (folded)
  - {t: 17.0, positions: {elbow_joint: 0.0}}                               # stretched right again
  - {t: 19.0, positions: {shoulder_yaw_joint: -1.5708}}                    # held
  - {t: 23.0, positions: {shoulder_yaw_joint: 0.0}}                        # forward again, then held
