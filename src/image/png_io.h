// PNG files through libpng: 16-bit grayscale in and out (projections, thickness images in a
// fixed length unit per gray level) and 8-bit RGB out (pictures with overlays).
// Writes are atomic (temporary file + rename, core/file_io.h).
//
// Modelling code: uses the heap.
#pragma once

#include <cstdint>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"

namespace ssm {

struct GrayImage16 {
  uint32_t width = 0;
  uint32_t height = 0;
  std::vector<uint16_t> values;  // row major, width * height
};

// Writes a 16-bit grayscale PNG. kInvalidArgument for an empty image, kIo on a write failure.
Status write_png_gray16(const char* path, const uint16_t* values, uint32_t width, uint32_t height,
                        Diagnostics& diag);

// Writes an 8-bit RGB PNG (3 bytes per pixel, row major).
Status write_png_rgb8(const char* path, const uint8_t* rgb, uint32_t width, uint32_t height,
                      Diagnostics& diag);

// Reads a grayscale PNG (1, 2, 4, 8 or 16 bits; 8-bit and lower are scaled to 16 bits so that
// white is 65535). Refused by name (kUnsupported): colour, palette and alpha images, interlaced
// files. kMalformed for a file that is not a PNG or is truncated; kIo when it cannot be read.
Status read_png_gray16(const char* path, GrayImage16* out, Diagnostics& diag);

}  // namespace ssm
