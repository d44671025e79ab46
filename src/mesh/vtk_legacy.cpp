// The legacy VTK reader and writer (see mesh/vtk_polydata.h). The layout, as VTK writes it:
//
//   # vtk DataFile Version 3.0        (5.1 for VTK 9's OFFSETS/CONNECTIVITY cells)
//   <title line>
//   ASCII | BINARY
//   DATASET POLYDATA
//   POINTS n float|double|...          then 3n values
//   VERTICES|LINES|POLYGONS|TRIANGLE_STRIPS n size
//                                      classic: `size` ints, per cell a count and its ids;
//                                      5.1: n = cells + 1, size = ids, then
//                                      OFFSETS <type> (n values), CONNECTIVITY <type> (size)
//   POINT_DATA n | CELL_DATA n         then attribute sections: SCALARS name type [ncomp] +
//                                      LOOKUP_TABLE name, COLOR_SCALARS name ncomp, VECTORS,
//                                      NORMALS, TEXTURE_COORDINATES, TENSORS, FIELD, ...
//
// Binary data starts right after the newline of its keyword line, is big-endian, and is
// followed by a newline. Keyword lines are ascii in both encodings.
#include <algorithm>
#include <cctype>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "core/result.h"
#include "mesh/vtk_polydata.h"
#include "mesh/vtk_values.h"

namespace ssm {
namespace {

using u64 = unsigned long long;
using vtk::ValueType;

constexpr size_t kMaxTokens = 8;

struct Line {
  std::string_view text;
  std::string_view tokens[kMaxTokens];
  size_t count = 0;
  size_t number = 0;  // 1-based line number in the file (for ascii files and keyword lines)
};

std::string lower(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool equals_ignoring_case(std::string_view a, const char* b) { return lower(a) == lower(b); }

// VTK writes names with %XX escapes for spaces and other special characters.
std::string percent_decode(std::string_view name) {
  std::string out;
  for (size_t i = 0; i < name.size(); ++i) {
    const auto hex = [](char c) {
      return c <= '9' ? c - '0' : (std::tolower(static_cast<unsigned char>(c)) - 'a' + 10);
    };
    if (name[i] == '%' && i + 2 < name.size() &&
        std::isxdigit(static_cast<unsigned char>(name[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(name[i + 2]))) {
      out.push_back(static_cast<char>(16 * hex(name[i + 1]) + hex(name[i + 2])));
      i += 2;
    } else {
      out.push_back(name[i]);
    }
  }
  return out;
}

std::string percent_encode(std::string_view name) {
  std::string out;
  for (char c : name) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (u <= ' ' || u >= 127 || c == '%') {
      char escape[4];
      std::snprintf(escape, sizeof escape, "%%%02X", u);
      out += escape;
    } else {
      out.push_back(c);
    }
  }
  return out.empty() ? std::string("scalars") : out;
}

// A legacy type name; kUnsupported for the ones this reader refuses (named).
struct LegacyType {
  ValueType type = ValueType::kFloat32;
  bool ok = false;
};

LegacyType legacy_type(std::string_view name, bool binary) {
  static const struct {
    const char* name;
    ValueType type;
  } kTypes[] = {
      {"unsigned_char", ValueType::kUInt8},   {"char", ValueType::kInt8},
      {"signed_char", ValueType::kInt8},      {"short", ValueType::kInt16},
      {"unsigned_short", ValueType::kUInt16}, {"int", ValueType::kInt32},
      {"vtktypeint32", ValueType::kInt32},    {"unsigned_int", ValueType::kUInt32},
      {"vtktypeuint32", ValueType::kUInt32},  {"vtktypeint64", ValueType::kInt64},
      {"vtktypeuint64", ValueType::kUInt64},  {"float", ValueType::kFloat32},
      {"double", ValueType::kFloat64},
  };
  const std::string t = lower(name);
  LegacyType r;
  for (const auto& entry : kTypes) {
    if (t == entry.name) {
      r.type = entry.type;
      r.ok = true;
      return r;
    }
  }
  // VTK reads binary vtkIdType as 32-bit ints (that is how it writes them); `long` has the
  // size of the writer's C long, which the file does not say, so binary long is refused.
  if (t == "vtkidtype") {
    r.type = binary ? ValueType::kInt32 : ValueType::kInt64;
    r.ok = true;
  } else if ((t == "long" || t == "unsigned_long") && !binary) {
    r.type = ValueType::kInt64;
    r.ok = true;
  }
  return r;
}

class LegacyReader {
 public:
  LegacyReader(const char* path, std::string_view bytes, VtkPolyData* out, Diagnostics& diag)
      : path_(path), bytes_(bytes), out_(out), diag_(diag) {}

  Status read();

 private:
  // ---- lines and tokens ----
  bool at_end() const { return pos_ >= bytes_.size(); }

  // The line at pos_ as it is (no whitespace skipped); false at the end of the file.
  bool raw_line(std::string_view* line) {
    if (at_end()) return false;
    const size_t end = bytes_.find('\n', pos_);
    const size_t stop = end == std::string_view::npos ? bytes_.size() : end;
    *line = bytes_.substr(pos_, stop - pos_);
    while (!line->empty() &&
           (line->back() == '\r' || line->back() == ' ' || line->back() == '\t')) {
      line->remove_suffix(1);
    }
    pos_ = end == std::string_view::npos ? bytes_.size() : end + 1;
    ++line_number_;
    return true;
  }

  void skip_space() {
    while (!at_end() && vtk::is_space(bytes_[pos_])) {
      if (bytes_[pos_] == '\n') ++line_number_;
      ++pos_;
    }
  }

  // The next non-blank line split into tokens; false at the end of the file.
  bool keyword_line(Line* line) {
    skip_space();
    if (!raw_line(&line->text)) return false;
    line->number = line_number_;
    line->count = 0;
    size_t i = 0;
    const std::string_view t = line->text;
    while (i < t.size()) {
      while (i < t.size() && vtk::is_space(t[i])) ++i;
      if (i >= t.size()) break;
      size_t j = i;
      while (j < t.size() && !vtk::is_space(t[j])) ++j;
      if (line->count == kMaxTokens) {
        line->count = kMaxTokens + 1;
        break;
      }
      line->tokens[line->count++] = t.substr(i, j - i);
      i = j;
    }
    return true;
  }

  bool next_token(std::string_view* token) {
    skip_space();
    if (at_end()) return false;
    const size_t begin = pos_;
    while (!at_end() && !vtk::is_space(bytes_[pos_])) ++pos_;
    *token = bytes_.substr(begin, pos_ - begin);
    return true;
  }

  Status fail_line(const Line& line, const char* what) {
    return diag_.fail(Status::kMalformed, "%s: line %zu '%.*s': %s", path_, line.number,
                      static_cast<int>(std::min<size_t>(line.text.size(), 80)), line.text.data(),
                      what);
  }

  Status count_token(const Line& line, size_t index, const char* what, uint64_t* value) {
    if (index >= line.count || !vtk::parse_uint64(line.tokens[index], value)) {
      char message[96];
      std::snprintf(message, sizeof message, "expected %s", what);
      return fail_line(line, message);
    }
    return Status::kOk;
  }

  // ---- values ----
  // Room check before anything is allocated: binary values need their bytes, ascii values at
  // least one character and a separator each.
  Status check_room(const char* section, uint64_t count, size_t value_size) {
    const uint64_t room = bytes_.size() - std::min(pos_, bytes_.size());
    if (binary_) {
      if (count > room / value_size) {
        return diag_.fail(Status::kMalformed,
                          "%s: %s declares %llu values of %zu bytes but only %llu bytes follow "
                          "(truncated?)",
                          path_, section, static_cast<u64>(count), value_size,
                          static_cast<u64>(room));
      }
    } else if (count > room / 2 + 1) {
      return diag_.fail(Status::kMalformed,
                        "%s: %s declares %llu values but only %llu bytes follow (truncated?)",
                        path_, section, static_cast<u64>(count), static_cast<u64>(room));
    }
    return Status::kOk;
  }

  // Reads `count` values of `type` as doubles into `keep` (nullptr: read over them).
  Status read_values(const char* section, uint64_t count, ValueType type,
                     std::vector<double>* keep) {
    const size_t size = vtk::value_size(type);
    SSM_TRY(check_room(section, count, size));
    if (keep != nullptr) keep->resize(static_cast<size_t>(count));
    if (binary_) {
      const uint8_t* p = reinterpret_cast<const uint8_t*>(bytes_.data()) + pos_;
      if (keep != nullptr) {
        for (size_t i = 0; i < count; ++i)
          (*keep)[i] = vtk::load_as_double(p + i * size, type, true);
      }
      pos_ += static_cast<size_t>(count) * size;
      return Status::kOk;
    }
    for (uint64_t i = 0; i < count; ++i) {
      std::string_view token;
      if (!next_token(&token)) {
        return diag_.fail(Status::kMalformed,
                          "%s: %s ends after %llu of its %llu values (truncated?)", path_, section,
                          static_cast<u64>(i), static_cast<u64>(count));
      }
      double value = 0;
      int64_t integer = 0;
      const bool parsed = vtk::is_floating(type) ? vtk::parse_double(token, &value)
                                                 : vtk::parse_int64(token, &integer);
      if (!parsed) {
        return diag_.fail(Status::kMalformed, "%s: line %zu: %s value %llu: cannot parse '%.*s'",
                          path_, line_number_ + 1, section, static_cast<u64>(i),
                          static_cast<int>(std::min<size_t>(token.size(), 40)), token.data());
      }
      if (keep != nullptr)
        (*keep)[i] = vtk::is_floating(type) ? value : static_cast<double>(integer);
    }
    return Status::kOk;
  }

  // A point-data array read as `values`: a vertex scalar when `keep` and its name is new (the
  // first of two arrays with one name wins), otherwise counted as skipped.
  void keep_scalar(bool keep, std::string name, const std::vector<double>& values) {
    if (keep && out_->find_scalar_index(name) < 0) {
      VertexScalarProperty property;
      property.name = std::move(name);
      property.values.assign(values.begin(), values.end());
      out_->scalars.push_back(std::move(property));
    } else {
      ++out_->skipped_arrays;
    }
  }

  // Integer values (cells): exact in int64.
  Status read_ints(const char* section, uint64_t count, ValueType type, std::vector<int64_t>* out) {
    const size_t size = vtk::value_size(type);
    SSM_TRY(check_room(section, count, size));
    out->resize(static_cast<size_t>(count));
    if (binary_) {
      const uint8_t* p = reinterpret_cast<const uint8_t*>(bytes_.data()) + pos_;
      for (size_t i = 0; i < count; ++i) {
        if (!vtk::load_as_int64(p + i * size, type, true, &(*out)[i])) {
          return diag_.fail(Status::kMalformed, "%s: %s value %zu is out of range", path_, section,
                            i);
        }
      }
      pos_ += static_cast<size_t>(count) * size;
      return Status::kOk;
    }
    for (uint64_t i = 0; i < count; ++i) {
      std::string_view token;
      if (!next_token(&token)) {
        return diag_.fail(Status::kMalformed,
                          "%s: %s ends after %llu of its %llu values (truncated?)", path_, section,
                          static_cast<u64>(i), static_cast<u64>(count));
      }
      if (!vtk::parse_int64(token, &(*out)[i])) {
        return diag_.fail(Status::kMalformed, "%s: line %zu: %s value %llu: cannot parse '%.*s'",
                          path_, line_number_ + 1, section, static_cast<u64>(i),
                          static_cast<int>(std::min<size_t>(token.size(), 40)), token.data());
      }
    }
    return Status::kOk;
  }

  Status type_of(const Line& line, size_t index, LegacyType* type) {
    if (index >= line.count) return fail_line(line, "missing the data type");
    *type = legacy_type(line.tokens[index], binary_);
    if (!type->ok) {
      const std::string t = lower(line.tokens[index]);
      return diag_.fail(Status::kUnsupported, "%s: line %zu: data type '%.*s' is not read%s", path_,
                        line.number,
                        static_cast<int>(std::min<size_t>(line.tokens[index].size(), 40)),
                        line.tokens[index].data(),
                        t == "long" || t == "unsigned_long"
                            ? " in binary files (its size depends on the writer's platform)"
                            : " (numeric types only)");
    }
    return Status::kOk;
  }

  // ---- sections ----
  Status read_points(const Line& line);
  Status read_cells(const Line& line, VtkCells* cells);
  Status read_field(const Line& line, uint64_t tuples, bool point_data);
  Status read_attribute(const Line& line, uint64_t tuples, bool point_data, bool* handled);
  Status skip_metadata();

  const char* path_;
  std::string_view bytes_;
  VtkPolyData* out_;
  Diagnostics& diag_;
  size_t pos_ = 0;
  size_t line_number_ = 0;
  bool binary_ = false;
  bool have_points_ = false;
};

Status LegacyReader::read_points(const Line& line) {
  if (have_points_) return fail_line(line, "a second POINTS section");
  uint64_t count = 0;
  SSM_TRY(count_token(line, 1, "the point count", &count));
  LegacyType type;
  SSM_TRY(type_of(line, 2, &type));
  if (count > UINT64_MAX / 3) return fail_line(line, "point count too large");
  std::vector<double> values;
  SSM_TRY(read_values("POINTS", 3 * count, type.type, &values));
  out_->positions.resize(values.size());
  for (size_t i = 0; i < values.size(); ++i) out_->positions[i] = static_cast<float>(values[i]);
  have_points_ = true;
  return Status::kOk;
}

Status LegacyReader::read_cells(const Line& line, VtkCells* cells) {
  const std::string keyword(line.tokens[0]);
  if (cells->cell_count() != 0) return fail_line(line, "a second section of this cell kind");
  uint64_t first = 0, second = 0;
  SSM_TRY(count_token(line, 1, "the cell count", &first));
  SSM_TRY(count_token(line, 2, "the size of the cell list", &second));
  // VTK 5.1 layout: an OFFSETS line follows.
  const size_t mark = pos_;
  const size_t mark_line = line_number_;
  Line next;
  if (keyword_line(&next) && next.count >= 1 && equals_ignoring_case(next.tokens[0], "OFFSETS")) {
    LegacyType type;
    SSM_TRY(type_of(next, 1, &type));
    if (vtk::is_floating(type.type)) return fail_line(next, "offsets must be integers");
    std::vector<int64_t> offsets;
    const std::string section = keyword + " OFFSETS";
    SSM_TRY(read_ints(section.c_str(), first, type.type, &offsets));
    Line conn;
    if (!keyword_line(&conn) || conn.count < 1 ||
        !equals_ignoring_case(conn.tokens[0], "CONNECTIVITY")) {
      return diag_.fail(Status::kMalformed, "%s: %s: no CONNECTIVITY after its OFFSETS", path_,
                        keyword.c_str());
    }
    SSM_TRY(type_of(conn, 1, &type));
    if (vtk::is_floating(type.type)) return fail_line(conn, "connectivity must be integers");
    const std::string conn_section = keyword + " CONNECTIVITY";
    SSM_TRY(read_ints(conn_section.c_str(), second, type.type, &cells->connectivity));
    if (offsets.empty()) {
      if (second != 0) {
        return diag_.fail(Status::kMalformed, "%s: %s has no offsets but %llu connectivity values",
                          path_, keyword.c_str(), static_cast<u64>(second));
      }
      return Status::kOk;
    }
    if (offsets[0] != 0) {
      return diag_.fail(Status::kMalformed, "%s: %s OFFSETS start at %" PRId64 ", not 0", path_,
                        keyword.c_str(), offsets[0]);
    }
    cells->offsets.resize(offsets.size());
    for (size_t c = 1; c < offsets.size(); ++c) {
      if (offsets[c] < offsets[c - 1] || static_cast<uint64_t>(offsets[c]) > second) {
        return diag_.fail(Status::kMalformed,
                          "%s: %s OFFSETS value %zu (%" PRId64
                          ") is not between the previous "
                          "offset and the connectivity size %llu",
                          path_, keyword.c_str(), c, offsets[c], static_cast<u64>(second));
      }
      cells->offsets[c] = static_cast<uint64_t>(offsets[c]);
    }
    if (cells->offsets.back() != second) {
      return diag_.fail(
          Status::kMalformed, "%s: %s OFFSETS end at %llu but CONNECTIVITY has %llu values", path_,
          keyword.c_str(), static_cast<u64>(cells->offsets.back()), static_cast<u64>(second));
    }
    return Status::kOk;
  }
  pos_ = mark;
  line_number_ = mark_line;

  // Classic layout: `second` ints, per cell a count and then its ids.
  if (first > second) {
    return diag_.fail(Status::kMalformed,
                      "%s: %s declares %llu cells in a list of %llu values (each cell needs at "
                      "least its count)",
                      path_, keyword.c_str(), static_cast<u64>(first), static_cast<u64>(second));
  }
  std::vector<int64_t> list;
  SSM_TRY(read_ints(keyword.c_str(), second, ValueType::kInt32, &list));
  cells->offsets.assign(1, 0);
  cells->offsets.reserve(static_cast<size_t>(first) + 1);
  cells->connectivity.reserve(list.size() - static_cast<size_t>(first));
  size_t at = 0;
  for (uint64_t c = 0; c < first; ++c) {
    if (at >= list.size()) {
      return diag_.fail(
          Status::kMalformed, "%s: %s: the list of %llu values ends at cell %llu of %llu", path_,
          keyword.c_str(), static_cast<u64>(second), static_cast<u64>(c), static_cast<u64>(first));
    }
    const int64_t k = list[at++];
    if (k < 0 || static_cast<uint64_t>(k) > list.size() - at) {
      return diag_.fail(Status::kMalformed,
                        "%s: %s cell %llu declares %" PRId64
                        " points but only %zu values of the "
                        "list remain",
                        path_, keyword.c_str(), static_cast<u64>(c), k, list.size() - at);
    }
    cells->connectivity.insert(cells->connectivity.end(), list.begin() + static_cast<ptrdiff_t>(at),
                               list.begin() + static_cast<ptrdiff_t>(at + static_cast<size_t>(k)));
    at += static_cast<size_t>(k);
    cells->offsets.push_back(cells->connectivity.size());
  }
  if (at != list.size()) {
    return diag_.fail(Status::kMalformed,
                      "%s: %s declares a list of %llu values but its %llu cells use %zu", path_,
                      keyword.c_str(), static_cast<u64>(second), static_cast<u64>(first), at);
  }
  return Status::kOk;
}

// FIELD name n, then n arrays "name components tuples type" with their values. Point field
// arrays of one float/double component are kept as scalars.
Status LegacyReader::read_field(const Line& line, uint64_t tuples, bool point_data) {
  uint64_t arrays = 0;
  SSM_TRY(count_token(line, 2, "the number of field arrays", &arrays));
  if (arrays > bytes_.size()) return fail_line(line, "more field arrays than the file can hold");
  for (uint64_t a = 0; a < arrays; ++a) {
    Line head;
    if (!keyword_line(&head)) {
      return diag_.fail(Status::kMalformed, "%s: FIELD '%.*s' ends after %llu of %llu arrays",
                        path_, static_cast<int>(std::min<size_t>(line.tokens[1].size(), 40)),
                        line.tokens[1].data(), static_cast<u64>(a), static_cast<u64>(arrays));
    }
    if (head.count >= 1 && equals_ignoring_case(head.tokens[0], "METADATA")) {
      SSM_TRY(skip_metadata());
      --a;
      continue;
    }
    if (head.count != 4) return fail_line(head, "expected 'name components tuples type'");
    uint64_t components = 0, count = 0;
    SSM_TRY(count_token(head, 1, "the component count", &components));
    SSM_TRY(count_token(head, 2, "the tuple count", &count));
    LegacyType type;
    SSM_TRY(type_of(head, 3, &type));
    if (components == 0 || components > 1024)
      return fail_line(head, "component count out of range");
    if (count > UINT64_MAX / components) return fail_line(head, "tuple count too large");
    const bool keep =
        point_data && components == 1 && count == tuples && vtk::is_floating(type.type);
    std::vector<double> values;
    const std::string section = "FIELD array '" + std::string(head.tokens[0]) + "'";
    SSM_TRY(read_values(section.c_str(), components * count, type.type, keep ? &values : nullptr));
    keep_scalar(keep, percent_decode(head.tokens[0]), values);
  }
  return Status::kOk;
}

Status LegacyReader::skip_metadata() {
  // METADATA blocks (array information keys, component names) end at an empty line.
  std::string_view line;
  while (raw_line(&line)) {
    if (line.empty()) break;
  }
  return Status::kOk;
}

Status LegacyReader::read_attribute(const Line& line, uint64_t tuples, bool point_data,
                                    bool* handled) {
  *handled = true;
  const std::string keyword = lower(line.tokens[0]);
  const std::string section = std::string(line.tokens[0]) + (line.count > 1 ? " '" : "") +
                              (line.count > 1 ? std::string(line.tokens[1]) + "'" : "");
  uint64_t components = 0;
  LegacyType type;
  if (keyword == "scalars") {
    SSM_TRY(type_of(line, 2, &type));
    components = 1;
    if (line.count >= 4) SSM_TRY(count_token(line, 3, "the component count", &components));
    if (components == 0 || components > 4) return fail_line(line, "SCALARS need 1 to 4 components");
    // LOOKUP_TABLE name follows (VTK always writes it).
    const size_t mark = pos_;
    const size_t mark_line = line_number_;
    if (!binary_) skip_space();
    constexpr std::string_view kLookup = "LOOKUP_TABLE";
    if (bytes_.substr(pos_, kLookup.size()) == kLookup) {
      std::string_view ignored;
      raw_line(&ignored);
    } else {
      pos_ = mark;
      line_number_ = mark_line;
    }
    const bool keep = point_data && components == 1 && vtk::is_floating(type.type);
    std::vector<double> values;
    SSM_TRY(read_values(section.c_str(), tuples * components, type.type, keep ? &values : nullptr));
    keep_scalar(keep, line.count > 1 ? percent_decode(line.tokens[1]) : "scalars", values);
    return Status::kOk;
  }
  if (keyword == "color_scalars") {
    SSM_TRY(count_token(line, 2, "the component count", &components));
    if (components == 0 || components > 4) {
      return fail_line(line, "COLOR_SCALARS need 1 to 4 components");
    }
    std::vector<double> values;
    const bool keep = point_data && (components == 3 || components == 4) && out_->colors.empty();
    SSM_TRY(read_values(section.c_str(), tuples * components,
                        binary_ ? ValueType::kUInt8 : ValueType::kFloat32,
                        keep ? &values : nullptr));
    if (!keep) {
      ++out_->skipped_arrays;
      return Status::kOk;
    }
    out_->colors.resize(values.size());
    for (size_t i = 0; i < values.size(); ++i) {
      // Ascii colours are 0..1 floats.
      const double v = binary_ ? values[i] : std::round(values[i] * 255.0);
      if (!(v >= 0.0 && v <= 255.0)) {
        return diag_.fail(Status::kMalformed, "%s: %s value %zu (%g) is outside [0, 1]", path_,
                          section.c_str(), i, values[i]);
      }
      out_->colors[i] = static_cast<uint8_t>(v);
    }
    out_->color_channels = static_cast<int>(components);
    return Status::kOk;
  }
  if (keyword == "lookup_table") {
    uint64_t entries = 0;
    SSM_TRY(count_token(line, 2, "the table size", &entries));
    if (entries > UINT64_MAX / 4) return fail_line(line, "table size too large");
    SSM_TRY(read_values(section.c_str(), 4 * entries,
                        binary_ ? ValueType::kUInt8 : ValueType::kFloat32, nullptr));
    return Status::kOk;
  }
  if (keyword == "field") {
    return read_field(line, tuples, point_data);
  }
  if (keyword == "metadata") {
    return skip_metadata();
  }
  if (keyword == "vectors" || keyword == "normals") {
    components = 3;
    SSM_TRY(type_of(line, 2, &type));
  } else if (keyword == "texture_coordinates") {
    SSM_TRY(count_token(line, 2, "the dimension", &components));
    if (components == 0 || components > 3) return fail_line(line, "dimension must be 1 to 3");
    SSM_TRY(type_of(line, 3, &type));
  } else if (keyword == "tensors") {
    components = 9;
    SSM_TRY(type_of(line, 2, &type));
  } else if (keyword == "tensors6") {
    components = 6;
    SSM_TRY(type_of(line, 2, &type));
  } else if (keyword == "global_ids" || keyword == "pedigree_ids") {
    components = 1;
    SSM_TRY(type_of(line, 2, &type));
  } else {
    *handled = false;
    return Status::kOk;
  }
  if (tuples > UINT64_MAX / components) return fail_line(line, "count too large");
  SSM_TRY(read_values(section.c_str(), tuples * components, type.type, nullptr));
  ++out_->skipped_arrays;
  return Status::kOk;
}

Status LegacyReader::read() {
  std::string_view first;
  if (!raw_line(&first) || first.substr(0, 2) != "# " ||
      !equals_ignoring_case(first.substr(0, std::min<size_t>(first.size(), 16)),
                            "# vtk DataFile V")) {
    return diag_.fail(Status::kMalformed,
                      "%s: not a legacy VTK file (the first line must be '# vtk DataFile Version "
                      "x.x')",
                      path_);
  }
  std::string_view title;
  if (!raw_line(&title)) {
    return diag_.fail(Status::kMalformed, "%s: truncated after the first line", path_);
  }
  Line format;
  if (!keyword_line(&format) || format.count != 1) {
    return diag_.fail(Status::kMalformed, "%s: line 3 must be ASCII or BINARY", path_);
  }
  if (equals_ignoring_case(format.tokens[0], "BINARY")) {
    binary_ = true;
  } else if (!equals_ignoring_case(format.tokens[0], "ASCII")) {
    return fail_line(format, "expected ASCII or BINARY");
  }
  out_->binary = binary_;
  Line dataset;
  if (!keyword_line(&dataset) || dataset.count < 1 ||
      !equals_ignoring_case(dataset.tokens[0], "DATASET")) {
    return diag_.fail(Status::kMalformed, "%s: no DATASET line after the file format", path_);
  }
  if (dataset.count != 2 || !equals_ignoring_case(dataset.tokens[1], "POLYDATA")) {
    return diag_.fail(
        Status::kUnsupported, "%s: '%.*s': only DATASET POLYDATA is read (a surface or point set)",
        path_, static_cast<int>(std::min<size_t>(dataset.text.size(), 60)), dataset.text.data());
  }

  enum class Mode { kGeometry, kPointData, kCellData } mode = Mode::kGeometry;
  uint64_t tuples = 0;
  Line line;
  while (keyword_line(&line)) {
    if (line.count == 0) continue;
    if (line.count > kMaxTokens) return fail_line(line, "too many words for a keyword line");
    const std::string keyword = lower(line.tokens[0]);
    if (keyword == "points") {
      SSM_TRY(read_points(line));
    } else if (keyword == "vertices" || keyword == "lines" || keyword == "polygons" ||
               keyword == "triangle_strips") {
      VtkCells* cells = keyword == "vertices"   ? &out_->verts
                        : keyword == "lines"    ? &out_->lines
                        : keyword == "polygons" ? &out_->polys
                                                : &out_->strips;
      SSM_TRY(read_cells(line, cells));
    } else if (keyword == "point_data" || keyword == "cell_data") {
      SSM_TRY(count_token(line, 1, "the count", &tuples));
      if (keyword == "point_data") {
        const uint64_t points = out_->positions.size() / 3;
        if (tuples != points) {
          return diag_.fail(Status::kMalformed,
                            "%s: line %zu: POINT_DATA %llu but the file has "
                            "%llu points",
                            path_, line.number, static_cast<u64>(tuples), static_cast<u64>(points));
        }
        mode = Mode::kPointData;
      } else {
        const uint64_t cells = out_->verts.cell_count() + out_->lines.cell_count() +
                               out_->polys.cell_count() + out_->strips.cell_count();
        if (tuples != cells) {
          return diag_.fail(Status::kMalformed,
                            "%s: line %zu: CELL_DATA %llu but the file has "
                            "%llu cells",
                            path_, line.number, static_cast<u64>(tuples), static_cast<u64>(cells));
        }
        mode = Mode::kCellData;
      }
    } else if (keyword == "field" && mode == Mode::kGeometry) {
      SSM_TRY(read_field(line, 0, false));
    } else if (keyword == "metadata") {
      SSM_TRY(skip_metadata());
    } else {
      bool handled = false;
      if (mode != Mode::kGeometry) {
        SSM_TRY(read_attribute(line, tuples, mode == Mode::kPointData, &handled));
      }
      if (!handled) {
        return diag_.fail(Status::kMalformed, "%s: line %zu: unknown or misplaced keyword '%.*s'",
                          path_, line.number,
                          static_cast<int>(std::min<size_t>(line.tokens[0].size(), 40)),
                          line.tokens[0].data());
      }
    }
  }
  if (!have_points_) {
    return diag_.fail(Status::kMalformed, "%s: no POINTS section (empty?)", path_);
  }
  return Status::kOk;
}

// ---- writer ----

void put_be32(std::string* out, uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8)
    out->push_back(static_cast<char>((v >> shift) & 0xff));
}

void put_be_float(std::string* out, float f) {
  uint32_t bits;
  std::memcpy(&bits, &f, sizeof bits);
  put_be32(out, bits);
}

void put_ascii_float(std::string* out, float f, char separator) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9g%c", static_cast<double>(f), separator);
  *out += text;
}

}  // namespace

int VtkPolyData::find_scalar_index(std::string_view name) const {
  for (size_t i = 0; i < scalars.size(); ++i) {
    if (scalars[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

Status read_vtk_legacy(const char* path, std::string_view bytes, VtkPolyData* out,
                       Diagnostics& diag) {
  LegacyReader reader(path, bytes, out, diag);
  return reader.read();
}

void encode_vtk_legacy(const TriangleMesh& mesh, bool ascii, std::string* bytes) {
  std::string& out = *bytes;
  out.clear();
  const size_t n = mesh.vertex_count();
  const size_t f = mesh.face_count();
  char line[160];
  out += "# vtk DataFile Version 3.0\nssmkit\n";
  out += ascii ? "ASCII\n" : "BINARY\n";
  out += "DATASET POLYDATA\n";
  std::snprintf(line, sizeof line, "POINTS %zu float\n", n);
  out += line;
  if (ascii) {
    for (size_t v = 0; v < n; ++v) {
      for (int a = 0; a < 3; ++a)
        put_ascii_float(&out, mesh.positions[3 * v + a], a == 2 ? '\n' : ' ');
    }
  } else {
    out.reserve(out.size() + 12 * n + 16 * f + 64);
    for (float p : mesh.positions) put_be_float(&out, p);
    out += '\n';
  }
  if (f > 0) {
    std::snprintf(line, sizeof line, "POLYGONS %zu %zu\n", f, 4 * f);
    out += line;
    for (size_t t = 0; t < f; ++t) {
      if (ascii) {
        std::snprintf(line, sizeof line, "3 %u %u %u\n", mesh.triangles[3 * t],
                      mesh.triangles[3 * t + 1], mesh.triangles[3 * t + 2]);
        out += line;
      } else {
        put_be32(&out, 3);
        for (int c = 0; c < 3; ++c) put_be32(&out, mesh.triangles[3 * t + c]);
      }
    }
    if (!ascii) out += '\n';
  }
  if (mesh.scalars.empty() && !mesh.has_colors()) return;
  std::snprintf(line, sizeof line, "POINT_DATA %zu\n", n);
  out += line;
  for (const VertexScalarProperty& property : mesh.scalars) {
    out += "SCALARS " + percent_encode(property.name) + " float 1\nLOOKUP_TABLE default\n";
    for (float value : property.values) {
      if (ascii) {
        put_ascii_float(&out, value, '\n');
      } else {
        put_be_float(&out, value);
      }
    }
    if (!ascii) out += '\n';
  }
  if (mesh.has_colors()) {
    std::snprintf(line, sizeof line, "COLOR_SCALARS colors %d\n", mesh.color_channels);
    out += line;
    const size_t channels = static_cast<size_t>(mesh.color_channels);
    for (size_t i = 0; i < mesh.colors.size(); ++i) {
      if (ascii) {
        // 0..1 floats; nine digits give back the byte exactly.
        put_ascii_float(&out, static_cast<float>(mesh.colors[i] / 255.0),
                        (i + 1) % channels == 0 ? '\n' : ' ');
      } else {
        out.push_back(static_cast<char>(mesh.colors[i]));
      }
    }
    if (!ascii) out += '\n';
  }
}

}  // namespace ssm
