// A synthetic head-like shape model for the fit tests and benchmarks: the ground truth is known.
#pragma once

#include <Eigen/Core>
#include <Eigen/QR>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "model/model_file.h"
#include "support/analytic_meshes.h"

namespace ssm::fit::testing {

// Synthetic: an ellipsoid (x forward 72 mm, y lateral 60, z up 58, centred 12 mm above the
// porion plane) with five smooth modes; landmarks at the vertices nearest to where porions,
// nasion and occiput sit on a head.
struct HeadModel {
  model::ModelContents contents;
  std::vector<std::byte> bytes;
  model::ModelView view;
};

inline HeadModel head_model(bool with_landmarks = true, int level = 4, int extra_modes = 0) {
  const test::SimpleMesh sphere = test::icosphere(level, 1.0);  // level 4: 2562 vertices
  const Eigen::Index m = sphere.vertex_count();
  Eigen::Matrix3Xd unit =
      Eigen::Map<const Eigen::Matrix3Xf>(sphere.positions.data(), 3, m).cast<double>();
  Eigen::Matrix3Xd mean = Eigen::Vector3d(72, 60, 58).asDiagonal() * unit;
  mean.row(2).array() += 12;
  const int modes_count = 5 + extra_modes;
  Eigen::MatrixXd fields(3 * m, modes_count);
  for (Eigen::Index j = 0; j < m; ++j) {
    const Eigen::Vector3d p = unit.col(j);
    fields.block<3, 1>(3 * j, 0) = Eigen::Vector3d(p.x(), 0, 0);          // length
    fields.block<3, 1>(3 * j, 1) = Eigen::Vector3d(0, p.y(), 0);          // width
    fields.block<3, 1>(3 * j, 2) = Eigen::Vector3d(0, 0, p.z());          // height
    fields.block<3, 1>(3 * j, 3) = std::exp(-3 * (1 - p.x())) * p;        // frontal bossing
    fields.block<3, 1>(3 * j, 4) = Eigen::Vector3d(0, p.x() * p.y(), 0);  // asymmetry
    for (int e = 0; e < extra_modes; ++e) {  // smooth radial ripples, for larger benchmarks
      fields.block<3, 1>(3 * j, 5 + e) =
          std::sin((e + 1) * p.x() + 0.7 * e * p.y() + 0.3 * e * p.z()) * p;
    }
  }
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(fields);
  const Eigen::MatrixXd modes = qr.householderQ() * Eigen::MatrixXd::Identity(3 * m, modes_count);
  std::vector<double> sd = {250, 200, 160, 90, 60};  // |mode| = 1 over 3m coordinates
  for (int e = 0; e < extra_modes; ++e) sd.push_back(50.0 / (1 + e));

  HeadModel out;
  model::ModelContents& c = out.contents;
  c.point_count = static_cast<uint32_t>(m);
  for (Eigen::Index i = 0; i < 3 * m; ++i) c.mean.push_back(static_cast<float>(mean.data()[i]));
  for (Eigen::Index i = 0; i < modes.size(); ++i)
    c.modes.push_back(static_cast<float>(modes.data()[i]));
  double total = 0;
  for (double s : sd) {
    c.variances.push_back(static_cast<float>(s * s));
    total += s * s;
  }
  c.total_variance = total;
  c.triangles = sphere.triangles;
  c.training_shape_count = static_cast<uint32_t>(modes_count + 25);
  auto nearest = [&](Eigen::Vector3d target) {
    Eigen::Index best = 0;
    (mean.colwise() - target).colwise().squaredNorm().minCoeff(&best);
    return static_cast<uint32_t>(best);
  };
  if (with_landmarks) {
    c.landmarks.push_back(
        {"porion_left", model::LandmarkKind::kVertex, nearest({-5, 60, 0}), {1, 0, 0}});
    c.landmarks.push_back(
        {"porion_right", model::LandmarkKind::kVertex, nearest({-5, -60, 0}), {1, 0, 0}});
    c.landmarks.push_back({"nasion", model::LandmarkKind::kVertex, nearest({72, 0, 5}), {1, 0, 0}});
    c.landmarks.push_back(
        {"occiput", model::LandmarkKind::kVertex, nearest({-72, 0, 10}), {1, 0, 0}});
  }
  c.metadata = {{"builder", "measurement fit test"}};
  Diagnostics diag;
  // Built from valid parts by construction; a failure here is a bug in this helper.
  if (model::serialize_model(c, &out.bytes, diag) != Status::kOk ||
      model::open_model_view(out.bytes, &out.view, diag) != Status::kOk) {
    std::fprintf(stderr, "head_model: %s\n", diag.message());
    std::abort();
  }
  return out;
}

}  // namespace ssm::fit::testing
