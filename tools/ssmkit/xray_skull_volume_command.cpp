// ssmkit xray skull-volume --mesh SKULL --out CT: the simulated CT volume of a skull surface
// (src/xray_study/skull_volume.h), the input of ssmkit xray drr for the cranial case.
#include <cstdio>
#include <vector>

#include "../common/output_paths.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "image/image.h"
#include "image/volume_io.h"
#include "mesh/mesh_io.h"
#include "xray_study/skull_volume.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit xray skull-volume --mesh SKULL --out CT [--spacing MM]\n"
      "                                [--bone-thickness MM] [--bone-hu HU] [--threads N]\n"
      "\n"
      "A simulated CT volume (Hounsfield units, float; .nrrd .nii .nii.gz .mha) of a skull\n"
      "surface (an open cap or a closed skull, mm): bone (--bone-hu, 1000) in a shell of\n"
      "--bone-thickness (3 mm) on the inner side of the surface (the side of its vertices'\n"
      "centroid), air (-1000) elsewhere, partial volume over one voxel, on an isotropic grid\n"
      "of --spacing (1.5 mm) around the surface. No scalp, brain or skull base: the DRR's\n"
      "outer edge is the surface's silhouette (ssmkit xray drr --hounsfield).\n");
}

}  // namespace

int xray_skull_volume_command(int argc, char** argv) {
  const char* mesh_path = nullptr;
  const char* out = nullptr;
  uint32_t threads = 2;
  ssm::xray::SkullVolumeOptions options;
  ssmtools::ArgumentParser parser;
  parser.value("--mesh", &mesh_path);
  parser.value("--out", &out);
  parser.number("--spacing", 0, 100, &options.spacing, ssmtools::Interval::kOpenBelow);
  parser.number("--bone-thickness", 0, 100, &options.bone_thickness,
                ssmtools::Interval::kOpenBelow);
  parser.number("--bone-hu", -1000, 1e5, &options.bone_hu, ssmtools::Interval::kOpenBelow);
  parser.whole("--threads", 1, 64, &threads);
  switch (parser.parse_or_report("ssmkit xray skull-volume", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (mesh_path == nullptr || out == nullptr) {
    usage(stderr);
    return kExitUsage;
  }
  {
    ssm_tools::PathUses paths;
    paths.input("--mesh", mesh_path);
    paths.output("--out", out);
    if (!ssm_tools::paths_are_distinct("ssmkit xray skull-volume", paths)) return kExitUsage;
  }
  options.threads = threads;
  ssm::Diagnostics diag;
  ssm::TriangleMesh mesh;
  if (ssm::read_mesh(mesh_path, &mesh, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray skull-volume: %s\n", diag.message());
    return kExitDataError;
  }
  ssm::xray::SkullVolume volume;
  if (ssm::xray::skull_volume(mesh.positions.data(), static_cast<uint32_t>(mesh.vertex_count()),
                              mesh.triangles.data(), static_cast<uint32_t>(mesh.face_count()),
                              options, &volume, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray skull-volume: %s: %s\n", mesh_path, diag.message());
    return kExitDataError;
  }
  ssm::Image image;
  image.dimension = 3;
  for (int a = 0; a < 3; ++a) {
    image.size[a] = volume.view.size[a];
    image.spacing[a] = volume.view.spacing[a];
    image.origin[a] = volume.view.origin[a];
  }
  image.values = std::move(volume.values);
  if (ssm::write_volume(out, image, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray skull-volume: %s\n", diag.message());
    return kExitDataError;
  }
  std::printf("volume         %s: %zu x %zu x %zu voxels of %g mm, %zu bone voxels\n", out,
              image.size[0], image.size[1], image.size[2], options.spacing, volume.bone_voxels);
  return kExitOk;
}

}  // namespace ssmkit
