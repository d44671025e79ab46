// Pure decoders for caliper outputs: no I/O, no clocks. Each turns the bytes one interface
// delivers into a length in millimetres, or a status naming what was wrong.
//
//  - keyboard wedge: HID boot keyboard reports -> characters -> a reading on Enter;
//  - Mitutoyo USB-ITN (vendor mode) and Mitutoyo USB output: "01A+00012.345\r" lines, 91x errors;
//  - Mitutoyo Digimatic: 13 nibbles (52 bits), as forwarded by a bridge in vendor HID reports
//    (layout in firmware-host/docs/devices.md);
//  - Sylvac / TESA "Opto" ASCII replies.
#pragma once

#include "host_error.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace ssmhost {

enum class LengthUnit { kMillimetre, kInch };

inline constexpr double kMillimetresPerInch = 25.4;

// Strict decimal: optional sign, digits, optionally '.' and digits (at least one digit on each
// side of the point), at most 15 digits in all. Computed as integer / 10^fraction so the same
// text always gives the same double.
ssm_status parse_decimal(std::string_view text, double* out, Error* error);

// A typed or wedge-typed measurement: spaces around, a decimal, then an optional unit suffix
// "mm" or "in" (any case, spaces allowed before it). Without a suffix `default_unit` applies.
ssm_status parse_length_text(std::string_view text, LengthUnit default_unit, double* out_mm,
                             Error* error);

// ---------------------------------------------------------------------------------------------
// Keyboard wedge
// ---------------------------------------------------------------------------------------------

inline constexpr size_t kBootReportSize = 8;

class WedgeDecoder {
 public:
  enum class Event { kNone, kReading, kRejected };

  explicit WedgeDecoder(LengthUnit default_unit = LengthUnit::kMillimetre)
      : default_unit_(default_unit) {}

  // Feeds one input report. A report that is not 8 bytes is rejected (and the pending line is
  // dropped: the stream is out of step). kReading / kRejected come on Enter; see value_mm(),
  // line() and error().
  Event feed(const uint8_t* report, size_t size);

  void reset();
  double value_mm() const { return value_mm_; }
  // The characters typed since the last Enter (stray keys appear as <0xNN>; at most 64
  // characters are kept, plus one such tag).
  const std::string& line() const { return last_line_; }
  const Error& error() const { return error_; }
  // Characters typed since the last Enter.
  const std::string& pending() const { return pending_; }

 private:
  Event finish_line();

  LengthUnit default_unit_;
  std::array<uint8_t, 6> held_{};  // keys down in the previous report
  std::string pending_;
  bool stray_ = false;
  std::string last_line_;
  double value_mm_ = 0.0;
  Error error_;
};

// ---------------------------------------------------------------------------------------------
// Mitutoyo USB-ITN / USB output lines ("01A+00012.345", without the CR)
// ---------------------------------------------------------------------------------------------

// 911 -> SSM_ERROR_TIMEOUT (the instrument did not answer), 918 -> SSM_ERROR_DEVICE (busy),
// other 91x -> SSM_ERROR_DEVICE; malformed lines -> SSM_ERROR_MALFORMED.
ssm_status decode_itn_line(std::string_view line, LengthUnit unit, double* out_mm, Error* error);

// Collects bytes of a CR-terminated line from fixed-size reports (NUL bytes are padding).
class LineAssembler {
 public:
  explicit LineAssembler(size_t max_length = 64) : max_length_(max_length) {}
  enum class Event { kNone, kLine, kOverflow };
  // Consumes bytes up to and including the first CR; *consumed says how many.
  Event feed(const uint8_t* data, size_t size, size_t* consumed);
  const std::string& line() const { return line_; }
  void reset() {
    pending_.clear();
    line_.clear();
  }

 private:
  size_t max_length_;
  std::string pending_;
  std::string line_;
};

// ---------------------------------------------------------------------------------------------
// Digimatic
// ---------------------------------------------------------------------------------------------

using DigimaticNibbles = std::array<uint8_t, 13>;

// d1-d4 = F, d5 sign (0 / 8), d6-d11 BCD, d12 decimal position 0..5, d13 unit (0 mm, 1 inch).
// Codes 2-7 in d13 (go/no-go judgements) carry no unit and are rejected.
ssm_status decode_digimatic(const DigimaticNibbles& nibbles, double* out_mm, Error* error);

// The 52-bit wire form: bits[i] in {0,1}, nibble d1 first, each nibble least significant bit first.
ssm_status digimatic_from_bits(const uint8_t* bits, size_t count, DigimaticNibbles* out,
                               Error* error);

// The bridge's 8-byte vendor HID input report (docs/devices.md):
//   byte 0 = 0xD1: frame; bytes 1..7 hold d1..d13, d(2k+1) in the low nibble of byte 1+k and
//            d(2k+2) in the high nibble; the high nibble of byte 7 must be 0.
//   byte 0 = 0xDE: bridge error; byte 1 = 1 (caliper did not answer the request: TIMEOUT) or
//            2 (framing error on the Digimatic line: MALFORMED); other bytes 0.
inline constexpr size_t kDigimaticReportSize = 8;
inline constexpr uint8_t kDigimaticFrameTag = 0xD1;
inline constexpr uint8_t kDigimaticErrorTag = 0xDE;
ssm_status decode_digimatic_report(const uint8_t* report, size_t size, DigimaticNibbles* out,
                                   Error* error);

// ---------------------------------------------------------------------------------------------
// Sylvac / TESA "Opto"
// ---------------------------------------------------------------------------------------------

struct OptoReply {
  enum class Kind { kValue, kIdentification };
  Kind kind = Kind::kValue;
  double value_mm = 0.0;
  std::string identification;  // "SY<instr>.<opt>" without the CR
};

// One reply line without its CR: a value (sign '+', '-' or ' ', digits, '.', fraction, optional
// unit suffix), "ERR<n>" (0 sensor -> DEVICE, 1 bad command -> DEVICE, 2 parity -> CHECKSUM,
// 3 out of range -> IMPLAUSIBLE) or an identification "SY...".
ssm_status decode_opto_line(std::string_view line, LengthUnit unit, OptoReply* out, Error* error);

}  // namespace ssmhost
