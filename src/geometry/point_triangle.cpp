#include "geometry/point_triangle.h"

namespace ssm::geometry {
namespace {

// Closest point on segment [a, b]; t in [0, 1] is the weight of b.
void closest_on_segment(const Vec3d& p, const Vec3d& a, const Vec3d& b, double* t_out,
                        double* squared_distance_out) {
  const Vec3d ab = b - a;
  const double length2 = squared_norm(ab);
  double t = 0;
  if (length2 > 0) {
    t = dot(p - a, ab) / length2;
    t = t < 0 ? 0 : (t > 1 ? 1 : t);
  }
  *t_out = t;
  *squared_distance_out = squared_norm(p - (a + t * ab));
}

TrianglePoint closest_on_degenerate(const Vec3d& p, const Vec3d& a, const Vec3d& b,
                                    const Vec3d& c) {
  double t01, d01, t12, d12, t20, d20;
  closest_on_segment(p, a, b, &t01, &d01);
  closest_on_segment(p, b, c, &t12, &d12);
  closest_on_segment(p, c, a, &t20, &d20);
  TrianglePoint result;
  // Barycentrics (u, v) = weights of b and c.
  if (d01 <= d12 && d01 <= d20) {
    result.u = t01;
    result.v = 0;
    result.squared_distance = d01;
  } else if (d12 <= d20) {
    result.u = 1 - t12;
    result.v = t12;
    result.squared_distance = d12;
  } else {
    result.u = 0;
    result.v = 1 - t20;
    result.squared_distance = d20;
  }
  result.point = (1 - result.u - result.v) * a + result.u * b + result.v * c;
  result.feature = TriangleFeature::kFace;  // no meaningful normal: treated as face
  return result;
}

}  // namespace

TrianglePoint closest_point_on_triangle(const Vec3d& p, const Vec3d& a, const Vec3d& b,
                                        const Vec3d& c) {
  const Vec3d ab = b - a;
  const Vec3d ac = c - a;
  const Vec3d normal = cross(ab, ac);
  const double area2 = squared_norm(normal);
  // Relative threshold: the triangle's squared double area against its squared edge lengths.
  const double scale = squared_norm(ab) * squared_norm(ac);
  if (!(area2 > 1e-24 * scale) || area2 == 0) {
    return closest_on_degenerate(p, a, b, c);
  }

  TrianglePoint result;
  const Vec3d ap = p - a;
  const double d1 = dot(ab, ap);
  const double d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) {
    result.point = a;
    result.feature = TriangleFeature::kVertex0;
  } else {
    const Vec3d bp = p - b;
    const double d3 = dot(ab, bp);
    const double d4 = dot(ac, bp);
    const Vec3d cp = p - c;
    const double d5 = dot(ab, cp);
    const double d6 = dot(ac, cp);
    const double vc = d1 * d4 - d3 * d2;
    const double vb = d5 * d2 - d1 * d6;
    const double va = d3 * d6 - d5 * d4;
    if (d3 >= 0 && d4 <= d3) {
      result.point = b;
      result.u = 1;
      result.feature = TriangleFeature::kVertex1;
    } else if (d6 >= 0 && d5 <= d6) {
      result.point = c;
      result.v = 1;
      result.feature = TriangleFeature::kVertex2;
    } else if (vc <= 0 && d1 >= 0 && d3 <= 0) {
      const double t = d1 / (d1 - d3);
      result.point = a + t * ab;
      result.u = t;
      result.feature = TriangleFeature::kEdge01;
    } else if (vb <= 0 && d2 >= 0 && d6 <= 0) {
      const double t = d2 / (d2 - d6);
      result.point = a + t * ac;
      result.v = t;
      result.feature = TriangleFeature::kEdge20;
    } else if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
      const double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
      result.point = b + t * (c - b);
      result.u = 1 - t;
      result.v = t;
      result.feature = TriangleFeature::kEdge12;
    } else {
      const double denominator = 1 / (va + vb + vc);
      result.u = vb * denominator;
      result.v = vc * denominator;
      result.point = a + result.u * ab + result.v * ac;
      result.feature = TriangleFeature::kFace;
    }
  }
  result.squared_distance = squared_norm(p - result.point);
  return result;
}

}  // namespace ssm::geometry
