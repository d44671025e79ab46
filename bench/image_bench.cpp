// image/diffusion/<impl>: one pass of Table 5.1 step 1's nonlinear diffusion (t 30, dt 5,
// lambda 10, sigma 3 mm; 6 AOS steps) of a simulated liver-like CT block with the liver
// spacing (0.617 x 0.617 x 1.333 mm), beside its baseline "gaussian", one Gaussian smoothing of
// the same sigma (the pre-smoothing each AOS step does once). Voxels per second are reported,
// so the rows scale to the real 438 x 353 x 165 volume.
#include <benchmark/benchmark.h>

#include <random>

#include "image/diffusion.h"

namespace {

ssm::Image block(size_t n) {
  ssm::Image image;
  image.dimension = 3;
  image.size[0] = image.size[1] = n;
  image.size[2] = n / 2;
  image.spacing[0] = image.spacing[1] = 0.617;
  image.spacing[2] = 1.333;
  image.values.resize(image.pixel_count());
  std::mt19937 rng(1);
  std::normal_distribution<float> noise(0, 15);
  for (size_t i = 0; i < image.values.size(); ++i) {
    const size_t x = i % n;
    image.values[i] = (x < n / 2 ? 110.0f : 40.0f) + noise(rng);  // liver | soft tissue
  }
  return image;
}

void diffusion_aos(benchmark::State& state) {
  const ssm::Image input = block(static_cast<size_t>(state.range(0)));
  ssm::ThreadPool pool;
  ssm::Diagnostics diag;
  if (pool.start(static_cast<unsigned>(state.range(1)), diag) != ssm::Status::kOk) {
    state.SkipWithError(diag.message());
    return;
  }
  for (auto _ : state) {
    ssm::Image image = input;
    if (ssm::diffuse(&image, ssm::table51_pass(1), diag, &pool) != ssm::Status::kOk) {
      state.SkipWithError(diag.message());
      return;
    }
    benchmark::DoNotOptimize(image.values.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(input.values.size()));
}

void diffusion_gaussian(benchmark::State& state) {
  const ssm::Image input = block(static_cast<size_t>(state.range(0)));
  ssm::ThreadPool pool;
  ssm::Diagnostics diag;
  if (pool.start(static_cast<unsigned>(state.range(1)), diag) != ssm::Status::kOk) {
    state.SkipWithError(diag.message());
    return;
  }
  for (auto _ : state) {
    ssm::Image image = input;
    if (ssm::gaussian_smooth(&image, 3.0, diag, &pool) != ssm::Status::kOk) {
      state.SkipWithError(diag.message());
      return;
    }
    benchmark::DoNotOptimize(image.values.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(input.values.size()));
}

// 128 x 128 x 64 voxels (1 M), on 1 and 2 threads; wall time (the pool's workers are not in
// the calling thread's CPU time).
BENCHMARK(diffusion_aos)
    ->Name("image/diffusion/aos")
    ->Args({128, 1})
    ->Args({128, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(diffusion_gaussian)
    ->Name("image/diffusion/gaussian")
    ->Args({128, 1})
    ->Args({128, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
