// libFuzzer target for the .ssm loader (src/model/model_file.cpp) and the kernel calls that run
// on whatever it accepts. Built with clang by tests/fuzz/run_fuzz.sh
// (-fsanitize=fuzzer,address,undefined); seeds in tests/fuzz/corpus/model.
//
// Each input is tried twice: as given (random bytes almost always fail a checksum first), and
// with both checksums recomputed, so that mutations also reach the header, directory and content
// checks behind them. Whatever opens must then survive init, instance and projection, and a
// model that re-serialises must open again.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "core/arena.h"
#include "core/diagnostics.h"
#include "model/model_file.h"
#include "model/shape_model.h"

namespace {

void exercise(std::vector<std::byte>& bytes) {
  ssm::Diagnostics diag;
  ssm::model::ModelView view;
  if (ssm::model::open_model_view(bytes, &view, diag) != ssm::Status::kOk) {
    if (diag.message()[0] == '\0') {
      __builtin_trap();  // every failure must say why
    }
    return;
  }
  std::vector<std::byte> block(ssm::model::Projector::workspace_bytes(view));
  ssm::Arena arena(block.data(), block.size());
  ssm::model::Projector projector;
  if (projector.init(view, arena, diag) != ssm::Status::kOk) {
    return;  // e.g. modes that are not orthonormal
  }
  std::vector<float> weights(view.mode_count, 0.5f);
  std::vector<float> points(3 * size_t{view.point_count});
  (void)ssm::model::model_instance(view, weights, ssm::model::Similarity{}, points, diag);
  ssm::model::ProjectOptions options;
  options.noise_variance = 1.0;
  (void)projector.project(points, {}, options, weights, nullptr, diag);
  // Three distinct vertices where there are three (pose estimation needs them), else fewer.
  const uint32_t m = view.point_count;
  const uint32_t ids[] = {0, m > 2 ? m / 2 : m - 1, m - 1};
  const size_t id_count = m >= 3 ? 3 : m;
  options.pose = ssm::model::Pose::kSimilarity;
  (void)projector.project(std::span<const float>(points.data(), 3 * id_count),
                          std::span<const uint32_t>(ids, id_count), options, weights, nullptr,
                          diag);

  std::vector<std::byte> again;
  if (ssm::model::serialize_model(ssm::model::contents_from_view(view), &again, diag) ==
      ssm::Status::kOk) {
    ssm::model::ModelView reread;
    if (ssm::model::open_model_view(again, &reread, diag) != ssm::Status::kOk) {
      __builtin_trap();  // the writer produced something the reader refuses
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // The reader needs 4-byte alignment; libFuzzer's buffer has none guaranteed.
  std::vector<std::byte> bytes(size);
  if (size > 0) {
    std::memcpy(bytes.data(), data, size);
  }
  exercise(bytes);
  if (size >= ssm::model::kModelHeaderSize) {
    ssm::model::seal_model_checksums(bytes);
    exercise(bytes);
  }
  return 0;
}
