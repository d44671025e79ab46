// libFuzzer target: the ssm-host device allowlist (parse_allowlist in firmware-host/src/device.h).
// Accepted entries must be usable as documented there: a serial instrument has an absolute tty
// path and a known baud rate, USB/HID entries have no path; no entry is a tape.
#include <termios.h>

#include <string_view>
#include <vector>

#include "device.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<ssmhost::AllowEntry> entries;
  ssmhost::Error error;
  if (ssmhost::parse_allowlist(std::string_view(reinterpret_cast<const char*>(data), size),
                               &entries, &error) != SSM_OK) {
    FUZZ_CHECK(error.status != SSM_OK && !error.message.empty());
    return 0;
  }
  for (const ssmhost::AllowEntry& e : entries) {
    // A caliper is one or both caliper kinds, never the tape (a tape value is typed).
    FUZZ_CHECK(e.instruments != 0 &&
               (e.instruments & ssmhost::instrument_bit(SSM_INSTRUMENT_TAPE)) == 0);
    if (e.transport == ssmhost::Transport::kSerial) {
      FUZZ_CHECK(e.driver == ssmhost::DriverKind::kOpto);
      FUZZ_CHECK(!e.path.empty() && e.path[0] == '/');
      termios tio{};
      FUZZ_CHECK(ssmhost::serial_settings(&tio, e.baud));
    } else {
      FUZZ_CHECK(e.path.empty());
      FUZZ_CHECK(e.driver != ssmhost::DriverKind::kOpto);
    }
  }
  return 0;
}
