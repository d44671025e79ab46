#include "model/model_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <set>

#include "core/crc32c.h"
#include "core/file_io.h"
#include "core/result.h"

namespace ssm::model {
namespace {

constexpr const char* kWhat = ".ssm file";
constexpr size_t kDirectoryEntrySize = 32;
constexpr size_t kDirectoryEnd = kModelHeaderSize + kModelSectionCount * kDirectoryEntrySize;

// Header field offsets (see the layout in model_file.h).
enum HeaderOffset : size_t {
  kMagicAt = 0,
  kVersionAt = 8,
  kHeaderSizeAt = 12,
  kFileSizeAt = 16,
  kPointCountAt = 24,
  kModeCountAt = 28,
  kTriangleCountAt = 32,
  kLandmarkCountAt = 36,
  kRegionCountAt = 40,
  kMetadataCountAt = 44,
  kSectionCountAt = 48,
  kTrainingShapeCountAt = 52,
  kTotalVarianceAt = 56,
  kPayloadOffsetAt = 64,
  kPayloadSizeAt = 72,
  kPayloadCrcAt = 80,
  kReservedAt = 84,
  kHeaderCrcAt = 124,
};

enum SectionKind : uint32_t {
  kMean = 1,
  kModes = 2,
  kVariances = 3,
  kTriangles = 4,
  kLandmarks = 5,
  kRegions = 6,
  kRegionVertices = 7,
  kMetadata = 8,
  kStrings = 9,
};

const char* section_name(uint32_t kind) {
  static constexpr const char* kNames[] = {"?",         "MEAN",      "MODES",   "VARIANCES",
                                           "TRIANGLES", "LANDMARKS", "REGIONS", "REGION_VERTICES",
                                           "METADATA",  "STRINGS"};
  return kind >= 1 && kind <= kModelSectionCount ? kNames[kind] : "unknown";
}

template <typename T>
T load(const std::byte* at) {
  T value;
  std::memcpy(&value, at, sizeof value);
  return value;
}

template <typename T>
void store(std::byte* at, T value) {
  std::memcpy(at, &value, sizeof value);
}

struct Section {
  uint64_t offset = 0;
  uint64_t size = 0;
};

// A string of the STRINGS section: in range, NUL-terminated, no NUL inside.
Status check_string(std::span<const char> strings, uint32_t offset, uint32_t length,
                    bool allow_empty, const char* owner, size_t index, const char* field,
                    Diagnostics& diag) {
  if (!allow_empty && length == 0) {
    return diag.fail(Status::kMalformed, "%s: %s %zu: %s is empty", kWhat, owner, index, field);
  }
  if (uint64_t{offset} + length >= strings.size()) {
    return diag.fail(Status::kMalformed,
                     "%s: %s %zu: %s (offset %u, length %u) runs past the %zu-byte STRINGS section",
                     kWhat, owner, index, field, offset, length, strings.size());
  }
  if (strings[offset + length] != '\0') {
    return diag.fail(Status::kMalformed, "%s: %s %zu: %s is not NUL-terminated", kWhat, owner,
                     index, field);
  }
  if (std::memchr(strings.data() + offset, '\0', length) != nullptr) {
    return diag.fail(Status::kMalformed, "%s: %s %zu: %s contains a NUL byte", kWhat, owner, index,
                     field);
  }
  return Status::kOk;
}

Status check_finite(std::span<const float> values, const char* section, Diagnostics& diag) {
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      return diag.fail(Status::kNonFinite, "%s: %s[%zu] is %g (must be finite)", kWhat, section, i,
                       static_cast<double>(values[i]));
    }
  }
  return Status::kOk;
}

Status check_header_crc(std::span<const std::byte> bytes, Diagnostics& diag) {
  const uint32_t stored = load<uint32_t>(bytes.data() + kHeaderCrcAt);
  const uint32_t computed = crc32c(bytes.data(), kHeaderCrcAt);
  if (stored != computed) {
    return diag.fail(Status::kChecksum,
                     "%s: header checksum mismatch (stored 0x%08x, computed 0x%08x): the header "
                     "is corrupted",
                     kWhat, stored, computed);
  }
  return Status::kOk;
}

// Checks a count against its limit.
Status check_count(uint32_t value, uint32_t minimum, uint32_t maximum, const char* field,
                   Diagnostics& diag) {
  if (value < minimum || value > maximum) {
    return diag.fail(Status::kMalformed, "%s: %s is %u; it must be in [%u, %u]", kWhat, field,
                     value, minimum, maximum);
  }
  return Status::kOk;
}

template <typename T>
std::span<const T> section_span(std::span<const std::byte> bytes, const Section& section) {
  return std::span<const T>(reinterpret_cast<const T*>(bytes.data() + section.offset),
                            section.size / sizeof(T));
}

uint64_t align_up(uint64_t value) {
  return (value + kModelSectionAlignment - 1) / kModelSectionAlignment * kModelSectionAlignment;
}

// The modes are orthonormal: max |P^T P - I| <= kModeOrthonormalityTolerance, in double
// precision, without allocating (ssm_model_open's projector relies on it; so does every fit).
Status check_modes_orthonormal(const ModelView& view, Diagnostics& diag) {
  const size_t dim = 3 * size_t{view.point_count};
  const float* modes = view.modes.data();
  double worst = 0;
  uint32_t worst_k = 0;
  uint32_t worst_l = 0;
  for (uint32_t k = 0; k < view.mode_count; ++k) {
    const float* a = modes + k * dim;
    for (uint32_t l = 0; l <= k; ++l) {
      const float* b = modes + l * dim;
      double dot = 0;
      for (size_t i = 0; i < dim; ++i) {
        dot += double{a[i]} * double{b[i]};
      }
      const double error = std::fabs(dot - (k == l ? 1.0 : 0.0));
      if (!(error <= worst)) {
        worst = error;
        worst_k = k;
        worst_l = l;
      }
    }
  }
  if (!(worst <= kModeOrthonormalityTolerance)) {
    return diag.fail(Status::kMalformed,
                     "%s: the MODES are not orthonormal (max |P^T P - I| = %g > %g, at modes %u "
                     "and %u)",
                     kWhat, worst, kModeOrthonormalityTolerance, worst_k, worst_l);
  }
  return Status::kOk;
}

// total_variance is the trace of the training covariance, of which the kept modes' variances are
// a part: it cannot be smaller than their sum.
Status check_total_variance(const ModelView& view, Diagnostics& diag) {
  double sum = 0;
  for (const float variance : view.variances) {
    sum += variance;
  }
  if (!(view.total_variance >= sum * (1 - kTotalVarianceSlack))) {
    return diag.fail(Status::kMalformed,
                     "%s: total_variance is %g, less than the sum of the VARIANCES (%g): it is "
                     "the trace of the training covariance, which includes every mode",
                     kWhat, view.total_variance, sum);
  }
  return Status::kOk;
}

uint32_t name_offset_of(const LandmarkRecord& record) { return record.name_offset; }
uint32_t name_length_of(const LandmarkRecord& record) { return record.name_length; }
uint32_t name_offset_of(const RegionRecord& record) { return record.name_offset; }
uint32_t name_length_of(const RegionRecord& record) { return record.name_length; }
uint32_t name_offset_of(const MetadataRecord& record) { return record.key_offset; }
uint32_t name_length_of(const MetadataRecord& record) { return record.key_length; }

// Names (landmarks, regions, metadata keys) are unique, as the writer keeps them: a lookup by
// name must not depend on which duplicate it finds. Pairwise, allocation-free; the counts are
// limited to 4096, so at most ~8.4 million comparisons, most ending at the length.
template <typename Record>
Status check_unique_names(const ModelView& view, std::span<const Record> records, const char* owner,
                          Diagnostics& diag) {
  for (size_t i = 1; i < records.size(); ++i) {
    const std::string_view name =
        view.string(name_offset_of(records[i]), name_length_of(records[i]));
    for (size_t j = 0; j < i; ++j) {
      if (name_length_of(records[j]) == name.size() &&
          view.string(name_offset_of(records[j]), name_length_of(records[j])) == name) {
        return diag.fail(Status::kMalformed, "%s: %ss %zu and %zu are both named \"%s\"", kWhat,
                         owner, j, i, view.c_string(name_offset_of(records[i])));
      }
    }
  }
  return Status::kOk;
}

}  // namespace

std::string_view ModelView::metadata_value(std::string_view key) const {
  for (const auto& record : metadata) {
    if (string(record.key_offset, record.key_length) == key) {
      return string(record.value_offset, record.value_length);
    }
  }
  return {};
}

uint32_t ModelView::find_landmark(std::string_view name) const {
  for (size_t i = 0; i < landmarks.size(); ++i) {
    if (landmark_name(static_cast<uint32_t>(i)) == name) return static_cast<uint32_t>(i);
  }
  return kNotFound;
}

uint32_t ModelView::find_region(std::string_view name) const {
  for (size_t i = 0; i < regions.size(); ++i) {
    if (region_name(static_cast<uint32_t>(i)) == name) return static_cast<uint32_t>(i);
  }
  return kNotFound;
}

ModelView::LandmarkWeights ModelView::landmark_weights(uint32_t index) const {
  const LandmarkRecord& record = landmarks[index];
  if (record.kind == static_cast<uint32_t>(LandmarkKind::kVertex)) {
    return {{record.element, record.element, record.element}, {1, 0, 0}};
  }
  const uint32_t* corner = &triangles[3 * size_t{record.element}];
  return {{corner[0], corner[1], corner[2]},
          {record.barycentric[0], record.barycentric[1], record.barycentric[2]}};
}

void ModelView::landmark_position(uint32_t index, std::span<const float> positions,
                                  double out[3]) const {
  const LandmarkWeights w = landmark_weights(index);
  for (int axis = 0; axis < 3; ++axis) {
    double sum = 0;
    for (int c = 0; c < 3; ++c) {
      sum += double{w.weight[c]} * positions[3 * size_t{w.vertex[c]} + axis];
    }
    out[axis] = sum;
  }
}

Status open_model_view(std::span<const std::byte> bytes, ModelView* view, Diagnostics& diag) {
  if (view == nullptr) {
    return diag.fail(Status::kNullArgument, "%s: view is NULL", kWhat);
  }
  *view = ModelView{};
  if constexpr (std::endian::native != std::endian::little) {
    return diag.fail(Status::kUnsupported,
                     "%s: this host is big-endian; models are opened in place only on "
                     "little-endian hosts",
                     kWhat);
  }
  const size_t size = bytes.size();
  if (size >= sizeof kModelMagic &&
      std::memcmp(bytes.data(), kModelMagic, sizeof kModelMagic) != 0) {
    return diag.fail(Status::kMalformed,
                     "%s: not an ssmkit model (the first 8 bytes are not the .ssm magic "
                     "89 53 53 4D 0D 0A 1A 0A)",
                     kWhat);
  }
  if (size < kModelHeaderSize) {
    return diag.fail(Status::kMalformed, "%s: truncated: %zu bytes, but the header alone has %zu",
                     kWhat, size, kModelHeaderSize);
  }
  if (reinterpret_cast<uintptr_t>(bytes.data()) % alignof(float) != 0) {
    return diag.fail(Status::kInvalidArgument,
                     "%s: the buffer at %p is not 4-byte aligned (the arrays are read in place)",
                     kWhat, static_cast<const void*>(bytes.data()));
  }
  const std::byte* data = bytes.data();
  const uint32_t version = load<uint32_t>(data + kVersionAt);
  if (version != kModelFormatVersion) {
    // A flipped bit in the version field is corruption, not a newer file: say which.
    Diagnostics crc_diag;
    if (check_header_crc(bytes, crc_diag) != Status::kOk) {
      return diag.fail(Status::kChecksum,
                       "%s: header checksum mismatch and the format version field reads %u "
                       "(this ssmkit reads version %u): the header is corrupted",
                       kWhat, version, kModelFormatVersion);
    }
    return diag.fail(Status::kVersionMismatch,
                     "%s: format version %u; this ssmkit reads version %u only", kWhat, version,
                     kModelFormatVersion);
  }
  SSM_TRY(check_header_crc(bytes, diag));

  const uint32_t header_size = load<uint32_t>(data + kHeaderSizeAt);
  if (header_size != kModelHeaderSize) {
    return diag.fail(Status::kMalformed, "%s: header_size is %u, expected %zu", kWhat, header_size,
                     kModelHeaderSize);
  }
  const uint64_t file_size = load<uint64_t>(data + kFileSizeAt);
  if (file_size > kMaxModelFileSize) {
    return diag.fail(Status::kMalformed, "%s: file_size %llu is beyond the limit %llu", kWhat,
                     static_cast<unsigned long long>(file_size),
                     static_cast<unsigned long long>(kMaxModelFileSize));
  }
  if (file_size > size) {
    return diag.fail(Status::kMalformed,
                     "%s: truncated: the header says %llu bytes, but %zu were given", kWhat,
                     static_cast<unsigned long long>(file_size), size);
  }
  if (file_size < size) {
    return diag.fail(Status::kMalformed,
                     "%s: %zu bytes were given, but the header says the file has %llu (trailing "
                     "data)",
                     kWhat, size, static_cast<unsigned long long>(file_size));
  }
  const uint32_t point_count = load<uint32_t>(data + kPointCountAt);
  const uint32_t mode_count = load<uint32_t>(data + kModeCountAt);
  const uint32_t triangle_count = load<uint32_t>(data + kTriangleCountAt);
  const uint32_t landmark_count = load<uint32_t>(data + kLandmarkCountAt);
  const uint32_t region_count = load<uint32_t>(data + kRegionCountAt);
  const uint32_t metadata_count = load<uint32_t>(data + kMetadataCountAt);
  const uint32_t section_count = load<uint32_t>(data + kSectionCountAt);
  const uint32_t training_shape_count = load<uint32_t>(data + kTrainingShapeCountAt);
  const double total_variance = load<double>(data + kTotalVarianceAt);
  SSM_TRY(check_count(point_count, 1, kMaxModelPoints, "point_count", diag));
  SSM_TRY(check_count(mode_count, 1, kMaxModelModes, "mode_count", diag));
  SSM_TRY(check_count(triangle_count, 0, kMaxModelTriangles, "triangle_count", diag));
  SSM_TRY(check_count(landmark_count, 0, kMaxModelLandmarks, "landmark_count", diag));
  SSM_TRY(check_count(region_count, 0, kMaxModelRegions, "region_count", diag));
  SSM_TRY(check_count(metadata_count, 0, kMaxModelMetadata, "metadata_count", diag));
  if (section_count != kModelSectionCount) {
    return diag.fail(Status::kMalformed, "%s: section_count is %u, expected %zu", kWhat,
                     section_count, kModelSectionCount);
  }
  SSM_TRY(
      check_count(training_shape_count, 0, kMaxModelTrainingShapes, "training_shape_count", diag));
  if (training_shape_count != 0 && mode_count > training_shape_count - 1) {
    return diag.fail(Status::kMalformed,
                     "%s: %u modes from %u training shapes (at most n - 1 = %u are possible)",
                     kWhat, mode_count, training_shape_count, training_shape_count - 1);
  }
  if (!std::isfinite(total_variance) || total_variance < 0) {
    return diag.fail(Status::kMalformed, "%s: total_variance is %g", kWhat, total_variance);
  }
  const uint64_t payload_offset = load<uint64_t>(data + kPayloadOffsetAt);
  const uint64_t payload_size = load<uint64_t>(data + kPayloadSizeAt);
  if (payload_offset != kModelHeaderSize || payload_size != file_size - kModelHeaderSize) {
    return diag.fail(Status::kMalformed,
                     "%s: the payload is at %llu with %llu bytes; expected %zu with %llu", kWhat,
                     static_cast<unsigned long long>(payload_offset),
                     static_cast<unsigned long long>(payload_size), kModelHeaderSize,
                     static_cast<unsigned long long>(file_size - kModelHeaderSize));
  }
  for (size_t at = kReservedAt; at < kHeaderCrcAt; ++at) {
    if (data[at] != std::byte{0}) {
      return diag.fail(Status::kMalformed, "%s: reserved header byte %zu is not zero", kWhat, at);
    }
  }
  if (file_size < kDirectoryEnd) {
    return diag.fail(Status::kMalformed,
                     "%s: truncated: %llu bytes cannot hold the %zu-entry section directory", kWhat,
                     static_cast<unsigned long long>(file_size), kModelSectionCount);
  }
  const uint32_t stored_payload_crc = load<uint32_t>(data + kPayloadCrcAt);
  const uint32_t payload_crc = crc32c(data + kModelHeaderSize, payload_size);
  if (stored_payload_crc != payload_crc) {
    return diag.fail(Status::kChecksum,
                     "%s: payload checksum mismatch (stored 0x%08x, computed 0x%08x over %llu "
                     "bytes): the file is corrupted",
                     kWhat, stored_payload_crc, payload_crc,
                     static_cast<unsigned long long>(payload_size));
  }

  // The directory: each kind once, aligned, ordered, inside the file, of the expected size.
  const uint64_t dim = uint64_t{3} * point_count;
  const uint64_t expected_size[kModelSectionCount + 1] = {
      0,
      dim * 4,
      dim * mode_count * 4,
      uint64_t{mode_count} * 4,
      uint64_t{triangle_count} * 12,
      uint64_t{landmark_count} * sizeof(LandmarkRecord),
      uint64_t{region_count} * sizeof(RegionRecord),
      UINT64_MAX,  // REGION_VERTICES: checked against the regions below
      uint64_t{metadata_count} * sizeof(MetadataRecord),
      UINT64_MAX,  // STRINGS: any size
  };
  Section sections[kModelSectionCount + 1];
  bool seen[kModelSectionCount + 1] = {};
  uint64_t previous_end = kDirectoryEnd;
  for (size_t i = 0; i < kModelSectionCount; ++i) {
    const std::byte* entry = data + kModelHeaderSize + i * kDirectoryEntrySize;
    const uint32_t kind = load<uint32_t>(entry);
    const uint32_t reserved = load<uint32_t>(entry + 4);
    const uint64_t offset = load<uint64_t>(entry + 8);
    const uint64_t section_size = load<uint64_t>(entry + 16);
    const uint64_t reserved_tail = load<uint64_t>(entry + 24);
    if (kind < 1 || kind > kModelSectionCount) {
      return diag.fail(Status::kMalformed, "%s: directory entry %zu has unknown section kind %u",
                       kWhat, i, kind);
    }
    const char* name = section_name(kind);
    if (seen[kind]) {
      return diag.fail(Status::kMalformed, "%s: section %s appears twice in the directory", kWhat,
                       name);
    }
    seen[kind] = true;
    if (reserved != 0 || reserved_tail != 0) {
      return diag.fail(Status::kMalformed, "%s: section %s: reserved directory fields not zero",
                       kWhat, name);
    }
    if (offset % kModelSectionAlignment != 0) {
      return diag.fail(Status::kMalformed, "%s: section %s at offset %llu is not 64-byte aligned",
                       kWhat, name, static_cast<unsigned long long>(offset));
    }
    if (offset < previous_end) {
      return diag.fail(Status::kMalformed,
                       "%s: section %s at offset %llu overlaps the directory or the previous "
                       "section (which ends at %llu)",
                       kWhat, name, static_cast<unsigned long long>(offset),
                       static_cast<unsigned long long>(previous_end));
    }
    if (offset > file_size || section_size > file_size - offset) {
      return diag.fail(Status::kMalformed,
                       "%s: section %s (%llu bytes at offset %llu) runs past the end of the "
                       "%llu-byte file",
                       kWhat, name, static_cast<unsigned long long>(section_size),
                       static_cast<unsigned long long>(offset),
                       static_cast<unsigned long long>(file_size));
    }
    if (expected_size[kind] != UINT64_MAX && section_size != expected_size[kind]) {
      return diag.fail(Status::kMalformed,
                       "%s: section %s has %llu bytes, but the header's counts need %llu", kWhat,
                       name, static_cast<unsigned long long>(section_size),
                       static_cast<unsigned long long>(expected_size[kind]));
    }
    if (kind == kRegionVertices && section_size % 4 != 0) {
      return diag.fail(Status::kMalformed,
                       "%s: section REGION_VERTICES has %llu bytes, not a whole number of u32 ids",
                       kWhat, static_cast<unsigned long long>(section_size));
    }
    sections[kind] = Section{offset, section_size};
    previous_end = offset + section_size;
  }

  ModelView result;
  result.format_version = version;
  result.point_count = point_count;
  result.mode_count = mode_count;
  result.training_shape_count = training_shape_count;
  result.total_variance = total_variance;
  result.mean = section_span<float>(bytes, sections[kMean]);
  result.modes = section_span<float>(bytes, sections[kModes]);
  result.variances = section_span<float>(bytes, sections[kVariances]);
  result.triangles = section_span<uint32_t>(bytes, sections[kTriangles]);
  result.landmarks = section_span<LandmarkRecord>(bytes, sections[kLandmarks]);
  result.regions = section_span<RegionRecord>(bytes, sections[kRegions]);
  result.region_vertices = section_span<uint32_t>(bytes, sections[kRegionVertices]);
  result.metadata = section_span<MetadataRecord>(bytes, sections[kMetadata]);
  result.strings = section_span<char>(bytes, sections[kStrings]);

  // Contents.
  SSM_TRY(check_finite(result.mean, "MEAN", diag));
  SSM_TRY(check_finite(result.modes, "MODES", diag));
  for (uint32_t k = 0; k < mode_count; ++k) {
    const float variance = result.variances[k];
    if (!std::isfinite(variance) || !(variance > 0)) {
      return diag.fail(Status::kMalformed, "%s: VARIANCES[%u] is %g (must be finite and > 0)",
                       kWhat, k, static_cast<double>(variance));
    }
    if (k > 0 && variance > result.variances[k - 1]) {
      return diag.fail(Status::kMalformed,
                       "%s: VARIANCES are not sorted: [%u] = %g is larger than [%u] = %g", kWhat, k,
                       static_cast<double>(variance), k - 1,
                       static_cast<double>(result.variances[k - 1]));
    }
  }
  SSM_TRY(check_modes_orthonormal(result, diag));
  SSM_TRY(check_total_variance(result, diag));
  for (size_t i = 0; i < result.triangles.size(); ++i) {
    if (result.triangles[i] >= point_count) {
      return diag.fail(Status::kMalformed, "%s: triangle %zu uses vertex %u of %u", kWhat, i / 3,
                       result.triangles[i], point_count);
    }
  }
  for (size_t f = 0; f < result.triangles.size() / 3; ++f) {
    const uint32_t* v = result.triangles.data() + 3 * f;
    if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) {
      return diag.fail(Status::kMalformed,
                       "%s: triangle %zu is degenerate (vertices %u, %u, %u: a triangle needs "
                       "three distinct vertices)",
                       kWhat, f, v[0], v[1], v[2]);
    }
  }
  for (size_t i = 0; i < result.landmarks.size(); ++i) {
    const LandmarkRecord& landmark = result.landmarks[i];
    SSM_TRY(check_string(result.strings, landmark.name_offset, landmark.name_length, false,
                         "landmark", i, "name", diag));
    if (landmark.reserved != 0) {
      return diag.fail(Status::kMalformed, "%s: landmark %zu: reserved field is not zero", kWhat,
                       i);
    }
    const float* w = landmark.barycentric;
    if (landmark.kind == static_cast<uint32_t>(LandmarkKind::kVertex)) {
      if (landmark.element >= point_count) {
        return diag.fail(Status::kMalformed, "%s: landmark %zu (%s) is vertex %u of %u", kWhat, i,
                         result.c_string(landmark.name_offset), landmark.element, point_count);
      }
      if (!(w[0] == 1 && w[1] == 0 && w[2] == 0)) {
        return diag.fail(Status::kMalformed,
                         "%s: landmark %zu (%s) is a vertex landmark with barycentric weights "
                         "(%g, %g, %g); they must be (1, 0, 0)",
                         kWhat, i, result.c_string(landmark.name_offset), static_cast<double>(w[0]),
                         static_cast<double>(w[1]), static_cast<double>(w[2]));
      }
    } else if (landmark.kind == static_cast<uint32_t>(LandmarkKind::kSurfacePoint)) {
      if (landmark.element >= triangle_count) {
        return diag.fail(Status::kMalformed, "%s: landmark %zu (%s) is on triangle %u of %u", kWhat,
                         i, result.c_string(landmark.name_offset), landmark.element,
                         triangle_count);
      }
      const double sum = double{w[0]} + w[1] + w[2];
      const bool each_in_range = w[0] >= -1e-6f && w[0] <= 1.000001f && w[1] >= -1e-6f &&
                                 w[1] <= 1.000001f && w[2] >= -1e-6f && w[2] <= 1.000001f;
      if (!each_in_range || !(std::fabs(sum - 1) <= 1e-5)) {
        return diag.fail(Status::kMalformed,
                         "%s: landmark %zu (%s) has barycentric weights (%g, %g, %g): each must "
                         "be in [0, 1] and they must sum to 1",
                         kWhat, i, result.c_string(landmark.name_offset), static_cast<double>(w[0]),
                         static_cast<double>(w[1]), static_cast<double>(w[2]));
      }
    } else {
      return diag.fail(Status::kMalformed,
                       "%s: landmark %zu has kind %u (0 = vertex, 1 = surface point)", kWhat, i,
                       landmark.kind);
    }
  }
  uint64_t next_first = 0;
  for (size_t i = 0; i < result.regions.size(); ++i) {
    const RegionRecord& region = result.regions[i];
    SSM_TRY(check_string(result.strings, region.name_offset, region.name_length, false, "region", i,
                         "name", diag));
    if (region.first != next_first) {
      return diag.fail(Status::kMalformed,
                       "%s: region %zu (%s) starts at %u, expected %llu (regions tile "
                       "REGION_VERTICES in order)",
                       kWhat, i, result.c_string(region.name_offset), region.first,
                       static_cast<unsigned long long>(next_first));
    }
    next_first += region.count;
    if (next_first > result.region_vertices.size()) {
      return diag.fail(Status::kMalformed,
                       "%s: region %zu (%s) ends at %llu, past the %zu REGION_VERTICES", kWhat, i,
                       result.c_string(region.name_offset),
                       static_cast<unsigned long long>(next_first), result.region_vertices.size());
    }
  }
  if (next_first != result.region_vertices.size()) {
    return diag.fail(Status::kMalformed, "%s: the regions use %llu of the %zu REGION_VERTICES",
                     kWhat, static_cast<unsigned long long>(next_first),
                     result.region_vertices.size());
  }
  for (size_t i = 0; i < result.region_vertices.size(); ++i) {
    if (result.region_vertices[i] >= point_count) {
      return diag.fail(Status::kMalformed, "%s: REGION_VERTICES[%zu] is vertex %u of %u", kWhat, i,
                       result.region_vertices[i], point_count);
    }
  }
  for (size_t i = 0; i < result.metadata.size(); ++i) {
    const MetadataRecord& record = result.metadata[i];
    SSM_TRY(check_string(result.strings, record.key_offset, record.key_length, false, "metadata", i,
                         "key", diag));
    SSM_TRY(check_string(result.strings, record.value_offset, record.value_length, true, "metadata",
                         i, "value", diag));
  }
  SSM_TRY(check_unique_names(result, result.landmarks, "landmark", diag));
  SSM_TRY(check_unique_names(result, result.regions, "region", diag));
  SSM_TRY(check_unique_names(result, result.metadata, "metadata key", diag));
  *view = result;
  return Status::kOk;
}

// ---- Writing ------------------------------------------------------------------------------------

namespace {

class StringTable {
 public:
  // Appends `text` with its NUL and returns its offset.
  uint32_t add(const std::string& text) {
    const auto offset = static_cast<uint32_t>(bytes_.size());
    bytes_.insert(bytes_.end(), text.begin(), text.end());
    bytes_.push_back('\0');
    return offset;
  }
  const std::vector<char>& bytes() const { return bytes_; }

 private:
  std::vector<char> bytes_;
};

Status check_name(const std::string& name, bool allow_empty, const char* owner, size_t index,
                  Diagnostics& diag) {
  if (!allow_empty && name.empty()) {
    return diag.fail(Status::kInvalidArgument, "serialize_model: %s %zu has an empty name", owner,
                     index);
  }
  if (name.find('\0') != std::string::npos) {
    return diag.fail(Status::kInvalidArgument, "serialize_model: %s %zu contains a NUL byte", owner,
                     index);
  }
  if (name.size() > UINT32_MAX / 2) {
    return diag.fail(Status::kInvalidArgument, "serialize_model: %s %zu is %zu bytes long", owner,
                     index, name.size());
  }
  return Status::kOk;
}

template <typename Names>
Status check_unique(const Names& names, const char* owner, Diagnostics& diag) {
  std::set<std::string> seen;
  for (const auto& name : names) {
    if (!seen.insert(name).second) {
      return diag.fail(Status::kInvalidArgument, "serialize_model: two %ss are named \"%s\"", owner,
                       name.c_str());
    }
  }
  return Status::kOk;
}

}  // namespace

Status serialize_model(const ModelContents& contents, std::vector<std::byte>* bytes,
                       Diagnostics& diag) {
  if (bytes == nullptr) {
    return diag.fail(Status::kNullArgument, "serialize_model: bytes is NULL");
  }
  bytes->clear();
  const uint64_t m = contents.point_count;
  const uint64_t d = contents.variances.size();
  if (m < 1 || m > kMaxModelPoints) {
    return diag.fail(Status::kInvalidArgument, "serialize_model: point_count %llu not in [1, %u]",
                     static_cast<unsigned long long>(m), kMaxModelPoints);
  }
  if (d < 1 || d > kMaxModelModes) {
    return diag.fail(Status::kInvalidArgument, "serialize_model: %llu modes; must be in [1, %u]",
                     static_cast<unsigned long long>(d), kMaxModelModes);
  }
  if (contents.mean.size() != 3 * m || contents.modes.size() != 3 * m * d) {
    return diag.fail(Status::kInvalidArgument,
                     "serialize_model: mean has %zu and modes %zu floats; %llu points and %llu "
                     "modes need %llu and %llu",
                     contents.mean.size(), contents.modes.size(),
                     static_cast<unsigned long long>(m), static_cast<unsigned long long>(d),
                     static_cast<unsigned long long>(3 * m),
                     static_cast<unsigned long long>(3 * m * d));
  }
  if (contents.triangles.size() % 3 != 0 || contents.triangles.size() / 3 > kMaxModelTriangles) {
    return diag.fail(Status::kInvalidArgument,
                     "serialize_model: %zu triangle indices (need a multiple of 3, at most %u "
                     "triangles)",
                     contents.triangles.size(), kMaxModelTriangles);
  }
  if (contents.landmarks.size() > kMaxModelLandmarks ||
      contents.regions.size() > kMaxModelRegions || contents.metadata.size() > kMaxModelMetadata) {
    return diag.fail(Status::kInvalidArgument,
                     "serialize_model: %zu landmarks, %zu regions, %zu metadata entries exceed "
                     "the limits %u, %u, %u",
                     contents.landmarks.size(), contents.regions.size(), contents.metadata.size(),
                     kMaxModelLandmarks, kMaxModelRegions, kMaxModelMetadata);
  }
  std::vector<std::string> landmark_names;
  std::vector<std::string> region_names;
  std::vector<std::string> metadata_keys;
  for (size_t i = 0; i < contents.landmarks.size(); ++i) {
    SSM_TRY(check_name(contents.landmarks[i].name, false, "landmark", i, diag));
    landmark_names.push_back(contents.landmarks[i].name);
  }
  for (size_t i = 0; i < contents.regions.size(); ++i) {
    SSM_TRY(check_name(contents.regions[i].name, false, "region", i, diag));
    region_names.push_back(contents.regions[i].name);
  }
  for (size_t i = 0; i < contents.metadata.size(); ++i) {
    SSM_TRY(check_name(contents.metadata[i].first, false, "metadata key", i, diag));
    SSM_TRY(check_name(contents.metadata[i].second, true, "metadata value", i, diag));
    metadata_keys.push_back(contents.metadata[i].first);
  }
  SSM_TRY(check_unique(landmark_names, "landmark", diag));
  SSM_TRY(check_unique(region_names, "region", diag));
  SSM_TRY(check_unique(metadata_keys, "metadata key", diag));

  // Records and strings.
  StringTable strings;
  std::vector<LandmarkRecord> landmarks;
  for (const auto& landmark : contents.landmarks) {
    LandmarkRecord record{};
    record.name_offset = strings.add(landmark.name);
    record.name_length = static_cast<uint32_t>(landmark.name.size());
    record.kind = static_cast<uint32_t>(landmark.kind);
    record.element = landmark.element;
    for (int c = 0; c < 3; ++c) {
      record.barycentric[c] = landmark.barycentric[c];
    }
    landmarks.push_back(record);
  }
  std::vector<RegionRecord> regions;
  std::vector<uint32_t> region_vertices;
  for (const auto& region : contents.regions) {
    RegionRecord record{};
    record.name_offset = strings.add(region.name);
    record.name_length = static_cast<uint32_t>(region.name.size());
    record.first = static_cast<uint32_t>(region_vertices.size());
    record.count = static_cast<uint32_t>(region.vertices.size());
    region_vertices.insert(region_vertices.end(), region.vertices.begin(), region.vertices.end());
    regions.push_back(record);
  }
  std::vector<MetadataRecord> metadata;
  for (const auto& [key, value] : contents.metadata) {
    MetadataRecord record{};
    record.key_offset = strings.add(key);
    record.key_length = static_cast<uint32_t>(key.size());
    record.value_offset = strings.add(value);
    record.value_length = static_cast<uint32_t>(value.size());
    metadata.push_back(record);
  }
  if (strings.bytes().size() > UINT32_MAX) {
    return diag.fail(Status::kInvalidArgument,
                     "serialize_model: %zu bytes of strings (limit 4 GiB)", strings.bytes().size());
  }

  struct Piece {
    uint32_t kind;
    const void* data;
    uint64_t size;
  };
  const Piece pieces[kModelSectionCount] = {
      {kMean, contents.mean.data(), contents.mean.size() * sizeof(float)},
      {kModes, contents.modes.data(), contents.modes.size() * sizeof(float)},
      {kVariances, contents.variances.data(), contents.variances.size() * sizeof(float)},
      {kTriangles, contents.triangles.data(), contents.triangles.size() * sizeof(uint32_t)},
      {kLandmarks, landmarks.data(), landmarks.size() * sizeof(LandmarkRecord)},
      {kRegions, regions.data(), regions.size() * sizeof(RegionRecord)},
      {kRegionVertices, region_vertices.data(), region_vertices.size() * sizeof(uint32_t)},
      {kMetadata, metadata.data(), metadata.size() * sizeof(MetadataRecord)},
      {kStrings, strings.bytes().data(), strings.bytes().size()},
  };
  uint64_t offsets[kModelSectionCount];
  uint64_t cursor = kDirectoryEnd;
  for (size_t i = 0; i < kModelSectionCount; ++i) {
    offsets[i] = align_up(cursor);
    cursor = offsets[i] + pieces[i].size;
  }
  const uint64_t file_size = align_up(cursor);
  if (file_size > kMaxModelFileSize) {
    return diag.fail(Status::kInvalidArgument, "serialize_model: %llu bytes exceed the limit %llu",
                     static_cast<unsigned long long>(file_size),
                     static_cast<unsigned long long>(kMaxModelFileSize));
  }

  bytes->assign(file_size, std::byte{0});
  std::byte* out = bytes->data();
  std::memcpy(out + kMagicAt, kModelMagic, sizeof kModelMagic);
  store<uint32_t>(out + kVersionAt, kModelFormatVersion);
  store<uint32_t>(out + kHeaderSizeAt, kModelHeaderSize);
  store<uint64_t>(out + kFileSizeAt, file_size);
  store<uint32_t>(out + kPointCountAt, static_cast<uint32_t>(m));
  store<uint32_t>(out + kModeCountAt, static_cast<uint32_t>(d));
  store<uint32_t>(out + kTriangleCountAt, static_cast<uint32_t>(contents.triangles.size() / 3));
  store<uint32_t>(out + kLandmarkCountAt, static_cast<uint32_t>(landmarks.size()));
  store<uint32_t>(out + kRegionCountAt, static_cast<uint32_t>(regions.size()));
  store<uint32_t>(out + kMetadataCountAt, static_cast<uint32_t>(metadata.size()));
  store<uint32_t>(out + kSectionCountAt, kModelSectionCount);
  store<uint32_t>(out + kTrainingShapeCountAt, contents.training_shape_count);
  store<double>(out + kTotalVarianceAt, contents.total_variance);
  store<uint64_t>(out + kPayloadOffsetAt, kModelHeaderSize);
  store<uint64_t>(out + kPayloadSizeAt, file_size - kModelHeaderSize);
  for (size_t i = 0; i < kModelSectionCount; ++i) {
    std::byte* entry = out + kModelHeaderSize + i * kDirectoryEntrySize;
    store<uint32_t>(entry, pieces[i].kind);
    store<uint64_t>(entry + 8, offsets[i]);
    store<uint64_t>(entry + 16, pieces[i].size);
    if (pieces[i].size > 0) {
      std::memcpy(out + offsets[i], pieces[i].data, pieces[i].size);
    }
  }
  seal_model_checksums(*bytes);

  // What we write must read back: the reader's content checks (finite values, sorted variances,
  // ids in range) are the writer's too.
  ModelView view;
  const Status reread = open_model_view(*bytes, &view, diag);
  if (reread != Status::kOk) {
    bytes->clear();
    (void)diag.add_context("serialize_model: the model is invalid: ");
    return reread == Status::kMalformed || reread == Status::kNonFinite ? Status::kInvalidArgument
                                                                        : reread;
  }
  return Status::kOk;
}

void seal_model_checksums(std::span<std::byte> bytes) {
  if (bytes.size() < kModelHeaderSize) {
    return;
  }
  store<uint32_t>(bytes.data() + kPayloadCrcAt,
                  crc32c(bytes.data() + kModelHeaderSize, bytes.size() - kModelHeaderSize));
  store<uint32_t>(bytes.data() + kHeaderCrcAt, crc32c(bytes.data(), kHeaderCrcAt));
}

Status write_model_file(const std::string& path, const ModelContents& contents, Diagnostics& diag) {
  std::vector<std::byte> bytes;
  SSM_TRY(serialize_model(contents, &bytes, diag));
  return write_file_atomically(
      path.c_str(), std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()),
      diag);
}

Status read_file_bytes(const std::string& path, std::vector<std::byte>* bytes, Diagnostics& diag) {
  if (bytes == nullptr) {
    return diag.fail(Status::kNullArgument, "read_file_bytes: bytes is NULL");
  }
  bytes->clear();
  int fd = -1;
  SSM_TRY(open_regular_file(path.c_str(), &fd, diag));
  struct stat info {};
  if (::fstat(fd, &info) != 0) {
    const int error = errno;
    ::close(fd);
    return diag.fail(Status::kIo, "%s: cannot stat: %s", path.c_str(), std::strerror(error));
  }
  bytes->resize(static_cast<size_t>(info.st_size));
  size_t done = 0;
  while (done < bytes->size()) {
    const ssize_t got = ::read(fd, bytes->data() + done, bytes->size() - done);
    if (got < 0 && errno == EINTR) {
      continue;
    }
    if (got <= 0) {
      const int error = got < 0 ? errno : 0;
      ::close(fd);
      bytes->clear();
      return diag.fail(Status::kIo, "reading %s: %s", path.c_str(),
                       error != 0 ? std::strerror(error) : "the file shrank while being read");
    }
    done += static_cast<size_t>(got);
  }
  ::close(fd);
  return Status::kOk;
}

ModelContents contents_from_view(const ModelView& view) {
  ModelContents contents;
  contents.point_count = view.point_count;
  contents.mean.assign(view.mean.begin(), view.mean.end());
  contents.modes.assign(view.modes.begin(), view.modes.end());
  contents.variances.assign(view.variances.begin(), view.variances.end());
  contents.triangles.assign(view.triangles.begin(), view.triangles.end());
  for (const auto& record : view.landmarks) {
    Landmark landmark;
    landmark.name = std::string(view.string(record.name_offset, record.name_length));
    landmark.kind = static_cast<LandmarkKind>(record.kind);
    landmark.element = record.element;
    for (int c = 0; c < 3; ++c) {
      landmark.barycentric[c] = record.barycentric[c];
    }
    contents.landmarks.push_back(std::move(landmark));
  }
  for (size_t i = 0; i < view.regions.size(); ++i) {
    Region region;
    region.name =
        std::string(view.string(view.regions[i].name_offset, view.regions[i].name_length));
    const auto ids = view.region(i);
    region.vertices.assign(ids.begin(), ids.end());
    contents.regions.push_back(std::move(region));
  }
  for (const auto& record : view.metadata) {
    contents.metadata.emplace_back(
        std::string(view.string(record.key_offset, record.key_length)),
        std::string(view.string(record.value_offset, record.value_length)));
  }
  contents.training_shape_count = view.training_shape_count;
  contents.total_variance = view.total_variance;
  return contents;
}

}  // namespace ssm::model
