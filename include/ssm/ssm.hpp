// ssm.hpp - header-only C++ RAII wrappers over the C API (ssm.h), for device software in C++:
// a context, a model opened in a context of its own, a scene. Exception-free (works with
// -fno-exceptions): creation reports through ok()/status()/error(); every other call returns
// the C status. Heap use is at creation only (the blocks the C API asks for), as in ssm.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>
#include <utility>

#include "ssm/ssm.h"

namespace ssm::api {

// Owns a context and, unless the caller passed one, its memory block.
class Context {
 public:
  Context() = default;

  // Allocates a block of ssm_context_memory_required(options) bytes (with operator new, once)
  // and creates the context in it. Check ok() afterwards.
  static Context create(const ssm_context_options* options = nullptr) {
    Context result;
    size_t bytes = 0;
    result.status_ = ssm_context_memory_required(options, &bytes);
    if (result.status_ != SSM_OK) {
      return result;
    }
    auto* block = static_cast<std::byte*>(::operator new(bytes, std::nothrow));
    if (block == nullptr) {
      result.status_ = SSM_ERROR_OUT_OF_MEMORY;
      return result;
    }
    result.status_ = ssm_context_create(block, bytes, options, &result.context_);
    if (result.status_ != SSM_OK) {
      ::operator delete(block);
      return result;
    }
    result.owned_block_ = block;
    return result;
  }

  // Creates the context in the caller's block, which must outlive this object.
  static Context create_in(void* block, size_t bytes,
                           const ssm_context_options* options = nullptr) {
    Context result;
    result.status_ = ssm_context_create(block, bytes, options, &result.context_);
    return result;
  }

  Context(Context&& other) noexcept { swap(other); }
  Context& operator=(Context&& other) noexcept {
    if (this != &other) {
      reset();
      swap(other);
    }
    return *this;
  }
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;
  ~Context() { reset(); }

  bool ok() const { return context_ != nullptr; }
  explicit operator bool() const { return ok(); }
  // The status of creation (SSM_OK when ok()).
  ssm_status status() const { return status_; }
  // The context's last error, or the creation error when creation failed. Never NULL.
  const char* error() const { return ssm_last_error(context_); }
  ssm_context* get() const { return context_; }

  void reset() {
    if (context_ != nullptr) {
      (void)ssm_context_destroy(context_);
      context_ = nullptr;
    }
    if (owned_block_ != nullptr) {
      ::operator delete(owned_block_);
      owned_block_ = nullptr;
    }
  }

 private:
  void swap(Context& other) noexcept {
    std::swap(context_, other.context_);
    std::swap(owned_block_, other.owned_block_);
    std::swap(status_, other.status_);
  }

  ssm_context* context_ = nullptr;
  std::byte* owned_block_ = nullptr;
  ssm_status status_ = SSM_ERROR_INVALID_HANDLE;
};

// Options with defaults already filled in.
inline ssm_context_options context_options() {
  ssm_context_options options;
  (void)ssm_context_options_default(&options);
  return options;
}

inline ssm_model_open_options model_open_options() {
  ssm_model_open_options options;
  (void)ssm_model_open_options_default(&options);
  return options;
}

// A model in a context of its own: a 64-byte aligned copy of the model bytes (the kernel reads
// the model in place), a context sized for the model with `options` (NULL: the plain
// ssm_model_open, no surface-fit capacity) and the handle, released together.
class Model {
 public:
  Model() = default;

  // threads: the context's thread_count (1: the caller's thread only; 0: one per CPU).
  static Model open(const void* bytes, size_t size, const ssm_model_open_options* options,
                    uint32_t threads = 1) {
    Model result;
    const size_t padded = (size + 63) / 64 * 64;
    result.data_ = std::aligned_alloc(64, padded == 0 ? 64 : padded);
    if (result.data_ == nullptr) {
      result.status_ = SSM_ERROR_OUT_OF_MEMORY;
      return result;
    }
    if (size > 0) std::memcpy(result.data_, bytes, size);
    size_t model_bytes = 0;
    result.status_ =
        options == nullptr
            ? ssm_model_memory_required(result.data_, size, &model_bytes)
            : ssm_model_memory_required_with_options(result.data_, size, options, &model_bytes);
    if (result.status_ != SSM_OK) return result;
    ssm_context_options context = context_options();
    context.arena_bytes = model_bytes;
    context.thread_count = threads;
    result.context_ = Context::create(&context);
    result.status_ = result.context_.status();
    if (!result.context_.ok()) return result;
    result.status_ = options == nullptr
                         ? ssm_model_open(result.context_.get(), result.data_, size, &result.model_)
                         : ssm_model_open_with_options(result.context_.get(), result.data_, size,
                                                       options, &result.model_);
    if (result.status_ != SSM_OK) return result;
    result.info_.struct_size = sizeof result.info_;
    result.status_ = ssm_model_info(result.model_, &result.info_);
    if (result.status_ != SSM_OK) {
      (void)ssm_model_close(result.model_);
      result.model_ = nullptr;
    }
    return result;
  }

  Model(Model&& other) noexcept { swap(other); }
  Model& operator=(Model&& other) noexcept {
    if (this != &other) {
      reset();
      swap(other);
    }
    return *this;
  }
  Model(const Model&) = delete;
  Model& operator=(const Model&) = delete;
  ~Model() { reset(); }

  bool ok() const { return model_ != nullptr; }
  explicit operator bool() const { return ok(); }
  ssm_status status() const { return status_; }
  // The context's last error (or the thread's, when no context was created). Never NULL.
  const char* error() const { return ssm_last_error(context_.get()); }
  ssm_model* get() const { return model_; }
  ssm_context* context() const { return context_.get(); }
  const ssm_model_properties& info() const { return info_; }

  ssm_status find_landmark(const char* name, uint32_t* index) const {
    return ssm_model_find_landmark(model_, name, index);
  }
  ssm_status find_region(const char* name, uint32_t* index) const {
    return ssm_model_find_region(model_, name, index);
  }
  // Sets mask[v] = 1 for every vertex of the named region (mask: info().point_count bytes,
  // which the caller clears); NOT_FOUND names a missing region.
  ssm_status add_region(const char* name, uint8_t* mask, size_t mask_size) const {
    uint32_t index = 0;
    ssm_status status = find_region(name, &index);
    if (status != SSM_OK) return status;
    const char* found = nullptr;
    const uint32_t* vertices = nullptr;
    size_t count = 0;
    status = ssm_model_region(model_, index, &found, &vertices, &count);
    if (status != SSM_OK) return status;
    if (mask_size < info_.point_count) return SSM_ERROR_BUFFER_TOO_SMALL;
    for (size_t i = 0; i < count; ++i) mask[vertices[i]] = 1;
    return SSM_OK;
  }

  void reset() {
    if (model_ != nullptr) {
      (void)ssm_model_close(model_);
      model_ = nullptr;
    }
    context_.reset();
    std::free(data_);
    data_ = nullptr;
    info_ = ssm_model_properties{};
  }

 private:
  void swap(Model& other) noexcept {
    std::swap(context_, other.context_);
    std::swap(data_, other.data_);
    std::swap(model_, other.model_);
    std::swap(info_, other.info_);
    std::swap(status_, other.status_);
  }

  Context context_;
  void* data_ = nullptr;
  ssm_model* model_ = nullptr;
  ssm_model_properties info_{};
  ssm_status status_ = SSM_ERROR_INVALID_HANDLE;
};

// A scene over a mesh in a caller's context (which must outlive it).
class Scene {
 public:
  Scene() = default;

  static Scene create(ssm_context* context, const float* vertices, uint32_t vertex_count,
                      const uint32_t* triangles, uint32_t triangle_count,
                      const ssm_scene_options* options = nullptr) {
    Scene result;
    result.status_ = ssm_scene_create(context, vertices, vertex_count, triangles, triangle_count,
                                      options, &result.scene_);
    result.context_ = context;
    return result;
  }

  Scene(Scene&& other) noexcept { swap(other); }
  Scene& operator=(Scene&& other) noexcept {
    if (this != &other) {
      reset();
      swap(other);
    }
    return *this;
  }
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;
  ~Scene() { reset(); }

  bool ok() const { return scene_ != nullptr; }
  explicit operator bool() const { return ok(); }
  ssm_status status() const { return status_; }
  const char* error() const { return ssm_last_error(context_); }
  ssm_scene* get() const { return scene_; }

  void reset() {
    if (scene_ != nullptr) {
      (void)ssm_scene_destroy(scene_);
      scene_ = nullptr;
    }
  }

 private:
  void swap(Scene& other) noexcept {
    std::swap(scene_, other.scene_);
    std::swap(context_, other.context_);
    std::swap(status_, other.status_);
  }

  ssm_scene* scene_ = nullptr;
  ssm_context* context_ = nullptr;
  ssm_status status_ = SSM_ERROR_INVALID_HANDLE;
};

}  // namespace ssm::api
