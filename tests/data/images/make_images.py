#!/usr/bin/env python3
"""Writes small MetaImage fixtures (and, in malformed/, files each reader check must refuse)
with the standard library and zlib only. tests/image/metaimage_test.cpp holds the expected
values: pixel value = x + 10 y + 100 z - 50 (+ 1000 c for channel c) unless said otherwise.
The files are committed; this recreates them byte for byte."""
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
CODES = {"MET_CHAR": "b", "MET_UCHAR": "B", "MET_SHORT": "h", "MET_USHORT": "H", "MET_INT": "i",
         "MET_UINT": "I", "MET_FLOAT": "f", "MET_DOUBLE": "d"}


def write(name, data):
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)


def values(size, channels=1, offset=-50):
    nx, ny, nz = (list(size) + [1])[:3]
    return [x + 10 * y + 100 * z + offset + 1000 * c
            for z in range(nz) for y in range(ny) for x in range(nx) for c in range(channels)]


def header(ndims, size, etype, msb=False, compressed=False, extra="", data_file="LOCAL",
           channels=None, compressed_size=None):
    lines = ["ObjectType = Image", f"NDims = {ndims}", "BinaryData = True",
             f"BinaryDataByteOrderMSB = {'True' if msb else 'False'}",
             f"CompressedData = {'True' if compressed else 'False'}"]
    if compressed_size is not None:
        lines.append(f"CompressedDataSize = {compressed_size}")
    lines += [l for l in extra.split("\n") if l]
    lines.append("DimSize = " + " ".join(str(s) for s in size))
    if channels:
        lines.append(f"ElementNumberOfChannels = {channels}")
    lines += [f"ElementType = {etype}", f"ElementDataFile = {data_file}"]
    return ("\n".join(lines) + "\n").encode()


def pixels(etype, vals, msb=False):
    return struct.pack((">" if msb else "<") + "%d%s" % (len(vals), CODES[etype]), *vals)


# one 2-D 3 x 2 image per element type (MET_UCHAR / MET_USHORT / MET_UINT with offset +5)
for etype in CODES:
    unsigned = etype in ("MET_UCHAR", "MET_USHORT", "MET_UINT")
    vals = values((3, 2), offset=5 if unsigned else -50)
    write(f"type_{etype.lower()}.mha", header(2, (3, 2), etype) + pixels(etype, vals))

# 3-D, big-endian, zlib, spacing, offset and a rotation about z
geometry = ("TransformMatrix = 0 1 0 -1 0 0 0 0 1\nOffset = 10 20 30\n"
            "CenterOfRotation = 0 0 0\nAnatomicalOrientation = RAI\nElementSpacing = 0.5 0.75 2")
data = zlib.compress(pixels("MET_SHORT", values((4, 3, 2)), msb=True))
write("ct_short_msb_zlib.mha", header(3, (4, 3, 2), "MET_SHORT", msb=True, compressed=True,
                                      extra=geometry, compressed_size=len(data)) + data)
# two channels of doubles
write("two_channels_double.mha", header(2, (3, 2), "MET_DOUBLE", channels=2)
      + pixels("MET_DOUBLE", values((3, 2), channels=2)))
# header + separate raw file
write("labels.mhd", header(3, (3, 2, 2), "MET_USHORT", data_file="labels.raw",
                           extra="ElementSpacing = 1 1 2.5"))
write("labels.raw", pixels("MET_USHORT", values((3, 2, 2), offset=5)))

# ---- malformed: each must be refused with the named reason
M = "malformed/"
good = pixels("MET_FLOAT", values((3, 2)))
write(M + "truncated.mha", header(2, (3, 2), "MET_FLOAT") + good[:-5])
write(M + "trailing_bytes.mha", header(2, (3, 2), "MET_FLOAT") + good + b"\0\0\0")
write(M + "huge_dims.mha", header(3, (2000000000, 2000000000, 1000), "MET_FLOAT") + good)
write(M + "huge_dims_zlib.mha", header(2, (100000, 100000), "MET_UCHAR", compressed=True)
      + zlib.compress(b"\0" * 64))
write(M + "bad_zlib.mha", header(2, (3, 2), "MET_FLOAT", compressed=True)
      + b"\x78\x9c" + b"\xff" * 20)
write(M + "short_zlib.mha", header(2, (3, 2), "MET_FLOAT", compressed=True)
      + zlib.compress(good[:-4]))
write(M + "nan.mha", header(2, (3, 2), "MET_FLOAT")
      + pixels("MET_FLOAT", [0, 1, 2, float("nan"), 4, 5]))
write(M + "met_long.mha", header(2, (3, 2), "MET_LONG") + b"\0" * 48)
write(M + "ascii_data.mha", header(2, (3, 2), "MET_FLOAT").replace(b"BinaryData = True",
                                                                  b"BinaryData = False")
      + b"0 1 2 3 4 5\n")
write(M + "four_dims.mha", header(4, (3, 2, 1, 1), "MET_FLOAT") + good)
write(M + "list_files.mhd", header(2, (3, 2), "MET_FLOAT", data_file="LIST") + b"a.raw\n")
write(M + "missing_raw.mhd", header(2, (3, 2), "MET_FLOAT", data_file="missing.raw"))
write(M + "no_data_file.mha", b"ObjectType = Image\nNDims = 2\nDimSize = 3 2\n")
write(M + "not_metaimage.mha", b"\x89PNG\r\n\x1a\n" + b"\0" * 40)
write(M + "dims_mismatch.mha", header(2, (3, 2, 4), "MET_FLOAT") + good)
write(M + "object_mesh.mha", header(2, (3, 2), "MET_FLOAT").replace(b"ObjectType = Image",
                                                                   b"ObjectType = Mesh") + good)
write(M + "empty.mha", b"")
# A byte count no double holds exactly (a fuzzer found the cast overflowing).
write(M + "huge_compressed_size.mha",
      header(2, (3, 2), "MET_FLOAT", compressed=True).replace(
          b"CompressedData = True", b"CompressedData = True\nCompressedDataSize = 1e300")
      + zlib.compress(good))
