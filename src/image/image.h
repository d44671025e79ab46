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

}  // namespace ssm
