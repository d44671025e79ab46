// Error reporting for the host shim: an ssm_status (the C ABI's codes, so a device failure and a
// kernel failure read the same way) plus a message naming what went wrong.
#pragma once

#include <ssm/ssm.h>

#include <cstdarg>
#include <cstdint>
#include <string>

namespace ssmhost {

struct Error {
  ssm_status status = SSM_OK;
  std::string message;
};

// Records a failure in *error (which may be null) and returns the status, so call sites read
// `return fail(error, SSM_ERROR_MALFORMED, "...", ...);`.
ssm_status fail(Error* error, ssm_status status, const char* format, ...)
    __attribute__((format(printf, 3, 4)));

// Bytes as printable text for logs: printable ASCII as is, everything else as \xNN (\r as \r).
std::string escape_bytes(const uint8_t* data, size_t size);
std::string escape_bytes(const std::string& text);

// Wall-clock time in nanoseconds since the Unix epoch, and its ISO 8601 UTC form.
int64_t now_ns();
std::string iso8601_utc(int64_t ns);

}  // namespace ssmhost
