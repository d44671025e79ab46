// The body of the mesh reader targets (mesh_{ply,obj,stl,off}_fuzz.cpp define SSM_FUZZ_EXTENSION
// and include this). read_mesh (src/mesh/mesh_io.h) takes a path, so each input is written to a
// scratch file with the format's extension and read twice: as a mesh and as a point cloud.
// Whatever it accepts must be a valid mesh (indices in range, finite coordinates, passes
// validate_mesh with the same options), and must survive write -> read: the same triangles over
// the same corner positions (and, except for STL, whose reader merges points, the same vertices,
// and for PLY the same colours).
#include <cmath>
#include <cstring>
#include <string>

#include "core/diagnostics.h"
#include "fuzz_support.h"
#include "mesh/mesh_io.h"
#include "mesh/mesh_validate.h"
#include "mesh/triangle_mesh.h"

namespace {

void check_mesh(const ssm::TriangleMesh& mesh, const ssm::ReadOptions& options) {
  FUZZ_CHECK(mesh.positions.size() % 3 == 0);
  FUZZ_CHECK(mesh.triangles.size() % 3 == 0);
  FUZZ_CHECK(mesh.vertex_count() > 0);
  FUZZ_CHECK(mesh.face_count() > 0 || options.allow_point_cloud);
  for (float p : mesh.positions) FUZZ_CHECK(std::isfinite(p));
  for (uint32_t i : mesh.triangles) FUZZ_CHECK(i < mesh.vertex_count());
  FUZZ_CHECK(mesh.colors.size() == mesh.vertex_count() * static_cast<size_t>(mesh.color_channels));
  for (const auto& s : mesh.scalars) FUZZ_CHECK(s.values.size() == mesh.vertex_count());
  if (mesh.face_count() > 0) {
    ssm::Diagnostics diag;
    FUZZ_CHECK(ssm::validate_mesh(mesh, options.validation, nullptr, diag) == ssm::Status::kOk);
  }
}

void round_trip(const ssm::TriangleMesh& mesh, bool ascii) {
  if (mesh.face_count() == 0) return;  // the writers refuse empty meshes
  const std::string path = ssm_fuzz::scratch_directory() + "/again" SSM_FUZZ_EXTENSION;
  ssm::Diagnostics diag;
  ssm::WriteOptions write_options;
  write_options.ascii = ascii;
  FUZZ_CHECK(ssm::write_mesh(path.c_str(), mesh, diag, write_options) == ssm::Status::kOk);
  ssm::TriangleMesh again;
  if (ssm::read_mesh(path.c_str(), &again, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "re-read: %s\n", diag.message());
    FUZZ_CHECK(!"a written mesh reads back");
  }
  FUZZ_CHECK(again.face_count() == mesh.face_count());
  for (size_t c = 0; c < mesh.triangles.size(); ++c) {
    FUZZ_CHECK(std::memcmp(&mesh.positions[3 * size_t{mesh.triangles[c]}],
                           &again.positions[3 * size_t{again.triangles[c]}],
                           3 * sizeof(float)) == 0);
  }
  const bool stl = std::strcmp(SSM_FUZZ_EXTENSION, ".stl") == 0;
  if (!stl) {
    FUZZ_CHECK(again.positions == mesh.positions);
    FUZZ_CHECK(again.triangles == mesh.triangles);
  }
  if (std::strcmp(SSM_FUZZ_EXTENSION, ".ply") == 0) {
    FUZZ_CHECK(again.color_channels == mesh.color_channels);
    FUZZ_CHECK(again.colors == mesh.colors);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = ssm_fuzz::write_scratch_file("input" SSM_FUZZ_EXTENSION, data, size);
  for (bool cloud : {false, true}) {
    ssm::ReadOptions options;
    options.allow_point_cloud = cloud;
    ssm::TriangleMesh mesh;
    ssm::Diagnostics diag;
    ssm::ReadReport report;
    if (ssm::read_mesh(path.c_str(), &mesh, diag, options, &report) != ssm::Status::kOk) {
      FUZZ_CHECK(diag.message()[0] != '\0');  // every refusal says why
      FUZZ_CHECK(mesh.positions.empty() && mesh.triangles.empty());
      continue;
    }
    check_mesh(mesh, options);
    round_trip(mesh, (size & 1) != 0);
  }
  return 0;
}
