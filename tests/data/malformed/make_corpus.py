#!/usr/bin/env python3
"""Writes the malformed-mesh corpus next to this script. The files are committed; this script
documents how each was made and recreates them byte for byte (fixed seed for the garbage).
tests/mesh/mesh_malformed_test.cpp holds the expected status and message keyword of each."""
import os
import random
import struct

HERE = os.path.dirname(os.path.abspath(__file__))

TETRA_V = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
TETRA_F = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def write(name, data):
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)


def off(vertices, faces, counts=None):
    nv, nf = counts if counts else (len(vertices), len(faces))
    lines = ["OFF", f"{nv} {nf} 0"]
    lines += [v if isinstance(v, str) else " ".join(str(c) for c in v) for v in vertices]
    lines += [f if isinstance(f, str) else " ".join(str(i) for i in (len(f),) + tuple(f))
              for f in faces]
    return "\n".join(lines) + "\n"


def ply_ascii(vertices, faces, counts=None):
    nv, nf = counts if counts else (len(vertices), len(faces))
    head = ["ply", "format ascii 1.0", f"element vertex {nv}", "property float x",
            "property float y", "property float z", f"element face {nf}",
            "property list uchar int vertex_indices", "end_header"]
    body = [" ".join(str(c) for c in v) for v in vertices]
    body += [" ".join(str(i) for i in (len(f),) + tuple(f)) for f in faces]
    return "\n".join(head + body) + "\n"


def ply_binary(vertices, faces, counts=None):
    nv, nf = counts if counts else (len(vertices), len(faces))
    head = ("ply\nformat binary_little_endian 1.0\n"
            f"element vertex {nv}\nproperty float x\nproperty float y\nproperty float z\n"
            f"element face {nf}\nproperty list uchar int vertex_indices\nend_header\n").encode()
    body = b"".join(struct.pack("<3f", *v) for v in vertices)
    body += b"".join(struct.pack("<B3i", 3, *f) for f in faces)
    return head + body


def stl_binary(triangles, count=None):
    data = b"binary stl from make_corpus.py".ljust(80, b" ")
    data += struct.pack("<I", len(triangles) if count is None else count)
    for t in triangles:
        data += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *p) for p in t) + b"\0\0"
    return data


def stl_ascii(triangles, close=True):
    out = ["solid corpus"]
    for t in triangles:
        out += ["facet normal 0 0 0", "outer loop"] + [f"vertex {p[0]} {p[1]} {p[2]}" for p in t]
        out += ["endloop", "endfacet"]
    if close:
        out.append("endsolid corpus")
    return "\n".join(out) + "\n"


tetra_tris = [tuple(TETRA_V[i] for i in f) for f in TETRA_F]

# Truncated, one per format (and per encoding).
write("truncated_ascii.ply", ply_ascii(TETRA_V, TETRA_F)[:-30])
write("truncated_binary.ply", ply_binary(TETRA_V, TETRA_F)[:-20])
write("truncated.off", off(TETRA_V, TETRA_F)[:-14])
write("truncated.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0")
write("truncated_ascii.stl", stl_ascii(tetra_tris)[:-40])
write("truncated_binary.stl", stl_binary(tetra_tris)[:-25])

# Counts that disagree with the data.
write("wrong_count.ply", ply_ascii(TETRA_V, TETRA_F, counts=(4, 5)) + "\n\n\n\n\n\n\n\n\n")
write("wrong_count.off", off(TETRA_V, TETRA_F, counts=(4, 5)))

# Non-finite coordinates.
nan_v = [TETRA_V[0], TETRA_V[1], (float("nan"), 1, 0), TETRA_V[3]]
write("nan_binary.ply", ply_binary(nan_v, TETRA_F))
write("nan_ascii.off", off(TETRA_V[:2] + ["nan 1 0"] + TETRA_V[3:], TETRA_F))
write("inf.obj", "v 0 0 0\nv 1 0 0\nv 0 inf 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
inf_tris = [list(t) for t in tetra_tris]
inf_tris[1][2] = (0, 0, float("inf"))
write("inf_binary.stl", stl_binary(inf_tris))

# Indices out of range.
write("out_of_range.off", off(TETRA_V, TETRA_F[:3] + [(1, 2, 7)]))
write("out_of_range_binary.ply", ply_binary(TETRA_V, TETRA_F[:3] + [(1, 2, 4)]))
write("out_of_range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n")
write("zero_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n")

# Face-level problems.
# A closed tetrahedron plus a separate sliver whose three corners are collinear.
write("zero_area.off", off(TETRA_V + [(3, 0, 0), (4, 0, 0), (5, 0, 0)], TETRA_F + [(4, 5, 6)]))
write("duplicate_faces.off", off(TETRA_V, TETRA_F + [(1, 0, 2)]))
write("non_manifold_edge.off",
      off([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1)], [(0, 1, 2), (1, 0, 3), (0, 1, 4)]))
write("two_vertex_face.off", off([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)],
                                 TETRA_F[:3] + [(1, 2)]))
write("unreferenced_vertex.off", off(TETRA_V + [(5, 5, 5)], TETRA_F))
write("bad_token.off", off(TETRA_V[:1] + ["1 abc 0"] + TETRA_V[2:], TETRA_F))
# Junk glued to a data line's last number: a stream reads "7abc" as 7 and "0x14" as 0 and drops
# the rest of the line, so these must be refused by the line check.
write("junk_after_vertex.off", off(TETRA_V[:2] + ["0 1 7abc"] + TETRA_V[3:], TETRA_F))
write("hex_vertex.off", off(TETRA_V[:3] + ["0 0 0x14"], TETRA_F))
write("junk_after_face.off", off(TETRA_V, TETRA_F[:1] + ["3 0 1 3abc"] + TETRA_F[2:]))
write("hex_face_index.off", off(TETRA_V, TETRA_F[:3] + ["3 1 2 0x3"]))

# Empty files and empty meshes.
for ext in ("ply", "off", "obj", "stl"):
    write(f"empty.{ext}", b"")
write("no_faces.off", off(TETRA_V, []))

# Binary garbage from a fixed seed.
rng = random.Random(20241213)
write("garbage.ply", rng.randbytes(700))
write("garbage.stl", rng.randbytes(700))

# Huge declared counts in small files.
write("huge_count.ply", ply_ascii(TETRA_V, TETRA_F, counts=(4000000000, 4)))
write("huge_count.off", off(TETRA_V, TETRA_F, counts=(4000000000, 4)))
write("huge_count.stl", stl_binary(tetra_tris[:1], count=4000000000))
write("overflow_count.ply", ply_ascii(TETRA_V, TETRA_F, counts=(99999999999, 4)))

# Headers OpenMesh would hang on or misread.
write("no_end_header.ply", "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n")
write("binary.off", b"OFF BINARY\n" + struct.pack("<3i", 4, 4, 0) + b"\0" * 48)
write("double_coords_binary.ply",
      b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\n"
      b"property double y\nproperty double z\nelement face 1\n"
      b"property list uchar int vertex_indices\nend_header\n" + b"\0" * 72 + struct.pack("<B3i", 3, 0, 1, 2))
