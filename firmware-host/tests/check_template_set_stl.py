#!/usr/bin/env python3
"""Checks a template STL written by ssm-host for a measurement set against the kernel called
directly through the Python binding (abi/python/ssm.py): the same model, readings and frame ->
ssm_template_from_measurement_set's vertices, float32 bit for bit, in the model's triangle
order. In the head frame the template's porion midpoint must also be the origin (1e-3 mm).
usage: check_template_set_stl.py MODEL.ssm TEMPLATE.stl head|model NAME=MM:SD [NAME=MM:SD ...]"""
import os
import struct
import sys

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
sys.path.insert(0, os.path.join(ROOT, "abi", "python"))
import ssm  # noqa: E402


def main(model_path, stl_path, frame, *readings):
    assert frame in ("head", "model"), frame
    values = {}
    for item in readings:
        name, value = item.split("=")
        mm, sd = value.split(":")
        values[name] = (float(mm), float(sd))
    options = ssm.template_set_options_default()
    options.head_frame = 1 if frame == "head" else 0
    data = open(model_path, "rb").read()
    # The model's own memory (its template workspace and read-outs), as the library says.
    with ssm.Context(arena_bytes=ssm.model_memory_required(data)) as context:
        model = ssm.Model(context, data)
        triangles = model.triangles()
        _, vertices, _, result = model.template_from_measurement_set(values, options)
        model.close()
    stl = open(stl_path, "rb").read()
    count = struct.unpack_from("<I", stl, 80)[0]
    assert count == len(triangles), (count, len(triangles))
    assert len(stl) == 84 + 50 * count, len(stl)
    record = np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])
    corners = np.frombuffer(stl, dtype=record, count=count, offset=84)["corners"]
    want = vertices[triangles]
    mismatch = np.argwhere(corners != want)
    assert len(mismatch) == 0, ("triangle, corner, axis", mismatch[0], corners[tuple(mismatch[0])],
                                want[tuple(mismatch[0])])
    if frame == "head":
        # The kernel's landmarks and frame are in the model frame: the porion midpoint is the
        # frame's origin, which the head-frame vertices put at 0.
        origin = np.array(result.head_frame[0:3])
        landmarks = np.array(result.landmarks_mm[0:6]).reshape(2, 3)
        assert np.allclose(landmarks.mean(axis=0), origin, atol=1e-3), (landmarks, origin)
    print("template STL matches the kernel's measurement-set template (%s frame): %d triangles" %
          (frame, count))


if __name__ == "__main__":
    main(*sys.argv[1:])
