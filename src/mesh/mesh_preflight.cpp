#include "mesh/mesh_preflight.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace ssm {
namespace {

using u64 = unsigned long long;  // printf-friendly 64-bit count

constexpr uint64_t kMaxOpenMeshCount = 0xffffffffu;  // OpenMesh's readers count in unsigned int

// ----------------------------------------------------------------------------- text helpers

bool is_space(char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) {
    s.remove_prefix(1);
  }
  while (!s.empty() && is_space(s.back())) {
    s.remove_suffix(1);
  }
  return s;
}

// Splits on whitespace into at most `max` tokens (the rest is dropped).
size_t split(std::string_view s, std::string_view* tokens, size_t max) {
  size_t n = 0;
  size_t i = 0;
  while (n < max) {
    while (i < s.size() && is_space(s[i])) {
      ++i;
    }
    if (i == s.size()) {
      break;
    }
    const size_t begin = i;
    while (i < s.size() && !is_space(s[i])) {
      ++i;
    }
    tokens[n++] = s.substr(begin, i - begin);
  }
  return n;
}

// Iterates the lines of a buffer; `number` is 1-based, `end` is the offset after the newline.
struct LineReader {
  std::string_view bytes;
  size_t offset = 0;
  size_t number = 0;

  bool next(std::string_view* line) {
    if (offset >= bytes.size()) {
      return false;
    }
    const size_t newline = bytes.find('\n', offset);
    const size_t stop = newline == std::string_view::npos ? bytes.size() : newline;
    *line = bytes.substr(offset, stop - offset);
    if (!line->empty() && line->back() == '\r') {
      line->remove_suffix(1);
    }
    offset = newline == std::string_view::npos ? bytes.size() : newline + 1;
    ++number;
    return true;
  }
};

// A short printable copy of a token for messages (binary garbage must not reach a terminal).
std::string printable(std::string_view token) {
  std::string out;
  for (char c : token.substr(0, 32)) {
    out += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  }
  if (token.size() > 32) {
    out += "...";
  }
  return out;
}

bool parse_u64(std::string_view token, uint64_t* value) {
  if (token.empty() || token.size() > 20) {
    return false;
  }
  uint64_t v = 0;
  for (char c : token) {
    if (c < '0' || c > '9') {
      return false;
    }
    const uint64_t digit = static_cast<uint64_t>(c - '0');
    if (v > (UINT64_MAX - digit) / 10) {
      return false;
    }
    v = v * 10 + digit;
  }
  *value = v;
  return true;
}

enum class NumberKind { kFinite, kNonFinite, kInvalid };

// Decimal numbers as C++ streams read them, plus the spellings of NaN and infinity (which
// strtod reads but streams do not), so they can be reported as non-finite.
NumberKind classify_number(std::string_view token) {
  char buffer[64];
  if (token.empty() || token.size() >= sizeof(buffer)) {
    return NumberKind::kInvalid;
  }
  std::memcpy(buffer, token.data(), token.size());
  buffer[token.size()] = '\0';
  for (char& c : buffer) {
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  const char* body = buffer + ((buffer[0] == '+' || buffer[0] == '-') ? 1 : 0);
  if (std::strncmp(body, "nan", 3) == 0 || std::strcmp(body, "inf") == 0 ||
      std::strcmp(body, "infinity") == 0) {
    return NumberKind::kNonFinite;
  }
  if (std::strchr(body, 'x') != nullptr) {
    return NumberKind::kInvalid;  // hex floats: strtod takes them, streams do not
  }
  char* end = nullptr;
  const double value = std::strtod(buffer, &end);
  if (end == buffer || *end != '\0') {
    return NumberKind::kInvalid;
  }
  return std::isfinite(value) ? NumberKind::kFinite : NumberKind::kNonFinite;
}

Status empty_file(const char* path, Diagnostics& diag) {
  return diag.fail(Status::kMalformed, "%s: the file is empty (0 bytes)", path);
}

// ------------------------------------------------------------------------------------ PLY

enum class PlyType { kNone, kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

PlyType ply_type(std::string_view name) {
  if (name == "char" || name == "int8") return PlyType::kInt8;
  if (name == "uchar" || name == "uint8") return PlyType::kUint8;
  if (name == "short" || name == "int16") return PlyType::kInt16;
  if (name == "ushort" || name == "uint16") return PlyType::kUint16;
  if (name == "int" || name == "int32") return PlyType::kInt32;
  if (name == "uint" || name == "uint32") return PlyType::kUint32;
  if (name == "float" || name == "float32") return PlyType::kFloat32;
  if (name == "double" || name == "float64") return PlyType::kFloat64;
  return PlyType::kNone;
}

uint64_t ply_size(PlyType type) {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUint8: return 1;
    case PlyType::kInt16:
    case PlyType::kUint16: return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32: return 4;
    case PlyType::kFloat64: return 8;
    case PlyType::kNone: break;
  }
  return 0;
}

bool is_16_bit(PlyType type) { return type == PlyType::kInt16 || type == PlyType::kUint16; }
bool is_integer(PlyType type) { return type != PlyType::kFloat32 && type != PlyType::kFloat64; }

struct PlyProperty {
  std::string_view name;
  PlyType type = PlyType::kNone;  // the entry type for lists
  bool list = false;
  std::string_view count_type_name;
  PlyType count_type = PlyType::kNone;
};

struct PlyElement {
  std::string_view name;
  uint64_t count = 0;
  size_t line = 0;
  std::vector<PlyProperty> properties;
};

// Vertex properties OpenMesh maps to its own fields (the rest are "custom").
bool is_ply_vertex_float_field(std::string_view n) {
  return n == "x" || n == "y" || n == "z" || n == "nx" || n == "ny" || n == "nz" || n == "u" ||
         n == "v" || n == "s" || n == "t";
}
bool is_ply_color_field(std::string_view n) {
  return n == "red" || n == "green" || n == "blue" || n == "alpha" || n == "diffuse_red" ||
         n == "diffuse_green" || n == "diffuse_blue";
}

Status preflight_ply(const char* path, std::string_view bytes, PreflightResult* result,
                     Diagnostics& diag) {
  LineReader lines{bytes};
  std::string_view line;
  if (!lines.next(&line) || trim(line) != "ply") {
    return diag.fail(Status::kMalformed, "%s: not a PLY file: it does not start with 'ply'", path);
  }
  std::vector<PlyElement> elements;
  std::string_view format;
  bool end_header = false;
  size_t last_token_end = 0;           // offset after the last token before end_header
  bool last_line_was_comment = false;  // comment/obj_info lines end at their newline
  size_t end_header_line_start = 0;
  while (!end_header) {
    const size_t line_start = lines.offset;
    if (!lines.next(&line)) {
      break;
    }
    std::string_view tokens[6];
    const size_t n = split(line, tokens, 6);
    if (n == 0) {
      continue;
    }
    const std::string_view keyword = tokens[0];
    if (keyword == "end_header") {
      end_header = true;
      end_header_line_start = line_start;
      break;
    }
    last_line_was_comment = keyword == "comment" || keyword == "obj_info";
    const std::string_view text = trim(line);
    last_token_end = line_start + static_cast<size_t>(text.data() + text.size() - line.data());
    if (last_line_was_comment) {
      continue;
    }
    if (keyword == "format") {
      if (n < 3 || tokens[2] != "1.0" ||
          (tokens[1] != "ascii" && tokens[1] != "binary_little_endian" &&
           tokens[1] != "binary_big_endian")) {
        return diag.fail(Status::kMalformed, "%s: line %zu: unknown PLY format '%s'", path,
                         lines.number, printable(trim(line)).c_str());
      }
      format = tokens[1];
    } else if (keyword == "element") {
      PlyElement element;
      if (n != 3 || !parse_u64(tokens[2], &element.count)) {
        return diag.fail(Status::kMalformed, "%s: line %zu: bad element line '%s'", path,
                         lines.number, printable(trim(line)).c_str());
      }
      element.name = tokens[1];
      element.line = lines.number;
      if (element.count > kMaxOpenMeshCount) {
        return diag.fail(Status::kMalformed,
                         "%s: header declares %llu %s elements, more than 32-bit PLY readers "
                         "can count",
                         path, static_cast<u64>(element.count), printable(element.name).c_str());
      }
      elements.push_back(element);
    } else if (keyword == "property") {
      if (elements.empty()) {
        return diag.fail(Status::kMalformed, "%s: line %zu: property before any element", path,
                         lines.number);
      }
      PlyProperty property;
      if (n >= 5 && tokens[1] == "list") {
        property.list = true;
        property.count_type_name = tokens[2];
        property.count_type = ply_type(tokens[2]);
        property.type = ply_type(tokens[3]);
        property.name = tokens[4];
      } else if (n == 3) {
        property.type = ply_type(tokens[1]);
        property.name = tokens[2];
      }
      if (property.type == PlyType::kNone ||
          (property.list && property.count_type == PlyType::kNone)) {
        return diag.fail(Status::kMalformed, "%s: line %zu: bad property line '%s'", path,
                         lines.number, printable(trim(line)).c_str());
      }
      elements.back().properties.push_back(property);
    } else {
      return diag.fail(Status::kMalformed, "%s: line %zu: unknown PLY header keyword '%s'", path,
                       lines.number, printable(keyword).c_str());
    }
  }
  if (!end_header) {
    return diag.fail(Status::kMalformed, "%s: the PLY header has no end_header line (truncated?)",
                     path);
  }
  if (format.empty()) {
    return diag.fail(Status::kMalformed, "%s: the PLY header has no format line", path);
  }
  const bool binary = format != "ascii";
  const size_t data_start = lines.offset;

  // The layout OpenMesh's PLY reader handles correctly (tested; see openmesh_io.cpp).
  const PlyElement* vertex = nullptr;
  const PlyElement* face = nullptr;
  bool one_byte_custom = false;
  size_t float_custom = 0;
  for (const PlyElement& element : elements) {
    const bool is_vertex = element.name == "vertex";
    const bool is_face = element.name == "face";
    if (is_vertex && vertex == nullptr) {
      vertex = &element;
    } else if (is_face && face == nullptr) {
      face = &element;
      if (vertex == nullptr) {
        return diag.fail(Status::kUnsupported,
                         "%s: line %zu: the face element comes before the vertex element", path,
                         element.line);
      }
    }
    for (size_t i = 0; i < element.properties.size(); ++i) {
      const PlyProperty& p = element.properties[i];
      const bool indices = is_face && (p.name == "vertex_indices" || p.name == "vertex_index");
      if (indices) {
        if (i != 0) {
          return diag.fail(Status::kUnsupported,
                           "%s: face properties before vertex_indices are not supported", path);
        }
        if (!p.list || !is_integer(p.type) || (binary && is_16_bit(p.type))) {
          return diag.fail(Status::kUnsupported,
                           "%s: face %s must be a list of 8- or 32-bit integers", path,
                           printable(p.name).c_str());
        }
        if (p.count_type_name != "uchar" && p.count_type_name != "uint8" &&
            p.count_type_name != "uint16" && p.count_type_name != "int") {
          return diag.fail(Status::kUnsupported,
                           "%s: list count type '%s' is not supported by OpenMesh's PLY reader "
                           "(use uchar, uint8, uint16 or int)",
                           path, printable(p.count_type_name).c_str());
        }
        continue;
      }
      if (p.list) {
        return diag.fail(Status::kUnsupported,
                         "%s: list property '%s' of element '%s' is not supported", path,
                         printable(p.name).c_str(), printable(element.name).c_str());
      }
      const bool float_field = is_vertex && is_ply_vertex_float_field(p.name);
      const bool color_field = (is_vertex || is_face) && is_ply_color_field(p.name) &&
                               !(is_face && p.name.substr(0, 8) == "diffuse_");
      if (binary && float_field && p.type != PlyType::kFloat32) {
        return diag.fail(Status::kUnsupported,
                         "%s: vertex property '%s' must be float32 in binary PLY (OpenMesh's "
                         "reader misreads other types)",
                         path, printable(p.name).c_str());
      }
      if (binary && color_field && (is_16_bit(p.type) || p.type == PlyType::kFloat64)) {
        return diag.fail(Status::kUnsupported,
                         "%s: colour property '%s' must be an 8- or 32-bit integer or float32",
                         path, printable(p.name).c_str());
      }
      if (is_vertex && p.name == "alpha") {
        result->ply_alpha = true;
      }
      if ((is_vertex || is_face) && !float_field && !color_field) {
        one_byte_custom = one_byte_custom || ply_size(p.type) == 1;
        float_custom += is_vertex && !is_integer(p.type) ? 1 : 0;
      }
    }
  }
  if (vertex == nullptr) {
    return diag.fail(Status::kMalformed, "%s: the PLY header has no vertex element", path);
  }
  int xyz = 0;
  for (const PlyProperty& p : vertex->properties) {
    xyz += (p.name == "x") + (p.name == "y") + (p.name == "z");
  }
  if (xyz != 3) {
    return diag.fail(Status::kMalformed, "%s: the vertex element lacks x, y or z", path);
  }
  // OpenMesh reads ascii custom properties of 1-byte types as characters, not numbers; in that
  // case it must skip custom properties (and we lose any float ones).
  result->read_custom_properties = float_custom > 0 && !(one_byte_custom && !binary);
  result->skipped_scalar_properties = result->read_custom_properties ? 0 : float_custom;

  // The smallest data the header allows: binary records have fixed sizes (faces counted as
  // triangles); an ascii value needs at least a digit and a separator.
  uint64_t needed = 0;
  for (const PlyElement& element : elements) {
    uint64_t record = 0;
    for (const PlyProperty& p : element.properties) {
      if (binary) {
        record += p.list ? ply_size(p.count_type) + 3 * ply_size(p.type) : ply_size(p.type);
      } else {
        record += p.list ? 2 * 4 : 2;
      }
    }
    needed += element.count * record;
  }
  if (!binary && needed > 0) {
    needed -= 1;  // the last value needs no separator
  }
  const size_t available = bytes.size() - data_start;
  const uint64_t faces = face != nullptr ? face->count : 0;
  if (needed > available) {
    return diag.fail(Status::kMalformed,
                     "%s: header declares %llu vertices and %llu faces, which need at least "
                     "%llu bytes of %s data, but only %zu bytes follow the header (truncated, "
                     "or a wrong count)",
                     path, static_cast<u64>(vertex->count), static_cast<u64>(faces),
                     static_cast<u64>(needed), binary ? "binary" : "ascii", available);
  }
  if (binary) {
    // OpenMesh finds the first data byte as (end of the token before end_header) + 12, or + 14
    // after "\r\n": a comment line or stray whitespace there shifts all binary data.
    const size_t stream_pos = last_line_was_comment ? end_header_line_start : last_token_end;
    const bool crlf =
        stream_pos + 1 < bytes.size() && bytes[stream_pos] == '\r' && bytes[stream_pos + 1] == '\n';
    if (stream_pos + (crlf ? 14 : 12) != data_start) {
      return diag.fail(Status::kUnsupported,
                       "%s: binary PLY header layout that OpenMesh misreads (a comment or "
                       "whitespace right before end_header)",
                       path);
    }
  }
  result->binary = binary;
  result->data_offset = data_start;
  result->vertices = vertex->count;
  result->faces = faces;
  result->max_reserve_vertices = static_cast<size_t>(vertex->count);
  result->max_reserve_faces = static_cast<size_t>(faces);
  return Status::kOk;
}

// ------------------------------------------------------------------------------------ OFF

Status preflight_off(const char* path, std::string_view bytes, PreflightResult* result,
                     Diagnostics& diag) {
  LineReader lines{bytes};
  std::string_view first;
  lines.next(&first);
  std::string_view rest = trim(first);
  // [ST][C][N][4][n]OFF[ BINARY], as OpenMesh's reader accepts it.
  if (rest.substr(0, 2) == "ST") rest.remove_prefix(2);
  if (rest.substr(0, 1) == "C") rest.remove_prefix(1);
  if (rest.substr(0, 1) == "N") rest.remove_prefix(1);
  if (rest.substr(0, 1) == "4" || rest.substr(0, 1) == "n") {
    return diag.fail(Status::kUnsupported, "%s: OFF with other than 3 dimensions (%s)", path,
                     printable(trim(first)).c_str());
  }
  if (rest.substr(0, 3) != "OFF") {
    return diag.fail(Status::kMalformed, "%s: not an OFF file: the first line is '%s'", path,
                     printable(trim(first)).c_str());
  }
  rest = trim(rest.substr(3));
  if (rest == "BINARY") {
    return diag.fail(Status::kUnsupported,
                     "%s: binary OFF is not supported (OpenMesh's stream reader misreads it); "
                     "use PLY for binary meshes",
                     path);
  }
  if (!rest.empty()) {
    return diag.fail(Status::kUnsupported,
                     "%s: text after OFF on the first line ('%s'); OpenMesh's reader expects the "
                     "counts on the second line",
                     path, printable(rest).c_str());
  }
  // The counts line: vertices, faces, edges (OpenMesh reads exactly three numbers).
  std::string_view line;
  do {
    if (!lines.next(&line)) {
      return diag.fail(Status::kMalformed, "%s: the OFF header has no counts line (truncated?)",
                       path);
    }
  } while (trim(line).empty());
  if (trim(line).front() == '#') {
    return diag.fail(Status::kUnsupported,
                     "%s: line %zu: comments in the OFF header are not supported", path,
                     lines.number);
  }
  std::string_view tokens[4];
  uint64_t counts[3] = {0, 0, 0};
  if (split(line, tokens, 4) != 3 || !parse_u64(tokens[0], &counts[0]) ||
      !parse_u64(tokens[1], &counts[1]) || !parse_u64(tokens[2], &counts[2])) {
    return diag.fail(Status::kMalformed,
                     "%s: line %zu: expected 'vertices faces edges' counts, found '%s'", path,
                     lines.number, printable(trim(line)).c_str());
  }
  if (counts[0] > kMaxOpenMeshCount || counts[1] > kMaxOpenMeshCount) {
    return diag.fail(Status::kMalformed,
                     "%s: header declares %llu vertices and %llu faces, more than 32-bit OFF "
                     "readers can count",
                     path, static_cast<u64>(counts[0]), static_cast<u64>(counts[1]));
  }
  // Smallest possible ascii data: "0 0 0\n" per vertex, "3 0 0 0\n" per triangle.
  uint64_t needed = 6 * counts[0] + 8 * counts[1];
  needed -= needed > 0 ? 1 : 0;
  const size_t available = bytes.size() - lines.offset;
  if (needed > available) {
    return diag.fail(Status::kMalformed,
                     "%s: header declares %llu vertices and %llu faces, which need at least "
                     "%llu bytes, but the file has only %zu bytes after the header (truncated, "
                     "or a wrong count)",
                     path, static_cast<u64>(counts[0]), static_cast<u64>(counts[1]),
                     static_cast<u64>(needed), available);
  }
  result->data_offset = lines.offset;
  // OpenMesh's OFF reader takes what a stream extracts from each token and drops the rest of the
  // line ("7abc" reads as 7, "0x14" as 0), so every token of the data lines is checked here:
  // vertex lines hold numbers, face lines an integer count and integer indices (then optional
  // colour numbers). Missing lines are left to the reader (it reports truncation).
  uint64_t element = 0;
  const uint64_t elements = counts[0] + counts[1];
  while (element < elements && lines.next(&line)) {
    std::string_view rest_of_line = line;
    std::string_view token;
    if (split(rest_of_line, &token, 1) == 0) {
      continue;  // blank
    }
    const bool vertex = element < counts[0];
    char where[64];
    std::snprintf(where, sizeof where, "%s %llu", vertex ? "vertex" : "face",
                  static_cast<u64>(vertex ? element : element - counts[0]));
    uint64_t corners = 0;
    size_t index = 0;
    while (split(rest_of_line, &token, 1) == 1) {
      rest_of_line = rest_of_line.substr(
          static_cast<size_t>(token.data() + token.size() - rest_of_line.data()));
      bool ok = false;
      if (vertex || index > corners) {
        const NumberKind kind = classify_number(token);
        if (kind == NumberKind::kNonFinite) {
          return diag.fail(Status::kNonFinite, "%s: line %zu (%s): non-finite number '%s'", path,
                           lines.number, where, printable(token).c_str());
        }
        ok = kind == NumberKind::kFinite;
      } else {
        uint64_t value = 0;
        const bool negative = index > 0 && token.front() == '-';
        ok = parse_u64(negative ? token.substr(1) : token, &value);
        if (index == 0) {
          corners = value;
        }
      }
      if (!ok) {
        return diag.fail(Status::kMalformed, "%s: line %zu (%s): cannot parse '%s'%s", path,
                         lines.number, where, printable(token).c_str(),
                         vertex || index > corners ? "" : " (expected a whole number)");
      }
      ++index;
    }
    ++element;
  }
  result->vertices = counts[0];
  result->faces = counts[1];
  result->max_reserve_vertices = static_cast<size_t>(counts[0]);
  result->max_reserve_faces = static_cast<size_t>(counts[1]);
  return Status::kOk;
}

// ------------------------------------------------------------------------------------ OBJ

Status preflight_obj(const char* path, std::string_view bytes, PreflightResult* result,
                     Diagnostics& diag) {
  static const char kAxis[3] = {'x', 'y', 'z'};
  LineReader lines{bytes};
  std::string_view line;
  uint64_t vertices = 0;
  uint64_t faces = 0;
  while (lines.next(&line)) {
    const std::string_view text = trim(line);
    if (text.size() < 2 || !is_space(text[1]) || (text[0] != 'v' && text[0] != 'f')) {
      continue;  // comments, vt/vn, groups, materials: not ours to check
    }
    std::string_view tokens[5];
    const size_t n = split(text.substr(1), tokens, 4);
    if (text[0] == 'v') {
      if (n < 3) {
        return diag.fail(Status::kMalformed, "%s: line %zu: vertex %llu has %zu coordinate(s)",
                         path, lines.number, static_cast<u64>(vertices), n);
      }
      for (int axis = 0; axis < 3; ++axis) {
        const NumberKind kind = classify_number(tokens[axis]);
        if (kind == NumberKind::kNonFinite) {
          return diag.fail(Status::kNonFinite,
                           "%s: line %zu: vertex %llu has a non-finite coordinate (%c = %s)", path,
                           lines.number, static_cast<u64>(vertices), kAxis[axis],
                           printable(tokens[axis]).c_str());
        }
        if (kind == NumberKind::kInvalid) {
          return diag.fail(Status::kMalformed, "%s: line %zu: vertex %llu: cannot parse '%s'", path,
                           lines.number, static_cast<u64>(vertices),
                           printable(tokens[axis]).c_str());
        }
      }
      ++vertices;
      continue;
    }
    // A face: at least three corners "i", "i/t", "i//n" or "i/t/n"; i non-zero, negative =
    // relative to the vertices so far.
    std::string_view corners = text.substr(1);
    size_t count = 0;
    std::string_view corner;
    while (split(corners, &corner, 1) == 1) {
      corners = corners.substr(static_cast<size_t>(corner.data() + corner.size() - corners.data()));
      const std::string_view index = corner.substr(0, corner.find('/'));
      uint64_t value = 0;
      const bool negative = !index.empty() && index.front() == '-';
      if (!parse_u64(negative ? index.substr(1) : index, &value)) {
        return diag.fail(Status::kMalformed, "%s: line %zu: face %llu: bad vertex reference '%s'",
                         path, lines.number, static_cast<u64>(faces), printable(corner).c_str());
      }
      if (value == 0) {
        return diag.fail(Status::kMalformed,
                         "%s: line %zu: face %llu refers to vertex 0 (OBJ indices start at 1)",
                         path, lines.number, static_cast<u64>(faces));
      }
      ++count;
    }
    if (count < 3) {
      return diag.fail(Status::kMalformed, "%s: line %zu: face %llu has %zu vertex(es)", path,
                       lines.number, static_cast<u64>(faces), count);
    }
    ++faces;
  }
  result->vertices = vertices;
  result->faces = faces;
  result->max_reserve_vertices = static_cast<size_t>(vertices);
  result->max_reserve_faces = static_cast<size_t>(faces);
  return Status::kOk;
}

// ------------------------------------------------------------------------------------ STL

Status preflight_stl_ascii(const char* path, std::string_view bytes, PreflightResult* result,
                           Diagnostics& diag) {
  static const char kAxis[3] = {'x', 'y', 'z'};
  LineReader lines{bytes};
  std::string_view line;
  uint64_t facets = 0;
  int corners = -1;  // vertices in the open facet, -1 outside a facet
  bool ended = false;
  while (lines.next(&line)) {
    std::string_view tokens[5];
    const size_t n = split(line, tokens, 5);
    if (n == 0) {
      continue;
    }
    const std::string_view keyword = tokens[0];
    if (keyword == "solid" && lines.number == 1) {
      continue;
    }
    if (ended) {
      return diag.fail(Status::kMalformed, "%s: line %zu: data after endsolid", path, lines.number);
    }
    if (keyword == "facet") {
      if (corners >= 0) {
        return diag.fail(Status::kMalformed, "%s: line %zu: facet %llu is not closed", path,
                         lines.number, static_cast<u64>(facets));
      }
      corners = 0;
    } else if (keyword == "vertex") {
      if (corners < 0) {
        return diag.fail(Status::kMalformed, "%s: line %zu: vertex outside a facet", path,
                         lines.number);
      }
      if (n != 4) {
        return diag.fail(Status::kMalformed,
                         "%s: line %zu: facet %llu: vertex line with %zu of 3 coordinates "
                         "(truncated?)",
                         path, lines.number, static_cast<u64>(facets), n - 1);
      }
      for (int axis = 0; axis < 3; ++axis) {
        const NumberKind kind = classify_number(tokens[1 + axis]);
        if (kind == NumberKind::kNonFinite) {
          return diag.fail(Status::kNonFinite,
                           "%s: line %zu: facet %llu has a non-finite coordinate (%c = %s)", path,
                           lines.number, static_cast<u64>(facets), kAxis[axis],
                           printable(tokens[1 + axis]).c_str());
        }
        if (kind == NumberKind::kInvalid) {
          return diag.fail(Status::kMalformed, "%s: line %zu: facet %llu: cannot parse '%s'", path,
                           lines.number, static_cast<u64>(facets),
                           printable(tokens[1 + axis]).c_str());
        }
      }
      ++corners;
    } else if (keyword == "endfacet") {
      if (corners != 3) {
        return diag.fail(Status::kMalformed, "%s: line %zu: facet %llu has %d vertices, not 3",
                         path, lines.number, static_cast<u64>(facets), std::max(corners, 0));
      }
      corners = -1;
      ++facets;
    } else if (keyword == "endsolid") {
      ended = true;
    } else if (keyword != "outer" && keyword != "endloop") {
      return diag.fail(Status::kMalformed, "%s: line %zu: unexpected '%s' in ascii STL", path,
                       lines.number, printable(keyword).c_str());
    }
  }
  if (corners >= 0 || !ended) {
    return diag.fail(
        Status::kMalformed, "%s: ascii STL ends without %s after %llu complete facets (truncated?)",
        path, corners >= 0 ? "closing its last facet" : "endsolid", static_cast<u64>(facets));
  }
  result->faces = facets;
  result->max_reserve_vertices = static_cast<size_t>(3 * facets);
  result->max_reserve_faces = static_cast<size_t>(facets);
  return Status::kOk;
}

Status preflight_stl(const char* path, std::string_view bytes, PreflightResult* result,
                     Diagnostics& diag) {
  // Binary: an 80-byte header, a little-endian uint32 triangle count, 50 bytes per triangle.
  // Some binary files start with "solid" too, so an exact size match decides first.
  if (bytes.size() >= 84) {
    const auto* b = reinterpret_cast<const unsigned char*>(bytes.data()) + 80;
    const uint64_t count =
        uint64_t{b[0]} | uint64_t{b[1]} << 8 | uint64_t{b[2]} << 16 | uint64_t{b[3]} << 24;
    const uint64_t expected = 84 + 50 * count;
    if (expected == bytes.size()) {
      result->binary = true;
      result->faces = count;
      result->max_reserve_vertices = static_cast<size_t>(3 * count);
      result->max_reserve_faces = static_cast<size_t>(count);
      return Status::kOk;
    }
    if (bytes.substr(0, 5) != "solid") {
      return diag.fail(Status::kMalformed,
                       "%s: binary STL header declares %llu triangles (84 + 50 x %llu = %llu "
                       "bytes) but the file has %zu bytes (truncated, or a wrong count)",
                       path, static_cast<u64>(count), static_cast<u64>(count),
                       static_cast<u64>(expected), bytes.size());
    }
  } else if (bytes.substr(0, 5) != "solid") {
    return diag.fail(Status::kMalformed,
                     "%s: not an STL file: %zu bytes is shorter than a binary STL header (84) "
                     "and it does not start with 'solid'",
                     path, bytes.size());
  }
  return preflight_stl_ascii(path, bytes, result, diag);
}

}  // namespace

Status preflight_mesh_file(const char* path, std::string_view bytes, MeshFormat format,
                           PreflightResult* result, Diagnostics& diag) {
  *result = PreflightResult();
  result->format = format;
  if (bytes.empty()) {
    return empty_file(path, diag);
  }
  switch (format) {
    case MeshFormat::kPly: return preflight_ply(path, bytes, result, diag);
    case MeshFormat::kOff: return preflight_off(path, bytes, result, diag);
    case MeshFormat::kObj: return preflight_obj(path, bytes, result, diag);
    case MeshFormat::kStl: return preflight_stl(path, bytes, result, diag);
    case MeshFormat::kVtk:  // VTK files are checked by their own readers (mesh/vtk_polydata.h)
    case MeshFormat::kVtp:
    case MeshFormat::kUnknown: break;
  }
  return diag.fail(Status::kUnsupported, "%s: unknown mesh format", path);
}

}  // namespace ssm
