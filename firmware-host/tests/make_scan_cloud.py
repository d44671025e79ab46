#!/usr/bin/env python3
"""Writes a synthetic scan for the ssm-host scan-fit tests: a known instance of a model (shape
weights of a few SD, a small similarity pose: what a scan roughly in the model's frame looks
like), points sampled area-uniformly on its triangles plus Gaussian noise, as a vertex-only
binary little-endian PLY (the format vendor tools export); the instance's vertices go to
OUT.truth (float32 x y z per model vertex) for the checker.
usage: make_scan_cloud.py MODEL.ssm OUT.ply POINTS SEED NOISE_SD_MM"""
import bisect
import math
import os
import random
import sys

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
sys.path.insert(0, os.path.join(ROOT, "abi", "python"))
import ssm  # noqa: E402

# Weights in SD units of the first modes, and the pose (model frame -> scan frame).
SHAPE_SD = (1.2, -0.8, 0.6, -0.4, 0.3)
ANGLE_DEG, AXIS = 3.0, (0.3, 0.2, 1.0)
TRANSLATION_MM = (1.5, -2.0, 1.0)
SCALE = 1.02


def rotation(axis, angle):
    x, y, z = (a / math.sqrt(sum(b * b for b in axis)) for a in axis)
    c, s, t = math.cos(angle), math.sin(angle), 1 - math.cos(angle)
    return [t * x * x + c, t * x * y - s * z, t * x * z + s * y,
            t * x * y + s * z, t * y * y + c, t * y * z - s * x,
            t * x * z - s * y, t * y * z + s * x, t * z * z + c]


def main(model_path, out, count, seed, noise):
    count, seed, noise = int(count), int(seed), float(noise)
    data = open(model_path, "rb").read()
    with ssm.Context(arena_bytes=ssm.model_memory_required(data) + (1 << 20)) as context:
        model = ssm.Model(context, data)
        triangles = model.triangles()
        # In double precision, as the weights' arithmetic was before they go to C as float32.
        sd = np.sqrt(model.variances().astype(np.float64))
        weights = np.multiply(SHAPE_SD, sd[:len(SHAPE_SD)])
        transform = ssm.Similarity.make(SCALE, rotation(AXIS, math.radians(ANGLE_DEG)), TRANSLATION_MM)
        truth = model.instance(weights, transform)
        model.close()
    corners = truth.astype(np.float64)[triangles]  # (T, 3 corners, xyz), in double precision
    n = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    cumulative = np.cumsum(0.5 * np.sqrt(n[:, 0] * n[:, 0] + n[:, 1] * n[:, 1] + n[:, 2] * n[:, 2]))
    total = cumulative[-1]
    rng = random.Random(seed)
    points = np.empty((count, 3))
    for k in range(count):
        t = min(bisect.bisect_left(cumulative, rng.random() * total), len(cumulative) - 1)
        a, b, c = corners[t]
        u, w = rng.random(), rng.random()
        if u + w > 1:
            u, w = 1 - u, 1 - w
        points[k] = [(1 - u - w) * a[i] + u * b[i] + w * c[i] + rng.gauss(0, noise)
                     for i in range(3)]
    header = ("ply\nformat binary_little_endian 1.0\ncomment synthetic scan of a known model instance\n"
              "element vertex %d\nproperty float x\nproperty float y\nproperty float z\nend_header\n" % count)
    with open(out, "wb") as f:
        f.write(header.encode())
        f.write(points.astype("<f4").tobytes())
    with open(out + ".truth", "wb") as f:
        f.write(truth.astype("<f4").tobytes())


if __name__ == "__main__":
    main(*sys.argv[1:])
