// libFuzzer target: Mitutoyo USB-ITN lines (decode_itn_line) and the CR-line assembler that cuts
// them out of 8-byte reports, as the ITN driver does. Byte 0 picks the unit (bit 0: inch); the
// rest is decoded as one line, then fed in 8-byte reports with each assembled line decoded.
// A reading must be finite, in range and equal (to a few ulp) to strtod of its number.
#include "reading_checks.h"

namespace {

void decode(std::string_view line, ssmhost::LengthUnit unit) {
  double mm = 0.0;
  ssmhost::Error error;
  if (ssmhost::decode_itn_line(line, unit, &mm, &error) != SSM_OK) {
    FUZZ_CHECK(error.status != SSM_OK && !error.message.empty());
    return;
  }
  ssm_fuzz::check_reading(mm);
  FUZZ_CHECK(line.size() >= 5 && line[2] == 'A');
  ssm_fuzz::check_against_strtod(
      line.substr(3), mm, unit == ssmhost::LengthUnit::kInch ? ssmhost::kMillimetresPerInch : 1.0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const ssmhost::LengthUnit unit =
      (data[0] & 1) ? ssmhost::LengthUnit::kInch : ssmhost::LengthUnit::kMillimetre;
  decode(std::string_view(reinterpret_cast<const char*>(data + 1), size - 1), unit);
  ssmhost::LineAssembler lines(64);
  ssm_fuzz::for_each_chunk(data + 1, size - 1, 8, [&](const uint8_t* report, size_t n) {
    size_t off = 0;
    while (off < n) {
      size_t used = 0;
      const ssmhost::LineAssembler::Event e = lines.feed(report + off, n - off, &used);
      FUZZ_CHECK(used >= 1 && used <= n - off);
      off += used;
      FUZZ_CHECK(lines.line().size() <= 64);
      if (e == ssmhost::LineAssembler::Event::kLine) {
        FUZZ_CHECK(lines.line().find('\r') == std::string::npos);
        decode(lines.line(), unit);
      }
    }
  });
  return 0;
}
