#include "segment/profiles.h"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

namespace ssm {

using geometry::Vec3d;

Status VoxelFrame::init(const Image& image, Diagnostics& diag) {
  if (image.dimension != 3 || image.pixel_count() == 0) {
    return diag.fail(Status::kInvalidArgument, "profile sampling: the image is not a 3-D volume");
  }
  for (int a = 0; a < 3; ++a) {
    for (int r = 0; r < 3; ++r) forward_[r][a] = image.spacing[a] * image.axis[a][r];
  }
  const double(&m)[3][3] = forward_;
  const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                     m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                     m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  if (!std::isfinite(det) || std::fabs(det) < 1e-12) {
    return diag.fail(Status::kInvalidArgument,
                     "profile sampling: the image's spacing and axes are degenerate");
  }
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      // inverse = adjugate / det (cofactor of m[c][r])
      const int r1 = (c + 1) % 3, r2 = (c + 2) % 3, c1 = (r + 1) % 3, c2 = (r + 2) % 3;
      inverse_[r][c] = (m[r1][c1] * m[r2][c2] - m[r1][c2] * m[r2][c1]) / det;
    }
  }
  origin_ = {image.origin[0], image.origin[1], image.origin[2]};
  return Status::kOk;
}

Vec3d VoxelFrame::to_index(const Vec3d& world) const {
  const Vec3d d = world - origin_;
  const double v[3] = {d.x, d.y, d.z};
  double out[3];
  for (int r = 0; r < 3; ++r) {
    out[r] = inverse_[r][0] * v[0] + inverse_[r][1] * v[1] + inverse_[r][2] * v[2];
  }
  return {out[0], out[1], out[2]};
}

Vec3d VoxelFrame::to_world(const Vec3d& index) const {
  const double v[3] = {index.x, index.y, index.z};
  double out[3];
  for (int r = 0; r < 3; ++r) {
    out[r] = forward_[r][0] * v[0] + forward_[r][1] * v[1] + forward_[r][2] * v[2];
  }
  return Vec3d{out[0], out[1], out[2]} + origin_;
}

double sample_trilinear(const Image& image, const VoxelFrame& frame, const Vec3d& world,
                        bool* inside) {
  const Vec3d index = frame.to_index(world);
  double p[3] = {index.x, index.y, index.z};
  bool in = true;
  size_t base[3];
  double t[3];
  for (int a = 0; a < 3; ++a) {
    const double top = static_cast<double>(image.size[a] - 1);
    if (!(p[a] >= 0 && p[a] <= top)) {
      in = false;
      p[a] = std::isfinite(p[a]) ? std::clamp(p[a], 0.0, top) : 0.0;
    }
    const double f = std::floor(p[a]);
    base[a] = static_cast<size_t>(f);
    t[a] = p[a] - f;
    if (base[a] + 1 >= image.size[a]) {  // on the last centre (or a one-voxel axis)
      base[a] = image.size[a] >= 2 ? image.size[a] - 2 : 0;
      t[a] = image.size[a] >= 2 ? p[a] - static_cast<double>(base[a]) : 0.0;
    }
  }
  if (inside != nullptr) *inside = in;
  const size_t step[3] = {static_cast<size_t>(image.channels),
                          static_cast<size_t>(image.channels) * image.size[0],
                          static_cast<size_t>(image.channels) * image.size[0] * image.size[1]};
  const size_t origin = base[0] * step[0] + base[1] * step[1] + base[2] * step[2];
  double value = 0;
  for (int corner = 0; corner < 8; ++corner) {
    double weight = 1;
    size_t offset = origin;
    for (int a = 0; a < 3; ++a) {
      const bool upper = (corner >> a) & 1;
      weight *= upper ? t[a] : 1 - t[a];
      if (upper && image.size[a] >= 2) offset += step[a];
    }
    if (weight != 0) value += weight * image.values[offset];
  }
  return value;
}

std::vector<Vec3d> vertex_normals(std::span<const float> positions,
                                  std::span<const uint32_t> triangles) {
  const size_t m = positions.size() / 3;
  std::vector<Vec3d> normals(m);
  auto point = [&](uint32_t v) {
    return Vec3d{positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]};
  };
  for (size_t t = 0; t + 2 < triangles.size(); t += 3) {
    const uint32_t a = triangles[t], b = triangles[t + 1], c = triangles[t + 2];
    if (a >= m || b >= m || c >= m) continue;
    const Vec3d n = geometry::cross(point(b) - point(a), point(c) - point(a));  // 2 x area
    normals[a] = normals[a] + n;
    normals[b] = normals[b] + n;
    normals[c] = normals[c] + n;
  }
  for (Vec3d& n : normals) {
    const double length = geometry::norm(n);
    n = length > 0 ? n * (1.0 / length) : Vec3d{};
  }
  return normals;
}

int sample_profile(const Image& image, const VoxelFrame& frame, const Vec3d& point,
                   const Vec3d& normal, const ProfileGeometry& geometry, std::span<double> out) {
  const int n = geometry.samples;
  int outside = 0;
  for (int i = 0; i < n; ++i) {
    const double s = profile_sample_offset(geometry, i);
    bool inside = true;
    out[static_cast<size_t>(i)] = sample_trilinear(image, frame, point + normal * s, &inside);
    if (!inside) ++outside;
  }
  return outside;
}

Status profile_displacements(const Image& image, std::span<const float> positions,
                             std::span<const uint32_t> triangles, const ProfileGeometry& geometry,
                             const std::function<ProfileMove(std::span<const double>)>& decide,
                             std::vector<Vec3d>* displacements, std::vector<double>* weights,
                             Diagnostics& diag) {
  VoxelFrame frame;
  SSM_TRY(frame.init(image, diag));
  const size_t m = positions.size() / 3;
  const std::vector<Vec3d> normals = vertex_normals(positions, triangles);
  std::vector<double> profile(static_cast<size_t>(geometry.samples));
  displacements->assign(m, Vec3d{});
  if (weights != nullptr) weights->assign(m, 0.0);
  for (size_t v = 0; v < m; ++v) {
    if (geometry::squared_norm(normals[v]) == 0) continue;
    const Vec3d x{positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]};
    sample_profile(image, frame, x, normals[v], geometry, profile);
    const ProfileMove move = decide(profile);
    (*displacements)[v] = normals[v] * (move.weight * move.offset_mm);
    if (weights != nullptr) (*weights)[v] = move.weight;
  }
  return Status::kOk;
}

namespace {

// k samples centred on the vertex, spacing h, shifted by `offset` samples along the normal.
void window(const Image& image, const VoxelFrame& frame, const Vec3d& point, const Vec3d& normal,
            int samples, double spacing, int offset, double* out) {
  const int half = samples / 2;
  for (int i = 0; i < samples; ++i) {
    out[i] = sample_trilinear(image, frame, point + normal * ((i - half + offset) * spacing));
  }
}

}  // namespace

Status train_profile_model(std::span<const ProfileTrainingCase> cases,
                           std::span<const uint32_t> triangles, const ProfileModelOptions& options,
                           ProfileModel* out, Diagnostics& diag) {
  if (cases.empty()) {
    return diag.fail(Status::kInvalidArgument, "profile model: no training case");
  }
  if (options.samples < 3 || options.samples % 2 == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "profile model: samples per profile must be odd and >= 3, got %d",
                     options.samples);
  }
  if (!(options.spacing > 0) || !(options.ridge >= 0)) {
    return diag.fail(Status::kInvalidArgument,
                     "profile model: spacing must be > 0 and ridge >= 0 (got %g, %g)",
                     options.spacing, options.ridge);
  }
  const size_t m = cases[0].positions.size() / 3;
  std::vector<VoxelFrame> frames(cases.size());
  for (size_t c = 0; c < cases.size(); ++c) {
    if (cases[c].image == nullptr || cases[c].positions.size() != 3 * m || m == 0) {
      return diag.fail(Status::kInvalidArgument,
                       "profile model: case %zu has no image or not the %zu vertices of case 0", c,
                       m);
    }
    SSM_TRY(frames[c].init(*cases[c].image, diag));
  }
  const size_t k = static_cast<size_t>(options.samples);
  const size_t n = cases.size();
  out->samples = options.samples;
  out->spacing = options.spacing;
  out->landmarks = m;
  out->training_count = n;
  out->means.assign(m * k, 0.0);
  out->inverse_covariance.assign(m * k * k, 0.0);
  std::vector<std::vector<Vec3d>> normals(n);
  for (size_t c = 0; c < n; ++c) normals[c] = vertex_normals(cases[c].positions, triangles);
  Eigen::MatrixXd profiles(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(n));
  for (size_t v = 0; v < m; ++v) {
    for (size_t c = 0; c < n; ++c) {
      const auto& p = cases[c].positions;
      const Vec3d x{p[3 * v], p[3 * v + 1], p[3 * v + 2]};
      window(*cases[c].image, frames[c], x, normals[c][v], options.samples, options.spacing, 0,
             profiles.col(static_cast<Eigen::Index>(c)).data());
    }
    const Eigen::VectorXd mean = profiles.rowwise().mean();
    const Eigen::MatrixXd centred = profiles.colwise() - mean;
    Eigen::MatrixXd covariance =
        n > 1 ? Eigen::MatrixXd(centred * centred.transpose() / static_cast<double>(n - 1))
              : Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(k));
    double ridge = options.ridge * covariance.trace() / static_cast<double>(k);
    if (!(ridge > 1e-6)) ridge = 1e-6;  // a single case or a constant profile: Euclidean
    covariance.diagonal().array() += ridge;
    const Eigen::MatrixXd inverse =
        covariance.llt().solve(Eigen::MatrixXd::Identity(covariance.rows(), covariance.cols()));
    std::copy(mean.data(), mean.data() + k, out->means.data() + v * k);
    std::copy(inverse.data(), inverse.data() + k * k, out->inverse_covariance.data() + v * k * k);
  }
  return Status::kOk;
}

double profile_mahalanobis(const ProfileModel& model, size_t landmark,
                           std::span<const double> profile) {
  const size_t k = static_cast<size_t>(model.samples);
  const double* mean = model.means.data() + landmark * k;
  const double* inverse = model.inverse_covariance.data() + landmark * k * k;
  double sum = 0;
  for (size_t c = 0; c < k; ++c) {
    double row = 0;
    for (size_t r = 0; r < k; ++r) row += inverse[c * k + r] * (profile[r] - mean[r]);
    sum += (profile[c] - mean[c]) * row;
  }
  return sum;
}

Status search_profiles(const ProfileModel& model, const Image& image,
                       std::span<const float> positions, std::span<const uint32_t> triangles,
                       int search_steps, ProfileSearchResult* out, Diagnostics& diag) {
  const size_t m = positions.size() / 3;
  if (m != model.landmarks || search_steps < 0) {
    return diag.fail(Status::kInvalidArgument,
                     "profile search: %zu vertices for a model of %zu landmarks, %d steps", m,
                     model.landmarks, search_steps);
  }
  VoxelFrame frame;
  SSM_TRY(frame.init(image, diag));
  const std::vector<Vec3d> normals = vertex_normals(positions, triangles);
  const int k = model.samples, half = k / 2;
  const int total = k + 2 * search_steps;
  std::vector<double> long_profile(static_cast<size_t>(total));
  out->displacements.assign(m, Vec3d{});
  out->offsets.assign(m, 0);
  out->distances.assign(m, 0.0);
  for (size_t v = 0; v < m; ++v) {
    const Vec3d x{positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]};
    for (int i = 0; i < total; ++i) {
      const double s = (i - half - search_steps) * model.spacing;
      long_profile[static_cast<size_t>(i)] = sample_trilinear(image, frame, x + normals[v] * s);
    }
    double best = std::numeric_limits<double>::infinity();
    int best_offset = 0;
    for (int offset = -search_steps; offset <= search_steps; ++offset) {
      const std::span<const double> window(long_profile.data() + offset + search_steps,
                                           static_cast<size_t>(k));
      const double d = profile_mahalanobis(model, v, window);
      // ties go to the smaller move
      if (d < best || (d == best && std::abs(offset) < std::abs(best_offset))) {
        best = d;
        best_offset = offset;
      }
    }
    out->offsets[v] = best_offset;
    out->distances[v] = best;
    out->displacements[v] = normals[v] * (best_offset * model.spacing);
  }
  return Status::kOk;
}

}  // namespace ssm
