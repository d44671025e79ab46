#include "correspond/correspond_population.h"

#include <chrono>

#include "core/thread_pool.h"

namespace ssm::correspond {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// One job per mesh; each keeps its own status and message so that a failure names its mesh.
struct Jobs {
  std::span<const TriangleMesh* const> meshes;
  std::span<const std::vector<geodesic::SurfacePoint>> landmarks;
  const CellComplex* complex;
  const PopulationCorrespondenceOptions* options;
  PopulationCorrespondence* out;
  std::vector<Status> status;
  std::vector<Diagnostics> diag;
};

void decompose_range(void* user, size_t begin, size_t end, unsigned /*worker*/) {
  auto* jobs = static_cast<Jobs*>(user);
  for (size_t i = begin; i < end; ++i) {
    jobs->status[i] =
        decompose(*jobs->meshes[i], jobs->landmarks[i], *jobs->complex, jobs->options->decompose,
                  &jobs->out->decompositions[i], jobs->diag[i]);
  }
}

void parameterize_range(void* user, size_t begin, size_t end, unsigned /*worker*/) {
  auto* jobs = static_cast<Jobs*>(user);
  for (size_t i = begin; i < end; ++i) {
    jobs->status[i] = parameterize_mesh(jobs->out->decompositions[i], jobs->out->domains,
                                        &jobs->out->parameterized[i], jobs->diag[i]);
  }
}

void map_range(void* user, size_t begin, size_t end, unsigned /*worker*/) {
  auto* jobs = static_cast<Jobs*>(user);
  for (size_t i = begin; i < end; ++i) {
    jobs->status[i] =
        map_into_target(jobs->out->parameterized[0], jobs->out->parameterized[i],
                        &jobs->out->mapped[i], &jobs->out->resampled[i], jobs->diag[i]);
  }
}

Status first_failure(Jobs& jobs, const char* step, Diagnostics& diag, size_t* failed_mesh) {
  for (size_t i = 0; i < jobs.status.size(); ++i) {
    if (jobs.status[i] != Status::kOk) {
      if (failed_mesh != nullptr) *failed_mesh = i;
      return diag.fail(jobs.status[i], "mesh %zu: %s: %s", i, step, jobs.diag[i].message());
    }
  }
  return Status::kOk;
}

}  // namespace

Status correspond_population(std::span<const TriangleMesh* const> meshes,
                             std::span<const std::vector<geodesic::SurfacePoint>> landmarks,
                             const CellComplex& complex,
                             const PopulationCorrespondenceOptions& options,
                             PopulationCorrespondence* out, Diagnostics& diag,
                             size_t* failed_mesh) {
  const size_t n = meshes.size();
  if (n == 0) return diag.fail(Status::kInvalidArgument, "correspondence: no meshes");
  if (landmarks.size() != n) {
    return diag.fail(Status::kInvalidArgument, "correspondence: %zu meshes but %zu landmark sets",
                     n, landmarks.size());
  }
  if (validate_complex(complex, diag) != Status::kOk) return diag.add_context("correspondence: ");
  ThreadPool pool;
  if (pool.start(options.threads, diag) != Status::kOk) return diag.add_context("correspondence: ");

  Jobs jobs{meshes,
            landmarks,
            &complex,
            &options,
            out,
            std::vector<Status>(n, Status::kOk),
            std::vector<Diagnostics>(n)};
  out->decompositions.clear();
  out->decompositions.resize(n);
  out->parameterized.clear();
  out->parameterized.resize(n);
  out->resampled.assign(n, {});
  out->mapped.assign(n, {});

  auto start = Clock::now();
  pool.parallel_for(n, 1, decompose_range, &jobs);
  out->seconds_decompose = seconds_since(start);
  if (first_failure(jobs, "decomposition", diag, failed_mesh) != Status::kOk) return diag.code();

  std::vector<const Decomposition*> all(n);
  for (size_t i = 0; i < n; ++i) all[i] = &out->decompositions[i];
  if (average_base_domains(all, &out->domains, diag) != Status::kOk) {
    return diag.add_context("correspondence: ");
  }
  start = Clock::now();
  pool.parallel_for(n, 1, parameterize_range, &jobs);
  out->seconds_parameterize = seconds_since(start);
  if (first_failure(jobs, "parameterization", diag, failed_mesh) != Status::kOk) return diag.code();

  start = Clock::now();
  pool.parallel_for(n, 1, map_range, &jobs);
  out->seconds_map = seconds_since(start);
  if (first_failure(jobs, "mapping", diag, failed_mesh) != Status::kOk) return diag.code();
  return Status::kOk;
}

}  // namespace ssm::correspond
