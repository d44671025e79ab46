#include "core/status.h"

namespace ssm {
namespace {

struct StatusText {
  const char* name;
  const char* description;
};

// Indexed by the numeric value of Status; tests check it against include/ssm/ssm.h.
constexpr StatusText kStatusTexts[kStatusCount] = {
    {"SSM_OK", "success"},
    {"SSM_ERROR_NULL_ARGUMENT", "a required pointer argument was NULL"},
    {"SSM_ERROR_INVALID_ARGUMENT", "an argument is outside its documented range"},
    {"SSM_ERROR_INVALID_HANDLE", "the handle is destroyed or of the wrong kind"},
    {"SSM_ERROR_BUFFER_TOO_SMALL", "a caller-provided memory block or array is too small"},
    {"SSM_ERROR_OUT_OF_MEMORY", "the memory block or memory budget is exhausted"},
    {"SSM_ERROR_NON_FINITE", "a NaN or infinite value where a finite number is required"},
    {"SSM_ERROR_IO", "a file could not be opened, read, written or renamed"},
    {"SSM_ERROR_MALFORMED", "the input data violates its format"},
    {"SSM_ERROR_UNSUPPORTED", "the request is valid but not supported by this build"},
    {"SSM_ERROR_VERSION_MISMATCH", "the data or struct comes from an incompatible version"},
    {"SSM_ERROR_CHECKSUM", "a payload checksum does not match"},
    {"SSM_ERROR_NOT_CONVERGED", "an iterative solver stopped before reaching its tolerance"},
    {"SSM_ERROR_IMPLAUSIBLE", "the input is well-formed but outside the plausible range"},
    {"SSM_ERROR_DEVICE", "a device reported an error"},
    {"SSM_ERROR_DISCONNECTED", "the device was disconnected"},
    {"SSM_ERROR_TIMEOUT", "the operation timed out"},
    {"SSM_ERROR_NOT_FOUND", "the named item does not exist"},
    {"SSM_ERROR_INTERNAL", "internal error in ssmkit (a bug; please report it)"},
    {"SSM_ERROR_BUSY", "the object is in use by another call on another thread"},
};

bool in_range(Status status) {
  const auto value = static_cast<int32_t>(status);
  return value >= 0 && value < kStatusCount;
}

}  // namespace

const char* status_name(Status status) {
  return in_range(status) ? kStatusTexts[static_cast<int32_t>(status)].name : "SSM_STATUS_UNKNOWN";
}

const char* status_description(Status status) {
  return in_range(status) ? kStatusTexts[static_cast<int32_t>(status)].description
                          : "unknown status";
}

}  // namespace ssm
