#!/usr/bin/env python3
"""Writes the example site maps of config/maps/ in the ROS map_server format (a PGM image and its
YAML): an office floor (rooms off a corridor, each through a door) and a warehouse (rack rows with
aisles between them and cross aisles at both ends). 0.05 m cells; black is occupied, white free.

    scripts/make_maps.py [DIR]      (default: config/maps)
"""
import os
import sys

import numpy as np

RES = 0.05  # m per cell


def cells(m):
    return int(round(m / RES))


class Floor:
    def __init__(self, w, h):
        self.free = np.ones((cells(h), cells(w)), dtype=bool)  # [row from the bottom, col]

    def block(self, x0, y0, x1, y1):
        """Marks the rectangle [x0, x1] x [y0, y1] (m) occupied."""
        self.free[cells(y0):cells(y1), cells(x0):cells(x1)] = False

    def clear(self, x0, y0, x1, y1):
        self.free[cells(y0):cells(y1), cells(x0):cells(x1)] = True

    def wall_x(self, x0, x1, y, t=0.15):
        self.block(x0, y - t / 2, x1, y + t / 2)

    def wall_y(self, x, y0, y1, t=0.15):
        self.block(x - t / 2, y0, x + t / 2, y1)

    def write(self, out, name, comment):
        img = np.where(self.free, 254, 0).astype(np.uint8)[::-1]  # the image's first row is the top
        h, w = img.shape
        with open(os.path.join(out, name + ".pgm"), "wb") as f:
            f.write(b"P5\n# %s\n%d %d\n255\n" % (comment.encode(), w, h))
            f.write(img.tobytes())
        with open(os.path.join(out, name + ".yaml"), "w") as f:
            f.write("# %s (scripts/make_maps.py)\n" % comment)
            f.write("image: %s.pgm\nresolution: %.2f\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n" % (name, RES))


def office():
    """30 x 20 m: a 2.4 m corridor along x at mid height, five rooms on each side, each with a
    1 m door onto the corridor; the outer walls closed."""
    f = Floor(30.0, 20.0)
    f.wall_x(0, 30, 0.1)
    f.wall_x(0, 30, 19.9)
    f.wall_y(0.1, 0, 20)
    f.wall_y(29.9, 0, 20)
    lo, hi = 8.8, 11.2  # the corridor
    f.wall_x(0, 30, lo)
    f.wall_x(0, 30, hi)
    for k in range(1, 5):
        x = 6.0 * k
        f.wall_y(x, 0, lo)
        f.wall_y(x, hi, 20)
    for k in range(5):  # doors, off centre so that a room is not a straight line through
        x = 6.0 * k + 2.0 + (k % 2)
        f.clear(x, lo - 0.2, x + 1.0, lo + 0.2)
        f.clear(x + 0.5, hi - 0.2, x + 1.5, hi + 0.2)
    # furniture: a desk block in every room
    for k in range(5):
        x = 6.0 * k + 3.0
        f.block(x - 0.8, 3.5, x + 0.8, 4.3)
        f.block(x - 0.8, 15.7, x + 0.8, 16.5)
    f.write(out, "office", "office floor, 30 x 20 m: rooms off a 2.4 m corridor")


def warehouse():
    """40 x 24 m: six rack rows 1.2 m deep along x, 3 m aisles between them, 4 m cross aisles at
    both ends; the outer walls closed; a few pallets in the cross aisles."""
    f = Floor(40.0, 24.0)
    f.wall_x(0, 40, 0.1)
    f.wall_x(0, 40, 23.9)
    f.wall_y(0.1, 0, 24)
    f.wall_y(39.9, 0, 24)
    y = 2.6
    for _ in range(6):
        f.block(5.0, y, 35.0, y + 1.2)
        f.clear(19.0, y, 21.0, y + 1.2)  # a cut through the middle of every row
        y += 1.2 + 2.6
    f.block(1.5, 5.0, 2.7, 6.2)
    f.block(37.0, 14.0, 38.2, 15.2)
    f.write(out, "warehouse", "warehouse, 40 x 24 m: six rack rows, 2.6 m aisles, cross aisles")


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else "config/maps"
    os.makedirs(out, exist_ok=True)
    office()
    warehouse()
    print("wrote %s/{office,warehouse}.{pgm,yaml}" % out)
