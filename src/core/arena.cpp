#include "core/arena.h"

#include <atomic>

namespace ssm {

namespace fault {
namespace {
std::atomic<bool> g_armed{false};
std::atomic<uint64_t> g_fail_at{0};
std::atomic<uint64_t> g_counted{0};
}  // namespace

void arm(uint64_t fail_at) {
  g_counted.store(0);
  g_fail_at.store(fail_at);
  g_armed.store(true);
}

uint64_t disarm() {
  g_armed.store(false);
  return g_counted.load();
}

bool fail_now() {
  if (!g_armed.load(std::memory_order_relaxed)) {
    return false;
  }
  const uint64_t fail_at = g_fail_at.load();
  return g_counted.fetch_add(1) + 1 == fail_at;
}
}  // namespace fault

Arena::Arena(void* memory, size_t size_bytes)
    : base_(static_cast<std::byte*>(memory)), size_(memory == nullptr ? 0 : size_bytes) {}

void* Arena::allocate(size_t bytes, size_t alignment) {
  if (alignment == 0 || (alignment & (alignment - 1)) != 0 || fault::fail_now()) {
    return nullptr;
  }
  // Align the absolute address, not the offset: the caller's block may be unaligned.
  const uintptr_t base_address = reinterpret_cast<uintptr_t>(base_);
  const uintptr_t current = base_address + used_;
  const uintptr_t aligned = (current + (alignment - 1)) & ~(uintptr_t{alignment} - 1);
  const size_t padding = aligned - current;
  if (padding > size_ - used_ || bytes > size_ - used_ - padding) {
    return nullptr;
  }
  used_ += padding + bytes;
  if (used_ > high_water_) {
    high_water_ = used_;
  }
  return base_ + (aligned - base_address);
}

void Arena::reset(Mark mark) {
  if (mark <= used_) {
    used_ = mark;
  }
}

}  // namespace ssm
