#!/usr/bin/env python3
"""Writes the malformed-volume corpus (NIfTI-1 and NRRD) next to this script. The files are
committed; this script documents how each was made and recreates them byte for byte.
tests/image/volume_malformed_test.cpp holds the expected status and message keyword of each."""
import gzip
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))


def write(name, data):
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)


def nifti(dims=(3, 4, 3, 2, 1, 1, 1, 1), datatype=2, bitpix=8, pixdim=(1, 1, 1, 1),
          vox_offset=352.0, sform=None, magic=b"n+1\0", sizeof_hdr=348, data=None):
    h = bytearray(348)
    struct.pack_into("<i", h, 0, sizeof_hdr)
    struct.pack_into("<8h", h, 40, *dims)
    struct.pack_into("<hh", h, 70, datatype, bitpix)
    struct.pack_into("<8f", h, 76, *(list(pixdim) + [0] * (8 - len(pixdim))))
    struct.pack_into("<f", h, 108, vox_offset)
    if sform is not None:
        struct.pack_into("<h", h, 254, 1)
        struct.pack_into("<12f", h, 280, *sform)
    h[344:348] = magic
    count = 1
    for d in dims[1:dims[0] + 1]:
        count *= max(d, 0)
    if data is None:
        data = bytes(range(count)) if bitpix == 8 else bytes(count * bitpix // 8)
    return bytes(h) + b"\0" * 4 + data


def nrrd(fields, data=b"\0" * 24, blank=True):
    text = "NRRD0004\n" + "".join(f + "\n" for f in fields) + ("\n" if blank else "")
    return text.encode() + data


BASE = ["type: uint8", "dimension: 3", "sizes: 4 3 2", "encoding: raw"]

# NIfTI-1
write("short.nii", nifti()[:100])
write("bad_sizeof.nii", nifti(sizeof_hdr=540))
write("two_file.nii", nifti(magic=b"ni1\0"))
write("bad_magic.nii", nifti(magic=b"abc\0"))
write("seven_dims.nii", nifti(dims=(7, 4, 3, 2, 1, 1, 1, 1)))
write("time_points.nii", nifti(dims=(4, 4, 3, 2, 3, 1, 1, 1)))
write("complex.nii", nifti(datatype=32, bitpix=64))
write("bitpix_mismatch.nii", nifti(datatype=4, bitpix=8))
write("vox_offset_inside_header.nii", nifti(vox_offset=100.0))
write("truncated.nii", nifti()[:352 + 10])
write("negative_dim.nii", nifti(dims=(3, 4, -3, 2, 1, 1, 1, 1), data=b"\0" * 24))
write("zero_pixdim.nii", nifti(pixdim=(1, 1, 0, 1)))
write("singular_sform.nii", nifti(sform=(1, 1, 0, 0, 1, 1, 0, 0, 0, 0, 1, 0)))
write("nan_value.nii", nifti(dims=(3, 2, 1, 1, 1, 1, 1, 1), datatype=16, bitpix=32,
                              data=struct.pack("<2f", 1.0, float("nan"))))
write("truncated.nii.gz", gzip.compress(nifti(), mtime=0)[:-30])

# NRRD
write("no_magic.nrrd", b"NRRX0004\n" + nrrd(BASE)[9:])
write("no_type.nrrd", nrrd(BASE[1:]))
write("unknown_type.nrrd", nrrd(["type: block"] + BASE[1:]))
write("sizes_mismatch.nrrd", nrrd(["type: uint8", "dimension: 3", "sizes: 4 3", "encoding: raw"]))
write("no_encoding.nrrd", nrrd(BASE[:3]))
write("bzip2.nrrd", nrrd(BASE[:3] + ["encoding: bzip2"]))
write("no_endian.nrrd", nrrd(["type: int16"] + BASE[1:], data=b"\0" * 48))
write("short_data.nrrd", nrrd(BASE, data=b"\0" * 20))
write("bad_direction.nrrd", nrrd(BASE + ["space: left-posterior-superior",
                                         "space directions: (1,0,0) (0,1) (0,0,1)"]))
write("byte_skip.nrrd", nrrd(BASE + ["byte skip: -1"]))
write("list_data_file.nhdr", nrrd(BASE + ["data file: LIST"], data=b"", blank=False))
write("missing_data_file.nhdr", nrrd(BASE + ["data file: missing_data_file.raw"], data=b"",
                                     blank=False))
# a complete gzip header, then a deflate block of the reserved type 3
GZIP_HEADER = b"\x1f\x8b\x08\x00\x00\x00\x00\x00\x00\x03"
write("bad_gzip.nrrd", nrrd(BASE[:3] + ["encoding: gzip"], data=GZIP_HEADER + b"\xff\xff\xff\xff"))
write("ascii_count.nrrd", nrrd(["type: float", "dimension: 2", "sizes: 2 2", "encoding: ascii"],
                               data=b"1 2 3\n"))
write("no_blank_line.nrrd", nrrd(BASE, data=b"", blank=False))
write("nan_float.nrrd", nrrd(["type: float", "dimension: 2", "sizes: 2 1", "encoding: raw",
                              "endian: little"], data=struct.pack("<2f", 0.0, float("inf"))))
write("field_without_colon.nrrd", nrrd(BASE + ["spacings 1 1 1"]))
