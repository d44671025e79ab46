#!/usr/bin/env python3
"""An independent decode of a NIfTI-1 file (gzip, struct and numpy only; no code shared with
the C++ reader) for tests/image/volume_io_test.cpp: prints the header's dimensions, spacing,
the sform's world position of a few voxels in LPS millimetres, and statistics of the data."""
import gzip
import struct
import sys

import numpy as np

raw = open(sys.argv[1], "rb").read()
if raw[:2] == b"\x1f\x8b":
    raw = gzip.decompress(raw)
dims = struct.unpack_from("<8h", raw, 40)
datatype, bitpix = struct.unpack_from("<hh", raw, 70)
pixdim = struct.unpack_from("<8f", raw, 76)
vox_offset = int(struct.unpack_from("<f", raw, 108)[0])
srow = np.array(struct.unpack_from("<12f", raw, 280), dtype=np.float64).reshape(3, 4)
dtype = {2: np.uint8, 4: np.int16, 512: np.uint16, 16: np.float32}[datatype]
n = dims[1] * dims[2] * dims[3]
data = np.frombuffer(raw, dtype=dtype, count=n, offset=vox_offset).astype(np.float64)
vol = data.reshape((dims[3], dims[2], dims[1]))  # [z, y, x]
print("dims", dims[1], dims[2], dims[3])
print("pixdim", pixdim[1], pixdim[2], pixdim[3])
print("sum", repr(float(data.sum())))
print("nonzero", int(np.count_nonzero(data)))
print("max", repr(float(data.max())))
for (i, j, k) in [(0, 0, 0), (90, 108, 90), (180, 216, 180), (37, 150, 101)]:
    ras = srow @ np.array([i, j, k, 1.0])
    print("voxel", i, j, k, repr(float(vol[k, j, i])), repr(-ras[0]), repr(-ras[1]), repr(ras[2]))
