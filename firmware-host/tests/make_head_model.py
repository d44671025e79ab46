#!/usr/bin/env python3
"""Writes a synthetic head-like .ssm model for the ssm-host template tests: an ellipsoid on a
latitude-longitude grid (with its triangles), three stretch modes and the four cranial
landmarks. Uses the independent .ssm writer of tests/abi/test_model.py. Synthetic, not anatomy.
usage: make_head_model.py OUT.ssm"""
import math
import os
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
sys.path.insert(0, os.path.join(ROOT, "tests", "abi"))
sys.path.insert(0, os.path.join(ROOT, "abi", "python"))
from test_model import write_ssm  # noqa: E402

AXES = (72.0, 60.0, 58.0)
RINGS, SEGMENTS = 24, 48


def main(out):
    unit = [(0.0, 0.0, 1.0)]
    for i in range(1, RINGS):
        theta = math.pi * i / RINGS
        for j in range(SEGMENTS):
            phi = 2 * math.pi * j / SEGMENTS
            unit.append((math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)))
    unit.append((0.0, 0.0, -1.0))
    m = len(unit)
    ring = lambda i, j: 1 + (i - 1) * SEGMENTS + j % SEGMENTS  # ring i in 1..RINGS-1
    tris = []
    for j in range(SEGMENTS):  # outward-facing (counter-clockwise seen from outside)
        tris.append((0, ring(1, j), ring(1, j + 1)))
        tris.append((m - 1, ring(RINGS - 1, j + 1), ring(RINGS - 1, j)))
    for i in range(1, RINGS - 1):
        for j in range(SEGMENTS):
            a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
            tris += [(a, c, b), (b, c, d)]
    mean = []
    for x, y, z in unit:
        mean += [AXES[0] * x, AXES[1] * y, AXES[2] * z + 12]
    modes = []
    for axis in range(3):
        field = [0.0] * (3 * m)
        for v, p in enumerate(unit):
            field[3 * v + axis] = p[axis]
        length = math.sqrt(sum(f * f for f in field))
        modes += [f / length for f in field]
    near = lambda t: min(range(m), key=lambda i: sum((a - b) ** 2 for a, b in zip(unit[i], t)))
    ids = {"porion_left": near((-0.07, 1, -0.2)), "porion_right": near((-0.07, -1, -0.2)),
           "nasion": near((1, 0, -0.1)), "occiput": near((-1, 0, 0))}
    landmarks = [(name, 0, v, (1.0, 0.0, 0.0)) for name, v in ids.items()]
    data = write_ssm(mean, modes, [120.0 ** 2, 100.0 ** 2, 90.0 ** 2], triangles=[v for t in tris for v in t],
                     landmarks=landmarks, training_shapes=30)
    with open(out, "wb") as f:
        f.write(data)
    print(len(tris))


if __name__ == "__main__":
    main(sys.argv[1])
