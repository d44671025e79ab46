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
import struct
import sys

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
        info = model.info()
        triangles = list(info.triangles[:3 * info.triangle_count])
        sd = [math.sqrt(v) for v in model.variances()]
        weights = [w * s for w, s in zip(SHAPE_SD, sd)]
        transform = ssm.Similarity.make(SCALE, rotation(AXIS, math.radians(ANGLE_DEG)), TRANSLATION_MM)
        truth = model.instance(weights, transform)
        model.close()
    p = lambda v: truth[3 * v:3 * v + 3]
    cumulative, total = [], 0.0
    for t in range(len(triangles) // 3):
        a, b, c = (p(v) for v in triangles[3 * t:3 * t + 3])
        e, f = [y - x for x, y in zip(a, b)], [y - x for x, y in zip(a, c)]
        n = (e[1] * f[2] - e[2] * f[1], e[2] * f[0] - e[0] * f[2], e[0] * f[1] - e[1] * f[0])
        total += 0.5 * math.sqrt(sum(x * x for x in n))
        cumulative.append(total)
    rng = random.Random(seed)
    points = []
    for _ in range(count):
        t = min(bisect.bisect_left(cumulative, rng.random() * total), len(cumulative) - 1)
        a, b, c = (p(v) for v in triangles[3 * t:3 * t + 3])
        u, w = rng.random(), rng.random()
        if u + w > 1:
            u, w = 1 - u, 1 - w
        points += [(1 - u - w) * a[i] + u * b[i] + w * c[i] + rng.gauss(0, noise) for i in range(3)]
    header = ("ply\nformat binary_little_endian 1.0\ncomment synthetic scan of a known model instance\n"
              "element vertex %d\nproperty float x\nproperty float y\nproperty float z\nend_header\n" % count)
    with open(out, "wb") as f:
        f.write(header.encode())
        f.write(struct.pack("<%df" % len(points), *points))
    with open(out + ".truth", "wb") as f:
        f.write(struct.pack("<%df" % len(truth), *truth))


if __name__ == "__main__":
    main(*sys.argv[1:])
