#include "segment/scan_convert.h"

#include <algorithm>
#include <cmath>

#include "core/result.h"
#include "segment/profiles.h"

namespace ssm {

using geometry::Vec3d;

Status scan_convert(std::span<const float> positions, std::span<const uint32_t> triangles,
                    const Image& grid, std::vector<unsigned char>* mask, Diagnostics& diag) {
  VoxelFrame frame;
  SSM_TRY(frame.init(grid, diag));
  const size_t m = positions.size() / 3;
  const size_t nx = grid.size[0], ny = grid.size[1], nz = grid.size[2];
  std::vector<Vec3d> index(m);
  for (size_t v = 0; v < m; ++v) {
    index[v] = frame.to_index({positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]});
  }
  // the line through centre (y, z) is sampled at (y + dy, z + dz): never through a vertex
  constexpr double kDy = 1.1e-6, kDz = 0.7e-6;
  std::vector<std::vector<double>> crossings(ny * nz);
  for (size_t t = 0; t + 2 < triangles.size(); t += 3) {
    const uint32_t ids[3] = {triangles[t], triangles[t + 1], triangles[t + 2]};
    if (ids[0] >= m || ids[1] >= m || ids[2] >= m) {
      return diag.fail(Status::kInvalidArgument,
                       "scan conversion: triangle %zu names vertex beyond the %zu given", t / 3, m);
    }
    const Vec3d& a = index[ids[0]];
    const Vec3d& b = index[ids[1]];
    const Vec3d& c = index[ids[2]];
    const double y0 = std::min({a.y, b.y, c.y}), y1 = std::max({a.y, b.y, c.y});
    const double z0 = std::min({a.z, b.z, c.z}), z1 = std::max({a.z, b.z, c.z});
    const long jy0 = std::max(0L, static_cast<long>(std::ceil(y0 - kDy)));
    const long jy1 = std::min(static_cast<long>(ny) - 1, static_cast<long>(std::floor(y1 - kDy)));
    const long kz0 = std::max(0L, static_cast<long>(std::ceil(z0 - kDz)));
    const long kz1 = std::min(static_cast<long>(nz) - 1, static_cast<long>(std::floor(z1 - kDz)));
    // signed area of the projection onto (y, z)
    const double area = (b.y - a.y) * (c.z - a.z) - (c.y - a.y) * (b.z - a.z);
    if (area == 0) continue;  // parallel to the lines: no crossing
    for (long k = kz0; k <= kz1; ++k) {
      for (long j = jy0; j <= jy1; ++j) {
        const double py = j + kDy, pz = k + kDz;
        const double wa = ((b.y - py) * (c.z - pz) - (c.y - py) * (b.z - pz)) / area;
        const double wb = ((c.y - py) * (a.z - pz) - (a.y - py) * (c.z - pz)) / area;
        const double wc = 1 - wa - wb;
        if (wa < 0 || wb < 0 || wc < 0) continue;
        crossings[static_cast<size_t>(k) * ny + static_cast<size_t>(j)].push_back(
            wa * a.x + wb * b.x + wc * c.x);
      }
    }
  }
  mask->assign(nx * ny * nz, 0);
  for (size_t line = 0; line < ny * nz; ++line) {
    std::vector<double>& xs = crossings[line];
    if (xs.size() < 2) continue;
    std::sort(xs.begin(), xs.end());
    unsigned char* row = mask->data() + line * nx;
    for (size_t p = 0; p + 1 < xs.size(); p += 2) {
      const double from = std::max(0.0, std::ceil(xs[p]));
      const double to = std::min(static_cast<double>(nx) - 1, std::floor(xs[p + 1]));
      for (double x = from; x <= to; x += 1) row[static_cast<size_t>(x)] = 1;
    }
  }
  return Status::kOk;
}

namespace {

// Flood fill of the background from the border cells of a box; returns the number of
// unreached background cells, which become object.
size_t fill_unreached(unsigned char* cells, const size_t n[3], bool three_d) {
  const size_t total = n[0] * n[1] * n[2];
  std::vector<unsigned char> reached(total, 0);
  std::vector<size_t> stack;
  auto push = [&](size_t i) {
    if (cells[i] == 0 && reached[i] == 0) {
      reached[i] = 1;
      stack.push_back(i);
    }
  };
  for (size_t z = 0; z < n[2]; ++z) {
    for (size_t y = 0; y < n[1]; ++y) {
      for (size_t x = 0; x < n[0]; ++x) {
        const bool border = x == 0 || y == 0 || x + 1 == n[0] || y + 1 == n[1] ||
                            (three_d && (z == 0 || z + 1 == n[2]));
        if (border) push((z * n[1] + y) * n[0] + x);
      }
    }
  }
  while (!stack.empty()) {
    const size_t i = stack.back();
    stack.pop_back();
    const size_t x = i % n[0], y = (i / n[0]) % n[1], z = i / (n[0] * n[1]);
    if (x > 0) push(i - 1);
    if (x + 1 < n[0]) push(i + 1);
    if (y > 0) push(i - n[0]);
    if (y + 1 < n[1]) push(i + n[0]);
    if (three_d && z > 0) push(i - n[0] * n[1]);
    if (three_d && z + 1 < n[2]) push(i + n[0] * n[1]);
  }
  size_t filled = 0;
  for (size_t i = 0; i < total; ++i) {
    if (cells[i] == 0 && reached[i] == 0) {
      cells[i] = 1;
      ++filled;
    }
  }
  return filled;
}

}  // namespace

size_t fill_holes(std::vector<unsigned char>* mask, const size_t size[3]) {
  return fill_unreached(mask->data(), size, true);
}

size_t fill_slice_holes(std::vector<unsigned char>* mask, const size_t size[3]) {
  const size_t slice[3] = {size[0], size[1], 1};
  size_t filled = 0;
  for (size_t z = 0; z < size[2]; ++z) {
    filled += fill_unreached(mask->data() + z * size[0] * size[1], slice, false);
  }
  return filled;
}

Image mask_to_label_map(const std::vector<unsigned char>& mask, const Image& grid, float label) {
  Image out;
  out.dimension = 3;
  for (int a = 0; a < 3; ++a) {
    out.size[a] = grid.size[a];
    out.spacing[a] = grid.spacing[a];
    out.origin[a] = grid.origin[a];
    for (int b = 0; b < 3; ++b) out.axis[a][b] = grid.axis[a][b];
  }
  out.channels = 1;
  out.stored_type = PixelType::kUInt8;
  out.values.resize(mask.size());
  for (size_t i = 0; i < mask.size(); ++i) out.values[i] = mask[i] != 0 ? label : 0.0f;
  return out;
}

}  // namespace ssm
