# The install-space test's demo goals (scripts/install_test.sh): the first two of
# config/demo_goals.yaml, past the bin and the dining table's chair. [x, y, yaw_deg] in map.
# The straight lines between them add up to 6.77 m.
start: [1.0, 1.0, 0.0]
goals:
  - [3.6, 3.4, 0]
  - [6.6, 4.6, 0]
