# Goal sequence through config/demo_world.yaml: [x, y, yaw_deg] in map (the world's frame);
# start: where the robot starts (odom's origin in map).
start: [1.0, 1.0, 0.0]
goals:
  - [3.6, 3.4, 0]
  - [6.6, 4.6, 0]
  - [8.6, 4.4, 0]
  - [6.2, 1.0, 0]
  - [3.8, 3.0, 0]
  - [1.4, 4.4, 0]
  - [4.4, 7.2, 0]
