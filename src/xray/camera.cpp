#include "xray/camera.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace ssm::xray {

namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using Matrix34 = Eigen::Matrix<double, 3, 4>;

Vector3d vec(const double v[3]) { return {v[0], v[1], v[2]}; }
void store(const Vector3d& v, double out[3]) {
  for (int k = 0; k < 3; ++k) out[k] = v[k];
}
bool finite3(const double v[3]) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

// The skew-free physical camera the refinement works on: rows of `axes` are axis_u, axis_v
// and the detector normal towards the detector; `distance` > 0; the principal point (cx, cy).
struct Physical {
  Vector3d source;
  Matrix3d axes;
  double distance = 0;
  double cx = 0;
  double cy = 0;
};

bool project_physical(const Physical& c, const double pixel_size[2], const Vector3d& point,
                      double pixel[2]) {
  const Vector3d d = point - c.source;
  const double w = c.axes.row(2).dot(d);
  if (!(w > 0)) return false;
  pixel[0] = c.cx + c.distance / pixel_size[0] * c.axes.row(0).dot(d) / w;
  pixel[1] = c.cy + c.distance / pixel_size[1] * c.axes.row(1).dot(d) / w;
  return true;
}

Camera to_camera(const Physical& c, const Camera& detector) {
  Camera out = detector;
  const Vector3d u = c.axes.row(0).transpose();
  const Vector3d v = c.axes.row(1).transpose();
  const Vector3d n = c.axes.row(2).transpose();
  const Vector3d foot = c.source + c.distance * n;
  const Vector3d origin =
      foot - c.cx * detector.pixel_size[0] * u - c.cy * detector.pixel_size[1] * v;
  store(c.source, out.source);
  store(origin, out.detector_origin);
  store(u, out.axis_u);
  store(v, out.axis_v);
  return out;
}

// Rotation by the vector omega (axis * angle), Rodrigues.
Matrix3d rotation(const Vector3d& omega) {
  const double angle = omega.norm();
  if (angle == 0) return Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
}

// The 9 parameters of a step: source (3), rotation (3), distance, cx, cy.
Physical apply(const Physical& c, const double* step) {
  Physical out = c;
  out.source += Vector3d(step[0], step[1], step[2]);
  out.axes = c.axes * rotation(Vector3d(step[3], step[4], step[5]));
  out.distance += step[6];
  out.cx += step[7];
  out.cy += step[8];
  return out;
}

// Sum of squared reprojection errors and the largest error; false if a marker falls behind.
bool reprojection(const Physical& c, const double pixel_size[2], const double* points,
                  const double* pixels, size_t count, double* sum_squares, double* largest) {
  *sum_squares = 0;
  *largest = 0;
  for (size_t i = 0; i < count; ++i) {
    double p[2];
    if (!project_physical(c, pixel_size, vec(points + 3 * i), p)) return false;
    const double du = p[0] - pixels[2 * i];
    const double dv = p[1] - pixels[2 * i + 1];
    const double e2 = du * du + dv * dv;
    *sum_squares += e2;
    *largest = std::max(*largest, std::sqrt(e2));
  }
  return true;
}

}  // namespace

Status make_camera(const double source[3], const double view_direction[3], double distance,
                   const double up[3], const double pixel_size[2], uint32_t width, uint32_t height,
                   const double principal_point[2], Camera* out, Diagnostics& diag) {
  if (source == nullptr || view_direction == nullptr || up == nullptr || pixel_size == nullptr ||
      principal_point == nullptr || out == nullptr) {
    return diag.fail(Status::kNullArgument, "make_camera: a required pointer is NULL");
  }
  if (!finite3(source) || !finite3(view_direction) || !finite3(up) || !std::isfinite(distance) ||
      !std::isfinite(principal_point[0]) || !std::isfinite(principal_point[1])) {
    return diag.fail(Status::kNonFinite,
                     "make_camera: a non-finite source, direction, up, "
                     "distance or principal point");
  }
  const Vector3d n = vec(view_direction);
  if (n.norm() == 0) {
    return diag.fail(Status::kInvalidArgument, "make_camera: view direction is zero");
  }
  const Vector3d normal = n.normalized();
  const Vector3d hint = vec(up);
  const Vector3d down = -(hint - hint.dot(normal) * normal);
  if (down.norm() <= 1e-9 * hint.norm() || hint.norm() == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "make_camera: up (%g, %g, %g) is zero or parallel to the view direction",
                     up[0], up[1], up[2]);
  }
  Physical c;
  c.source = vec(source);
  c.axes.row(1) = down.normalized().transpose();
  c.axes.row(0) = c.axes.row(1).cross(normal.transpose());
  c.axes.row(2) = normal.transpose();
  c.distance = distance;
  c.cx = principal_point[0];
  c.cy = principal_point[1];
  Camera camera;
  camera.pixel_size[0] = pixel_size[0];
  camera.pixel_size[1] = pixel_size[1];
  camera.width = width;
  camera.height = height;
  if (!(distance > 0)) {
    return diag.fail(Status::kInvalidArgument, "make_camera: distance %g is not positive",
                     distance);
  }
  camera = to_camera(c, camera);
  const Status status = validate_camera(camera, diag);
  if (status != Status::kOk) return status;
  *out = camera;
  return Status::kOk;
}

Status validate_camera(const Camera& camera, Diagnostics& diag) {
  const struct {
    const char* name;
    const double* v;
  } vectors[] = {{"source", camera.source},
                 {"detector_origin", camera.detector_origin},
                 {"axis_u", camera.axis_u},
                 {"axis_v", camera.axis_v}};
  for (const auto& f : vectors) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(f.v[k])) {
        return diag.fail(Status::kNonFinite, "camera %s[%d] is %g", f.name, k, f.v[k]);
      }
    }
  }
  for (int k = 0; k < 2; ++k) {
    if (!(camera.pixel_size[k] > 0) || !std::isfinite(camera.pixel_size[k])) {
      return diag.fail(Status::kInvalidArgument, "camera pixel_size[%d] is %g, not positive", k,
                       camera.pixel_size[k]);
    }
  }
  if (camera.width == 0 || camera.height == 0) {
    return diag.fail(Status::kInvalidArgument, "camera has %u x %u pixels", camera.width,
                     camera.height);
  }
  const Vector3d u = vec(camera.axis_u);
  const Vector3d v = vec(camera.axis_v);
  if (std::fabs(u.norm() - 1) > 1e-9 || std::fabs(v.norm() - 1) > 1e-9) {
    return diag.fail(Status::kInvalidArgument,
                     "camera axes are not unit vectors (|axis_u| %.12g, |axis_v| %.12g)", u.norm(),
                     v.norm());
  }
  if (std::fabs(u.dot(v)) > 1e-9) {
    return diag.fail(Status::kInvalidArgument,
                     "camera axis_u and axis_v are not orthogonal (dot %.3g)", u.dot(v));
  }
  double normal[3];
  double distance = 0;
  detector_normal(camera, normal, &distance);
  const double scale = (vec(camera.source) - vec(camera.detector_origin)).norm();
  if (!(distance > 1e-12 * scale) || distance == 0) {
    return diag.fail(Status::kInvalidArgument, "camera source lies on the detector plane");
  }
  return Status::kOk;
}

void detector_normal(const Camera& camera, double normal[3], double* distance) {
  Vector3d n = vec(camera.axis_u).cross(vec(camera.axis_v));
  double d = n.dot(vec(camera.detector_origin) - vec(camera.source));
  if (d < 0) {
    n = -n;
    d = -d;
  }
  store(n, normal);
  *distance = d;
}

void principal_point(const Camera& camera, double pixel[2]) {
  const Vector3d offset = vec(camera.source) - vec(camera.detector_origin);
  pixel[0] = offset.dot(vec(camera.axis_u)) / camera.pixel_size[0];
  pixel[1] = offset.dot(vec(camera.axis_v)) / camera.pixel_size[1];
}

bool project(const Camera& camera, const double point[3], double pixel[2]) {
  double normal[3];
  double distance = 0;
  detector_normal(camera, normal, &distance);
  const Vector3d s = vec(camera.source);
  const Vector3d d = vec(point) - s;
  const double w = vec(normal).dot(d);
  if (!(w > 0)) return false;
  const Vector3d q = s + (distance / w) * d - vec(camera.detector_origin);
  pixel[0] = q.dot(vec(camera.axis_u)) / camera.pixel_size[0];
  pixel[1] = q.dot(vec(camera.axis_v)) / camera.pixel_size[1];
  return true;
}

void detector_point(const Camera& camera, double u, double v, double point[3]) {
  for (int k = 0; k < 3; ++k) {
    point[k] = camera.detector_origin[k] + u * camera.pixel_size[0] * camera.axis_u[k] +
               v * camera.pixel_size[1] * camera.axis_v[k];
  }
}

void back_project(const Camera& camera, double u, double v, double origin[3], double direction[3]) {
  double target[3];
  detector_point(camera, u, v, target);
  const Vector3d d = (vec(target) - vec(camera.source)).normalized();
  for (int k = 0; k < 3; ++k) origin[k] = camera.source[k];
  store(d, direction);
}

void projection_matrix(const Camera& camera, double matrix[12]) {
  double normal_array[3];
  double distance = 0;
  detector_normal(camera, normal_array, &distance);
  const Vector3d n = vec(normal_array);
  const Vector3d s = vec(camera.source);
  const Vector3d offset = s - vec(camera.detector_origin);
  const Vector3d axes[2] = {vec(camera.axis_u), vec(camera.axis_v)};
  for (int r = 0; r < 2; ++r) {
    const Vector3d row = (offset.dot(axes[r]) * n + distance * axes[r]) / camera.pixel_size[r];
    for (int k = 0; k < 3; ++k) matrix[4 * r + k] = row[k];
    matrix[4 * r + 3] = -row.dot(s);
  }
  for (int k = 0; k < 3; ++k) matrix[8 + k] = n[k];
  matrix[11] = -n.dot(s);
}

Camera coarser_camera(const Camera& camera) {
  Camera out = camera;
  out.width = (camera.width + 1) / 2;
  out.height = (camera.height + 1) / 2;
  for (int k = 0; k < 3; ++k) {
    out.detector_origin[k] += 0.5 * camera.pixel_size[0] * camera.axis_u[k] +
                              0.5 * camera.pixel_size[1] * camera.axis_v[k];
  }
  out.pixel_size[0] = 2 * camera.pixel_size[0];
  out.pixel_size[1] = 2 * camera.pixel_size[1];
  return out;
}

Status calibrate_camera(const double* points, const double* pixels, size_t count,
                        const Camera& detector, const CalibrationOptions& options, Camera* out,
                        CalibrationReport* report, Diagnostics& diag) {
  if (points == nullptr || pixels == nullptr || out == nullptr) {
    return diag.fail(Status::kNullArgument, "calibrate_camera: points, pixels or out is NULL");
  }
  for (int k = 0; k < 2; ++k) {
    if (!(detector.pixel_size[k] > 0) || !std::isfinite(detector.pixel_size[k])) {
      return diag.fail(Status::kInvalidArgument,
                       "calibration: detector pixel_size[%d] is %g, not positive", k,
                       detector.pixel_size[k]);
    }
  }
  if (count < 6) {
    return diag.fail(Status::kInvalidArgument,
                     "calibration needs at least 6 markers (the DLT has 11 unknowns), got %zu",
                     count);
  }
  for (size_t i = 0; i < count; ++i) {
    if (!finite3(points + 3 * i) || !std::isfinite(pixels[2 * i]) ||
        !std::isfinite(pixels[2 * i + 1])) {
      return diag.fail(Status::kNonFinite, "calibration marker %zu has a non-finite coordinate", i);
    }
  }
  for (size_t i = 0; i < count; ++i) {
    for (size_t j = i + 1; j < count; ++j) {
      if (vec(points + 3 * i) == vec(points + 3 * j)) {
        return diag.fail(Status::kInvalidArgument,
                         "calibration markers %zu and %zu are the same 3-D point", i, j);
      }
    }
  }
  // Hartley normalisation: centroid to the origin, mean distance sqrt(3) (sqrt(2) in 2-D).
  Vector3d centre3 = Vector3d::Zero();
  Eigen::Vector2d centre2 = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < count; ++i) {
    centre3 += vec(points + 3 * i);
    centre2 += Eigen::Vector2d(pixels[2 * i], pixels[2 * i + 1]);
  }
  centre3 /= static_cast<double>(count);
  centre2 /= static_cast<double>(count);
  double spread3 = 0;
  double spread2 = 0;
  for (size_t i = 0; i < count; ++i) {
    spread3 += (vec(points + 3 * i) - centre3).norm();
    spread2 += (Eigen::Vector2d(pixels[2 * i], pixels[2 * i + 1]) - centre2).norm();
  }
  const double scale3 = std::sqrt(3.0) * static_cast<double>(count) / spread3;
  if (!(spread2 > 0)) {
    return diag.fail(Status::kInvalidArgument, "calibration markers all have the same image");
  }
  const double scale2 = std::sqrt(2.0) * static_cast<double>(count) / spread2;
  Matrix3d scatter = Matrix3d::Zero();
  for (size_t i = 0; i < count; ++i) {
    const Vector3d p = (vec(points + 3 * i) - centre3) * scale3;
    scatter += p * p.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Matrix3d> shape(scatter);
  const Vector3d spread = shape.eigenvalues();  // ascending
  if (spread[1] <= 1e-10 * spread[2]) {
    return diag.fail(Status::kInvalidArgument,
                     "calibration markers are collinear (a DLT needs markers spanning 3-D)");
  }
  if (spread[0] <= 1e-10 * spread[2]) {
    return diag.fail(Status::kInvalidArgument,
                     "calibration markers are coplanar (a DLT needs markers spanning 3-D)");
  }
  // The DLT: p (the rows of P) minimising |A p| with |p| = 1, from the normal equations.
  using Matrix12 = Eigen::Matrix<double, 12, 12>;
  Matrix12 normal = Matrix12::Zero();
  for (size_t i = 0; i < count; ++i) {
    Eigen::Matrix<double, 4, 1> x;
    x << (vec(points + 3 * i) - centre3) * scale3, 1;
    const double u = (pixels[2 * i] - centre2[0]) * scale2;
    const double v = (pixels[2 * i + 1] - centre2[1]) * scale2;
    Eigen::Matrix<double, 12, 1> a = Eigen::Matrix<double, 12, 1>::Zero();
    Eigen::Matrix<double, 12, 1> b = Eigen::Matrix<double, 12, 1>::Zero();
    a.segment<4>(0) = x;
    a.segment<4>(8) = -u * x;
    b.segment<4>(4) = x;
    b.segment<4>(8) = -v * x;
    normal += a * a.transpose() + b * b.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Matrix12> dlt(normal);
  const auto& values = dlt.eigenvalues();
  if (values[1] <= 1e-12 * values[11]) {
    return diag.fail(Status::kInvalidArgument,
                     "calibration markers do not determine the camera: the DLT has more than "
                     "one solution (markers on a critical curve or surface through the source)");
  }
  const Eigen::Matrix<double, 12, 1> p = dlt.eigenvectors().col(0);
  Matrix34 normalised;
  normalised << p.segment<4>(0).transpose(), p.segment<4>(4).transpose(),
      p.segment<4>(8).transpose();
  Eigen::Matrix4d t3 = Eigen::Matrix4d::Identity();
  t3.topLeftCorner<3, 3>() *= scale3;
  t3.block<3, 1>(0, 3) = -scale3 * centre3;
  Matrix3d t2_inverse = Matrix3d::Identity();
  t2_inverse(0, 0) = t2_inverse(1, 1) = 1 / scale2;
  t2_inverse(0, 2) = centre2[0];
  t2_inverse(1, 2) = centre2[1];
  Matrix34 projection = t2_inverse * normalised * t3;
  // Markers must be in front of the source: w > 0 for all (the sign of P is free).
  size_t front = 0;
  for (size_t i = 0; i < count; ++i) {
    Eigen::Vector4d x;
    x << vec(points + 3 * i), 1;
    if (projection.row(2).dot(x) > 0) ++front;
  }
  if (front != 0 && front != count) {
    return diag.fail(Status::kInvalidArgument,
                     "calibration markers lie on both sides of the source (%zu of %zu in front)",
                     front, count);
  }
  if (front == 0) projection = -projection;
  projection /= projection.block<1, 3>(2, 0).norm();
  // P = K [R | -R S]: R's rows from the bottom up (an RQ decomposition by Gram-Schmidt).
  const Matrix3d m = projection.leftCols<3>();
  Physical start;
  const Vector3d r3 = m.row(2).transpose();
  start.cy = m.row(1).dot(r3.transpose());
  const Vector3d row2 = m.row(1).transpose() - start.cy * r3;
  const double fy = row2.norm();
  const Vector3d r2 = row2 / fy;
  start.cx = m.row(0).dot(r3.transpose());
  const double skew = m.row(0).dot(r2.transpose());
  const Vector3d row1 = m.row(0).transpose() - start.cx * r3 - skew * r2;
  const double fx = row1.norm();
  const Vector3d r1 = row1 / fx;
  start.axes.row(0) = r1.transpose();
  start.axes.row(1) = r2.transpose();
  start.axes.row(2) = r3.transpose();
  start.source = -m.inverse() * projection.col(3);
  start.distance = 0.5 * (fx * detector.pixel_size[0] + fy * detector.pixel_size[1]);
  if (!start.source.allFinite() || !(start.distance > 0)) {
    return diag.fail(Status::kInvalidArgument,
                     "calibration markers do not determine the camera (singular DLT)");
  }
  double cost = 0;
  double largest = 0;
  if (!reprojection(start, detector.pixel_size, points, pixels, count, &cost, &largest)) {
    return diag.fail(Status::kInvalidArgument,
                     "calibration: a marker lies behind the source of the DLT camera");
  }
  CalibrationReport result;
  result.dlt_rms_pixels = std::sqrt(cost / static_cast<double>(count));
  result.skew = skew / fx;
  // Levenberg-Marquardt on the 9 physical parameters; the Jacobian by central differences
  // per marker, accumulated into the 9 x 9 normal equations (no per-marker storage).
  Physical current = start;
  double lambda = 1e-3;
  const double steps[9] = {1e-6 * start.distance,
                           1e-6 * start.distance,
                           1e-6 * start.distance,
                           1e-7,
                           1e-7,
                           1e-7,
                           1e-6 * start.distance,
                           1e-5,
                           1e-5};
  using Matrix9 = Eigen::Matrix<double, 9, 9>;
  using Vector9 = Eigen::Matrix<double, 9, 1>;
  uint32_t iteration = 0;
  bool settled = false;
  for (; iteration < options.max_iterations && cost > 0 && !settled; ++iteration) {
    Matrix9 jtj = Matrix9::Zero();
    Vector9 jtr = Vector9::Zero();
    for (size_t i = 0; i < count; ++i) {
      const Vector3d x = vec(points + 3 * i);
      double base[2];
      project_physical(current, detector.pixel_size, x, base);
      const Eigen::Vector2d r(base[0] - pixels[2 * i], base[1] - pixels[2 * i + 1]);
      Eigen::Matrix<double, 2, 9> jacobian;
      for (int k = 0; k < 9; ++k) {
        double delta[9] = {};
        delta[k] = steps[k];
        double plus[2] = {base[0], base[1]};
        double minus[2] = {base[0], base[1]};
        project_physical(apply(current, delta), detector.pixel_size, x, plus);
        delta[k] = -steps[k];
        project_physical(apply(current, delta), detector.pixel_size, x, minus);
        jacobian(0, k) = (plus[0] - minus[0]) / (2 * steps[k]);
        jacobian(1, k) = (plus[1] - minus[1]) / (2 * steps[k]);
      }
      jtj += jacobian.transpose() * jacobian;
      jtr += jacobian.transpose() * r;
    }
    bool improved = false;
    for (int attempt = 0; attempt < 10 && !improved; ++attempt) {
      Matrix9 damped = jtj;
      for (int k = 0; k < 9; ++k) damped(k, k) *= 1 + lambda;
      const Vector9 step = -damped.ldlt().solve(jtr);
      const Physical trial = apply(current, step.data());
      double trial_cost = 0;
      double trial_largest = 0;
      if (step.allFinite() &&
          reprojection(trial, detector.pixel_size, points, pixels, count, &trial_cost,
                       &trial_largest) &&
          trial_cost < cost) {
        const double change = (cost - trial_cost) / cost;
        current = trial;
        cost = trial_cost;
        lambda = std::max(lambda * 0.1, 1e-12);
        improved = true;
        settled = change < options.tolerance;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  reprojection(current, detector.pixel_size, points, pixels, count, &cost, &largest);
  result.rms_pixels = std::sqrt(cost / static_cast<double>(count));
  result.max_error_pixels = largest;
  result.iterations = iteration;
  if (report != nullptr) *report = result;
  if (options.max_rms_pixels > 0 && result.rms_pixels > options.max_rms_pixels) {
    return diag.fail(Status::kNotConverged,
                     "calibration: reprojection RMS %.4g pixels exceeds the bound %.4g",
                     result.rms_pixels, options.max_rms_pixels);
  }
  *out = to_camera(current, detector);
  return Status::kOk;
}

}  // namespace ssm::xray
