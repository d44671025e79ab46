// Meshes with known geometry for tests and benchmarks (synthetic by design: the ground truth is
// the analytic surface). Header-only; heap is fine here.
#pragma once

#include <cmath>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

namespace ssm::test {

struct SimpleMesh {
  std::vector<float> positions;     // xyz
  std::vector<uint32_t> triangles;  // 3 per face, counter-clockwise seen from outside
  uint32_t vertex_count() const { return static_cast<uint32_t>(positions.size() / 3); }
  uint32_t triangle_count() const { return static_cast<uint32_t>(triangles.size() / 3); }
};

// Icosahedron subdivided `level` times, vertices projected onto the sphere of `radius`:
// 20 * 4^level triangles (level 6: 81,920; level 7: 327,680).
inline SimpleMesh icosphere(int level, double radius = 1.0) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<double> p = {-1, t,  0,  1, t, 0,  -1, -t, 0,  1, -t, 0, 0,  -1, t,  0,  1, t,
                           0,  -1, -t, 0, 1, -t, t,  0,  -1, t, 0,  1, -t, 0,  -1, -t, 0, 1};
  std::vector<uint32_t> f = {0, 11, 5,  0, 5,  1, 0, 1, 7, 0, 7,  10, 0, 10, 11, 1, 5, 9, 5, 11,
                             4, 11, 10, 2, 10, 7, 6, 7, 1, 8, 3,  9,  4, 3,  4,  2, 3, 2, 6, 3,
                             6, 8,  3,  8, 9,  4, 9, 5, 2, 4, 11, 6,  2, 10, 8,  6, 7, 9, 8, 1};
  auto normalise = [&](size_t i) {
    const double n =
        std::sqrt(p[3 * i] * p[3 * i] + p[3 * i + 1] * p[3 * i + 1] + p[3 * i + 2] * p[3 * i + 2]);
    for (int k = 0; k < 3; ++k) p[3 * i + k] /= n;
  };
  for (size_t i = 0; i < 12; ++i) normalise(i);
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> midpoints;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      const auto key = std::make_pair(std::min(a, b), std::max(a, b));
      auto found = midpoints.find(key);
      if (found != midpoints.end()) return found->second;
      const auto index = static_cast<uint32_t>(p.size() / 3);
      for (int k = 0; k < 3; ++k) p.push_back(0.5 * (p[3 * a + k] + p[3 * b + k]));
      normalise(index);
      midpoints.emplace(key, index);
      return index;
    };
    std::vector<uint32_t> next;
    next.reserve(f.size() * 4);
    for (size_t i = 0; i < f.size(); i += 3) {
      const uint32_t a = f[i], b = f[i + 1], c = f[i + 2];
      const uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      next.insert(next.end(), {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca});
    }
    f.swap(next);
  }
  SimpleMesh mesh;
  mesh.positions.reserve(p.size());
  for (double x : p) mesh.positions.push_back(static_cast<float>(x * radius));
  mesh.triangles = std::move(f);
  return mesh;
}

// Torus around the z axis: major radius R, tube radius r, nu x nv quads split in two.
inline SimpleMesh torus(double major, double minor, uint32_t nu, uint32_t nv) {
  SimpleMesh mesh;
  const double pi = 3.14159265358979323846;
  for (uint32_t i = 0; i < nu; ++i) {
    const double u = 2 * pi * i / nu;
    for (uint32_t j = 0; j < nv; ++j) {
      const double v = 2 * pi * j / nv;
      const double rho = major + minor * std::cos(v);
      mesh.positions.push_back(static_cast<float>(rho * std::cos(u)));
      mesh.positions.push_back(static_cast<float>(rho * std::sin(u)));
      mesh.positions.push_back(static_cast<float>(minor * std::sin(v)));
    }
  }
  auto id = [&](uint32_t i, uint32_t j) { return (i % nu) * nv + (j % nv); };
  for (uint32_t i = 0; i < nu; ++i) {
    for (uint32_t j = 0; j < nv; ++j) {
      // Outward orientation: (du, dv) with u around z and v around the tube.
      mesh.triangles.insert(mesh.triangles.end(), {id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      mesh.triangles.insert(mesh.triangles.end(), {id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return mesh;
}

// An icosphere of `level` mapped onto a bumpy ellipsoid: radius 1 + bump sin(5 theta) cos(3 phi)
// on the unit sphere, then scaled by `axes` and shifted by `shift` along x; `inward` flips the
// triangles (an inner wall of a hollow body). bump = 0 is the plain ellipsoid.
inline SimpleMesh ellipsoid_mesh(int level, const double axes[3], double bump = 0, double shift = 0,
                                 bool inward = false) {
  SimpleMesh m = icosphere(level);
  for (size_t i = 0; i < m.positions.size(); i += 3) {
    const double x = m.positions[i], y = m.positions[i + 1], z = m.positions[i + 2];
    const double r = 1 + bump * std::sin(5 * std::acos(std::fmax(-1.0, std::fmin(1.0, z)))) *
                             std::cos(3 * std::atan2(y, x));
    m.positions[i] = static_cast<float>(r * axes[0] * x + shift);
    m.positions[i + 1] = static_cast<float>(r * axes[1] * y);
    m.positions[i + 2] = static_cast<float>(r * axes[2] * z);
  }
  if (inward) {
    for (size_t i = 0; i < m.triangles.size(); i += 3) {
      std::swap(m.triangles[i + 1], m.triangles[i + 2]);
    }
  }
  return m;
}

// `from` appended to `to` (its indices shifted).
inline void append_mesh(SimpleMesh& to, const SimpleMesh& from) {
  const uint32_t base = to.vertex_count();
  to.positions.insert(to.positions.end(), from.positions.begin(), from.positions.end());
  for (const uint32_t t : from.triangles) to.triangles.push_back(base + t);
}

}  // namespace ssm::test
