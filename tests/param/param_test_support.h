// Disc patches with known geometry for the parameterization tests (and the bench): pieces of
// spheres, strips, jittered grids with needles and slivers, a torus cut open into one disc.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "param/parameterization.h"
#include "support/analytic_meshes.h"

namespace ssm::test {

struct Patch {
  std::vector<double> positions;
  std::vector<uint32_t> triangles;
  param::DiscPatch view() const { return {positions, triangles}; }
  size_t vertex_count() const { return positions.size() / 3; }
};

inline constexpr double kTestPi = 3.14159265358979323846;

// The faces of `mesh` whose three vertices all satisfy keep(x, y, z), vertices renumbered.
inline Patch select_faces(const SimpleMesh& mesh,
                          const std::function<bool(double, double, double)>& keep) {
  Patch patch;
  std::vector<uint32_t> index(mesh.vertex_count(), UINT32_MAX);
  std::vector<char> inside(mesh.vertex_count());
  for (uint32_t v = 0; v < mesh.vertex_count(); ++v) {
    inside[v] = keep(mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]);
  }
  for (size_t f = 0; f < mesh.triangles.size(); f += 3) {
    const uint32_t* t = &mesh.triangles[f];
    if (!inside[t[0]] || !inside[t[1]] || !inside[t[2]]) continue;
    for (int c = 0; c < 3; ++c) {
      if (index[t[c]] == UINT32_MAX) {
        index[t[c]] = static_cast<uint32_t>(patch.positions.size() / 3);
        for (int k = 0; k < 3; ++k) patch.positions.push_back(mesh.positions[3 * t[c] + k]);
      }
      patch.triangles.push_back(index[t[c]]);
    }
  }
  return patch;
}

// Icosphere cap z > height (height 0: the half-sphere; height -0.9: most of the sphere).
inline Patch sphere_cap(int level, double height) {
  return select_faces(icosphere(level), [=](double, double, double z) { return z > height; });
}
// The sphere minus a small cap around the north pole (z >= height removed).
inline Patch sphere_minus_cap(int level, double height) {
  return select_faces(icosphere(level), [=](double, double, double z) { return z < height; });
}

// Regular grid of (nx+1) x (ny+1) vertices, x-major ids, two ccw triangles per quad (seen from +z);
// position(i, j) gives the vertex.
inline Patch grid(uint32_t nx, uint32_t ny,
                  const std::function<void(uint32_t, uint32_t, double*)>& position) {
  Patch patch;
  for (uint32_t j = 0; j <= ny; ++j) {
    for (uint32_t i = 0; i <= nx; ++i) {
      double p[3];
      position(i, j, p);
      patch.positions.insert(patch.positions.end(), p, p + 3);
    }
  }
  auto id = [&](uint32_t i, uint32_t j) { return j * (nx + 1) + i; };
  for (uint32_t j = 0; j < ny; ++j) {
    for (uint32_t i = 0; i < nx; ++i) {
      patch.triangles.insert(patch.triangles.end(), {id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      patch.triangles.insert(patch.triangles.end(), {id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return patch;
}

inline uint32_t grid_id(uint32_t nx, uint32_t i, uint32_t j) { return j * (nx + 1) + i; }

// A thin long strip (length 100, width 1) bent along a wave in z.
inline Patch thin_strip(uint32_t nx, uint32_t ny) {
  return grid(nx, ny, [=](uint32_t i, uint32_t j, double* p) {
    const double x = 100.0 * i / nx;
    p[0] = x;
    p[1] = 1.0 * j / ny;
    p[2] = 3.0 * std::sin(x / 8.0);
  });
}

// A bumpy jittered grid with needles (columns 1e-3 apart) and slivers (vertices pushed almost onto
// an opposite edge), lifted onto a curved height field.
inline Patch badly_shaped(uint32_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  std::vector<double> xs(n + 1);
  xs[0] = 0;
  for (uint32_t i = 1; i <= n; ++i)
    xs[i] = xs[i - 1] + (i % 4 == 2 ? 1e-3 : 1.0);  // needle columns
  Patch patch = grid(n, n, [&](uint32_t i, uint32_t j, double* p) {
    const bool border = i == 0 || j == 0 || i == n || j == n;
    const bool needle = i % 4 == 1 || i % 4 == 2;
    p[0] = xs[i] + (border || needle ? 0.0 : jitter(rng));
    p[1] = j + (border ? 0.0 : jitter(rng));
    p[2] = 0;
  });
  // Slivers: move some interior vertices to 99.9% of the way to the midpoint of the edge
  // (i+1, j)-(i+1, j+1), which is opposite them in face (v, (i+1, j), (i+1, j+1)).
  for (uint32_t j = 3; j + 3 < n; j += 5) {
    for (uint32_t i = 3; i + 3 < n; i += 4) {
      double* v = &patch.positions[3 * size_t{grid_id(n, i, j)}];
      const double* a = &patch.positions[3 * size_t{grid_id(n, i + 1, j)}];
      const double* b = &patch.positions[3 * size_t{grid_id(n, i + 1, j + 1)}];
      for (int k = 0; k < 2; ++k) v[k] += 0.999 * (0.5 * (a[k] + b[k]) - v[k]);
    }
  }
  const double size = xs[n];
  for (size_t v = 0; v < patch.vertex_count(); ++v) {
    double* p = &patch.positions[3 * v];
    p[2] = 0.25 * size * std::sin(3 * p[0] / size) * std::cos(2 * p[1] / size) +
           0.1 * size * (p[0] / size) * (p[0] / size);
  }
  return patch;
}

// A torus (major radius R, tube radius r) cut along one meridian and one longitude: one disc whose
// four corners are the same point in space and whose boundary touches itself along both cuts.
inline Patch torus_cut_open(uint32_t nu, uint32_t nv, double major, double minor) {
  return grid(nu, nv, [=](uint32_t i, uint32_t j, double* p) {
    const double u = 2 * kTestPi * (i % nu) / nu, v = 2 * kTestPi * (j % nv) / nv;
    const double rho = major + minor * std::cos(v);
    p[0] = rho * std::cos(u);
    p[1] = rho * std::sin(u);
    p[2] = minor * std::sin(v);
  });
}

// Arc length of the closed loop and the cumulative length up to each entry.
inline std::vector<double> loop_arc(const Patch& patch, const std::vector<uint32_t>& loop) {
  std::vector<double> arc(loop.size() + 1, 0.0);
  for (size_t i = 0; i < loop.size(); ++i) {
    const double* p = &patch.positions[3 * size_t{loop[i]}];
    const double* q = &patch.positions[3 * size_t{loop[(i + 1) % loop.size()]}];
    arc[i + 1] = arc[i] + std::sqrt((q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1]) +
                                    (q[2] - p[2]) * (q[2] - p[2]));
  }
  return arc;
}

// The loop rotated so that it starts at vertex `first`.
inline std::vector<uint32_t> rotate_loop(const std::vector<uint32_t>& loop, uint32_t first) {
  size_t s = 0;
  while (s < loop.size() && loop[s] != first) ++s;
  std::vector<uint32_t> out;
  for (size_t i = 0; i < loop.size(); ++i) out.push_back(loop[(s + i) % loop.size()]);
  return out;
}

// Corners = loop positions of the given vertices (in loop order); fractions from this mesh's arc
// lengths (corner 0 at 0), as the lead computes them for a population of one.
inline void corners_by_arc(const Patch& patch, const std::vector<uint32_t>& loop,
                           const std::vector<uint32_t>& corner_vertices,
                           std::vector<uint32_t>* corners, std::vector<double>* fractions) {
  corners->clear();
  fractions->clear();
  for (size_t i = 0; i < loop.size(); ++i) {
    for (uint32_t v : corner_vertices) {
      if (loop[i] == v) corners->push_back(static_cast<uint32_t>(i));
    }
  }
  const std::vector<double> arc = loop_arc(patch, loop);
  for (uint32_t c : *corners) fractions->push_back((arc[c] - arc[(*corners)[0]]) / arc.back());
}

}  // namespace ssm::test
