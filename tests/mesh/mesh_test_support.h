// Shared helpers of the mesh and CLI tests: analytic meshes, scratch folders, data paths, the
// real CGAL meshes (extracted once from libcgal-demo's data.tar.gz into the build tree).
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "mesh/triangle_mesh.h"

namespace ssm::test {

inline std::string source_path(const std::string& relative) {
  return std::string(SSM_SOURCE_DIR) + "/" + relative;
}

// A fresh, empty folder under the build tree for one test.
inline std::string scratch_dir(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(SSM_BINARY_DIR) / "test_tmp" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

inline std::vector<std::string> list_dir(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

inline std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

inline void write_bytes(const std::string& path, const std::string& bytes) {
  // Remove first: truncating an existing file makes ext4 flush it (auto_da_alloc), ~3 ms each.
  std::error_code ignored;
  std::filesystem::remove(path, ignored);
  std::ofstream out(path, std::ios::binary);
  out << bytes;
}

inline TriangleMesh make_mesh(std::vector<float> positions, std::vector<uint32_t> triangles) {
  TriangleMesh mesh;
  mesh.positions = std::move(positions);
  mesh.triangles = std::move(triangles);
  return mesh;
}

// Outward-oriented tetrahedron: V 4, E 6, F 4.
inline TriangleMesh make_tetrahedron(float shift = 0.0f) {
  return make_mesh({shift, 0, 0, shift + 1, 0, 0, shift, 1, 0, shift, 0, 1},
                   {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3});
}

// Unit cube, two outward triangles per side: V 8, E 18, F 12, area 6.
inline TriangleMesh make_cube() {
  return make_mesh({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1},
                   {0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4,
                    1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7});
}

// Open square [0,1]^2 split into n x n cells of two triangles: a disc with one boundary loop
// of 4 n edges.
inline TriangleMesh make_grid(int n) {
  TriangleMesh mesh;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      mesh.positions.insert(mesh.positions.end(),
                            {static_cast<float>(i) / n, static_cast<float>(j) / n, 0.0f});
    }
  }
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const uint32_t a = static_cast<uint32_t>(j * (n + 1) + i);
      const uint32_t b = a + 1;
      const uint32_t c = a + static_cast<uint32_t>(n + 1);
      const uint32_t d = c + 1;
      mesh.triangles.insert(mesh.triangles.end(), {a, b, d, a, d, c});
    }
  }
  return mesh;
}

// Torus as a u x v grid with both directions wrapped: V uv, E 3uv, F 2uv, chi 0, genus 1.
// Coordinates are irrational-ish floats, good for exact round-trip checks.
inline TriangleMesh make_torus(int u, int v, float major = 2.0f, float minor = 0.7f) {
  TriangleMesh mesh;
  const double two_pi = 6.283185307179586;
  for (int j = 0; j < v; ++j) {
    for (int i = 0; i < u; ++i) {
      const double a = two_pi * i / u;
      const double b = two_pi * j / v;
      mesh.positions.push_back(static_cast<float>((major + minor * std::cos(b)) * std::cos(a)));
      mesh.positions.push_back(static_cast<float>((major + minor * std::cos(b)) * std::sin(a)));
      mesh.positions.push_back(static_cast<float>(minor * std::sin(b)));
    }
  }
  auto index = [&](int i, int j) { return static_cast<uint32_t>((j % v) * u + (i % u)); };
  for (int j = 0; j < v; ++j) {
    for (int i = 0; i < u; ++i) {
      mesh.triangles.insert(mesh.triangles.end(),
                            {index(i, j), index(i + 1, j), index(i + 1, j + 1), index(i, j),
                             index(i + 1, j + 1), index(i, j + 1)});
    }
  }
  return mesh;
}

// The Debian package libcgal-demo ships these meshes (scripts/setup installs it).
inline constexpr const char* kCgalDataTarball = "/usr/share/doc/libcgal-dev/data.tar.gz";

// Path of data/meshes/<name> extracted from the CGAL tarball into the build tree. Adds a
// gtest failure (not a skip) when the package is missing.
inline std::string cgal_mesh(const std::string& name) {
  const std::filesystem::path root = std::filesystem::path(SSM_BINARY_DIR) / "test_data" / "cgal";
  const std::filesystem::path mesh = root / "data" / "meshes" / name;
  if (std::filesystem::exists(mesh)) {
    return mesh.string();
  }
  if (!std::filesystem::exists(kCgalDataTarball)) {
    ADD_FAILURE() << kCgalDataTarball
                  << " is missing: install the Debian package libcgal-demo (scripts/setup "
                     "installs it)";
    return mesh.string();
  }
  // Extract into a private folder and rename it into place, so that test processes running in
  // parallel (ctest -j) never see a half-written mesh.
  const std::filesystem::path staging = root.string() + ".tmp." + std::to_string(::getpid());
  std::filesystem::remove_all(staging);
  std::filesystem::create_directories(staging);
  const std::string command = std::string("tar -xzf ") + kCgalDataTarball + " -C '" +
                              staging.string() +
                              "' data/meshes/femur.off data/meshes/bones.off data/meshes/head.off";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  std::filesystem::create_directories(root.parent_path());
  std::error_code ignored;
  std::filesystem::rename(staging, root, ignored);  // fails harmlessly if another process won
  std::filesystem::remove_all(staging, ignored);
  EXPECT_TRUE(std::filesystem::exists(mesh)) << mesh << " not in " << kCgalDataTarball;
  return mesh.string();
}

}  // namespace ssm::test
