// The one number parser of ssmkit and ssm-host (tools/common/number_parse.h): decimal only,
// finite, range-checked, with messages that name the option and the range.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "common/number_parse.h"

namespace ssmtools {
namespace {

// Parses a double over the whole finite line; returns the message ("" when accepted).
std::string double_error(const std::string& text, double* value = nullptr) {
  double out = 12345;
  std::string error;
  const bool ok = parse_decimal_double(text, -kNoBound, kNoBound, "--x", &out, &error);
  EXPECT_EQ(ok, error.empty());
  if (!ok) {
    EXPECT_EQ(out, 12345) << "a refused text leaves the output alone";
  }
  if (value != nullptr) *value = out;
  return error;
}

std::string uint_error(const std::string& text, uint64_t min, uint64_t max,
                       uint64_t* value = nullptr) {
  uint64_t out = 777;
  std::string error;
  const bool ok = parse_decimal_uint(text, min, max, "--n", &out, &error);
  EXPECT_EQ(ok, error.empty());
  if (!ok) {
    EXPECT_EQ(out, 777u);
  }
  if (value != nullptr) *value = out;
  return error;
}

TEST(NumberParse, DecimalDoublesAreAccepted) {
  double v = 0;
  EXPECT_EQ(double_error("95", &v), "");
  EXPECT_EQ(v, 95);
  EXPECT_EQ(double_error("-2.5", &v), "");
  EXPECT_EQ(v, -2.5);
  EXPECT_EQ(double_error("1e3", &v), "");
  EXPECT_EQ(v, 1000);
  EXPECT_EQ(double_error("1.5E-2", &v), "");
  EXPECT_EQ(v, 0.015);
  EXPECT_EQ(double_error("2e+2", &v), "");
  EXPECT_EQ(v, 200);
  EXPECT_EQ(double_error("007.50", &v), "");
  EXPECT_EQ(v, 7.5);
  EXPECT_EQ(double_error("-0", &v), "");
  EXPECT_EQ(v, 0);
  EXPECT_FALSE(std::signbit(v)) << "-0 is returned as +0";
  EXPECT_EQ(double_error("1.7976931348623157e308", &v), "");
  EXPECT_EQ(v, std::numeric_limits<double>::max());
}

TEST(NumberParse, HexInfNanJunkAndSpacesAreRefusedWithAReason) {
  EXPECT_EQ(double_error("0x5f"),
            "--x '0x5f' is not a decimal number (hexadecimal is not accepted)");
  EXPECT_EQ(double_error("-0X1p3"),
            "--x '-0X1p3' is not a decimal number (hexadecimal is not accepted)");
  EXPECT_EQ(double_error("nan"), "--x 'nan' is not a finite number");
  EXPECT_EQ(double_error("NaN(12)"), "--x 'NaN(12)' is not a finite number");
  EXPECT_EQ(double_error("inf"), "--x 'inf' is not a finite number");
  EXPECT_EQ(double_error("-Infinity"), "--x '-Infinity' is not a finite number");
  EXPECT_EQ(double_error(""), "--x '' is not a decimal number (it is empty)");
  EXPECT_EQ(double_error("+5"), "--x '+5' is not a decimal number (write it without '+')");
  EXPECT_EQ(double_error(" 5"), "--x ' 5' is not a decimal number (remove the spaces around it)");
  EXPECT_EQ(double_error("5 "), "--x '5 ' is not a decimal number (remove the spaces around it)");
  EXPECT_EQ(double_error("5\n"), "--x '5?' is not a decimal number (remove the spaces around it)");
  for (const char* bad :
       {"7abc", "1.", ".5", "1e", "1e+", "--1", "1,5", "1.2.3", "e3", "-", "5mm"}) {
    EXPECT_NE(double_error(bad).find("is not a decimal number"), std::string::npos) << bad;
  }
}

TEST(NumberParse, DoublesBeyondTheRangeOfADoubleAreRefused) {
  EXPECT_NE(double_error("1e999").find("'1e999' is beyond the range of a double"),
            std::string::npos);
  EXPECT_NE(double_error("-1e400").find("beyond the range of a double"), std::string::npos);
  EXPECT_NE(double_error("1e-400").find("beyond the range of a double"), std::string::npos);
}

TEST(NumberParse, DoubleRangesAreExactAndNamed) {
  double v = -1;
  std::string error;
  EXPECT_FALSE(
      parse_decimal_double("30", 0, 30, "--soft-tissue", &v, &error, Interval::kOpenAbove));
  EXPECT_EQ(error, "--soft-tissue 30 is outside [0, 30)");
  EXPECT_TRUE(
      parse_decimal_double("29.999", 0, 30, "--soft-tissue", &v, &error, Interval::kOpenAbove));
  EXPECT_TRUE(parse_decimal_double("0", 0, 30, "--soft-tissue", &v, &error, Interval::kOpenAbove));
  EXPECT_TRUE(parse_decimal_double("-0", 0, 30, "--soft-tissue", &v, &error, Interval::kOpenAbove));
  EXPECT_FALSE(
      parse_decimal_double("-0.001", 0, 30, "--soft-tissue", &v, &error, Interval::kOpenAbove));
  EXPECT_EQ(error, "--soft-tissue -0.001 is outside [0, 30)");
  EXPECT_FALSE(parse_decimal_double("0", 0, 100, "--noise", &v, &error, Interval::kOpen));
  EXPECT_EQ(error, "--noise 0 is outside (0, 100)");
  EXPECT_FALSE(parse_decimal_double("100", 0, 100, "--noise", &v, &error, Interval::kOpen));
  EXPECT_TRUE(parse_decimal_double("1", 0, 1, "--variance", &v, &error, Interval::kOpenBelow));
  EXPECT_FALSE(
      parse_decimal_double("0", 0, kNoBound, "--tolerance", &v, &error, Interval::kOpenBelow));
  EXPECT_EQ(error, "--tolerance 0 is not greater than 0");
  EXPECT_FALSE(parse_decimal_double("1", 2, kNoBound, "--k", &v, &error));
  EXPECT_EQ(error, "--k 1 is not at least 2");
  EXPECT_FALSE(
      parse_decimal_double("1e999", 0, kNoBound, "--tolerance", &v, &error, Interval::kOpenBelow));
  EXPECT_EQ(error, "--tolerance '1e999' is beyond the range of a double (must be greater than 0)");
}

TEST(NumberParse, UnsignedIntegersAreDecimalWholeNumbersInRange) {
  uint64_t v = 0;
  EXPECT_EQ(uint_error("0", 0, 10, &v), "");
  EXPECT_EQ(v, 0u);
  EXPECT_EQ(uint_error("010", 0, 10, &v), "");
  EXPECT_EQ(v, 10u) << "leading zeros are decimal, not octal";
  EXPECT_EQ(uint_error("18446744073709551615", 0, UINT64_MAX, &v), "");
  EXPECT_EQ(v, UINT64_MAX);
  EXPECT_EQ(uint_error("18446744073709551616", 0, UINT64_MAX),
            "--n 18446744073709551616 is outside [0, 18446744073709551615]");
  EXPECT_EQ(uint_error("4294967296", 0, UINT32_MAX), "--n 4294967296 is outside [0, 4294967295]");
  EXPECT_EQ(uint_error("4294967297", 1, 2147483647), "--n 4294967297 is outside [1, 2147483647]");
  EXPECT_EQ(uint_error("99999999999999999999999", 0, 64),
            "--n 99999999999999999999999 is outside [0, 64]");
  EXPECT_EQ(uint_error("1", 2, 10), "--n 1 is outside [2, 10]");
  EXPECT_EQ(uint_error("11", 2, 10), "--n 11 is outside [2, 10]");
  EXPECT_EQ(uint_error("10", 2, 10), "");
  EXPECT_EQ(uint_error("2", 2, 10), "");
}

TEST(NumberParse, UnsignedIntegersRefuseSignsFractionsExponentsHexAndJunk) {
  EXPECT_EQ(uint_error("-0", 0, 10), "--n '-0' is not a whole number in [0, 10]");
  EXPECT_EQ(uint_error("-1", 0, 10), "--n '-1' is not a whole number in [0, 10]");
  EXPECT_EQ(uint_error("1e3", 0, 10000), "--n '1e3' is not a whole number in [0, 10000]");
  EXPECT_EQ(uint_error("2.0", 0, 10), "--n '2.0' is not a whole number in [0, 10]");
  EXPECT_EQ(uint_error("0x14", 0, 100),
            "--n '0x14' is not a decimal whole number (hexadecimal is not accepted)");
  EXPECT_EQ(uint_error("+3", 0, 10),
            "--n '+3' is not a decimal whole number (write it without '+')");
  EXPECT_EQ(uint_error("", 0, 10), "--n '' is not a decimal whole number (it is empty)");
  EXPECT_EQ(uint_error(" 3", 0, 10),
            "--n ' 3' is not a decimal whole number (remove the spaces around it)");
  EXPECT_EQ(uint_error("inf", 0, 10), "--n 'inf' is not a finite number");
  EXPECT_EQ(uint_error("nan", 0, 10), "--n 'nan' is not a finite number");
  EXPECT_NE(uint_error("3x", 0, 10).find("is not a decimal whole number"), std::string::npos);
}

TEST(NumberParse, NarrowTypesTakeTheCheckedValue) {
  uint32_t v = 5;
  std::string error;
  EXPECT_TRUE(parse_decimal_uint_as("4294967295", 0, UINT32_MAX, "v", &v, &error));
  EXPECT_EQ(v, UINT32_MAX);
  EXPECT_FALSE(parse_decimal_uint_as("4294967296", 0, UINT32_MAX, "v", &v, &error));
  EXPECT_EQ(v, UINT32_MAX);
  int i = 0;
  EXPECT_TRUE(parse_decimal_uint_as("2147483647", 1, 2147483647, "t", &i, &error));
  EXPECT_EQ(i, 2147483647);
}

TEST(NumberParse, LongTextsAreShortenedAndControlBytesHiddenInMessages) {
  const std::string error = double_error(std::string(100, '9') + "x\x1b[2J");
  EXPECT_NE(error.find("..."), std::string::npos);
  EXPECT_EQ(error.find('\x1b'), std::string::npos);
  EXPECT_LT(error.size(), 120u);
}

}  // namespace
}  // namespace ssmtools
