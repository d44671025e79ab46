#include "cranio_model/newborn_vault.h"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "core/file_io.h"
#include "core/result.h"
#include "cranio/measurements.h"
#include "fit/surface_fit.h"
#include "image/image.h"
#include "mesh/mesh_io.h"

namespace ssm::cranio_model {
namespace {

constexpr const char* kBaseLandmarks[4] = {"porion_left", "porion_right", "nasion", "occiput"};

Status read_map(const std::string& dir, const char* name, int channels, Image* out,
                Diagnostics& diag) {
  const std::string path = dir + "/" + name;
  SSM_TRY(read_metaimage(path.c_str(), out, diag));
  if (out->dimension != 2 || out->channels != channels) {
    return diag.fail(Status::kMalformed,
                     "%s: expected a 2-D map with %d channel(s), found %d-D with %d", path.c_str(),
                     channels, out->dimension, out->channels);
  }
  return Status::kOk;
}

cranio::Vec3 vec(const double p[3]) { return {p[0], p[1], p[2]}; }

// The proportions of `mesh` in the head frame of `base` (nasion-occiput, maximal length and
// width, cephalic index), by cranio::measure_head.
Status proportions(MeshView mesh, const cranio::BaseLandmarks& base, VaultProportions* out,
                   Diagnostics& diag) {
  cranio::Measurements m;
  SSM_TRY(cranio::measure_head(mesh, base, &m, diag));
  out->nasion_occiput = m.nasion_occiput;
  out->max_length = m.max_length;
  out->max_width = m.max_width;
  out->cephalic_index = m.cephalic_index;
  out->nasion_occiput_over_length = m.nasion_occiput / m.max_length;
  return Status::kOk;
}

double distance(const double a[3], const double b[3]) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

}  // namespace

Status read_newborn_vault(const std::string& dir, int pixel_step, NewbornVault* out,
                          Diagnostics& diag) {
  *out = NewbornVault();
  if (pixel_step < 1 || pixel_step > 16) {
    return diag.fail(Status::kInvalidArgument, "newborn vault: pixel step %d is not in 1..16",
                     pixel_step);
  }
  Image shape, mask, labels;
  SSM_TRY(read_map(dir, "InitialShapeImage.mha", 3, &shape, diag));
  SSM_TRY(read_map(dir, "SphericalMaskImage.mha", 1, &mask, diag));
  SSM_TRY(read_map(dir, "averageBoneSegmentationSphericalImage.mha", 1, &labels, diag));
  for (const Image* image : {&mask, &labels}) {
    if (image->size[0] != shape.size[0] || image->size[1] != shape.size[1]) {
      return diag.fail(Status::kMalformed,
                       "newborn vault %s: the maps differ in size (%zu x %zu against the shape "
                       "map's %zu x %zu)",
                       dir.c_str(), image->size[0], image->size[1], shape.size[0], shape.size[1]);
    }
  }
  const size_t width = shape.size[0], height = shape.size[1];
  const size_t step = static_cast<size_t>(pixel_step);
  std::vector<int64_t> index(width * height, -1);
  TriangleMesh& mesh = out->mesh;
  for (size_t y = 0; y < height; y += step) {
    for (size_t x = 0; x < width; x += step) {
      if (mask.at(x, y, 0, 0) != 1.0f) continue;
      index[y * width + x] = static_cast<int64_t>(mesh.positions.size() / 3);
      for (int c = 0; c < 3; ++c) mesh.positions.push_back(shape.at(x, y, 0, c));
      const float label = labels.at(x, y, 0, 0);
      out->bone.push_back(label >= 1 && label <= 7 ? static_cast<uint8_t>(label) : 0);
    }
  }
  for (size_t y = 0; y + step < height; y += step) {
    for (size_t x = 0; x + step < width; x += step) {
      const int64_t a = index[y * width + x], b = index[y * width + x + step];
      const int64_t c = index[(y + step) * width + x + step], d = index[(y + step) * width + x];
      if (a < 0 || b < 0 || c < 0 || d < 0) continue;
      for (int64_t v : {a, b, c, a, c, d}) mesh.triangles.push_back(static_cast<uint32_t>(v));
    }
  }
  if (mesh.triangles.empty()) {
    return diag.fail(Status::kMalformed, "newborn vault %s: the mask holds no vault at step %d",
                     dir.c_str(), pixel_step);
  }
  TriangleMesh points;
  ReadOptions read_options;
  read_options.allow_point_cloud = true;
  const std::string landmark_path = dir + "/InitialLandmarks.vtp";
  SSM_TRY(read_mesh(landmark_path.c_str(), &points, diag, read_options));
  if (points.positions.size() != 12) {
    return diag.fail(Status::kMalformed, "%s: expected 4 landmarks, found %zu",
                     landmark_path.c_str(), points.positions.size() / 3);
  }
  for (int i = 0; i < 4; ++i) {
    for (int c = 0; c < 3; ++c) out->base_landmarks[i][c] = points.positions[3 * i + c];
  }
  // The nasion is the file's first point; check that it is the anterior one, so a reordered
  // file is refused rather than misread.
  for (int i = 1; i < 4; ++i) {
    if (out->base_landmarks[i][1] >= out->base_landmarks[0][1]) {
      return diag.fail(Status::kMalformed,
                       "%s: the first landmark is not the most anterior (the nasion); point %d "
                       "lies ahead of it",
                       landmark_path.c_str(), i);
    }
  }
  for (int c = 0; c < 3; ++c) out->nasion[c] = out->base_landmarks[0][c];
  return Status::kOk;
}

double GrowthCurve::at(double age, cranio::Sex sex) const {
  const std::vector<double>& v = sex == cranio::Sex::kMale ? male : female;
  if (age <= age_years.front()) return v.front();
  if (age >= age_years.back()) return v.back();
  const size_t i = static_cast<size_t>(std::upper_bound(age_years.begin(), age_years.end(), age) -
                                       age_years.begin());
  const double t = (age - age_years[i - 1]) / (age_years[i] - age_years[i - 1]);
  return v[i - 1] + t * (v[i] - v[i - 1]);
}

Status read_growth_curve(const std::string& path, GrowthCurve* out, Diagnostics& diag) {
  *out = GrowthCurve();
  std::string text;
  SSM_TRY(read_whole_file(path.c_str(), &text, diag));
  size_t line_start = text.find('\n');
  if (line_start == std::string::npos) {
    return diag.fail(Status::kMalformed, "%s: no rows after the header", path.c_str());
  }
  int line = 1;
  for (++line_start; line_start < text.size();) {
    ++line;
    size_t end = text.find('\n', line_start);
    if (end == std::string::npos) end = text.size();
    const std::string row = text.substr(line_start, end - line_start);
    line_start = end + 1;
    if (row.empty() || row == "\r") continue;
    double values[3];
    const char* p = row.data();
    const char* stop = row.data() + row.size();
    for (int k = 0; k < 3; ++k) {
      while (p < stop && (*p == ' ' || *p == '\t')) ++p;
      const auto [next, error] = std::from_chars(p, stop, values[k]);
      if (error != std::errc() || !std::isfinite(values[k])) {
        return diag.fail(Status::kMalformed, "%s:%d: column %d is not a number", path.c_str(), line,
                         k + 1);
      }
      p = next;
      while (p < stop && (*p == ' ' || *p == '\t')) ++p;
      if (k < 2 && (p >= stop || *p++ != ',')) {
        return diag.fail(Status::kMalformed, "%s:%d: expected 3 columns (age, male, female)",
                         path.c_str(), line);
      }
    }
    if (!out->age_years.empty() && values[0] <= out->age_years.back()) {
      return diag.fail(Status::kMalformed, "%s:%d: ages must increase", path.c_str(), line);
    }
    out->age_years.push_back(values[0]);
    out->male.push_back(values[1]);
    out->female.push_back(values[2]);
  }
  if (out->age_years.size() < 2) {
    return diag.fail(Status::kMalformed, "%s: fewer than two rows", path.c_str());
  }
  return Status::kOk;
}

Status check_against_newborn_vault(const model::ModelView& view, const NewbornVault& vault,
                                   const GrowthCurve& icv, const GrowthCurve& cephalic_index,
                                   const VaultCheckOptions& options,
                                   std::vector<VaultAgeCheck>* out, Diagnostics& diag) {
  out->clear();
  uint32_t base[4];
  for (int i = 0; i < 4; ++i) {
    base[i] = view.find_landmark(kBaseLandmarks[i]);
    if (base[i] == model::ModelView::kNotFound) {
      return diag.fail(Status::kMalformed, "newborn vault check: the model has no landmark '%s'",
                       kBaseLandmarks[i]);
    }
  }
  const std::span<const float> mean = view.mean;
  double mean_nasion[3];
  view.landmark_position(base[2], mean, mean_nasion);
  for (double age : options.ages_months) {
    for (cranio::Sex sex : {cranio::Sex::kFemale, cranio::Sex::kMale}) {
      VaultAgeCheck row;
      row.age_months = age;
      row.sex = sex;
      // The mean vault is of both sexes: birth is the sexes' average volume.
      const double birth = 0.5 * (icv.at(0, cranio::Sex::kFemale) + icv.at(0, cranio::Sex::kMale));
      row.scale_to_age = std::cbrt(icv.at(age / 12.0, sex) / birth);
      row.norm_cephalic_index = cephalic_index.at(age / 12.0, sex);
      // The scaled vault, moved so that its nasion lies on the mean shape's.
      TriangleMesh target = vault.mesh;
      double vault_nasion[3];
      for (int c = 0; c < 3; ++c) vault_nasion[c] = mean_nasion[c];
      for (size_t i = 0; i < target.positions.size(); i += 3) {
        for (int c = 0; c < 3; ++c) {
          const double p = (vault.mesh.positions[i + c] - vault.nasion[c]) * row.scale_to_age;
          target.positions[i + c] = static_cast<float>(p + mean_nasion[c]);
        }
      }
      fit::SurfaceFitOptions fit_options;
      fit_options.threads = options.threads;
      fit_options.max_mahalanobis = 1000;  // the largest allowed: report, do not refuse
      std::vector<float> weights, fitted;
      fit::SurfaceFitReport report;
      Diagnostics fit_diag;
      const Status fit_status =
          fit::fit_surface(view, target.view(), fit_options, &weights, &fitted, &report, fit_diag);
      row.iterations = report.iterations;
      if (fit_status != Status::kOk && fit_status != Status::kNotConverged) {
        row.fit_error = fit_diag.message();
        out->push_back(row);
        continue;
      }
      row.fit_ok = fit_status == Status::kOk;
      if (!row.fit_ok) row.fit_error = fit_diag.message();
      row.mahalanobis = report.mahalanobis;
      row.fit_scale = report.transform.scale;
      row.model_to_vault_mm = report.distance.a_to_b.mean;
      row.vault_to_model_mm = report.distance.b_to_a.mean;
      double fitted_nasion[3];
      view.landmark_position(base[2], fitted, fitted_nasion);
      row.model_nasion_to_vault_nasion_mm = distance(fitted_nasion, vault_nasion);
      // Proportions of the vault and of the fit, in the fitted head frame.
      double p[4][3];
      for (int i = 0; i < 4; ++i) view.landmark_position(base[i], fitted, p[i]);
      cranio::BaseLandmarks fitted_base{vec(p[0]), vec(p[1]), vec(p[2]), vec(p[3])};
      cranio::BaseLandmarks vault_base = fitted_base;
      vault_base.nasion = vec(vault_nasion);
      MeshView fitted_mesh{fitted, view.triangles};
      Diagnostics measure_diag;
      if (proportions(target.view(), vault_base, &row.vault, measure_diag) != Status::kOk ||
          proportions(fitted_mesh, fitted_base, &row.fitted, measure_diag) != Status::kOk) {
        row.fit_ok = false;
        row.fit_error = measure_diag.message();
      }
      // The mean shape alone: a prior so strong that the weights stay at 0.
      fit::SurfaceFitOptions mean_options = fit_options;
      mean_options.noise_sd_mm = 1e4;  // the largest allowed
      fit::SurfaceFitReport mean_report;
      Diagnostics mean_diag;
      const Status mean_status = fit::fit_surface(view, target.view(), mean_options, &weights,
                                                  &fitted, &mean_report, mean_diag);
      if (mean_status == Status::kOk || mean_status == Status::kNotConverged) {
        row.mean_model_to_vault_mm = mean_report.distance.a_to_b.mean;
        row.mean_vault_to_model_mm = mean_report.distance.b_to_a.mean;
        view.landmark_position(base[2], fitted, fitted_nasion);
        row.mean_nasion_to_vault_nasion_mm = distance(fitted_nasion, vault_nasion);
        row.mean_mahalanobis = mean_report.mahalanobis;
      } else {
        row.fit_ok = false;
        row.fit_error = std::string("mean shape alignment: ") + mean_diag.message();
      }
      out->push_back(row);
    }
  }
  return Status::kOk;
}

}  // namespace ssm::cranio_model
