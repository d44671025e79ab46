// A TriangleScene that owns its memory block on the heap: for modelling code (quality metrics,
// surface fitting) that builds scenes of changing shapes. Kernel code takes scene memory from
// the context's arena instead. Rebuilding reuses the block when it is large enough.
#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <span>

#include "core/arena.h"
#include "core/diagnostics.h"
#include "core/status.h"
#include "query/query_device.h"
#include "query/triangle_scene.h"

namespace ssm::query {

class HeapScene {
 public:
  // (Re)builds the scene over `positions` (3 floats per vertex) and `triangles`.
  [[nodiscard]] Status build(QueryDevice& device, const float* positions, uint32_t vertex_count,
                             std::span<const uint32_t> triangles, Diagnostics& diag) {
    const auto triangle_count = static_cast<uint32_t>(triangles.size() / 3);
    const size_t bytes = TriangleScene::arena_bytes_required(vertex_count, triangle_count,
                                                             device.thread_count(), options_);
    scene_.release();
    if (bytes > capacity_) {
      memory_.reset(new std::byte[bytes]);
      capacity_ = bytes;
    }
    arena_.emplace(memory_.get(), capacity_);
    return scene_.build(device, positions, vertex_count, triangles.data(), triangle_count, options_,
                        *arena_, diag);
  }

  const TriangleScene& scene() const { return scene_; }

 private:
  SceneOptions options_;
  std::unique_ptr<std::byte[]> memory_;
  size_t capacity_ = 0;
  std::optional<Arena> arena_;
  TriangleScene scene_;
};

}  // namespace ssm::query
