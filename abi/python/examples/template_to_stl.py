"""The cranial template for three caliper readings on the shipped default model, as a binary STL.
Run from the repository root:
    PYTHONPATH=abi/python /usr/bin/python3 abi/python/examples/template_to_stl.py template.stl"""
import os
import sys

import numpy as np

import ssm

out_path = sys.argv[1] if len(sys.argv) > 1 else "template.stl"
with open("data/models/infant-neurocranium.ssm", "rb") as f:
    data = f.read()
with ssm.Context(arena_bytes=ssm.model_memory_required(data)) as context:
    with ssm.Model(context, data) as model:
        # Caliper readings at the skin, mm: porion width, nasion-occiput, vertex height.
        template = model.template_from_measurements(95.0, 114.0, 111.0)
        triangles = model.triangles()  # (T, 3) uint32, a view of the model's own array

corners = template.vertices[triangles]  # (T, 3, 3) float32: the corners of each triangle
normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
lengths = np.linalg.norm(normals, axis=1, keepdims=True)
normals = np.divide(normals, lengths, out=np.zeros_like(normals), where=lengths > 0)
record = np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])
stl = np.zeros(len(triangles), record)
stl["normal"], stl["corners"] = normals, corners
# Written whole or not at all: a temporary file next to the target, then renamed over it.
with open(out_path + ".tmp", "wb") as f:
    f.write(b"ssmkit cranial template".ljust(80, b" "))
    f.write(np.uint32(len(stl)).tobytes())
    f.write(stl.tobytes())
    f.flush()
    os.fsync(f.fileno())
os.replace(out_path + ".tmp", out_path)
print(f"{out_path}: {len(stl)} triangles, scale {template.result.scale:.3f}, "
      f"Mahalanobis distance {template.result.mahalanobis:.2f}")
