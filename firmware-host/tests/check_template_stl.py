#!/usr/bin/env python3
"""Checks a template STL written by ssm-host against the kernel called directly through the
Python binding (abi/python/ssm.py): same model, same three skin measurements -> the STL's
triangles must carry exactly the template's vertices (float32 bit patterns) in the model's
triangle order; and the template measured here (porion width, nasion-occiput, vertex height by
their definitions) must match the bone-level measurements within 0.1 mm.
usage: check_template_stl.py MODEL.ssm TEMPLATE.stl WIDTH NASION_OCCIPUT VERTEX_HEIGHT"""
import math
import os
import struct
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
sys.path.insert(0, os.path.join(ROOT, "abi", "python"))
sys.path.insert(0, os.path.join(ROOT, "tests", "abi"))
import ssm  # noqa: E402
from test_template import measure  # noqa: E402


def main(model_path, stl_path, *skin):
    skin = [float(s) for s in skin]
    data = open(model_path, "rb").read()
    with ssm.Context(arena_bytes=1 << 22) as context:
        model = ssm.Model(context, data)
        info = model.info()
        triangles = list(info.triangles[:3 * info.triangle_count])
        landmarks = model.landmarks()
        _, vertices, _, result = model.template_from_measurements(*skin)
        model.close()
    stl = open(stl_path, "rb").read()
    count = struct.unpack_from("<I", stl, 80)[0]
    assert count == len(triangles) // 3, (count, len(triangles) // 3)
    assert len(stl) == 84 + 50 * count, len(stl)
    for t in range(count):
        coords = struct.unpack_from("<9f", stl, 84 + 50 * t + 12)
        for k in range(3):
            v = triangles[3 * t + k]
            want = struct.unpack("<3f", struct.pack("<3f", *vertices[3 * v:3 * v + 3]))
            assert coords[3 * k:3 * k + 3] == want, (t, k, coords[3 * k:3 * k + 3], want)
    # Landmarks on a triangle (the shipped model's porions) become extra points at their
    # barycentric position; they lie on the surface, so the vertex height is not changed.
    points, ids = list(vertices), {}
    for name, kind, element, weights in landmarks:
        if kind == ssm.LANDMARK_VERTEX:
            ids[name] = element
            continue
        corners = triangles[3 * element:3 * element + 3]
        ids[name] = len(points) // 3
        points += [sum(w * vertices[3 * c + i] for w, c in zip(weights, corners)) for i in range(3)]
    fitted = measure(points, ids)
    for i in range(3):
        assert abs(fitted[i] - result.bone_mm[i]) < 0.1, (i, fitted[i], result.bone_mm[i])
    print("template STL matches the kernel: %d triangles, measured %s mm" %
          (count, ", ".join("%.3f" % f for f in fitted)))


if __name__ == "__main__":
    main(*sys.argv[1:])
