# test/sim/kiwi_sim_arm.test: the shoulder and elbow ramp linearly for 2 s, then hold.
arm_trajectory:
  - {t: 0.0, positions: {shoulder_yaw_joint: 0.0, elbow_joint: 0.0}}
  - {t: 2.0, positions: {shoulder_yaw_joint: 1.0, elbow_joint: -1.0}}
