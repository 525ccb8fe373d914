#!/usr/bin/env python3
"""Writes warehouse.pgm and warehouse.yaml: a map_server map of a 20 m x 14 m warehouse.

Deterministic (no randomness): run it again and the files come out byte for byte the same.
Usage: python3 worlds/make_warehouse.py [OUTPUT_DIR]   (default: this script's folder)

Layout (metres; building coordinates bx, by run 0..20 and 0..14 from its south-west corner,
which is at map (-3, -7): the map's (0, 0) is bx 3, by 7, free in the staging area, where the
simulator starts the robot unless told otherwise):
- outer walls 0.2 m thick; 0.5 m of unknown (never scanned) space around them;
- six shelving rows (0.9 m deep, 9 m long, north-south, bx 4.5..16.9) with aisles of 1.4,
  1.2, 1.6, 1.3 and 1.5 m between them; the four inner rows have a 1.5 m cross gap at
  mid-length; cross aisles of 2.4 m along both ends;
- a staging area in the west (pallets 1.2 x 0.8 m, one turned 30 deg, two building columns
  0.4 m square), a 3 m dock lane in the east (pallets and columns along the wall); a pallet
  left 0.3 m into the 1.6 m aisle (1.3 m stay clear);
- a closed office in the north-west corner whose inside was never mapped (unknown).
Pixels as map_saver writes them: 254 free, 0 occupied, 205 unknown.
"""
import math
import os
import sys

RESOLUTION = 0.05                   # m / pixel
BUILDING_SW = (-3.0, -7.0)          # map coordinates of the outer walls' south-west corner
BUILDING_SIZE = (20.0, 14.0)        # centre lines of the outer walls [m]
MARGIN = 0.5                        # unknown space around the building in the image [m]
ORIGIN = (BUILDING_SW[0] - MARGIN, BUILDING_SW[1] - MARGIN)  # the image's lower-left corner
WALL = 0.2
FREE, OCCUPIED, UNKNOWN = 254, 0, 205


def rect(bx0, by0, bx1, by1):
    """A rectangle given in building coordinates, in map coordinates."""
    return (BUILDING_SW[0] + bx0, BUILDING_SW[1] + by0, BUILDING_SW[0] + bx1, BUILDING_SW[1] + by1)


def centred(bx, by, lx, ly):
    return rect(bx - lx / 2, by - ly / 2, bx + lx / 2, by + ly / 2)


def shelving_rows():
    """The rows' (bx0, bx1)."""
    depth, aisles = 0.9, [1.4, 1.2, 1.6, 1.3, 1.5]
    x, rows = 4.5, []
    for k in range(6):
        rows.append((x, x + depth))
        if k < len(aisles):
            x += depth + aisles[k]
    return rows


def shapes():
    """(value, kind, params), painted in order: rectangles (x0, y0, x1, y1) and turned boxes."""
    w, l = BUILDING_SIZE
    h = WALL / 2
    yield FREE, "rect", rect(0, 0, w, l)  # the image's background stays unknown
    yield OCCUPIED, "rect", rect(-h, -h, w + h, h)          # outer walls
    yield OCCUPIED, "rect", rect(-h, l - h, w + h, l + h)
    yield OCCUPIED, "rect", rect(-h, -h, h, l + h)
    yield OCCUPIED, "rect", rect(w - h, -h, w + h, l + h)
    rows = shelving_rows()
    for k, (a, b) in enumerate(rows):  # 9 m from by 2.5; the inner rows split at mid-length
        if k in (0, len(rows) - 1):
            yield OCCUPIED, "rect", rect(a, 2.5, b, 11.5)
        else:
            yield OCCUPIED, "rect", rect(a, 2.5, b, 6.25)
            yield OCCUPIED, "rect", rect(a, 7.75, b, 11.5)
    a2 = rows[2][1]  # a pallet 0.3 m into the 1.6 m aisle east of row 2
    yield OCCUPIED, "rect", rect(a2, 3.2, a2 + 0.3, 4.4)
    # The north-west office (inside 3.5 x 2.4 m), its 0.1 m walls, never mapped inside.
    yield UNKNOWN, "rect", rect(h, 11.5, 3.6, l - h)
    yield OCCUPIED, "rect", rect(0, 11.45, 3.65, 11.55)
    yield OCCUPIED, "rect", rect(3.55, 11.45, 3.65, l)
    for bx, by in ((2.5, 4.0), (2.5, 9.5), (19.6, 4.5), (19.6, 9.5)):  # building columns
        yield OCCUPIED, "rect", centred(bx, by, 0.4, 0.4)
    for bx, by in ((1.0, 1.2), (2.4, 1.2), (1.0, 2.4)):  # staging pallets
        yield OCCUPIED, "rect", centred(bx, by, 1.2, 0.8)
    for by in (2.0, 6.5, 7.7, 12.0):  # dock pallets along the east wall
        yield OCCUPIED, "rect", centred(19.4, by, 0.8, 1.2)
    yield OCCUPIED, "box", (BUILDING_SW[0] + 1.2, BUILDING_SW[1] + 6.3, 1.2, 0.8, math.radians(30.0))


def inside(kind, params, x, y):
    if kind == "rect":
        a, b, c, d = params
        return a <= x < c and b <= y < d
    cx, cy, lx, ly, yaw = params
    dx, dy = x - cx, y - cy
    u = math.cos(yaw) * dx + math.sin(yaw) * dy
    v = -math.sin(yaw) * dx + math.cos(yaw) * dy
    return abs(u) <= lx / 2 and abs(v) <= ly / 2


def render():
    width = int(round((BUILDING_SIZE[0] + 2 * MARGIN) / RESOLUTION))
    height = int(round((BUILDING_SIZE[1] + 2 * MARGIN) / RESOLUTION))
    pixels = bytearray([UNKNOWN]) * (width * height)
    items = list(shapes())
    for row in range(height):  # row 0 = the top of the map
        y = ORIGIN[1] + (height - row - 0.5) * RESOLUTION
        for col in range(width):
            x = ORIGIN[0] + (col + 0.5) * RESOLUTION
            for value, kind, params in items:  # later shapes paint over earlier ones
                if inside(kind, params, x, y):
                    pixels[row * width + col] = value
    return width, height, bytes(pixels)


YAML = """# A warehouse of aisles as a map_server map (written by make_warehouse.py; see its header):
# 20 m x 14 m of building at 0.05 m/pixel, shelving rows with 1.2-1.6 m aisles, pallets,
# columns, an unmapped office. The map's (0, 0) is free (the west staging area).
image: warehouse.pgm
resolution: {res}
origin: [{ox}, {oy}, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
"""


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
    width, height, pixels = render()
    with open(os.path.join(out_dir, "warehouse.pgm"), "wb") as f:
        f.write(b"P5\n# warehouse (make_warehouse.py)\n%d %d\n255\n" % (width, height))
        f.write(pixels)
    with open(os.path.join(out_dir, "warehouse.yaml"), "w") as f:
        f.write(YAML.format(res=RESOLUTION, ox=ORIGIN[0], oy=ORIGIN[1]))
    print("warehouse: %d x %d pixels, %.2f m/pixel" % (width, height, RESOLUTION))


if __name__ == "__main__":
    main()
