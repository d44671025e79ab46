// libFuzzer target: Sylvac / TESA "Opto" replies (decode_opto_line) and the CR-line assembler
// (32 bytes, as the Opto driver uses it). Byte 0 picks the unit (bit 0: inch); the rest is
// decoded as one line, then fed through the assembler with each line decoded. A value must be
// finite and in range, an identification printable and starting with "SY".
#include "reading_checks.h"

namespace {

void decode(std::string_view line, ssmhost::LengthUnit unit) {
  ssmhost::OptoReply reply;
  ssmhost::Error error;
  if (ssmhost::decode_opto_line(line, unit, &reply, &error) != SSM_OK) {
    FUZZ_CHECK(error.status != SSM_OK && !error.message.empty());
    return;
  }
  if (reply.kind == ssmhost::OptoReply::Kind::kIdentification) {
    FUZZ_CHECK(reply.identification.rfind("SY", 0) == 0);
    for (char c : reply.identification) FUZZ_CHECK(c >= 0x20 && c <= 0x7E);
    return;
  }
  ssm_fuzz::check_reading(reply.value_mm);
  std::string text(line);
  if (text[0] == ' ') text[0] = '+';
  double again = 0.0;
  FUZZ_CHECK(ssmhost::parse_length_text(text, unit, &again, &error) == SSM_OK);
  FUZZ_CHECK(again == reply.value_mm);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const ssmhost::LengthUnit unit =
      (data[0] & 1) ? ssmhost::LengthUnit::kInch : ssmhost::LengthUnit::kMillimetre;
  decode(std::string_view(reinterpret_cast<const char*>(data + 1), size - 1), unit);
  ssmhost::LineAssembler lines(32);
  size_t off = 1;
  while (off < size) {
    size_t used = 0;
    const ssmhost::LineAssembler::Event e = lines.feed(data + off, size - off, &used);
    FUZZ_CHECK(used >= 1 && used <= size - off);
    off += used;
    FUZZ_CHECK(lines.line().size() <= 32);
    if (e == ssmhost::LineAssembler::Event::kLine) decode(lines.line(), unit);
  }
  return 0;
}
