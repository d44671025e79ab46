#!/usr/bin/env python3
"""Checks a template STL written by ssm-host against the kernel called directly through the
Python binding (abi/python/ssm.py): same model, same three skin measurements -> the STL's
triangles must carry exactly the template's vertices (float32 bit patterns) in the model's
triangle order; and the template measured here (porion width, nasion-occiput, vertex height by
their definitions) must match the bone-level measurements within 0.1 mm.
usage: check_template_stl.py MODEL.ssm TEMPLATE.stl WIDTH NASION_OCCIPUT VERTEX_HEIGHT"""
import os
import struct
import sys

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
sys.path.insert(0, os.path.join(ROOT, "abi", "python"))
sys.path.insert(0, os.path.join(ROOT, "tests", "abi"))
import ssm  # noqa: E402
from test_template import measure  # noqa: E402


def main(model_path, stl_path, *skin):
    skin = [float(s) for s in skin]
    data = open(model_path, "rb").read()
    # The model's own memory (its template workspace and read-outs), as the library says.
    with ssm.Context(arena_bytes=ssm.model_memory_required(data)) as context:
        model = ssm.Model(context, data)
        triangles = model.triangles()
        landmarks = model.landmarks()
        _, vertices, _, result = model.template_from_measurements(*skin)
        model.close()
    stl = open(stl_path, "rb").read()
    count = struct.unpack_from("<I", stl, 80)[0]
    assert count == len(triangles), (count, len(triangles))
    assert len(stl) == 84 + 50 * count, len(stl)
    # The STL's triangles: normal, three corners, attribute (little-endian float32 / uint16).
    record = np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])
    corners = np.frombuffer(stl, dtype=record, count=count, offset=84)["corners"]
    want = vertices[triangles]  # float32, as the STL stores them
    mismatch = np.argwhere(corners != want)
    assert len(mismatch) == 0, ("triangle, corner, axis", mismatch[0], corners[tuple(mismatch[0])],
                                want[tuple(mismatch[0])])
    # Landmarks on a triangle (the shipped model's porions) become extra points at their
    # barycentric position; they lie on the surface, so the vertex height is not changed.
    points, ids = [vertices.astype(np.float64)], {}  # in double precision from here on
    for name, kind, element, weights in landmarks:
        if kind == ssm.LANDMARK_VERTEX:
            ids[name] = element
            continue
        a, b, c = points[0][triangles[element]]
        ids[name] = sum(len(p) for p in points)
        points.append([weights[0] * a + weights[1] * b + weights[2] * c])
    fitted = measure(np.concatenate(points), ids)
    for i in range(3):
        assert abs(fitted[i] - result.bone_mm[i]) < 0.1, (i, fitted[i], result.bone_mm[i])
    print("template STL matches the kernel: %d triangles, measured %s mm" %
          (count, ", ".join("%.3f" % f for f in fitted)))


if __name__ == "__main__":
    main(*sys.argv[1:])
