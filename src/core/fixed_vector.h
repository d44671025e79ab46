// FixedVector<T>: a vector with a capacity fixed at creation, over arena (or any caller) storage.
// push_back past the capacity fails with a status instead of reallocating, so kernel code can
// collect variable-length results (hits along a ray, boundary loops) without touching the heap.
#pragma once

#include <cstddef>
#include <span>
#include <type_traits>

#include "core/arena.h"
#include "core/status.h"

namespace ssm {

template <typename T>
class FixedVector {
  static_assert(std::is_trivially_copyable_v<T> && std::is_trivially_destructible_v<T>,
                "FixedVector holds plain data only");

 public:
  FixedVector() = default;
  explicit FixedVector(std::span<T> storage) : storage_(storage) {}

  // Takes `capacity` elements from the arena.
  [[nodiscard]] Status allocate(Arena& arena, size_t capacity) {
    size_ = 0;
    return arena.allocate_array<T>(capacity, &storage_);
  }

  [[nodiscard]] Status push_back(const T& value) {
    if (size_ == storage_.size()) {
      return Status::kBufferTooSmall;
    }
    storage_[size_++] = value;
    return Status::kOk;
  }

  void pop_back() {
    if (size_ > 0) {
      --size_;
    }
  }
  void clear() { size_ = 0; }
  // Shrinks to `new_size` (no effect when larger than the current size).
  void truncate(size_t new_size) {
    if (new_size < size_) {
      size_ = new_size;
    }
  }

  size_t size() const { return size_; }
  size_t capacity() const { return storage_.size(); }
  bool empty() const { return size_ == 0; }
  bool full() const { return size_ == storage_.size(); }

  T& operator[](size_t i) { return storage_[i]; }
  const T& operator[](size_t i) const { return storage_[i]; }
  T* begin() { return storage_.data(); }
  T* end() { return storage_.data() + size_; }
  const T* begin() const { return storage_.data(); }
  const T* end() const { return storage_.data() + size_; }
  std::span<T> span() { return storage_.first(size_); }
  std::span<const T> span() const { return std::span<const T>(storage_.data(), size_); }

 private:
  std::span<T> storage_;
  size_t size_ = 0;
};

}  // namespace ssm
