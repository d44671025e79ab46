// libFuzzer target: the keyboard-wedge decoder (firmware-host/src/decoders.h, WedgeDecoder).
// Byte 0 picks the default unit (bit 0: inch); the rest is cut into 8-byte boot reports (a
// shorter last one too, which must be rejected). Each reading must be finite, in range, and the
// value parse_length_text gives for the line it reports; each rejection must say why.
#include "reading_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const ssmhost::LengthUnit unit =
      (data[0] & 1) ? ssmhost::LengthUnit::kInch : ssmhost::LengthUnit::kMillimetre;
  ssmhost::WedgeDecoder decoder(unit);
  ssm_fuzz::for_each_chunk(
      data + 1, size - 1, ssmhost::kBootReportSize, [&](const uint8_t* report, size_t n) {
        const ssmhost::WedgeDecoder::Event e = decoder.feed(report, n);
        if (n != ssmhost::kBootReportSize) FUZZ_CHECK(e == ssmhost::WedgeDecoder::Event::kRejected);
        if (e == ssmhost::WedgeDecoder::Event::kReading) {
          ssm_fuzz::check_reading(decoder.value_mm());
          double again = 0.0;
          ssmhost::Error error;
          FUZZ_CHECK(ssmhost::parse_length_text(decoder.line(), unit, &again, &error) == SSM_OK);
          FUZZ_CHECK(again == decoder.value_mm());
          FUZZ_CHECK(decoder.pending().empty());
        } else if (e == ssmhost::WedgeDecoder::Event::kRejected) {
          FUZZ_CHECK(decoder.error().status != SSM_OK && !decoder.error().message.empty());
        }
        FUZZ_CHECK(decoder.pending().size() <= 64 + 6);  // 64 characters, or one stray-key tag more
      });
  return 0;
}
