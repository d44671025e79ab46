#include "segment/recipe_json.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "core/file_io.h"
#include "core/result.h"

namespace ssm {

namespace {

// A small JSON tree: objects, arrays, strings (no \u escapes), numbers, true / false / null.
struct JsonMember;

struct JsonNode {
  enum Type { kNull, kBool, kNumber, kString, kArray, kObject } type = kNull;
  bool flag = false;
  double number = 0;
  std::string text;
  std::vector<JsonMember> members;
  std::vector<JsonNode> elements;
  size_t offset = 0;  // byte offset in the text
};

struct JsonMember {
  std::string key;
  JsonNode value;
};

class JsonReader {
 public:
  JsonReader(std::string_view text, const char* source, Diagnostics& diag)
      : s_(text), source_(source), diag_(diag) {}

  Status document(JsonNode* root) {
    SSM_TRY(value(root, 0));
    blank();
    if (pos_ != s_.size()) return bad("unexpected characters after the document");
    return Status::kOk;
  }

 private:
  Status bad(const char* what) {
    return diag_.fail(Status::kMalformed, "%s: recipe JSON: %s at byte %zu", source_, what, pos_);
  }
  void blank() {
    while (pos_ < s_.size() && std::strchr(" \n\r\t", s_[pos_]) != nullptr && s_[pos_] != 0) {
      ++pos_;
    }
  }
  bool take(char c) {
    blank();
    if (pos_ < s_.size() && s_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  Status value(JsonNode* n, int depth) {
    if (depth > 16) return bad("nested too deeply");
    blank();
    n->offset = pos_;
    if (pos_ >= s_.size()) return bad("the document ends where a value was expected");
    const char c = s_[pos_];
    if (c == '{') {
      ++pos_;
      n->type = JsonNode::kObject;
      if (take('}')) return Status::kOk;
      do {
        blank();
        if (pos_ >= s_.size() || s_[pos_] != '"') return bad("expected a quoted key");
        std::string key;
        SSM_TRY(quoted(&key));
        if (!take(':')) return bad("expected ':' after a key");
        for (const JsonMember& m : n->members) {
          if (m.key == key) return bad(("duplicate key \"" + key + "\"").c_str());
        }
        n->members.push_back(JsonMember{std::move(key), JsonNode{}});
        SSM_TRY(value(&n->members.back().value, depth + 1));
      } while (take(','));
      if (!take('}')) return bad("expected ',' or '}' in an object");
      return Status::kOk;
    }
    if (c == '[') {
      ++pos_;
      n->type = JsonNode::kArray;
      if (take(']')) return Status::kOk;
      do {
        n->elements.emplace_back();
        SSM_TRY(value(&n->elements.back(), depth + 1));
      } while (take(','));
      if (!take(']')) return bad("expected ',' or ']' in an array");
      return Status::kOk;
    }
    if (c == '"') {
      n->type = JsonNode::kString;
      return quoted(&n->text);
    }
    for (const char* word : {"true", "false", "null"}) {
      const size_t length = std::strlen(word);
      if (s_.substr(pos_, length) == word) {
        pos_ += length;
        n->type = word[0] == 'n' ? JsonNode::kNull : JsonNode::kBool;
        n->flag = word[0] == 't';
        return Status::kOk;
      }
    }
    size_t end = pos_;  // copied, so that strtod never reads past the view
    while (end < s_.size() && std::strchr("+-0123456789.eE", s_[end]) != nullptr && s_[end] != 0) {
      ++end;
    }
    if (end == pos_ || end - pos_ > 64) return bad("expected a value");
    char buffer[72];
    std::memcpy(buffer, s_.data() + pos_, end - pos_);
    buffer[end - pos_] = '\0';
    char* stop = nullptr;
    const double v = std::strtod(buffer, &stop);
    if (stop != buffer + (end - pos_) || !std::isfinite(v)) return bad("malformed number");
    n->type = JsonNode::kNumber;
    n->number = v;
    pos_ = end;
    return Status::kOk;
  }
  Status quoted(std::string* out) {
    ++pos_;
    while (pos_ < s_.size() && s_[pos_] != '"') {
      char c = s_[pos_++];
      if (static_cast<unsigned char>(c) < 0x20) return bad("a control character in a string");
      if (c == '\\') {
        if (pos_ >= s_.size()) break;
        const char e = s_[pos_++];
        if (e == 'u') return bad("\\u escapes are not supported");
        c = e == 'n' ? '\n' : e == 't' ? '\t' : e == 'r' ? '\r' : e;
      }
      out->push_back(c);
    }
    if (pos_ >= s_.size()) return bad("unterminated string");
    ++pos_;
    return Status::kOk;
  }

  std::string_view s_;
  const char* source_;
  Diagnostics& diag_;
  size_t pos_ = 0;
};

const char* kind_name(StepKind kind) {
  switch (kind) {
    case StepKind::kPreprocess: return "preprocess";
    case StepKind::kInit: return "init";
    case StepKind::kEstimate: return "estimate";
    case StepKind::kSsm: return "ssm";
    case StepKind::kRemesh: return "remesh";
    case StepKind::kFreeForm: return "cffd";
    case StepKind::kFillSlices: return "fill_slices";
  }
  return "?";
}

// The fields every kind has besides "kind", "name" and "only_without_tumour".
const char* const* kind_fields(StepKind kind) {
  static const char* const kPreprocess[] = {"passes", nullptr};
  static const char* const kInit[] = {"position", "reference_angle_deg", "gap_mm", nullptr};
  static const char* const kEstimate[] = {"tumour", nullptr};
  static const char* const kSsm[] = {
      "shape",          "modes",     "profile_length_mm", "profile_samples", "epsilon_mm",
      "max_iterations", "min_scale", "max_scale",         "weight_limit",    "noise_variance_mm2",
      "g_min",          nullptr};
  static const char* const kFreeForm[] = {"band_radius_mm", "profile_length_mm", "profile_samples",
                                          "epsilon_mm",     "max_iterations",    "g_min",
                                          nullptr};
  static const char* const kNone[] = {nullptr};
  switch (kind) {
    case StepKind::kPreprocess: return kPreprocess;
    case StepKind::kInit: return kInit;
    case StepKind::kEstimate: return kEstimate;
    case StepKind::kSsm: return kSsm;
    case StepKind::kFreeForm: return kFreeForm;
    case StepKind::kRemesh:
    case StepKind::kFillSlices: return kNone;
  }
  return kNone;
}

// The shortest of 15, 16 or 17 significant digits that reads back as the same double.
std::string number(double v) {
  char buffer[40];
  for (int digits = 15; digits <= 17; ++digits) {
    std::snprintf(buffer, sizeof buffer, "%.*g", digits, v);
    if (std::strtod(buffer, nullptr) == v) break;
  }
  return buffer;
}

std::string quote(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') {
      out.push_back('\\');
      out.push_back(c);
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c == '\r') {
      out += "\\r";
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out.push_back(' ');  // the reader refuses control characters; names never need them
    } else {
      out.push_back(c);
    }
  }
  return out + "\"";
}

// Reads the fields of one step, naming it in every message.
class StepReader {
 public:
  StepReader(const JsonNode& node, size_t index, const char* source, Diagnostics& diag)
      : node_(node), index_(index), source_(source), diag_(diag) {}

  Status fail(const char* field, const std::string& what) {
    return diag_.fail(Status::kMalformed, "%s: recipe step %zu%s: \"%s\" %s", source_, index_ + 1,
                      label_.c_str(), field, what.c_str());
  }
  void set_label(const std::string& name) { label_ = " ('" + name + "')"; }

  const JsonNode* find(const char* field) const {
    for (const JsonMember& m : node_.members) {
      if (m.key == field) return &m.value;
    }
    return nullptr;
  }
  Status required(const char* field, const JsonNode** out) {
    *out = find(field);
    if (*out == nullptr) return fail(field, "is missing");
    return Status::kOk;
  }
  Status boolean(const char* field, bool* out) {
    const JsonNode* n = nullptr;
    SSM_TRY(required(field, &n));
    if (n->type != JsonNode::kBool) return fail(field, "must be true or false");
    *out = n->flag;
    return Status::kOk;
  }
  // A number in [lower, upper]; `above_lower`: strictly above lower.
  Status real(const char* field, double lower, double upper, bool above_lower, double* out) {
    const JsonNode* n = nullptr;
    SSM_TRY(required(field, &n));
    return real_value(*n, field, lower, upper, above_lower, out);
  }
  Status real_value(const JsonNode& n, const char* field, double lower, double upper,
                    bool above_lower, double* out) {
    const bool ok = n.type == JsonNode::kNumber &&
                    (above_lower ? n.number > lower : n.number >= lower) && n.number <= upper;
    if (!ok) {
      char range[96];
      std::snprintf(range, sizeof range, "must be a number %s %g and <= %g",
                    above_lower ? ">" : ">=", lower, upper);
      return fail(field, n.type == JsonNode::kNumber
                             ? std::string(range) + " (got " + number(n.number) + ")"
                             : std::string(range));
    }
    *out = n.number;
    return Status::kOk;
  }
  Status whole(const char* field, double lower, double upper, double* out) {
    SSM_TRY(real(field, lower, upper, false, out));
    if (*out != std::floor(*out))
      return fail(field, "must be a whole number (got " + number(*out) + ")");
    return Status::kOk;
  }
  Status minimum(MinimumRule* out) {
    const JsonNode* n = nullptr;
    SSM_TRY(required("g_min", &n));
    if (n->type == JsonNode::kString && n->text == "zero") {
      *out = MinimumRule::kZero;
    } else if (n->type == JsonNode::kString && n->text == "liver_or_tumour") {
      *out = MinimumRule::kLiverOrTumour;
    } else {
      return fail("g_min", "must be \"zero\" or \"liver_or_tumour\"");
    }
    return Status::kOk;
  }

 private:
  const JsonNode& node_;
  size_t index_;
  const char* source_;
  Diagnostics& diag_;
  std::string label_;
};

constexpr double kHuge = 1e9;

Status parse_step(const JsonNode& node, size_t index, const char* source, PipelineStep* step,
                  Diagnostics& diag) {
  StepReader r(node, index, source, diag);
  if (node.type != JsonNode::kObject) {
    return diag.fail(Status::kMalformed, "%s: recipe step %zu is not an object", source, index + 1);
  }
  const JsonNode* kind = nullptr;
  SSM_TRY(r.required("kind", &kind));
  bool known = false;
  for (StepKind k : {StepKind::kPreprocess, StepKind::kInit, StepKind::kEstimate, StepKind::kSsm,
                     StepKind::kRemesh, StepKind::kFreeForm, StepKind::kFillSlices}) {
    if (kind->type == JsonNode::kString && kind->text == kind_name(k)) {
      step->kind = k;
      known = true;
    }
  }
  if (!known) {
    return r.fail("kind",
                  "must be one of \"preprocess\", \"init\", \"estimate\", \"ssm\", \"remesh\", "
                  "\"cffd\", \"fill_slices\"");
  }
  step->name = kind_name(step->kind);
  if (const JsonNode* name = r.find("name")) {
    if (name->type != JsonNode::kString || name->text.empty()) {
      return r.fail("name", "must be a non-empty string");
    }
    step->name = name->text;
  }
  r.set_label(step->name);
  for (const JsonMember& m : node.members) {
    bool allowed = m.key == "kind" || m.key == "name" || m.key == "only_without_tumour";
    for (const char* const* f = kind_fields(step->kind); *f != nullptr; ++f) {
      allowed = allowed || m.key == *f;
    }
    if (!allowed) {
      return r.fail(m.key.c_str(),
                    std::string("is not a field of a \"") + kind_name(step->kind) + "\" step");
    }
  }
  if (r.find("only_without_tumour") != nullptr) {
    SSM_TRY(r.boolean("only_without_tumour", &step->only_without_tumour));
  }
  double v = 0;
  switch (step->kind) {
    case StepKind::kPreprocess: {
      const JsonNode* passes = nullptr;
      SSM_TRY(r.required("passes", &passes));
      if (passes->type != JsonNode::kArray || passes->elements.empty() ||
          passes->elements.size() > 8) {
        return r.fail("passes", "must be an array of 1 to 8 diffusion passes");
      }
      step->passes.clear();
      for (size_t i = 0; i < passes->elements.size(); ++i) {
        StepReader pass(passes->elements[i], index, source, diag);
        if (passes->elements[i].type != JsonNode::kObject) {
          return r.fail("passes", "must hold objects {time, time_step, lambda, sigma_mm}");
        }
        for (const JsonMember& m : passes->elements[i].members) {
          if (m.key != "time" && m.key != "time_step" && m.key != "lambda" && m.key != "sigma_mm") {
            return r.fail(("passes[" + std::to_string(i) + "]." + m.key).c_str(),
                          "is not a field of a diffusion pass");
          }
        }
        DiffusionParameters p;
        const std::string prefix = "passes[" + std::to_string(i) + "].";
        const JsonNode* n = nullptr;
        for (const char* field : {"time", "time_step", "lambda", "sigma_mm"}) {
          n = pass.find(field);
          if (n == nullptr) return r.fail((prefix + field).c_str(), "is missing");
          double* target = field[0] == 'l'                   ? &p.lambda
                           : field[0] == 's'                 ? &p.sigma
                           : std::strcmp(field, "time") == 0 ? &p.time
                                                             : &p.time_step;
          SSM_TRY(r.real_value(*n, (prefix + field).c_str(), 0, kHuge, true, target));
        }
        step->passes.push_back(p);
      }
      break;
    }
    case StepKind::kInit: {
      const JsonNode* position = nullptr;
      SSM_TRY(r.required("position", &position));
      const bool lungs = position->type == JsonNode::kString && position->text == "lungs";
      for (const char* field : {"reference_angle_deg", "gap_mm"}) {
        if (!lungs && r.find(field) != nullptr) {
          return r.fail(field, "belongs to \"position\": \"lungs\" only");
        }
      }
      if (lungs) {
        step->init_lungs = true;
        if (r.find("reference_angle_deg") != nullptr) {
          SSM_TRY(r.real("reference_angle_deg", -180, 180, false,
                         &step->init_lung.reference_angle_deg));
        }
        if (r.find("gap_mm") != nullptr) {
          SSM_TRY(r.real("gap_mm", -100, 100, false, &step->init_lung.gap_mm));
        }
      } else if (position->type == JsonNode::kString && position->text == "box_centre") {
        step->init_box_centre = true;
      } else if (position->type == JsonNode::kArray && position->elements.size() == 3) {
        step->init_box_centre = false;
        for (int a = 0; a < 3; ++a) {
          SSM_TRY(r.real_value(position->elements[static_cast<size_t>(a)], "position", -kHuge,
                               kHuge, false, &step->init_position[a]));
        }
      } else {
        return r.fail("position", "must be \"lungs\", \"box_centre\" or [x, y, z] in mm");
      }
      break;
    }
    case StepKind::kEstimate: SSM_TRY(r.boolean("tumour", &step->estimate_tumour)); break;
    case StepKind::kSsm: {
      SsmStageOptions& o = step->ssm;
      SSM_TRY(r.boolean("shape", &o.shape));
      SSM_TRY(r.whole("modes", 0, 10000, &v));
      o.modes = static_cast<uint32_t>(v);
      if (o.shape && o.modes == 0) return r.fail("modes", "must be >= 1 when \"shape\" is true");
      SSM_TRY(r.real("profile_length_mm", 0, kHuge, true, &o.profile.length));
      SSM_TRY(r.whole("profile_samples", 3, 10000, &v));
      o.profile.samples = static_cast<int>(v);
      SSM_TRY(r.real("epsilon_mm", 0, kHuge, true, &o.epsilon));
      SSM_TRY(r.whole("max_iterations", 1, 100000, &v));
      o.max_iterations = static_cast<int>(v);
      SSM_TRY(r.real("min_scale", 0, 1, true, &o.min_scale));
      SSM_TRY(r.real("max_scale", 1, kHuge, false, &o.max_scale));
      SSM_TRY(r.real("weight_limit", 0, kHuge, true, &o.weight_limit));
      SSM_TRY(r.real("noise_variance_mm2", 0, kHuge, true, &o.noise_variance));
      SSM_TRY(r.minimum(&step->minimum));
      break;
    }
    case StepKind::kFreeForm: {
      FreeFormOptions& o = step->cffd;
      SSM_TRY(r.real("band_radius_mm", 0, kHuge, true, &o.band_radius));
      SSM_TRY(r.real("profile_length_mm", 0, kHuge, true, &o.profile.length));
      SSM_TRY(r.whole("profile_samples", 3, 10000, &v));
      o.profile.samples = static_cast<int>(v);
      SSM_TRY(r.real("epsilon_mm", 0, kHuge, true, &o.epsilon));
      SSM_TRY(r.whole("max_iterations", 1, 100000, &v));
      o.max_iterations = static_cast<int>(v);
      SSM_TRY(r.minimum(&step->minimum));
      break;
    }
    case StepKind::kRemesh:
    case StepKind::kFillSlices: break;
  }
  return Status::kOk;
}

}  // namespace

std::string recipe_json(const std::vector<PipelineStep>& steps) {
  std::string out = "{\n  \"format\": \"ssmkit-liver-recipe\",\n  \"version\": 1,\n  \"steps\": [";
  for (size_t i = 0; i < steps.size(); ++i) {
    const PipelineStep& s = steps[i];
    out += i == 0 ? "\n    {" : ",\n    {";
    out += "\"kind\": " + quote(kind_name(s.kind)) + ", \"name\": " + quote(s.name);
    if (s.only_without_tumour) out += ", \"only_without_tumour\": true";
    const auto minimum = [](MinimumRule m) {
      return std::string(m == MinimumRule::kZero ? "\"zero\"" : "\"liver_or_tumour\"");
    };
    switch (s.kind) {
      case StepKind::kPreprocess:
        out += ", \"passes\": [";
        for (size_t p = 0; p < s.passes.size(); ++p) {
          const DiffusionParameters& d = s.passes[p];
          out += (p == 0 ? "\n      {" : ",\n      {");
          out += "\"time\": " + number(d.time) + ", \"time_step\": " + number(d.time_step) +
                 ", \"lambda\": " + number(d.lambda) + ", \"sigma_mm\": " + number(d.sigma) + "}";
        }
        out += "]";
        break;
      case StepKind::kInit:
        if (s.init_lungs) {
          out += ", \"position\": \"lungs\", \"reference_angle_deg\": " +
                 number(s.init_lung.reference_angle_deg) +
                 ", \"gap_mm\": " + number(s.init_lung.gap_mm);
        } else if (s.init_box_centre) {
          out += ", \"position\": \"box_centre\"";
        } else {
          out += ", \"position\": [" + number(s.init_position[0]) + ", " +
                 number(s.init_position[1]) + ", " + number(s.init_position[2]) + "]";
        }
        break;
      case StepKind::kEstimate:
        out += std::string(", \"tumour\": ") + (s.estimate_tumour ? "true" : "false");
        break;
      case StepKind::kSsm: {
        const SsmStageOptions& o = s.ssm;
        out += std::string(",\n     \"shape\": ") + (o.shape ? "true" : "false") +
               ", \"modes\": " + std::to_string(o.modes) +
               ", \"profile_length_mm\": " + number(o.profile.length) +
               ", \"profile_samples\": " + std::to_string(o.profile.samples) +
               ", \"epsilon_mm\": " + number(o.epsilon) +
               ", \"max_iterations\": " + std::to_string(o.max_iterations) +
               ",\n     \"min_scale\": " + number(o.min_scale) +
               ", \"max_scale\": " + number(o.max_scale) +
               ", \"weight_limit\": " + number(o.weight_limit) +
               ", \"noise_variance_mm2\": " + number(o.noise_variance) +
               ", \"g_min\": " + minimum(s.minimum);
        break;
      }
      case StepKind::kFreeForm: {
        const FreeFormOptions& o = s.cffd;
        out += ",\n     \"band_radius_mm\": " + number(o.band_radius) +
               ", \"profile_length_mm\": " + number(o.profile.length) +
               ", \"profile_samples\": " + std::to_string(o.profile.samples) +
               ", \"epsilon_mm\": " + number(o.epsilon) +
               ", \"max_iterations\": " + std::to_string(o.max_iterations) +
               ", \"g_min\": " + minimum(s.minimum);
        break;
      }
      case StepKind::kRemesh:
      case StepKind::kFillSlices: break;
    }
    out += "}";
  }
  out += "\n  ]\n}\n";
  return out;
}

Status parse_recipe_json(std::string_view text, const char* source, std::vector<PipelineStep>* out,
                         Diagnostics& diag) {
  JsonNode root;
  SSM_TRY(JsonReader(text, source, diag).document(&root));
  auto member = [&](const char* key) -> const JsonNode* {
    for (const JsonMember& m : root.members) {
      if (m.key == key) return &m.value;
    }
    return nullptr;
  };
  const JsonNode* format = root.type == JsonNode::kObject ? member("format") : nullptr;
  if (format == nullptr || format->type != JsonNode::kString ||
      format->text != "ssmkit-liver-recipe") {
    return diag.fail(Status::kMalformed,
                     "%s: not a liver recipe (no \"format\": \"ssmkit-liver-recipe\")", source);
  }
  const JsonNode* version = member("version");
  if (version == nullptr || version->type != JsonNode::kNumber || version->number != 1) {
    return diag.fail(Status::kMalformed, "%s: recipe \"version\" must be 1", source);
  }
  for (const JsonMember& m : root.members) {
    if (m.key != "format" && m.key != "version" && m.key != "steps") {
      return diag.fail(Status::kMalformed, "%s: \"%s\" is not a field of a recipe", source,
                       m.key.c_str());
    }
  }
  const JsonNode* steps = member("steps");
  if (steps == nullptr || steps->type != JsonNode::kArray || steps->elements.empty() ||
      steps->elements.size() > 64) {
    return diag.fail(Status::kMalformed, "%s: recipe \"steps\" must be an array of 1 to 64 steps",
                     source);
  }
  std::vector<PipelineStep> parsed(steps->elements.size());
  for (size_t i = 0; i < parsed.size(); ++i) {
    SSM_TRY(parse_step(steps->elements[i], i, source, &parsed[i], diag));
  }
  *out = std::move(parsed);
  return Status::kOk;
}

Status read_recipe_json(const char* path, std::vector<PipelineStep>* out, Diagnostics& diag) {
  std::string text;
  SSM_TRY(read_whole_file(path, &text, diag));
  return parse_recipe_json(text, path, out, diag);
}

Status write_recipe_json(const char* path, const std::vector<PipelineStep>& steps,
                         Diagnostics& diag) {
  return write_file_atomically(path, recipe_json(steps), diag);
}

}  // namespace ssm
