#include "scanner_protocol.h"

#include <cmath>
#include <cstring>

namespace ssmhost::scanstream {
namespace {

void put16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
}
void put32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
void put64(uint8_t* p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
uint16_t get16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t get32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}
uint64_t get64(const uint8_t* p) {
  return static_cast<uint64_t>(get32(p)) | (static_cast<uint64_t>(get32(p + 4)) << 32);
}
float get_float(const uint8_t* p) {
  const uint32_t bits = get32(p);
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}
void put_float(uint8_t* p, float f) {
  uint32_t bits;
  std::memcpy(&bits, &f, sizeof bits);
  put32(p, bits);
}

uint32_t crc32c(const uint8_t* data, size_t size) {
  uint32_t crc = 0;
  // Only fails on a null pointer with size > 0, which callers never pass.
  if (ssm_crc32c(data, size, 0, &crc) != SSM_OK) return 0;
  return crc;
}

void finish_frame(std::vector<uint8_t>* f) {
  const uint32_t crc = crc32c(f->data(), f->size() - kCrcBytes);
  put32(f->data() + f->size() - kCrcBytes, crc);
}

void write_header(uint8_t* p, FrameType type, uint16_t flags, uint32_t scan_id, uint32_t sequence,
                  uint32_t point_count, uint32_t payload_bytes) {
  put32(p, kMagic);
  p[4] = kVersion;
  p[5] = static_cast<uint8_t>(type);
  put16(p + 6, flags);
  put32(p + 8, scan_id);
  put32(p + 12, sequence);
  put32(p + 16, point_count);
  put32(p + 20, payload_bytes);
}

}  // namespace

void encode_identity(const Identity& id, uint8_t out[kIdentifyBytes]) {
  std::memset(out, 0, kIdentifyBytes);
  put32(out, kMagic);
  out[4] = id.version;
  put16(out + 6, id.max_points_per_frame);
  put32(out + 8, id.capabilities);
  std::memcpy(out + 12, id.serial, strnlen(id.serial, 24));
  std::memcpy(out + 36, id.model, strnlen(id.model, 28));
}

ssm_status parse_identity(const uint8_t* data, size_t size, Identity* out, Error* error) {
  if (size != kIdentifyBytes) {
    return fail(error, SSM_ERROR_MALFORMED, "identify reply of %zu bytes (%zu expected)", size,
                kIdentifyBytes);
  }
  if (get32(data) != kMagic) return fail(error, SSM_ERROR_MALFORMED, "identify reply: bad magic");
  Identity id;
  id.version = data[4];
  if (id.version != kVersion) {
    return fail(error, SSM_ERROR_VERSION_MISMATCH, "scanner speaks stream version %u, host %u",
                id.version, kVersion);
  }
  id.max_points_per_frame = get16(data + 6);
  id.capabilities = get32(data + 8);
  for (size_t i = 0; i < 24; ++i) {
    const uint8_t c = data[12 + i];
    if (c != 0 && (c < 0x20 || c > 0x7E))
      return fail(error, SSM_ERROR_MALFORMED, "identify: serial not printable");
    id.serial[i] = static_cast<char>(c);
  }
  for (size_t i = 0; i < 28; ++i) {
    const uint8_t c = data[36 + i];
    if (c != 0 && (c < 0x20 || c > 0x7E))
      return fail(error, SSM_ERROR_MALFORMED, "identify: model not printable");
    id.model[i] = static_cast<char>(c);
  }
  *out = id;
  return SSM_OK;
}

ssm_status parse_frame(const uint8_t* data, size_t size, Frame* out, Error* error) {
  if (data == nullptr || size < kHeaderBytes + kCrcBytes) {
    return fail(error, SSM_ERROR_MALFORMED, "frame of %zu bytes is shorter than a header", size);
  }
  if (size > kMaxFrameBytes)
    return fail(error, SSM_ERROR_MALFORMED, "frame of %zu bytes is too long", size);
  if (get32(data) != kMagic)
    return fail(error, SSM_ERROR_MALFORMED, "frame magic 0x%08X is wrong", get32(data));
  if (data[4] != kVersion) {
    return fail(error, SSM_ERROR_VERSION_MISMATCH, "frame version %u (host speaks %u)", data[4],
                kVersion);
  }
  Frame f;
  const uint8_t type = data[5];
  if (type != static_cast<uint8_t>(FrameType::kPoints) &&
      type != static_cast<uint8_t>(FrameType::kEnd)) {
    return fail(error, SSM_ERROR_MALFORMED, "frame type %u is unknown", type);
  }
  f.type = static_cast<FrameType>(type);
  f.flags = get16(data + 6);
  if ((f.flags & ~kFlagNormals) != 0)
    return fail(error, SSM_ERROR_MALFORMED, "frame flags 0x%04X unknown", f.flags);
  f.scan_id = get32(data + 8);
  f.sequence = get32(data + 12);
  f.point_count = get32(data + 16);
  f.payload_bytes = get32(data + 20);
  if (kHeaderBytes + f.payload_bytes + kCrcBytes != size) {
    return fail(error, SSM_ERROR_MALFORMED,
                "frame %u: header says %zu payload bytes, transfer has %zu", f.sequence,
                f.payload_bytes, size - kHeaderBytes - kCrcBytes);
  }
  f.crc = get32(data + size - kCrcBytes);
  const uint32_t crc = crc32c(data, size - kCrcBytes);
  if (crc != f.crc) {
    return fail(error, SSM_ERROR_CHECKSUM, "frame %u: CRC32C 0x%08X, computed 0x%08X", f.sequence,
                f.crc, crc);
  }
  f.payload = data + kHeaderBytes;
  const bool normals = (f.flags & kFlagNormals) != 0;
  if (f.type == FrameType::kEnd) {
    if (f.payload_bytes != kEndPayloadBytes || f.point_count != 0) {
      return fail(error, SSM_ERROR_MALFORMED, "end frame with %zu payload bytes", f.payload_bytes);
    }
    f.total_frames = get32(f.payload);
    f.total_points = get64(f.payload + 8);
  } else {
    const size_t stride = normals ? 24 : 12;
    if (static_cast<uint64_t>(f.point_count) * stride != f.payload_bytes) {
      return fail(error, SSM_ERROR_MALFORMED, "frame %u: %u points do not fill %zu bytes",
                  f.sequence, f.point_count, f.payload_bytes);
    }
    for (size_t i = 0; i < f.payload_bytes; i += 4) {
      if (!std::isfinite(get_float(f.payload + i))) {
        return fail(error, SSM_ERROR_NON_FINITE, "frame %u: non-finite coordinate in point %zu",
                    f.sequence, i / stride);
      }
    }
  }
  *out = f;
  return SSM_OK;
}

std::vector<uint8_t> encode_points_frame(uint32_t scan_id, uint32_t sequence, const float* xyz,
                                         const float* normals, uint32_t point_count) {
  const size_t stride = normals ? 24 : 12;
  const size_t payload = stride * point_count;
  std::vector<uint8_t> f(kHeaderBytes + payload + kCrcBytes);
  write_header(f.data(), FrameType::kPoints, normals ? kFlagNormals : 0, scan_id, sequence,
               point_count, static_cast<uint32_t>(payload));
  uint8_t* p = f.data() + kHeaderBytes;
  for (uint32_t i = 0; i < point_count; ++i) {
    for (int k = 0; k < 3; ++k, p += 4) put_float(p, xyz[3 * i + k]);
    if (normals) {
      for (int k = 0; k < 3; ++k, p += 4) put_float(p, normals[3 * i + k]);
    }
  }
  finish_frame(&f);
  return f;
}

std::vector<uint8_t> encode_end_frame(uint32_t scan_id, uint32_t sequence, uint32_t total_frames,
                                      uint64_t total_points, bool normals) {
  std::vector<uint8_t> f(kHeaderBytes + kEndPayloadBytes + kCrcBytes);
  write_header(f.data(), FrameType::kEnd, normals ? kFlagNormals : 0, scan_id, sequence, 0,
               kEndPayloadBytes);
  put32(f.data() + kHeaderBytes, total_frames);
  put64(f.data() + kHeaderBytes + 8, total_points);
  finish_frame(&f);
  return f;
}

Assembler::Result Assembler::feed(const uint8_t* data, size_t size, Error* error) {
  Frame f;
  if (parse_frame(data, size, &f, error) != SSM_OK) {
    ++stats_.corrupt;
    return Result::kCorrupt;
  }
  if (f.scan_id != scan_id_) {
    ++stats_.corrupt;
    fail(error, SSM_ERROR_MALFORMED, "frame of scan %u while scan %u runs", f.scan_id, scan_id_);
    return Result::kCorrupt;
  }
  const int normals = (f.flags & kFlagNormals) ? 1 : 0;
  if (normals_ >= 0 && normals != normals_) {
    ++stats_.corrupt;
    fail(error, SSM_ERROR_MALFORMED, "frame %u changes the normals flag mid-scan", f.sequence);
    return Result::kCorrupt;
  }
  normals_ = normals;
  if (f.type == FrameType::kEnd) {
    if (stats_.end_seen) {
      if (f.total_frames == end_total_frames_ && f.total_points == end_total_points_) {
        ++stats_.duplicates;
        return Result::kDuplicate;
      }
      ++stats_.conflicts;
      fail(error, SSM_ERROR_MALFORMED, "second end frame with different totals");
      return Result::kCorrupt;
    }
    if (f.total_frames > options_.max_frames || f.sequence != f.total_frames) {
      ++stats_.corrupt;
      fail(error, SSM_ERROR_MALFORMED, "end frame: sequence %u, %u frames", f.sequence,
           f.total_frames);
      return Result::kCorrupt;
    }
    stats_.end_seen = true;
    end_total_frames_ = f.total_frames;
    end_total_points_ = f.total_points;
    return Result::kEnd;
  }
  if (f.sequence >= options_.max_frames || (stats_.end_seen && f.sequence >= end_total_frames_)) {
    ++stats_.corrupt;
    fail(error, SSM_ERROR_MALFORMED, "frame sequence %u is out of range", f.sequence);
    return Result::kCorrupt;
  }
  if (f.sequence >= slots_.size()) slots_.resize(f.sequence + 1);
  Slot& slot = slots_[f.sequence];
  if (slot.present) {
    if (slot.crc == f.crc) {
      ++stats_.duplicates;
      return Result::kDuplicate;
    }
    ++stats_.conflicts;
    fail(error, SSM_ERROR_MALFORMED, "frame %u arrived twice with different content", f.sequence);
    return Result::kCorrupt;
  }
  slot.present = true;
  slot.crc = f.crc;
  const size_t stride = normals ? 6 : 3;
  slot.xyz.resize(static_cast<size_t>(f.point_count) * 3);
  if (normals) slot.normals.resize(static_cast<size_t>(f.point_count) * 3);
  for (uint32_t i = 0; i < f.point_count; ++i) {
    const uint8_t* p = f.payload + i * stride * 4;
    for (int k = 0; k < 3; ++k) slot.xyz[3 * i + k] = get_float(p + 4 * k);
    if (normals) {
      for (int k = 0; k < 3; ++k) slot.normals[3 * i + k] = get_float(p + 12 + 4 * k);
    }
  }
  ++stats_.frames_accepted;
  if (f.sequence < next_expected_) {
    ++stats_.out_of_order;
    return Result::kAcceptedLate;
  }
  next_expected_ = f.sequence + 1;
  return Result::kAccepted;
}

ssm_status Assembler::finish(Scan* out, Error* error) const {
  if (!stats_.end_seen)
    return fail(error, SSM_ERROR_MALFORMED, "scan stopped without an end frame");
  if (stats_.conflicts > 0) {
    return fail(error, SSM_ERROR_MALFORMED,
                "scan refused: %u frames arrived twice with different content", stats_.conflicts);
  }
  Scan scan;
  scan.stats = stats_;
  uint64_t points = 0;
  for (uint32_t s = 0; s < end_total_frames_; ++s) {
    if (s >= slots_.size() || !slots_[s].present) {
      scan.missing_frames.push_back(s);
      continue;
    }
    points += slots_[s].xyz.size() / 3;
  }
  if (!scan.missing_frames.empty() && !options_.allow_gaps) {
    return fail(error, SSM_ERROR_MALFORMED, "scan refused: %zu of %u frames missing (first: %u)",
                scan.missing_frames.size(), end_total_frames_, scan.missing_frames.front());
  }
  if (scan.missing_frames.empty() && points != end_total_points_) {
    return fail(error, SSM_ERROR_MALFORMED,
                "scan refused: end frame says %llu points, frames hold %llu",
                static_cast<unsigned long long>(end_total_points_),
                static_cast<unsigned long long>(points));
  }
  scan.xyz.reserve(points * 3);
  for (uint32_t s = 0; s < end_total_frames_ && s < slots_.size(); ++s) {
    const Slot& slot = slots_[s];
    if (!slot.present) continue;
    scan.xyz.insert(scan.xyz.end(), slot.xyz.begin(), slot.xyz.end());
    scan.normals.insert(scan.normals.end(), slot.normals.begin(), slot.normals.end());
  }
  scan.complete = scan.missing_frames.empty();
  *out = std::move(scan);
  return SSM_OK;
}

}  // namespace ssmhost::scanstream
