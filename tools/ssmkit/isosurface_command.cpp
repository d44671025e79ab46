// ssmkit isosurface --image VOLUME --level L --out MESH: the surface {value = L} of a CT or
// other 3-D image (any volume file of src/image/volume_io.h) as a closed, outward-oriented triangle
// mesh in the image's physical coordinates (marching tetrahedra, src/image/isosurface.h) - e.g.
// the bone surface a scan fit takes.
#include <cstdio>
#include <cstring>
#include <string>

#include "commands.h"
#include "common/argument_parser.h"
#include "image/image.h"
#include "image/isosurface.h"
#include "image/volume_io.h"
#include "mesh/mesh_io.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(out,
               "usage: ssmkit isosurface --image VOLUME --level L --out MESH\n"
               "\n"
               "The isosurface {value = L} of a 3-D image (.nii .nii.gz .nrrd .nhdr .mha .mhd\n"
               ".inr .inr.gz), e.g. a bone surface from CT, as a triangle mesh (.ply .obj .stl\n"
               ".off .vtk .vtp) in the image's physical coordinates; normals point towards\n"
               "lower values.\n");
}

}  // namespace

int isosurface_command(int argc, char** argv) {
  const char* image_path = nullptr;
  const char* out = nullptr;
  const char* level_text = nullptr;
  ssmtools::ArgumentParser parser;
  parser.value("--image", &image_path);
  parser.value("--out", &out);
  parser.value("--level", &level_text);
  switch (parser.parse_or_report("ssmkit isosurface", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (image_path == nullptr || out == nullptr || level_text == nullptr) {
    usage(stderr);
    return kExitUsage;
  }
  double level = 0;
  std::string error;
  if (!ssmtools::parse_decimal_double(level_text, -1e30, 1e30, "--level", &level, &error)) {
    std::fprintf(stderr, "ssmkit isosurface: %s\n", error.c_str());
    return kExitUsage;
  }
  ssm::Diagnostics diag;
  ssm::Image image;
  if (ssm::read_volume(image_path, &image, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit isosurface: %s\n", diag.message());
    return kExitDataError;
  }
  ssm::Isosurface surface;
  if (ssm::extract_isosurface(image, level, 0, &surface, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit isosurface: %s: %s\n", image_path, diag.message());
    return kExitDataError;
  }
  if (surface.triangles.empty()) {
    std::fprintf(stderr, "ssmkit isosurface: %s: no voxel pair straddles the level %g\n",
                 image_path, level);
    return kExitDataError;
  }
  ssm::TriangleMesh mesh;
  mesh.positions = std::move(surface.positions);
  mesh.triangles = std::move(surface.triangles);
  if (ssm::write_mesh(out, mesh, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit isosurface: %s\n", diag.message());
    return kExitDataError;
  }
  std::printf(
      "isosurface     %s: %zu vertices, %zu triangles at level %g of %s (%zu x %zu x %zu)\n", out,
      mesh.positions.size() / 3, mesh.triangles.size() / 3, level, image_path, image.size[0],
      image.size[1], image.size[2]);
  return kExitOk;
}

}  // namespace ssmkit
