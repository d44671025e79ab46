// Canny edges of X-ray images (Canny 1986): Gaussian smoothing, the gradient by Sobel
// differences, non-maximum suppression across the edge (the gradient direction quantised to
// the 4 pixel directions) and hysteresis (pixels above `high` seed edges that continue through
// 8-connected pixels above `low`). The silhouette of a radiograph is then the region its outer
// edges enclose (enclosed_region): the thesis fits silhouettes (Sec. 7.3), and real
// radiographs give edges, not masks.
//
// Images are row major, width x height; masks and edge maps hold 0 or 1. Borders replicate
// the outermost pixels.
//
// Kernel code: every function works on caller buffers and allocates nothing.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/diagnostics.h"

namespace ssm::xray {

struct CannyOptions {
  double sigma = 1.0;  // Gaussian SD, pixels (0: no smoothing; at most kMaxCannySigma)
  // Hysteresis thresholds on the gradient magnitude: fractions of its maximum over the image
  // (relative = true) or absolute values per pixel (relative = false); 0 <= low <= high.
  double low = 0.1;
  double high = 0.25;
  bool relative = true;
};
inline constexpr double kMaxCannySigma = 10.0;

// Floats of scratch canny_edges needs: 3 per pixel.
inline size_t canny_scratch_floats(uint32_t width, uint32_t height) {
  return 3 * size_t{width} * height;
}

// edges[i] = 1 on the Canny edges of image (width * height floats, finite), else 0. scratch:
// canny_scratch_floats() floats; stack: width * height uint32 (the hysteresis front).
// *edge_count (optional): the 1s. kInvalidArgument / kBufferTooSmall / kNonFinite naming the
// problem (an empty image, thresholds out of order, sigma out of range, short buffers).
[[nodiscard]] Status canny_edges(const float* image, uint32_t width, uint32_t height,
                                 const CannyOptions& options, float* scratch, size_t scratch_count,
                                 uint32_t* stack, size_t stack_count, uint8_t* edges,
                                 size_t* edge_count, Diagnostics& diag);

// mask[i] = 1 for the pixels not reachable from the image border through 4-connected
// non-edge pixels, without the outline (the edge pixels with a 4-neighbour so reached): the
// region the closed edges enclose (an 8-connected edge curve blocks 4-connected paths), edges
// inside it (an inner table) included. The outline of a radiograph's silhouette lies on its
// first pixels outside (the steepest rise of the smoothed image), so it is not part of it. gap > 0
// also closes gaps of up to 2 gap pixels in the outline: the paths from the border keep `gap`
// pixels (Chebyshev) away from every edge pixel and then grow back by `gap` 4-connected non-edge
// steps. For a closed outline the region then contains the gap = 0 region and differs from it only
// within `gap` pixels of an edge (stair corners the outside cannot re-enter in `gap` steps). stack:
// width * height uint32. Returns the 1s.
size_t enclosed_region(const uint8_t* edges, uint32_t width, uint32_t height, uint32_t gap,
                       uint32_t* stack, uint8_t* mask);

}  // namespace ssm::xray
