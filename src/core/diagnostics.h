// A fixed-size error message that travels with a Status. Functions that can fail take a
// Diagnostics& and, on failure, write what was wrong (naming the file, field or value) and return
// the code. No heap: the text is formatted into an inline buffer and truncated if too long.
#pragma once

#include <cstddef>

#include "core/status.h"

namespace ssm {

class Diagnostics {
 public:
  static constexpr size_t kCapacity = 512;

  // Records the error and returns `code`, so callers can write `return diag.fail(...)`.
  Status fail(Status code, const char* format, ...) __attribute__((format(printf, 3, 4)));
  // Prepends context ("reading femur.off: ") to the current message, keeping the code.
  Status add_context(const char* format, ...) __attribute__((format(printf, 2, 3)));
  void clear();

  Status code() const { return code_; }
  const char* message() const { return message_; }
  bool has_error() const { return code_ != Status::kOk; }

 private:
  Status code_ = Status::kOk;
  char message_[kCapacity] = {};
};

}  // namespace ssm
