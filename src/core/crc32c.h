// CRC-32C (Castagnoli, polynomial 0x1EDC6F41 reflected = 0x82F63B78), the checksum of model
// payloads and scanner frames. Uses the SSE4.2 crc32 instruction when the CPU has it, otherwise
// slicing-by-8 tables; both give identical results (tested).
#pragma once

#include <cstddef>
#include <cstdint>

namespace ssm {

// CRC of `size` bytes. To checksum in pieces, pass the previous result as `crc`:
// crc32c(b, nb, crc32c(a, na)) == crc32c(a followed by b).
uint32_t crc32c(const void* data, size_t size, uint32_t crc = 0);

// The two implementations, exposed for tests and benchmarks.
uint32_t crc32c_portable(const void* data, size_t size, uint32_t crc = 0);
uint32_t crc32c_bytewise(const void* data, size_t size, uint32_t crc = 0);
uint32_t crc32c_hardware(const void* data, size_t size, uint32_t crc = 0);  // needs SSE4.2
bool crc32c_hardware_available();

}  // namespace ssm
