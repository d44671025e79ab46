// libFuzzer target: the ssmkit-landmarks JSON (ssm::cranio::read_landmarks_json, which takes a
// path: the input is written to a scratch file). What it accepts must have named landmarks with
// finite positions and vertex ids >= -1, and must round-trip through landmarks_json.
#include <cmath>
#include <string>

#include "core/diagnostics.h"
#include "population/population.h"
#include "population/population_files.h"
#include "fuzz_support.h"

namespace c = ssm::cranio;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = ssm_fuzz::write_scratch_file("input.landmarks.json", data, size);
  std::vector<c::Landmark> landmarks;
  ssm::Diagnostics diag;
  if (c::read_landmarks_json(path.c_str(), &landmarks, diag) != ssm::Status::kOk) {
    FUZZ_CHECK(diag.message()[0] != '\0');
    return 0;
  }
  for (const c::Landmark& lm : landmarks) {
    FUZZ_CHECK(!lm.name.empty());
    FUZZ_CHECK(std::isfinite(lm.position.x) && std::isfinite(lm.position.y) &&
               std::isfinite(lm.position.z));
    FUZZ_CHECK(lm.vertex >= -1);
  }
  c::Instance instance;
  instance.landmarks = landmarks;
  const std::string json = c::landmarks_json(instance, "mesh.ply");
  const std::string again_path = ssm_fuzz::write_scratch_file(
      "again.landmarks.json", reinterpret_cast<const uint8_t*>(json.data()), json.size());
  std::vector<c::Landmark> again;
  if (c::read_landmarks_json(again_path.c_str(), &again, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "re-read: %s\n", diag.message());
    FUZZ_CHECK(!"landmarks_json output reads back");
  }
  FUZZ_CHECK(again.size() == landmarks.size());
  for (size_t i = 0; i < again.size(); ++i) {
    FUZZ_CHECK(again[i].name == landmarks[i].name);
    FUZZ_CHECK(again[i].position.x == landmarks[i].position.x &&
               again[i].position.y == landmarks[i].position.y &&
               again[i].position.z == landmarks[i].position.z);
    FUZZ_CHECK(again[i].vertex == landmarks[i].vertex);
    FUZZ_CHECK(again[i].on_surface == landmarks[i].on_surface);
    FUZZ_CHECK(again[i].exact_vertex == landmarks[i].exact_vertex);
  }
  return 0;
}
