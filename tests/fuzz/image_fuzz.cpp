// libFuzzer target: the image readers (ssm::parse_inrimage on the bytes; ssm::read_metaimage on a
// scratch file, as it takes a path). The first input byte picks the reader. What either accepts
// must be a 2-D or 3-D image whose value count is pixels x channels, every size and spacing
// positive and every value finite; what it refuses must say why.
#include <cmath>
#include <string>
#include <string_view>

#include "core/diagnostics.h"
#include "fuzz_support.h"
#include "image/image.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const bool inrimage = (data[0] & 1) == 0;
  ++data;
  --size;
  ssm::Image image;
  ssm::Diagnostics diag;
  ssm::Status status;
  if (inrimage) {
    status = ssm::parse_inrimage(std::string_view(reinterpret_cast<const char*>(data), size),
                                 "input.inr", &image, diag);
  } else {
    const std::string path = ssm_fuzz::write_scratch_file("input.mha", data, size);
    status = ssm::read_metaimage(path.c_str(), &image, diag);
  }
  if (status != ssm::Status::kOk) {
    FUZZ_CHECK(diag.message()[0] != '\0');
    FUZZ_CHECK(image.values.empty());
    return 0;
  }
  FUZZ_CHECK(image.dimension == 2 || image.dimension == 3);
  FUZZ_CHECK(image.channels >= 1);
  for (int a = 0; a < 3; ++a) {
    FUZZ_CHECK(image.size[a] >= 1);
    FUZZ_CHECK(std::isfinite(image.spacing[a]) && image.spacing[a] > 0);
  }
  if (image.dimension == 2) FUZZ_CHECK(image.size[2] == 1);
  FUZZ_CHECK(image.values.size() == image.pixel_count() * static_cast<size_t>(image.channels));
  for (float v : image.values) FUZZ_CHECK(std::isfinite(v));
  return 0;
}
