// libFuzzer target: the Digimatic decoders. The input is cut into 8-byte bridge reports
// (decode_digimatic_report, then decode_digimatic), and a 52-byte input is also tried as the
// wire's bits (digimatic_from_bits). A decoded report must pack back into the same bytes, bits
// into the same bits; a reading must be finite, within the 6 BCD digits (inch x 25.4), and
// equal to its digits over 10^d12 with the sign of d5.
#include "reading_checks.h"

namespace {

void reading(const ssmhost::DigimaticNibbles& d) {
  double mm = 0.0;
  ssmhost::Error error;
  if (ssmhost::decode_digimatic(d, &mm, &error) != SSM_OK) {
    FUZZ_CHECK(error.status != SSM_OK && !error.message.empty());
    return;
  }
  FUZZ_CHECK(std::isfinite(mm) && std::fabs(mm) <= 999999.0 * ssmhost::kMillimetresPerInch);
  int64_t digits = 0;
  for (int i = 5; i < 11; ++i) digits = digits * 10 + d[i];
  double expected = static_cast<double>(digits) / std::pow(10.0, d[11]);
  if (d[4] == 8) expected = -expected;
  if (d[12] == 1) expected *= ssmhost::kMillimetresPerInch;
  FUZZ_CHECK(std::fabs(mm - expected) <= 1e-15 * std::fabs(expected));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  ssm_fuzz::for_each_chunk(
      data, size, ssmhost::kDigimaticReportSize, [](const uint8_t* r, size_t n) {
        ssmhost::DigimaticNibbles d{};
        ssmhost::Error error;
        if (ssmhost::decode_digimatic_report(r, n, &d, &error) != SSM_OK) {
          FUZZ_CHECK(error.status != SSM_OK && !error.message.empty());
          return;
        }
        uint8_t packed[ssmhost::kDigimaticReportSize] = {ssmhost::kDigimaticFrameTag};
        for (size_t i = 0; i < 13; ++i) {
          FUZZ_CHECK(d[i] < 16);
          packed[1 + i / 2] |= static_cast<uint8_t>(i % 2 == 0 ? d[i] : d[i] << 4);
        }
        FUZZ_CHECK(n == sizeof packed && std::memcmp(packed, r, n) == 0);
        reading(d);
      });
  ssmhost::DigimaticNibbles d{};
  ssmhost::Error error;
  if (ssmhost::digimatic_from_bits(data, size, &d, &error) == SSM_OK) {
    FUZZ_CHECK(size == 52);
    for (size_t i = 0; i < 52; ++i) FUZZ_CHECK(data[i] == ((d[i / 4] >> (i % 4)) & 1));
    reading(d);
  } else {
    FUZZ_CHECK(!error.message.empty());
  }
  return 0;
}
