// One Embree device per context, with the worker pool for batch queries and a memory monitor.
// Embree allocates its BVHs on the heap (it has no allocator hook), so its memory is bounded
// instead: rtcSetDeviceMemoryMonitorFunction sees every allocation, and during a scene build
// the monitor refuses any allocation beyond the scene's budget (Embree then fails the commit
// with RTC_ERROR_OUT_OF_MEMORY, which we report as Status::kOutOfMemory).
#pragma once

#include <embree3/rtcore.h>

#include <atomic>
#include <cstdint>

#include "core/diagnostics.h"
#include "core/thread_pool.h"

namespace ssm::query {

class QueryDevice {
 public:
  QueryDevice() = default;
  QueryDevice(const QueryDevice&) = delete;
  QueryDevice& operator=(const QueryDevice&) = delete;
  ~QueryDevice() { destroy(); }

  // thread_count: threads for batch queries and for Embree's builders; 0 = all CPUs.
  [[nodiscard]] Status create(unsigned thread_count, Diagnostics& diag);
  void destroy();
  bool created() const { return device_ != nullptr; }

  RTCDevice embree() const { return device_; }
  ThreadPool& pool() { return pool_; }
  unsigned thread_count() const { return pool_.size(); }

  // Bytes Embree holds now (from the monitor).
  int64_t bytes_in_use() const { return bytes_in_use_.load(std::memory_order_relaxed); }

  // Budgeted section (a scene build): allocations that would take the device more than
  // `budget_bytes` above its current use are refused (0 = unlimited). end_budget() returns the
  // peak bytes above the starting point and whether anything was refused.
  void begin_budget(int64_t budget_bytes);
  int64_t end_budget(bool* refused);

  // The last error Embree reported through its error callback ("" if none).
  const char* last_embree_error() const { return embree_error_; }
  void clear_embree_error() { embree_error_[0] = '\0'; }

 private:
  static bool monitor(void* user, ssize_t bytes, bool post);
  static void on_error(void* user, RTCError code, const char* message);

  RTCDevice device_ = nullptr;
  ThreadPool pool_;
  std::atomic<int64_t> bytes_in_use_{0};
  std::atomic<int64_t> budget_base_{0};
  std::atomic<int64_t> budget_limit_{0};  // absolute limit; 0 = none
  std::atomic<int64_t> budget_peak_{0};
  std::atomic<bool> budget_refused_{false};
  char embree_error_[256] = {};
};

}  // namespace ssm::query
