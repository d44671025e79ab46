#include "core/diagnostics.h"

#include <cstdarg>
#include <cstdio>
#include <cstring>

namespace ssm {

Status Diagnostics::fail(Status code, const char* format, ...) {
  code_ = code;
  va_list args;
  va_start(args, format);
  std::vsnprintf(message_, kCapacity, format, args);
  va_end(args);
  return code;
}

Status Diagnostics::add_context(const char* format, ...) {
  char prefix[kCapacity];
  va_list args;
  va_start(args, format);
  const int written = std::vsnprintf(prefix, kCapacity, format, args);
  va_end(args);
  if (written > 0) {
    // Concatenate by hand: truncation of the combined text is intended.
    char combined[kCapacity];
    const size_t prefix_length = std::strlen(prefix);
    const size_t message_length = std::strlen(message_);
    const size_t kept = message_length < kCapacity - 1 - prefix_length
                            ? message_length
                            : kCapacity - 1 - prefix_length;
    std::memcpy(combined, prefix, prefix_length);
    std::memcpy(combined + prefix_length, message_, kept);
    combined[prefix_length + kept] = '\0';
    std::memcpy(message_, combined, kCapacity);
  }
  return code_;
}

void Diagnostics::clear() {
  code_ = Status::kOk;
  message_[0] = '\0';
}

}  // namespace ssm
