// ssm.hpp - header-only C++ RAII wrapper over the C API (ssm.h), for device software in C++.
// Exception-free (works with -fno-exceptions): creation reports through status()/error().
#pragma once

#include <cstddef>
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

}  // namespace ssm::api
