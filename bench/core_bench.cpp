// core/crc32c/<impl>: the checksum over model payloads and scanner frames. The bytewise table
// loop is the baseline; "ssm" is what the library calls (SSE4.2 when present, else slicing-by-8).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <random>
#include <vector>

#include "core/crc32c.h"

namespace {

std::vector<unsigned char> random_payload(size_t bytes) {
  std::mt19937_64 rng(1);
  std::vector<unsigned char> data(bytes);
  for (auto& b : data) {
    b = static_cast<unsigned char>(rng());
  }
  return data;
}

template <uint32_t (*Crc)(const void*, size_t, uint32_t)>
void run_crc(benchmark::State& state) {
  const auto data = random_payload(static_cast<size_t>(state.range(0)));
  uint32_t crc = 0;
  for (auto _ : state) {
    crc = Crc(data.data(), data.size(), crc);
    benchmark::DoNotOptimize(crc);
  }
  state.SetItemsProcessed(state.iterations());
  state.SetBytesProcessed(state.iterations() * state.range(0));
}

// A 1 MiB payload is the size of a small model; 4 KiB that of a scanner frame.
BENCHMARK(run_crc<ssm::crc32c>)->Name("core/crc32c/ssm")->Arg(4096)->Arg(1 << 20);
BENCHMARK(run_crc<ssm::crc32c_portable>)->Name("core/crc32c/slicing8")->Arg(4096)->Arg(1 << 20);
BENCHMARK(run_crc<ssm::crc32c_bytewise>)->Name("core/crc32c/bytewise")->Arg(4096)->Arg(1 << 20);

}  // namespace
