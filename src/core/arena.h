// A bump allocator over caller-owned memory: the kernel's only source of memory after
// create/open. Allocation never touches the heap; when the block is full it returns nullptr and
// the caller reports Status::kOutOfMemory. Marks allow scoped scratch use (reset to a mark).
#pragma once

#include <cstddef>
#include <cstdint>
#include <new>
#include <span>
#include <type_traits>

#include "core/status.h"

namespace ssm {

// Allocation-failure injection, for the tests that fail the k-th allocation of every
// create/open/build (tests/abi/alloc_failure_test.cpp). Arena::allocate, the query device's
// Embree memory monitor and the C ABI's handle table each ask fail_now() once per allocation.
// Disarmed (always, outside those tests) it costs one relaxed atomic load per allocation, and
// allocations happen only in create/open/build. libssm.so keeps its own copy of the counter,
// which nothing can arm: the sweep links the C ABI statically.
namespace fault {
// Arms the counter: the fail_at-th counted allocation from now fails (0 = count only, fail
// none).
void arm(uint64_t fail_at);
// Disarms it and returns the number of allocations counted since arm().
uint64_t disarm();
// Counts one allocation; true when it is the one to fail.
bool fail_now();
}  // namespace fault

class Arena {
 public:
  Arena() = default;
  Arena(void* memory, size_t size_bytes);

  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;

  // Returns aligned memory or nullptr when the block cannot hold `bytes` more.
  // `alignment` must be a power of two.
  void* allocate(size_t bytes, size_t alignment = alignof(std::max_align_t));

  // Typed array allocation with overflow checking; elements are value-initialised.
  template <typename T>
  [[nodiscard]] Status allocate_array(size_t count, std::span<T>* out) {
    static_assert(std::is_trivially_destructible_v<T>, "the arena never runs destructors");
    if (count > SIZE_MAX / sizeof(T)) {
      return Status::kOutOfMemory;
    }
    void* memory = allocate(count * sizeof(T), alignof(T));
    if (memory == nullptr) {
      return Status::kOutOfMemory;
    }
    T* first = static_cast<T*>(memory);
    for (size_t i = 0; i < count; ++i) {
      new (first + i) T();
    }
    *out = std::span<T>(first, count);
    return Status::kOk;
  }

  using Mark = size_t;
  Mark mark() const { return used_; }
  // Releases everything allocated after `mark` (the high-water mark is kept).
  void reset(Mark mark);
  void reset() { reset(0); }

  size_t capacity() const { return size_; }
  size_t used() const { return used_; }
  size_t high_water() const { return high_water_; }
  size_t available() const { return size_ - used_; }

 private:
  std::byte* base_ = nullptr;
  size_t size_ = 0;
  size_t used_ = 0;
  size_t high_water_ = 0;
};

}  // namespace ssm
