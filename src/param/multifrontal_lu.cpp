#include "param/multifrontal_lu.h"

#include <dmumps_c.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <limits>
#include <mutex>
#include <vector>

namespace ssm::param {
namespace {

constexpr MUMPS_INT kJobInit = -1, kJobEnd = -2, kJobAnalyseFactor = 4, kJobSolve = 3;
constexpr MUMPS_INT kUseCommWorld = -987654;  // the sequential build's dummy communicator
constexpr MUMPS_INT kOrderingAmf = 2;         // ICNTL(7): approximate minimum fill

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// One MUMPS instance: initialised on construction, its memory freed on destruction.
class Instance {
 public:
  Instance() {
    std::memset(&id_, 0, sizeof id_);
    id_.comm_fortran = kUseCommWorld;
    id_.par = 1;  // the host takes part in the work
    id_.sym = 0;  // unsymmetric
    id_.job = kJobInit;
    dmumps_c(&id_);
    initialised_ = id_.infog[0] >= 0;
    // ICNTL(1-4): no error, diagnostic or statistics output; errors come back in INFOG.
    icntl(1) = -1;
    icntl(2) = -1;
    icntl(3) = -1;
    icntl(4) = 0;
    icntl(7) = kOrderingAmf;
  }
  ~Instance() {
    if (!initialised_) return;
    id_.job = kJobEnd;
    dmumps_c(&id_);
  }
  Instance(const Instance&) = delete;
  Instance& operator=(const Instance&) = delete;

  bool initialised() const { return initialised_; }
  MUMPS_INT& icntl(int k) { return id_.icntl[k - 1]; }  // 1-based, as the MUMPS manual
  DMUMPS_STRUC_C& id() { return id_; }
  // Runs `job`; true when MUMPS reports no error (INFOG(1) >= 0).
  bool run(MUMPS_INT job) {
    id_.job = job;
    dmumps_c(&id_);
    return id_.infog[0] >= 0;
  }

 private:
  DMUMPS_STRUC_C id_;
  bool initialised_ = false;
};

std::mutex& mumps_lock() {
  static std::mutex lock;
  return lock;
}

}  // namespace

Status solve_multifrontal(const Eigen::SparseMatrix<double>& matrix,
                          const Eigen::Matrix<double, Eigen::Dynamic, 2>& rhs,
                          Eigen::Matrix<double, Eigen::Dynamic, 2>* x, MultifrontalTimes* times,
                          Diagnostics& diag) {
  if (x == nullptr) return diag.fail(Status::kNullArgument, "multifrontal LU: x is null");
  const Eigen::Index n = matrix.rows();
  if (matrix.cols() != n || rhs.rows() != n) {
    return diag.fail(
        Status::kInvalidArgument,
        "multifrontal LU: the matrix is %td x %td and the right-hand side has %td rows",
        static_cast<ptrdiff_t>(n), static_cast<ptrdiff_t>(matrix.cols()),
        static_cast<ptrdiff_t>(rhs.rows()));
  }
  if (!matrix.isCompressed()) {
    return diag.fail(Status::kInvalidArgument,
                     "multifrontal LU: the matrix is not in compressed form");
  }
  if (n >= std::numeric_limits<MUMPS_INT>::max()) {
    return diag.fail(Status::kInvalidArgument,
                     "multifrontal LU: %td unknowns do not fit MUMPS's 32-bit indices",
                     static_cast<ptrdiff_t>(n));
  }
  MultifrontalTimes local;
  MultifrontalTimes& out = times != nullptr ? *times : local;
  const auto start = std::chrono::steady_clock::now();

  // Coordinate form, 1-based, as MUMPS takes it.
  const auto nonzeros = static_cast<size_t>(matrix.nonZeros());
  std::vector<MUMPS_INT> rows(nonzeros), columns(nonzeros);
  std::vector<double> values(matrix.valuePtr(), matrix.valuePtr() + nonzeros);
  for (Eigen::Index column = 0; column < n; ++column) {
    for (Eigen::Index k = matrix.outerIndexPtr()[column]; k < matrix.outerIndexPtr()[column + 1];
         ++k) {
      rows[static_cast<size_t>(k)] = static_cast<MUMPS_INT>(matrix.innerIndexPtr()[k] + 1);
      columns[static_cast<size_t>(k)] = static_cast<MUMPS_INT>(column + 1);
    }
  }
  Eigen::Matrix<double, Eigen::Dynamic, 2> solution = rhs;  // MUMPS overwrites it in place

  const std::lock_guard<std::mutex> guard(mumps_lock());
  Instance mumps;
  if (!mumps.initialised()) {
    return diag.fail(Status::kNotConverged,
                     "multifrontal LU: MUMPS did not initialise (INFOG(1) = %d)",
                     mumps.id().infog[0]);
  }
  DMUMPS_STRUC_C& id = mumps.id();
  id.n = static_cast<MUMPS_INT>(n);
  id.nnz = static_cast<int64_t>(nonzeros);
  id.irn = rows.data();
  id.jcn = columns.data();
  id.a = values.data();
  // The factor's workspace is estimated in the analysis; when the estimate falls short
  // (INFOG(1) = -8 or -9), retry with twice the relaxation (ICNTL(14), percent, default 20).
  bool factored = mumps.run(kJobAnalyseFactor);
  for (int retry = 0; retry < 3 && !factored && (id.infog[0] == -8 || id.infog[0] == -9); ++retry) {
    mumps.icntl(14) = 2 * std::max<MUMPS_INT>(mumps.icntl(14), 20);
    factored = mumps.run(kJobAnalyseFactor);
  }
  out.factor_seconds = seconds_since(start);
  if (!factored) {
    return diag.fail(Status::kNotConverged,
                     "multifrontal LU: MUMPS could not factor the %td x %td matrix (INFOG(1) = %d, "
                     "INFOG(2) = %d; -10: numerically singular)",
                     static_cast<ptrdiff_t>(n), static_cast<ptrdiff_t>(n), id.infog[0],
                     id.infog[1]);
  }
  const auto solve_start = std::chrono::steady_clock::now();
  id.rhs = solution.data();
  id.nrhs = 2;
  id.lrhs = static_cast<MUMPS_INT>(n);
  if (!mumps.run(kJobSolve)) {
    return diag.fail(Status::kNotConverged,
                     "multifrontal LU: the MUMPS solve failed (INFOG(1) = %d, INFOG(2) = %d)",
                     id.infog[0], id.infog[1]);
  }
  out.solve_seconds = seconds_since(solve_start);
  *x = std::move(solution);
  return Status::kOk;
}

}  // namespace ssm::param
