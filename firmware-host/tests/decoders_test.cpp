// Decoders: known frames from the instrument manuals' examples, every rejection path, and
// randomized round trips (a value encoded the way the instrument would, decoded back exactly)
// plus random garbage that must give a status, never a crash or a value out of nowhere.
#include "decoders.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

namespace ssmhost {
namespace {

using Report = std::array<uint8_t, 8>;

Report key(uint8_t usage, uint8_t mods = 0) { return Report{mods, 0, usage, 0, 0, 0, 0, 0}; }
const Report kUp{};

// The usage a wedge would send for one character (and whether with shift).
std::pair<uint8_t, bool> usage_for(char c, std::mt19937* rng) {
  std::uniform_int_distribution<int> coin(0, 1);
  if (c >= '1' && c <= '9') return {static_cast<uint8_t>(0x1E + (c - '1')), false};
  if (c == '0') return {0x27, false};
  if (c == '.') return {coin(*rng) ? 0x37 : 0x63, false};
  if (c == '-') return {coin(*rng) ? 0x2D : 0x56, false};
  if (c == '+')
    return coin(*rng) ? std::pair<uint8_t, bool>{0x2E, true}
                      : std::pair<uint8_t, bool>{0x57, false};
  if (c == ' ') return {0x2C, false};
  if (c == 'm') return {0x10, false};
  if (c == 'i') return {0x0C, false};
  if (c == 'n') return {0x11, false};
  if (c == '\r') return {coin(*rng) ? 0x28 : 0x58, false};
  ADD_FAILURE() << "no usage for " << c;
  return {0, false};
}

struct Fed {
  WedgeDecoder::Event last = WedgeDecoder::Event::kNone;
  int events = 0;
};

Fed feed_all(WedgeDecoder* d, const std::vector<Report>& reports) {
  Fed fed;
  for (const Report& r : reports) {
    const auto e = d->feed(r.data(), r.size());
    if (e != WedgeDecoder::Event::kNone) {
      fed.last = e;
      ++fed.events;
    }
  }
  return fed;
}

std::vector<Report> type_text(const std::string& text) {
  std::vector<Report> out;
  std::mt19937 rng(1);
  for (char c : text) {
    auto [u, shift] = usage_for(c, &rng);
    out.push_back(key(u, shift ? 0x02 : 0));
    out.push_back(kUp);
  }
  return out;
}

TEST(WedgeDecoder, TypesAReadingOnEnter) {
  WedgeDecoder d;
  const Fed fed = feed_all(&d, type_text("152.34\r"));
  ASSERT_EQ(fed.events, 1);
  ASSERT_EQ(fed.last, WedgeDecoder::Event::kReading) << d.error().message;
  EXPECT_DOUBLE_EQ(d.value_mm(), 152.34);
  EXPECT_EQ(d.line(), "152.34");
}

TEST(WedgeDecoder, SignsAndShiftPlus) {
  WedgeDecoder d;
  std::vector<Report> r = {key(0x2E, 0x20), kUp};  // right shift + '=' -> '+'
  for (auto& x : type_text("12.5\r")) r.push_back(x);
  ASSERT_EQ(feed_all(&d, r).last, WedgeDecoder::Event::kReading);
  EXPECT_DOUBLE_EQ(d.value_mm(), 12.5);
  ASSERT_EQ(feed_all(&d, type_text("-0.75\r")).last, WedgeDecoder::Event::kReading);
  EXPECT_DOUBLE_EQ(d.value_mm(), -0.75);
}

TEST(WedgeDecoder, RepeatedReportsAreOneKeyPress) {
  WedgeDecoder d;
  // A held '1' repeats the same report; only a key-up lets the next '1' count.
  std::vector<Report> r = {key(0x1E), key(0x1E), key(0x1E), kUp, key(0x1E),
                           kUp,       key(0x28), key(0x28), kUp};
  ASSERT_EQ(feed_all(&d, r).last, WedgeDecoder::Event::kReading);
  EXPECT_DOUBLE_EQ(d.value_mm(), 11.0);
}

TEST(WedgeDecoder, RolloverCountsOnlyNewlyPressedKeys) {
  WedgeDecoder d;
  // '2' pressed, then '3' pressed while '2' still down, then '2' released, '3' released.
  std::vector<Report> r = {Report{0, 0, 0x1F, 0, 0, 0, 0, 0},
                           Report{0, 0, 0x1F, 0x20, 0, 0, 0, 0},
                           Report{0, 0, 0x20, 0, 0, 0, 0, 0},
                           kUp,
                           key(0x28),
                           kUp};
  ASSERT_EQ(feed_all(&d, r).last, WedgeDecoder::Event::kReading);
  EXPECT_DOUBLE_EQ(d.value_mm(), 23.0);
}

TEST(WedgeDecoder, PhantomRolloverReportIsIgnored) {
  WedgeDecoder d;
  std::vector<Report> r = {key(0x1F), Report{0, 0, 1, 1, 1, 1, 1, 1}, kUp, key(0x28), kUp};
  ASSERT_EQ(feed_all(&d, r).last, WedgeDecoder::Event::kReading);
  EXPECT_DOUBLE_EQ(d.value_mm(), 2.0);
}

TEST(WedgeDecoder, UnitSuffixes) {
  WedgeDecoder d;
  ASSERT_EQ(feed_all(&d, type_text("2.5 in\r")).last, WedgeDecoder::Event::kReading);
  EXPECT_DOUBLE_EQ(d.value_mm(), 2.5 * 25.4);
  ASSERT_EQ(feed_all(&d, type_text("140.02mm\r")).last, WedgeDecoder::Event::kReading);
  EXPECT_DOUBLE_EQ(d.value_mm(), 140.02);
  WedgeDecoder inch(LengthUnit::kInch);
  ASSERT_EQ(feed_all(&inch, type_text("1.000\r")).last, WedgeDecoder::Event::kReading);
  EXPECT_DOUBLE_EQ(inch.value_mm(), 25.4);
}

TEST(WedgeDecoder, StrayKeysRejectTheLine) {
  WedgeDecoder d;
  std::vector<Report> r = type_text("12");
  r.push_back(key(0x04));  // 'a'
  r.push_back(kUp);
  for (auto& x : type_text("3\r")) r.push_back(x);
  const Fed fed = feed_all(&d, r);
  ASSERT_EQ(fed.last, WedgeDecoder::Event::kRejected);
  EXPECT_EQ(d.error().status, SSM_ERROR_MALFORMED);
  EXPECT_EQ(d.line(), "12<0x04>3");
  // The next line is decoded normally.
  ASSERT_EQ(feed_all(&d, type_text("4\r")).last, WedgeDecoder::Event::kReading);
  EXPECT_DOUBLE_EQ(d.value_mm(), 4.0);
}

// Found by the wedge fuzzer: stray keys were appended as "<0xNN>" without limit, so a device
// typing junk without Enter grew the pending line (and the audit log's raw text) unboundedly.
TEST(WedgeDecoder, StrayKeysWithoutEnterKeepTheLineBounded) {
  WedgeDecoder d;
  std::vector<Report> r;
  for (int i = 0; i < 10000; ++i) {
    r.push_back(key(0x04));  // 'a'
    r.push_back(kUp);
  }
  ASSERT_EQ(feed_all(&d, r).events, 0);
  EXPECT_LE(d.pending().size(), 64u + 6u);
  ASSERT_EQ(feed_all(&d, {key(0x28), kUp}).last, WedgeDecoder::Event::kRejected);
  EXPECT_NE(d.error().message.find("not part of a reading"), std::string::npos)
      << d.error().message;
  EXPECT_EQ(d.line().rfind("<0x04><0x04>", 0), 0u) << d.line();
  EXPECT_LE(d.line().size(), 64u + 6u);
  ASSERT_EQ(feed_all(&d, type_text("4\r")).last, WedgeDecoder::Event::kReading);
  EXPECT_DOUBLE_EQ(d.value_mm(), 4.0);
}

TEST(WedgeDecoder, ShiftedDigitsAreStray) {
  WedgeDecoder d;
  std::vector<Report> r = {key(0x1E, 0x02), kUp, key(0x28), kUp};  // '!'
  ASSERT_EQ(feed_all(&d, r).last, WedgeDecoder::Event::kRejected);
}

TEST(WedgeDecoder, MalformedNumbersAndShortReports) {
  WedgeDecoder d;
  for (const char* bad : {"1.2.3\r", ".5\r", "12.\r", "--1\r", "\r", "1-2\r", "mm\r"}) {
    ASSERT_EQ(feed_all(&d, type_text(bad)).last, WedgeDecoder::Event::kRejected) << bad;
    EXPECT_EQ(d.error().status, SSM_ERROR_MALFORMED);
  }
  const uint8_t short_report[5] = {0, 0, 0x1E, 0, 0};
  EXPECT_EQ(d.feed(short_report, 5), WedgeDecoder::Event::kRejected);
  EXPECT_EQ(d.error().status, SSM_ERROR_MALFORMED);
}

TEST(WedgeDecoder, RandomizedRoundTrip) {
  std::mt19937 rng(20261213);
  std::uniform_int_distribution<int> mantissa(0, 9999999);
  std::uniform_int_distribution<int> decimals(0, 4);
  std::uniform_int_distribution<int> coin(0, 3);
  for (int trial = 0; trial < 2000; ++trial) {
    const int m = mantissa(rng);
    const int n = decimals(rng);
    const bool negative = coin(rng) == 0;
    std::string text = std::to_string(m);
    if (n > 0) {
      while (static_cast<int>(text.size()) <= n) text = "0" + text;
      text.insert(text.size() - n, ".");
    }
    double scale = 1.0;
    for (int k = 0; k < n; ++k) scale *= 10.0;
    double expected = m / scale;
    if (negative) {
      text = "-" + text;
      expected = -expected;
    } else if (coin(rng) == 0) {
      text = "+" + text;
    }
    const int suffix = coin(rng);
    if (suffix == 1) text += " mm";
    if (suffix == 2) {
      text += "in";
      expected *= 25.4;
    }
    text += "\r";
    // Reports: each key down, maybe repeated, maybe overlapping the next key, then released.
    std::vector<Report> reports;
    uint8_t held = 0;
    for (char c : text) {
      auto [u, shift] = usage_for(c, &rng);
      if (held == u) reports.push_back(kUp), held = 0;  // the same key twice needs a release
      const uint8_t mods = shift ? (coin(rng) ? 0x02 : 0x20) : 0;
      if (held != 0 && coin(rng) == 0) {
        reports.push_back(Report{mods, 0, held, u, 0, 0, 0, 0});  // rollover
        reports.push_back(key(u, mods));                          // then the old key goes up
      } else {
        reports.push_back(key(u, mods));
      }
      for (int rep = coin(rng); rep > 0; --rep) reports.push_back(key(u, mods));
      if (coin(rng) != 0) {
        reports.push_back(kUp);
        held = 0;
      } else {
        held = u;
      }
    }
    WedgeDecoder d;
    const Fed fed = feed_all(&d, reports);
    ASSERT_EQ(fed.events, 1) << text;
    ASSERT_EQ(fed.last, WedgeDecoder::Event::kReading) << text << ": " << d.error().message;
    ASSERT_DOUBLE_EQ(d.value_mm(), expected) << text;
  }
}

TEST(WedgeDecoder, RandomReportsNeverCrashAndValuesAreFinite) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<int> len(0, 10);
  WedgeDecoder d;
  int readings = 0;
  for (int i = 0; i < 50000; ++i) {
    uint8_t r[10];
    const size_t n = static_cast<size_t>(len(rng)) < 3 ? len(rng) : 8;
    for (auto& b : r) b = static_cast<uint8_t>(byte(rng) < 200 ? byte(rng) % 0x30 : byte(rng));
    const auto e = d.feed(r, n);
    if (e == WedgeDecoder::Event::kReading) {
      ++readings;
      ASSERT_TRUE(std::isfinite(d.value_mm()));
      double check = 0;
      ASSERT_EQ(parse_length_text(d.line(), LengthUnit::kMillimetre, &check, nullptr), SSM_OK);
      ASSERT_EQ(check, d.value_mm());
    } else if (e == WedgeDecoder::Event::kRejected) {
      ASSERT_NE(d.error().status, SSM_OK);
      ASSERT_FALSE(d.error().message.empty());
    }
  }
  EXPECT_GT(readings, 0);  // the generator does hit valid lines sometimes
}

// ---------------------------------------------------------------------------------------------

TEST(ItnDecoder, DataFrames) {
  double mm = 0;
  ASSERT_EQ(decode_itn_line("01A+00012.345", LengthUnit::kMillimetre, &mm, nullptr), SSM_OK);
  EXPECT_DOUBLE_EQ(mm, 12.345);
  ASSERT_EQ(decode_itn_line("01A-0000.123", LengthUnit::kMillimetre, &mm, nullptr), SSM_OK);
  EXPECT_DOUBLE_EQ(mm, -0.123);
  ASSERT_EQ(decode_itn_line("02A+001.0000", LengthUnit::kInch, &mm, nullptr), SSM_OK);
  EXPECT_DOUBLE_EQ(mm, 25.4);
}

TEST(ItnDecoder, ErrorCodesMapToStatuses) {
  double mm = 0;
  Error e;
  EXPECT_EQ(decode_itn_line("911", LengthUnit::kMillimetre, &mm, &e), SSM_ERROR_TIMEOUT);
  EXPECT_NE(e.message.find("911"), std::string::npos);
  EXPECT_EQ(decode_itn_line("918", LengthUnit::kMillimetre, &mm, &e), SSM_ERROR_DEVICE);
  EXPECT_NE(e.message.find("busy"), std::string::npos);
  EXPECT_EQ(decode_itn_line("915", LengthUnit::kMillimetre, &mm, &e), SSM_ERROR_DEVICE);
  for (const char* bad : {"", "01", "01A", "01A+", "01B+1.0", "1A+1.000", "01A 12.3", "01A+1.2.3",
                          "01A+12a", "01A+1e5", "92", "9111"}) {
    EXPECT_EQ(decode_itn_line(bad, LengthUnit::kMillimetre, &mm, &e), SSM_ERROR_MALFORMED) << bad;
  }
}

TEST(LineAssembler, SplitsPaddedReportsIntoLines) {
  LineAssembler a(16);
  const uint8_t r1[8] = {'0', '1', 'A', '+', '0', '0', '0', '1'};
  const uint8_t r2[8] = {'2', '.', '5', '\r', 'x', 0, 0, 0};
  size_t used = 0;
  EXPECT_EQ(a.feed(r1, 8, &used), LineAssembler::Event::kNone);
  EXPECT_EQ(used, 8u);
  EXPECT_EQ(a.feed(r2, 8, &used), LineAssembler::Event::kLine);
  EXPECT_EQ(used, 4u);
  EXPECT_EQ(a.line(), "01A+00012.5");
  std::vector<uint8_t> junk(40, 'z');
  EXPECT_EQ(a.feed(junk.data(), junk.size(), &used), LineAssembler::Event::kOverflow);
}

TEST(ItnDecoder, RandomizedRoundTripAndGarbage) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> digits(0, 99999999);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int i = 0; i < 5000; ++i) {
    const int m = digits(rng);
    const bool neg = byte(rng) & 1;
    char text[32];
    std::snprintf(text, sizeof text, "01A%c%05d.%03d", neg ? '-' : '+', m / 1000, m % 1000);
    double mm = 0;
    ASSERT_EQ(decode_itn_line(text, LengthUnit::kMillimetre, &mm, nullptr), SSM_OK) << text;
    ASSERT_DOUBLE_EQ(mm, (neg ? -1 : 1) * m / 1000.0);
    // One random byte replaced: either still a valid frame (and then it parses to the number
    // the text says) or a clear status.
    std::string broken(text);
    broken[static_cast<size_t>(byte(rng)) % broken.size()] = static_cast<char>(byte(rng));
    Error e;
    const ssm_status s = decode_itn_line(broken, LengthUnit::kMillimetre, &mm, &e);
    if (s == SSM_OK) {
      double check = 0;
      ASSERT_EQ(parse_decimal(std::string_view(broken).substr(3), &check, nullptr), SSM_OK);
      ASSERT_EQ(mm, check);
    } else {
      ASSERT_FALSE(e.message.empty());
    }
  }
}

// ---------------------------------------------------------------------------------------------

DigimaticNibbles nibbles(const char* hex13) {
  DigimaticNibbles n{};
  for (int i = 0; i < 13; ++i) {
    const char c = hex13[i];
    n[i] = static_cast<uint8_t>(c <= '9' ? c - '0' : c - 'A' + 10);
  }
  return n;
}

TEST(Digimatic, ManualExamples) {
  double mm = 0;
  ASSERT_EQ(decode_digimatic(nibbles("FFFF000012330"), &mm, nullptr), SSM_OK);
  EXPECT_DOUBLE_EQ(mm, 0.123);
  ASSERT_EQ(decode_digimatic(nibbles("FFFF801234530"), &mm, nullptr), SSM_OK);
  EXPECT_DOUBLE_EQ(mm, -12.345);
  ASSERT_EQ(decode_digimatic(nibbles("FFFF001000041"), &mm, nullptr), SSM_OK);  // 1.0000 in
  EXPECT_DOUBLE_EQ(mm, 25.4);
  ASSERT_EQ(decode_digimatic(nibbles("FFFF015000000"), &mm, nullptr), SSM_OK);
  EXPECT_DOUBLE_EQ(mm, 150000.0);
}

TEST(Digimatic, InvalidNibblesRejected) {
  double mm = 0;
  Error e;
  for (const char* bad : {"EFFF000012330", "FFFF100012330", "FFFF00001A330", "FFFF000012360",
                          "FFFF000012332", "FFFF000012337", "FFFF0000123F0"}) {
    EXPECT_EQ(decode_digimatic(nibbles(bad), &mm, &e), SSM_ERROR_MALFORMED) << bad;
    EXPECT_FALSE(e.message.empty());
  }
}

TEST(Digimatic, BitsAndBridgeReport) {
  // +0.123 mm as the wire sends it: d1 first, each nibble LSB first.
  const DigimaticNibbles want = nibbles("FFFF000012330");
  uint8_t bits[52];
  for (int n = 0; n < 13; ++n)
    for (int b = 0; b < 4; ++b) bits[n * 4 + b] = (want[n] >> b) & 1;
  DigimaticNibbles got{};
  ASSERT_EQ(digimatic_from_bits(bits, 52, &got, nullptr), SSM_OK);
  EXPECT_EQ(got, want);
  EXPECT_EQ(digimatic_from_bits(bits, 51, &got, nullptr), SSM_ERROR_MALFORMED);
  bits[7] = 2;
  EXPECT_EQ(digimatic_from_bits(bits, 52, &got, nullptr), SSM_ERROR_MALFORMED);

  const uint8_t report[8] = {0xD1, 0xFF, 0xFF, 0x00, 0x00, 0x21, 0x33, 0x00};
  ASSERT_EQ(decode_digimatic_report(report, 8, &got, nullptr), SSM_OK);
  EXPECT_EQ(got, want);
  Error e;
  const uint8_t timeout[8] = {0xDE, 1, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(decode_digimatic_report(timeout, 8, &got, &e), SSM_ERROR_TIMEOUT);
  const uint8_t framing[8] = {0xDE, 2, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(decode_digimatic_report(framing, 8, &got, &e), SSM_ERROR_MALFORMED);
  const uint8_t tag[8] = {0x00, 0xFF, 0xFF, 0, 0, 0x21, 0x33, 0};
  EXPECT_EQ(decode_digimatic_report(tag, 8, &got, &e), SSM_ERROR_MALFORMED);
  const uint8_t reserved[8] = {0xD1, 0xFF, 0xFF, 0, 0, 0x21, 0x33, 0x10};
  EXPECT_EQ(decode_digimatic_report(reserved, 8, &got, &e), SSM_ERROR_MALFORMED);
  EXPECT_EQ(decode_digimatic_report(report, 7, &got, &e), SSM_ERROR_MALFORMED);
}

TEST(Digimatic, RandomizedNibbles) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> nib(0, 15);
  int valid = 0;
  for (int i = 0; i < 100000; ++i) {
    DigimaticNibbles n{};
    for (int k = 0; k < 13; ++k) n[k] = static_cast<uint8_t>(nib(rng));
    // Bias towards the valid shape so both paths are exercised.
    if (i % 2 == 0) {
      for (int k = 0; k < 4; ++k) n[k] = 0xF;
      n[4] = (n[4] & 1) ? 8 : 0;
      for (int k = 5; k < 11; ++k) n[k] = n[k] % 10;
      n[11] = n[11] % 6;
      n[12] = n[12] % 2;
    }
    bool expect_ok = n[0] == 15 && n[1] == 15 && n[2] == 15 && n[3] == 15 &&
                     (n[4] == 0 || n[4] == 8) && n[11] <= 5 && n[12] <= 1;
    int64_t digits = 0;
    for (int k = 5; k < 11; ++k) {
      expect_ok = expect_ok && n[k] <= 9;
      digits = digits * 10 + n[k];
    }
    double mm = 0;
    const ssm_status s = decode_digimatic(n, &mm, nullptr);
    ASSERT_EQ(s == SSM_OK, expect_ok);
    if (expect_ok) {
      ++valid;
      double v = digits / std::pow(10.0, n[11]) * (n[4] == 8 ? -1 : 1) * (n[12] ? 25.4 : 1.0);
      ASSERT_NEAR(mm, v, 1e-9 * (1 + std::fabs(v)));
    }
  }
  EXPECT_GT(valid, 40000);
}

// ---------------------------------------------------------------------------------------------

TEST(Opto, ValuesErrorsAndIdentification) {
  OptoReply r;
  ASSERT_EQ(decode_opto_line("+0012.34", LengthUnit::kMillimetre, &r, nullptr), SSM_OK);
  EXPECT_EQ(r.kind, OptoReply::Kind::kValue);
  EXPECT_DOUBLE_EQ(r.value_mm, 12.34);
  ASSERT_EQ(decode_opto_line(" 150.07", LengthUnit::kMillimetre, &r, nullptr), SSM_OK);
  EXPECT_DOUBLE_EQ(r.value_mm, 150.07);
  ASSERT_EQ(decode_opto_line("-0000.50", LengthUnit::kMillimetre, &r, nullptr), SSM_OK);
  EXPECT_DOUBLE_EQ(r.value_mm, -0.5);
  ASSERT_EQ(decode_opto_line("+1.0000 IN", LengthUnit::kMillimetre, &r, nullptr), SSM_OK);
  EXPECT_DOUBLE_EQ(r.value_mm, 25.4);
  ASSERT_EQ(decode_opto_line("SY289.01", LengthUnit::kMillimetre, &r, nullptr), SSM_OK);
  EXPECT_EQ(r.kind, OptoReply::Kind::kIdentification);
  EXPECT_EQ(r.identification, "SY289.01");
  Error e;
  EXPECT_EQ(decode_opto_line("ERR0", LengthUnit::kMillimetre, &r, &e), SSM_ERROR_DEVICE);
  EXPECT_EQ(decode_opto_line("ERR1", LengthUnit::kMillimetre, &r, &e), SSM_ERROR_DEVICE);
  EXPECT_EQ(decode_opto_line("ERR2", LengthUnit::kMillimetre, &r, &e), SSM_ERROR_CHECKSUM);
  EXPECT_EQ(decode_opto_line("ERR3", LengthUnit::kMillimetre, &r, &e), SSM_ERROR_IMPLAUSIBLE);
  for (const char* bad : {"", "12.3", "+", "+1..2", "+12.3 cm", "*12"}) {
    EXPECT_EQ(decode_opto_line(bad, LengthUnit::kMillimetre, &r, &e), SSM_ERROR_MALFORMED) << bad;
  }
}

TEST(Opto, RandomGarbageGivesStatus) {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> byte(0, 127);
  std::uniform_int_distribution<int> len(0, 12);
  const char alphabet[] = "+- .0123456789ERSYmin";
  for (int i = 0; i < 20000; ++i) {
    std::string s;
    for (int k = len(rng); k > 0; --k)
      s += (byte(rng) < 100) ? alphabet[byte(rng) % 21] : static_cast<char>(byte(rng));
    OptoReply r;
    Error e;
    const ssm_status st = decode_opto_line(s, LengthUnit::kMillimetre, &r, &e);
    if (st == SSM_OK && r.kind == OptoReply::Kind::kValue) {
      ASSERT_TRUE(std::isfinite(r.value_mm)) << s;
    }
    if (st != SSM_OK) {
      ASSERT_FALSE(e.message.empty()) << s;
    }
  }
}

}  // namespace
}  // namespace ssmhost
