#include "xray_camera_json.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "json_text.h"

namespace ssmkit {
namespace {

std::string numbers(const double* values, int count) {
  std::string out = "[";
  for (int k = 0; k < count; ++k) out += (k ? ", " : "") + json_number(values[k]);
  return out + "]";
}

// A cursor over the text; every failure names what was expected at which byte.
struct Cursor {
  const std::string& text;
  size_t at = 0;
  std::string* error;

  void skip() {
    while (at < text.size() && std::isspace(static_cast<unsigned char>(text[at]))) ++at;
  }
  bool fail(const std::string& what) {
    *error = what + " at byte " + std::to_string(at);
    return false;
  }
  bool expect(char c) {
    skip();
    if (at >= text.size() || text[at] != c) return fail(std::string("expected '") + c + "'");
    ++at;
    return true;
  }
  bool peek(char c) {
    skip();
    return at < text.size() && text[at] == c;
  }
  bool key(std::string* out) {
    if (!expect('"')) return false;
    const size_t end = text.find('"', at);
    if (end == std::string::npos) return fail("unterminated key");
    *out = text.substr(at, end - at);
    at = end + 1;
    return expect(':');
  }
  bool number(const std::string& name, double* out) {
    skip();
    const char* begin = text.c_str() + at;
    char* end = nullptr;
    *out = std::strtod(begin, &end);
    if (end == begin) return fail("\"" + name + "\": expected a number");
    if (!std::isfinite(*out)) return fail("\"" + name + "\": the number is not finite");
    at += static_cast<size_t>(end - begin);
    return true;
  }
  static std::string count_message(const std::string& name, int count) {
    return "\"" + name + "\": expected " + std::to_string(count) + " numbers";
  }
  bool array(const std::string& name, double* out, int count) {
    if (!expect('[')) return false;
    for (int k = 0; k < count; ++k) {
      if (k > 0 && !peek(',')) return fail(count_message(name, count));
      if (k > 0) ++at;
      if (!number(name, out + k)) return false;
    }
    if (!peek(']')) return fail(count_message(name, count));
    ++at;
    return true;
  }
};

}  // namespace

std::string camera_json(const ssm::xray::Camera& c) {
  return "{\"source\": " + numbers(c.source, 3) +
         ", \"detector_origin\": " + numbers(c.detector_origin, 3) +
         ", \"axis_u\": " + numbers(c.axis_u, 3) + ", \"axis_v\": " + numbers(c.axis_v, 3) +
         ", \"pixel_size\": " + numbers(c.pixel_size, 2) +
         ", \"width\": " + std::to_string(c.width) + ", \"height\": " + std::to_string(c.height) +
         "}\n";
}

bool parse_camera_json(const std::string& text, ssm::xray::Camera* out, std::string* error) {
  static const char* const kFields[] = {"source",     "detector_origin", "axis_u", "axis_v",
                                        "pixel_size", "width",           "height"};
  bool seen[7] = {};
  ssm::xray::Camera camera;
  Cursor cursor{text, 0, error};
  if (!cursor.expect('{')) return false;
  bool first = true;
  while (!cursor.peek('}')) {
    if (!first && !cursor.expect(',')) return false;
    first = false;
    std::string name;
    if (!cursor.key(&name)) return false;
    int field = -1;
    for (int k = 0; k < 7; ++k) {
      if (name == kFields[k]) field = k;
    }
    if (field < 0) {
      *error = "unknown key \"" + name +
               "\" (a camera has source, detector_origin, axis_u, axis_v, pixel_size, width, "
               "height)";
      return false;
    }
    if (seen[field]) {
      *error = "key \"" + name + "\" appears twice";
      return false;
    }
    seen[field] = true;
    bool ok = true;
    double whole = 0;
    switch (field) {
      case 0: ok = cursor.array(name, camera.source, 3); break;
      case 1: ok = cursor.array(name, camera.detector_origin, 3); break;
      case 2: ok = cursor.array(name, camera.axis_u, 3); break;
      case 3: ok = cursor.array(name, camera.axis_v, 3); break;
      case 4: ok = cursor.array(name, camera.pixel_size, 2); break;
      default:
        ok = cursor.number(name, &whole);
        if (ok && (whole < 1 || whole > 65536 || whole != std::floor(whole))) {
          *error =
              "\"" + name + "\" is " + json_number(whole) + ", not a pixel count in [1, 65536]";
          return false;
        }
        (field == 5 ? camera.width : camera.height) = static_cast<uint32_t>(whole);
    }
    if (!ok) return false;
  }
  ++cursor.at;
  cursor.skip();
  if (cursor.at != text.size()) return cursor.fail("text after the camera object");
  for (int k = 0; k < 7; ++k) {
    if (!seen[k]) {
      *error = std::string("key \"") + kFields[k] + "\" is missing";
      return false;
    }
  }
  ssm::Diagnostics diag;
  if (ssm::xray::validate_camera(camera, diag) != ssm::Status::kOk) {
    *error = diag.message();
    return false;
  }
  *out = camera;
  return true;
}

}  // namespace ssmkit
