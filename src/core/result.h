// Result<T>: a value or a Status, for functions that return something and can fail.
// Code-only (no heap); the message, if any, goes to a Diagnostics passed alongside.
#pragma once

#include <type_traits>
#include <utility>

#include "core/status.h"

namespace ssm {

template <typename T>
class [[nodiscard]] Result {
  static_assert(std::is_default_constructible_v<T>, "Result<T> needs a default-constructible T");

 public:
  Result(T value) : value_(std::move(value)), status_(Status::kOk) {}  // NOLINT: implicit by design
  Result(Status status) : status_(status) {}                           // NOLINT: implicit by design

  bool ok() const { return status_ == Status::kOk; }
  Status status() const { return status_; }
  // Only meaningful when ok(); otherwise the default-constructed T.
  const T& value() const& { return value_; }
  T& value() & { return value_; }
  T&& value() && { return std::move(value_); }

 private:
  T value_{};
  Status status_;
};

// Propagate a failing Status from an expression (the library's only control-flow macro).
#define SSM_TRY(expr)                             \
  do {                                            \
    const ::ssm::Status ssm_try_status_ = (expr); \
    if (ssm_try_status_ != ::ssm::Status::kOk) {  \
      return ssm_try_status_;                     \
    }                                             \
  } while (false)

}  // namespace ssm
