// Shared helpers of the model tests: random transforms, synthetic Gaussian shape populations
// with a known distribution, and small complete model files.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "model/model_file.h"

namespace ssm::model::testing {

inline Eigen::Matrix3d random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
  return q.normalized().toRotationMatrix();
}

inline Eigen::Matrix3Xd random_points(Eigen::Index count, std::mt19937_64& rng, double scale) {
  std::normal_distribution<double> normal(0.0, scale);
  Eigen::Matrix3Xd points(3, count);
  for (Eigen::Index j = 0; j < count; ++j) {
    points.col(j) = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  }
  return points;
}

// Orthonormal columns spanning a random subspace.
inline Eigen::MatrixXd random_orthonormal(Eigen::Index rows, Eigen::Index cols,
                                          std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Eigen::MatrixXd gaussian(rows, cols);
  for (Eigen::Index i = 0; i < gaussian.size(); ++i) {
    gaussian.data()[i] = normal(rng);
  }
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(gaussian);
  return qr.householderQ() * Eigen::MatrixXd::Identity(rows, cols);
}

// Shapes v = mean + sum_k sqrt(variance_k) z_k mode_k + noise, z and noise standard normal
// (noise scaled by noise_sd per coordinate): a known Gaussian shape distribution.
struct Population {
  Eigen::VectorXd mean;
  Eigen::MatrixXd modes;  // 3m x r orthonormal
  Eigen::VectorXd variances;
  std::vector<Eigen::Matrix3Xd> shapes;
};

inline Population gaussian_population(Eigen::Index points, size_t count,
                                      const std::vector<double>& variances, double noise_sd,
                                      uint64_t seed, double mean_scale = 50.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  Population population;
  const Eigen::Index dim = 3 * points;
  const Eigen::Matrix3Xd mean_points = random_points(points, rng, mean_scale);
  population.mean = Eigen::Map<const Eigen::VectorXd>(mean_points.data(), dim);
  population.modes = random_orthonormal(dim, static_cast<Eigen::Index>(variances.size()), rng);
  population.variances = Eigen::Map<const Eigen::VectorXd>(
      variances.data(), static_cast<Eigen::Index>(variances.size()));
  for (size_t i = 0; i < count; ++i) {
    Eigen::VectorXd shape = population.mean;
    for (Eigen::Index k = 0; k < population.modes.cols(); ++k) {
      shape += std::sqrt(population.variances(k)) * normal(rng) * population.modes.col(k);
    }
    for (Eigen::Index c = 0; c < dim; ++c) {
      shape(c) += noise_sd * normal(rng);
    }
    population.shapes.push_back(Eigen::Map<const Eigen::Matrix3Xd>(shape.data(), 3, points));
  }
  return population;
}

// A complete small model: orthonormal modes, descending variances, a triangle strip, both kinds
// of landmarks, two regions and fixed metadata (deterministic bytes for a given seed).
inline ModelContents small_model(uint32_t points, uint32_t modes, uint64_t seed) {
  std::mt19937_64 rng(seed);
  ModelContents model;
  model.point_count = points;
  const Eigen::Matrix3Xd mean = random_points(points, rng, 10.0);
  model.mean.assign(mean.data(), mean.data() + 3 * points);
  const Eigen::MatrixXd basis = random_orthonormal(3 * points, modes, rng);
  for (Eigen::Index i = 0; i < basis.size(); ++i) {
    model.modes.push_back(static_cast<float>(basis.data()[i]));
  }
  for (uint32_t k = 0; k < modes; ++k) {
    model.variances.push_back(16.0f / static_cast<float>((k + 1) * (k + 1)));
  }
  for (uint32_t v = 0; v + 2 < points; ++v) {
    model.triangles.insert(model.triangles.end(), {v, v + 1, v + 2});
  }
  model.landmarks.push_back({"nasion", LandmarkKind::kVertex, 0, {1, 0, 0}});
  if (!model.triangles.empty()) {
    model.landmarks.push_back({"vertex", LandmarkKind::kSurfacePoint, 0, {0.25f, 0.25f, 0.5f}});
  }
  model.regions.push_back({"left", {0, 1}});
  model.regions.push_back({"right", {points - 1}});
  model.metadata = {{"builder", "model tests"}, {"date", "2024-01-01T00:00:00Z"}};
  model.training_shape_count = modes + 1;
  double total = 0;
  for (float v : model.variances) {
    total += v;
  }
  model.total_variance = total * 1.5;
  return model;
}

// Raw access to a model file's bytes, for the corruption tests.
template <typename T>
void poke(std::vector<std::byte>& bytes, size_t at, T value) {
  std::memcpy(bytes.data() + at, &value, sizeof value);
}

template <typename T>
T peek(const std::vector<std::byte>& bytes, size_t at) {
  T value;
  std::memcpy(&value, bytes.data() + at, sizeof value);
  return value;
}

// The directory entry of section `kind` (1..9): its byte position in the file.
inline size_t directory_entry(const std::vector<std::byte>& bytes, uint32_t kind) {
  for (size_t i = 0; i < kModelSectionCount; ++i) {
    const size_t at = 128 + 32 * i;
    if (peek<uint32_t>(bytes, at) == kind) return at;
  }
  ADD_FAILURE() << "no section " << kind;
  return 0;
}

// Where section `kind` starts.
inline size_t section_offset(const std::vector<std::byte>& bytes, uint32_t kind) {
  return static_cast<size_t>(peek<uint64_t>(bytes, directory_entry(bytes, kind) + 8));
}

}  // namespace ssm::model::testing
