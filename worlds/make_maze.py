#!/usr/bin/env python3
"""Writes maze.yaml: a world YAML of an 8 x 8 maze with 1.2 m corridors (10.4 m square).

Deterministic: a depth-first maze from a fixed linear congruential sequence (not Python's
random, so every Python gives the same maze), then a few walls opened so that some goals have
two ways to them (a global planner must choose; a blocked way can be replanned around).
Usage: python3 worlds/make_maze.py [OUTPUT_DIR]   (default: this script's folder)

Cell (i, j) is centred at (1.3 i, 1.3 j) in the map frame; walls 0.1 m thick on the lines
x, y = 1.3 k - 0.65, so corridors are 1.2 m clear. The map's (0, 0), cell (0, 0), is free:
the simulator starts the robot there unless told otherwise.
"""
import os
import sys

N = 8            # cells per side
PITCH = 1.3      # m between cell centres: 1.2 m corridor + 0.1 m wall
THICKNESS = 0.1
SEED = 20261218
EXTRA_OPENINGS = 6


class Lcg:
    """Numerical Recipes' 32-bit LCG: the same numbers on every platform."""

    def __init__(self, seed):
        self.state = seed & 0xFFFFFFFF

    def below(self, n):
        self.state = (1664525 * self.state + 1013904223) & 0xFFFFFFFF
        return (self.state >> 8) % n


def carve(rng):
    """Walls as two sets: east[(i, j)] (between (i, j) and (i + 1, j)), north[(i, j)]."""
    east = {(i, j) for i in range(N - 1) for j in range(N)}
    north = {(i, j) for i in range(N) for j in range(N - 1)}
    seen, stack = {(0, 0)}, [(0, 0)]
    while stack:
        i, j = stack[-1]
        options = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                   if 0 <= i + di < N and 0 <= j + dj < N and (i + di, j + dj) not in seen]
        if not options:
            stack.pop()
            continue
        ni, nj = options[rng.below(len(options))]
        if nj == j:
            east.discard((min(i, ni), j))
        else:
            north.discard((i, min(j, nj)))
        seen.add((ni, nj))
        stack.append((ni, nj))
    # Loops: open a few remaining inner walls, picked by the same sequence.
    for _ in range(EXTRA_OPENINGS):
        walls = sorted(east) + [None] + sorted(north)
        k = rng.below(len(walls))
        while walls[k] is None:
            k = rng.below(len(walls))
        if k < len(east):
            east.discard(walls[k])
        else:
            north.discard(walls[k])
    return east, north


def segments(east, north):
    """Wall lines merged into maximal segments: (name, (x0, y0), (x1, y1))."""
    def line(k):
        return (k - 0.5) * PITCH

    out = []
    # Horizontal lines y = line(k): wall above cell row k - 1, for columns i.
    for k in range(N + 1):
        present = [k in (0, N) or (i, k - 1) in north for i in range(N)]
        out += runs(present, lambda a, b: ((line(a), line(k)), (line(b), line(k))), "h%d" % k)
    for k in range(N + 1):
        present = [k in (0, N) or (k - 1, j) in east for j in range(N)]
        out += runs(present, lambda a, b: ((line(k), line(a)), (line(k), line(b))), "v%d" % k)
    return out


def runs(present, ends, name):
    out, start = [], None
    for i, p in enumerate(present + [False]):
        if p and start is None:
            start = i
        elif not p and start is not None:
            a, b = ends(start, i)
            out.append(("%s_%d" % (name, len(out)), a, b))
            start = None
    return out


def draw(east, north):
    rows = []
    for j in reversed(range(N)):
        top = "+" + "".join(("---" if j == N - 1 or (i, j) in north else "   ") + "+" for i in range(N))
        mid = "|" + "".join("   " + ("|" if i == N - 1 or (i, j) in east else " ") for i in range(N))
        rows += [top, mid]
    rows.append("+" + "---+" * N)
    return rows


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
    east, north = carve(Lcg(SEED))
    lines = [
        "# A maze (written by make_maze.py; see its header): 8 x 8 cells of 1.3 m, corridors 1.2 m",
        "# clear between 0.1 m walls, 10.4 m square (x, y -0.65..9.75), with a few loops. Frame",
        "# map, metres. The map's (0, 0), the south-west cell, is free: the simulator starts the",
        "# robot there unless told otherwise.",
        "#",
    ] + ["#   " + r for r in draw(east, north)] + ["world:", "  obstacles:"]
    for name, a, b in segments(east, north):
        lines.append("    - {type: segment, name: %s, from: [%.2f, %.2f], to: [%.2f, %.2f], thickness: %.1f}"
                     % (name, a[0], a[1], b[0], b[1], THICKNESS))
    lines += [
        "laser:",
        "  fov_deg: 360",
        "  beam_count: 360",
        "  range_min: 0.05",
        "  range_max: 8.0",
        "  noise_stddev: 0.005   # [m]",
        "  seed: 1",
        "  mount: [0.0, 0.0, 0.0]   # x, y [m], yaw [deg] in base_link",
        "robot_radius: 0.35      # footprint circle for collisions [m]",
    ]
    with open(os.path.join(out_dir, "maze.yaml"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(draw(east, north)))


if __name__ == "__main__":
    main()
