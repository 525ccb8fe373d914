# A warehouse of aisles as a map_server map (written by make_warehouse.py; see its header):
# 20 m x 14 m of building at 0.05 m/pixel, shelving rows with 1.2-1.6 m aisles, pallets,
# columns, an unmapped office. The map's (0, 0) is free (the west staging area).
image: warehouse.pgm
resolution: 0.05
origin: [-3.5, -7.5, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
