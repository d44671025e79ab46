#include "core/zlib_inflate.h"

#include <zlib.h>

#include <climits>
#include <cstdio>

namespace ssm {

Status inflate_exactly(std::string_view compressed, uint8_t* out, size_t size, const char* what,
                       Diagnostics& diag) {
  if (compressed.size() > UINT_MAX || size > UINT_MAX) {
    return diag.fail(Status::kUnsupported,
                     "%s: compressed block of %zu bytes (%zu inflated) is "
                     "larger than 4 GiB",
                     what, compressed.size(), size);
  }
  z_stream stream{};
  if (inflateInit(&stream) != Z_OK) {
    return diag.fail(Status::kOutOfMemory, "%s: zlib inflateInit failed", what);
  }
  // zlib's next_in is not const in its API, but inflate never writes through it.
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(compressed.data()));
  stream.avail_in = static_cast<uInt>(compressed.size());
  stream.next_out = out;
  stream.avail_out = static_cast<uInt>(size);
  int result = inflate(&stream, Z_FINISH);
  const size_t produced = size - stream.avail_out;
  if ((result == Z_BUF_ERROR || result == Z_OK) && stream.avail_out == 0) {
    // Output full before the end of the stream: find out whether it would give more.
    uint8_t spare = 0;
    stream.next_out = &spare;
    stream.avail_out = 1;
    result = inflate(&stream, Z_FINISH);
    if (stream.avail_out == 0) {
      inflateEnd(&stream);
      return diag.fail(Status::kMalformed,
                       "%s: zlib data inflates to more than the %zu bytes "
                       "declared",
                       what, size);
    }
  }
  const size_t unused = stream.avail_in;
  const char* zlib_message = stream.msg != nullptr ? stream.msg : "";
  char reason[128];
  snprintf(reason, sizeof reason, "%s", zlib_message);
  inflateEnd(&stream);
  if (result == Z_STREAM_END) {
    if (produced != size) {
      return diag.fail(Status::kMalformed,
                       "%s: zlib data inflates to %zu bytes, not the %zu "
                       "declared",
                       what, produced, size);
    }
    if (unused != 0) {
      return diag.fail(Status::kMalformed, "%s: %zu bytes after the end of the zlib data", what,
                       unused);
    }
    return Status::kOk;
  }
  if (result == Z_BUF_ERROR || result == Z_OK) {
    return diag.fail(Status::kMalformed,
                     "%s: zlib data ends early (truncated?) after %zu of %zu "
                     "bytes",
                     what, produced, size);
  }
  return diag.fail(Status::kMalformed, "%s: corrupt zlib data (%s)", what,
                   reason[0] != '\0' ? reason : "inflate failed");
}

}  // namespace ssm
