#include "query/query_device.h"

#include <cstdio>

#include "core/arena.h"

namespace ssm::query {

Status QueryDevice::create(unsigned thread_count, Diagnostics& diag) {
  destroy();
  const Status pool_status = pool_.start(thread_count, diag);
  if (pool_status != Status::kOk) {
    return pool_status;
  }
  char config[64];
  std::snprintf(config, sizeof config, "threads=%u,verbose=0", pool_.size());
  device_ = rtcNewDevice(config);
  if (device_ == nullptr) {
    const RTCError error = rtcGetDeviceError(nullptr);
    pool_.stop();
    return diag.fail(error == RTC_ERROR_OUT_OF_MEMORY ? Status::kOutOfMemory : Status::kInternal,
                     "Embree: cannot create a device (error %d)", static_cast<int>(error));
  }
  rtcSetDeviceErrorFunction(device_, on_error, this);
  rtcSetDeviceMemoryMonitorFunction(device_, monitor, this);
  return Status::kOk;
}

void QueryDevice::destroy() {
  if (device_ != nullptr) {
    rtcReleaseDevice(device_);
    device_ = nullptr;
  }
  pool_.stop();
}

void QueryDevice::begin_budget(int64_t budget_bytes) {
  const int64_t now = bytes_in_use();
  budget_base_.store(now);
  budget_peak_.store(0);
  budget_refused_.store(false);
  budget_limit_.store(budget_bytes > 0 ? now + budget_bytes : 0);
}

int64_t QueryDevice::end_budget(bool* refused) {
  budget_limit_.store(0);
  if (refused != nullptr) {
    *refused = budget_refused_.load();
  }
  return budget_peak_.load();
}

// Called from any of Embree's threads; `post` is false before an allocation (we may refuse it)
// and true after a release (bytes < 0). Accounting is atomic, refusals never abort.
bool QueryDevice::monitor(void* user, ssize_t bytes, bool post) {
  auto* self = static_cast<QueryDevice*>(user);
  const int64_t now = self->bytes_in_use_.fetch_add(bytes) + bytes;
  if (bytes > 0 && !post) {
    if (fault::fail_now()) {
      self->bytes_in_use_.fetch_sub(bytes);  // the allocation-failure sweep (core/arena.h)
      return false;
    }
    const int64_t limit = self->budget_limit_.load();
    if (limit > 0 && now > limit) {
      self->bytes_in_use_.fetch_sub(bytes);  // the allocation will not happen
      self->budget_refused_.store(true);
      return false;
    }
  }
  const int64_t above = now - self->budget_base_.load();
  int64_t peak = self->budget_peak_.load();
  while (above > peak && !self->budget_peak_.compare_exchange_weak(peak, above)) {
  }
  return true;
}

void QueryDevice::on_error(void* user, RTCError code, const char* message) {
  auto* self = static_cast<QueryDevice*>(user);
  std::snprintf(self->embree_error_, sizeof self->embree_error_, "Embree error %d: %s",
                static_cast<int>(code), message != nullptr ? message : "");
}

}  // namespace ssm::query
