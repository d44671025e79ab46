// ssmkit cut --mesh IN --landmarks L.json --out OUT: a real skull or head surface cut to the
// modelled neurocranium at the half-planes through its landmarks (cranio::cut_to_neurocranium,
// thesis Fig. 6.7 c), with how much of it was kept and what was removed.
#include <cstdio>
#include <string>
#include <vector>

#include "../common/output_paths.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "cranio/cranial_cut.h"
#include "mesh/mesh_io.h"
#include "population/population_files.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(out,
               "usage: ssmkit cut --mesh IN --landmarks L.json --out OUT\n"
               "\n"
               "Cuts a skull or head surface (.ply .obj .stl .off .vtk .vtp, mm) to the part the\n"
               "cranial model covers: the surface above two half-planes hinged on the line\n"
               "through the porions, one through the nasion and one through the occiput (the\n"
               "model's own cut, thesis Fig. 6.7). The face, skull base, mandible and neck\n"
               "below them are removed; crossing triangles are clipped exactly. L.json: an\n"
               "ssmkit landmarks file (as `ssmkit population` writes) with porion_left,\n"
               "porion_right, nasion and occiput in the mesh's coordinates. Prints the faces\n"
               "and area kept, clipped and removed.\n");
}

}  // namespace

int cut_command(int argc, char** argv) {
  const char* mesh_path = nullptr;
  const char* landmarks_path = nullptr;
  const char* out = nullptr;
  ssmtools::ArgumentParser parser;
  parser.value("--mesh", &mesh_path);
  parser.value("--landmarks", &landmarks_path);
  parser.value("--out", &out);
  switch (parser.parse_or_report("ssmkit cut", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (mesh_path == nullptr || landmarks_path == nullptr || out == nullptr) {
    usage(stderr);
    return kExitUsage;
  }
  {
    ssm_tools::PathUses paths;
    paths.input("--mesh", mesh_path);
    paths.input("--landmarks", landmarks_path);
    paths.output("--out", out);
    if (!ssm_tools::paths_are_distinct("ssmkit cut", paths)) return kExitUsage;
  }
  ssm::Diagnostics diag;
  ssm::TriangleMesh mesh;
  if (ssm::read_mesh(mesh_path, &mesh, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit cut: %s\n", diag.message());
    return kExitDataError;
  }
  std::vector<ssm::cranio::Landmark> landmarks;
  if (ssm::cranio::read_landmarks_json(landmarks_path, &landmarks, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit cut: %s\n", diag.message());
    return kExitDataError;
  }
  ssm::cranio::BaseLandmarks base;
  const char* names[4] = {"porion_left", "porion_right", "nasion", "occiput"};
  ssm::cranio::Vec3* slots[4] = {&base.porion_left, &base.porion_right, &base.nasion,
                                 &base.occiput};
  for (int k = 0; k < 4; ++k) {
    bool found = false;
    for (const auto& landmark : landmarks) {
      if (landmark.name == names[k]) {
        *slots[k] = landmark.position;
        found = true;
      }
    }
    if (!found) {
      std::fprintf(stderr,
                   "ssmkit cut: %s: no landmark '%s' (the cut needs porion_left, "
                   "porion_right, nasion and occiput)\n",
                   landmarks_path, names[k]);
      return kExitDataError;
    }
  }
  ssm::TriangleMesh cap;
  ssm::cranio::CranialCutReport report;
  if (ssm::cranio::cut_to_neurocranium(mesh.view(), base, &cap, &report, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit cut: %s: %s\n", mesh_path, diag.message());
    return kExitDataError;
  }
  if (ssm::write_mesh(out, cap, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit cut: %s\n", diag.message());
    return kExitDataError;
  }
  const double share = report.output_area / report.input_area;
  std::printf("cut            %s: %zu vertices, %zu faces, %.1f %% of the area (wedge %.1f deg)\n",
              out, report.output_vertices, report.output_faces, 100 * share,
              report.wedge_angle_deg);
  std::printf(
      "faces          %zu in: %zu kept, %zu clipped at the base, %zu removed below it "
      "(face, skull base, neck, ...)\n",
      report.input_faces, report.kept_faces, report.clipped_faces, report.removed_faces);
  return kExitOk;
}

}  // namespace ssmkit
