// The library's small 3-vector of doubles and its arithmetic, for code that does not use Eigen
// (the kernel's exact geometry, the clinical measurements, the generator). Each operation is
// the plain component formula, so results are the same bits wherever it is used.
#pragma once

#include <cmath>

namespace ssm::geometry {

struct Vec3d {
  double x = 0;
  double y = 0;
  double z = 0;
};

inline Vec3d operator-(const Vec3d& a, const Vec3d& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3d operator+(const Vec3d& a, const Vec3d& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3d operator*(double s, const Vec3d& a) { return {s * a.x, s * a.y, s * a.z}; }
inline Vec3d operator*(const Vec3d& a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline double dot(const Vec3d& a, const Vec3d& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3d cross(const Vec3d& a, const Vec3d& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double squared_norm(const Vec3d& a) { return dot(a, a); }
inline double norm(const Vec3d& a) { return std::sqrt(dot(a, a)); }
// a / |a| (as a x (1 / |a|)); not finite for a zero vector.
inline Vec3d unit(const Vec3d& a) { return a * (1.0 / norm(a)); }
inline bool finite(const Vec3d& a) {
  return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z);
}

}  // namespace ssm::geometry
