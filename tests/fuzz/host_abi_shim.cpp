// The one C ABI function the firmware-host parsers call (ssm_crc32c, for scanner frames), for the
// fuzz targets: they are linked from sources, without libssm.so, and this does what
// abi/abi_status.cpp does for it.
#include <ssm/ssm.h>

#include "core/crc32c.h"

extern "C" ssm_status ssm_crc32c(const void* data, size_t size, uint32_t crc, uint32_t* out_crc) {
  if (out_crc == nullptr || (data == nullptr && size != 0)) return SSM_ERROR_NULL_ARGUMENT;
  *out_crc = size == 0 ? crc : ssm::crc32c(data, size, crc);
  return SSM_OK;
}
