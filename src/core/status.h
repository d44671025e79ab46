// Status codes of the whole library. The numbering is stable and is the numbering of
// ssm_status in include/ssm/ssm.h (abi/ checks it at compile time): append, never renumber.
#pragma once

#include <cstdint>

namespace ssm {

enum class [[nodiscard]] Status : int32_t{
    kOk = 0,
    kNullArgument = 1,      // a required pointer was NULL
    kInvalidArgument = 2,   // a value is out of its documented range
    kInvalidHandle = 3,     // a handle was destroyed, or is not what it claims to be
    kBufferTooSmall = 4,    // a caller-provided block or array is too small
    kOutOfMemory = 5,       // an arena or a memory budget is exhausted
    kNonFinite = 6,         // NaN or infinity where a finite number is required
    kIo = 7,                // a file could not be opened, read, written or renamed
    kMalformed = 8,         // input data violates its format (truncated, wrong counts, ...)
    kUnsupported = 9,       // a valid request this build cannot serve
    kVersionMismatch = 10,  // a file or struct from another version
    kChecksum = 11,         // a payload checksum does not match
    kNotConverged = 12,     // an iterative solver stopped before its tolerance
    kImplausible = 13,      // well-formed input outside the plausible range (e.g. measurements)
    kDevice = 14,           // a device reported an error
    kDisconnected = 15,     // a device went away
    kTimeout = 16,          // a device or operation did not answer in time
    kNotFound = 17,         // a named item does not exist
    kInternal = 18,         // a broken invariant inside ssmkit (a bug: please report)
    kBusy = 19,             // the object is in use by another call (concurrent use refused)
};

inline constexpr int32_t kStatusCount = 20;

// Short stable identifier, e.g. "SSM_ERROR_MALFORMED"; "SSM_STATUS_UNKNOWN" outside the range.
const char* status_name(Status status);
// One-line human description; "unknown status" outside the range.
const char* status_description(Status status);

inline bool ok(Status status) { return status == Status::kOk; }

}  // namespace ssm
