// gzip members (RFC 1952) through the system zlib (inflateInit2 with 16 + MAX_WBITS): the
// .nii.gz, .inr.gz and gzip-encoded NRRD data. zlib is the reference implementation.
#include <zlib.h>

#include <algorithm>
#include <climits>

#include "image/volume_io.h"

namespace ssm {

bool is_gzip(std::string_view bytes) {
  return bytes.size() >= 2 && static_cast<uint8_t>(bytes[0]) == 0x1f &&
         static_cast<uint8_t>(bytes[1]) == 0x8b;
}

Status gunzip(std::string_view compressed, const char* name, size_t max_bytes, std::string* out,
              Diagnostics& diag) {
  out->clear();
  z_stream stream{};
  if (inflateInit2(&stream, 16 + MAX_WBITS) != Z_OK) {
    return diag.fail(Status::kOutOfMemory, "%s: zlib could not start inflating", name);
  }
  size_t consumed = 0;
  int result = Z_OK;
  // Members follow one another (pigz and concatenated files); each ends with Z_STREAM_END.
  while (consumed < compressed.size()) {
    const size_t chunk = std::min<size_t>(compressed.size() - consumed, UINT_MAX);
    stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(compressed.data() + consumed));
    stream.avail_in = static_cast<uInt>(chunk);
    do {
      if (out->size() >= max_bytes) {
        inflateEnd(&stream);
        out->clear();
        return diag.fail(Status::kUnsupported,
                         "%s: the gzip data inflate to more than %zu bytes (the limit)", name,
                         max_bytes);
      }
      const size_t before = out->size();
      const size_t grow = std::min<size_t>(
          {max_bytes - before, size_t{1} << 24, std::max<size_t>(before, 1 << 16)});
      out->resize(before + grow);
      stream.next_out = reinterpret_cast<Bytef*>(out->data() + before);
      stream.avail_out = static_cast<uInt>(grow);
      result = inflate(&stream, Z_NO_FLUSH);
      out->resize(before + grow - stream.avail_out);
      if (result == Z_STREAM_END || result == Z_BUF_ERROR) break;  // BUF_ERROR: input ran out
      if (result != Z_OK) {
        inflateEnd(&stream);
        out->clear();
        return diag.fail(Status::kMalformed, "%s: corrupt gzip data (%s)", name,
                         stream.msg != nullptr ? stream.msg : "inflate failed");
      }
    } while (stream.avail_in > 0 || stream.avail_out == 0);
    consumed += chunk - stream.avail_in;
    if (result != Z_STREAM_END) break;
    // Padding of zero bytes after the last member is tolerated (some tools write it).
    const std::string_view rest = compressed.substr(consumed);
    if (rest.find_first_not_of('\0') == std::string_view::npos) {
      consumed = compressed.size();
      break;
    }
    inflateReset(&stream);
  }
  inflateEnd(&stream);
  if (result != Z_STREAM_END) {
    out->clear();
    return diag.fail(Status::kMalformed, "%s: the gzip data end early (truncated after %zu bytes)",
                     name, compressed.size());
  }
  return Status::kOk;
}

Status gzip_bytes(std::string_view bytes, std::string* out, Diagnostics& diag) {
  z_stream stream{};
  if (deflateInit2(&stream, Z_DEFAULT_COMPRESSION, Z_DEFLATED, 16 + MAX_WBITS, 8,
                   Z_DEFAULT_STRATEGY) != Z_OK) {
    return diag.fail(Status::kOutOfMemory, "gzip: zlib could not start deflating");
  }
  out->resize(deflateBound(&stream, bytes.size()) + 64);
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
  stream.avail_in = static_cast<uInt>(bytes.size());
  stream.next_out = reinterpret_cast<Bytef*>(out->data());
  stream.avail_out = static_cast<uInt>(out->size());
  const int result = deflate(&stream, Z_FINISH);
  const size_t written = out->size() - stream.avail_out;
  deflateEnd(&stream);
  if (result != Z_STREAM_END || bytes.size() > UINT_MAX) {
    return diag.fail(Status::kUnsupported, "gzip: cannot deflate %zu bytes in one piece",
                     bytes.size());
  }
  out->resize(written);
  return Status::kOk;
}

}  // namespace ssm
