// The XML VTK PolyData (.vtp) reader and writer (see mesh/vtk_polydata.h).
//
// Why a small hand-written scanner and not expat or libxml2: VTK's "appended raw" encoding puts
// arbitrary binary bytes after a '_' inside <AppendedData>, so such a file is not well-formed XML
// and a conforming parser must refuse it (VTK itself stops its XML parser there). What VTK
// writes is a fixed subset - elements, attributes in double or single quotes, the five
// predefined entities, comments, the <?xml?> declaration - and that is all this scanner reads.
//
// A DataArray's data, as VTK stores it:
//   format="ascii"     whitespace-separated numbers
//   format="binary"    base64 of [header][data] (VTK may base64 the header separately; the
//                      decoder accepts padded groups one after the other, so both read)
//   format="appended"  at `offset` in <AppendedData>: raw bytes, or base64 (offset counts
//                      characters after the '_')
// header: uncompressed, one word (UInt32 or UInt64 by header_type) with the byte count;
// zlib-compressed (compressor="vtkZLibDataCompressor"): [blocks, block size, last block size
// (0 = full), compressed size of each block], then the zlib streams one after the other.
#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "core/result.h"
#include "core/zlib_inflate.h"
#include "mesh/vtk_polydata.h"
#include "mesh/vtk_values.h"

namespace ssm {
namespace {

using u64 = unsigned long long;
using vtk::ValueType;

constexpr int kMaxDepth = 16;
constexpr size_t kMaxElements = 100000;
constexpr size_t kMaxAttributes = 64;

struct Attribute {
  std::string_view name;
  std::string value;  // entities decoded
};

struct Element {
  std::string_view name;
  std::vector<Attribute> attributes;
  int parent = -1;
  std::vector<int> children;
  size_t content_begin = 0;  // between the start tag and the end tag
  size_t content_end = 0;
  size_t offset = 0;  // of the start tag, for messages

  const std::string* find(std::string_view key) const {
    for (const Attribute& a : attributes) {
      if (a.name == key) return &a.value;
    }
    return nullptr;
  }
};

bool is_name_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' ||
         c == ':';
}

class XmlScanner {
 public:
  XmlScanner(const char* path, std::string_view bytes, Diagnostics& diag)
      : path_(path), bytes_(bytes), diag_(diag) {}

  Status scan(std::vector<Element>* elements, size_t* appended_begin, size_t* appended_end);
  size_t line_of(size_t offset) const {
    return 1 + static_cast<size_t>(std::count(
                   bytes_.begin(),
                   bytes_.begin() + static_cast<ptrdiff_t>(std::min(offset, bytes_.size())), '\n'));
  }

 private:
  Status fail(size_t at, const char* what) {
    return diag_.fail(Status::kMalformed, "%s: XML line %zu: %s", path_, line_of(at), what);
  }
  void skip_space() {
    while (pos_ < bytes_.size() && vtk::is_space(bytes_[pos_])) ++pos_;
  }
  bool starts(std::string_view text) const { return bytes_.substr(pos_, text.size()) == text; }
  Status decode_entities(std::string_view raw, size_t at, std::string* out);
  Status start_tag(std::vector<Element>* elements, int* current, size_t* appended_begin,
                   size_t* appended_end);

  const char* path_;
  std::string_view bytes_;
  Diagnostics& diag_;
  size_t pos_ = 0;
};

Status XmlScanner::decode_entities(std::string_view raw, size_t at, std::string* out) {
  out->clear();
  for (size_t i = 0; i < raw.size(); ++i) {
    if (raw[i] != '&') {
      out->push_back(raw[i]);
      continue;
    }
    static const struct {
      const char* entity;
      char c;
    } kEntities[] = {
        {"&lt;", '<'}, {"&gt;", '>'}, {"&amp;", '&'}, {"&quot;", '"'}, {"&apos;", '\''}};
    bool found = false;
    for (const auto& e : kEntities) {
      const size_t n = std::strlen(e.entity);
      if (raw.substr(i, n) == e.entity) {
        out->push_back(e.c);
        i += n - 1;
        found = true;
        break;
      }
    }
    if (!found) return fail(at, "unknown '&' entity in an attribute value");
  }
  return Status::kOk;
}

Status XmlScanner::start_tag(std::vector<Element>* elements, int* current, size_t* appended_begin,
                             size_t* appended_end) {
  const size_t tag_at = pos_;
  ++pos_;  // '<'
  const size_t name_begin = pos_;
  while (pos_ < bytes_.size() && is_name_char(bytes_[pos_])) ++pos_;
  if (pos_ == name_begin) return fail(tag_at, "expected an element name after '<'");
  if (elements->size() >= kMaxElements) return fail(tag_at, "too many XML elements");
  Element element;
  element.name = bytes_.substr(name_begin, pos_ - name_begin);
  element.parent = *current;
  element.offset = tag_at;
  int depth = 0;
  for (int p = *current; p >= 0; p = (*elements)[static_cast<size_t>(p)].parent) ++depth;
  if (depth >= kMaxDepth) return fail(tag_at, "XML elements nested too deeply");
  bool self_closing = false;
  for (;;) {
    skip_space();
    if (pos_ >= bytes_.size()) return fail(tag_at, "the file ends inside a start tag (truncated?)");
    if (starts("/>")) {
      pos_ += 2;
      self_closing = true;
      break;
    }
    if (bytes_[pos_] == '>') {
      ++pos_;
      break;
    }
    const size_t key_begin = pos_;
    while (pos_ < bytes_.size() && is_name_char(bytes_[pos_])) ++pos_;
    if (pos_ == key_begin) return fail(pos_, "expected an attribute name");
    const std::string_view key = bytes_.substr(key_begin, pos_ - key_begin);
    skip_space();
    if (pos_ >= bytes_.size() || bytes_[pos_] != '=')
      return fail(pos_, "expected '=' after an attribute name");
    ++pos_;
    skip_space();
    if (pos_ >= bytes_.size() || (bytes_[pos_] != '"' && bytes_[pos_] != '\'')) {
      return fail(pos_, "expected a quoted attribute value");
    }
    const char quote = bytes_[pos_++];
    const size_t value_end = bytes_.find(quote, pos_);
    if (value_end == std::string_view::npos) return fail(key_begin, "unterminated attribute value");
    if (element.attributes.size() >= kMaxAttributes) return fail(key_begin, "too many attributes");
    for (const Attribute& a : element.attributes) {
      if (a.name == key) return fail(key_begin, "an attribute given twice");
    }
    Attribute attribute;
    attribute.name = key;
    SSM_TRY(decode_entities(bytes_.substr(pos_, value_end - pos_), key_begin, &attribute.value));
    element.attributes.push_back(std::move(attribute));
    pos_ = value_end + 1;
  }
  element.content_begin = pos_;
  element.content_end = pos_;
  const int index = static_cast<int>(elements->size());
  if (*current >= 0) (*elements)[static_cast<size_t>(*current)].children.push_back(index);
  const bool appended = element.name == "AppendedData";
  elements->push_back(std::move(element));
  if (self_closing) return Status::kOk;
  *current = index;
  if (appended) {
    // Binary content: everything from the '_' to the last end tag belongs to it.
    skip_space();
    if (pos_ >= bytes_.size() || bytes_[pos_] != '_') {
      return fail(pos_, "<AppendedData> must start with '_'");
    }
    constexpr std::string_view kEnd = "</AppendedData>";
    const size_t end = bytes_.rfind(kEnd);
    if (end == std::string_view::npos || end < pos_) {
      return fail(tag_at, "no </AppendedData> (truncated?)");
    }
    *appended_begin = pos_ + 1;
    *appended_end = end;
    (*elements)[static_cast<size_t>(index)].content_begin = pos_ + 1;
    pos_ = end;
  }
  return Status::kOk;
}

Status XmlScanner::scan(std::vector<Element>* elements, size_t* appended_begin,
                        size_t* appended_end) {
  int current = -1;
  bool root_done = false;
  while (pos_ < bytes_.size()) {
    const size_t lt = bytes_.find('<', pos_);
    const size_t text_end = lt == std::string_view::npos ? bytes_.size() : lt;
    if (current < 0) {
      for (size_t i = pos_; i < text_end; ++i) {
        if (!vtk::is_space(bytes_[i])) return fail(i, "text outside the root element");
      }
    }
    pos_ = text_end;
    if (lt == std::string_view::npos) break;
    if (starts("<?")) {
      const size_t end = bytes_.find("?>", pos_);
      if (end == std::string_view::npos) return fail(pos_, "unterminated '<?'");
      pos_ = end + 2;
    } else if (starts("<!--")) {
      const size_t end = bytes_.find("-->", pos_);
      if (end == std::string_view::npos) return fail(pos_, "unterminated comment");
      pos_ = end + 3;
    } else if (starts("<!")) {
      return fail(pos_, "DOCTYPE and CDATA are not read");
    } else if (starts("</")) {
      const size_t at = pos_;
      pos_ += 2;
      const size_t name_begin = pos_;
      while (pos_ < bytes_.size() && is_name_char(bytes_[pos_])) ++pos_;
      const std::string_view name = bytes_.substr(name_begin, pos_ - name_begin);
      skip_space();
      if (pos_ >= bytes_.size() || bytes_[pos_] != '>') return fail(at, "malformed end tag");
      ++pos_;
      if (current < 0 || (*elements)[static_cast<size_t>(current)].name != name) {
        return fail(at, "an end tag that does not match its start tag");
      }
      (*elements)[static_cast<size_t>(current)].content_end = at;
      current = (*elements)[static_cast<size_t>(current)].parent;
      if (current < 0) root_done = true;
    } else {
      if (root_done) return fail(pos_, "a second root element");
      SSM_TRY(start_tag(elements, &current, appended_begin, appended_end));
      if (current < 0) root_done = true;  // a self-closing root
    }
  }
  if (current >= 0) {
    return diag_.fail(Status::kMalformed, "%s: the file ends inside <%.*s> (truncated?)", path_,
                      static_cast<int>((*elements)[static_cast<size_t>(current)].name.size()),
                      (*elements)[static_cast<size_t>(current)].name.data());
  }
  if (elements->empty())
    return diag_.fail(Status::kMalformed, "%s: no XML element (empty?)", path_);
  return Status::kOk;
}

// ---- base64 ----

int base64_value(char c) {
  if (c >= 'A' && c <= 'Z') return c - 'A';
  if (c >= 'a' && c <= 'z') return c - 'a' + 26;
  if (c >= '0' && c <= '9') return c - '0' + 52;
  if (c == '+') return 62;
  if (c == '/') return 63;
  return -1;
}

// Decodes base64 text, skipping whitespace; accepts several padded encodings one after another
// (VTK may encode a header and its data separately). `*bad` is the text offset of an error.
bool base64_decode(std::string_view text, std::string* out, size_t* bad, const char** why) {
  out->clear();
  out->reserve(text.size() / 4 * 3 + 3);
  int quad[4];
  int n = 0;
  int pad = 0;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (vtk::is_space(c)) continue;
    if (c == '=') {
      if (n < 2) {
        *bad = i;
        *why = "misplaced '=' padding";
        return false;
      }
      quad[n++] = 0;
      ++pad;
    } else {
      const int v = base64_value(c);
      if (v < 0 || pad > 0) {
        *bad = i;
        *why = v < 0 ? "a character that is not base64" : "data inside '=' padding";
        return false;
      }
      quad[n++] = v;
    }
    if (n == 4) {
      const uint32_t word = (static_cast<uint32_t>(quad[0]) << 18) |
                            (static_cast<uint32_t>(quad[1]) << 12) |
                            (static_cast<uint32_t>(quad[2]) << 6) | static_cast<uint32_t>(quad[3]);
      out->push_back(static_cast<char>(word >> 16));
      if (pad < 2) out->push_back(static_cast<char>((word >> 8) & 0xff));
      if (pad < 1) out->push_back(static_cast<char>(word & 0xff));
      n = 0;
      pad = 0;
    }
  }
  if (n != 0) {
    *bad = text.size();
    *why = "the base64 text ends inside a group of four characters (truncated?)";
    return false;
  }
  return true;
}

// ---- the PolyData reader ----

bool xml_type(std::string_view name, ValueType* type) {
  static const struct {
    const char* name;
    ValueType type;
  } kTypes[] = {{"Int8", ValueType::kInt8},       {"UInt8", ValueType::kUInt8},
                {"Int16", ValueType::kInt16},     {"UInt16", ValueType::kUInt16},
                {"Int32", ValueType::kInt32},     {"UInt32", ValueType::kUInt32},
                {"Int64", ValueType::kInt64},     {"UInt64", ValueType::kUInt64},
                {"Float32", ValueType::kFloat32}, {"Float64", ValueType::kFloat64}};
  for (const auto& t : kTypes) {
    if (name == t.name) {
      *type = t.type;
      return true;
    }
  }
  return false;
}

class VtpReader {
 public:
  VtpReader(const char* path, std::string_view bytes, VtkPolyData* out, Diagnostics& diag)
      : path_(path), bytes_(bytes), out_(out), diag_(diag), scanner_(path, bytes, diag) {}

  Status read();

 private:
  const Element& at(int i) const { return elements_[static_cast<size_t>(i)]; }
  int child(int parent, std::string_view name, int* count = nullptr) const {
    int found = -1;
    int n = 0;
    for (int c : at(parent).children) {
      if (at(c).name == name) {
        if (found < 0) found = c;
        ++n;
      }
    }
    if (count != nullptr) *count = n;
    return found;
  }
  Status fail_at(const Element& e, const char* format, const char* detail = "") {
    char what[256];
    std::snprintf(what, sizeof what, format, detail);
    return diag_.fail(Status::kMalformed, "%s: XML line %zu <%.*s>: %s", path_,
                      scanner_.line_of(e.offset), static_cast<int>(e.name.size()), e.name.data(),
                      what);
  }
  Status count_attribute(const Element& e, const char* key, uint64_t* value, bool required);
  std::string array_label(const Element& e) const {
    const std::string* name = e.find("Name");
    if (name != nullptr) return "DataArray '" + *name + "'";
    const std::string_view parent = e.parent >= 0 ? at(e.parent).name : std::string_view("file");
    return "the DataArray of <" + std::string(parent) + ">";
  }
  Status array_type(const Element& e, ValueType* type, uint64_t* components);
  Status payload(const Element& e, std::string_view stored, uint64_t expected_bytes,
                 std::string* out);
  Status array_bytes(const Element& e, uint64_t expected_bytes, std::string* out);
  // The `count` whitespace-separated values of an ascii DataArray, each token read by `parse`
  // (std::string_view, T*) -> bool; too many, too few or an unparsable token is an error.
  template <typename T, typename Parse>
  Status read_ascii(const Element& e, const std::string& label, uint64_t count, Parse parse,
                    std::vector<T>* out);
  Status read_doubles(int element, uint64_t tuples, uint64_t components, std::vector<double>* out);
  Status read_ints(int element, uint64_t count, std::vector<int64_t>* out);
  Status read_cells(int piece, const char* section, const char* count_key, VtkCells* cells);
  Status read_point_data(int point_data, uint64_t points);

  const char* path_;
  std::string_view bytes_;
  VtkPolyData* out_;
  Diagnostics& diag_;
  XmlScanner scanner_;
  std::vector<Element> elements_;
  size_t appended_begin_ = 0;
  size_t appended_end_ = 0;
  bool appended_base64_ = false;
  bool has_appended_ = false;
  bool big_endian_ = false;
  size_t header_size_ = 4;
  bool compressed_ = false;
  std::vector<uint64_t> appended_offsets_;  // sorted, to find where a base64 array ends
};

Status VtpReader::count_attribute(const Element& e, const char* key, uint64_t* value,
                                  bool required) {
  const std::string* text = e.find(key);
  if (text == nullptr) {
    if (required) return fail_at(e, "no %s attribute", key);
    return Status::kOk;
  }
  if (!vtk::parse_uint64(*text, value)) {
    char what[160];
    std::snprintf(what, sizeof what, "%s=\"%.40s\" is not a count", key, text->c_str());
    return fail_at(e, "%s", what);
  }
  return Status::kOk;
}

Status VtpReader::array_type(const Element& e, ValueType* type, uint64_t* components) {
  const std::string* name = e.find("type");
  if (name == nullptr) return fail_at(e, "%s has no type", array_label(e).c_str());
  if (!xml_type(*name, type)) {
    return diag_.fail(Status::kUnsupported,
                      "%s: XML line %zu: %s has type '%.40s'; only numeric "
                      "types (Int8 .. UInt64, Float32, Float64) are read",
                      path_, scanner_.line_of(e.offset), array_label(e).c_str(), name->c_str());
  }
  *components = 1;
  SSM_TRY(count_attribute(e, "NumberOfComponents", components, false));
  if (*components == 0 || *components > 1024) {
    return fail_at(e, "%s: NumberOfComponents out of range", array_label(e).c_str());
  }
  return Status::kOk;
}

// The data of one binary array after its header; `stored` starts at the header.
Status VtpReader::payload(const Element& e, std::string_view stored, uint64_t expected_bytes,
                          std::string* out) {
  const std::string label = array_label(e);
  const uint8_t* p = reinterpret_cast<const uint8_t*>(stored.data());
  const auto word = [&](size_t i) {
    return vtk::load_unsigned(p + i * header_size_, header_size_, big_endian_);
  };
  if (!compressed_) {
    if (stored.size() < header_size_) {
      return fail_at(e, "%s: no room for its size header (truncated?)", label.c_str());
    }
    const uint64_t size = word(0);
    if (size != expected_bytes) {
      char what[200];
      std::snprintf(what, sizeof what, "%s holds %llu bytes, but its counts need %llu",
                    label.c_str(), static_cast<u64>(size), static_cast<u64>(expected_bytes));
      return fail_at(e, "%s", what);
    }
    if (size > stored.size() - header_size_) {
      char what[200];
      std::snprintf(what, sizeof what, "%s declares %llu bytes but only %zu follow (truncated?)",
                    label.c_str(), static_cast<u64>(size), stored.size() - header_size_);
      return fail_at(e, "%s", what);
    }
    out->assign(stored.substr(header_size_, static_cast<size_t>(size)));
    return Status::kOk;
  }
  if (stored.size() < 3 * header_size_) {
    return fail_at(e, "%s: no room for its compression header (truncated?)", label.c_str());
  }
  const uint64_t blocks = word(0);
  const uint64_t block_size = word(1);
  const uint64_t last_size = word(2);
  if (blocks > stored.size() / header_size_ - 3) {
    char what[200];
    std::snprintf(what, sizeof what,
                  "%s: compression header declares %llu blocks but only %zu "
                  "bytes follow (truncated?)",
                  label.c_str(), static_cast<u64>(blocks), stored.size());
    return fail_at(e, "%s", what);
  }
  if (blocks > 0 && (block_size == 0 || last_size > block_size)) {
    return fail_at(e, "%s: compression header has a bad block size", label.c_str());
  }
  const size_t header_bytes = static_cast<size_t>(3 + blocks) * header_size_;
  uint64_t compressed_total = 0;
  for (uint64_t b = 0; b < blocks; ++b) {
    const uint64_t size = word(static_cast<size_t>(3 + b));
    if (size > stored.size()) {
      return fail_at(e, "%s: a compressed block is larger than the file (truncated?)",
                     label.c_str());
    }
    compressed_total += size;
  }
  if (compressed_total > stored.size() - header_bytes) {
    char what[200];
    std::snprintf(what, sizeof what,
                  "%s: %llu bytes of compressed blocks declared but only %zu "
                  "follow (truncated?)",
                  label.c_str(), static_cast<u64>(compressed_total), stored.size() - header_bytes);
    return fail_at(e, "%s", what);
  }
  uint64_t total = 0;
  if (blocks > 0) {
    if (blocks - 1 > UINT64_MAX / block_size)
      return fail_at(e, "%s: sizes overflow", label.c_str());
    total = (blocks - 1) * block_size + (last_size == 0 ? block_size : last_size);
  }
  if (total != expected_bytes) {
    char what[200];
    std::snprintf(what, sizeof what, "%s inflates to %llu bytes, but its counts need %llu",
                  label.c_str(), static_cast<u64>(total), static_cast<u64>(expected_bytes));
    return fail_at(e, "%s", what);
  }
  if (total > max_inflated_size(compressed_total)) {
    char what[200];
    std::snprintf(what, sizeof what, "%s: %llu compressed bytes cannot inflate to %llu",
                  label.c_str(), static_cast<u64>(compressed_total), static_cast<u64>(total));
    return fail_at(e, "%s", what);
  }
  out->resize(static_cast<size_t>(total));
  size_t in = header_bytes;
  size_t done = 0;
  for (uint64_t b = 0; b < blocks; ++b) {
    const size_t csize = static_cast<size_t>(word(static_cast<size_t>(3 + b)));
    const size_t usize =
        static_cast<size_t>(b + 1 < blocks || last_size == 0 ? block_size : last_size);
    char what[256];
    std::snprintf(what, sizeof what, "%s: %s block %llu", path_, label.c_str(),
                  static_cast<u64>(b));
    SSM_TRY(inflate_exactly(stored.substr(in, csize),
                            reinterpret_cast<uint8_t*>(out->data()) + done, usize, what, diag_));
    in += csize;
    done += usize;
  }
  return Status::kOk;
}

Status VtpReader::array_bytes(const Element& e, uint64_t expected_bytes, std::string* out) {
  const std::string* format = e.find("format");
  const std::string label = array_label(e);
  if (format == nullptr) return fail_at(e, "%s has no format", label.c_str());
  std::string decoded;
  size_t bad = 0;
  const char* why = "";
  if (*format == "binary") {
    const std::string_view text = bytes_.substr(e.content_begin, e.content_end - e.content_begin);
    if (!base64_decode(text, &decoded, &bad, &why)) {
      return diag_.fail(Status::kMalformed, "%s: XML line %zu: %s: bad base64 data: %s", path_,
                        scanner_.line_of(e.content_begin + bad), label.c_str(), why);
    }
    return payload(e, decoded, expected_bytes, out);
  }
  if (*format != "appended") {
    return diag_.fail(Status::kUnsupported,
                      "%s: XML line %zu: %s has format '%.40s' (ascii, "
                      "binary or appended)",
                      path_, scanner_.line_of(e.offset), label.c_str(), format->c_str());
  }
  if (!has_appended_)
    return fail_at(e, "%s is appended but there is no <AppendedData>", label.c_str());
  uint64_t offset = 0;
  SSM_TRY(count_attribute(e, "offset", &offset, true));
  const size_t length = appended_end_ - appended_begin_;
  if (offset >= length) {
    char what[160];
    std::snprintf(what, sizeof what, "%s: offset %llu is past the %zu bytes of appended data",
                  label.c_str(), static_cast<u64>(offset), length);
    return fail_at(e, "%s", what);
  }
  const std::string_view appended = bytes_.substr(appended_begin_, length);
  if (!appended_base64_)
    return payload(e, appended.substr(static_cast<size_t>(offset)), expected_bytes, out);
  // Base64: the array's text runs to the next array's offset.
  const auto next = std::upper_bound(appended_offsets_.begin(), appended_offsets_.end(), offset);
  const size_t end = next == appended_offsets_.end() ? length : static_cast<size_t>(*next);
  const std::string_view text = appended.substr(static_cast<size_t>(offset), end - offset);
  if (!base64_decode(text, &decoded, &bad, &why)) {
    return diag_.fail(Status::kMalformed, "%s: %s: bad base64 appended data at offset %llu: %s",
                      path_, label.c_str(), static_cast<u64>(offset + bad), why);
  }
  return payload(e, decoded, expected_bytes, out);
}

template <typename T, typename Parse>
Status VtpReader::read_ascii(const Element& e, const std::string& label, uint64_t count,
                             Parse parse, std::vector<T>* out) {
  const std::string_view text = bytes_.substr(e.content_begin, e.content_end - e.content_begin);
  if (count > text.size() / 2 + 1) {
    char what[200];
    std::snprintf(what, sizeof what, "%s needs %llu values but holds only %zu characters",
                  label.c_str(), static_cast<u64>(count), text.size());
    return fail_at(e, "%s", what);
  }
  out->resize(static_cast<size_t>(count));
  size_t i = 0;
  size_t k = 0;
  while (k < text.size()) {
    while (k < text.size() && vtk::is_space(text[k])) ++k;
    if (k >= text.size()) break;
    size_t j = k;
    while (j < text.size() && !vtk::is_space(text[j])) ++j;
    const std::string_view token = text.substr(k, j - k);
    T value{};
    const bool parsed = parse(token, &value);
    if (!parsed || i >= count) {
      char what[200];
      std::snprintf(
          what, sizeof what,
          parsed ? "%s holds more than its %llu values" : "%s value %llu: cannot parse '%.30s'",
          label.c_str(), static_cast<u64>(parsed ? count : i), std::string(token).c_str());
      return diag_.fail(Status::kMalformed, "%s: XML line %zu: %s", path_,
                        scanner_.line_of(e.content_begin + k), what);
    }
    (*out)[i++] = value;
    k = j;
  }
  if (i != count) {
    char what[200];
    std::snprintf(what, sizeof what, "%s holds %zu values, expected %llu (truncated?)",
                  label.c_str(), i, static_cast<u64>(count));
    return fail_at(e, "%s", what);
  }
  return Status::kOk;
}

Status VtpReader::read_doubles(int element, uint64_t tuples, uint64_t components,
                               std::vector<double>* out) {
  const Element& e = at(element);
  ValueType type;
  uint64_t stored_components = 1;
  SSM_TRY(array_type(e, &type, &stored_components));
  const std::string label = array_label(e);
  if (stored_components != components) {
    char what[160];
    std::snprintf(what, sizeof what, "%s has %llu components, expected %llu", label.c_str(),
                  static_cast<u64>(stored_components), static_cast<u64>(components));
    return fail_at(e, "%s", what);
  }
  const uint64_t count = tuples * components;
  const std::string* format = e.find("format");
  if (format != nullptr && *format == "ascii") {
    return read_ascii(
        e, label, count,
        [type](std::string_view token, double* value) {
          int64_t integer = 0;
          if (vtk::is_floating(type)) return vtk::parse_double(token, value);
          if (!vtk::parse_int64(token, &integer)) return false;
          *value = static_cast<double>(integer);
          return true;
        },
        out);
  }
  out_->binary = true;
  const size_t size = vtk::value_size(type);
  std::string data;
  SSM_TRY(array_bytes(e, count * size, &data));
  out->resize(static_cast<size_t>(count));
  const uint8_t* p = reinterpret_cast<const uint8_t*>(data.data());
  for (size_t i = 0; i < count; ++i)
    (*out)[i] = vtk::load_as_double(p + i * size, type, big_endian_);
  return Status::kOk;
}

Status VtpReader::read_ints(int element, uint64_t count, std::vector<int64_t>* out) {
  const Element& e = at(element);
  ValueType type;
  uint64_t components = 1;
  SSM_TRY(array_type(e, &type, &components));
  const std::string label = array_label(e);
  if (vtk::is_floating(type) || components != 1) {
    return fail_at(e, "%s must hold integers, one component", label.c_str());
  }
  const std::string* format = e.find("format");
  if (format != nullptr && *format == "ascii") {
    // Parsed as int64, not through read_doubles: ids are exact in int64, not only up to 2^53.
    return read_ascii(e, label, count, vtk::parse_int64, out);
  }
  out_->binary = true;
  const size_t size = vtk::value_size(type);
  if (count > bytes_.size() * 1032 / size + 64) {
    return fail_at(e, "%s: more values than the file can hold", label.c_str());
  }
  std::string data;
  SSM_TRY(array_bytes(e, count * size, &data));
  out->resize(static_cast<size_t>(count));
  const uint8_t* p = reinterpret_cast<const uint8_t*>(data.data());
  for (size_t i = 0; i < count; ++i) {
    if (!vtk::load_as_int64(p + i * size, type, big_endian_, &(*out)[i])) {
      char what[160];
      std::snprintf(what, sizeof what, "%s value %zu is out of range", label.c_str(), i);
      return fail_at(e, "%s", what);
    }
  }
  return Status::kOk;
}

Status VtpReader::read_cells(int piece, const char* section, const char* count_key,
                             VtkCells* cells) {
  uint64_t count = 0;
  SSM_TRY(count_attribute(at(piece), count_key, &count, false));
  int elements = 0;
  const int element = child(piece, section, &elements);
  if (elements > 1) return fail_at(at(piece), "more than one <%s>", section);
  if (element < 0) {
    if (count != 0) {
      char what[160];
      std::snprintf(what, sizeof what, "%s=\"%llu\" but no <%s>", count_key,
                    static_cast<u64>(count), section);
      return fail_at(at(piece), "%s", what);
    }
    return Status::kOk;
  }
  int connectivity = -1;
  int offsets = -1;
  for (int c : at(element).children) {
    const std::string* name = at(c).find("Name");
    if (at(c).name != "DataArray" || name == nullptr) continue;
    if (*name == "connectivity") connectivity = c;
    if (*name == "offsets") offsets = c;
  }
  if (connectivity < 0 || offsets < 0) {
    return fail_at(at(element), "needs DataArrays named connectivity and offsets");
  }
  if (count > bytes_.size() * 1032) {
    return fail_at(at(piece), "%s is larger than the file can hold", count_key);
  }
  std::vector<int64_t> ends;
  SSM_TRY(read_ints(offsets, count, &ends));
  int64_t previous = 0;
  cells->offsets.assign(1, 0);
  cells->offsets.reserve(ends.size() + 1);
  for (size_t c = 0; c < ends.size(); ++c) {
    if (ends[c] < previous) {
      char what[160];
      std::snprintf(what, sizeof what,
                    "offsets value %zu (%" PRId64
                    ") is smaller than the one "
                    "before (%" PRId64 ")",
                    c, ends[c], previous);
      return fail_at(at(element), "%s", what);
    }
    previous = ends[c];
    cells->offsets.push_back(static_cast<uint64_t>(ends[c]));
  }
  return read_ints(connectivity, static_cast<uint64_t>(previous), &cells->connectivity);
}

Status VtpReader::read_point_data(int point_data, uint64_t points) {
  for (int c : at(point_data).children) {
    const Element& e = at(c);
    if (e.name != "DataArray") continue;
    ValueType type;
    uint64_t components = 1;
    SSM_TRY(array_type(e, &type, &components));
    const std::string* name = e.find("Name");
    const std::string label = name != nullptr ? *name : std::string("scalars");
    const bool scalar =
        vtk::is_floating(type) && components == 1 && out_->find_scalar_index(label) < 0;
    const bool colour =
        type == ValueType::kUInt8 && (components == 3 || components == 4) && out_->colors.empty();
    if (!scalar && !colour) {
      ++out_->skipped_arrays;
      continue;
    }
    std::vector<double> values;
    SSM_TRY(read_doubles(c, points, components, &values));
    if (scalar) {
      VertexScalarProperty property;
      property.name = label;
      property.values.assign(values.begin(), values.end());
      out_->scalars.push_back(std::move(property));
    } else {
      for (size_t i = 0; i < values.size(); ++i) {
        if (!(values[i] >= 0.0 && values[i] <= 255.0)) {
          char what[160];
          std::snprintf(what, sizeof what, "colour value %zu (%g) is outside 0..255", i, values[i]);
          return fail_at(e, "%s", what);
        }
      }
      out_->colors.assign(values.begin(), values.end());
      out_->color_channels = static_cast<int>(components);
    }
  }
  return Status::kOk;
}

Status VtpReader::read() {
  SSM_TRY(scanner_.scan(&elements_, &appended_begin_, &appended_end_));
  const Element& root = at(0);
  if (root.name != "VTKFile") {
    return diag_.fail(Status::kMalformed, "%s: not a VTK XML file (the root element is <%.*s>)",
                      path_, static_cast<int>(std::min<size_t>(root.name.size(), 40)),
                      root.name.data());
  }
  const std::string* type = root.find("type");
  if (type == nullptr || *type != "PolyData") {
    return diag_.fail(Status::kUnsupported, "%s: VTKFile type '%.40s': only PolyData is read",
                      path_, type != nullptr ? type->c_str() : "(none)");
  }
  const std::string* order = root.find("byte_order");
  if (order != nullptr && *order != "LittleEndian" && *order != "BigEndian") {
    return fail_at(root, "byte_order \"%s\" (LittleEndian or BigEndian)", order->c_str());
  }
  big_endian_ = order != nullptr && *order == "BigEndian";
  const std::string* header = root.find("header_type");
  if (header != nullptr && *header != "UInt32" && *header != "UInt64") {
    return fail_at(root, "header_type \"%.40s\" (UInt32 or UInt64)", header->c_str());
  }
  header_size_ = header != nullptr && *header == "UInt64" ? 8 : 4;
  const std::string* compressor = root.find("compressor");
  if (compressor != nullptr && !compressor->empty()) {
    if (*compressor != "vtkZLibDataCompressor") {
      return diag_.fail(Status::kUnsupported,
                        "%s: compressor '%.40s' is not read (only "
                        "vtkZLibDataCompressor)",
                        path_, compressor->c_str());
    }
    compressed_ = true;
  }
  out_->compressed = compressed_;
  int polydatas = 0;
  const int polydata = child(0, "PolyData", &polydatas);
  if (polydata < 0 || polydatas != 1) return fail_at(root, "needs exactly one <PolyData>");
  int pieces = 0;
  const int piece = child(polydata, "Piece", &pieces);
  if (piece < 0) return fail_at(at(polydata), "has no <Piece> (empty?)");
  if (pieces > 1) {
    char what[96];
    std::snprintf(what, sizeof what, "has %d Pieces; only single-piece files are read", pieces);
    return diag_.fail(Status::kUnsupported, "%s: <PolyData> %s", path_, what);
  }
  int appended_count = 0;
  const int appended = child(0, "AppendedData", &appended_count);
  if (appended_count > 1) return fail_at(root, "more than one <AppendedData>");
  if (appended >= 0) {
    has_appended_ = true;
    const std::string* encoding = at(appended).find("encoding");
    if (encoding == nullptr || (*encoding != "raw" && *encoding != "base64")) {
      return fail_at(at(appended), "encoding must be raw or base64");
    }
    appended_base64_ = *encoding == "base64";
    for (const Element& e : elements_) {
      uint64_t offset = 0;
      const std::string* text = e.find("offset");
      if (e.name == "DataArray" && text != nullptr && vtk::parse_uint64(*text, &offset)) {
        appended_offsets_.push_back(offset);
      }
    }
    std::sort(appended_offsets_.begin(), appended_offsets_.end());
  }

  uint64_t points = 0;
  SSM_TRY(count_attribute(at(piece), "NumberOfPoints", &points, true));
  if (points > bytes_.size() * 1032) {
    char what[160];
    std::snprintf(what, sizeof what, "NumberOfPoints=\"%llu\" is more than the file can hold",
                  static_cast<u64>(points));
    return fail_at(at(piece), "%s", what);
  }
  const int points_element = child(piece, "Points");
  if (points_element < 0 || at(points_element).children.empty()) {
    if (points != 0) return fail_at(at(piece), "has no <Points> DataArray");
  } else {
    const int array = at(points_element).children[0];
    std::vector<double> values;
    SSM_TRY(read_doubles(array, points, 3, &values));
    out_->positions.assign(values.begin(), values.end());
  }
  SSM_TRY(read_cells(piece, "Verts", "NumberOfVerts", &out_->verts));
  SSM_TRY(read_cells(piece, "Lines", "NumberOfLines", &out_->lines));
  SSM_TRY(read_cells(piece, "Strips", "NumberOfStrips", &out_->strips));
  SSM_TRY(read_cells(piece, "Polys", "NumberOfPolys", &out_->polys));
  const int point_data = child(piece, "PointData");
  if (point_data >= 0) SSM_TRY(read_point_data(point_data, points));
  const int cell_data = child(piece, "CellData");
  if (cell_data >= 0) out_->skipped_arrays += at(cell_data).children.size();
  return Status::kOk;
}

// ---- writer ----

void put_le(std::string* out, uint64_t v, size_t size) {
  for (size_t i = 0; i < size; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

std::string xml_escape(std::string_view text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out.push_back(c);
    }
  }
  return out;
}

}  // namespace

Status read_vtp(const char* path, std::string_view bytes, VtkPolyData* out, Diagnostics& diag) {
  VtpReader reader(path, bytes, out, diag);
  return reader.read();
}

void encode_vtp(const TriangleMesh& mesh, bool ascii, std::string* bytes) {
  std::string& out = *bytes;
  out.clear();
  const size_t n = mesh.vertex_count();
  const size_t f = mesh.face_count();
  std::string appended;
  char text[256];
  // One DataArray: ascii inline, or a UInt64 byte count and the little-endian values appended.
  const auto array = [&](const char* type, const std::string& name, int components, size_t count,
                         size_t value_size, auto&& value_at, bool is_float) {
    out += std::string("        <DataArray type=\"") + type + "\" Name=\"" + xml_escape(name) +
           "\" NumberOfComponents=\"" + std::to_string(components) + "\" format=\"" +
           (ascii ? "ascii" : "appended") + "\"";
    if (!ascii) {
      std::snprintf(text, sizeof text, " offset=\"%zu\"/>\n", appended.size());
      out += text;
      put_le(&appended, count * value_size, 8);
      for (size_t i = 0; i < count; ++i) put_le(&appended, value_at(i), value_size);
      return;
    }
    out += ">\n";
    for (size_t i = 0; i < count; ++i) {
      const uint64_t bits = value_at(i);
      if (is_float) {
        float v;
        const uint32_t word = static_cast<uint32_t>(bits);
        std::memcpy(&v, &word, sizeof v);
        std::snprintf(text, sizeof text, "%.9g", static_cast<double>(v));
      } else {
        std::snprintf(text, sizeof text, "%llu", static_cast<u64>(bits));
      }
      out += (i % 12 == 0) ? "          " : " ";
      out += text;
      if (i % 12 == 11 || i + 1 == count) out += '\n';
    }
    out += "        </DataArray>\n";
  };
  const auto float_bits = [](float v) {
    uint32_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    return uint64_t{bits};
  };
  out += "<?xml version=\"1.0\"?>\n";
  out +=
      "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
      "header_type=\"UInt64\">\n  <PolyData>\n";
  std::snprintf(text, sizeof text,
                "    <Piece NumberOfPoints=\"%zu\" NumberOfVerts=\"0\" "
                "NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"%zu\">\n",
                n, f);
  out += text;
  if (!mesh.scalars.empty() || mesh.has_colors()) {
    out += "      <PointData>\n";
    for (const VertexScalarProperty& property : mesh.scalars) {
      array(
          "Float32", property.name, 1, n, 4,
          [&](size_t i) { return float_bits(property.values[i]); }, true);
    }
    if (mesh.has_colors()) {
      array(
          "UInt8", "colors", mesh.color_channels, mesh.colors.size(), 1,
          [&](size_t i) { return uint64_t{mesh.colors[i]}; }, false);
    }
    out += "      </PointData>\n";
  }
  out += "      <Points>\n";
  array(
      "Float32", "Points", 3, 3 * n, 4, [&](size_t i) { return float_bits(mesh.positions[i]); },
      true);
  out += "      </Points>\n      <Polys>\n";
  array(
      "Int64", "connectivity", 1, 3 * f, 8, [&](size_t i) { return uint64_t{mesh.triangles[i]}; },
      false);
  array(
      "Int64", "offsets", 1, f, 8, [&](size_t i) { return uint64_t{3 * (i + 1)}; }, false);
  out += "      </Polys>\n    </Piece>\n  </PolyData>\n";
  if (!ascii) {
    out += "  <AppendedData encoding=\"raw\">\n   _";
    out += appended;
    out += "\n  </AppendedData>\n";
  }
  out += "</VTKFile>\n";
}

}  // namespace ssm
