// libFuzzer target: the image readers (ssm::parse_inrimage, ssm::parse_nifti and ssm::parse_nrrd
// on the bytes; ssm::read_metaimage on a scratch file, as it takes a path). The first input
// byte's two low bits pick the reader: 0 Inrimage, 1 MetaImage, 2 NIfTI-1, 3 NRRD. What one accepts
// must be a 2-D or 3-D image whose value count is pixels x channels, every size and spacing
// positive and every value finite; what it refuses must say why.
#include <cmath>
#include <string>
#include <string_view>

#include "core/diagnostics.h"
#include "fuzz_support.h"
#include "image/image.h"
#include "image/volume_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const int reader = data[0] & 3;
  ++data;
  --size;
  ssm::Image image;
  ssm::Diagnostics diag;
  ssm::Status status;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  if (reader == 0) {
    status = ssm::parse_inrimage(bytes, "input.inr", &image, diag);
  } else if (reader == 2) {
    status = ssm::parse_nifti(bytes, "input.nii", &image, diag);
  } else if (reader == 3) {
    status = ssm::parse_nrrd(bytes, "input.nrrd", "", &image, diag);  // no detached files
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
