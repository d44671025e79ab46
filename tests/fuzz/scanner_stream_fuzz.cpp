// libFuzzer target: the scanner stream assembler (firmware-host/src/scanner_protocol.h), fed a
// sequence of transfers. Input layout: byte 0 = options (bit 0 allow_gaps, bit 1 recompute each
// transfer's CRC32C so that mutations get past the checksum), bytes 1-4 = the scan id
// (little endian), then transfers, each a 2-byte little-endian length and that many bytes.
// A finished scan must be consistent: 3 floats per point, all finite, normals none or one per
// point, complete without gaps unless gaps were allowed, and every missing frame listed once.
#include <cmath>
#include <vector>

#include "fuzz_support.h"
#include "scanner_protocol.h"

namespace s = ssmhost::scanstream;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 5) return 0;
  s::AssemblyOptions options;
  options.allow_gaps = (data[0] & 1) != 0;
  const bool seal = (data[0] & 2) != 0;
  const uint32_t scan_id = uint32_t{data[1]} | uint32_t{data[2]} << 8 | uint32_t{data[3]} << 16 |
                           uint32_t{data[4]} << 24;
  s::Assembler assembler(scan_id, options);
  size_t at = 5;
  uint32_t fed = 0;
  while (at + 2 <= size) {
    const size_t length =
        std::min<size_t>(size_t{data[at]} | size_t{data[at + 1]} << 8, size - at - 2);
    std::vector<uint8_t> transfer(data + at + 2, data + at + 2 + length);
    at += 2 + length;
    if (seal && transfer.size() >= s::kHeaderBytes + s::kCrcBytes) {
      uint32_t crc = 0;
      FUZZ_CHECK(ssm_crc32c(transfer.data(), transfer.size() - s::kCrcBytes, 0, &crc) == SSM_OK);
      for (int k = 0; k < 4; ++k)
        transfer[transfer.size() - 4 + k] = static_cast<uint8_t>(crc >> (8 * k));
    }
    ssmhost::Error error;
    const s::Assembler::Result r = assembler.feed(transfer.data(), transfer.size(), &error);
    if (r == s::Assembler::Result::kCorrupt) FUZZ_CHECK(!error.message.empty());
    ++fed;
  }
  const s::AssemblyStats& stats = assembler.stats();
  FUZZ_CHECK(stats.frames_accepted + stats.duplicates + stats.corrupt <= fed + stats.conflicts);
  s::Scan scan;
  ssmhost::Error error;
  if (assembler.finish(&scan, &error) != SSM_OK) {
    FUZZ_CHECK(error.status != SSM_OK && !error.message.empty());
    return 0;
  }
  FUZZ_CHECK(stats.end_seen && stats.conflicts == 0);
  FUZZ_CHECK(scan.xyz.size() % 3 == 0);
  FUZZ_CHECK(scan.normals.empty() || scan.normals.size() == scan.xyz.size());
  for (float v : scan.xyz) FUZZ_CHECK(std::isfinite(v));
  for (float v : scan.normals) FUZZ_CHECK(std::isfinite(v));
  FUZZ_CHECK(scan.complete == scan.missing_frames.empty());
  if (!options.allow_gaps) FUZZ_CHECK(scan.complete);
  for (size_t i = 1; i < scan.missing_frames.size(); ++i) {
    FUZZ_CHECK(scan.missing_frames[i] > scan.missing_frames[i - 1]);
  }
  return 0;
}
