// The JSON text both programs write (tools/common/json_text.h): strings are valid JSON whatever
// the bytes, numbers read back exactly, non-finite values are null.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>
#include <string>

#include "common/json_text.h"

namespace {

using ssmtools::json_array;
using ssmtools::json_number;
using ssmtools::json_string;

TEST(JsonText, StringsEscapeWhatJsonForbidsAndKeepUtf8) {
  EXPECT_EQ(json_string("a\"b\\c\r\x01"), "\"a\\\"b\\\\c\\r\\u0001\"");
  EXPECT_EQ(json_string("tab\there\nnext"), "\"tab\\there\\nnext\"");
  EXPECT_EQ(json_string("\x7f"), "\"\\u007f\"");
  EXPECT_EQ(json_string(std::string("nul\0in", 6)), "\"nul\\u0000in\"");
  // Well-formed UTF-8 passes through: 2, 3 and 4 byte sequences.
  EXPECT_EQ(json_string("Sch\xc3\xa4"
                        "del \xe2\x80\x93 \xf0\x9f\xa6\xb4"),
            "\"Sch\xc3\xa4"
            "del \xe2\x80\x93 \xf0\x9f\xa6\xb4\"");
  // Anything else is one U+FFFD per bad byte: stray continuation, overlong, surrogate, cut.
  EXPECT_EQ(json_string("\x80"), "\"\\ufffd\"");
  EXPECT_EQ(json_string("\xc0\xaf"), "\"\\ufffd\\ufffd\"");
  EXPECT_EQ(json_string("\xed\xa0\x80"), "\"\\ufffd\\ufffd\\ufffd\"");
  EXPECT_EQ(json_string("x\xe2\x80"), "\"x\\ufffd\\ufffd\"");
  EXPECT_EQ(json_string("\xf4\x90\x80\x80"), "\"\\ufffd\\ufffd\\ufffd\\ufffd\"");
}

TEST(JsonText, RandomBytesAlwaysGiveValidJsonStrings) {
  std::mt19937 random(5);
  for (int round = 0; round < 2000; ++round) {
    std::string bytes(static_cast<size_t>(random() % 24), '\0');
    for (char& c : bytes) c = static_cast<char>(random() & 0xFF);
    const std::string json = json_string(bytes);
    ASSERT_GE(json.size(), 2u);
    ASSERT_EQ(json.front(), '"');
    ASSERT_EQ(json.back(), '"');
    // Inside: no raw control character, no unescaped quote, and every byte >= 0x80 part of a
    // well-formed sequence.
    const std::string_view body(json.data() + 1, json.size() - 2);
    for (size_t i = 0; i < body.size();) {
      const unsigned char c = static_cast<unsigned char>(body[i]);
      ASSERT_GE(c, 0x20) << "raw control character in " << json;
      ASSERT_NE(c, 0x7F);
      if (c == '\\') {
        ASSERT_LT(i + 1, body.size());
        i += body[i + 1] == 'u' ? 6 : 2;
        continue;
      }
      ASSERT_NE(c, '"') << json;
      if (c >= 0x80) {
        const size_t length = ssmtools::utf8_sequence_length(body, i);
        ASSERT_GT(length, 0u) << "malformed UTF-8 at " << i << " in " << json;
        i += length;
      } else {
        ++i;
      }
    }
  }
}

TEST(JsonText, NumbersReadBackExactlyInTheShortestText) {
  EXPECT_EQ(json_number(152.34), "152.34");
  EXPECT_EQ(json_number(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(json_number(-0.0), "-0");
  EXPECT_EQ(json_number(1e300), "1e+300");
  EXPECT_EQ(json_number(std::numeric_limits<double>::quiet_NaN()), "null");
  EXPECT_EQ(json_number(-std::numeric_limits<double>::infinity()), "null");
  std::mt19937_64 random(11);
  std::uniform_real_distribution<double> uniform(-1e4, 1e4);
  for (int i = 0; i < 10000; ++i) {
    const double value = uniform(random) * std::pow(10.0, static_cast<double>(random() % 40) - 20);
    ASSERT_EQ(std::strtod(json_number(value).c_str(), nullptr), value) << json_number(value);
  }
  const double values[3] = {1, 0.5, NAN};
  EXPECT_EQ(json_array(values, 3), "[1, 0.5, null]");
  EXPECT_EQ(json_array(values, 0), "[]");
}

}  // namespace
