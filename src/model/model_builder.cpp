#include "model/model_builder.h"

#include <chrono>
#include <cstdio>
#include <ctime>

#include "core/result.h"

namespace ssm::model {
namespace {

std::string utc_now_iso8601() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

Eigen::MatrixXd shapes_as_columns(std::span<const Eigen::Matrix3Xd> shapes) {
  const Eigen::Index rows = shapes.empty() ? 0 : 3 * shapes[0].cols();
  Eigen::MatrixXd columns(rows, static_cast<Eigen::Index>(shapes.size()));
  for (size_t i = 0; i < shapes.size(); ++i) {
    columns.col(static_cast<Eigen::Index>(i)) =
        Eigen::Map<const Eigen::VectorXd>(shapes[i].data(), rows);
  }
  return columns;
}

Status build_model(std::span<const Eigen::Matrix3Xd> shapes, std::span<const uint32_t> triangles,
                   const BuildOptions& options, ModelContents* model, BuildReport* report,
                   Diagnostics& diag) {
  if (model == nullptr) {
    return diag.fail(Status::kNullArgument, "build_model: model is NULL");
  }
  *model = ModelContents{};
  if (shapes.size() < 2) {
    return diag.fail(Status::kInvalidArgument, "build_model: needs at least 2 shapes, got %zu",
                     shapes.size());
  }
  const Eigen::Index m = shapes[0].cols();
  if (m < 1 || m > static_cast<Eigen::Index>(kMaxModelPoints)) {
    return diag.fail(Status::kInvalidArgument, "build_model: %td points per shape (1 to %u)", m,
                     kMaxModelPoints);
  }
  for (size_t i = 0; i < shapes.size(); ++i) {
    if (shapes[i].cols() != m) {
      return diag.fail(Status::kInvalidArgument,
                       "build_model: shape %zu has %td points but shape 0 has %td", i,
                       shapes[i].cols(), m);
    }
  }
  if (triangles.size() % 3 != 0) {
    return diag.fail(Status::kInvalidArgument,
                     "build_model: %zu triangle indices is not a multiple of 3", triangles.size());
  }
  for (size_t i = 0; i < triangles.size(); ++i) {
    if (triangles[i] >= static_cast<uint64_t>(m)) {
      return diag.fail(Status::kInvalidArgument, "build_model: triangle %zu uses vertex %u of %td",
                       i / 3, triangles[i], m);
    }
  }
  if (!options.inputs.empty() && options.inputs.size() != shapes.size()) {
    return diag.fail(Status::kInvalidArgument, "build_model: %zu input names for %zu shapes",
                     options.inputs.size(), shapes.size());
  }

  BuildReport local;
  auto start = std::chrono::steady_clock::now();
  Eigen::MatrixXd columns;
  if (options.align) {
    ProcrustesResult aligned;
    const Status status = generalized_procrustes(shapes, options.alignment, &aligned, diag);
    if (status != Status::kOk) {
      return diag.add_context("build_model: ");
    }
    local.alignment_iterations = aligned.iterations;
    local.alignment_change = aligned.mean_change;
    columns = shapes_as_columns(aligned.aligned);
  } else {
    columns = shapes_as_columns(shapes);
  }
  local.seconds_alignment = seconds_since(start);

  start = std::chrono::steady_clock::now();
  PcaResult pca;
  if (principal_components(columns, options.pca, &pca, diag) != Status::kOk) {
    return diag.add_context("build_model: ");
  }
  local.seconds_pca = seconds_since(start);
  if (pca.variances.size() > static_cast<Eigen::Index>(kMaxModelModes)) {
    return diag.fail(Status::kInvalidArgument,
                     "build_model: %td modes exceed the file limit %u (set max_modes)",
                     pca.variances.size(), kMaxModelModes);
  }
  local.pca_route = pca.route;
  local.rank = pca.rank;
  local.modes = static_cast<size_t>(pca.variances.size());
  local.variance_kept = pca.variances.sum() / pca.total_variance;

  model->point_count = static_cast<uint32_t>(m);
  model->mean.resize(static_cast<size_t>(pca.mean.size()));
  Eigen::Map<Eigen::VectorXf>(model->mean.data(), pca.mean.size()) = pca.mean.cast<float>();
  model->modes.resize(static_cast<size_t>(pca.modes.size()));
  Eigen::Map<Eigen::MatrixXf>(model->modes.data(), pca.modes.rows(), pca.modes.cols()) =
      pca.modes.cast<float>();
  model->variances.resize(static_cast<size_t>(pca.variances.size()));
  Eigen::Map<Eigen::VectorXf>(model->variances.data(), pca.variances.size()) =
      pca.variances.cast<float>();
  model->triangles.assign(triangles.begin(), triangles.end());
  model->training_shape_count = static_cast<uint32_t>(shapes.size());
  model->total_variance = pca.total_variance;

  std::string inputs;
  for (const auto& input : options.inputs) {
    inputs += input;
    inputs += '\n';
  }
  char fraction[32];
  std::snprintf(fraction, sizeof fraction, "%.17g", options.pca.variance_fraction);
  model->metadata = {
      {"builder", options.builder},
      {"inputs", inputs},
      {"date", options.date.empty() ? utc_now_iso8601() : options.date},
      {"tool_version", SSM_VERSION_STRING_FROM_BUILD},
      {"alignment", options.align ? transform_kind_name(options.alignment.kind) : "none"},
      {"pca_route", pca_route_name(pca.route)},
      {"variance_fraction", fraction},
  };
  if (report != nullptr) {
    *report = local;
  }
  return Status::kOk;
}

}  // namespace ssm::model
