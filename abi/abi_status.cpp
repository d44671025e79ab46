// Version, status names and the error plumbing shared by all entry points.
#include <cstdarg>
#include <cstdio>

#include "abi/abi_handles.h"
#include "abi/abi_internal.h"
#include "core/crc32c.h"

#define SSM_STRINGIFY_INNER(x) #x
#define SSM_STRINGIFY(x) SSM_STRINGIFY_INNER(x)

namespace ssm::abi {

Diagnostics& thread_error() {
  // Constant-initialised and trivially destructible: no TLS constructor or destructor runs.
  static thread_local Diagnostics error;
  return error;
}

ssm_status fail(const ssm_context* context, Status code, const char* format, ...) {
  char detail[Diagnostics::kCapacity];
  va_list args;
  va_start(args, format);
  std::vsnprintf(detail, sizeof detail, format, args);
  va_end(args);
  Diagnostics& sink = error_sink(context);
  (void)sink.fail(code, "%s", detail);
  if (context != nullptr && context->magic == ssm_context::kAliveMagic) {
    context->log.log(LogLevel::kError, "%s", detail);
  }
  return to_c(code);
}

}  // namespace ssm::abi

extern "C" {

SSM_API uint32_t ssm_version(void) { return SSM_VERSION_NUMBER; }

SSM_API const char* ssm_version_string(void) {
  return SSM_STRINGIFY(SSM_VERSION_MAJOR) "." SSM_STRINGIFY(SSM_VERSION_MINOR) "." SSM_STRINGIFY(
      SSM_VERSION_PATCH);
}

SSM_API const char* ssm_status_name(ssm_status status) {
  return ssm::status_name(static_cast<ssm::Status>(status));
}

SSM_API const char* ssm_status_str(ssm_status status) {
  return ssm::status_description(static_cast<ssm::Status>(status));
}

SSM_API const char* ssm_last_error(const ssm_context* handle) {
  return ssm::abi::error_sink(ssm::abi::peek_context(handle)).message();
}

SSM_API ssm_status ssm_crc32c(const void* data, size_t size, uint32_t crc, uint32_t* out_crc) {
  if (out_crc == nullptr) {
    return ssm::abi::fail(nullptr, ssm::Status::kNullArgument, "ssm_crc32c: out_crc is NULL");
  }
  if (data == nullptr && size != 0) {
    return ssm::abi::fail(nullptr, ssm::Status::kNullArgument,
                          "ssm_crc32c: data is NULL but size is %zu", size);
  }
  *out_crc = size == 0 ? crc : ssm::crc32c(data, size, crc);
  return SSM_OK;
}

}  // extern "C"
