#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>

#include "core/file_io.h"
#include "core/result.h"
#include "core/zlib_inflate.h"
#include "image/image.h"

namespace ssm {
namespace {

using u64 = unsigned long long;

// The text header is small; a file without ElementDataFile in its first 1 MiB is not one.
constexpr size_t kMaxHeaderBytes = 1 << 20;
constexpr size_t kMaxChannels = 1024;
constexpr uint64_t kMaxAxisSize = uint64_t{1} << 31;

struct TypeInfo {
  const char* name;
  PixelType type;
  size_t size;
};

constexpr TypeInfo kTypes[] = {
    {"MET_CHAR", PixelType::kInt8, 1},     {"MET_UCHAR", PixelType::kUInt8, 1},
    {"MET_SHORT", PixelType::kInt16, 2},   {"MET_USHORT", PixelType::kUInt16, 2},
    {"MET_INT", PixelType::kInt32, 4},     {"MET_UINT", PixelType::kUInt32, 4},
    {"MET_FLOAT", PixelType::kFloat32, 4}, {"MET_DOUBLE", PixelType::kFloat64, 8},
};

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

std::string_view trim(std::string_view text) {
  while (!text.empty() && is_space(text.front())) text.remove_prefix(1);
  while (!text.empty() && is_space(text.back())) text.remove_suffix(1);
  return text;
}

class MetaImageReader {
 public:
  MetaImageReader(const char* path, Image* out, Diagnostics& diag, const ImageReadOptions& options,
                  ImageReadReport* report)
      : path_(path), out_(out), diag_(diag), options_(options), report_(report) {}

  Status read();

 private:
  Status fail_key(std::string_view key, std::string_view value, const char* why,
                  Status code = Status::kMalformed) {
    return diag_.fail(code, "%s: line %zu '%.*s = %.*s': %s", path_, line_,
                      static_cast<int>(std::min<size_t>(key.size(), 60)), key.data(),
                      static_cast<int>(std::min<size_t>(value.size(), 80)), value.data(), why);
  }
  Status numbers(std::string_view key, std::string_view value, size_t count, double* out);
  Status boolean(std::string_view key, std::string_view value, bool* out);
  Status header_line(std::string_view key, std::string_view value);
  Status convert(std::string_view pixels);

  const char* path_;
  Image* out_;
  Diagnostics& diag_;
  const ImageReadOptions& options_;
  ImageReadReport* report_;
  size_t line_ = 0;
  bool have_object_type_ = false, have_dims_ = false, have_size_ = false, have_type_ = false;
  bool binary_ = true, big_endian_ = false, compressed_ = false;
  bool have_compressed_size_ = false;
  uint64_t compressed_size_ = 0;
  size_t type_size_ = 0;
  std::string data_file_;
  std::string_view spacing_, origin_, matrix_, dim_size_;  // parsed once NDims is known
  size_t spacing_line_ = 0, origin_line_ = 0, matrix_line_ = 0, dim_size_line_ = 0;
};

Status MetaImageReader::numbers(std::string_view key, std::string_view value, size_t count,
                                double* out) {
  size_t i = 0;
  size_t k = 0;
  while (k < value.size()) {
    while (k < value.size() && is_space(value[k])) ++k;
    if (k >= value.size()) break;
    size_t j = k;
    while (j < value.size() && !is_space(value[j])) ++j;
    if (i == count) return fail_key(key, value, "too many numbers for NDims");
    const char* begin = value.data() + k;
    if (*begin == '+') ++begin;
    const auto [end, error] = std::from_chars(begin, value.data() + j, out[i]);
    if (error != std::errc() || end != value.data() + j) {
      return fail_key(key, value, "not a number");
    }
    if (!std::isfinite(out[i]))
      return fail_key(key, value, "not a finite number", Status::kNonFinite);
    ++i;
    k = j;
  }
  if (i != count) return fail_key(key, value, "too few numbers for NDims");
  return Status::kOk;
}

Status MetaImageReader::boolean(std::string_view key, std::string_view value, bool* out) {
  std::string lower(value);
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower == "true" || lower == "1") {
    *out = true;
  } else if (lower == "false" || lower == "0") {
    *out = false;
  } else {
    return fail_key(key, value, "expected True or False");
  }
  return Status::kOk;
}

Status MetaImageReader::header_line(std::string_view key, std::string_view value) {
  if (key == "ObjectType") {
    if (value != "Image") {
      return fail_key(key, value, "only ObjectType = Image is read", Status::kUnsupported);
    }
    have_object_type_ = true;
  } else if (key == "NDims") {
    double d = 0;
    SSM_TRY(numbers(key, value, 1, &d));
    if (d != 2 && d != 3) {
      return fail_key(key, value, "only 2-D and 3-D images are read", Status::kUnsupported);
    }
    out_->dimension = static_cast<int>(d);
    have_dims_ = true;
  } else if (key == "DimSize") {
    dim_size_ = value;
    dim_size_line_ = line_;
    have_size_ = true;
  } else if (key == "ElementSpacing") {
    spacing_ = value;
    spacing_line_ = line_;
  } else if (key == "Offset" || key == "Origin" || key == "Position") {
    origin_ = value;
    origin_line_ = line_;
  } else if (key == "TransformMatrix" || key == "Rotation" || key == "Orientation") {
    matrix_ = value;
    matrix_line_ = line_;
  } else if (key == "ElementNumberOfChannels") {
    double d = 0;
    SSM_TRY(numbers(key, value, 1, &d));
    if (!(d >= 1 && d <= kMaxChannels) || d != std::floor(d)) {
      return fail_key(key, value, "channels must be 1 to 1024");
    }
    out_->channels = static_cast<int>(d);
  } else if (key == "ElementType") {
    for (const TypeInfo& t : kTypes) {
      if (value == t.name) {
        out_->stored_type = t.type;
        type_size_ = t.size;
        have_type_ = true;
      }
    }
    if (!have_type_) {
      return fail_key(key, value,
                      "element type not read (MET_CHAR, MET_UCHAR, MET_SHORT, "
                      "MET_USHORT, MET_INT, MET_UINT, MET_FLOAT, MET_DOUBLE)",
                      Status::kUnsupported);
    }
  } else if (key == "BinaryData") {
    SSM_TRY(boolean(key, value, &binary_));
    if (!binary_) {
      return fail_key(key, value, "ascii pixel data is not read", Status::kUnsupported);
    }
  } else if (key == "BinaryDataByteOrderMSB" || key == "ElementByteOrderMSB") {
    SSM_TRY(boolean(key, value, &big_endian_));
  } else if (key == "CompressedData") {
    SSM_TRY(boolean(key, value, &compressed_));
  } else if (key == "CompressedDataSize") {
    double d = 0;
    SSM_TRY(numbers(key, value, 1, &d));
    // Beyond 2^53 a double holds no exact byte count (and the cast would overflow).
    if (d < 0 || d != std::floor(d) || d > 9007199254740992.0) {
      return fail_key(key, value, "not a byte count");
    }
    compressed_size_ = static_cast<uint64_t>(d);
    have_compressed_size_ = true;
  } else if (key == "HeaderSize") {
    if (value != "0") {
      return fail_key(key, value, "only HeaderSize = 0 is read", Status::kUnsupported);
    }
  } else if (key == "ElementDataFile") {
    data_file_ = std::string(value);
  } else {
    // Descriptive keys (CenterOfRotation, AnatomicalOrientation, ElementSize, Comment, ...) and
    // ITK metadata-dictionary entries, which it writes as extra keys.
    if (report_ != nullptr) ++report_->ignored_keys;
  }
  return Status::kOk;
}

template <typename T>
T load(const uint8_t* p, bool big_endian) {
  uint8_t bytes[sizeof(T)];
  for (size_t i = 0; i < sizeof(T); ++i) bytes[i] = p[big_endian ? sizeof(T) - 1 - i : i];
  // Assemble little-endian bytes into the host value.
  T value;
  if constexpr (sizeof(T) == 1) {
    std::memcpy(&value, bytes, 1);
  } else {
    uint64_t bits = 0;
    for (size_t i = 0; i < sizeof(T); ++i) bits |= uint64_t{bytes[i]} << (8 * i);
    if constexpr (sizeof(T) == 2) {
      const uint16_t b = static_cast<uint16_t>(bits);
      std::memcpy(&value, &b, 2);
    } else if constexpr (sizeof(T) == 4) {
      const uint32_t b = static_cast<uint32_t>(bits);
      std::memcpy(&value, &b, 4);
    } else {
      std::memcpy(&value, &bits, 8);
    }
  }
  return value;
}

Status MetaImageReader::convert(std::string_view pixels) {
  const size_t count = out_->pixel_count() * static_cast<size_t>(out_->channels);
  out_->values.resize(count);
  const uint8_t* p = reinterpret_cast<const uint8_t*>(pixels.data());
  float* v = out_->values.data();
  const bool be = big_endian_;
  switch (out_->stored_type) {
    case PixelType::kInt8:
      for (size_t i = 0; i < count; ++i) v[i] = load<int8_t>(p + i, be);
      break;
    case PixelType::kUInt8:
      for (size_t i = 0; i < count; ++i) v[i] = load<uint8_t>(p + i, be);
      break;
    case PixelType::kInt16:
      for (size_t i = 0; i < count; ++i) v[i] = load<int16_t>(p + 2 * i, be);
      break;
    case PixelType::kUInt16:
      for (size_t i = 0; i < count; ++i) v[i] = load<uint16_t>(p + 2 * i, be);
      break;
    case PixelType::kInt32:
      for (size_t i = 0; i < count; ++i) v[i] = static_cast<float>(load<int32_t>(p + 4 * i, be));
      break;
    case PixelType::kUInt32:
      for (size_t i = 0; i < count; ++i) v[i] = static_cast<float>(load<uint32_t>(p + 4 * i, be));
      break;
    case PixelType::kFloat32:
      for (size_t i = 0; i < count; ++i) v[i] = load<float>(p + 4 * i, be);
      break;
    case PixelType::kFloat64:
      for (size_t i = 0; i < count; ++i) v[i] = static_cast<float>(load<double>(p + 8 * i, be));
      break;
  }
  if (!options_.allow_non_finite) {
    for (size_t i = 0; i < count; ++i) {
      if (!std::isfinite(v[i])) {
        const size_t pixel = i / static_cast<size_t>(out_->channels);
        const size_t x = pixel % out_->size[0];
        const size_t y = pixel / out_->size[0] % out_->size[1];
        const size_t z = pixel / out_->size[0] / out_->size[1];
        return diag_.fail(
            Status::kNonFinite, "%s: pixel (%zu, %zu, %zu) channel %zu is %g (non-finite; %s)",
            path_, x, y, z, i % static_cast<size_t>(out_->channels), static_cast<double>(v[i]),
            out_->stored_type == PixelType::kFloat64 ? "or beyond float range" : "not allowed");
      }
    }
  }
  return Status::kOk;
}

Status MetaImageReader::read() {
  std::string bytes;
  SSM_TRY(read_whole_file(path_, &bytes, diag_));
  if (bytes.empty()) return diag_.fail(Status::kMalformed, "%s: the file is empty", path_);
  size_t pos = 0;
  bool done = false;
  while (!done) {
    if (pos >= bytes.size() || pos > kMaxHeaderBytes) {
      return diag_.fail(Status::kMalformed,
                        "%s: no ElementDataFile line %s (not a MetaImage header, or truncated?)",
                        path_, pos > kMaxHeaderBytes ? "in the first 1 MiB" : "before the end");
    }
    const size_t end = bytes.find('\n', pos);
    const size_t stop = end == std::string::npos ? bytes.size() : end;
    const std::string_view line = trim(std::string_view(bytes).substr(pos, stop - pos));
    pos = end == std::string::npos ? bytes.size() : end + 1;
    ++line_;
    if (line.empty()) continue;
    const size_t equals = line.find('=');
    if (equals == std::string_view::npos) {
      return diag_.fail(Status::kMalformed,
                        "%s: line %zu '%.*s': expected 'Key = Value' (not a "
                        "MetaImage header?)",
                        path_, line_, static_cast<int>(std::min<size_t>(line.size(), 60)),
                        line.data());
    }
    const std::string_view key = trim(line.substr(0, equals));
    const std::string_view value = trim(line.substr(equals + 1));
    if (line_ == 1 && key != "ObjectType" && key != "NDims" && key != "Comment") {
      // Not strictly required by MetaIO, but every writer starts so; catches other files early.
      for (char c : key) {
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') {
          return diag_.fail(Status::kMalformed, "%s: not a MetaImage header", path_);
        }
      }
    }
    SSM_TRY(header_line(key, value));
    done = key == "ElementDataFile";
  }
  const auto missing = [&](const char* key) {
    return diag_.fail(Status::kMalformed, "%s: the header has no %s", path_, key);
  };
  if (!have_object_type_) return missing("ObjectType");
  if (!have_dims_) return missing("NDims");
  if (!have_size_) return missing("DimSize");
  if (!have_type_) return missing("ElementType");
  const size_t n = static_cast<size_t>(out_->dimension);
  double values[9];
  line_ = dim_size_line_;
  SSM_TRY(numbers("DimSize", dim_size_, n, values));
  out_->size[2] = 1;
  for (size_t a = 0; a < n; ++a) {
    if (!(values[a] >= 1 && values[a] <= static_cast<double>(kMaxAxisSize)) ||
        values[a] != std::floor(values[a])) {
      return fail_key("DimSize", dim_size_, "sizes must be whole numbers from 1 to 2^31");
    }
    out_->size[a] = static_cast<size_t>(values[a]);
  }
  if (!spacing_.empty()) {
    line_ = spacing_line_;
    SSM_TRY(numbers("ElementSpacing", spacing_, n, values));
    for (size_t a = 0; a < n; ++a) {
      if (!(values[a] > 0)) return fail_key("ElementSpacing", spacing_, "spacing must be > 0");
      out_->spacing[a] = values[a];
    }
  }
  if (!origin_.empty()) {
    line_ = origin_line_;
    SSM_TRY(numbers("Offset", origin_, n, values));
    for (size_t a = 0; a < n; ++a) out_->origin[a] = values[a];
  }
  if (!matrix_.empty()) {
    line_ = matrix_line_;
    SSM_TRY(numbers("TransformMatrix", matrix_, n * n, values));
    for (size_t a = 0; a < n; ++a) {
      for (size_t c = 0; c < n; ++c) out_->axis[a][c] = values[a * n + c];
    }
  }

  // Where the pixels are.
  std::string external;
  std::string_view data;
  if (data_file_ == "LOCAL") {
    data = std::string_view(bytes).substr(pos);
  } else if (data_file_.empty() || data_file_ == "LIST" ||
             data_file_.find('%') != std::string::npos ||
             data_file_.find(' ') != std::string::npos) {
    return diag_.fail(Status::kUnsupported,
                      "%s: ElementDataFile = %.80s: only LOCAL or one data file is read", path_,
                      data_file_.c_str());
  } else {
    std::string data_path = data_file_;
    if (data_file_[0] != '/') {
      const std::string header_path(path_);
      const size_t slash = header_path.rfind('/');
      data_path = (slash == std::string::npos ? std::string() : header_path.substr(0, slash + 1)) +
                  data_file_;
    }
    Diagnostics inner;
    if (read_whole_file(data_path.c_str(), &external, inner) != Status::kOk) {
      return diag_.fail(inner.code(), "%s: ElementDataFile: %s", path_, inner.message());
    }
    data = external;
    if (report_ != nullptr) report_->separate_data_file = true;
  }

  // Each size is at most 2^31, so the first product fits; the second is checked.
  const uint64_t limit = UINT64_MAX / (kMaxChannels * 8);
  const uint64_t plane = uint64_t{out_->size[0]} * out_->size[1];
  if (plane > limit / out_->size[2]) {
    line_ = dim_size_line_;
    return fail_key("DimSize", dim_size_, "too many pixels");
  }
  const uint64_t pixels = plane * out_->size[2];
  const uint64_t needed = pixels * static_cast<uint64_t>(out_->channels) * type_size_;
  if (compressed_) {
    if (have_compressed_size_ && compressed_size_ != data.size()) {
      return diag_.fail(Status::kMalformed,
                        "%s: CompressedDataSize = %llu but %zu bytes of data follow (truncated?)",
                        path_, static_cast<u64>(compressed_size_), data.size());
    }
    if (needed > max_inflated_size(data.size())) {
      return diag_.fail(Status::kMalformed,
                        "%s: DimSize and ElementType need %llu bytes, more than %zu compressed "
                        "bytes can hold (truncated?)",
                        path_, static_cast<u64>(needed), data.size());
    }
    std::string inflated(static_cast<size_t>(needed), '\0');
    char what[600];
    std::snprintf(what, sizeof what, "%s: pixel data", path_);
    SSM_TRY(inflate_exactly(data, reinterpret_cast<uint8_t*>(inflated.data()), inflated.size(),
                            what, diag_));
    SSM_TRY(convert(inflated));
  } else {
    if (data.size() < needed) {
      return diag_.fail(Status::kMalformed,
                        "%s: DimSize and ElementType need %llu bytes of pixel data but %zu follow "
                        "(truncated?)",
                        path_, static_cast<u64>(needed), data.size());
    }
    if (data.size() > needed) {
      return diag_.fail(Status::kMalformed, "%s: %llu bytes after the %llu bytes of pixel data",
                        path_, static_cast<u64>(data.size() - needed), static_cast<u64>(needed));
    }
    SSM_TRY(convert(data));
  }
  if (report_ != nullptr) {
    report_->compressed = compressed_;
    report_->big_endian = big_endian_;
  }
  return Status::kOk;
}

}  // namespace

const char* metaimage_type_name(PixelType type) {
  for (const TypeInfo& t : kTypes) {
    if (t.type == type) return t.name;
  }
  return "MET_OTHER";
}

Status read_metaimage(const char* path, Image* out, Diagnostics& diag,
                      const ImageReadOptions& options, ImageReadReport* report) {
  if (path == nullptr || out == nullptr) {
    return diag.fail(Status::kNullArgument, "read_metaimage: %s is null",
                     path == nullptr ? "path" : "out");
  }
  out->clear();
  ImageReadReport local;
  MetaImageReader reader(path, out, diag, options, &local);
  const Status status = reader.read();
  if (status != Status::kOk) {
    out->clear();
    return status;
  }
  if (report != nullptr) *report = local;
  return Status::kOk;
}

}  // namespace ssm
