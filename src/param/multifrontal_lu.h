#pragma once
// Sparse direct solve of large square systems with two right-hand sides through MUMPS (its
// sequential build, Debian libmumps-seq): a multifrontal LU with an approximate-minimum-fill
// ordering whose dense frontal matrices run on the BLAS (OpenBLAS, scripts/setup).
//
// Why a second solver next to Eigen's SparseLU: on the 98k-unknown disc of bench/param_bench.cpp
// Eigen's supernodal LU factors in 1.0-1.6 s on this machine and MUMPS in about 0.6 s
// (param/solver/*). Eigen stays the solver of small systems: there it is as fast, and its
// results are the same bits on every x86-64 machine, where OpenBLAS picks its kernels by CPU at
// run time (the default model's rebuild is checked bit for bit). UMFPACK, also tried, factored
// in 1.0-1.3 s on OpenBLAS and is GPL-2+; MUMPS is CeCILL-C (LGPL-compatible).

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "core/diagnostics.h"

namespace ssm::param {

struct MultifrontalTimes {
  double factor_seconds = 0;  // ordering, symbolic analysis and numeric factorization
  double solve_seconds = 0;   // both right-hand sides
};

// Solves matrix * x = rhs (square, column-major, compressed). Calls are serialised by a lock
// (one MUMPS instance at a time). Errors: kNullArgument, kInvalidArgument (not square, sizes
// differ, not compressed, more unknowns than MUMPS's 32-bit indices hold), kNotConverged (MUMPS
// reports an error: the message carries its INFOG(1) and INFOG(2), e.g. -10 = numerically
// singular).
[[nodiscard]] Status solve_multifrontal(const Eigen::SparseMatrix<double>& matrix,
                                        const Eigen::Matrix<double, Eigen::Dynamic, 2>& rhs,
                                        Eigen::Matrix<double, Eigen::Dynamic, 2>* x,
                                        MultifrontalTimes* times, Diagnostics& diag);

}  // namespace ssm::param
