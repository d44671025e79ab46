// ssmkit build-default-model: the shipped infant neurocranium model, built by
// cranio_model::build_default_model (the pipeline and its recipe live there); this command
// reads the options, writes the model, the corresponded shapes and the report.
#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <sys/stat.h>

#include <Eigen/Core>

#include "../common/output_paths.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "core/diagnostics.h"
#include "core/file_io.h"
#include "cranio_model/default_model.h"
#include "json_text.h"
#include "mesh/mesh_io.h"
#include "model/model_file.h"
#include "model/model_quality.h"
#include "template_outputs.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  const ssm::cranio_model::DefaultModelRecipe r;
  std::fprintf(
      out,
      "usage: ssmkit build-default-model --out FILE [--complex K.json] [--count N] [--seed S]\n"
      "                                  [--variance F] [--threads T] [--shapes-dir DIR]\n"
      "                                  [--quality] [--report R.json]\n"
      "\n"
      "Builds the default infant neurocranium model from a generated healthy population\n"
      "(synthetic, see docs/cranio-population.md) by the real pipeline: landmarks, consistent\n"
      "decomposition along geodesic cuts, mean-value correspondence, similarity GPA, PCA.\n"
      "With the defaults it reproduces the shipped data/models/%s bit for bit.\n"
      "  --out FILE        the model to write\n"
      "  --complex K       the cell complex (default: the shipped %s, found on the data\n"
      "                    search path: $SSM_MODEL_PATH, then <program>/../share/ssmkit)\n"
      "  --count N         healthy instances (default %u, at least 10)\n"
      "  --seed S          population seed (default %" PRIu64
      ")\n"
      "  --variance F      keep the modes explaining this fraction (default %.2f)\n"
      "  --shapes-dir DIR  also write the corresponded shapes and DIR/shapes.txt\n"
      "  --quality         compactness and leave-one-out generalization (slow: n rebuilds)\n"
      "  --report F        JSON report\n",
      ssmtools::kDefaultModelFile, ssmtools::kDefaultComplexFile, r.count, r.seed, r.variance);
}

bool parse_unsigned(const char* text, uint64_t low, uint64_t high, uint64_t* out) {
  return ssmtools::parse_decimal_uint(text, low, high, "", out, nullptr);
}

std::string quality_json(const ssm::model::QualityReport& q) {
  std::string out = "{\"compactness\": [";
  for (size_t k = 0; k < q.compactness.size(); ++k) {
    out += std::string(k ? ", " : "") + json_number(q.compactness[k]);
  }
  out += "], \"generalization\": [";
  for (size_t k = 0; k < q.generalization.size(); ++k) {
    const auto& g = q.generalization[k];
    out += std::string(k ? ", " : "") + "{\"modes\": " + std::to_string(g.modes) +
           ", \"point_mean_mm\": " + json_number(g.point_mean) +
           ", \"point_sd_mm\": " + json_number(g.point_sd) +
           ", \"surface_mean_mm\": " + json_number(g.surface_mean) +
           ", \"surface_sd_mm\": " + json_number(g.surface_sd) + "}";
  }
  return out + "]}";
}

}  // namespace

int build_default_model_command(int argc, char** argv) {
  ssm::cranio_model::DefaultModelRecipe recipe;
  std::string out_path;
  std::string complex_path;
  const char* shapes_dir = nullptr;
  const char* report_path = nullptr;
  bool quality = false;
  unsigned threads = 0;
  ssmtools::ArgumentParser parser;
  parser.value("--out", &out_path);
  parser.value("--complex", &complex_path);
  // Their own messages: the numbers and the range.
  const auto whole = [](const char* text, uint64_t low, uint64_t high, const char* name,
                        const char* range, uint64_t* out, std::string* error) {
    if (parse_unsigned(text, low, high, out)) return true;
    *error = std::string(name) + " '" + text + "' is not " + range;
    return false;
  };
  parser.custom("--count", [&](const char* text, std::string* error) {
    uint64_t number = 0;
    if (!whole(text, 10, 2000, "--count", "10..2000", &number, error)) return false;
    recipe.count = static_cast<uint32_t>(number);
    return true;
  });
  parser.custom("--seed", [&](const char* text, std::string* error) {
    return whole(text, 0, UINT64_MAX, "--seed", "an unsigned integer", &recipe.seed, error);
  });
  parser.number("--variance", 0, 1, &recipe.variance, ssmtools::Interval::kOpenBelow);
  parser.custom("--threads", [&](const char* text, std::string* error) {
    uint64_t number = 0;
    if (!whole(text, 1, 64, "--threads", "1..64", &number, error)) return false;
    threads = static_cast<unsigned>(number);
    return true;
  });
  parser.value("--shapes-dir", &shapes_dir);
  parser.value("--report", &report_path);
  parser.flag("--quality", &quality);
  switch (parser.parse_or_report("ssmkit build-default-model", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (out_path.empty()) {
    std::fprintf(stderr, "ssmkit build-default-model: --out FILE is required\n");
    return kExitUsage;
  }
  if (complex_path.empty()) {
    std::string error;
    complex_path = ssmtools::default_complex_path(&error);
    if (complex_path.empty()) {
      std::fprintf(stderr, "ssmkit build-default-model: %s\n", error.c_str());
      return kExitDataError;
    }
  }

  {
    ssm_tools::PathUses paths;
    paths.input("--complex", complex_path);
    paths.output("--out", out_path);
    paths.output("--report", report_path);
    if (shapes_dir != nullptr) {
      paths.output("--shapes-dir (shapes.txt)", std::string(shapes_dir) + "/shapes.txt");
      for (size_t i = 0; i < recipe.count; ++i) {
        char name[32];
        std::snprintf(name, sizeof name, "/healthy_%04zu.ply", i);
        paths.output("--shapes-dir (a shape)", std::string(shapes_dir) + name);
      }
    }
    if (!ssm_tools::paths_are_distinct("ssmkit build-default-model", paths)) return kExitUsage;
  }
  ssm::Diagnostics diag;
  ssm::correspond::CellComplex complex;
  if (ssm::correspond::read_complex_json(complex_path.c_str(), &complex, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit build-default-model: %s: %s\n", complex_path.c_str(),
                 diag.message());
    return kExitDataError;
  }

  recipe.complex_name = complex_path.substr(complex_path.find_last_of('/') + 1);
  ssm::cranio_model::DefaultModel built;
  if (ssm::cranio_model::build_default_model(complex, recipe, threads, &built, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit build-default-model: %s\n", diag.message());
    return kExitDataError;
  }
  const ssm::model::ModelContents& contents = built.contents;
  const std::vector<Eigen::Matrix3Xd>& shapes = built.shapes;
  const auto m = static_cast<Eigen::Index>(contents.point_count);
  if (ssm::model::write_model_file(out_path, contents, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit build-default-model: %s: %s\n", out_path.c_str(), diag.message());
    return kExitDataError;
  }

  if (shapes_dir != nullptr) {
    if (::mkdir(shapes_dir, 0777) != 0 && errno != EEXIST) {
      std::fprintf(stderr, "ssmkit build-default-model: cannot create %s\n", shapes_dir);
      return kExitDataError;
    }
    std::string list;
    for (size_t i = 0; i < recipe.count; ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "healthy_%04zu.ply", i);
      ssm::TriangleMesh shape;
      for (Eigen::Index j = 0; j < shapes[i].size(); ++j) {
        shape.positions.push_back(static_cast<float>(shapes[i].data()[j]));
      }
      shape.triangles = built.triangles;
      const std::string path = std::string(shapes_dir) + "/" + name;
      if (ssm::write_mesh(path.c_str(), shape, diag) != ssm::Status::kOk) {
        std::fprintf(stderr, "ssmkit build-default-model: %s: %s\n", path.c_str(), diag.message());
        return kExitDataError;
      }
      list += std::string(name) + "\n";
    }
    const std::string list_path = std::string(shapes_dir) + "/shapes.txt";
    if (ssm::write_file_atomically(list_path.c_str(), list, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit build-default-model: %s: %s\n", list_path.c_str(),
                   diag.message());
      return kExitDataError;
    }
  }

  std::string quality_text;
  if (quality) {
    std::vector<std::byte> bytes;
    ssm::model::ModelView view;
    ssm::model::QualityReport q;
    ssm::model::QualityOptions quality_options;
    quality_options.threads = threads;
    quality_options.specificity_samples = 20;
    for (size_t k : {1, 2, 3, 5, 10, 15, 20, 30, 40, 50}) {
      if (k <= contents.mode_count() && k + 2 <= recipe.count)
        quality_options.mode_counts.push_back(k);
    }
    if (ssm::model::read_file_bytes(out_path, &bytes, diag) != ssm::Status::kOk ||
        ssm::model::open_model_view(bytes, &view, diag) != ssm::Status::kOk ||
        ssm::model::evaluate_model_quality(view, shapes, quality_options, &q, diag) !=
            ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit build-default-model: quality: %s\n", diag.message());
      return kExitDataError;
    }
    quality_text = quality_json(q);
    if (!q.generalization.empty()) {
      const auto& g = q.generalization.back();
      std::printf(
          "leave-one-out generalization with %zu modes: %.3f +- %.3f mm (points), "
          "%.3f +- %.3f mm (surface)\n",
          g.modes, g.point_mean, g.point_sd, g.surface_mean, g.surface_sd);
    }
  }
  std::printf(
      "wrote %s: %u healthy instances, %td vertices, %u modes (%.1f %% of the variance); "
      "correspondence: decompose %.1f s, parameterize %.1f s, map %.1f s\n",
      out_path.c_str(), recipe.count, m, contents.mode_count(), 100.0 * built.build.variance_kept,
      built.seconds_decompose, built.seconds_parameterize, built.seconds_map);
  if (report_path != nullptr) {
    std::string json = "{\"version\": " + json_string(SSM_VERSION_STRING_FROM_BUILD) +
                       ", \"model\": " + json_string(out_path.c_str()) +
                       ", \"seed\": " + std::to_string(recipe.seed) +
                       ", \"count\": " + std::to_string(recipe.count) +
                       ", \"vertices\": " + std::to_string(m) +
                       ", \"modes\": " + std::to_string(contents.mode_count()) +
                       ", \"variance_kept\": " + json_number(built.build.variance_kept);
    if (!quality_text.empty()) json += ", \"quality\": " + quality_text;
    json += "}\n";
    if (ssm::write_file_atomically(report_path, json, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit build-default-model: %s: %s\n", report_path, diag.message());
      return kExitDataError;
    }
  }
  return kExitOk;
}

}  // namespace ssmkit
