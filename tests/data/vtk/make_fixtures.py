#!/usr/bin/env python3
"""Writes the small VTK fixtures next to this script with the standard library and zlib only,
independently of ssmkit's writers: one mesh (a square pyramid: a quad base and four triangles,
a float point scalar "height", an RGB colour per point, some arrays a reader must read over) in
every encoding the readers take. tests/mesh/mesh_vtk_test.cpp compares each with the constants
below. The files are committed; this recreates them byte for byte."""
import base64
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))

POINTS = [(0.0, 0.0, 0.0), (2.0, 0.0, 0.0), (2.0, 2.0, 0.0), (0.0, 2.0, 0.0), (1.0, 1.0, 1.5)]
POLYS = [(0, 3, 2, 1), (0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4)]
HEIGHT = [0.0, 0.25, 0.5, 0.75, 1.5]
COLORS = [(255, 0, 0), (0, 255, 0), (0, 0, 255), (10, 20, 30), (200, 100, 50)]


def write(name, data):
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)


def fmt(v):
    return repr(float(v))


# ---------------------------------------------------------------- legacy .vtk
def legacy(binary, v51=False, double=False):
    out = [f"# vtk DataFile Version {'5.1' if v51 else '3.0'}\n".encode(), b"pyramid fixture\n",
           b"BINARY\n" if binary else b"ASCII\n", b"DATASET POLYDATA\n",
           f"POINTS {len(POINTS)} {'double' if double else 'float'}\n".encode()]
    coords = [c for p in POINTS for c in p]
    if binary:
        out.append(struct.pack(">%d%s" % (len(coords), "d" if double else "f"), *coords) + b"\n")
    else:
        out.append((" ".join(fmt(c) for c in coords) + "\n").encode())
    if v51:
        offsets = [0]
        for p in POLYS:
            offsets.append(offsets[-1] + len(p))
        conn = [i for p in POLYS for i in p]
        out.append(f"POLYGONS {len(offsets)} {len(conn)}\n".encode())
        for label, values in (("OFFSETS", offsets), ("CONNECTIVITY", conn)):
            out.append(f"{label} vtktypeint64\n".encode())
            if binary:
                out.append(struct.pack(">%dq" % len(values), *values) + b"\n")
            else:
                out.append((" ".join(str(v) for v in values) + "\n").encode())
    else:
        size = sum(len(p) + 1 for p in POLYS)
        out.append(f"POLYGONS {len(POLYS)} {size}\n".encode())
        ints = [v for p in POLYS for v in (len(p),) + p]
        if binary:
            out.append(struct.pack(">%di" % len(ints), *ints) + b"\n")
        else:
            out.append(("\n".join(" ".join(str(i) for i in (len(p),) + p) for p in POLYS) + "\n").encode())
    # cell data (read over), then point data: scalars kept, normals read over, colours kept
    out.append(f"CELL_DATA {len(POLYS)}\nSCALARS cell_id int 1\nLOOKUP_TABLE default\n".encode())
    ids = list(range(len(POLYS)))
    out.append(struct.pack(">%di" % len(ids), *ids) + b"\n" if binary
               else (" ".join(str(i) for i in ids) + "\n").encode())
    out.append(f"POINT_DATA {len(POINTS)}\nSCALARS height float 1\nLOOKUP_TABLE default\n".encode())
    out.append(struct.pack(">%df" % len(HEIGHT), *HEIGHT) + b"\n" if binary
               else (" ".join(fmt(h) for h in HEIGHT) + "\n").encode())
    normals = [0.0, 0.0, 1.0] * len(POINTS)
    out.append(b"NORMALS normals float\n")
    out.append(struct.pack(">%df" % len(normals), *normals) + b"\n" if binary
               else (" ".join(fmt(n) for n in normals) + "\n").encode())
    out.append(b"COLOR_SCALARS rgb 3\n")
    flat = [c for rgb in COLORS for c in rgb]
    out.append(bytes(flat) + b"\n" if binary
               else (" ".join(repr(c / 255.0) for c in flat) + "\n").encode())
    out.append(b"FIELD extra 1\nweight 1 5 double\n")
    weight = [1.0, 2.0, 3.0, 4.0, 5.0]
    out.append(struct.pack(">5d", *weight) + b"\n" if binary
               else (" ".join(fmt(w) for w in weight) + "\n").encode())
    return b"".join(out)


write("pyramid_ascii.vtk", legacy(False))
write("pyramid_binary.vtk", legacy(True))
write("pyramid_double_binary.vtk", legacy(True, double=True))
write("pyramid_v51_ascii.vtk", legacy(False, v51=True))
write("pyramid_v51_binary.vtk", legacy(True, v51=True))
# a triangle strip of 5 points (three triangles, alternating orientation) and two lines
write("strip.vtk", "# vtk DataFile Version 3.0\nstrip\nASCII\nDATASET POLYDATA\nPOINTS 5 float\n"
      "0 0 0 1 0 0 0 1 0 1 1 0 0 2 0\nTRIANGLE_STRIPS 1 6\n5 0 1 2 3 4\nLINES 2 6\n2 0 1\n2 3 4\n")


# ---------------------------------------------------------------- XML .vtp
def arrays(double=False):
    """(section, name, vtk type, struct code, components, values) in file order."""
    offsets, end = [], 0
    for p in POLYS:
        end += len(p)
        offsets.append(end)
    return [
        ("PointData", "height", "Float32", "f", 1, HEIGHT),
        ("PointData", "rgb", "UInt8", "B", 3, [c for rgb in COLORS for c in rgb]),
        ("PointData", "labels", "Int32", "i", 1, [7, 7, 8, 8, 9]),
        ("Points", "Points", "Float64" if double else "Float32", "d" if double else "f", 3,
         [c for p in POINTS for c in p]),
        ("Polys", "connectivity", "Int64", "q", 1, [i for p in POLYS for i in p]),
        ("Polys", "offsets", "Int64", "q", 1, offsets),
    ]


def packed(code, values, big):
    return struct.pack(("%s%d%s" % (">" if big else "<", len(values), code)), *values)


def zlib_blocks(data, block, word, big):
    """vtkZLibDataCompressor layout: header [blocks, block size, last block size, sizes...]."""
    chunks = [data[i:i + block] for i in range(0, len(data), block)]
    streams = [zlib.compress(c) for c in chunks]
    last = len(chunks[-1]) if chunks and len(chunks[-1]) != block else 0
    header = [len(chunks), block, last] + [len(s) for s in streams]
    return struct.pack(("%s%d%s" % (">" if big else "<", len(header), word)), *header), b"".join(streams)


def vtp(mode, header="UInt32", big=False, compress=False, block=32, double=False):
    word = "I" if header == "UInt32" else "Q"
    attrs = (f'type="PolyData" version="1.0" byte_order="{"BigEndian" if big else "LittleEndian"}"'
             f' header_type="{header}"' + (' compressor="vtkZLibDataCompressor"' if compress else ""))
    appended = b""
    sections = {}
    for section, name, vtype, code, comps, values in arrays(double):
        data = packed(code, values, big)
        if compress:
            head, body = zlib_blocks(data, block, word, big)
        else:
            head, body = struct.pack((">" if big else "<") + word, len(data)), data
        tag = f'<DataArray type="{vtype}" Name="{name}" NumberOfComponents="{comps}"'
        if mode == "ascii":
            text = " ".join(fmt(v) if vtype.startswith("Float") else str(v) for v in values)
            element = f'{tag} format="ascii">\n          {text}\n        </DataArray>'
        elif mode == "binary":
            # VTK encodes the header and the data separately when compressing
            text = (base64.b64encode(head) + base64.b64encode(body) if compress
                    else base64.b64encode(head + body)).decode()
            element = f'{tag} format="binary">\n          {text}\n        </DataArray>'
        else:
            element = f'{tag} format="appended" offset="{len(appended)}"/>'
            if mode == "raw":
                appended += head + body
            else:
                appended += (base64.b64encode(head) + base64.b64encode(body) if compress
                             else base64.b64encode(head + body))
        sections.setdefault(section, []).append("        " + element)
    body = [f'<?xml version="1.0"?>\n<VTKFile {attrs}>\n  <PolyData>\n',
            f'    <Piece NumberOfPoints="{len(POINTS)}" NumberOfVerts="0" NumberOfLines="0" '
            f'NumberOfStrips="0" NumberOfPolys="{len(POLYS)}">\n']
    body.append('      <PointData Scalars="height">\n' + "\n".join(sections["PointData"]) +
                "\n      </PointData>\n      <CellData>\n      </CellData>\n")
    for section in ("Points", "Polys"):
        body.append(f"      <{section}>\n" + "\n".join(sections[section]) + f"\n      </{section}>\n")
    body.append("    </Piece>\n  </PolyData>\n")
    out = "".join(body).encode()
    if mode in ("raw", "base64"):
        out += (f'  <AppendedData encoding="{mode}">\n   _').encode() + appended + b"\n  </AppendedData>\n"
    return out + b"</VTKFile>\n"


write("pyramid_ascii.vtp", vtp("ascii"))
write("pyramid_binary.vtp", vtp("binary"))
write("pyramid_binary_uint64_bigendian.vtp", vtp("binary", header="UInt64", big=True))
write("pyramid_appended_raw.vtp", vtp("raw", header="UInt64"))
write("pyramid_appended_base64.vtp", vtp("base64"))
write("pyramid_zlib_binary.vtp", vtp("binary", compress=True))
write("pyramid_zlib_appended_raw.vtp", vtp("raw", header="UInt64", compress=True, double=True))
write("pyramid_zlib_appended_base64.vtp", vtp("base64", compress=True, block=64))
