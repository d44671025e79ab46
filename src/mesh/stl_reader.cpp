#include "mesh/stl_reader.h"

#include <cctype>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <unordered_map>

namespace ssm {
namespace {

struct PointKey {
  uint32_t bits[3];
  bool operator==(const PointKey& other) const {
    return bits[0] == other.bits[0] && bits[1] == other.bits[1] && bits[2] == other.bits[2];
  }
};

struct PointHash {
  size_t operator()(const PointKey& key) const {
    uint64_t h = 1469598103934665603ull;
    for (uint32_t b : key.bits) h = (h ^ b) * 1099511628211ull;
    return static_cast<size_t>(h);
  }
};

PointKey key_of(const float p[3]) {
  PointKey key;
  for (int axis = 0; axis < 3; ++axis) {
    const float value = p[axis] == 0.0f ? 0.0f : p[axis];  // -0 and +0 are one point
    std::memcpy(&key.bits[axis], &value, sizeof value);
  }
  return key;
}

class SoupBuilder {
 public:
  explicit SoupBuilder(PolygonSoup* out) : out_(out) {}
  void reserve(size_t facets) {
    index_.reserve(facets);
    out_->positions.reserve(3 * facets);
    out_->face_indices.reserve(3 * facets);
    out_->face_offsets.reserve(facets + 1);
  }
  void add_facet(const float corners[3][3]) {
    int64_t ids[3];
    for (int c = 0; c < 3; ++c) {
      const auto [at, inserted] =
          index_.try_emplace(key_of(corners[c]), static_cast<uint32_t>(out_->vertex_count()));
      if (inserted) out_->positions.insert(out_->positions.end(), corners[c], corners[c] + 3);
      ids[c] = at->second;
    }
    if (ids[0] == ids[1] || ids[1] == ids[2] || ids[0] == ids[2]) return;  // collapsed
    out_->face_indices.insert(out_->face_indices.end(), ids, ids + 3);
    out_->face_offsets.push_back(static_cast<uint32_t>(out_->face_indices.size()));
  }

 private:
  PolygonSoup* out_;
  std::unordered_map<PointKey, uint32_t, PointHash> index_;
};

float little_endian_float(const unsigned char* b) {
  const uint32_t bits =
      uint32_t{b[0]} | uint32_t{b[1]} << 8 | uint32_t{b[2]} << 16 | uint32_t{b[3]} << 24;
  float value;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}

// The next whitespace-separated token of `text` from `*at`; empty at the end.
std::string_view next_token(std::string_view text, size_t* at) {
  size_t i = *at;
  while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
  const size_t start = i;
  while (i < text.size() && !std::isspace(static_cast<unsigned char>(text[i]))) ++i;
  *at = i;
  return text.substr(start, i - start);
}

}  // namespace

Status read_stl_soup(const char* path, std::string_view bytes, bool binary, PolygonSoup* out,
                     Diagnostics& diag) {
  *out = PolygonSoup();
  SoupBuilder soup(out);
  float corners[3][3];
  if (binary) {
    const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
    const size_t facets = (bytes.size() - 84) / 50;
    soup.reserve(facets);
    for (size_t f = 0; f < facets; ++f) {
      const unsigned char* record = b + 84 + 50 * f + 12;  // past the stored normal
      for (int c = 0; c < 3; ++c) {
        for (int axis = 0; axis < 3; ++axis) {
          corners[c][axis] = little_endian_float(record + 12 * c + 4 * axis);
        }
      }
      soup.add_facet(corners);
    }
    return Status::kOk;
  }
  // Ascii: the preflight checked the keywords and that each facet has three vertex lines of
  // three numbers; only the vertex lines are read here, line by line (a solid's name may hold
  // any word).
  int corner = 0;
  uint64_t facet = 0;
  for (size_t line_start = 0; line_start < bytes.size();) {
    size_t line_end = bytes.find('\n', line_start);
    if (line_end == std::string_view::npos) line_end = bytes.size();
    const std::string_view line = bytes.substr(line_start, line_end - line_start);
    line_start = line_end + 1;
    size_t at = 0;
    const std::string_view keyword = next_token(line, &at);
    if (keyword == "endfacet") {
      ++facet;
      continue;
    }
    if (keyword != "vertex") continue;
    for (int axis = 0; axis < 3; ++axis) {
      const std::string_view number = next_token(line, &at);
      char buffer[64];
      if (number.empty() || number.size() >= sizeof buffer) {
        return diag.fail(Status::kMalformed,
                         "%s: facet %llu: a vertex coordinate is missing or too long", path,
                         static_cast<unsigned long long>(facet));
      }
      std::memcpy(buffer, number.data(), number.size());
      buffer[number.size()] = '\0';
      char* end = nullptr;
      corners[corner][axis] = std::strtof(buffer, &end);
      if (end != buffer + number.size()) {
        return diag.fail(Status::kMalformed, "%s: facet %llu: cannot parse '%s'", path,
                         static_cast<unsigned long long>(facet), buffer);
      }
    }
    if (++corner == 3) {
      soup.add_facet(corners);
      corner = 0;
    }
  }
  return Status::kOk;
}

}  // namespace ssm
