// NRRD reader (volume_io.h has the format as read). The header is text: "field: value" lines
// after the magic line, up to a blank line (attached data) or the end (detached data).
#include <algorithm>
#include <charconv>
#include <cmath>
#include <string>
#include <vector>

#include "core/file_io.h"
#include "core/result.h"
#include "image/volume_codec.h"
#include "image/volume_io.h"

namespace ssm {
namespace {

constexpr size_t kMaxHeaderBytes = 1 << 20;
constexpr uint64_t kMaxAxisSize = uint64_t{1} << 31;
constexpr size_t kMaxVolumeBytes = size_t{1} << 32;

std::string_view trim(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t' || text.front() == '\r')) {
    text.remove_prefix(1);
  }
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t' || text.back() == '\r')) {
    text.remove_suffix(1);
  }
  return text;
}

int shown(std::string_view text) { return static_cast<int>(std::min<size_t>(text.size(), 60)); }

struct TypeName {
  const char* name;
  PixelType type;
};
constexpr TypeName kTypes[] = {
    {"signed char", PixelType::kInt8},
    {"int8", PixelType::kInt8},
    {"int8_t", PixelType::kInt8},
    {"uchar", PixelType::kUInt8},
    {"unsigned char", PixelType::kUInt8},
    {"uint8", PixelType::kUInt8},
    {"uint8_t", PixelType::kUInt8},
    {"short", PixelType::kInt16},
    {"short int", PixelType::kInt16},
    {"signed short", PixelType::kInt16},
    {"signed short int", PixelType::kInt16},
    {"int16", PixelType::kInt16},
    {"int16_t", PixelType::kInt16},
    {"ushort", PixelType::kUInt16},
    {"unsigned short", PixelType::kUInt16},
    {"unsigned short int", PixelType::kUInt16},
    {"uint16", PixelType::kUInt16},
    {"uint16_t", PixelType::kUInt16},
    {"int", PixelType::kInt32},
    {"signed int", PixelType::kInt32},
    {"int32", PixelType::kInt32},
    {"int32_t", PixelType::kInt32},
    {"uint", PixelType::kUInt32},
    {"unsigned int", PixelType::kUInt32},
    {"uint32", PixelType::kUInt32},
    {"uint32_t", PixelType::kUInt32},
    {"float", PixelType::kFloat32},
    {"double", PixelType::kFloat64},
};

// Whitespace-separated tokens.
std::vector<std::string_view> words(std::string_view text) {
  std::vector<std::string_view> out;
  size_t pos = 0;
  while (pos < text.size()) {
    while (pos < text.size() && (text[pos] == ' ' || text[pos] == '\t')) ++pos;
    const size_t start = pos;
    while (pos < text.size() && text[pos] != ' ' && text[pos] != '\t') ++pos;
    if (pos > start) out.push_back(text.substr(start, pos - start));
  }
  return out;
}

bool parse_double(std::string_view text, double* value) {
  text = trim(text);
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), *value);
  return ec == std::errc() && ptr == text.data() + text.size() && std::isfinite(*value);
}

// "(a,b,c)" -> 3 numbers (or 2); "none" -> false with *none set.
bool parse_vector(std::string_view text, double* v, size_t n, bool* none) {
  *none = text == "none";
  if (*none) return false;
  if (text.size() < 2 || text.front() != '(' || text.back() != ')') return false;
  text = text.substr(1, text.size() - 2);
  for (size_t i = 0; i < n; ++i) {
    const size_t comma = i + 1 < n ? text.find(',') : text.size();
    if (comma == std::string_view::npos) return false;
    if (!parse_double(text.substr(0, comma), &v[i])) return false;
    text = i + 1 < n ? text.substr(comma + 1) : std::string_view();
  }
  return true;
}

// Vector tokens may contain spaces after commas: "(1, 0, 0) (0, 1, 0)". Split on ')' instead.
std::vector<std::string_view> vector_tokens(std::string_view text) {
  std::vector<std::string_view> out;
  size_t pos = 0;
  while (pos < text.size()) {
    while (pos < text.size() && (text[pos] == ' ' || text[pos] == '\t')) ++pos;
    if (pos >= text.size()) break;
    size_t stop;
    if (text[pos] == '(') {
      stop = text.find(')', pos);
      stop = stop == std::string_view::npos ? text.size() : stop + 1;
    } else {
      stop = pos;
      while (stop < text.size() && text[stop] != ' ' && text[stop] != '\t') ++stop;
    }
    out.push_back(text.substr(pos, stop - pos));
    pos = stop;
  }
  return out;
}

std::string without_spaces(std::string_view text) {
  std::string out;
  for (const char c : text) {
    if (c != ' ' && c != '\t') out += c;
  }
  return out;
}

}  // namespace

Status parse_nrrd(std::string_view bytes, const char* name, const std::string& directory,
                  Image* out, Diagnostics& diag, const ImageReadOptions& options) {
  out->clear();
  if (bytes.size() < 8 || bytes.substr(0, 7) != "NRRD000" || bytes[7] < '1' || bytes[7] > '5') {
    return diag.fail(Status::kMalformed,
                     "%s: does not start with 'NRRD0001'..'NRRD0005' (not a NRRD file)", name);
  }
  size_t pos = bytes.find('\n');
  if (pos == std::string_view::npos) {
    return diag.fail(Status::kMalformed, "%s: the header has only the magic line", name);
  }
  ++pos;
  PixelType type = PixelType::kFloat32;
  bool have_type = false, big_endian = false, have_endian = false, have_sizes = false;
  int dimension = 0;
  uint64_t sizes[4] = {1, 1, 1, 1};
  double spacings[4] = {1, 1, 1, 1};
  bool have_spacings = false, have_directions = false, channel_axis_none = false;
  double directions[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  double origin[3] = {0, 0, 0};
  int space_dimension = 0;
  int flip_x = 1, flip_y = 1;
  std::string_view encoding, data_file;
  size_t line_number = 1, data_start = std::string_view::npos;
  std::string_view kinds;
  while (pos < bytes.size()) {
    if (pos > kMaxHeaderBytes) {
      return diag.fail(Status::kMalformed, "%s: no end of the header in its first 1 MiB", name);
    }
    const size_t stop = std::min(bytes.find('\n', pos), bytes.size());
    const std::string_view line = trim(bytes.substr(pos, stop - pos));
    pos = stop + 1;
    ++line_number;
    if (line.empty()) {
      data_start = std::min(pos, bytes.size());
      break;
    }
    if (line.front() == '#') continue;
    if (line.find(":=") != std::string_view::npos) continue;  // key/value pair
    const size_t colon = line.find(": ");
    if (colon == std::string_view::npos) {
      return diag.fail(Status::kMalformed, "%s: header line %zu '%.*s': expected 'field: value'",
                       name, line_number, shown(line), line.data());
    }
    const std::string_view field = line.substr(0, colon);
    const std::string_view value = trim(line.substr(colon + 2));
    auto bad = [&](const char* why) {
      return diag.fail(Status::kMalformed, "%s: header line %zu '%.*s: %.*s': %s", name,
                       line_number, shown(field), field.data(), shown(value), value.data(), why);
    };
    if (field == "type") {
      have_type = false;
      for (const TypeName& t : kTypes) {
        if (value == t.name) {
          type = t.type;
          have_type = true;
        }
      }
      if (!have_type) {
        return diag.fail(Status::kUnsupported,
                         "%s: header line %zu: type '%.*s' (read: int8 .. uint32, float, double)",
                         name, line_number, shown(value), value.data());
      }
    } else if (field == "dimension") {
      const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), dimension);
      if (ec != std::errc() || ptr != value.data() + value.size()) return bad("not an integer");
      if (dimension < 2 || dimension > 4) {
        return diag.fail(Status::kUnsupported,
                         "%s: dimension %d (read: 2, 3, or 4 with the "
                         "channels first)",
                         name, dimension);
      }
    } else if (field == "sizes") {
      const std::vector<std::string_view> w = words(value);
      if (dimension == 0) return bad("comes before 'dimension'");
      if (static_cast<int>(w.size()) != dimension) return bad("needs one size per dimension");
      for (size_t i = 0; i < w.size(); ++i) {
        const auto [ptr, ec] = std::from_chars(w[i].data(), w[i].data() + w[i].size(), sizes[i]);
        if (ec != std::errc() || ptr != w[i].data() + w[i].size() || sizes[i] < 1 ||
            sizes[i] >= kMaxAxisSize) {
          return bad("a size is not an integer in [1, 2^31)");
        }
      }
      have_sizes = true;
    } else if (field == "spacings") {
      const std::vector<std::string_view> w = words(value);
      if (dimension == 0) return bad("comes before 'dimension'");
      if (static_cast<int>(w.size()) != dimension) return bad("needs one spacing per dimension");
      for (size_t i = 0; i < w.size(); ++i) {
        if (w[i] == "nan" || w[i] == "NaN") continue;  // a non-spatial axis
        if (!parse_double(w[i], &spacings[i]) || !(spacings[i] > 0)) {
          return bad("a spacing is not a positive number");
        }
      }
      have_spacings = true;
    } else if (field == "space") {
      if (value == "left-posterior-superior" || value == "LPS") {
        space_dimension = 3;
      } else if (value == "right-anterior-superior" || value == "RAS") {
        space_dimension = 3;
        flip_x = flip_y = -1;
      } else if (value == "left-anterior-superior" || value == "LAS") {
        space_dimension = 3;
        flip_y = -1;
      } else {
        space_dimension = 3;  // scanner-xyz, 3D-right-handed, ...: taken as they are
      }
    } else if (field == "space dimension") {
      const auto [ptr, ec] =
          std::from_chars(value.data(), value.data() + value.size(), space_dimension);
      if (ec != std::errc() || ptr != value.data() + value.size() || space_dimension < 2 ||
          space_dimension > 3) {
        return bad("expected 2 or 3");
      }
    } else if (field == "space directions") {
      if (dimension == 0 || space_dimension == 0) return bad("comes before 'dimension'/'space'");
      const std::vector<std::string_view> tokens = vector_tokens(value);
      if (static_cast<int>(tokens.size()) != dimension) return bad("needs one per dimension");
      int spatial = 0;
      for (size_t i = 0; i < tokens.size(); ++i) {
        double v[3] = {0, 0, 0};
        bool none = false;
        const std::string token = without_spaces(tokens[i]);
        if (!parse_vector(token, v, static_cast<size_t>(space_dimension), &none)) {
          if (none && i == 0 && dimension == 4) {
            channel_axis_none = true;
            continue;
          }
          return bad(none ? "'none' only for the first (channel) axis of a 4-D image"
                          : "a direction is not '(x,y[,z])' with finite numbers");
        }
        if (spatial >= 3) return bad("more than three spatial directions");
        for (int c = 0; c < 3; ++c) directions[spatial][c] = v[c];
        ++spatial;
      }
      have_directions = true;
    } else if (field == "space origin") {
      if (space_dimension == 0) return bad("comes before 'space'");
      bool none = false;
      const std::string token = without_spaces(value);
      if (!parse_vector(token, origin, static_cast<size_t>(space_dimension), &none)) {
        return bad("expected '(x,y[,z])' with finite numbers");
      }
    } else if (field == "encoding") {
      encoding = value;
    } else if (field == "endian") {
      if (value == "little") {
        big_endian = false;
      } else if (value == "big") {
        big_endian = true;
      } else {
        return bad("expected 'little' or 'big'");
      }
      have_endian = true;
    } else if (field == "data file" || field == "datafile") {
      data_file = value;
    } else if (field == "line skip" || field == "lineskip" || field == "byte skip" ||
               field == "byteskip") {
      if (value != "0") {
        return diag.fail(Status::kUnsupported, "%s: header line %zu: %.*s %.*s (read: 0)", name,
                         line_number, shown(field), field.data(), shown(value), value.data());
      }
    } else if (field == "kinds") {
      kinds = value;
    }  // content, centers, units, labels, min, max, measurement frame, ...: descriptive
  }
  if (!have_type) return diag.fail(Status::kMalformed, "%s: the header has no 'type'", name);
  if (dimension == 0)
    return diag.fail(Status::kMalformed, "%s: the header has no 'dimension'", name);
  if (!have_sizes) return diag.fail(Status::kMalformed, "%s: the header has no 'sizes'", name);
  if (encoding.empty()) {
    return diag.fail(Status::kMalformed, "%s: the header has no 'encoding'", name);
  }
  const bool gzip = encoding == "gzip" || encoding == "gz";
  const bool ascii = encoding == "ascii" || encoding == "text" || encoding == "txt";
  if (!gzip && !ascii && encoding != "raw") {
    return diag.fail(Status::kUnsupported, "%s: encoding '%.*s' (read: raw, gzip, ascii)", name,
                     shown(encoding), encoding.data());
  }
  const size_t element = pixel_type_bytes(type);
  if (!ascii && element > 1 && !have_endian) {
    return diag.fail(Status::kMalformed, "%s: the header has no 'endian' for %zu-byte values", name,
                     element);
  }
  // Channels: the first of four axes.
  const int spatial_axes = dimension == 4 ? 3 : dimension;
  const int first = dimension == 4 ? 1 : 0;
  if (dimension == 4 && have_directions && !channel_axis_none) {
    return diag.fail(Status::kMalformed,
                     "%s: a 4-D image needs 'none' as the first space direction (the channels)",
                     name);
  }
  (void)kinds;
  Image image;
  image.dimension = spatial_axes == 2 ? 2 : 3;
  image.channels = dimension == 4 ? static_cast<int>(sizes[0]) : 1;
  if (image.channels > 1024) {
    return diag.fail(Status::kUnsupported, "%s: %d channels (at most 1024)", name, image.channels);
  }
  for (int a = 0; a < 3; ++a) {
    image.size[a] = a < spatial_axes ? static_cast<size_t>(sizes[first + a]) : 1;
  }
  for (int a = 0; a < 3; ++a) {
    if (have_directions && a < spatial_axes) {
      double length = 0;
      for (int c = 0; c < 3; ++c) length += directions[a][c] * directions[a][c];
      length = std::sqrt(length);
      if (!(length > 0)) {
        return diag.fail(Status::kMalformed, "%s: space direction %d has length 0", name, a);
      }
      image.spacing[a] = length;
      image.axis[a][0] = flip_x * directions[a][0] / length;
      image.axis[a][1] = flip_y * directions[a][1] / length;
      image.axis[a][2] = directions[a][2] / length;
    } else if (have_spacings && a < spatial_axes) {
      image.spacing[a] = spacings[first + a];
    }
  }
  image.origin[0] = flip_x * origin[0];
  image.origin[1] = flip_y * origin[1];
  image.origin[2] = origin[2];
  image.stored_type = type;

  // The data: attached after the blank line, or in the named file.
  std::string detached;
  std::string_view data;
  if (!data_file.empty()) {
    if (data_file.substr(0, 4) == "LIST" || data_file.find('%') != std::string_view::npos ||
        words(data_file).size() != 1) {
      return diag.fail(Status::kUnsupported,
                       "%s: data file '%.*s' (read: one file; not LIST or a pattern)", name,
                       shown(data_file), data_file.data());
    }
    if (directory.empty() && data_file.front() != '/') {
      return diag.fail(Status::kUnsupported,
                       "%s: a detached data file ('%.*s') but no directory to look in", name,
                       shown(data_file), data_file.data());
    }
    const std::string path = data_file.front() == '/' ? std::string(data_file)
                                                      : directory + "/" + std::string(data_file);
    if (read_whole_file(path.c_str(), &detached, diag) != Status::kOk) {
      return diag.add_context("%s: data file: ", name);
    }
    data = detached;
  } else {
    if (data_start == std::string_view::npos) {
      return diag.fail(Status::kMalformed,
                       "%s: no blank line ends the header and no 'data file' is named", name);
    }
    data = bytes.substr(data_start);
  }
  const uint64_t count =
      static_cast<uint64_t>(image.pixel_count()) * static_cast<uint64_t>(image.channels);
  if (count > kMaxVolumeBytes / element) {
    return diag.fail(Status::kUnsupported, "%s: %llu values are more than 4 GiB", name,
                     static_cast<unsigned long long>(count));
  }
  std::string inflated;
  if (gzip) {
    SSM_TRY(gunzip(data, name, static_cast<size_t>(count) * element + 1, &inflated, diag));
    data = inflated;
  }
  image.values.resize(static_cast<size_t>(count));
  if (ascii) {
    const std::vector<std::string_view> w = [&] {
      std::vector<std::string_view> out_words;
      size_t p = 0;
      while (p < data.size() && out_words.size() <= count) {
        while (p < data.size() && (data[p] == ' ' || data[p] == '\t' || data[p] == '\n' ||
                                   data[p] == '\r' || data[p] == ',')) {
          ++p;
        }
        const size_t s = p;
        while (p < data.size() && data[p] != ' ' && data[p] != '\t' && data[p] != '\n' &&
               data[p] != '\r' && data[p] != ',') {
          ++p;
        }
        if (p > s) out_words.push_back(data.substr(s, p - s));
      }
      return out_words;
    }();
    if (w.size() != count) {
      return diag.fail(Status::kMalformed, "%s: the header says %llu values, the ascii data %s %zu",
                       name, static_cast<unsigned long long>(count),
                       w.size() > count ? "have more than" : "have", w.size());
    }
    for (size_t i = 0; i < w.size(); ++i) {
      double v = 0;
      if (!parse_double(w[i], &v)) {
        return diag.fail(Status::kMalformed, "%s: ascii value %zu '%.*s' is not a finite number",
                         name, i, shown(w[i]), w[i].data());
      }
      image.values[i] = static_cast<float>(v);
    }
  } else {
    if (data.size() != count * element) {
      return diag.fail(Status::kMalformed,
                       "%s: the header says %llu values of %zu bytes, the %s data have %zu bytes",
                       name, static_cast<unsigned long long>(count), element,
                       gzip ? "inflated" : "raw", data.size());
    }
    SSM_TRY(decode_pixels(reinterpret_cast<const uint8_t*>(data.data()), count, type, big_endian,
                          options.allow_non_finite, name, image.values.data(), diag));
  }
  *out = std::move(image);
  return Status::kOk;
}

Status read_nrrd(const char* path, Image* out, Diagnostics& diag, const ImageReadOptions& options) {
  if (path == nullptr || out == nullptr) {
    return diag.fail(Status::kNullArgument, "read_nrrd: %s is null",
                     path == nullptr ? "path" : "out");
  }
  std::string bytes;
  SSM_TRY(read_whole_file(path, &bytes, diag));
  std::string directory(path);
  const size_t slash = directory.rfind('/');
  directory = slash == std::string::npos ? std::string(".") : directory.substr(0, slash);
  if (directory.empty()) directory = "/";
  return parse_nrrd(bytes, path, directory, out, diag, options);
}

}  // namespace ssm
