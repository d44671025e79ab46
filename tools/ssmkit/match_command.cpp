// ssmkit match: correspondence by variational surface matching (thesis Ch. 3). The landmarks'
// cell complex K^1 is embedded in the reference and the target, refined level by level
// (match/multilevel.h: a centre per polygonal cell, then 1:4 by geodesic midpoints) and, on
// every level, the target's new vertices are moved to minimise the stretching functional F_h
// (the reference and the landmarks stay fixed). The finest complex and both sides' vertices then
// go through the decomposition and per-cell parameterization of `ssmkit correspond` (Sec. 2.6),
// so the output is the same: the target resampled with the reference's cut topology, ready for
// `ssmkit build`. One line per level on stderr.
#include <cstdio>
#include <string>
#include <vector>

#include "../common/output_paths.h"
#include "../common/output_set.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "common/json_text.h"
#include "core/diagnostics.h"
#include "correspond/correspond_population.h"
#include "correspond/correspondence_truth.h"
#include "correspond_inputs.h"
#include "cranio_model/default_model.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/shortest_path.h"
#include "match/multilevel.h"
#include "mesh/mesh_io.h"
#include "population/population_files.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit match --complex K.json --reference R.ply [--reference-landmarks R.json]\n"
      "         --target T.ply [--target-landmarks T.json] --out T_corresponded.ply\n"
      "         [--reference-out R_cut.ply] [--levels N] [--lambda-length X] [--lambda-area Y]\n"
      "         [--max-sweeps N] [--relative-change X] [--h-min X] [--truth] [--report R.json]\n"
      "         [--slide-boundary]\n"
      "\n"
      "Embeds the cell complex K (docs/cell-complex.md) in both meshes at their landmarks,\n"
      "refines it level by level and moves the target's new vertices to minimise geometric\n"
      "stretching (docs/variational-matching.md); then cuts both meshes along the finest\n"
      "complex and resamples the target with the reference's cut topology, like\n"
      "`ssmkit correspond`. Landmark files default to <mesh stem>.landmarks.json.\n"
      "  --levels N           levels K^1 .. K^N (default 2; 1: the landmarks' complex only)\n"
      "  --lambda-length X    weight of the length term (default 1)\n"
      "  --lambda-area Y      weight of the area term (default 1)\n"
      "  --max-sweeps N       Gauss-Seidel sweeps per level at most (default 20)\n"
      "  --relative-change X  a level has converged when a sweep lowers F_h by less than this\n"
      "                       fraction (default 1e-4)\n"
      "  --h-min X            line-search resolution relative to sqrt(area) (default 1e-5)\n"
      "  --slide-boundary     the target's new vertices on the mesh boundary slide along it\n"
      "                       (otherwise they stay where the refinement put them)\n"
      "  --reference-out F    the reference's cut mesh (the topology of the output)\n"
      "  --truth              score against <stem>.truth.ply of both meshes (the ground-truth\n"
      "                       correspondence, e.g. from `ssmkit population`) on stdout\n"
      "  --report R.json      per level: F_h, sweeps, moves, seconds, why it stopped (and the\n"
      "                       error with --truth); written with the outputs\n");
}

struct Side {
  std::string mesh_path, landmarks_path;
  ssm::TriangleMesh mesh, truth;
  std::vector<ssm::geodesic::SurfacePoint> points;
  ssm::geodesic::GeodesicMesh geo;
  ssm::geodesic::ShortestPath paths;
};

bool load(const ssm::correspond::CellComplex& complex, bool with_truth, Side* side) {
  ssm::Diagnostics diag;
  if (ssm::read_mesh(side->mesh_path.c_str(), &side->mesh, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit match: %s: %s\n", side->mesh_path.c_str(), diag.message());
    return false;
  }
  std::vector<ssm::cranio::Landmark> landmarks;
  if (ssm::cranio::read_landmarks_json(side->landmarks_path.c_str(), &landmarks, diag) !=
          ssm::Status::kOk ||
      ssm::cranio_model::complex_landmark_points(complex, landmarks, side->mesh, &side->points,
                                                 diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit match: %s: %s\n", side->landmarks_path.c_str(), diag.message());
    return false;
  }
  if (with_truth) {
    const std::string truth_path = sibling_path(side->mesh_path, ".truth.ply");
    if (ssm::read_mesh(truth_path.c_str(), &side->truth, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit match: --truth: %s: %s\n", truth_path.c_str(), diag.message());
      return false;
    }
  }
  if (side->geo.build(side->mesh.view(), diag) != ssm::Status::kOk ||
      side->paths.create(side->geo, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit match: %s: %s\n", side->mesh_path.c_str(), diag.message());
    return false;
  }
  return true;
}

// Phi_h of one level extended to the surfaces (Sec. 2.6) and scored against the ground truth.
bool score_level(const Side (&sides)[2], const ssm::correspond::CellComplex& k,
                 const std::vector<ssm::geodesic::SurfacePoint> (&points)[2],
                 ssm::correspond::CorrespondenceError* error, std::string* message) {
  ssm::Diagnostics diag;
  const ssm::TriangleMesh* meshes[2] = {&sides[0].mesh, &sides[1].mesh};
  ssm::correspond::PopulationCorrespondenceOptions options;
  ssm::correspond::PopulationCorrespondence corr;
  size_t failed = 0;
  if (ssm::correspond::correspond_population(meshes, points, k, options, &corr, diag, &failed) !=
      ssm::Status::kOk) {
    *message = sides[failed].mesh_path + ": " + diag.message();
    return false;
  }
  const ssm::correspond::TruthMesh reference{&sides[0].mesh, &sides[0].truth};
  const ssm::correspond::TruthMesh target{&sides[1].mesh, &sides[1].truth};
  if (ssm::correspond::correspondence_error(reference, target, corr.reference_mesh().positions,
                                            corr.resampled[1], corr.parameterized[0].vertex_patch,
                                            k.cells.size(), error, diag) != ssm::Status::kOk) {
    *message = std::string("--truth: ") + diag.message();
    return false;
  }
  return true;
}

const char* stop_reason(const ssm::match::MinimiseReport& r) {
  if (!r.converged) return "max_sweeps";
  return r.final < 1e-30 ? "zero" : "relative_change";
}

std::string error_json(const ssm::correspond::CorrespondenceError& e) {
  using ssmtools::json_number;
  return "{\"mean\": " + json_number(e.mean) + ", \"median\": " + json_number(e.median) +
         ", \"rms\": " + json_number(e.rms) + ", \"max\": " + json_number(e.max) + "}";
}

}  // namespace

int match_command(int argc, char** argv) {
  const char* complex_path = nullptr;
  std::string reference_path, reference_landmarks, target_path, target_landmarks;
  const char* out_path = nullptr;
  const char* reference_out = nullptr;
  const char* report_path = nullptr;
  unsigned levels = 2, max_sweeps = 20;
  bool with_truth = false, slide_boundary = false;
  double lambda_length = 1.0, lambda_area = 1.0, relative_change = 1e-4, h_min = 1e-5;
  ssmtools::ArgumentParser parser;
  parser.value("--complex", &complex_path);
  parser.value("--reference", &reference_path);
  parser.value("--reference-landmarks", &reference_landmarks);
  parser.value("--target", &target_path);
  parser.value("--target-landmarks", &target_landmarks);
  parser.value("--out", &out_path);
  parser.value("--reference-out", &reference_out);
  parser.whole("--levels", 1, 6, &levels);
  parser.whole("--max-sweeps", 1, 100000, &max_sweeps);
  parser.number("--lambda-length", 0.0, 1e6, &lambda_length);
  parser.number("--lambda-area", 0.0, 1e6, &lambda_area);
  parser.number("--relative-change", 0.0, 1.0, &relative_change);
  parser.number("--h-min", 1e-14, 1.0, &h_min);
  parser.flag("--truth", &with_truth);
  parser.value("--report", &report_path);
  parser.flag("--slide-boundary", &slide_boundary);
  std::string parse_error;
  switch (parser.parse(argc, argv, &parse_error)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError:
      std::fprintf(stderr, "ssmkit match: %s\n", parse_error.c_str());
      return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (complex_path == nullptr || reference_path.empty() || target_path.empty() ||
      out_path == nullptr) {
    usage(stderr);
    return kExitUsage;
  }
  if (!(lambda_length + lambda_area > 0.0)) {
    std::fprintf(stderr, "ssmkit match: --lambda-length and --lambda-area are both 0\n");
    return kExitUsage;
  }
  Side sides[2];
  sides[0].mesh_path = reference_path;
  sides[0].landmarks_path = reference_landmarks.empty()
                                ? sibling_path(reference_path, ".landmarks.json")
                                : reference_landmarks;
  sides[1].mesh_path = target_path;
  sides[1].landmarks_path =
      target_landmarks.empty() ? sibling_path(target_path, ".landmarks.json") : target_landmarks;
  {
    ssm_tools::PathUses paths;
    paths.input("--complex", complex_path);
    paths.input("--reference", sides[0].mesh_path);
    paths.input("the reference's landmarks", sides[0].landmarks_path);
    paths.input("--target", sides[1].mesh_path);
    paths.input("the target's landmarks", sides[1].landmarks_path);
    paths.output("--out", out_path);
    paths.output("--reference-out", reference_out);
    paths.output("--report", report_path);
    if (!ssm_tools::paths_are_distinct("ssmkit match", paths)) return kExitUsage;
  }
  ssm::Diagnostics diag;
  ssm::correspond::CellComplex complex;
  if (ssm::correspond::read_complex_json(complex_path, &complex, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit match: %s: %s\n", complex_path, diag.message());
    return kExitDataError;
  }
  for (Side& side : sides) {
    if (!load(complex, with_truth, &side)) return kExitDataError;
  }

  // The matching: reference fixed on every level, the target's landmarks (K^1) fixed.
  ssm::match::MultilevelOptions options;
  options.levels = static_cast<int>(levels);
  options.fixed_side = 0;
  options.progress = stderr;
  options.minimise.weights = {lambda_length, lambda_area};
  options.minimise.sigma = ssm::match::AreaSigma::kFlat;
  options.minimise.max_sweeps = static_cast<int>(max_sweeps);
  options.minimise.relative_change = relative_change;
  options.minimise.h_min = h_min;
  options.minimise.slide_boundary = slide_boundary;
  ssm::match::MultilevelResult result;
  for (int s = 0; s < 2; ++s) {
    result.sides[s].mesh = &sides[s].geo;
    result.sides[s].paths = &sides[s].paths;
  }
  // With --truth and --report, every level but the last (scored below) is scored as it ends.
  std::vector<ssm::correspond::CorrespondenceError> level_errors;
  if (with_truth && report_path != nullptr) {
    options.after_level = [&](int level, const ssm::correspond::CellComplex& k,
                              const ssm::match::MultilevelSide(&level_sides)[2],
                              ssm::Diagnostics& d) {
      if (level == static_cast<int>(levels)) return ssm::Status::kOk;
      const std::vector<ssm::geodesic::SurfacePoint> pts[2] = {level_sides[0].embedded.points,
                                                               level_sides[1].embedded.points};
      ssm::correspond::CorrespondenceError error;
      std::string message;
      if (!score_level(sides, k, pts, &error, &message)) {
        return d.fail(ssm::Status::kInvalidArgument, "level %d: %s", level, message.c_str());
      }
      std::fprintf(stderr, "match: level %d: correspondence error mean %.3f mm, max %.3f mm\n",
                   level, error.mean, error.max);
      level_errors.push_back(error);
      return ssm::Status::kOk;
    };
  }
  const std::vector<ssm::geodesic::SurfacePoint> start[2] = {sides[0].points, sides[1].points};
  const std::vector<uint8_t> fixed[2] = {{}, std::vector<uint8_t>(complex.vertices.size(), 1)};
  if (ssm::match::minimise_multilevel(complex, start, fixed, options, &result, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit match: %s / %s: %s\n", reference_path.c_str(), target_path.c_str(),
                 diag.message());
    return kExitDataError;
  }

  // The finest complex through the decomposition and parameterization of Sec. 2.6.
  const ssm::correspond::CellComplex& finest = *result.complexes.back();
  const ssm::TriangleMesh* meshes[2] = {&sides[0].mesh, &sides[1].mesh};
  const std::vector<ssm::geodesic::SurfacePoint> points[2] = {result.sides[0].embedded.points,
                                                              result.sides[1].embedded.points};
  ssm::correspond::PopulationCorrespondenceOptions correspond_options;
  ssm::correspond::PopulationCorrespondence corr;
  size_t failed = 0;
  if (ssm::correspond::correspond_population(meshes, points, finest, correspond_options, &corr,
                                             diag, &failed) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit match: %s: %s\n", sides[failed].mesh_path.c_str(), diag.message());
    return kExitDataError;
  }
  std::fprintf(stderr, "match: %zu cells, the reference cut into %zu vertices\n",
               finest.cells.size(), corr.reference_mesh().vertex_count());

  ssm_tools::OutputSet set;
  const ssm::TriangleMesh& reference_cut = corr.reference_mesh();
  ssm::TriangleMesh out;
  out.positions = corr.resampled[1];
  out.triangles = reference_cut.triangles;
  std::string bytes;
  if (ssm::encode_mesh(out_path, out, &bytes, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit match: writing %s: %s\n", out_path, diag.message());
    return kExitDataError;
  }
  set.add("--out", out_path, std::move(bytes));
  if (reference_out != nullptr) {
    std::string ref_bytes;
    if (ssm::encode_mesh(reference_out, reference_cut, &ref_bytes, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit match: writing %s: %s\n", reference_out, diag.message());
      return kExitDataError;
    }
    set.add("--reference-out", reference_out, std::move(ref_bytes));
  }
  ssm::correspond::CorrespondenceError final_error;
  if (with_truth) {
    const ssm::correspond::TruthMesh reference{&sides[0].mesh, &sides[0].truth};
    const ssm::correspond::TruthMesh target{&sides[1].mesh, &sides[1].truth};
    if (ssm::correspond::correspondence_error(reference, target, reference_cut.positions,
                                              corr.resampled[1], corr.parameterized[0].vertex_patch,
                                              finest.cells.size(), &final_error,
                                              diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit match: --truth: %s\n", diag.message());
      return kExitDataError;
    }
    level_errors.push_back(final_error);
  }
  if (report_path != nullptr) {
    using ssmtools::json_number;
    using ssmtools::json_string;
    std::string json = "{\n  \"reference\": " + json_string(reference_path.c_str()) +
                       ",\n  \"target\": " + json_string(target_path.c_str()) +
                       ",\n  \"complex\": " + json_string(complex_path) +
                       ",\n  \"lambda_length\": " + json_number(lambda_length) +
                       ",\n  \"lambda_area\": " + json_number(lambda_area) +
                       ",\n  \"max_sweeps\": " + std::to_string(max_sweeps) +
                       ",\n  \"relative_change\": " + json_number(relative_change) +
                       ",\n  \"h_min\": " + json_number(h_min) +
                       ",\n  \"slide_boundary\": " + (slide_boundary ? "true" : "false") +
                       ",\n  \"levels\": [";
    for (size_t l = 0; l < result.levels.size(); ++l) {
      const ssm::match::LevelReport& r = result.levels[l];
      json += std::string(l ? ",\n" : "\n") + "    {\"level\": " + std::to_string(l + 1) +
              ", \"vertices\": " + std::to_string(r.vertices) +
              ", \"edges\": " + std::to_string(r.edges) +
              ", \"cells\": " + std::to_string(r.cells) +
              ", \"F_prolonged\": " + json_number(r.prolonged) +
              ", \"F_initial\": " + json_number(r.minimise.initial) +
              ", \"F_final\": " + json_number(r.minimise.final) +
              ", \"sweeps\": " + std::to_string(r.minimise.sweeps) +
              ", \"moves\": " + std::to_string(r.minimise.moves) +
              ", \"seconds\": " + json_number(r.seconds) +
              ", \"converged\": " + (r.minimise.converged ? "true" : "false") +
              ", \"stop\": " + json_string(stop_reason(r.minimise));
      if (l < level_errors.size()) json += ", \"error_mm\": " + error_json(level_errors[l]);
      json += "}";
    }
    json += "\n  ],\n  \"outputs\": " + set.outputs_json() + "\n}\n";
    set.report("--report", report_path, std::move(json));
  }
  std::string set_error;
  if (!set.write(&set_error)) {
    std::fprintf(stderr, "ssmkit match: %s\n", set_error.c_str());
    return kExitDataError;
  }
  if (with_truth) {
    std::printf("%s: correspondence error mean %.3f mm (%.4f of the size), max %.3f mm\n",
                target_path.c_str(), final_error.mean, final_error.mean / final_error.size,
                final_error.max);
  }
  return kExitOk;
}

}  // namespace ssmkit
