#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets (tests/fuzz/corpus/<target>/), deterministically.

    tests/fuzz/make_corpus.py          rewrite the generated seeds (gen-*), copy the data seeds

Seeds are small valid inputs plus a few invalid ones, from tests/data, tests/data/malformed,
data/complexes, and generated here (scanner frames with their CRC32C, caliper reports, scripts,
point clouds, ...). Files named regression-* are reproducers of bugs the fuzzers found; this
script leaves them alone. The corpus of the .ssm loader (corpus/model) is written by
tests/model/model_file_test.cpp, not here.
"""
import os
import shutil
import struct
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CORPUS = os.path.join(ROOT, "tests", "fuzz", "corpus")


def crc32c(data):
    crc = 0xFFFFFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ (0x82F63B78 if crc & 1 else 0)
    return crc ^ 0xFFFFFFFF


def put(target, name, data):
    directory = os.path.join(CORPUS, target)
    os.makedirs(directory, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(directory, name), "wb") as f:
        f.write(data)


def clear_generated():
    if not os.path.isdir(CORPUS):
        return
    for target in os.listdir(CORPUS):
        if target == "model":
            continue
        directory = os.path.join(CORPUS, target)
        for name in os.listdir(directory):
            if not name.startswith("regression-"):
                os.remove(os.path.join(directory, name))


# --- meshes ---------------------------------------------------------------------------------

TET_V = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
TET_F = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def ply_ascii(colors=False, quality=False):
    props = "property float x\nproperty float y\nproperty float z\n"
    if colors:
        props += "property uchar red\nproperty uchar green\nproperty uchar blue\n"
    if quality:
        props += "property float quality\n"
    text = ("ply\nformat ascii 1.0\ncomment fuzz seed\nelement vertex 4\n" + props +
            "element face 4\nproperty list uchar int vertex_indices\nend_header\n")
    for i, v in enumerate(TET_V):
        text += "%g %g %g" % v
        if colors:
            text += " %d %d %d" % (10 * i, 200, 255 - i)
        if quality:
            text += " %g" % (0.5 * i)
        text += "\n"
    for f in TET_F:
        text += "3 %d %d %d\n" % f
    return text


def ply_binary(big):
    order = ">" if big else "<"
    head = ("ply\nformat binary_%s_endian 1.0\nelement vertex 4\nproperty float x\n"
            "property float y\nproperty float z\nelement face 4\n"
            "property list uchar int vertex_indices\nend_header\n" % ("big" if big else "little"))
    body = b"".join(struct.pack(order + "3f", *v) for v in TET_V)
    body += b"".join(struct.pack(order + "B3i", 3, *f) for f in TET_F)
    return head.encode() + body


def stl_binary(tris):
    data = b"fuzz seed".ljust(80, b"\0") + struct.pack("<I", len(tris))
    for t in tris:
        data += struct.pack("<3f", 0, 0, 0)
        for v in t:
            data += struct.pack("<3f", *v)
        data += b"\0\0"
    return data


def stl_ascii(tris):
    text = "solid seed\n"
    for t in tris:
        text += "  facet normal 0 0 0\n    outer loop\n"
        for v in t:
            text += "      vertex %g %g %g\n" % v
        text += "    endloop\n  endfacet\n"
    return text + "endsolid seed\n"


def meshes():
    data_dirs = [os.path.join(ROOT, "tests", "data", "meshes"),
                 os.path.join(ROOT, "tests", "data", "vtk"),
                 os.path.join(ROOT, "tests", "data", "malformed")]
    for ext in ("ply", "obj", "stl", "off", "vtk", "vtp"):
        for directory in data_dirs:
            for name in sorted(os.listdir(directory)):
                if name.endswith("." + ext):
                    target = "mesh_" + ext
                    os.makedirs(os.path.join(CORPUS, target), exist_ok=True)
                    shutil.copyfile(os.path.join(directory, name),
                                    os.path.join(CORPUS, target, "data-" + name))
    put("mesh_ply", "gen-ascii.ply", ply_ascii())
    put("mesh_ply", "gen-colors-quality.ply", ply_ascii(colors=True, quality=True))
    put("mesh_ply", "gen-binary-le.ply", ply_binary(False))
    put("mesh_ply", "gen-binary-be.ply", ply_binary(True))
    put("mesh_ply", "gen-points.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n"
        "property float y\nproperty float z\nend_header\n0 0 0\n1 2 3\n")
    tris = [tuple(TET_V[i] for i in f) for f in TET_F]
    put("mesh_stl", "gen-binary.stl", stl_binary(tris))
    put("mesh_stl", "gen-ascii.stl", stl_ascii(tris))
    put("mesh_stl", "gen-collapsed.stl", stl_binary(tris + [(TET_V[0], TET_V[0], TET_V[1])]))
    obj = "".join("v %g %g %g\n" % v for v in TET_V) + "".join(
        "f %d %d %d\n" % tuple(i + 1 for i in f) for f in TET_F)
    put("mesh_obj", "gen-tetrahedron.obj", obj)
    put("mesh_obj", "gen-slashes.obj", "# seed\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\n"
        "vt 0 0\nf 1/1/1 2/1/1 3/1/1 4/1/1\n")
    put("mesh_obj", "gen-negative.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n")
    off = "OFF\n4 4 6\n" + "".join("%g %g %g\n" % v for v in TET_V) + "".join(
        "3 %d %d %d\n" % f for f in TET_F)
    put("mesh_off", "gen-tetrahedron.off", off)
    put("mesh_off", "gen-coff.off", "COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n"
        "0 1 0 0 0 255 255\n3 0 1 2\n")
    put("mesh_off", "gen-quad.off", "OFF\n# comment\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n")


# --- JSON files -----------------------------------------------------------------------------

def json_files():
    complexes = os.path.join(ROOT, "data", "complexes")
    os.makedirs(os.path.join(CORPUS, "cell_complex"), exist_ok=True)
    for name in sorted(os.listdir(complexes)):
        shutil.copyfile(os.path.join(complexes, name),
                        os.path.join(CORPUS, "cell_complex", "data-" + name))
    put("cell_complex", "gen-triangle.json",
        '{"format": "ssmkit-cell-complex", "format_version": 1, "vertices": ["a", "b", "c"],\n'
        ' "edges": [{"from": "a", "to": "b"}, {"from": "b", "to": "c"},\n'
        '           {"name": "ca", "from": "c", "to": "a", "boundary": true}],\n'
        ' "cells": [{"name": "only", "edges": ["1", "2", "ca"]}]}\n')
    put("cell_complex", "gen-via-loop.json",
        '{"format": "ssmkit-cell-complex", "format_version": 1, "vertices": ["a", "c", "d"],\n'
        ' "edges": [{"name": "loop", "from": "a", "to": "a", "via": ["c", "d"]}],\n'
        ' "cells": [{"name": "in", "edges": ["loop"]}, {"name": "out", "edges": ["-loop"]}]}\n')
    put("cell_complex", "bad-escape.json", '{"format": "ssmkit-cell-complex\\u0041", "vertices": [1e999]}')
    put("cell_complex", "bad-deep.json", "[" * 200 + "]" * 200)

    put("landmarks", "gen-doc.json",
        '{\n  "format": "ssmkit-landmarks",\n  "format_version": 1,\n  "units": "mm",\n'
        '  "mesh": "healthy_0000.ply",\n  "vertex_count": 15873,\n  "landmarks": [\n'
        '    {"name": "nasion", "position": [0.1, 57.7, 0.0], "vertex": 15406, "on_surface": true, '
        '"exact_vertex": true},\n'
        '    {"name": "sella", "position": [-1e-3, 2.5E1, -30], "vertex": -1, "on_surface": false, '
        '"exact_vertex": false}\n  ]\n}\n')
    put("landmarks", "gen-minimal.json",
        '{"format": "ssmkit-landmarks", "landmarks": [{"name": "a", "position": [1, 2, 3]}]}')
    put("landmarks", "gen-escapes.json",
        '{"format": "ssmkit-landmarks", "landmarks": [{"name": "a\\"b\\\\c\\n", '
        '"position": [1.5, -2, 3e2], "vertex": 7}]}')
    put("landmarks", "bad-vertex.json",
        '{"format": "ssmkit-landmarks", "landmarks": [{"name": "a", "position": [1, 2, 3], '
        '"vertex": 2.5}]}')


# --- ssmkit lists ---------------------------------------------------------------------------

def lists():
    put("shape_list", "gen-two.txt", "a.off\nb.off\n")
    put("shape_list", "gen-comments.txt", "# population\n\n  a.off  # first\nb.off\na.off\n")
    put("shape_list", "gen-mismatch.txt", "a.off\nc.off\n")
    put("shape_list", "gen-missing.txt", "a.off\nmissing.off\n")
    put("shape_list", "gen-counts", "C1,2,5,10")
    put("shape_list", "gen-ranges", "C1-10,15,3-4")
    put("shape_list", "bad-counts", "C0,-1,99999999999999999999")


# --- firmware-host --------------------------------------------------------------------------

def frame(ftype, flags, scan_id, seq, count, payload):
    head = struct.pack("<IBBHIIII", 0x534D5353, 1, ftype, flags, scan_id, seq, count, len(payload))
    body = head + payload
    return body + struct.pack("<I", crc32c(body))


def points(scan_id, seq, pts, normals=None):
    payload = b""
    for i, p in enumerate(pts):
        payload += struct.pack("<3f", *p)
        if normals:
            payload += struct.pack("<3f", *normals[i])
    return frame(1, 1 if normals else 0, scan_id, seq, len(pts), payload)


def end(scan_id, seq, total_frames, total_points, normals=False):
    return frame(2, 1 if normals else 0, scan_id, seq, 0,
                 struct.pack("<IIQ", total_frames, 0, total_points))


def host():
    a = points(7, 0, [(1, 2, 3), (4, 5, 6), (-1.5, 0, 1e3)])
    b = points(7, 1, [(0, 0, 1)])
    n = points(7, 0, [(1, 2, 3), (4, 5, 6)], [(0, 0, 1), (0, 1, 0)])
    e = end(7, 2, 2, 4)
    put("scanner_frame", "gen-points", a)
    put("scanner_frame", "gen-normals", n)
    put("scanner_frame", "gen-end", e)
    put("scanner_frame", "gen-bad-crc", a[:-1] + bytes([a[-1] ^ 1]))
    ident = struct.pack("<IBBHI", 0x534D5353, 1, 0, 5461, 1) + b"SN0001".ljust(24, b"\0") + \
        b"SSM bridge".ljust(28, b"\0")
    put("scanner_frame", "gen-identity", ident)

    def stream(options, transfers):
        data = bytes([options]) + struct.pack("<I", 7)
        for t in transfers:
            data += struct.pack("<H", len(t)) + t
        return data
    put("scanner_stream", "gen-complete", stream(0, [a, b, e]))
    put("scanner_stream", "gen-late-duplicate", stream(0, [b, a, a, e, b]))
    put("scanner_stream", "gen-gap", stream(1, [b, e]))
    put("scanner_stream", "gen-sealed", stream(2, [a, b, e[:-4] + b"\0\0\0\0"]))
    put("scanner_stream", "gen-normals", stream(0, [n, end(7, 1, 1, 2, True)]))

    def key(usage, shift=False):
        return bytes([0x02 if shift else 0, 0, usage, 0, 0, 0, 0, 0]) + bytes(8)
    usage = {str(d): 0x1E + d - 1 for d in range(1, 10)}
    usage.update({"0": 0x27, ".": 0x37, "-": 0x2D, " ": 0x2C, "m": 0x10, "i": 0x0C, "n": 0x11,
                  "\r": 0x28})

    def typed(text):
        return b"".join(key(usage[c]) for c in text)
    put("wedge", "gen-mm", b"\0" + typed("152.3\r"))
    put("wedge", "gen-inch", b"\1" + typed("6 in\r-0.25mm\r"))
    put("wedge", "gen-stray", b"\0" + typed("12") + key(0x04) + typed("\r"))
    put("wedge", "gen-rollover", b"\0" + bytes([0, 0, 1, 1, 1, 1, 1, 1]) + typed("1\r"))

    put("itn", "gen-value", b"\0" + b"01A+00012.345\r")
    put("itn", "gen-inch", b"\1" + b"01A-0.5000\r\0\0\0\0\0\0")
    put("itn", "gen-errors", b"\0" + b"911\r918\r915\r")
    put("opto", "gen-value", b"\0" + b"+12.345 mm\r")
    put("opto", "gen-ident", b"\0" + b"SY289.1\r")
    put("opto", "gen-errors", b"\1" + b"ERR3\r 0.5000 in\r-1.2\r")

    def digimatic(nibbles):
        out = bytearray([0xD1, 0, 0, 0, 0, 0, 0, 0])
        for i, v in enumerate(nibbles):
            out[1 + i // 2] |= v if i % 2 == 0 else v << 4
        return bytes(out)
    put("digimatic", "gen-mm", digimatic([15, 15, 15, 15, 0, 0, 1, 2, 3, 4, 5, 2, 0]))
    put("digimatic", "gen-inch-negative", digimatic([15, 15, 15, 15, 8, 0, 0, 0, 5, 0, 0, 4, 1]))
    put("digimatic", "gen-errors", bytes([0xDE, 1, 0, 0, 0, 0, 0, 0, 0xDE, 2, 0, 0, 0, 0, 0, 0]))
    bits = []
    for v in [15, 15, 15, 15, 0, 0, 0, 1, 0, 0, 0, 1, 0]:
        bits += [(v >> b) & 1 for b in range(4)]
    put("digimatic", "gen-bits", bytes(bits))

    put("script", "gen-readings", "152.3\n6 in\n  12.5 mm \r\n")
    put("script", "gen-bad", "abc\n\n1e3\n0x14\n12.\n")
    put("script", "gen-no-newline", "98.75")

    put("cloud", "gen-ascii.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
        "property float y\nproperty float z\nproperty float nx\nproperty float ny\n"
        "property float nz\nend_header\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n")
    put("cloud", "gen-binary.ply", ply_binary(False))
    put("cloud", "gen-binary-be.ply", ply_binary(True))
    put("cloud", "gen-points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\n")
    tris = [tuple(TET_V[i] for i in f) for f in TET_F]
    put("cloud", "gen-binary.stl", stl_binary(tris))
    put("cloud", "gen-ascii.stl", stl_ascii(tris[:2]))

    put("allowlist", "gen-usb", "# calipers\nwedge hid 1209:C0DE WDG0042\n\n  itn usb 0fe7:4001  # cable\r\n"
        "digimatic hid 1209:d161\nscanner usb 1209:5353 SCN1\n")
    put("allowlist", "gen-serial", "opto serial /dev/serial/by-id/usb-FTDI_TTL232R-if00-port0\n"
        "opto\tserial /dev/ttyACM0 baud=9600 request=PRI unit=in ident=none\r\n")
    put("allowlist", "bad", "wedge hid 12345:1\nopto serial ttyUSB0 baud=4801\n")
    put("allowlist", "gen-instruments", "wedge hid 1209:c0de WDG0042 instrument=sliding_caliper\n"
        "opto serial /dev/ttyUSB0 instrument=spreading_caliper,sliding_caliper baud=9600\n"
        "digimatic hid 1209:d161 instrument=tape\n")


def main():
    clear_generated()
    meshes()
    json_files()
    lists()
    host()
    total = 0
    for directory, _, files in os.walk(CORPUS):
        total += sum(os.path.getsize(os.path.join(directory, f)) for f in files)
    print("make_corpus: %d bytes under %s" % (total, os.path.relpath(CORPUS, ROOT)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
