// libFuzzer target: the point-cloud import of ssm-host (parse_point_cloud in
// firmware-host/src/cloud_import.h; PLY, STL or OBJ bytes). An imported cloud must have at
// least one point, 3 finite floats per point, normals none or one finite triple per point, and
// name its format.
#include <cmath>
#include <cstring>

#include "cloud_import.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  ssmhost::PointCloud cloud;
  ssmhost::Error error;
  if (ssmhost::parse_point_cloud(data, size, &cloud, &error) != SSM_OK) {
    FUZZ_CHECK(error.status != SSM_OK && !error.message.empty());
    return 0;
  }
  FUZZ_CHECK(!cloud.xyz.empty() && cloud.xyz.size() % 3 == 0);
  FUZZ_CHECK(cloud.normals.empty() || cloud.normals.size() == cloud.xyz.size());
  for (float v : cloud.xyz) FUZZ_CHECK(std::isfinite(v));
  for (float v : cloud.normals) FUZZ_CHECK(std::isfinite(v));
  FUZZ_CHECK(std::strcmp(cloud.format, "ply") == 0 || std::strcmp(cloud.format, "stl") == 0 ||
             std::strcmp(cloud.format, "obj") == 0);
  return 0;
}
