// "ssm scanner stream v1": the vendor protocol of our scanner bridge over libusb (spec:
// firmware-host/docs/scanner-stream-v1.md). Frame encoding (the device side, used by the
// emulator and tests), strict frame parsing, and the assembler that turns a stream of bulk
// transfers into one point cloud - detecting lost, duplicated, out-of-order and corrupt frames.
#pragma once

#include "host_error.h"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace ssmhost::scanstream {

inline constexpr uint32_t kMagic = 0x534D5353;  // bytes "SSMS"
inline constexpr uint8_t kVersion = 1;
inline constexpr size_t kHeaderBytes = 24;
inline constexpr size_t kCrcBytes = 4;
inline constexpr size_t kMaxFrameBytes = 65536;  // one bulk transfer
inline constexpr size_t kEndPayloadBytes = 16;
inline constexpr uint16_t kFlagNormals = 0x0001;

enum class FrameType : uint8_t { kPoints = 1, kEnd = 2 };

// Control requests (vendor, recipient interface 0).
inline constexpr uint8_t kRequestTypeOut = 0x41;
inline constexpr uint8_t kRequestTypeIn = 0xC1;
inline constexpr uint8_t kRequestIdentify = 0x01;  // IN, 64 bytes
inline constexpr uint8_t kRequestStart = 0x02;     // OUT, wValue = flags, data = scan id (u32 LE)
inline constexpr uint8_t kRequestStop = 0x03;      // OUT, no data
inline constexpr size_t kIdentifyBytes = 64;
inline constexpr uint8_t kBulkInEndpoint = 0x81;

inline size_t max_points_per_frame(bool normals) {
  return (kMaxFrameBytes - kHeaderBytes - kCrcBytes) / (normals ? 24 : 12);
}

struct Identity {
  uint8_t version = 0;
  uint16_t max_points_per_frame = 0;
  uint32_t capabilities = 0;  // bit 0: normals
  char serial[25] = {};
  char model[29] = {};
};
void encode_identity(const Identity& identity, uint8_t out[kIdentifyBytes]);
ssm_status parse_identity(const uint8_t* data, size_t size, Identity* out, Error* error);

// A parsed frame; `payload` points into the caller's buffer.
struct Frame {
  FrameType type = FrameType::kPoints;
  uint16_t flags = 0;
  uint32_t scan_id = 0;
  uint32_t sequence = 0;
  uint32_t point_count = 0;
  const uint8_t* payload = nullptr;
  size_t payload_bytes = 0;
  uint32_t crc = 0;
  // End frame only:
  uint32_t total_frames = 0;
  uint64_t total_points = 0;
};

// Checks magic, version, type, sizes, CRC32C (via ssm_crc32c) and that every coordinate is finite.
// Errors: MALFORMED, VERSION_MISMATCH, CHECKSUM, NON_FINITE.
ssm_status parse_frame(const uint8_t* data, size_t size, Frame* out, Error* error);

// Device side. xyz: 3 floats per point; normals: 3 per point or null.
std::vector<uint8_t> encode_points_frame(uint32_t scan_id, uint32_t sequence, const float* xyz,
                                         const float* normals, uint32_t point_count);
std::vector<uint8_t> encode_end_frame(uint32_t scan_id, uint32_t sequence, uint32_t total_frames,
                                      uint64_t total_points, bool normals);

struct AssemblyOptions {
  bool allow_gaps = false;         // false: a scan with missing frames is refused
  uint32_t max_frames = 1u << 16;  // a sequence number beyond this is treated as corrupt
};

struct AssemblyStats {
  uint32_t frames_accepted = 0;
  uint32_t duplicates = 0;    // identical frame seen again (ignored)
  uint32_t out_of_order = 0;  // arrived after a later sequence number (kept)
  uint32_t corrupt = 0;       // failed parse / CRC / wrong scan id / inconsistent
  uint32_t conflicts = 0;     // same sequence number, different content: scan unusable
  bool end_seen = false;
};

struct Scan {
  std::vector<float> xyz;
  std::vector<float> normals;  // empty unless the scan has normals
  bool complete = false;       // false only with allow_gaps: missing_frames says what is lost
  std::vector<uint32_t> missing_frames;
  AssemblyStats stats;
};

class Assembler {
 public:
  enum class Result { kAccepted, kAcceptedLate, kDuplicate, kCorrupt, kEnd };

  Assembler(uint32_t scan_id, AssemblyOptions options) : scan_id_(scan_id), options_(options) {}

  // One bulk transfer. *error explains kCorrupt (and conflicts).
  Result feed(const uint8_t* data, size_t size, Error* error);
  bool end_seen() const { return stats_.end_seen; }
  const AssemblyStats& stats() const { return stats_; }

  // The scan in sequence order. Refused (SSM_ERROR_MALFORMED) without an end frame, with a
  // conflict, with totals that do not match, or - unless allow_gaps - with missing frames.
  ssm_status finish(Scan* out, Error* error) const;

 private:
  struct Slot {
    bool present = false;
    uint32_t crc = 0;
    std::vector<float> xyz;
    std::vector<float> normals;
  };
  uint32_t scan_id_;
  AssemblyOptions options_;
  AssemblyStats stats_;
  std::vector<Slot> slots_;
  uint32_t next_expected_ = 0;
  int normals_ = -1;  // -1 unknown, 0 / 1 once the first frame says
  uint32_t end_total_frames_ = 0;
  uint64_t end_total_points_ = 0;
};

}  // namespace ssmhost::scanstream
