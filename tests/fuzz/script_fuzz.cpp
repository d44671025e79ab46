// libFuzzer target: the typed readings of `ssm-host --script FILE` (TypedSource in
// firmware-host/src/calipers.h). The input is the script: read through a file descriptor (a
// memfd, as a script file is read) and through a stream without one (fmemopen). Every call must
// end (the script is finite: it must reach "input ended" within one call per byte, plus a few);
// every accepted reading must be finite and in range; every refusal must say why.
#include <sys/mman.h>

#include <cstdio>

#include "calipers.h"
#include "reading_checks.h"

namespace {

void read_all(FILE* in, size_t size) {
  ssmhost::TypedSource source(in);
  for (size_t call = 0;; ++call) {
    FUZZ_CHECK(call <= size + 4);
    ssmhost::Reading reading;
    ssmhost::Error error;
    const ssm_status s = source.next(1000, &reading, &error);
    FUZZ_CHECK(s != SSM_ERROR_TIMEOUT);  // a file never makes it wait
    if (s == SSM_ERROR_IO) break;        // "input ended"
    FUZZ_CHECK(reading.device == "typed");
    if (s == SSM_OK) {
      ssm_fuzz::check_reading(reading.value_mm);
    } else {
      FUZZ_CHECK(!error.message.empty());
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const int fd = memfd_create("script", MFD_CLOEXEC);
  FUZZ_CHECK(fd >= 0);
  FUZZ_CHECK(write(fd, data, size) == static_cast<ssize_t>(size));
  FUZZ_CHECK(lseek(fd, 0, SEEK_SET) == 0);
  FILE* file = fdopen(fd, "r");
  FUZZ_CHECK(file != nullptr);
  read_all(file, size);
  std::fclose(file);

  if (size > 0) {
    FILE* memory = fmemopen(const_cast<uint8_t*>(data), size, "r");
    FUZZ_CHECK(memory != nullptr);
    read_all(memory, size);
    std::fclose(memory);
  }
  return 0;
}
