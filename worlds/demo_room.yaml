# The demo room (config/demo_world.yaml, a cluttered 10 m x 8 m room) as a map_server map, written by
#   kiwi_world_sim --write-map config/demo_world.yaml worlds/demo_room.yaml
# (the shapes rasterised at 0.05 m). navigation_demo.launch and scripts/demo.sh drive on it by default.
image: demo_room.pgm
resolution: 0.05
origin: [-0.1, -0.1, 0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
