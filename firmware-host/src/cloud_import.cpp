#include "cloud_import.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <map>
#include <string_view>
#include <tuple>

#include "common/number_parse.h"
#include "common/regular_file.h"

namespace ssmhost {
namespace {

constexpr size_t kMaxPoints = 50u * 1000u * 1000u;

std::vector<std::string_view> words_of(std::string_view line) {
  std::vector<std::string_view> w;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    const size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
    if (i > start) w.push_back(line.substr(start, i - start));
  }
  return w;
}

// A coordinate: the tools' decimal grammar (common/number_parse.h; no hex, no '+'). "nan" and
// "inf" are taken as NaN so that check_finite names them as non-finite rather than malformed.
bool to_float(std::string_view s, float* out) {
  double v = 0;
  if (ssmtools::names_non_finite(s)) {
    *out = std::numeric_limits<float>::quiet_NaN();
    return true;
  }
  if (!ssmtools::parse_decimal_double(s, -ssmtools::kNoBound, ssmtools::kNoBound, "", &v,
                                      nullptr)) {
    return false;
  }
  *out = static_cast<float>(v);
  return true;
}

// Text formats (ascii PLY/STL, OBJ) hold no control bytes other than tab, CR and LF.
bool looks_like_text(const uint8_t* data, size_t size) {
  for (size_t i = 0; i < size; ++i) {
    if ((data[i] < 0x20 && data[i] != '\t' && data[i] != '\r' && data[i] != '\n') ||
        data[i] == 0x7f) {
      return false;
    }
  }
  return true;
}

bool to_count(std::string_view s, size_t* out) {
  return ssmtools::parse_decimal_uint_as(s, 0, 999999999999, "", out, nullptr);
}

ssm_status check_finite(const PointCloud& c, Error* error) {
  for (size_t i = 0; i < c.xyz.size(); ++i) {
    if (!std::isfinite(c.xyz[i]))
      return fail(error, SSM_ERROR_NON_FINITE, "point %zu is not finite", i / 3);
  }
  for (size_t i = 0; i < c.normals.size(); ++i) {
    if (!std::isfinite(c.normals[i]))
      return fail(error, SSM_ERROR_NON_FINITE, "normal %zu is not finite", i / 3);
  }
  return SSM_OK;
}

// Lines of a text buffer, one at a time.
struct LineReader {
  const char* p;
  const char* end;
  int number = 0;
  bool next(std::string_view* line) {
    if (p >= end) return false;
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', static_cast<size_t>(end - p)));
    const char* stop = eol ? eol : end;
    *line = std::string_view(p, static_cast<size_t>(stop - p));
    p = eol ? eol + 1 : end;
    ++number;
    return true;
  }
};

// ---------------------------------------------------------------------------------------------
// PLY
// ---------------------------------------------------------------------------------------------

enum class PlyFormat { kAscii, kLittle, kBig };

struct PlyProperty {
  std::string name;
  int type_size = 0;  // bytes of the value (or of the list items)
  bool is_float = false, is_signed = false;
  bool list = false;
  int count_size = 0;  // list count type
};

struct PlyElement {
  std::string name;
  size_t count = 0;
  std::vector<PlyProperty> props;
};

bool ply_type(std::string_view t, int* size, bool* is_float, bool* is_signed) {
  struct T {
    const char* a;
    const char* b;
    int size;
    bool f, s;
  } types[] = {{"char", "int8", 1, false, true},    {"uchar", "uint8", 1, false, false},
               {"short", "int16", 2, false, true},  {"ushort", "uint16", 2, false, false},
               {"int", "int32", 4, false, true},    {"uint", "uint32", 4, false, false},
               {"float", "float32", 4, true, true}, {"double", "float64", 8, true, true}};
  for (const T& x : types) {
    if (t == x.a || t == x.b) {
      *size = x.size;
      *is_float = x.f;
      *is_signed = x.s;
      return true;
    }
  }
  return false;
}

double read_binary(const uint8_t* p, const PlyProperty& prop, int size, bool big) {
  uint8_t b[8];
  for (int i = 0; i < size; ++i) b[i] = big ? p[size - 1 - i] : p[i];
  if (prop.is_float && size == 4) {
    float f;
    std::memcpy(&f, b, 4);
    return f;
  }
  if (prop.is_float) {
    double d;
    std::memcpy(&d, b, 8);
    return d;
  }
  uint64_t u = 0;
  for (int i = size - 1; i >= 0; --i) u = (u << 8) | b[i];
  if (prop.is_signed && size < 8 && (u >> (8 * size - 1)) != 0)
    return static_cast<double>(static_cast<int64_t>(u | (~0ull << (8 * size))));
  return static_cast<double>(u);
}

uint64_t read_count(const uint8_t* p, int size, bool big) {
  uint64_t u = 0;
  for (int i = 0; i < size; ++i) u = (u << 8) | (big ? p[i] : p[size - 1 - i]);
  return u;
}

ssm_status parse_ply(const uint8_t* data, size_t size, PointCloud* out, Error* error) {
  LineReader lines{reinterpret_cast<const char*>(data), reinterpret_cast<const char*>(data) + size};
  std::string_view line;
  lines.next(&line);  // "ply"
  PlyFormat format = PlyFormat::kAscii;
  bool have_format = false;
  std::vector<PlyElement> elements;
  bool header_done = false;
  while (lines.next(&line)) {
    const auto w = words_of(line);
    if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") {
      header_done = true;
      break;
    }
    if (w[0] == "format" && w.size() >= 2) {
      have_format = true;
      if (w[1] == "ascii")
        format = PlyFormat::kAscii;
      else if (w[1] == "binary_little_endian")
        format = PlyFormat::kLittle;
      else if (w[1] == "binary_big_endian")
        format = PlyFormat::kBig;
      else
        return fail(error, SSM_ERROR_MALFORMED, "PLY line %d: unknown format", lines.number);
    } else if (w[0] == "element" && w.size() == 3) {
      PlyElement e;
      e.name = std::string(w[1]);
      if (!to_count(w[2], &e.count))
        return fail(error, SSM_ERROR_MALFORMED, "PLY line %d: bad element count", lines.number);
      // Every row takes at least a byte (an element without properties would otherwise be
      // "read" for as many rows as it says, zero bytes each).
      if (e.count > size) {
        return fail(error, SSM_ERROR_MALFORMED, "PLY line %d: %zu %s, more than the file can hold",
                    lines.number, e.count, e.name.c_str());
      }
      elements.push_back(e);
    } else if (w[0] == "property" && !elements.empty()) {
      PlyProperty p;
      if (w.size() == 5 && w[1] == "list") {
        bool f, s;
        p.list = true;
        if (!ply_type(w[2], &p.count_size, &f, &s) || f ||
            !ply_type(w[3], &p.type_size, &p.is_float, &p.is_signed)) {
          return fail(error, SSM_ERROR_MALFORMED, "PLY line %d: bad list property", lines.number);
        }
        p.name = std::string(w[4]);
      } else if (w.size() == 3) {
        if (!ply_type(w[1], &p.type_size, &p.is_float, &p.is_signed)) {
          return fail(error, SSM_ERROR_MALFORMED, "PLY line %d: unknown property type",
                      lines.number);
        }
        p.name = std::string(w[2]);
      } else {
        return fail(error, SSM_ERROR_MALFORMED, "PLY line %d: bad property", lines.number);
      }
      elements.back().props.push_back(p);
    } else {
      return fail(error, SSM_ERROR_MALFORMED, "PLY line %d: unexpected header line", lines.number);
    }
  }
  if (!header_done || !have_format)
    return fail(error, SSM_ERROR_MALFORMED, "PLY header without format or end_header");
  const uint8_t* body = reinterpret_cast<const uint8_t*>(lines.p);
  const uint8_t* end = data + size;
  bool found_vertex = false;
  for (const PlyElement& e : elements) {
    const bool is_vertex = e.name == "vertex";
    int ix[6] = {-1, -1, -1, -1, -1, -1};
    const char* names[6] = {"x", "y", "z", "nx", "ny", "nz"};
    if (is_vertex) {
      found_vertex = true;
      for (size_t k = 0; k < e.props.size(); ++k) {
        for (int n = 0; n < 6; ++n) {
          if (e.props[k].name == names[n] && !e.props[k].list) ix[n] = static_cast<int>(k);
        }
      }
      if (ix[0] < 0 || ix[1] < 0 || ix[2] < 0)
        return fail(error, SSM_ERROR_MALFORMED, "PLY vertex element without x, y, z");
      // Every vertex needs at least one byte (binary) or two characters (ascii): a count the
      // file cannot hold is refused before anything is allocated.
      if (e.count > kMaxPoints || e.count > size) {
        return fail(error, SSM_ERROR_MALFORMED,
                    "PLY says %zu vertices, more than the file can hold", e.count);
      }
      out->xyz.reserve(3 * e.count);
    }
    const bool normals = is_vertex && ix[3] >= 0 && ix[4] >= 0 && ix[5] >= 0;
    for (size_t r = 0; r < e.count; ++r) {
      double v[6] = {};
      if (format == PlyFormat::kAscii) {
        LineReader rest{reinterpret_cast<const char*>(body), reinterpret_cast<const char*>(end), 0};
        std::string_view row;
        do {
          if (!rest.next(&row))
            return fail(error, SSM_ERROR_MALFORMED, "PLY ends inside element %s", e.name.c_str());
        } while (words_of(row).empty());
        body = reinterpret_cast<const uint8_t*>(rest.p);
        const auto w = words_of(row);
        size_t at = 0;
        for (size_t k = 0; k < e.props.size(); ++k) {
          size_t items = 1;
          if (e.props[k].list) {
            if (at >= w.size() || !to_count(w[at], &items))
              return fail(error, SSM_ERROR_MALFORMED, "PLY %s %zu: bad list", e.name.c_str(), r);
            ++at;
          }
          if (at + items > w.size())
            return fail(error, SSM_ERROR_MALFORMED, "PLY %s %zu: too few values", e.name.c_str(),
                        r);
          if (is_vertex && !e.props[k].list) {
            float f;
            if (!to_float(w[at], &f))
              return fail(error, SSM_ERROR_MALFORMED, "PLY %s %zu: '%.*s' is not a number",
                          e.name.c_str(), r, static_cast<int>(w[at].size()), w[at].data());
            for (int n = 0; n < 6; ++n) {
              if (ix[n] == static_cast<int>(k)) v[n] = f;
            }
          }
          at += items;
        }
      } else {
        const bool big = format == PlyFormat::kBig;
        for (size_t k = 0; k < e.props.size(); ++k) {
          const PlyProperty& p = e.props[k];
          uint64_t items = 1;
          if (p.list) {
            if (static_cast<size_t>(end - body) < static_cast<size_t>(p.count_size))
              return fail(error, SSM_ERROR_MALFORMED, "PLY ends inside element %s", e.name.c_str());
            items = read_count(body, p.count_size, big);
            body += p.count_size;
          }
          const uint64_t bytes = items * static_cast<uint64_t>(p.type_size);
          if (static_cast<uint64_t>(end - body) < bytes)
            return fail(error, SSM_ERROR_MALFORMED, "PLY ends inside element %s", e.name.c_str());
          if (is_vertex && !p.list) {
            const double value = read_binary(body, p, p.type_size, big);
            for (int n = 0; n < 6; ++n) {
              if (ix[n] == static_cast<int>(k)) v[n] = value;
            }
          }
          body += bytes;
        }
      }
      if (is_vertex) {
        for (int n = 0; n < 3; ++n) out->xyz.push_back(static_cast<float>(v[n]));
        if (normals) {
          for (int n = 3; n < 6; ++n) out->normals.push_back(static_cast<float>(v[n]));
        }
      }
    }
    if (is_vertex) break;  // nothing after the vertices is needed
  }
  if (!found_vertex) return fail(error, SSM_ERROR_MALFORMED, "PLY without a vertex element");
  out->format = "ply";
  return SSM_OK;
}

// ---------------------------------------------------------------------------------------------
// STL and OBJ
// ---------------------------------------------------------------------------------------------

void add_unique(std::map<std::tuple<uint32_t, uint32_t, uint32_t>, size_t>* seen, PointCloud* out,
                const float v[3]) {
  uint32_t b[3];
  std::memcpy(b, v, sizeof b);
  if (seen->emplace(std::make_tuple(b[0], b[1], b[2]), seen->size()).second) {
    out->xyz.insert(out->xyz.end(), v, v + 3);
  }
}

ssm_status parse_binary_stl(const uint8_t* data, size_t size, PointCloud* out, Error* error) {
  uint32_t n = 0;
  std::memcpy(&n, data + 80, 4);  // little-endian on every platform this runs on
  if (84 + static_cast<uint64_t>(n) * 50 != size) {
    return fail(error, SSM_ERROR_MALFORMED, "binary STL says %u triangles but has %zu bytes", n,
                size);
  }
  std::map<std::tuple<uint32_t, uint32_t, uint32_t>, size_t> seen;
  for (uint32_t t = 0; t < n; ++t) {
    const uint8_t* p = data + 84 + 50 * static_cast<size_t>(t) + 12;
    for (int k = 0; k < 3; ++k) {
      float v[3];
      std::memcpy(v, p + 12 * k, 12);
      add_unique(&seen, out, v);
    }
  }
  out->format = "stl";
  return SSM_OK;
}

ssm_status parse_ascii_stl(const uint8_t* data, size_t size, PointCloud* out, Error* error) {
  LineReader lines{reinterpret_cast<const char*>(data), reinterpret_cast<const char*>(data) + size};
  std::string_view line;
  std::map<std::tuple<uint32_t, uint32_t, uint32_t>, size_t> seen;
  bool ended = false;
  while (lines.next(&line)) {
    const auto w = words_of(line);
    if (w.empty()) continue;
    if (w[0] == "vertex") {
      float v[3];
      if (w.size() != 4 || !to_float(w[1], &v[0]) || !to_float(w[2], &v[1]) ||
          !to_float(w[3], &v[2])) {
        return fail(error, SSM_ERROR_MALFORMED, "STL line %d: bad vertex", lines.number);
      }
      add_unique(&seen, out, v);
    } else if (w[0] == "endsolid") {
      ended = true;
    } else if (w[0] != "solid" && w[0] != "facet" && w[0] != "outer" && w[0] != "endloop" &&
               w[0] != "endfacet") {
      return fail(error, SSM_ERROR_MALFORMED, "STL line %d: unexpected '%.*s'", lines.number,
                  static_cast<int>(w[0].size()), w[0].data());
    }
  }
  if (!ended) return fail(error, SSM_ERROR_MALFORMED, "ASCII STL without endsolid (truncated?)");
  out->format = "stl";
  return SSM_OK;
}

ssm_status parse_obj(const uint8_t* data, size_t size, PointCloud* out, Error* error) {
  LineReader lines{reinterpret_cast<const char*>(data), reinterpret_cast<const char*>(data) + size};
  std::string_view line;
  std::vector<float> normals;
  while (lines.next(&line)) {
    const auto w = words_of(line);
    if (w.empty() || w[0][0] == '#') continue;
    if (w[0] == "v" || w[0] == "vn") {
      float v[3];
      // "v x y z [w]" or with per-vertex colour "v x y z r g b": the first three count.
      if (w.size() < 4 || !to_float(w[1], &v[0]) || !to_float(w[2], &v[1]) ||
          !to_float(w[3], &v[2])) {
        return fail(error, SSM_ERROR_MALFORMED, "OBJ line %d: bad %.*s", lines.number,
                    static_cast<int>(w[0].size()), w[0].data());
      }
      auto& target = w[0] == "v" ? out->xyz : normals;
      target.insert(target.end(), v, v + 3);
    }
  }
  if (out->xyz.empty()) return fail(error, SSM_ERROR_MALFORMED, "OBJ without vertices");
  // vn lines pair with vertices only when there is one per vertex.
  if (normals.size() == out->xyz.size()) out->normals = std::move(normals);
  out->format = "obj";
  return SSM_OK;
}

}  // namespace

ssm_status parse_point_cloud(const uint8_t* data, size_t size, PointCloud* out, Error* error) {
  *out = PointCloud{};
  if (data == nullptr || size == 0) return fail(error, SSM_ERROR_MALFORMED, "empty file");
  const std::string_view head(reinterpret_cast<const char*>(data), size < 256 ? size : 256);
  ssm_status s;
  if (head.rfind("ply", 0) == 0 && size > 3 && (data[3] == '\n' || data[3] == '\r')) {
    s = parse_ply(data, size, out, error);
  } else if (size >= 84 && [&] {
               uint32_t n;
               std::memcpy(&n, data + 80, 4);
               return 84 + static_cast<uint64_t>(n) * 50 == size;
             }()) {
    // Binary STL first: its 80-byte header may well start with "solid".
    s = parse_binary_stl(data, size, out, error);
  } else if (head.rfind("solid", 0) == 0) {
    s = parse_ascii_stl(data, size, out, error);
  } else if (looks_like_text(data, size)) {
    s = parse_obj(data, size, out, error);
  } else {
    // Binary bytes that are none of the formats: say what was checked, not "OBJ".
    uint32_t n = 0;
    if (size >= 84) std::memcpy(&n, data + 80, 4);
    if (size >= 84) {
      return fail(error, SSM_ERROR_MALFORMED,
                  "not a PLY, STL or OBJ point cloud: binary data without a 'ply' header, and as a "
                  "binary STL it would declare %u triangles (%llu bytes) but has %zu bytes",
                  n, static_cast<unsigned long long>(84 + static_cast<uint64_t>(n) * 50), size);
    }
    return fail(error, SSM_ERROR_MALFORMED,
                "not a PLY, STL or OBJ point cloud: %zu bytes of binary data without a 'ply' "
                "header, shorter than a binary STL header (84 bytes)",
                size);
  }
  if (s != SSM_OK) return s;
  if (out->xyz.empty()) return fail(error, SSM_ERROR_MALFORMED, "no points in the file");
  return check_finite(*out, error);
}

ssm_status import_point_cloud(const char* path, PointCloud* out, Error* error) {
  std::string why;
  FILE* f = ssmtools::fopen_regular_file(path, "rb", &why);
  if (f == nullptr) return fail(error, SSM_ERROR_IO, "%s", why.c_str());
  std::vector<uint8_t> data;
  uint8_t buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) data.insert(data.end(), buf, buf + n);
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) return fail(error, SSM_ERROR_IO, "cannot read %s", path);
  const ssm_status s = parse_point_cloud(data.data(), data.size(), out, error);
  if (s != SSM_OK && error != nullptr) error->message = std::string(path) + ": " + error->message;
  return s;
}

}  // namespace ssmhost
