// ssmkit quality MODEL.ssm --shapes LIST [--json] [--plot OUT.png] ...
// Compactness, leave-one-out generalization and specificity of a model over its training shapes
// (thesis Sec. 4.3.1), by point-to-point and by symmetric surface distance.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "../common/output_paths.h"
#include "../common/output_set.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "core/diagnostics.h"
#include "core/file_io.h"
#include "json_text.h"
#include "line_plot.h"
#include "model/model_file.h"
#include "model/model_quality.h"
#include "shape_list.h"

namespace ssmkit {
namespace {

struct QualityArguments {
  const char* model = nullptr;
  const char* shapes = nullptr;
  const char* plot = nullptr;
  const char* report = nullptr;
  bool json = false;
  ssm::model::QualityOptions options;
};

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit quality MODEL.ssm --shapes LIST [--json] [--report OUT.json]\n"
      "                      [--plot OUT.png] [--modes LIST] [--samples N] [--seed S]\n"
      "                      [--candidates C] [--no-surface] [--threads N]\n"
      "\n"
      "Model quality over the training shapes (thesis Sec. 4.3.1), per number of modes:\n"
      "  compactness     cumulative fraction of the variance in the first k modes\n"
      "  generalization  leave-one-out: rebuild without shape i (same alignment), fit it\n"
      "                  (pose + weights), distance to shape i in its own frame\n"
      "  specificity     N random instances, distance to the nearest training shape\n"
      "Distances: mean point-to-point AND mean symmetric surface distance (mm); the first\n"
      "alone rewards miscorrespondence. LIST is the shape list `ssmkit build` took.\n"
      "\n"
      "  --modes LIST     mode counts to evaluate, e.g. 1-10,15,20 (default: all)\n"
      "  --samples N      specificity samples per mode count (default 100)\n"
      "  --seed S         random seed of the samples (default 1)\n"
      "  --candidates C   surface specificity: nearest C shapes by point distance are\n"
      "                   measured by surface distance (default 3)\n"
      "  --no-surface     point-to-point only (faster)\n"
      "  --json           print the report as JSON;  --report OUT.json  write it to a file\n"
      "  --plot OUT.png   the three curves as a PNG\n"
      "  --threads N      worker threads for the surface distances (default: all cores)\n");
}

bool parse(int argc, char** argv, QualityArguments* args, int* exit_code) {
  *exit_code = kExitUsage;
  ssmtools::ArgumentParser parser;
  parser.flag("--json", &args->json);
  bool no_surface = false;
  parser.flag("--no-surface", &no_surface);
  parser.value("--shapes", &args->shapes);
  parser.value("--plot", &args->plot);
  parser.value("--report", &args->report);
  parser.custom("--modes", [args](const char* text, std::string*) {
    return parse_count_list("quality", "--modes", text, &args->options.mode_counts);
  });
  parser.whole("--samples", 0, 1000000, &args->options.specificity_samples);
  parser.whole("--candidates", 0, 1000000, &args->options.specificity_candidates);
  parser.whole("--seed", 0, UINT64_MAX, &args->options.seed);
  parser.whole("--threads", 0, 64, &args->options.threads);
  parser.unknown_word("option");
  parser.positional([args](const char* text, std::string* error) {
    if (args->model != nullptr) {
      *error = std::string("unexpected argument '") + text + "'";
      return false;
    }
    args->model = text;
    return true;
  });
  switch (parser.parse_or_report("ssmkit quality", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp:
      usage(stdout);
      *exit_code = kExitOk;
      return false;
    case ssmtools::ArgumentParser::Outcome::kError: return false;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (no_surface) args->options.surface_distances = false;
  if (args->model == nullptr || args->shapes == nullptr) {
    usage(stderr);
    return false;
  }
  ssm_tools::PathUses paths;
  paths.input("MODEL", args->model);
  paths.input("--shapes", args->shapes);
  paths.output("--report", args->report);
  paths.output("--plot", args->plot);
  return ssm_tools::paths_are_distinct("ssmkit quality", paths);
}

std::string curve_json(const std::vector<ssm::model::QualityPoint>& curve, bool surface) {
  std::string out = "[";
  for (size_t i = 0; i < curve.size(); ++i) {
    const auto& p = curve[i];
    out += (i ? ", " : "") + std::string("{\"modes\": ") + std::to_string(p.modes) +
           ", \"point_mean_mm\": " + json_number(p.point_mean) +
           ", \"point_sd_mm\": " + json_number(p.point_sd);
    if (surface) {
      out += ", \"surface_mean_mm\": " + json_number(p.surface_mean) +
             ", \"surface_sd_mm\": " + json_number(p.surface_sd);
    }
    out += "}";
  }
  return out + "]";
}

std::string report_json(const QualityArguments& args, const ssm::model::QualityReport& r,
                        const char* alignment) {
  std::string out =
      "{\"version\": " + json_string(SSM_VERSION_STRING_FROM_BUILD) +
      ", \"model\": " + json_string(args.model) + ", \"shapes\": " + std::to_string(r.shape_count) +
      ", \"points\": " + std::to_string(r.point_count) +
      ", \"alignment\": " + json_string(alignment) +
      ", \"specificity_samples\": " + std::to_string(args.options.specificity_samples) +
      ", \"specificity_candidates\": " + std::to_string(args.options.specificity_candidates) +
      ", \"seed\": " + std::to_string(args.options.seed) +
      ", \"surface_distances\": " + (r.has_surface_distances ? "true" : "false") +
      ", \"compactness\": [";
  for (size_t k = 0; k < r.compactness.size(); ++k) {
    out += (k ? ", " : "") + std::string("{\"modes\": ") + std::to_string(k + 1) +
           ", \"variance_mm2\": " + json_number(r.variances[k]) +
           ", \"cumulative_fraction\": " + json_number(r.compactness[k]) + "}";
  }
  out += "], \"generalization\": " + curve_json(r.generalization, r.has_surface_distances);
  out += ", \"specificity\": " + curve_json(r.specificity, r.has_surface_distances);
  out += ", \"seconds\": " + json_number(r.seconds) + "}\n";
  return out;
}

PlotSeries series(const char* label, double r, double g, double b,
                  const std::vector<ssm::model::QualityPoint>& curve, bool surface) {
  PlotSeries s;
  s.label = label;
  s.rgb[0] = r, s.rgb[1] = g, s.rgb[2] = b;
  for (const auto& p : curve) {
    s.x.push_back(static_cast<double>(p.modes));
    s.y.push_back(surface ? p.surface_mean : p.point_mean);
    s.sd.push_back(surface ? p.surface_sd : p.point_sd);
  }
  return s;
}

void print_text(const ssm::model::QualityReport& r) {
  std::printf("%zu shapes of %zu points; %.2f s\n", r.shape_count, r.point_count, r.seconds);
  std::printf("\ncompactness (cumulative variance)\n");
  for (size_t k = 0; k < r.compactness.size(); ++k) {
    std::printf("  %3zu modes  %7.3f%%  (mode variance %.4g mm^2)\n", k + 1, 100 * r.compactness[k],
                r.variances[k]);
  }
  for (int which = 0; which < 2; ++which) {
    const auto& curve = which == 0 ? r.generalization : r.specificity;
    std::printf("\n%s (mm, mean +- sd)        point-to-point%s\n",
                which == 0 ? "generalization, leave-one-out" : "specificity                  ",
                r.has_surface_distances ? "      surface (ASD)" : "");
    for (const auto& p : curve) {
      std::printf("  %3zu modes                       %7.3f +- %-7.3f", p.modes, p.point_mean,
                  p.point_sd);
      if (r.has_surface_distances) std::printf("  %7.3f +- %-7.3f", p.surface_mean, p.surface_sd);
      std::printf("\n");
    }
  }
}

}  // namespace

int quality_command(int argc, char** argv) {
  QualityArguments args;
  int exit_code = kExitUsage;
  if (!parse(argc, argv, &args, &exit_code)) return exit_code;

  ssm::Diagnostics diag;
  std::vector<std::byte> bytes;
  ssm::model::ModelView model;
  if (ssm::model::read_file_bytes(args.model, &bytes, diag) != ssm::Status::kOk ||
      ssm::model::open_model_view(bytes, &model, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit quality: %s: %s\n", args.model, diag.message());
    return kExitDataError;
  }
  // The alignment the model was built with is the one the evaluation repeats.
  const std::string alignment(model.metadata_value("alignment"));
  if (alignment == "none") {
    args.options.align = false;
  } else if (alignment == "rigid") {
    args.options.alignment = ssm::model::TransformKind::kRigid;
  } else if (alignment == "affine") {
    args.options.alignment = ssm::model::TransformKind::kAffine;
  } else if (alignment == "similarity" || alignment.empty()) {
    args.options.alignment = ssm::model::TransformKind::kSimilarity;
  } else {
    std::fprintf(stderr, "ssmkit quality: %s: unknown alignment '%s' in its metadata\n", args.model,
                 alignment.c_str());
    return kExitDataError;
  }
  const char* alignment_name = alignment.empty() ? "similarity" : alignment.c_str();

  ShapeSet set;
  if (!load_shape_list("quality", args.shapes, &set)) return kExitDataError;
  {
    ssm_tools::PathUses paths;
    for (const std::string& shape : set.paths) paths.input("a shape of --shapes:", shape);
    paths.output("--report", args.report);
    paths.output("--plot", args.plot);
    if (!ssm_tools::paths_are_distinct("ssmkit quality", paths)) return kExitUsage;
  }
  if (set.shapes[0].cols() != static_cast<Eigen::Index>(model.point_count)) {
    std::fprintf(stderr, "ssmkit quality: the shapes have %td points, the model %u\n",
                 set.shapes[0].cols(), model.point_count);
    return kExitDataError;
  }
  ssm::model::QualityReport report;
  if (ssm::model::evaluate_model_quality(model, set.shapes, args.options, &report, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit quality: %s\n", diag.message());
    return kExitDataError;
  }

  const std::string json = report_json(args, report, alignment_name);
  // The plot and the report as one set (tools/common/output_set.h), the report last with the
  // plot's size and CRC-32C in "outputs".
  ssm_tools::OutputSet outputs;
  if (args.plot != nullptr) {
    std::vector<PlotPanel> panels(3);
    panels[0].title = "Compactness";
    panels[0].x_label = "number of modes";
    panels[0].y_label = "cumulative variance (%)";
    panels[0].legend_bottom = true;
    PlotSeries compact;
    compact.label = "variance kept";
    compact.rgb[0] = 0.15, compact.rgb[1] = 0.35, compact.rgb[2] = 0.7;
    for (size_t k = 0; k < report.compactness.size(); ++k) {
      compact.x.push_back(static_cast<double>(k + 1));
      compact.y.push_back(100 * report.compactness[k]);
    }
    panels[0].series.push_back(compact);
    const char* titles[2] = {"Generalization (leave-one-out)", "Specificity"};
    for (int which = 0; which < 2; ++which) {
      PlotPanel& panel = panels[which + 1];
      const auto& curve = which == 0 ? report.generalization : report.specificity;
      panel.title = titles[which];
      panel.x_label = "number of modes";
      panel.y_label = "mean distance (mm), +-1 SD";
      panel.series.push_back(series("point-to-point", 0.8, 0.35, 0.1, curve, false));
      if (report.has_surface_distances) {
        panel.series.push_back(series("surface (ASD)", 0.1, 0.55, 0.3, curve, true));
      }
    }
    const std::string caption =
        std::string(args.model) + ": " + std::to_string(report.shape_count) + " shapes, " +
        std::to_string(report.point_count) + " points, " + alignment_name +
        " alignment; specificity from " + std::to_string(args.options.specificity_samples) +
        " samples per mode count (seed " + std::to_string(args.options.seed) + ")";
    std::string png;
    if (!render_line_plot_png("quality", args.plot, panels, caption, &png)) return kExitDataError;
    outputs.add("--plot", args.plot, std::move(png));
  }
  if (args.report != nullptr) {
    std::string file = json;
    file.insert(file.rfind('}'), ", \"outputs\": " + outputs.outputs_json());
    outputs.report("--report", args.report, std::move(file));
  }
  std::string set_error;
  if (!outputs.write(&set_error)) {
    std::fprintf(stderr, "ssmkit quality: %s\n", set_error.c_str());
    return kExitDataError;
  }
  if (args.json) {
    std::fputs(json.c_str(), stdout);
  } else {
    print_text(report);
  }
  return kExitOk;
}

}  // namespace ssmkit
