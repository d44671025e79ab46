// Image: a 2-D or 3-D image on a regular grid (size, spacing, origin, axis directions) with one
// or more channels per pixel, stored as float32; and reading MetaImage files (.mha, and .mhd
// with its raw data file), as ITK, 3D Slicer and the cuMIP cranial maps write them.
//
// Layout of `values`: channels vary fastest, then x, then y, then z:
//   values[((z * size[1] + y) * size[0] + x) * channels + c]
// The physical position of pixel (i, j, k) is origin + sum_a index_a * spacing[a] * axis[a].
//
// MetaImage keys read (an "=" separated text header, one key per line, ending with
// ElementDataFile): ObjectType = Image, NDims (2 or 3), DimSize, ElementSpacing (default 1),
// Offset / Origin / Position (default 0), TransformMatrix / Rotation / Orientation (default
// identity; the first NDims numbers are the direction of the first image axis, as ITK writes
// them), ElementNumberOfChannels (default 1), ElementType (MET_CHAR, MET_UCHAR, MET_SHORT,
// MET_USHORT, MET_INT, MET_UINT, MET_FLOAT, MET_DOUBLE), BinaryData = True,
// BinaryDataByteOrderMSB / ElementByteOrderMSB, CompressedData (zlib) with the optional
// CompressedDataSize, HeaderSize = 0, ElementDataFile = LOCAL or a file name next to the header.
// Keys that only describe (CenterOfRotation, AnatomicalOrientation, ElementSize, Comment, Name,
// Modality, ...) and unknown keys (ITK writes its metadata dictionary as extra keys) are ignored.
// Refused by name: other ObjectTypes, NDims outside 2..3, other element types (MET_LONG,
// MET_ULONG_LONG, vector types, ...), BinaryData = False (ascii pixels), ElementDataFile = LIST
// or a file pattern, HeaderSize other than 0, pixel data of the wrong size, non-finite values
// (unless allowed). MET_INT / MET_UINT / MET_DOUBLE values are rounded to float (integers are
// exact up to 2^24).
//
// Modelling code: uses the heap.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"

namespace ssm {

enum class PixelType { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

// "MET_CHAR", "MET_UCHAR", ... as in the file.
const char* metaimage_type_name(PixelType type);

struct Image {
  int dimension = 0;           // 2 or 3
  size_t size[3] = {0, 0, 0};  // pixels per axis; size[2] == 1 for 2-D images
  double spacing[3] = {1, 1, 1};
  double origin[3] = {0, 0, 0};
  double axis[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};  // axis[a] = direction of image axis a
  int channels = 1;
  PixelType stored_type = PixelType::kFloat32;  // the type in the file
  std::vector<float> values;

  size_t pixel_count() const { return size[0] * size[1] * size[2]; }
  float at(size_t x, size_t y, size_t z, int channel) const {
    return values[((z * size[1] + y) * size[0] + x) * static_cast<size_t>(channels) +
                  static_cast<size_t>(channel)];
  }
  void clear() { *this = Image(); }
};

struct ImageReadOptions {
  bool allow_non_finite = false;  // float images: keep NaN/inf instead of refusing the file
};

struct ImageReadReport {
  bool compressed = false;
  bool big_endian = false;
  bool separate_data_file = false;  // .mhd: the pixels were in ElementDataFile
  size_t ignored_keys = 0;          // descriptive or unknown header keys
};

// Reads `path` (.mha or .mhd) into `out`. On failure `out` is cleared and `diag` holds a
// message that starts with the path and names the key or the problem.
Status read_metaimage(const char* path, Image* out, Diagnostics& diag,
                      const ImageReadOptions& options = {}, ImageReadReport* report = nullptr);

// Inrimage (.inr, as CGAL's image demos and the INRIA tools write it): a text header of 256-byte
// blocks from "#INRIMAGE-4#{" to "##}", "KEY=value" lines: XDIM, YDIM, ZDIM (required), VDIM
// (channels, default 1), TYPE ("float", "unsigned fixed", "signed fixed"), PIXSIZE ("N bits":
// 8/16/32 for fixed, 32/64 for float), CPU (decm, alpha, pc: little-endian; sun, sgi:
// big-endian; default decm), VX/VY/VZ (spacing, default 1), XO/YO/ZO (origin, default 0);
// SCALE and lines starting with '#' are ignored. The pixel data must follow with exactly
// XDIM*YDIM*ZDIM*VDIM values. ZDIM 1 is a 2-D image. Refused by name: a missing or unclosed
// header, a header not a multiple of 256 bytes, a key without '=', unknown TYPE / PIXSIZE /
// CPU, dimensions outside [1, 2^31) or non-numeric, pixel data of the wrong size, non-finite
// values (unless allowed).
Status read_inrimage(const char* path, Image* out, Diagnostics& diag,
                     const ImageReadOptions& options = {});
// The same on bytes in memory; `name` starts the messages (the fuzz target's entry).
Status parse_inrimage(std::string_view bytes, const char* name, Image* out, Diagnostics& diag,
                      const ImageReadOptions& options = {});

}  // namespace ssm
