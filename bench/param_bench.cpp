// param/mean_value/<impl>: the mean-value parameterization of a ~100k-vertex disc (a bumpy cap of
// an icosphere of level 7, z > -0.2), ours (ssm: parameterize_mean_value = disc and loop checks +
// assembly of the interior system + sparse LU, here MUMPS's as the system is large, + residual)
// side by side with CGAL 5.5's Mean_value_coordinates_parameterizer_3 (cgal: its
// default BiCGSTAB + ILUT solver over all vertices), both with the same fixed boundary uv (the loop
// on the unit circle by arc length, handed to CGAL through a border parameterizer that copies it).
// The first run of each compares the two parameter coordinates (max abs difference, printed once
// and reported as the counter max_abs_diff; the benchmark fails above 1e-6).
// param/solver/<impl>: factor + solve of the same interior system with the direct solvers
// considered (Eigen SparseLU with COLAMD, the A^T A ordering, and with AMD on A + A^T, which the
// library uses for small systems; MUMPS's multifrontal LU with AMF, used for large ones), to
// back the choice.
#include <benchmark/benchmark.h>

// CGAL's parameterizers pick their default solver only with CGAL_EIGEN3_ENABLED; it is spelled
// out below anyway (BiCGSTAB + ILUT, CGAL 5.5's documented default).
#ifndef CGAL_EIGEN3_ENABLED
#define CGAL_EIGEN3_ENABLED
#endif
#include <CGAL/Eigen_solver_traits.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_parameterization/Mean_value_coordinates_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/parameterize.h>

#include <Eigen/SparseLU>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "param/param_test_support.h"
#include "param/multifrontal_lu.h"
#include "param/parameterization.h"

namespace {

namespace SMP = CGAL::Surface_mesh_parameterization;
using Kernel = CGAL::Simple_cartesian<double>;
using CgalMesh = CGAL::Surface_mesh<Kernel::Point_3>;
using CgalVertex = CgalMesh::Vertex_index;
using CgalHalfedge = CgalMesh::Halfedge_index;

struct Disc {
  ssm::test::Patch patch;
  std::vector<uint32_t> loop;
  std::vector<double> boundary_uv;
  CgalMesh cgal;
  CgalHalfedge border;
  std::vector<double> ssm_uv;  // from the first ssm run, for the comparison
};

// A bumpy cap: icosphere level 7 cut at z > -0.2 (~98k vertices), radius modulated by bumps.
Disc& disc() {
  static Disc* d = [] {
    auto* out = new Disc;
    out->patch = ssm::test::sphere_cap(7, -0.2);
    for (size_t v = 0; v < out->patch.vertex_count(); ++v) {
      double* p = &out->patch.positions[3 * v];
      const double scale =
          1.0 + 0.08 * std::sin(6 * p[0]) * std::sin(5 * p[1]) * std::cos(4 * p[2]);
      for (int k = 0; k < 3; ++k) p[k] *= scale;
    }
    ssm::Diagnostics diag;
    if (ssm::param::boundary_loop(out->patch.view(), &out->loop, diag) != ssm::Status::kOk ||
        ssm::param::place_boundary(out->patch.view(), out->loop, {}, {},
                                   ssm::param::BaseDomain::kCircle, &out->boundary_uv,
                                   diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "param bench: %s\n", diag.message());
      std::exit(1);
    }
    for (size_t v = 0; v < out->patch.vertex_count(); ++v) {
      const double* p = &out->patch.positions[3 * v];
      out->cgal.add_vertex(Kernel::Point_3(p[0], p[1], p[2]));
    }
    for (size_t f = 0; f < out->patch.triangles.size(); f += 3) {
      const uint32_t* t = &out->patch.triangles[f];
      out->cgal.add_face(CgalVertex(t[0]), CgalVertex(t[1]), CgalVertex(t[2]));
    }
    // The border halfedge from loop[0] to loop[1] (CGAL's border halfedges have no face).
    for (CgalHalfedge h : out->cgal.halfedges()) {
      if (out->cgal.is_border(h) && out->cgal.source(h).idx() == out->loop[1] &&
          out->cgal.target(h).idx() == out->loop[0]) {
        out->border = h;
      }
    }
    std::fprintf(stderr, "param bench disc: %zu vertices, %zu faces, %zu on the boundary\n",
                 out->patch.vertex_count(), out->patch.triangles.size() / 3, out->loop.size());
    return out;
  }();
  return *d;
}

// Hands CGAL the same boundary uv as ours, by vertex index.
class GivenBorder {
 public:
  explicit GivenBorder(const Disc* disc = nullptr) : disc_(disc) {}
  template <typename VertexUVmap, typename VertexIndexMap, typename VertexParameterizedMap>
  SMP::Error_code parameterize(const CgalMesh& mesh, CgalHalfedge bhd, VertexUVmap uvmap,
                               VertexIndexMap, VertexParameterizedMap vpmap) {
    std::vector<double> by_vertex(2 * mesh.number_of_vertices(), 0.0);
    for (size_t i = 0; i < disc_->loop.size(); ++i) {
      by_vertex[2 * size_t{disc_->loop[i]}] = disc_->boundary_uv[2 * i];
      by_vertex[2 * size_t{disc_->loop[i]} + 1] = disc_->boundary_uv[2 * i + 1];
    }
    for (CgalHalfedge h : CGAL::halfedges_around_face(bhd, mesh)) {
      const CgalVertex v = mesh.source(h);
      put(uvmap, v, Kernel::Point_2(by_vertex[2 * v.idx()], by_vertex[2 * v.idx() + 1]));
      put(vpmap, v, true);
    }
    return SMP::OK;
  }
  bool is_border_convex() const { return true; }

 private:
  const Disc* disc_;
};

void BM_MeanValueSsm(benchmark::State& state) {
  Disc& d = disc();
  ssm::param::ParameterizeReport report;
  for (auto _ : state) {
    ssm::Diagnostics diag;
    std::vector<double> uv;
    // parameterize_mean_value checks the patch is a disc and the loop its boundary itself.
    if (ssm::param::parameterize_mean_value(d.patch.view(), d.loop, d.boundary_uv, &uv, &report,
                                            diag) != ssm::Status::kOk) {
      state.SkipWithError(diag.message());
      return;
    }
    benchmark::DoNotOptimize(uv.data());
    if (d.ssm_uv.empty()) d.ssm_uv = uv;
  }
  state.counters["assemble_s"] = report.assemble_seconds;
  state.counters["factor_s"] = report.factor_seconds;
  state.counters["solve_s"] = report.solve_seconds;
  state.counters["residual"] = report.residual;
  state.counters["unknowns"] = static_cast<double>(report.interior);
  state.SetItemsProcessed(state.iterations());
}

void BM_MeanValueCgal(benchmark::State& state) {
  Disc& d = disc();
  using DefaultSolver = CGAL::Eigen_solver_traits<
      Eigen::BiCGSTAB<CGAL::Eigen_sparse_matrix<double>::EigenType, Eigen::IncompleteLUT<double>>>;
  using Parameterizer =
      SMP::Mean_value_coordinates_parameterizer_3<CgalMesh, GivenBorder, DefaultSolver>;
  double max_diff = -1;
  for (auto _ : state) {
    auto uvmap = d.cgal.add_property_map<CgalVertex, Kernel::Point_2>("v:uv_bench").first;
    const SMP::Error_code error =
        SMP::parameterize(d.cgal, Parameterizer(GivenBorder(&d)), d.border, uvmap);
    if (error != SMP::OK) {
      state.SkipWithError(SMP::get_error_message(error));
      return;
    }
    if (max_diff < 0 && !d.ssm_uv.empty()) {
      state.PauseTiming();
      max_diff = 0;
      for (CgalVertex v : d.cgal.vertices()) {
        max_diff = std::max(max_diff, std::abs(uvmap[v].x() - d.ssm_uv[2 * v.idx()]));
        max_diff = std::max(max_diff, std::abs(uvmap[v].y() - d.ssm_uv[2 * v.idx() + 1]));
      }
      std::fprintf(stderr, "param/mean_value: max |uv_ssm - uv_cgal| = %.3g over %zu vertices\n",
                   max_diff, d.patch.vertex_count());
      state.ResumeTiming();
    }
    d.cgal.remove_property_map(uvmap);
  }
  if (max_diff < 0) {
    state.SkipWithError("run param/mean_value/ssm first (same filter) for the comparison");
    return;
  }
  state.counters["max_abs_diff"] = max_diff;
  if (max_diff > 1e-6)
    state.SkipWithError("CGAL and ssm parameter coordinates differ by more than 1e-6");
  state.SetItemsProcessed(state.iterations());
}

// The disc's interior system, assembled once for the solver rows (nullptr after an error).
const ssm::param::MeanValueSystem* interior_system(benchmark::State& state) {
  static ssm::param::MeanValueSystem system;
  static std::string error = [] {
    Disc& d = disc();
    ssm::Diagnostics diag;
    return ssm::param::assemble_mean_value_system(d.patch.view(), d.loop, d.boundary_uv, &system,
                                                  diag) == ssm::Status::kOk
               ? std::string()
               : std::string(diag.message());
  }();
  if (!error.empty()) {
    state.SkipWithError(error.c_str());
    return nullptr;
  }
  return &system;
}

template <typename Solver>
void BM_Solver(benchmark::State& state) {
  const ssm::param::MeanValueSystem* assembled = interior_system(state);
  if (assembled == nullptr) return;
  const ssm::param::MeanValueSystem& system = *assembled;
  double residual = 0;
  for (auto _ : state) {
    Solver solver;
    solver.compute(system.matrix);
    const Eigen::Matrix<double, Eigen::Dynamic, 2> x = solver.solve(system.rhs);
    residual = (system.matrix * x - system.rhs).cwiseAbs().maxCoeff();
  }
  state.counters["residual"] = residual;
  state.SetItemsProcessed(state.iterations());
}

void BM_SolverMumps(benchmark::State& state) {
  const ssm::param::MeanValueSystem* assembled = interior_system(state);
  if (assembled == nullptr) return;
  const ssm::param::MeanValueSystem& system = *assembled;
  double residual = 0;
  for (auto _ : state) {
    Eigen::Matrix<double, Eigen::Dynamic, 2> x;
    ssm::Diagnostics diag;
    if (ssm::param::solve_multifrontal(system.matrix, system.rhs, &x, nullptr, diag) !=
        ssm::Status::kOk) {
      state.SkipWithError(diag.message());
      return;
    }
    residual = (system.matrix * x - system.rhs).cwiseAbs().maxCoeff();
  }
  state.counters["residual"] = residual;
  state.SetItemsProcessed(state.iterations());
}

using SparseLuColamd = Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>>;
using SparseLuAmd = Eigen::SparseLU<Eigen::SparseMatrix<double>, ssm::param::SymmetricAmdOrdering>;

}  // namespace

BENCHMARK(BM_MeanValueSsm)
    ->Name("param/mean_value/ssm")
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);
BENCHMARK(BM_MeanValueCgal)
    ->Name("param/mean_value/cgal")
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);
BENCHMARK(BM_Solver<SparseLuColamd>)
    ->Name("param/solver/sparselu_colamd")
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Solver<SparseLuAmd>)->Name("param/solver/sparselu_amd")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SolverMumps)->Name("param/solver/mumps_amf")->Unit(benchmark::kMillisecond);
