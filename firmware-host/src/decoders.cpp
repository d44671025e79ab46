#include "decoders.h"

#include <cmath>

namespace ssmhost {
namespace {

bool is_digit(char c) { return c >= '0' && c <= '9'; }
char lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }

std::string_view trim(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t')) text.remove_suffix(1);
  return text;
}

double to_mm(double value, LengthUnit unit) {
  return unit == LengthUnit::kInch ? value * kMillimetresPerInch : value;
}

std::string printable(std::string_view text) { return escape_bytes(std::string(text)); }

}  // namespace

ssm_status parse_decimal(std::string_view text, double* out, Error* error) {
  const std::string shown = printable(text);
  size_t i = 0;
  bool negative = false;
  if (i < text.size() && (text[i] == '+' || text[i] == '-')) {
    negative = text[i] == '-';
    ++i;
  }
  int64_t mantissa = 0;
  int digits = 0;
  int before_point = 0;
  int after_point = 0;
  bool point = false;
  for (; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '.') {
      if (point) return fail(error, SSM_ERROR_MALFORMED, "'%s': two decimal points", shown.c_str());
      point = true;
      continue;
    }
    if (!is_digit(c)) {
      return fail(error, SSM_ERROR_MALFORMED, "'%s': unexpected character at position %zu",
                  shown.c_str(), i);
    }
    if (++digits > 15)
      return fail(error, SSM_ERROR_MALFORMED, "'%s': too many digits", shown.c_str());
    mantissa = mantissa * 10 + (c - '0');
    (point ? after_point : before_point) += 1;
  }
  if (before_point == 0 || (point && after_point == 0)) {
    return fail(error, SSM_ERROR_MALFORMED, "'%s': not a decimal number", shown.c_str());
  }
  double value = static_cast<double>(mantissa);
  double scale = 1.0;
  for (int k = 0; k < after_point; ++k) scale *= 10.0;
  value /= scale;
  *out = negative ? -value : value;
  return SSM_OK;
}

ssm_status parse_length_text(std::string_view text, LengthUnit default_unit, double* out_mm,
                             Error* error) {
  std::string_view body = trim(text);
  LengthUnit unit = default_unit;
  if (body.size() >= 2) {
    const char a = lower(body[body.size() - 2]);
    const char b = lower(body[body.size() - 1]);
    if (a == 'm' && b == 'm') {
      unit = LengthUnit::kMillimetre;
      body = trim(body.substr(0, body.size() - 2));
    } else if (a == 'i' && b == 'n') {
      unit = LengthUnit::kInch;
      body = trim(body.substr(0, body.size() - 2));
    }
  }
  double value = 0.0;
  const ssm_status s = parse_decimal(body, &value, error);
  if (s != SSM_OK) return s;
  *out_mm = to_mm(value, unit);
  return SSM_OK;
}

// ---------------------------------------------------------------------------------------------
// Keyboard wedge
// ---------------------------------------------------------------------------------------------

namespace {

constexpr uint8_t kShiftBits = 0x02 | 0x20;  // left and right shift
constexpr uint8_t kErrorRollOver = 0x01;

// The character a key usage produces, 0 for a stray key, '\r' for Enter.
char usage_char(uint8_t usage, bool shift) {
  if (usage >= 0x1E && usage <= 0x26) return shift ? 0 : static_cast<char>('1' + (usage - 0x1E));
  switch (usage) {
    case 0x27: return shift ? 0 : '0';
    case 0x37: return shift ? 0 : '.';
    case 0x63: return '.';  // keypad '.'
    case 0x2D: return shift ? 0 : '-';
    case 0x56: return '-';              // keypad '-'
    case 0x57: return '+';              // keypad '+'
    case 0x2E: return shift ? '+' : 0;  // '=' unshifted is not part of a reading
    case 0x28:
    case 0x58: return '\r';
    case 0x2C: return ' ';
    case 0x10: return shift ? 'M' : 'm';
    case 0x0C: return shift ? 'I' : 'i';
    case 0x11: return shift ? 'N' : 'n';
    default: return 0;
  }
}

}  // namespace

void WedgeDecoder::reset() {
  held_.fill(0);
  pending_.clear();
  stray_ = false;
}

WedgeDecoder::Event WedgeDecoder::feed(const uint8_t* report, size_t size) {
  if (report == nullptr || size != kBootReportSize) {
    last_line_ = pending_;
    reset();
    fail(&error_, SSM_ERROR_MALFORMED, "keyboard report of %zu bytes (a boot report has 8)", size);
    return Event::kRejected;
  }
  const uint8_t* keys = report + 2;
  // Phantom state: too many keys held; the report says nothing about which.
  for (size_t i = 0; i < 6; ++i) {
    if (keys[i] == kErrorRollOver) return Event::kNone;
  }
  const bool shift = (report[0] & kShiftBits) != 0;
  Event event = Event::kNone;
  for (size_t i = 0; i < 6 && event == Event::kNone; ++i) {
    const uint8_t usage = keys[i];
    if (usage == 0) continue;
    bool was_held = false;
    for (uint8_t h : held_) was_held = was_held || h == usage;
    if (was_held) continue;  // repeat report or key still down in rollover
    const char c = usage_char(usage, shift);
    if (c == '\r') {
      event = finish_line();
    } else if (c == 0) {
      // Shown as <0xNN> while the line has room (it goes to the log); the line is refused anyway.
      if (pending_.size() < 64) {
        char tag[12];
        std::snprintf(tag, sizeof tag, "<0x%02X>", usage);
        pending_ += tag;
      }
      stray_ = true;
    } else if (pending_.size() < 64) {
      pending_ += c;
    } else {
      stray_ = true;
    }
  }
  for (size_t i = 0; i < 6; ++i) held_[i] = keys[i];
  return event;
}

WedgeDecoder::Event WedgeDecoder::finish_line() {
  last_line_ = pending_;
  pending_.clear();
  const bool stray = stray_;
  stray_ = false;
  const std::string shown = escape_bytes(last_line_);
  if (stray) {
    fail(&error_, SSM_ERROR_MALFORMED,
         "typed line '%s' contains keys that are not part of a reading", shown.c_str());
    return Event::kRejected;
  }
  if (trim(last_line_).empty()) {
    fail(&error_, SSM_ERROR_MALFORMED, "Enter without a reading");
    return Event::kRejected;
  }
  double mm = 0.0;
  if (parse_length_text(last_line_, default_unit_, &mm, &error_) != SSM_OK) return Event::kRejected;
  value_mm_ = mm;
  error_ = Error{};
  return Event::kReading;
}

// ---------------------------------------------------------------------------------------------
// USB-ITN
// ---------------------------------------------------------------------------------------------

ssm_status decode_itn_line(std::string_view line, LengthUnit unit, double* out_mm, Error* error) {
  const std::string shown = printable(line);
  if (line.size() == 3 && line[0] == '9' && line[1] == '1' && is_digit(line[2])) {
    if (line[2] == '1') {
      return fail(error, SSM_ERROR_TIMEOUT, "USB-ITN error 911: the instrument did not answer");
    }
    if (line[2] == '8') return fail(error, SSM_ERROR_DEVICE, "USB-ITN error 918: busy");
    return fail(error, SSM_ERROR_DEVICE, "USB-ITN error %s", shown.c_str());
  }
  if (line.size() < 5 || !is_digit(line[0]) || !is_digit(line[1]) || line[2] != 'A' ||
      (line[3] != '+' && line[3] != '-')) {
    return fail(error, SSM_ERROR_MALFORMED, "USB-ITN frame '%s' is not <channel>A<sign><number>",
                shown.c_str());
  }
  double value = 0.0;
  const ssm_status s = parse_decimal(line.substr(3), &value, error);
  if (s != SSM_OK) {
    return fail(error, s, "USB-ITN frame '%s': %s", shown.c_str(),
                error ? error->message.c_str() : "");
  }
  *out_mm = to_mm(value, unit);
  return SSM_OK;
}

LineAssembler::Event LineAssembler::feed(const uint8_t* data, size_t size, size_t* consumed) {
  for (size_t i = 0; i < size; ++i) {
    const uint8_t b = data[i];
    if (b == 0) continue;
    if (b == '\r') {
      *consumed = i + 1;
      line_ = pending_;
      pending_.clear();
      return Event::kLine;
    }
    if (b == '\n' && pending_.empty()) continue;
    if (pending_.size() >= max_length_) {
      *consumed = i + 1;
      line_ = pending_;
      pending_.clear();
      return Event::kOverflow;
    }
    pending_ += static_cast<char>(b);
  }
  *consumed = size;
  return Event::kNone;
}

// ---------------------------------------------------------------------------------------------
// Digimatic
// ---------------------------------------------------------------------------------------------

ssm_status decode_digimatic(const DigimaticNibbles& d, double* out_mm, Error* error) {
  for (int i = 0; i < 4; ++i) {
    if (d[i] != 0xF) {
      return fail(error, SSM_ERROR_MALFORMED, "Digimatic nibble d%d is %X, expected F", i + 1,
                  d[i]);
    }
  }
  if (d[4] != 0 && d[4] != 8) {
    return fail(error, SSM_ERROR_MALFORMED, "Digimatic sign nibble d5 is %X (0 or 8 expected)",
                d[4]);
  }
  int64_t digits = 0;
  for (int i = 5; i < 11; ++i) {
    if (d[i] > 9) {
      return fail(error, SSM_ERROR_MALFORMED, "Digimatic digit d%d is %X, not BCD", i + 1, d[i]);
    }
    digits = digits * 10 + d[i];
  }
  if (d[11] > 5) {
    return fail(error, SSM_ERROR_MALFORMED, "Digimatic decimal position d12 is %X (0..5)", d[11]);
  }
  if (d[12] > 1) {
    return fail(
        error, SSM_ERROR_MALFORMED,
        "Digimatic unit nibble d13 is %X: a go/no-go code or invalid, not mm (0) or inch (1)",
        d[12]);
  }
  double scale = 1.0;
  for (int k = 0; k < d[11]; ++k) scale *= 10.0;
  double value = static_cast<double>(digits) / scale;
  if (d[4] == 8) value = -value;
  *out_mm = to_mm(value, d[12] == 1 ? LengthUnit::kInch : LengthUnit::kMillimetre);
  return SSM_OK;
}

ssm_status digimatic_from_bits(const uint8_t* bits, size_t count, DigimaticNibbles* out,
                               Error* error) {
  if (bits == nullptr || count != 52) {
    return fail(error, SSM_ERROR_MALFORMED, "Digimatic frame of %zu bits (52 expected)", count);
  }
  for (size_t n = 0; n < 13; ++n) {
    uint8_t v = 0;
    for (size_t b = 0; b < 4; ++b) {
      const uint8_t bit = bits[n * 4 + b];
      if (bit > 1)
        return fail(error, SSM_ERROR_MALFORMED, "Digimatic bit %zu is %u", n * 4 + b, bit);
      v = static_cast<uint8_t>(v | (bit << b));
    }
    (*out)[n] = v;
  }
  return SSM_OK;
}

ssm_status decode_digimatic_report(const uint8_t* report, size_t size, DigimaticNibbles* out,
                                   Error* error) {
  if (report == nullptr || size != kDigimaticReportSize) {
    return fail(error, SSM_ERROR_MALFORMED, "Digimatic bridge report of %zu bytes (8 expected)",
                size);
  }
  if (report[0] == kDigimaticErrorTag) {
    if (report[1] == 1)
      return fail(error, SSM_ERROR_TIMEOUT, "Digimatic bridge: caliper did not answer");
    if (report[1] == 2)
      return fail(error, SSM_ERROR_MALFORMED, "Digimatic bridge: framing error on the line");
    return fail(error, SSM_ERROR_DEVICE, "Digimatic bridge error code %u", report[1]);
  }
  if (report[0] != kDigimaticFrameTag) {
    return fail(error, SSM_ERROR_MALFORMED, "Digimatic bridge report tag 0x%02X is unknown",
                report[0]);
  }
  if ((report[7] & 0xF0) != 0) {
    return fail(error, SSM_ERROR_MALFORMED, "Digimatic bridge report: reserved nibble is not 0");
  }
  for (size_t n = 0; n < 13; ++n) {
    const uint8_t byte = report[1 + n / 2];
    (*out)[n] = (n % 2 == 0) ? (byte & 0x0F) : (byte >> 4);
  }
  return SSM_OK;
}

// ---------------------------------------------------------------------------------------------
// Opto
// ---------------------------------------------------------------------------------------------

ssm_status decode_opto_line(std::string_view line, LengthUnit unit, OptoReply* out, Error* error) {
  const std::string shown = printable(line);
  if (line.size() >= 3 && line.substr(0, 3) == "ERR") {
    const std::string_view code = line.substr(3);
    if (code == "0") return fail(error, SSM_ERROR_DEVICE, "Opto ERR0: sensor error");
    if (code == "1") return fail(error, SSM_ERROR_DEVICE, "Opto ERR1: command not understood");
    if (code == "2") return fail(error, SSM_ERROR_CHECKSUM, "Opto ERR2: parity error");
    if (code == "3") return fail(error, SSM_ERROR_IMPLAUSIBLE, "Opto ERR3: out of range");
    return fail(error, SSM_ERROR_DEVICE, "Opto error '%s'", shown.c_str());
  }
  if (line.size() >= 2 && line.substr(0, 2) == "SY") {
    for (char c : line) {
      if (c < 0x20 || c > 0x7E) {
        return fail(error, SSM_ERROR_MALFORMED, "Opto identification '%s' is not printable",
                    shown.c_str());
      }
    }
    out->kind = OptoReply::Kind::kIdentification;
    out->identification = std::string(line);
    return SSM_OK;
  }
  if (line.empty()) return fail(error, SSM_ERROR_MALFORMED, "empty Opto reply");
  std::string text(line);
  if (text[0] == ' ') text[0] = '+';  // a space stands for a positive sign
  if (text[0] != '+' && text[0] != '-') {
    return fail(error, SSM_ERROR_MALFORMED, "Opto reply '%s' does not start with a sign",
                shown.c_str());
  }
  double mm = 0.0;
  const ssm_status s = parse_length_text(text, unit, &mm, error);
  if (s != SSM_OK) return s;
  out->kind = OptoReply::Kind::kValue;
  out->value_mm = mm;
  return SSM_OK;
}

}  // namespace ssmhost
