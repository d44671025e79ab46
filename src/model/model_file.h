// The .ssm model file: a versioned little-endian binary that the kernel opens in place, from
// caller memory (e.g. an mmap), without copying and without allocating. docs/model-format.md
// has the same layout with the rationale.
//
// ===== .ssm format version 1 =====================================================================
// All integers are unsigned little-endian; floats are IEEE-754 binary32 (f32) / binary64 (f64),
// little-endian. Offsets are from the start of the file.
//
// Header, 128 bytes:
//   off size field
//     0    8 magic               89 53 53 4D 0D 0A 1A 0A  ("\x89SSM\r\n\x1a\n", PNG-style: catches
//                                text-mode transfers and truncation at the first bytes)
//     8    4 format_version      1. Readers refuse every other value (kVersionMismatch).
//    12    4 header_size         128
//    16    8 file_size           total bytes; must equal the size of the buffer given to the reader
//    24    4 point_count         m, vertices of the reference mesh / points of a shape (>= 1)
//    28    4 mode_count          d, modes of variation (>= 1)
//    32    4 triangle_count      t, triangles of the reference mesh (0 for point models)
//    36    4 landmark_count
//    40    4 region_count
//    44    4 metadata_count
//    48    4 section_count       9 (one entry per section kind below)
//    52    4 training_shape_count n, shapes the model was built from (0 = unknown); d <= n - 1
//    56    8 total_variance      f64, trace of the training covariance (all modes, kept or not):
//                                at least the sum of VARIANCES (to a relative 1e-5)
//    64    8 payload_offset      128
//    72    8 payload_size        file_size - 128
//    80    4 payload_crc32c      CRC-32C (Castagnoli, ssm::crc32c) of bytes [128, file_size)
//    84   40 reserved            zero
//   124    4 header_crc32c       CRC-32C of bytes [0, 124)
//
// Payload: the section directory at offset 128, section_count entries of 32 bytes:
//     0    4 kind                1..9, each exactly once (table below)
//     4    4 reserved            zero
//     8    8 offset              multiple of 64; >= 128 + 32 * section_count
//    16    8 size                bytes; exactly count * element size
//    24    8 reserved            zero
// Sections lie in increasing offset order without overlap inside the file; the gaps between
// them are zero padding (covered by the payload CRC).
//
//   kind section          element                 count
//      1 MEAN             f32                     3m: x0 y0 z0 x1 y1 z1 ...
//      2 MODES            f32                     3m * d: mode k at [k * 3m, (k+1) * 3m); the modes
//                                                 are orthonormal (max |P^T P - I| <= 1e-3)
//      3 VARIANCES        f32                     d: variance of mode k, > 0, non-increasing
//      4 TRIANGLES        u32                     3t: vertex ids < m, three distinct per triangle,
//                                                 counter-clockwise outside
//      5 LANDMARKS        32-byte LandmarkRecord  landmark_count
//      6 REGIONS          16-byte RegionRecord    region_count
//      7 REGION_VERTICES  u32                     sum of the regions' counts; vertex ids < m
//      8 METADATA         16-byte MetadataRecord  metadata_count
//      9 STRINGS          u8                      any: every string stored NUL-terminated (UTF-8)
//
// LandmarkRecord: u32 name_offset, u32 name_length (into STRINGS, without the NUL),
//   u32 kind (0 = vertex: element is a vertex id < m; 1 = surface point: element is a triangle
//   id < t and barycentric holds the weights of its three vertices, each in [0, 1], sum 1),
//   u32 element, f32 barycentric[3] (exactly (1, 0, 0) for vertex landmarks), u32 reserved
//   (zero). Landmark names are unique.
// RegionRecord: u32 name_offset, u32 name_length, u32 first, u32 count - the region's vertex ids
//   are REGION_VERTICES[first, first + count); regions tile REGION_VERTICES in order. Region
//   names are unique.
// MetadataRecord: u32 key_offset, u32 key_length, u32 value_offset, u32 value_length. Keys are
//   unique. Keys
//   written by build_model: builder, inputs (one per line), date (ISO 8601 UTC), tool_version,
//   alignment, pca_route, variance_fraction.
// Strings: name_length bytes at name_offset followed by a NUL; no NUL inside; names non-empty.
//
// Limits (larger counts are "absurd" and refused with kMalformed): m <= 2^26, d <= 4096,
// t <= 2^28, landmarks, regions and metadata <= 4096 each (names are checked for duplicates
// pairwise), n <= 2^24, file_size <= 2^40.
// Readers check, in order: magic, size >= 128, version, header CRC, header fields and counts,
// payload CRC, directory, then every section's contents (finite floats, orthonormal modes,
// variances against total_variance, ids in range, distinct triangle corners, landmark weights,
// unique names, strings). open_model_view is the one validation: ssm_model_open and every ssmkit
// command open models through it.
// ================================================================================================
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"

namespace ssm::model {

inline constexpr uint32_t kModelFormatVersion = 1;
inline constexpr size_t kModelHeaderSize = 128;
inline constexpr size_t kModelSectionAlignment = 64;
inline constexpr size_t kModelSectionCount = 9;
inline constexpr unsigned char kModelMagic[8] = {0x89, 'S', 'S', 'M', 0x0D, 0x0A, 0x1A, 0x0A};

inline constexpr uint32_t kMaxModelPoints = uint32_t{1} << 26;
inline constexpr uint32_t kMaxModelModes = 4096;
inline constexpr uint32_t kMaxModelTriangles = uint32_t{1} << 28;
inline constexpr uint32_t kMaxModelLandmarks = 4096;
inline constexpr uint32_t kMaxModelRegions = 4096;
inline constexpr uint32_t kMaxModelMetadata = 4096;
inline constexpr uint32_t kMaxModelTrainingShapes = uint32_t{1} << 24;
// max |P^T P - I| of a model's modes: float32 storage of unit vectors is good to ~1e-6;
// anything far beyond is a broken model.
inline constexpr double kModeOrthonormalityTolerance = 1e-3;
// total_variance may fall short of the sum of the (float32) VARIANCES by this relative amount.
inline constexpr double kTotalVarianceSlack = 1e-5;
inline constexpr uint64_t kMaxModelFileSize = uint64_t{1} << 40;

enum class LandmarkKind : uint32_t { kVertex = 0, kSurfacePoint = 1 };

struct LandmarkRecord {
  uint32_t name_offset;
  uint32_t name_length;
  uint32_t kind;  // LandmarkKind
  uint32_t element;
  float barycentric[3];
  uint32_t reserved;
};
static_assert(sizeof(LandmarkRecord) == 32);

struct RegionRecord {
  uint32_t name_offset;
  uint32_t name_length;
  uint32_t first;
  uint32_t count;
};
static_assert(sizeof(RegionRecord) == 16);

struct MetadataRecord {
  uint32_t key_offset;
  uint32_t key_length;
  uint32_t value_offset;
  uint32_t value_length;
};
static_assert(sizeof(MetadataRecord) == 16);

// A validated model inside caller memory: spans into the bytes given to open_model_view, valid as
// long as those bytes are. Holds no memory of its own.
struct ModelView {
  uint32_t format_version = 0;
  uint32_t point_count = 0;
  uint32_t mode_count = 0;
  uint32_t training_shape_count = 0;
  double total_variance = 0;
  std::span<const float> mean;          // 3m
  std::span<const float> modes;         // 3m * d, column k = mode k
  std::span<const float> variances;     // d
  std::span<const uint32_t> triangles;  // 3t
  std::span<const LandmarkRecord> landmarks;
  std::span<const RegionRecord> regions;
  std::span<const uint32_t> region_vertices;
  std::span<const MetadataRecord> metadata;
  std::span<const char> strings;

  size_t triangle_count() const { return triangles.size() / 3; }
  // A string of the STRINGS section; NUL-terminated in place (validated at open).
  const char* c_string(uint32_t offset) const { return strings.data() + offset; }
  std::string_view string(uint32_t offset, uint32_t length) const {
    return std::string_view(strings.data() + offset, length);
  }
  std::span<const uint32_t> region(size_t index) const {
    return region_vertices.subspan(regions[index].first, regions[index].count);
  }
  // The value of a metadata key; empty when absent.
  std::string_view metadata_value(std::string_view key) const;

  // Look-up by name (names are unique, validated at open): the index, or kNotFound.
  static constexpr uint32_t kNotFound = 0xFFFFFFFFu;
  uint32_t find_landmark(std::string_view name) const;
  uint32_t find_region(std::string_view name) const;
  std::string_view landmark_name(uint32_t index) const {
    return string(landmarks[index].name_offset, landmarks[index].name_length);
  }
  std::string_view region_name(uint32_t index) const {
    return string(regions[index].name_offset, regions[index].name_length);
  }
  // Landmark `index` (< landmarks.size()) as weights over the instance's vertices: a vertex
  // landmark is that vertex with weight 1 (the other two weights 0), a surface point its
  // triangle's corners with the barycentric weights. Its position on any instance (the mean,
  // a template, a fit) is sum_c weight[c] * x[vertex[c]].
  struct LandmarkWeights {
    uint32_t vertex[3];
    float weight[3];
  };
  LandmarkWeights landmark_weights(uint32_t index) const;
  // That position on an instance of 3 floats per vertex (3 * point_count of them).
  void landmark_position(uint32_t index, std::span<const float> positions, double out[3]) const;
};

// Validates `bytes` as an .ssm file (every check listed above) and fills `view` with spans into
// it. `bytes` must be 4-byte aligned (64-byte aligned, e.g. an mmap, also aligns the arrays).
// Allocates nothing and copies nothing. Errors: kMalformed (truncated, bad magic, bad counts or
// offsets, bad contents), kVersionMismatch, kChecksum, kNonFinite, kInvalidArgument
// (misaligned buffer), kUnsupported (big-endian host).
[[nodiscard]] Status open_model_view(std::span<const std::byte> bytes, ModelView* view,
                                     Diagnostics& diag);

// ---- Writing (modelling side: uses the heap) --------------------------------------------------

struct Landmark {
  std::string name;
  LandmarkKind kind = LandmarkKind::kVertex;
  uint32_t element = 0;  // vertex id, or triangle id for surface points
  float barycentric[3] = {1, 0, 0};
};

struct Region {
  std::string name;
  std::vector<uint32_t> vertices;
};

// Everything an .ssm file holds, owned.
struct ModelContents {
  uint32_t point_count = 0;
  std::vector<float> mean;       // 3m
  std::vector<float> modes;      // 3m * d
  std::vector<float> variances;  // d
  std::vector<uint32_t> triangles;
  std::vector<Landmark> landmarks;
  std::vector<Region> regions;
  std::vector<std::pair<std::string, std::string>> metadata;
  uint32_t training_shape_count = 0;
  double total_variance = 0;

  uint32_t mode_count() const {
    return point_count == 0 ? 0 : static_cast<uint32_t>(variances.size());
  }
};

// Lays out `contents` as .ssm bytes (checksums sealed). Refuses what a reader would refuse
// (and duplicate landmark, region or metadata names): the result is re-opened as a check.
[[nodiscard]] Status serialize_model(const ModelContents& contents, std::vector<std::byte>* bytes,
                                     Diagnostics& diag);

// Writes atomically: a temporary file in the same directory, fsync, rename over `path`, fsync of
// the directory. On failure `path` is untouched and the temporary file removed.
[[nodiscard]] Status write_model_file(const std::string& path, const ModelContents& contents,
                                      Diagnostics& diag);

// Reads a whole file into `bytes` (operator new storage: 16-byte aligned, enough for the reader).
[[nodiscard]] Status read_file_bytes(const std::string& path, std::vector<std::byte>* bytes,
                                     Diagnostics& diag);

// Copies a view back into owned contents (e.g. to edit and re-write a model).
ModelContents contents_from_view(const ModelView& view);

// Recomputes the payload and header CRCs of an .ssm image in place (the last step of writing;
// tests and the fuzzer use it to craft files whose checksums are right but whose contents are
// not). No effect on buffers shorter than the header.
void seal_model_checksums(std::span<std::byte> bytes);

}  // namespace ssm::model
