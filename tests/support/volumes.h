// Small 3-D test volumes (heap; tests only): an all-zero single-channel volume with the given
// size and spacing, and a reference to one voxel.
#pragma once

#include <cstddef>

#include "image/image.h"

namespace ssm::test {

inline Image zero_volume(size_t nx, size_t ny, size_t nz, double sx, double sy, double sz) {
  Image image;
  image.dimension = 3;
  image.size[0] = nx;
  image.size[1] = ny;
  image.size[2] = nz;
  image.spacing[0] = sx;
  image.spacing[1] = sy;
  image.spacing[2] = sz;
  image.values.assign(nx * ny * nz, 0.0f);
  return image;
}

inline float& voxel(Image& image, size_t x, size_t y, size_t z) {
  return image.values[(z * image.size[1] + y) * image.size[0] + x];
}

}  // namespace ssm::test
