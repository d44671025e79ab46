// Digitally reconstructed radiographs (DRRs, Lamecker 2008, Sec. 7.4: the simulated X-ray
// projections of CT volumes): per detector pixel the line integral of the attenuation along
// the ray from the source to the pixel centre, L = sum mu ds, sampled by ray marching through
// the trilinear interpolant of the volume, and the transmitted intensity of Beer-Lambert's
// law, I = I0 exp(-L).
//
// The volume is a caller-owned grid (the layout of ssm::Image: x fastest, then y, then z; one
// channel); its value at continuous index q is the trilinear interpolant of the voxel values
// at the integer indices, defined between the outermost voxel centres (0 <= q_a <= size_a - 1)
// and 0 (air) outside them. A voxel's physical position is origin + sum_a index_a *
// spacing[a] * axis[a], as in image.h. Values are attenuation coefficients (1/length unit,
// times `scale`), or CT numbers in Hounsfield units: mu = mu_water (1 + HU / 1000), never
// below 0 (air and below give no attenuation).
//
// Each ray is clipped to the grid's box (in index space, so rotated volumes work) and to the
// source-detector segment, then cut into equal steps of at most `step` and sampled at the
// midpoints (exact for the linear pieces; the error is of the order of step^2 at the voxel
// faces the ray crosses).
//
// Kernel code: fixed memory. The caller gives the output array; rows run on the given thread
// pool (or the calling thread); nothing is allocated.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/diagnostics.h"
#include "core/thread_pool.h"
#include "xray/camera.h"

namespace ssm::xray {

struct VolumeView {
  const float* values = nullptr;  // size[0] * size[1] * size[2] values
  uint32_t size[3] = {0, 0, 0};
  double spacing[3] = {1, 1, 1};
  double origin[3] = {0, 0, 0};
  double axis[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};  // unit directions of the index axes
};

enum class VolumeValues : uint32_t {
  kAttenuation = 0,  // mu = scale * value (1 / length unit)
  kHounsfield = 1,   // mu = mu_water * (1 + value / 1000), clamped at 0
};

struct DrrOptions {
  VolumeValues values = VolumeValues::kAttenuation;
  double scale = 1;        // kAttenuation: mu per unit of the values
  double mu_water = 0.02;  // kHounsfield: water's mu, 1/mm (about 70 keV)
  double step = 0;         // longest marching step (length unit); 0: half the finest spacing
};

struct DrrReport {
  size_t covered = 0;  // pixels with L > 0
  double max_line_integral = 0;
};

// out[row * width + column] = L of the pixel's ray (camera.width * camera.height floats,
// `count`). kInvalidArgument / kNonFinite naming the field for a bad camera (validate_camera),
// an empty or null volume, spacings that are not positive, axes that do not span 3-D, a bad
// step or scale; kBufferTooSmall when count is short. pool: null = the calling thread.
[[nodiscard]] Status drr_line_integrals(const VolumeView& volume, const Camera& camera,
                                        const DrrOptions& options, float* out, size_t count,
                                        ThreadPool* pool, DrrReport* report, Diagnostics& diag);

// Beer-Lambert: intensity[i] = i0 * exp(-line_integral[i]) (in place when the arrays alias).
void drr_intensity(const float* line_integral, size_t count, double i0, float* intensity);

}  // namespace ssm::xray
