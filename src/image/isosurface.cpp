#include "image/isosurface.h"

#include <array>
#include <cmath>
#include <unordered_map>

#include "geometry/vec3.h"

namespace ssm {
using Vec = geometry::Vec3d;

Status extract_isosurface(const Image& image, double level, int channel, Isosurface* out,
                          Diagnostics& diag) {
  out->positions.clear();
  out->triangles.clear();
  if (image.dimension != 3) {
    return diag.fail(Status::kInvalidArgument, "isosurface: the image is %d-D (needs 3-D)",
                     image.dimension);
  }
  if (channel < 0 || channel >= image.channels) {
    return diag.fail(Status::kInvalidArgument, "isosurface: channel %d, the image has %d", channel,
                     image.channels);
  }
  if (!std::isfinite(level)) {
    return diag.fail(Status::kInvalidArgument, "isosurface: the level %g is not finite", level);
  }
  const size_t nx = image.size[0], ny = image.size[1], nz = image.size[2];
  auto id = [&](size_t x, size_t y, size_t z) { return (z * ny + y) * nx + x; };
  auto value = [&](uint64_t i) {
    return static_cast<double>(
        image.values[i * static_cast<size_t>(image.channels) + static_cast<size_t>(channel)]);
  };
  auto position = [&](uint64_t i) {
    const double index[3] = {static_cast<double>(i % nx), static_cast<double>(i / nx % ny),
                             static_cast<double>(i / nx / ny)};
    double p[3];
    for (int c = 0; c < 3; ++c) {
      p[c] = image.origin[c];
      for (int a = 0; a < 3; ++a) p[c] += index[a] * image.spacing[a] * image.axis[a][c];
    }
    return Vec{p[0], p[1], p[2]};
  };
  // One vertex per cut grid edge (the pair of grid points), shared by the tetrahedra on it.
  std::unordered_map<uint64_t, uint32_t> cut;
  const uint64_t grid = uint64_t{nx} * ny * nz;
  bool overflow = false;
  auto vertex = [&](uint64_t inside, uint64_t outside) -> uint32_t {
    const uint64_t a = std::min(inside, outside), b = std::max(inside, outside);
    const uint64_t key = a * grid + b;  // grid^2 < 2^64 for grids below 2^32 points
    const auto found = cut.find(key);
    if (found != cut.end()) return found->second;
    const double va = value(inside), vb = value(outside);
    const double t = (va - level) / (va - vb);  // va >= level > vb
    const Vec pa = position(inside), pb = position(outside);
    if (out->positions.size() / 3 >= UINT32_MAX) {
      overflow = true;
      return 0;
    }
    const auto index = static_cast<uint32_t>(out->positions.size() / 3);
    out->positions.push_back(static_cast<float>(pa.x + t * (pb.x - pa.x)));
    out->positions.push_back(static_cast<float>(pa.y + t * (pb.y - pa.y)));
    out->positions.push_back(static_cast<float>(pa.z + t * (pb.z - pa.z)));
    cut.emplace(key, index);
    return index;
  };
  // A triangle of cut points, turned so its normal points from `inside` to `outside`.
  auto emit = [&](uint32_t a, uint32_t b, uint32_t c, uint64_t inside, uint64_t outside) {
    auto p = [&](uint32_t i) {
      return Vec{out->positions[3 * size_t{i}], out->positions[3 * size_t{i} + 1],
                 out->positions[3 * size_t{i} + 2]};
    };
    const Vec n = cross(p(b) - p(a), p(c) - p(a));
    if (dot(n, position(outside) - position(inside)) < 0) std::swap(b, c);
    out->triangles.insert(out->triangles.end(), {a, b, c});
  };
  // The six tetrahedra of a cube (corner bit 1: +x, 2: +y, 4: +z) along the diagonal 0-7.
  constexpr int kTets[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7},
                               {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};
  if (nx < 2 || ny < 2 || nz < 2) return Status::kOk;
  for (size_t z = 0; z + 1 < nz; ++z) {
    for (size_t y = 0; y + 1 < ny; ++y) {
      for (size_t x = 0; x + 1 < nx; ++x) {
        uint64_t corner[8];
        for (int k = 0; k < 8; ++k) corner[k] = id(x + (k & 1), y + (k >> 1 & 1), z + (k >> 2 & 1));
        for (const auto& tet : kTets) {
          uint64_t in[4], outs[4];
          int n_in = 0, n_out = 0;
          for (const int k : tet) {
            if (value(corner[k]) >= level) {
              in[n_in++] = corner[k];
            } else {
              outs[n_out++] = corner[k];
            }
          }
          if (n_in == 0 || n_out == 0) continue;
          if (n_in == 1) {
            emit(vertex(in[0], outs[0]), vertex(in[0], outs[1]), vertex(in[0], outs[2]), in[0],
                 outs[0]);
          } else if (n_out == 1) {
            emit(vertex(in[0], outs[0]), vertex(in[1], outs[0]), vertex(in[2], outs[0]), in[0],
                 outs[0]);
          } else {
            // Two in, two out: the quad a0-b0, a0-b1, a1-b1, a1-b0 in cyclic order.
            const uint32_t q0 = vertex(in[0], outs[0]), q1 = vertex(in[0], outs[1]);
            const uint32_t q2 = vertex(in[1], outs[1]), q3 = vertex(in[1], outs[0]);
            emit(q0, q1, q2, in[0], outs[1]);
            emit(q0, q2, q3, in[1], outs[0]);
          }
          if (overflow) {
            return diag.fail(Status::kOutOfMemory,
                             "isosurface: more than 2^32 - 1 vertices (image %zu x %zu x %zu)", nx,
                             ny, nz);
          }
        }
      }
    }
  }
  return Status::kOk;
}

}  // namespace ssm
