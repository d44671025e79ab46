#!/usr/bin/env python3
"""Writes the malformed-mesh corpus next to this script. The files are committed; this script
documents how each was made and recreates them byte for byte (fixed seed for the garbage).
tests/mesh/mesh_malformed_test.cpp holds the expected status and message keyword of each."""
import os
import random
import struct
import zlib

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


# ---- VTK legacy (.vtk) and XML (.vtp) ----
def vtk_legacy(points, polys, binary=False, counts=None, point_type="float"):
    nv, nf = counts if counts else (len(points), len(polys))
    size = sum(len(p) + 1 for p in polys)
    head = (f"# vtk DataFile Version 3.0\ncorpus\n{'BINARY' if binary else 'ASCII'}\n"
            f"DATASET POLYDATA\nPOINTS {nv} {point_type}\n").encode()
    if binary:
        body = b"".join(struct.pack(">3f", *p) for p in points) + b"\n"
        body += f"POLYGONS {nf} {size}\n".encode()
        body += b"".join(struct.pack(">%di" % (len(p) + 1), len(p), *p) for p in polys) + b"\n"
    else:
        body = "".join((p if isinstance(p, str) else " ".join(str(c) for c in p)) + "\n"
                       for p in points).encode()
        body += f"POLYGONS {nf} {size}\n".encode()
        body += "".join(" ".join(str(i) for i in (len(p),) + tuple(p)) + "\n" for p in polys).encode()
    return head + body


def vtp(points, conn, offsets, fmt="ascii", extra_root="", npoints=None, point_text=None,
        conn_text=None):
    n = len(points) if npoints is None else npoints
    pts = point_text if point_text is not None else " ".join(str(c) for p in points for c in p)
    con = conn_text if conn_text is not None else " ".join(str(i) for i in conn)
    return (f'<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" '
            f'byte_order="LittleEndian"{extra_root}>\n<PolyData>\n'
            f'<Piece NumberOfPoints="{n}" NumberOfPolys="{len(offsets)}">\n'
            f'<Points><DataArray type="Float32" NumberOfComponents="3" format="{fmt}">{pts}'
            f'</DataArray></Points>\n<Polys>\n'
            f'<DataArray type="Int32" Name="connectivity" format="{fmt}">{con}</DataArray>\n'
            f'<DataArray type="Int32" Name="offsets" format="ascii">'
            f'{" ".join(str(o) for o in offsets)}</DataArray>\n'
            f'</Polys>\n</Piece>\n</PolyData>\n</VTKFile>\n')


TETRA_CONN = [i for f in TETRA_F for i in f]
TETRA_OFFSETS = [3, 6, 9, 12]
write("truncated_binary.vtk", vtk_legacy(TETRA_V, TETRA_F, binary=True)[:-30])
write("truncated_points.vtk", vtk_legacy(TETRA_V, TETRA_F, binary=True)[:len(
    b"# vtk DataFile Version 3.0\ncorpus\nBINARY\nDATASET POLYDATA\nPOINTS 4 float\n") + 20])
write("huge_count.vtk", vtk_legacy(TETRA_V, TETRA_F, counts=(4000000000, 4)))
write("huge_cells.vtk", vtk_legacy(TETRA_V, TETRA_F, binary=True).replace(
    b"POLYGONS 4 16", b"POLYGONS 1000000 4000000"))
write("cell_list_mismatch.vtk", vtk_legacy(TETRA_V, TETRA_F).replace(b"POLYGONS 4 16",
                                                                     b"POLYGONS 4 17") + b"0\n")
write("out_of_range.vtk", vtk_legacy(TETRA_V, TETRA_F[:3] + [(1, 2, 7)]))
write("out_of_range_binary.vtk", vtk_legacy(TETRA_V, TETRA_F[:3] + [(1, 2, -1)], binary=True))
write("nan.vtk", vtk_legacy(TETRA_V[:2] + ["nan 1 0"] + TETRA_V[3:], TETRA_F))
write("bad_token.vtk", vtk_legacy(TETRA_V[:1] + ["1 1.5abc 0"] + TETRA_V[2:], TETRA_F))
write("unstructured_grid.vtk", b"# vtk DataFile Version 3.0\ncorpus\nASCII\n"
      b"DATASET UNSTRUCTURED_GRID\nPOINTS 0 float\n")
write("not_vtk.vtk", b"solid not a vtk file\n")
write("bad_offsets_v51.vtk", b"# vtk DataFile Version 5.1\ncorpus\nASCII\nDATASET POLYDATA\n"
      b"POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 2 3\nOFFSETS vtktypeint64\n0 9000000\n"
      b"CONNECTIVITY vtktypeint64\n0 1 2\n")
write("lines_only.vtk", b"# vtk DataFile Version 3.0\ncorpus\nASCII\nDATASET POLYDATA\n"
      b"POINTS 3 float\n0 0 0 1 0 0 0 1 0\nLINES 2 6\n2 0 1\n2 1 2\n")
write("binary_long.vtk", b"# vtk DataFile Version 3.0\ncorpus\nBINARY\nDATASET POLYDATA\n"
      b"POINTS 1 long\n" + b"\0" * 24 + b"\n")
write("point_data_count.vtk", vtk_legacy(TETRA_V, TETRA_F) + b"POINT_DATA 5\n")

write("out_of_range.vtp", vtp(TETRA_V, TETRA_CONN[:-1] + [9], TETRA_OFFSETS))
write("nan.vtp", vtp(TETRA_V[:2] + [(float("nan"), 1, 0)] + TETRA_V[3:], TETRA_CONN,
                     TETRA_OFFSETS))
write("huge_count.vtp", vtp(TETRA_V, TETRA_CONN, TETRA_OFFSETS, npoints=4000000000))
write("too_few_values.vtp", vtp(TETRA_V, TETRA_CONN, TETRA_OFFSETS, npoints=5))
tetra_points = b"".join(struct.pack("<3f", *p) for p in TETRA_V)
b64 = __import__("base64").b64encode
write("bad_base64.vtp", vtp(TETRA_V, TETRA_CONN, TETRA_OFFSETS, fmt="binary",
                            point_text=(b64(struct.pack("<I", 48) + tetra_points)[:-8].decode()
                                        + "!@#$%^&*"),
                            conn_text=b64(struct.pack("<I12i", 48, *TETRA_CONN)).decode()))
write("wrong_byte_count.vtp", vtp(TETRA_V, TETRA_CONN, TETRA_OFFSETS, fmt="binary",
                                  point_text=b64(struct.pack("<I", 4800) + tetra_points).decode(),
                                  conn_text=b64(struct.pack("<I12i", 48, *TETRA_CONN)).decode()))
zheader = struct.pack("<4I", 1, 32768, 48, 20)
write("bad_zlib.vtp", vtp(TETRA_V, TETRA_CONN, TETRA_OFFSETS, fmt="binary",
                          extra_root=' compressor="vtkZLibDataCompressor"',
                          point_text=b64(zheader + b"\x78\x9c" + b"\xa5" * 18).decode(),
                          conn_text=""))
short = zlib.compress(tetra_points[:40])
write("short_zlib.vtp", vtp(TETRA_V, TETRA_CONN, TETRA_OFFSETS, fmt="binary",
                            extra_root=' compressor="vtkZLibDataCompressor"',
                            point_text=b64(struct.pack("<4I", 1, 32768, 48, len(short))
                                           + short).decode(), conn_text=""))
write("zlib_bomb_header.vtp", vtp(TETRA_V, TETRA_CONN, TETRA_OFFSETS, fmt="binary",
                                  extra_root=' compressor="vtkZLibDataCompressor"',
                                  npoints=8192,
                                  point_text=b64(struct.pack("<6I", 3, 32768, 0, 1, 1, 1)
                                                 + b"xxx").decode(), conn_text=""))
write("lz4.vtp", vtp(TETRA_V, TETRA_CONN, TETRA_OFFSETS,
                     extra_root=' compressor="vtkLZ4DataCompressor"'))
write("unstructured.vtp", b'<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid">'
      b'<UnstructuredGrid/></VTKFile>\n')
write("truncated.vtp", vtp(TETRA_V, TETRA_CONN, TETRA_OFFSETS)[:200])
appended = (struct.pack("<Q", 48) + tetra_points + struct.pack("<Q", 48)
            + struct.pack("<12i", *TETRA_CONN))
write("truncated_appended.vtp",
      b'<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" '
      b'header_type="UInt64">\n<PolyData>\n<Piece NumberOfPoints="4" NumberOfPolys="4">\n'
      b'<Points><DataArray type="Float32" NumberOfComponents="3" format="appended" offset="0"/>'
      b'</Points>\n<Polys>\n<DataArray type="Int32" Name="connectivity" format="appended" '
      b'offset="56"/>\n<DataArray type="Int32" Name="offsets" format="ascii">3 6 9 12'
      b'</DataArray>\n</Polys>\n</Piece>\n</PolyData>\n<AppendedData encoding="raw">\n_'
      + appended[:80] + b"\n</AppendedData>\n</VTKFile>\n")
