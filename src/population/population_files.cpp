#include "population/population_files.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "core/file_io.h"
#include "core/result.h"
#include "mesh/mesh_io.h"

namespace ssm::cranio {
namespace {

std::string number(double value) {
  if (!std::isfinite(value)) return "null";
  char text[40];
  std::snprintf(text, sizeof text, "%.17g", value);
  return text;
}

std::string quoted(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string vec3(const Vec3& v) {
  return "[" + number(v.x) + ", " + number(v.y) + ", " + number(v.z) + "]";
}

std::string id_list(const std::vector<uint32_t>& ids) {
  std::string out = "[";
  for (size_t i = 0; i < ids.size(); ++i) {
    if (i > 0) out += ",";
    out += std::to_string(ids[i]);
  }
  return out + "]";
}

// ---- A small JSON reader (objects, arrays, strings, numbers, literals) ----

struct JsonValue {
  enum Kind { kNull, kBool, kNumber, kString, kArray, kObject } kind = kNull;
  bool boolean = false;
  double number = 0;
  std::string text;
  std::vector<JsonValue> items;   // array elements or object values
  std::vector<std::string> keys;  // object keys (parallel to items)
  const JsonValue* find(const char* key) const {
    for (size_t i = 0; i < keys.size(); ++i) {
      if (keys[i] == key) return &items[i];
    }
    return nullptr;
  }
};

class JsonParser {
 public:
  JsonParser(const std::string& text, Diagnostics& diag, const char* path)
      : text_(text), diag_(diag), path_(path) {}

  Status parse(JsonValue* out) {
    SSM_TRY(value(out, 0));
    skip();
    if (at_ < text_.size()) return fail("trailing characters after the JSON value");
    return Status::kOk;
  }

 private:
  Status fail(const char* what) {
    return diag_.fail(Status::kMalformed, "%s: %s at byte %zu", path_, what, at_);
  }
  void skip() {
    while (at_ < text_.size() && std::strchr(" \t\r\n", text_[at_]) != nullptr) ++at_;
  }
  Status value(JsonValue* out, int depth) {
    if (depth > 32) return fail("nesting deeper than 32");
    skip();
    if (at_ >= text_.size()) return fail("unexpected end of file");
    const char c = text_[at_];
    if (c == '{') return object(out, depth);
    if (c == '[') return array(out, depth);
    if (c == '"') {
      out->kind = JsonValue::kString;
      return string(&out->text);
    }
    for (const char* literal : {"true", "false", "null"}) {
      if (text_.compare(at_, std::strlen(literal), literal) == 0) {
        at_ += std::strlen(literal);
        out->kind = literal[0] == 'n' ? JsonValue::kNull : JsonValue::kBool;
        out->boolean = literal[0] == 't';
        return Status::kOk;
      }
    }
    const char* begin = text_.c_str() + at_;
    char* end = nullptr;
    const double parsed = std::strtod(begin, &end);
    if (end == begin || !std::isfinite(parsed)) return fail("expected a value");
    out->kind = JsonValue::kNumber;
    out->number = parsed;
    at_ += static_cast<size_t>(end - begin);
    return Status::kOk;
  }
  Status string(std::string* out) {
    ++at_;  // opening quote
    while (at_ < text_.size() && text_[at_] != '"') {
      char c = text_[at_++];
      if (c == '\\') {
        if (at_ >= text_.size()) break;
        const char e = text_[at_++];
        c = e == 'n' ? '\n' : e == 't' ? '\t' : e;
        if (e == 'u') return fail("\\u escapes are not supported in landmark names");
      }
      out->push_back(c);
    }
    if (at_ >= text_.size()) return fail("unterminated string");
    ++at_;
    return Status::kOk;
  }
  Status array(JsonValue* out, int depth) {
    out->kind = JsonValue::kArray;
    ++at_;
    skip();
    if (at_ < text_.size() && text_[at_] == ']') {
      ++at_;
      return Status::kOk;
    }
    while (true) {
      out->items.emplace_back();
      SSM_TRY(value(&out->items.back(), depth + 1));
      skip();
      if (at_ < text_.size() && text_[at_] == ',') {
        ++at_;
      } else if (at_ < text_.size() && text_[at_] == ']') {
        ++at_;
        return Status::kOk;
      } else {
        return fail("expected ',' or ']'");
      }
    }
  }
  Status object(JsonValue* out, int depth) {
    out->kind = JsonValue::kObject;
    ++at_;
    skip();
    if (at_ < text_.size() && text_[at_] == '}') {
      ++at_;
      return Status::kOk;
    }
    while (true) {
      skip();
      if (at_ >= text_.size() || text_[at_] != '"') return fail("expected a key string");
      out->keys.emplace_back();
      SSM_TRY(string(&out->keys.back()));
      skip();
      if (at_ >= text_.size() || text_[at_] != ':') return fail("expected ':'");
      ++at_;
      out->items.emplace_back();
      SSM_TRY(value(&out->items.back(), depth + 1));
      skip();
      if (at_ < text_.size() && text_[at_] == ',') {
        ++at_;
      } else if (at_ < text_.size() && text_[at_] == '}') {
        ++at_;
        return Status::kOk;
      } else {
        return fail("expected ',' or '}'");
      }
    }
  }

  const std::string& text_;
  Diagnostics& diag_;
  const char* path_;
  size_t at_ = 0;
};

}  // namespace

std::string measurements_json(const Measurements& m) {
  return "{\"porion_width\": " + number(m.porion_width) +
         ", \"nasion_occiput\": " + number(m.nasion_occiput) +
         ", \"vertex_height\": " + number(m.vertex_height) +
         ", \"max_width\": " + number(m.max_width) + ", \"max_length\": " + number(m.max_length) +
         ", \"cephalic_index\": " + number(m.cephalic_index) +
         ", \"head_circumference\": " + number(m.head_circumference) +
         ", \"cvai\": " + number(m.cvai) +
         ", \"cvai_definition\": \"100*|d1-d2|/max(d1,d2), "
         "diagonals at +-30 deg through the glabella-opisthocranion midpoint\"" +
         ", \"diagonal_left_front\": " + number(m.diagonal_left_front) +
         ", \"diagonal_right_front\": " + number(m.diagonal_right_front) +
         ", \"frontal_width\": " + number(m.frontal_width) + "}";
}

std::string landmarks_json(const Instance& instance, const char* mesh_file) {
  std::string out =
      "{\n  \"format\": \"ssmkit-landmarks\",\n  \"format_version\": 1,\n"
      "  \"units\": \"mm\",\n  \"mesh\": " +
      quoted(mesh_file) + ",\n  \"vertex_count\": " + std::to_string(instance.mesh.vertex_count()) +
      ",\n  \"landmarks\": [\n";
  for (size_t i = 0; i < instance.landmarks.size(); ++i) {
    const Landmark& lm = instance.landmarks[i];
    out += "    {\"name\": " + quoted(lm.name) + ", \"position\": " + vec3(lm.position) +
           ", \"vertex\": " + std::to_string(lm.vertex) +
           ", \"on_surface\": " + (lm.on_surface ? "true" : "false") +
           ", \"exact_vertex\": " + (lm.exact_vertex ? "true" : "false") + "}";
    out += i + 1 < instance.landmarks.size() ? ",\n" : "\n";
  }
  return out + "  ]\n}\n";
}

std::string regions_json(const Instance& instance, const char* mesh_file) {
  std::string out =
      "{\n  \"format\": \"ssmkit-regions\",\n  \"format_version\": 1,\n"
      "  \"mesh\": " +
      quoted(mesh_file) + ",\n  \"vertex_count\": " + std::to_string(instance.mesh.vertex_count()) +
      ",\n  \"face_count\": " + std::to_string(instance.mesh.face_count()) +
      ",\n  \"region_names\": [";
  for (int r = 0; r < kRegionCount; ++r) out += std::string(r ? ", " : "") + quoted(region_name(r));
  out += "],\n  \"face_regions\": [";
  for (size_t f = 0; f < instance.face_region.size(); ++f) {
    if (f > 0) out += ",";
    out += std::to_string(instance.face_region[f]);
  }
  out += "],\n  \"regions\": {\n";
  for (size_t r = 0; r < instance.regions.size(); ++r) {
    out += "    " + quoted(instance.regions[r].name) + ": " + id_list(instance.regions[r].vertices);
    out += r + 1 < instance.regions.size() ? ",\n" : "\n";
  }
  out += "  },\n  \"sutures\": {\n";
  for (size_t r = 0; r < instance.sutures.size(); ++r) {
    out += "    " + quoted(instance.sutures[r].name) + ": " + id_list(instance.sutures[r].vertices);
    out += r + 1 < instance.sutures.size() ? ",\n" : "\n";
  }
  return out + "  }\n}\n";
}

TriangleMesh canonical_mesh(const Instance& instance) {
  TriangleMesh mesh;
  mesh.positions.reserve(instance.canonical.size());
  for (double c : instance.canonical) mesh.positions.push_back(static_cast<float>(c));
  mesh.triangles = instance.mesh.triangles;
  return mesh;
}

Status write_instance_files(const Instance& instance, const char* directory, const char* id,
                            Diagnostics& diag) {
  const std::string base = std::string(directory) + "/" + id;
  const std::string mesh_name = std::string(id) + ".ply";
  SSM_TRY(write_mesh((base + ".ply").c_str(), instance.mesh, diag));
  SSM_TRY(write_file_atomically((base + ".landmarks.json").c_str(),
                                landmarks_json(instance, mesh_name.c_str()), diag));
  SSM_TRY(write_file_atomically((base + ".regions.json").c_str(),
                                regions_json(instance, mesh_name.c_str()), diag));
  return write_mesh((base + ".truth.ply").c_str(), canonical_mesh(instance), diag);
}

Status read_landmarks_json(const char* path, std::vector<Landmark>* out, Diagnostics& diag) {
  out->clear();
  std::string text;
  SSM_TRY(read_whole_file(path, &text, diag));
  JsonValue root;
  SSM_TRY(JsonParser(text, diag, path).parse(&root));
  const JsonValue* format = root.find("format");
  if (root.kind != JsonValue::kObject || format == nullptr || format->text != "ssmkit-landmarks") {
    return diag.fail(Status::kMalformed,
                     "%s: not an ssmkit-landmarks file (no \"format\": "
                     "\"ssmkit-landmarks\")",
                     path);
  }
  const JsonValue* list = root.find("landmarks");
  if (list == nullptr || list->kind != JsonValue::kArray) {
    return diag.fail(Status::kMalformed, "%s: \"landmarks\" is missing or not an array", path);
  }
  for (size_t i = 0; i < list->items.size(); ++i) {
    const JsonValue& item = list->items[i];
    const JsonValue* name = item.find("name");
    const JsonValue* position = item.find("position");
    if (name == nullptr || name->kind != JsonValue::kString || name->text.empty()) {
      return diag.fail(Status::kMalformed, "%s: landmark %zu has no name", path, i);
    }
    if (position == nullptr || position->kind != JsonValue::kArray || position->items.size() != 3 ||
        position->items[0].kind != JsonValue::kNumber ||
        position->items[1].kind != JsonValue::kNumber ||
        position->items[2].kind != JsonValue::kNumber) {
      return diag.fail(Status::kMalformed,
                       "%s: landmark '%s' needs \"position\": [x, y, z] "
                       "with three numbers",
                       path, name->text.c_str());
    }
    Landmark lm;
    lm.name = name->text;
    lm.position = {position->items[0].number, position->items[1].number, position->items[2].number};
    if (const JsonValue* vertex = item.find("vertex")) {
      if (vertex->kind == JsonValue::kNumber) {
        // Mesh vertex ids are 32-bit; checked before the conversion, which is undefined for
        // values an int64 cannot hold.
        if (vertex->number != std::floor(vertex->number) || vertex->number < -1 ||
            vertex->number > 4294967295.0) {
          return diag.fail(Status::kMalformed, "%s: landmark '%s' has vertex %g, not an id or -1",
                           path, lm.name.c_str(), vertex->number);
        }
        lm.vertex = static_cast<int64_t>(vertex->number);
      }
    }
    if (const JsonValue* flag = item.find("on_surface")) lm.on_surface = flag->boolean;
    if (const JsonValue* flag = item.find("exact_vertex")) lm.exact_vertex = flag->boolean;
    out->push_back(std::move(lm));
  }
  return Status::kOk;
}

}  // namespace ssm::cranio
