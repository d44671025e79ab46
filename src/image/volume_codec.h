// Shared by the volume readers and writers: the size of each pixel type, decoding stored values
// into float32 (either byte order) and encoding float32 into a stored type (little-endian,
// rounded, range-checked). Internal to the image unit.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "core/diagnostics.h"
#include "core/status.h"
#include "image/image.h"

namespace ssm {

size_t pixel_type_bytes(PixelType type);

// Decodes `count` values of `type` at `data` into `out`; kNonFinite naming `name` and the value
// index for NaN / inf (or a double beyond float range) unless `allow_non_finite`.
Status decode_pixels(const uint8_t* data, size_t count, PixelType type, bool big_endian,
                     bool allow_non_finite, const char* name, float* out, Diagnostics& diag);

// Appends `count` values from `values` as little-endian `type` to `out`. kInvalidArgument naming
// `name` and the value index when one is non-finite or outside the type's range (integers are
// rounded to nearest first). Types: kUInt8, kInt16, kUInt16, kFloat32.
Status encode_pixels(const float* values, size_t count, PixelType type, const char* name,
                     std::string* out, Diagnostics& diag);

}  // namespace ssm
