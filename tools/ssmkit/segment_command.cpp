// ssmkit segment --image CT --labels MAP --out SEGMENTATION [--reference TRUTH] [--png PREFIX]
//                [--factor-xy N] [--factor-z N] [--no-diffusion] [--seed S] [--recipe FILE]
// ssmkit segment --write-recipe FILE [--image CT | --slice-mm Z] [--no-diffusion]:
// the liver pipeline of Table 5.1 (src/segment/liver_pipeline.h) on a CT, with a liver model
// built from the label map MAP plus synthetic variation (one liver is not a population), the
// report of every step on stderr and, with a reference, Table 5.2's metrics and score per step.
#include <cstdio>
#include <string>
#include <vector>

#include "commands.h"
#include "common/argument_parser.h"
#include "image/png_io.h"
#include "image/volume_io.h"
#include "model/model_file.h"
#include "segment/liver_pipeline.h"
#include "segment/recipe_json.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(out,
               "usage: ssmkit segment --image CT --labels MAP --out SEGMENTATION\n"
               "                      [--reference TRUTH] [--png PREFIX] [--factor-xy N]\n"
               "                      [--factor-z N] [--no-diffusion] [--seed S]\n"
               "                      [--recipe FILE.json]\n"
               "       ssmkit segment --write-recipe FILE.json [--image CT | --slice-mm Z]\n"
               "                      [--factor-z N] [--no-diffusion]\n"
               "\n"
               "The liver pipeline of Table 5.1 (Lamecker 2008) on CT (HU). The liver model is\n"
               "built from the label map MAP (label 255) plus synthetic variation: one liver\n"
               "is not a population, so results are a best case for the shape model. The CT\n"
               "(and TRUTH) are block-averaged by --factor-xy / --factor-z first (default 1);\n"
               "--no-diffusion leaves out step 1. Every step is reported on stderr, with\n"
               "TRUTH (non-zero = liver, same grid as CT) with the MICCAI 2007 metrics and\n"
               "score. SEGMENTATION: uint8 label map on the working grid. --png writes\n"
               "PREFIX-axial.png and PREFIX-coronal.png (window 400 / level 70; contour of\n"
               "TRUTH red, of the result blue; 4 x 4 pixels per voxel).\n"
               "--recipe runs the steps of a JSON recipe instead of the built-in Table 5.1\n"
               "(docs/segmentation.md); --write-recipe writes the built-in one (step 8's mode\n"
               "count from the slice thickness: CT's after --factor-z, or Z mm) and exits.\n");
}

// A slice with the contours of the reference (red) and the result (blue).
ssm::Status write_overlay(const char* path, const ssm::Image& ct, const ssm::Image* reference,
                          const ssm::Image& result, bool axial, size_t index,
                          ssm::Diagnostics& diag) {
  const size_t w = ct.size[0], h = axial ? ct.size[1] : ct.size[2];
  std::vector<uint8_t> rgb(w * h * 3);
  auto voxel = [&](size_t u, size_t v) {
    return axial ? (index * ct.size[1] + v) * ct.size[0] + u
                 : ((ct.size[2] - 1 - v) * ct.size[1] + index) * ct.size[0] + u;
  };
  auto edge = [&](const ssm::Image& map, size_t u, size_t v) {
    if (map.values[voxel(u, v)] == 0) return false;
    const long du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
    for (int k = 0; k < 4; ++k) {
      const long a = static_cast<long>(u) + du[k], b = static_cast<long>(v) + dv[k];
      if (a < 0 || b < 0 || a >= static_cast<long>(w) || b >= static_cast<long>(h)) return true;
      if (map.values[voxel(static_cast<size_t>(a), static_cast<size_t>(b))] == 0) return true;
    }
    return false;
  };
  for (size_t v = 0; v < h; ++v) {
    for (size_t u = 0; u < w; ++u) {
      const double g = (ct.values[voxel(u, v)] - (70 - 200)) / 400.0 * 255;
      const uint8_t grey = static_cast<uint8_t>(g < 0 ? 0 : g > 255 ? 255 : g);
      uint8_t* p = &rgb[(v * w + u) * 3];
      p[0] = p[1] = p[2] = grey;
      if (reference != nullptr && edge(*reference, u, v)) p[0] = 255, p[1] = 0, p[2] = 0;
      if (edge(result, u, v)) p[0] = 0, p[1] = 80, p[2] = 255;
    }
  }
  // every voxel as a block of kZoom x kZoom pixels, so that small working grids stay readable
  constexpr size_t kZoom = 4;
  std::vector<uint8_t> zoomed(w * h * 3 * kZoom * kZoom);
  for (size_t v = 0; v < h * kZoom; ++v) {
    for (size_t u = 0; u < w * kZoom; ++u) {
      for (int c = 0; c < 3; ++c) {
        zoomed[(v * w * kZoom + u) * 3 + c] = rgb[((v / kZoom) * w + u / kZoom) * 3 + c];
      }
    }
  }
  return ssm::write_png_rgb8(path, zoomed.data(), static_cast<uint32_t>(w * kZoom),
                             static_cast<uint32_t>(h * kZoom), diag);
}

}  // namespace

int segment_command(int argc, char** argv) {
  const char* image_path = nullptr;
  const char* labels_path = nullptr;
  const char* out = nullptr;
  const char* reference_path = nullptr;
  const char* png = nullptr;
  uint64_t factor_xy = 1, factor_z = 1;
  bool no_diffusion = false;
  const char* recipe_path = nullptr;
  const char* write_recipe = nullptr;
  double slice_mm = 0;
  ssm::SyntheticLiverOptions model_options;
  ssmtools::ArgumentParser parser;
  parser.value("--image", &image_path);
  parser.value("--labels", &labels_path);
  parser.value("--out", &out);
  parser.value("--reference", &reference_path);
  parser.value("--png", &png);
  parser.whole("--factor-xy", 1, 16, &factor_xy);
  parser.whole("--factor-z", 1, 16, &factor_z);
  parser.flag("--no-diffusion", &no_diffusion);
  parser.value("--recipe", &recipe_path);
  parser.value("--write-recipe", &write_recipe);
  parser.number("--slice-mm", 1e-3, 1e3, &slice_mm);
  parser.whole("--seed", 0, UINT64_MAX, &model_options.seed);
  switch (parser.parse_or_report("ssmkit segment", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  ssm::Diagnostics diag;
  const auto builtin = [&](double z) {
    std::vector<ssm::PipelineStep> steps = ssm::table51_recipe(z);
    if (no_diffusion) steps.erase(steps.begin());
    return steps;
  };
  if (write_recipe != nullptr) {
    if ((image_path == nullptr) == (slice_mm == 0)) {
      std::fprintf(stderr,
                   "ssmkit segment: --write-recipe needs either --image CT or --slice-mm Z (step "
                   "8's mode count depends on the slice thickness)\n");
      return kExitUsage;
    }
    if (image_path != nullptr) {
      ssm::Image ct;
      if (ssm::read_volume(image_path, &ct, diag) != ssm::Status::kOk) {
        std::fprintf(stderr, "ssmkit segment: %s\n", diag.message());
        return kExitDataError;
      }
      slice_mm = ct.spacing[2] * static_cast<double>(factor_z);
    }
    const std::vector<ssm::PipelineStep> steps = builtin(slice_mm);
    if (ssm::write_recipe_json(write_recipe, steps, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit segment: %s\n", diag.message());
      return kExitDataError;
    }
    std::printf("recipe         %s: %zu steps (Table 5.1, slice thickness %g mm)\n", write_recipe,
                steps.size(), slice_mm);
    return kExitOk;
  }
  if (image_path == nullptr || labels_path == nullptr || out == nullptr) {
    usage(stderr);
    return kExitUsage;
  }
  if (recipe_path != nullptr && no_diffusion) {
    std::fprintf(stderr,
                 "ssmkit segment: --no-diffusion edits the built-in recipe; leave the "
                 "preprocess step out of the --recipe file instead\n");
    return kExitUsage;
  }
  std::vector<ssm::PipelineStep> recipe;
  if (recipe_path != nullptr &&
      ssm::read_recipe_json(recipe_path, &recipe, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit segment: %s\n", diag.message());
    return kExitDataError;
  }
  ssm::Image ct, labels, reference;
  if (ssm::read_volume(image_path, &ct, diag) != ssm::Status::kOk ||
      ssm::read_volume(labels_path, &labels, diag) != ssm::Status::kOk ||
      (reference_path != nullptr &&
       ssm::read_volume(reference_path, &reference, diag) != ssm::Status::kOk)) {
    std::fprintf(stderr, "ssmkit segment: %s\n", diag.message());
    return kExitDataError;
  }
  ssm::model::ModelContents contents;
  if (ssm::build_synthetic_liver_model(labels, model_options, &contents, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit segment: %s: %s\n", labels_path, diag.message());
    return kExitDataError;
  }
  std::vector<std::byte> bytes;
  ssm::model::ModelView view;
  if (ssm::model::serialize_model(contents, &bytes, diag) != ssm::Status::kOk ||
      ssm::model::open_model_view(bytes, &view, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit segment: the liver model: %s\n", diag.message());
    return kExitDataError;
  }
  std::fprintf(stderr,
               "segment: liver model from %s plus synthetic variation (one liver, not a "
               "population): %u vertices, %u modes\n",
               labels_path, view.point_count, view.mode_count);
  const int factor[3] = {static_cast<int>(factor_xy), static_cast<int>(factor_xy),
                         static_cast<int>(factor_z)};
  if (factor_xy > 1 || factor_z > 1) {
    ct = ssm::downsample(ct, factor, false);
    if (reference_path != nullptr) reference = ssm::downsample(reference, factor, true);
  }
  if (recipe_path == nullptr) recipe = builtin(ct.spacing[2]);
  ssm::PipelineResult result;
  const auto report = [](const ssm::StepRecord& r) {
    std::fprintf(stderr, "segment: %-18s %6.2f s %6zu vertices", r.name.c_str(), r.seconds,
                 r.vertices);
    if (r.skipped) std::fprintf(stderr, " (skipped: tumour)");
    // the intensity model the step used, then (last on the line) the metrics and score
    const ssm::LiverIntensityModel& g = r.intensities;
    std::fprintf(stderr, "  G_L %.0f +- %.0f d_min %.1f g_min %.0f", g.liver_mean,
                 g.liver_tolerance, g.min_gradient, g.minimum);
    if (g.tumour) std::fprintf(stderr, " G_T %.0f +- %.0f", g.tumour_mean, g.tumour_tolerance);
    if (r.stage.iterations > 0) std::fprintf(stderr, " %d iterations", r.stage.iterations);
    if (r.have_metrics) {
      const ssm::LabelMetrics& m = r.metrics;
      std::fprintf(stderr,
                   "  VOE %5.1f %% RVD %6.1f %% ASD %5.2f RMSSD %5.2f MSD %5.1f mm score %5.1f",
                   m.volume_overlap_error, m.relative_volume_difference, m.average_distance,
                   m.rms_distance, m.maximum_distance, m.total_score);
    }
    std::fprintf(stderr, "\n");
  };
  if (ssm::run_liver_pipeline(ct, view, recipe, reference_path != nullptr ? &reference : nullptr,
                              report, &result, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit segment: %s: %s\n", image_path, diag.message());
    return kExitDataError;
  }
  ssm::VolumeWriteOptions label;
  label.type = ssm::PixelType::kUInt8;
  if (ssm::write_volume(out, result.labels, diag, label) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit segment: %s\n", diag.message());
    return kExitDataError;
  }
  if (png != nullptr) {
    // the slices through the centroid of the reference (else of the result)
    const ssm::Image& centre_of = reference_path != nullptr ? reference : result.labels;
    double sum[3] = {0, 0, 0}, count = 0;
    for (size_t z = 0; z < ct.size[2]; ++z) {
      for (size_t y = 0; y < ct.size[1]; ++y) {
        for (size_t x = 0; x < ct.size[0]; ++x) {
          if (centre_of.at(x, y, z, 0) == 0) continue;
          sum[1] += static_cast<double>(y);
          sum[2] += static_cast<double>(z);
          count += 1;
        }
      }
    }
    const size_t y = count > 0 ? static_cast<size_t>(sum[1] / count) : ct.size[1] / 2;
    const size_t z = count > 0 ? static_cast<size_t>(sum[2] / count) : ct.size[2] / 2;
    const std::string prefix = png;
    const ssm::Image* ref = reference_path != nullptr ? &reference : nullptr;
    if (write_overlay((prefix + "-axial.png").c_str(), ct, ref, result.labels, true, z, diag) !=
            ssm::Status::kOk ||
        write_overlay((prefix + "-coronal.png").c_str(), ct, ref, result.labels, false, y, diag) !=
            ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit segment: %s\n", diag.message());
      return kExitDataError;
    }
  }
  std::printf("segment        %s: %zu x %zu x %zu voxels, %zu steps\n", out, ct.size[0], ct.size[1],
              ct.size[2], result.steps.size());
  return kExitOk;
}

}  // namespace ssmkit
