// Image features of projections (Lamecker 2008, Sec. 7.3): the silhouette of a thickness image
// (its pixels with thickness > 0), the silhouette's contour, exact Euclidean distance
// transforms (Felzenszwalb & Huttenlocher 2012, "Distance transforms of sampled functions":
// the lower envelope of parabolas, one pass over the columns, one over the rows), the
// symmetric contour distance D of eq. 7.3 and the 2 x 2 pyramid of the multi-resolution search.
//
// Images are row major, width x height, pixel (x, y) at [y * width + x]; masks hold 0 or 1.
// Distances are in pixels (multiply by the pixel size for lengths).
//
// Kernel code: every function works on caller buffers and allocates nothing.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/diagnostics.h"

namespace ssm::xray {

// mask[i] = 1 where thickness[i] > 0 (NaN counts as outside), else 0. Returns the count of 1s.
size_t silhouette(const float* thickness, size_t count, uint8_t* mask);

// contour[i] = 1 for the mask pixels with a 4-neighbour outside the mask; pixels beyond the
// image border count as outside (a silhouette cut by the border has its contour there).
// Returns the number of contour pixels.
size_t contour(const uint8_t* mask, uint32_t width, uint32_t height, uint8_t* contour);

// Doubles of scratch the distance transform needs for a width x height image.
size_t distance_transform_scratch(uint32_t width, uint32_t height);

// out[i] = squared Euclidean distance (in pixels^2) from pixel i to the nearest pixel with
// features[i] != 0; +inf everywhere when there is none. Exact: every value is an integer,
// representable in float up to 2^24 (images up to 2896 x 2896). kBufferTooSmall when scratch
// holds fewer than distance_transform_scratch() doubles.
[[nodiscard]] Status squared_distance_transform(const uint8_t* features, uint32_t width,
                                                uint32_t height, float* out, double* scratch,
                                                size_t scratch_count, Diagnostics& diag);

// Eq. 7.3 on two silhouettes, discretised on the pixel grid: the contours s, s' (contour()),
// D = sum over x in s of d(x, s')^2 + sum over x' in s' of d(x', s)^2, with d the Euclidean
// distance to the other contour (eq. 7.2), in pixels^2 per contour pixel (times pixel size^3
// for the integral in length units).
struct ContourDistance {
  double d = 0;         // eq. 7.3; +inf when exactly one of the contours is empty
  size_t pixels_a = 0;  // |s|
  size_t pixels_b = 0;  // |s'|
  double rms = 0;       // sqrt(d / (|s| + |s'|)): the RMS contour distance in pixels
  double max = 0;       // the largest d(x, .) over both contours (symmetric Hausdorff)
};

// The buffers contour_distance works in: two contour masks and two distance images of
// width * height each, and distance_transform_scratch() doubles.
struct ContourBuffers {
  uint8_t* contour_a = nullptr;
  uint8_t* contour_b = nullptr;
  float* distance_a = nullptr;  // squared distance to contour a
  float* distance_b = nullptr;
  double* scratch = nullptr;
  size_t scratch_count = 0;
};

[[nodiscard]] Status contour_distance(const uint8_t* mask_a, const uint8_t* mask_b, uint32_t width,
                                      uint32_t height, const ContourBuffers& buffers,
                                      ContourDistance* out, Diagnostics& diag);

// Size of the next coarser pyramid level: (n + 1) / 2 (matches coarser_camera()).
inline uint32_t coarser_size(uint32_t n) { return (n + 1) / 2; }

// Coarse pixel (i, j) = the mean of the fine pixels 2i..2i+1 x 2j..2j+1 that exist (the last
// row / column of an odd image averages one pixel across). NaN propagates.
void downsample_mean(const float* in, uint32_t width, uint32_t height, float* out);
// The same for masks: 1 if any fine pixel of the block is 1 (the silhouette of the mean of a
// thickness image, since thickness >= 0).
void downsample_any(const uint8_t* in, uint32_t width, uint32_t height, uint8_t* out);

// A picture of a projection: gray = 255 * value / max_value (clamped; NaN black), overlaid
// with up to two contours (NULL = none): contour_a red, contour_b green, both yellow.
// rgb holds 3 bytes per pixel.
void overlay_picture(const float* values, uint32_t width, uint32_t height, float max_value,
                     const uint8_t* contour_a, const uint8_t* contour_b, uint8_t* rgb);

}  // namespace ssm::xray
