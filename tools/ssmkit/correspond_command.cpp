// ssmkit correspond: correspondence by consistent decomposition and mean-value parameterization
// (thesis Sec. 2.6). One target (--target/--out) or a batch (--targets LIST --out-dir DIR, run in
// parallel); every target is resampled with the reference's cut topology, ready for
// `ssmkit build`. With --truth, each mesh's <stem>.truth.ply (the ground-truth correspondence,
// e.g. from `ssmkit population`) scores the result per cell.
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <vector>

#include "../common/output_paths.h"
#include "../common/output_set.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "core/diagnostics.h"
#include "core/file_io.h"
#include "correspond/correspond_population.h"
#include "correspond/correspondence_truth.h"
#include "correspond_inputs.h"
#include "cranio_model/default_model.h"
#include "population/population_files.h"
#include "json_text.h"
#include "mesh/mesh_io.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit correspond --complex K.json --reference R.ply [--reference-landmarks R.json]\n"
      "         (--target T.ply [--target-landmarks T.json] --out T_corresponded.ply\n"
      "          | --targets LIST --out-dir DIR)\n"
      "         [--reference-out R_cut.ply] [--report r.json] [--truth] [--threads N]\n"
      "\n"
      "Cuts every mesh along shortest geodesics between its landmarks into the cells of the\n"
      "complex K (docs/cell-complex.md), maps each cell onto a common convex base domain with\n"
      "mean-value coordinates, and resamples each target with the reference's topology (the\n"
      "reference as cut). Landmark files default to <mesh stem>.landmarks.json.\n"
      "  --targets LIST     one target mesh per line ('#' comments; relative to the list);\n"
      "                     DIR/<stem>.ply per target, plus DIR/reference.ply and a list\n"
      "                     DIR/shapes.txt for `ssmkit build`\n"
      "  --reference-out F  the reference's cut mesh (the topology of every output)\n"
      "  --report F         JSON: cells, timings, distortion per cell, and with --truth the\n"
      "                     correspondence error per cell (mm and fraction of the size)\n"
      "  --truth            score against <stem>.truth.ply of every mesh\n");
}

struct Input {
  std::string mesh_path, landmarks_path;
  ssm::TriangleMesh mesh;
  ssm::TriangleMesh truth;
  std::vector<ssm::geodesic::SurfacePoint> points;
};

bool load_input(const ssm::correspond::CellComplex& complex, bool with_truth, Input* in) {
  ssm::Diagnostics diag;
  if (ssm::read_mesh(in->mesh_path.c_str(), &in->mesh, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit correspond: %s: %s\n", in->mesh_path.c_str(), diag.message());
    return false;
  }
  std::vector<ssm::cranio::Landmark> landmarks;
  if (ssm::cranio::read_landmarks_json(in->landmarks_path.c_str(), &landmarks, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit correspond: %s: %s\n", in->landmarks_path.c_str(), diag.message());
    return false;
  }
  if (ssm::cranio_model::complex_landmark_points(complex, landmarks, in->mesh, &in->points, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit correspond: %s: %s\n", in->landmarks_path.c_str(), diag.message());
    return false;
  }
  if (with_truth) {
    const std::string truth_path = sibling_path(in->mesh_path, ".truth.ply");
    if (ssm::read_mesh(truth_path.c_str(), &in->truth, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit correspond: --truth: %s: %s\n", truth_path.c_str(),
                   diag.message());
      return false;
    }
  }
  return true;
}

bool read_target_list(const char* list_path, std::vector<std::string>* out) {
  std::string text;
  ssm::Diagnostics diag;
  if (ssm::read_whole_file(list_path, &text, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit correspond: --targets %s\n", diag.message());
    return false;
  }
  std::istringstream file(text);
  std::string base = list_path;
  const size_t slash = base.find_last_of('/');
  base = slash == std::string::npos ? std::string() : base.substr(0, slash + 1);
  std::string line;
  while (std::getline(file, line)) {
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos) continue;
    const size_t last = line.find_last_not_of(" \t\r");
    std::string path = line.substr(first, last - first + 1);
    if (path[0] != '/') path = base + path;
    out->push_back(path);
  }
  if (out->empty()) {
    std::fprintf(stderr, "ssmkit correspond: --targets %s names no mesh\n", list_path);
    return false;
  }
  return true;
}

std::string stem_of(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  const size_t dot = name.find_last_of('.');
  return dot == std::string::npos ? name : name.substr(0, dot);
}

std::string number_list(const std::vector<double>& values) {
  std::string out = "[";
  for (size_t i = 0; i < values.size(); ++i) out += (i ? ", " : "") + json_number(values[i]);
  return out + "]";
}

}  // namespace

int correspond_command(int argc, char** argv) {
  const char* complex_path = nullptr;
  std::string reference_path, reference_landmarks, target_path, target_landmarks;
  const char* out_path = nullptr;
  const char* targets_list = nullptr;
  const char* out_dir = nullptr;
  const char* reference_out = nullptr;
  const char* report_path = nullptr;
  bool with_truth = false;
  unsigned threads = 0;
  ssmtools::ArgumentParser parser;
  parser.value("--complex", &complex_path);
  parser.value("--reference", &reference_path);
  parser.value("--reference-landmarks", &reference_landmarks);
  parser.value("--target", &target_path);
  parser.value("--target-landmarks", &target_landmarks);
  parser.value("--out", &out_path);
  parser.value("--targets", &targets_list);
  parser.value("--out-dir", &out_dir);
  parser.value("--reference-out", &reference_out);
  parser.value("--report", &report_path);
  parser.flag("--truth", &with_truth);
  parser.whole("--threads", 1, 64, &threads);
  std::string parse_error;
  switch (parser.parse(argc, argv, &parse_error)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError:
      std::fprintf(stderr, "ssmkit correspond: %s\n", parse_error.c_str());
      return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  const bool single = !target_path.empty();
  const bool batch = targets_list != nullptr;
  if (complex_path == nullptr || reference_path.empty() || single == batch ||
      (single && out_path == nullptr) || (batch && out_dir == nullptr)) {
    usage(stderr);
    return kExitUsage;
  }
  ssm::Diagnostics diag;
  ssm::correspond::CellComplex complex;
  if (ssm::correspond::read_complex_json(complex_path, &complex, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit correspond: %s: %s\n", complex_path, diag.message());
    return kExitDataError;
  }

  std::vector<Input> inputs(1);
  inputs[0].mesh_path = reference_path;
  inputs[0].landmarks_path = reference_landmarks.empty()
                                 ? sibling_path(reference_path, ".landmarks.json")
                                 : reference_landmarks;
  if (single) {
    inputs.emplace_back();
    inputs[1].mesh_path = target_path;
    inputs[1].landmarks_path =
        target_landmarks.empty() ? sibling_path(target_path, ".landmarks.json") : target_landmarks;
  } else {
    std::vector<std::string> targets;
    if (!read_target_list(targets_list, &targets)) return kExitDataError;
    for (const std::string& path : targets) {
      inputs.emplace_back();
      inputs.back().mesh_path = path;
      inputs.back().landmarks_path = sibling_path(path, ".landmarks.json");
    }
  }
  {
    ssm_tools::PathUses paths;
    paths.input("--complex", complex_path);
    paths.input("--targets", targets_list);
    for (size_t i = 0; i < inputs.size(); ++i) {
      const char* mesh = i == 0 ? "--reference" : single ? "--target" : "a target of --targets:";
      const char* landmarks = i == 0 ? "the reference's landmarks" : "a target's landmarks";
      paths.input(mesh, inputs[i].mesh_path);
      paths.input(landmarks, inputs[i].landmarks_path);
    }
    paths.output("--out", out_path);
    if (batch) {
      const std::string dir = std::string(out_dir) + "/";
      paths.output("--out-dir (reference.ply)", dir + "reference.ply");
      paths.output("--out-dir (shapes.txt)", dir + "shapes.txt");
      for (size_t i = 1; i < inputs.size(); ++i) {
        paths.output("--out-dir (a corresponded target)",
                     dir + stem_of(inputs[i].mesh_path) + ".ply");
      }
    }
    paths.output("--reference-out", reference_out);
    paths.output("--report", report_path);
    if (!ssm_tools::paths_are_distinct("ssmkit correspond", paths)) return kExitUsage;
  }
  for (Input& in : inputs) {
    if (!load_input(complex, with_truth, &in)) return kExitDataError;
  }
  std::vector<const ssm::TriangleMesh*> meshes;
  std::vector<std::vector<ssm::geodesic::SurfacePoint>> points;
  for (const Input& in : inputs) {
    meshes.push_back(&in.mesh);
    points.push_back(in.points);
  }
  ssm::correspond::PopulationCorrespondenceOptions options;
  options.threads = threads;
  ssm::correspond::PopulationCorrespondence result;
  size_t failed = 0;
  if (ssm::correspond::correspond_population(meshes, points, complex, options, &result, diag,
                                             &failed) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit correspond: %s: %s\n", inputs[failed].mesh_path.c_str(),
                 diag.message());
    return kExitDataError;
  }

  // Outputs: each target with the reference's cut topology.
  const ssm::TriangleMesh& reference_cut = result.reference_mesh();
  // All outputs are written as one set at the end (tools/common/output_set.h): the report last,
  // with the others' sizes and CRC-32C; nothing is replaced when any of them fails.
  ssm_tools::OutputSet set;
  auto write_resampled = [&](size_t i, const std::string& path) {
    ssm::TriangleMesh out;
    out.positions = result.resampled[i];
    out.triangles = reference_cut.triangles;
    std::string bytes;
    if (ssm::encode_mesh(path.c_str(), out, &bytes, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit correspond: writing %s: %s\n", path.c_str(), diag.message());
      return false;
    }
    set.add(single ? "--out" : "--out-dir", path, std::move(bytes));
    return true;
  };
  std::vector<std::string> written;
  if (single) {
    if (!write_resampled(1, out_path)) return kExitDataError;
    written.push_back(out_path);
  } else {
    if (::mkdir(out_dir, 0777) != 0 && errno != EEXIST) {
      std::fprintf(stderr, "ssmkit correspond: cannot create --out-dir %s\n", out_dir);
      return kExitDataError;
    }
    std::string list;
    const std::string dir = std::string(out_dir) + "/";
    if (!write_resampled(0, dir + "reference.ply")) return kExitDataError;
    list += "reference.ply\n";
    for (size_t i = 1; i < inputs.size(); ++i) {
      const std::string name = stem_of(inputs[i].mesh_path) + ".ply";
      if (!write_resampled(i, dir + name)) return kExitDataError;
      written.push_back(dir + name);
      list += name + "\n";
    }
    set.add("--out-dir", dir + "shapes.txt", list);
  }
  if (reference_out != nullptr) {
    std::string bytes;
    if (ssm::encode_mesh(reference_out, reference_cut, &bytes, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit correspond: writing %s: %s\n", reference_out, diag.message());
      return kExitDataError;
    }
    set.add("--reference-out", reference_out, std::move(bytes));
  }

  // Report: cells, distortion, timings and (with --truth) the error against the ground truth.
  const size_t cells = complex.cells.size();
  std::string json =
      "{\n  \"version\": " + json_string(SSM_VERSION_STRING_FROM_BUILD) +
      ",\n  \"complex\": " + json_string(complex_path) +
      ",\n  \"reference\": " + json_string(reference_path.c_str()) +
      ",\n  \"reference_cut_vertices\": " + std::to_string(reference_cut.vertex_count()) +
      ",\n  \"cells\": [";
  for (size_t c = 0; c < cells; ++c) {
    json += std::string(c ? ", " : "") + json_string(complex.cells[c].name.c_str());
  }
  json += "],\n  \"base_domains\": [";
  for (size_t c = 0; c < cells; ++c) {
    json += std::string(c ? ", " : "") + number_list(result.domains.corner_fraction[c]);
  }
  json += "],\n  \"seconds\": {\"decompose\": " + json_number(result.seconds_decompose) +
          ", \"parameterize\": " + json_number(result.seconds_parameterize) +
          ", \"map\": " + json_number(result.seconds_map) + "},\n  \"meshes\": [";
  double error_sum = 0;
  for (size_t i = 0; i < inputs.size(); ++i) {
    const ssm::correspond::ParameterizedMesh& pm = result.parameterized[i];
    json += std::string(i ? ",\n" : "\n") +
            "    {\"mesh\": " + json_string(inputs[i].mesh_path.c_str()) +
            ", \"role\": " + json_string(i == 0 ? "reference" : "target") +
            ", \"cut_vertices\": " + std::to_string(result.decompositions[i].mesh.vertex_count()) +
            ", \"area_distortion_mean\": [";
    for (size_t c = 0; c < cells; ++c) {
      json += std::string(c ? ", " : "") + json_number(pm.patches[c].distortion.area_log_mean_abs);
    }
    json += "], \"angle_distortion_mean\": [";
    for (size_t c = 0; c < cells; ++c) {
      json += std::string(c ? ", " : "") + json_number(pm.patches[c].distortion.conformal_mean);
    }
    json += "]";
    if (with_truth && i > 0) {
      ssm::correspond::CorrespondenceError error;
      const ssm::correspond::TruthMesh reference{&inputs[0].mesh, &inputs[0].truth};
      const ssm::correspond::TruthMesh target{&inputs[i].mesh, &inputs[i].truth};
      if (ssm::correspond::correspondence_error(
              reference, target, reference_cut.positions, result.resampled[i],
              result.parameterized[0].vertex_patch, cells, &error, diag) != ssm::Status::kOk) {
        std::fprintf(stderr, "ssmkit correspond: --truth: %s: %s\n", inputs[i].mesh_path.c_str(),
                     diag.message());
        return kExitDataError;
      }
      error_sum += error.mean;
      json += ", \"error_mm\": {\"mean\": " + json_number(error.mean) +
              ", \"median\": " + json_number(error.median) +
              ", \"rms\": " + json_number(error.rms) + ", \"max\": " + json_number(error.max) +
              ", \"mean_fraction_of_size\": " + json_number(error.mean / error.size) +
              ", \"cell_mean\": " + number_list(error.cell_mean) +
              ", \"cell_max\": " + number_list(error.cell_max) + "}";
      std::printf("%s: correspondence error mean %.3f mm (%.4f of the size), max %.3f mm\n",
                  inputs[i].mesh_path.c_str(), error.mean, error.mean / error.size, error.max);
    }
    json += "}";
  }
  json += "\n  ]";
  if (with_truth && inputs.size() > 1) {
    json += ",\n  \"mean_error_mm\": " +
            json_number(error_sum / static_cast<double>(inputs.size() - 1));
  }
  json += ",\n  \"outputs\": " + set.outputs_json() + "\n}\n";
  if (report_path != nullptr) set.report("--report", report_path, std::move(json));
  std::string set_error;
  if (!set.write(&set_error)) {
    std::fprintf(stderr, "ssmkit correspond: %s\n", set_error.c_str());
    return kExitDataError;
  }
  std::printf(
      "corresponded %zu target(s) to %s (%zu vertices, %zu cells): decompose %.2f s, "
      "parameterize %.2f s, map %.2f s\n",
      inputs.size() - 1, reference_path.c_str(), reference_cut.vertex_count(), cells,
      result.seconds_decompose, result.seconds_parameterize, result.seconds_map);
  return kExitOk;
}

}  // namespace ssmkit
