// Inflating zlib streams (RFC 1950) of a known decompressed size, for the compressed blocks of
// VTK XML files and MetaImage data. Uses the system zlib (Debian zlib1g-dev): inflate is subtle
// to get right and zlib is the reference implementation, already on every system.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "core/diagnostics.h"
#include "core/status.h"

namespace ssm {

// zlib's deflate never compresses better than about 1032:1, so a stream of n bytes cannot
// inflate to more than this many bytes; callers refuse larger declared sizes before allocating.
inline constexpr uint64_t max_inflated_size(uint64_t compressed_bytes) {
  return compressed_bytes * 1032 + 64;
}

// Inflates the zlib stream `compressed` into exactly `size` bytes at `out`. kMalformed (naming
// `what`, e.g. "PATH: block 3 of DataArray 'Points'") when the stream is corrupt, ends before
// `size` bytes, would give more than `size` bytes, or has bytes after its end.
Status inflate_exactly(std::string_view compressed, uint8_t* out, size_t size, const char* what,
                       Diagnostics& diag);

}  // namespace ssm
