# The rostests' goal sequence through config/demo_world.yaml (a shorter part of
# config/demo_goals.yaml's): past the bin and the dining table's chair, then between the table
# and the pillar, then past the desk to the sofa. [x, y, yaw_deg] in map.
start: [1.0, 1.0, 0.0]
goals:
  - [3.6, 3.4, 0]
  - [6.6, 4.6, 0]
  - [8.6, 4.4, 0]
