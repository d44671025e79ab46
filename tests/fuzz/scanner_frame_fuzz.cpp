// libFuzzer target: one transfer of the scanner stream (firmware-host/src/scanner_protocol.h),
// parsed as a frame and as an IDENTIFY reply. Each input is tried as given and with its CRC32C
// recomputed (random bytes almost always fail the checksum first), so mutations reach the checks
// behind it. A parsed points frame must have finite coordinates and encode back to the same
// bytes; an end frame must re-encode to a frame that parses to the same fields; an identity
// must re-encode and parse to the same values.
#include <cmath>
#include <cstring>
#include <vector>

#include "fuzz_support.h"
#include "scanner_protocol.h"

namespace s = ssmhost::scanstream;

namespace {

float get_float(const uint8_t* p) {
  uint32_t bits =
      uint32_t{p[0]} | uint32_t{p[1]} << 8 | uint32_t{p[2]} << 16 | uint32_t{p[3]} << 24;
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

void frame(const uint8_t* data, size_t size) {
  s::Frame f;
  ssmhost::Error error;
  if (s::parse_frame(data, size, &f, &error) != SSM_OK) {
    FUZZ_CHECK(error.status != SSM_OK && !error.message.empty());
    return;
  }
  FUZZ_CHECK(f.payload == data + s::kHeaderBytes);
  FUZZ_CHECK(s::kHeaderBytes + f.payload_bytes + s::kCrcBytes == size);
  const bool normals = (f.flags & s::kFlagNormals) != 0;
  if (f.type == s::FrameType::kPoints) {
    const size_t stride = normals ? 6 : 3;
    FUZZ_CHECK(f.payload_bytes == 4 * stride * f.point_count);
    std::vector<float> xyz, nrm;
    for (uint32_t i = 0; i < f.point_count; ++i) {
      for (size_t k = 0; k < stride; ++k) {
        const float v = get_float(f.payload + 4 * (stride * i + k));
        FUZZ_CHECK(std::isfinite(v));
        (k < 3 ? xyz : nrm).push_back(v);
      }
    }
    nrm.reserve(1);  // non-null even for a frame of 0 points: the flag comes from the pointer
    const std::vector<uint8_t> again = s::encode_points_frame(
        f.scan_id, f.sequence, xyz.data(), normals ? nrm.data() : nullptr, f.point_count);
    FUZZ_CHECK(again.size() == size && std::memcmp(again.data(), data, size) == 0);
  } else {
    FUZZ_CHECK(f.point_count == 0 && f.payload_bytes == s::kEndPayloadBytes);
    const std::vector<uint8_t> again =
        s::encode_end_frame(f.scan_id, f.sequence, f.total_frames, f.total_points, normals);
    s::Frame g;
    FUZZ_CHECK(s::parse_frame(again.data(), again.size(), &g, &error) == SSM_OK);
    FUZZ_CHECK(g.type == f.type && g.flags == f.flags && g.scan_id == f.scan_id &&
               g.sequence == f.sequence && g.total_frames == f.total_frames &&
               g.total_points == f.total_points);
  }
}

void identity(const uint8_t* data, size_t size) {
  s::Identity id;
  ssmhost::Error error;
  if (s::parse_identity(data, size, &id, &error) != SSM_OK) {
    FUZZ_CHECK(error.status != SSM_OK && !error.message.empty());
    return;
  }
  FUZZ_CHECK(id.version == s::kVersion);
  FUZZ_CHECK(id.serial[24] == '\0' && id.model[28] == '\0');
  uint8_t bytes[s::kIdentifyBytes];
  s::encode_identity(id, bytes);
  s::Identity again;
  FUZZ_CHECK(s::parse_identity(bytes, sizeof bytes, &again, &error) == SSM_OK);
  FUZZ_CHECK(again.max_points_per_frame == id.max_points_per_frame &&
             again.capabilities == id.capabilities && std::strcmp(again.serial, id.serial) == 0 &&
             std::strcmp(again.model, id.model) == 0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<uint8_t> bytes(data, data + size);
  frame(bytes.data(), bytes.size());
  identity(bytes.data(), bytes.size());
  if (size >= s::kHeaderBytes + s::kCrcBytes) {
    uint32_t crc = 0;
    FUZZ_CHECK(ssm_crc32c(bytes.data(), size - s::kCrcBytes, 0, &crc) == SSM_OK);
    for (int k = 0; k < 4; ++k) bytes[size - 4 + k] = static_cast<uint8_t>(crc >> (8 * k));
    frame(bytes.data(), bytes.size());
  }
  return 0;
}
