// Parameterization of disc patches onto a common base domain (thesis Sec. 2.6.2, eq. 2.9-2.10):
// the boundary loop of a triangulated topological disc is fixed on a convex domain (a polygon whose
// corners sit on the unit circle, or the unit circle itself), and every interior vertex becomes a
// convex combination of its neighbours with Floater's mean-value weights. The map is bijective when
// the domain is convex (Floater 2003); check_orientation() verifies it on the result.
//
// Modelling code: the heap is used at set-up; no exceptions; failures return a Status with a
// Diagnostics message naming what was wrong.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCore>

#include "core/diagnostics.h"
#include "core/status.h"

namespace ssm::param {

// A triangulated topological disc. Vertices are 0..positions.size()/3-1; every vertex must be used
// by a face. Faces are consistently oriented; "front" is the side from which they run ccw.
struct DiscPatch {
  std::span<const double> positions;    // 3 per vertex
  std::span<const uint32_t> triangles;  // 3 per face
};

// The single boundary loop (first vertex not repeated), in the order that runs counter-clockwise
// when the faces are seen from their front, i.e. the direction of the faces' own boundary edges:
// a ccw convex target polygon then keeps every parameter triangle positively oriented.
// Checks that the patch is a disc: indices in range, no repeated index in a face, every vertex
// used, each directed edge used once (consistent orientation, edge-manifold), every vertex a single
// fan (manifold; a boundary vertex has exactly one boundary edge out and one in), connected,
// exactly one boundary loop, Euler characteristic V - E + F = 1. kInvalidArgument (sizes, indices)
// or kMalformed (topology) naming the face, edge, vertex or count that is wrong.
Status boundary_loop(const DiscPatch& patch, std::vector<uint32_t>* loop, Diagnostics& diag);

enum class BaseDomain { kPolygon, kCircle };

// Places the boundary loop on the base domain.
//  corners: indices into `loop` of the cell's corners, strictly increasing (loop[corners[0]] is
//           the first corner);
//  corner_fraction[k]: position of corner k on the domain boundary as a fraction of its perimeter
//           parameter, strictly increasing in [0, 1), corner_fraction[0] == 0. Corner k goes to the
//           unit-circle point at angle 2 pi corner_fraction[k].
//  kPolygon: the loop between two consecutive corners lies on the straight chord between them,
//           spaced by this mesh's own 3D arc length along that stretch (needs >= 3 corners);
//  kCircle:  the same, on the circle arc between the corners (any number of corners).
//  Floater's theorem needs a convex domain; with kPolygon a face whose three vertices lie on one
//  side of the polygon is flat in uv (check_orientation reports it), so cut patches should not
//  have such faces at their corners.
//  No corners: the whole loop on the unit circle by arc length, loop[0] at angle 0 (kCircle only
//           in effect; kPolygon with no corners is treated as the circle).
// A stretch of zero 3D length (coincident vertices) is spaced uniformly instead.
// boundary_uv: 2 per loop entry, in loop order.
Status place_boundary(const DiscPatch& patch, std::span<const uint32_t> loop,
                      std::span<const uint32_t> corners, std::span<const double> corner_fraction,
                      BaseDomain domain, std::vector<double>* boundary_uv, Diagnostics& diag);

// Interior systems of at least this many unknowns are solved with MUMPS, smaller ones with
// Eigen's SparseLU (param/multifrontal_lu.h says why). Every patch of the default model is below.
inline constexpr size_t kMultifrontalMinUnknowns = 20000;

// Timings and numbers of one parameterization.
struct ParameterizeReport {
  double assemble_seconds = 0;  // weights + sparse matrix
  const char* solver = "";      // which sparse LU solved the interior block (static text)
  double factor_seconds = 0;    // its ordering, analysis and factorization
  double solve_seconds = 0;     // both coordinates
  double residual = 0;          // max |A u - b| / max |b| over both coordinates
  size_t interior = 0;          // unknowns
  size_t clamped_angles = 0;    // face corners whose tan(a/2) was clamped (angle ~0 or ~pi)
  size_t clamped_edges = 0;  // face corners at an edge shorter than the floor (coincident vertices)
};

// Convex-combination map with Floater's mean-value weights
//   w_ij = (tan(a/2) + tan(b/2)) / |p_i - p_j|,
// a, b the angles at p_i of the two faces beside edge ij (one at a boundary edge), the boundary
// fixed to boundary_uv (2 per loop entry, as from place_boundary), and the interior solved with
// a sparse direct LU of the interior block only (boundary columns moved to the right-hand side).
// Degenerate geometry never gives NaN: tan(a/2) is clamped to [1e-8, 1e8] (angles ~0 or ~pi) and
// edge lengths are raised to 1e-9 x the mean edge length; both are counted in the report.
// `loop` must be the patch's boundary loop (boundary_loop()); uv: 2 per vertex, boundary copied.
// Errors: kInvalidArgument (sizes, loop not the boundary), kNonFinite (NaN/inf positions or
// boundary uv), kNotConverged (factorisation failed or the residual is above 1e-8).
Status parameterize_mean_value(const DiscPatch& patch, std::span<const uint32_t> loop,
                               std::span<const double> boundary_uv, std::vector<double>* uv,
                               ParameterizeReport* report, Diagnostics& diag);

// The linear system behind parameterize_mean_value, exposed so that solvers can be compared on
// exactly the same matrix (bench/param_bench.cpp): rows are the interior vertices (eq. 2.9 with the
// weights normalised to lambda_ij, so the diagonal is 1), columns the interior vertices, the
// boundary's contribution moved to rhs (2 columns, u and v).
struct MeanValueSystem {
  Eigen::SparseMatrix<double> matrix;  // interior x interior, column-major
  Eigen::Matrix<double, Eigen::Dynamic, 2> rhs;
  std::vector<uint32_t> interior_vertex;  // row -> patch vertex
  size_t clamped_angles = 0;
  size_t clamped_edges = 0;
};
// Validates like parameterize_mean_value and assembles; same errors.
Status assemble_mean_value_system(const DiscPatch& patch, std::span<const uint32_t> loop,
                                  std::span<const double> boundary_uv, MeanValueSystem* system,
                                  Diagnostics& diag);

// Fill-reducing ordering for Eigen::SparseLU on a structurally symmetric matrix: Eigen's AMD on
// the pattern of A + A^T, handed over in the convention SparseLU expects for its column
// permutation (Eigen's AMDOrdering returns the inverse, made for the Cholesky solvers; given to
// SparseLU as it is, it orders no better than random and the factor takes minutes at 100k).
struct SymmetricAmdOrdering {
  template <typename MatrixType>
  void operator()(const MatrixType& matrix,
                  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int>& perm) {
    Eigen::AMDOrdering<int>()(matrix, perm);
    perm = perm.inverse().eval();
  }
};

// Signed areas of all parameter triangles (ccw positive): count of non-positive ones and the
// minimum signed area (a test helper and a report). The patch's indices are assumed valid
// (boundary_loop checked them); a uv of the wrong size counts every face as flipped.
struct OrientationCheck {
  size_t flipped = 0;
  double min_signed_area = 0;
};
OrientationCheck check_orientation(const DiscPatch& patch, std::span<const double> uv);

// Per-patch distortion of the map uv -> 3D, per face f:
//  area distortion  d_f = log( (A3_f / sum A3) / (Auv_f / sum Auv) ): 0 = the face keeps its share
//                   of the area; reported as mean and max of |d_f| and percentiles of |d_f|;
//  angle distortion c_f = sigma1 / sigma2 >= 1 of the face's Jacobian (uv -> 3D, in the face's own
//                   2D frame): 1 = conformal (similar triangles); reported as mean and max.
// Faces with zero area in 3D or in uv (or non-positive uv area) are counted in `degenerate` and
// left out of every statistic. Means are unweighted over faces. A uv of the wrong size counts
// every face as degenerate.
struct Distortion {
  size_t faces = 0;       // faces measured (not degenerate)
  size_t degenerate = 0;  // faces left out
  double area_log_mean_abs = 0;
  double area_log_max_abs = 0;
  double area_log_p50 = 0;  // percentiles of |d_f|
  double area_log_p90 = 0;
  double area_log_p99 = 0;
  double conformal_mean = 0;
  double conformal_max = 0;
};
Distortion measure_distortion(const DiscPatch& patch, std::span<const double> uv);

// Point location in the parameter domain: which triangle contains a uv point and its barycentric
// weights. A uniform grid over the uv triangles' bounding boxes (about one triangle per cell).
// Points inside a triangle (barycentric >= 0) are found exactly; points on the boundary or a hair
// outside (within 1e-9 x max(1, domain size)) snap to the nearest triangle with clamped weights;
// farther points are not found. locate() allocates nothing and is safe to call concurrently.
class UvLocator {
 public:
  // uv: 2 per vertex; triangles: 3 per face with indices < uv.size()/2. Copies what it needs.
  Status build(std::span<const double> uv, std::span<const uint32_t> triangles, Diagnostics& diag);
  // true and face + weights (summing to 1; u,v = sum bary[k] uv[corner k]) when found.
  bool locate(double u, double v, uint32_t* face, double bary[3]) const;

  size_t face_count() const { return triangles_.size() / 3; }

 private:
  std::vector<double> uv_;
  std::vector<uint32_t> triangles_;
  std::vector<uint32_t> cell_start_;  // CSR: faces overlapping each cell
  std::vector<uint32_t> cell_faces_;
  double low_[2] = {0, 0};
  double cell_size_[2] = {1, 1};
  uint32_t cells_[2] = {0, 0};
  double tolerance_ = 0;
};

}  // namespace ssm::param
