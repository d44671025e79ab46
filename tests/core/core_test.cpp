#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "core/arena.h"
#include "core/crc32c.h"
#include "core/diagnostics.h"
#include "core/fixed_vector.h"
#include "core/log.h"
#include "core/result.h"
#include "core/status.h"

namespace ssm {
namespace {

TEST(CoreStatus, NamesAreDistinctAndPrefixed) {
  std::vector<std::string> names;
  for (int32_t code = 0; code < kStatusCount; ++code) {
    const std::string name = status_name(static_cast<Status>(code));
    EXPECT_EQ(name.rfind("SSM_", 0), 0u) << name;
    EXPECT_NE(name, "SSM_STATUS_UNKNOWN");
    EXPECT_STRNE(status_description(static_cast<Status>(code)), "unknown status");
    for (const auto& other : names) {
      EXPECT_NE(other, name);
    }
    names.push_back(name);
  }
  EXPECT_STREQ(status_name(static_cast<Status>(kStatusCount)), "SSM_STATUS_UNKNOWN");
  EXPECT_STREQ(status_name(static_cast<Status>(-3)), "SSM_STATUS_UNKNOWN");
  EXPECT_STREQ(status_name(Status::kOk), "SSM_OK");
  EXPECT_STREQ(status_name(Status::kInternal), "SSM_ERROR_INTERNAL");
  EXPECT_STREQ(status_name(Status::kBusy), "SSM_ERROR_BUSY");
  EXPECT_EQ(static_cast<int32_t>(Status::kBusy), 19);
}

Status fails_with_io(Diagnostics& diag) {
  return diag.fail(Status::kIo, "cannot open %s", "femur.off");
}

Status propagates(Diagnostics& diag) {
  SSM_TRY(fails_with_io(diag));
  return diag.fail(Status::kInternal, "not reached");
}

TEST(CoreDiagnostics, FormatsPropagatesAndAddsContext) {
  Diagnostics diag;
  EXPECT_FALSE(diag.has_error());
  EXPECT_EQ(propagates(diag), Status::kIo);
  EXPECT_STREQ(diag.message(), "cannot open femur.off");
  EXPECT_EQ(diag.add_context("loading model: "), Status::kIo);
  EXPECT_STREQ(diag.message(), "loading model: cannot open femur.off");
  diag.clear();
  EXPECT_STREQ(diag.message(), "");
  EXPECT_EQ(diag.code(), Status::kOk);
}

TEST(CoreDiagnostics, LongMessagesAreTruncatedNotOverflowed) {
  Diagnostics diag;
  const std::string long_text(5000, 'x');
  (void)diag.fail(Status::kMalformed, "%s", long_text.c_str());
  EXPECT_EQ(std::strlen(diag.message()), Diagnostics::kCapacity - 1);
  (void)diag.add_context("%s", long_text.c_str());
  EXPECT_EQ(std::strlen(diag.message()), Diagnostics::kCapacity - 1);
}

TEST(CoreResult, HoldsValueOrStatus) {
  Result<int> good(42);
  EXPECT_TRUE(good.ok());
  EXPECT_EQ(good.value(), 42);
  Result<int> bad(Status::kNonFinite);
  EXPECT_FALSE(bad.ok());
  EXPECT_EQ(bad.status(), Status::kNonFinite);
}

TEST(CoreArena, AlignsBumpsAndReportsExhaustion) {
  alignas(64) std::array<std::byte, 1024> storage{};
  // Start one byte in, to prove alignment is of the absolute address.
  Arena arena(storage.data() + 1, storage.size() - 1);
  EXPECT_EQ(arena.capacity(), 1023u);
  void* a = arena.allocate(3, 1);
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a, storage.data() + 1);
  void* b = arena.allocate(16, 64);
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(b) % 64, 0u);
  EXPECT_EQ(arena.used(), 64u - 1 + 16);
  EXPECT_EQ(arena.allocate(8, 3), nullptr) << "non power of two alignment";
  EXPECT_EQ(arena.allocate(2000, 1), nullptr);
  const Arena::Mark mark = arena.mark();
  std::span<double> doubles;
  ASSERT_EQ(arena.allocate_array<double>(100, &doubles), Status::kOk);
  EXPECT_EQ(doubles.size(), 100u);
  EXPECT_EQ(doubles[99], 0.0) << "value-initialised";
  const size_t peak = arena.high_water();
  std::span<double> too_many;
  EXPECT_EQ(arena.allocate_array<double>(1000, &too_many), Status::kOutOfMemory);
  EXPECT_EQ(arena.allocate_array<double>(SIZE_MAX / 4, &too_many), Status::kOutOfMemory)
      << "size overflow";
  arena.reset(mark);
  EXPECT_EQ(arena.used(), mark);
  EXPECT_EQ(arena.high_water(), peak) << "high-water mark survives reset";
  // Exactly filling the arena succeeds; one more byte fails.
  const size_t rest = arena.available();
  EXPECT_NE(arena.allocate(rest, 1), nullptr);
  EXPECT_EQ(arena.available(), 0u);
  EXPECT_EQ(arena.allocate(1, 1), nullptr);
  EXPECT_EQ(arena.high_water(), 1023u);
}

TEST(CoreArena, NullBlockHasNoCapacity) {
  Arena arena(nullptr, 4096);
  EXPECT_EQ(arena.capacity(), 0u);
  EXPECT_EQ(arena.allocate(1), nullptr);
}

TEST(CoreFixedVector, RefusesToGrowPastCapacity) {
  std::array<std::byte, 256> storage{};
  Arena arena(storage.data(), storage.size());
  FixedVector<uint32_t> values;
  ASSERT_EQ(values.allocate(arena, 4), Status::kOk);
  for (uint32_t i = 0; i < 4; ++i) {
    ASSERT_EQ(values.push_back(i * 10), Status::kOk);
  }
  EXPECT_TRUE(values.full());
  EXPECT_EQ(values.push_back(99), Status::kBufferTooSmall);
  EXPECT_EQ(values.size(), 4u);
  uint32_t sum = 0;
  for (uint32_t v : values) {
    sum += v;
  }
  EXPECT_EQ(sum, 60u);
  values.truncate(2);
  EXPECT_EQ(values.span().size(), 2u);
  values.pop_back();
  EXPECT_EQ(values[0], 0u);
  EXPECT_EQ(values.size(), 1u);
  FixedVector<uint64_t> huge;
  EXPECT_EQ(huge.allocate(arena, 1000), Status::kOutOfMemory);
}

TEST(CoreCrc32c, KnownVectorsAllImplementations) {
  // RFC 3720 (iSCSI) appendix B.4 and the standard check value.
  std::array<unsigned char, 32> zeros{};
  std::array<unsigned char, 32> ones{};
  std::array<unsigned char, 32> ascending{};
  std::array<unsigned char, 32> descending{};
  for (size_t i = 0; i < 32; ++i) {
    ones[i] = 0xFF;
    ascending[i] = static_cast<unsigned char>(i);
    descending[i] = static_cast<unsigned char>(31 - i);
  }
  using Fn = uint32_t (*)(const void*, size_t, uint32_t);
  std::vector<Fn> implementations = {crc32c, crc32c_portable, crc32c_bytewise};
  if (crc32c_hardware_available()) {
    implementations.push_back(crc32c_hardware);
  }
  for (Fn fn : implementations) {
    EXPECT_EQ(fn("123456789", 9, 0), 0xE3069283u);
    EXPECT_EQ(fn(zeros.data(), 32, 0), 0x8A9136AAu);
    EXPECT_EQ(fn(ones.data(), 32, 0), 0x62A8AB43u);
    EXPECT_EQ(fn(ascending.data(), 32, 0), 0x46DD794Eu);
    EXPECT_EQ(fn(descending.data(), 32, 0), 0x113FDB5Cu);
    EXPECT_EQ(fn(nullptr, 0, 0), 0u);
  }
}

TEST(CoreCrc32c, ImplementationsAgreeOnRandomDataAndSplits) {
  std::mt19937 rng(7);
  std::vector<unsigned char> data(10007);
  for (auto& byte : data) {
    byte = static_cast<unsigned char>(rng());
  }
  for (size_t length : {size_t{0}, size_t{1}, size_t{7}, size_t{8}, size_t{9}, size_t{63},
                        size_t{4096}, data.size()}) {
    for (size_t offset : {size_t{0}, size_t{1}, size_t{3}}) {
      if (offset + length > data.size()) {
        continue;
      }
      const uint32_t reference = crc32c_bytewise(data.data() + offset, length, 0);
      EXPECT_EQ(crc32c_portable(data.data() + offset, length, 0), reference);
      EXPECT_EQ(crc32c(data.data() + offset, length, 0), reference);
      if (crc32c_hardware_available()) {
        EXPECT_EQ(crc32c_hardware(data.data() + offset, length, 0), reference);
      }
    }
  }
  const uint32_t whole = crc32c(data.data(), data.size());
  for (size_t split : {size_t{1}, size_t{500}, size_t{9999}}) {
    EXPECT_EQ(crc32c(data.data() + split, data.size() - split, crc32c(data.data(), split)), whole);
  }
  // Any single flipped bit changes the checksum (CRC detects all 1-bit errors).
  for (size_t bit = 0; bit < 64; ++bit) {
    auto copy = data;
    copy[(bit * 977) % copy.size()] ^= static_cast<unsigned char>(1u << (bit % 8));
    EXPECT_NE(crc32c(copy.data(), copy.size()), whole);
  }
}

struct Captured {
  int calls = 0;
  LogLevel level = LogLevel::kDebug;
  std::string message;
};

void capture(void* user, LogLevel level, const char* message) {
  auto* captured = static_cast<Captured*>(user);
  ++captured->calls;
  captured->level = level;
  captured->message = message;
}

TEST(CoreLog, FiltersByLevelAndFormats) {
  Captured captured;
  LogSink sink{capture, &captured, LogLevel::kInfo};
  sink.log(LogLevel::kDebug, "dropped %d", 1);
  EXPECT_EQ(captured.calls, 0);
  sink.log(LogLevel::kWarning, "mesh %s has %d holes", "femur.off", 2);
  EXPECT_EQ(captured.calls, 1);
  EXPECT_EQ(captured.level, LogLevel::kWarning);
  EXPECT_EQ(captured.message, "mesh femur.off has 2 holes");
  sink.log(LogLevel::kOff, "never");
  EXPECT_EQ(captured.calls, 1);
  LogSink silent;
  silent.log(LogLevel::kError, "no function: no call, no crash");
  EXPECT_STREQ(log_level_name(LogLevel::kError), "error");
}

}  // namespace
}  // namespace ssm
