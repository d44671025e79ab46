// The correspondence pipeline on a real anatomical surface: a face scan from Scalismo's test data
// (tests/data/scalismo-faces, an open disc) against a deformed, retessellated copy of
// itself, whose true map is known by construction:
//  - retessellation: every edge gets a new vertex at a random fraction of its length and every
//    face splits in four, so the copy lies exactly on the original surface with other vertices
//    and connectivity;
//  - deformation: a similarity (the map must come back up to discretisation), then a smooth
//    non-linear bend (mean-value maps are not invariant under it; the error is reported).
// Landmarks are placed by geometry: a centre vertex on the face axis and eight boundary points
// extreme along directions evenly spread in the face's principal plane; the complex has eight
// cells (spokes from the centre to the boundary points, boundary edges between them). The scan
// is also refined once and matched against its own copy, to see the error shrink.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "correspond/correspond_population.h"
#include "correspond/correspondence_truth.h"
#include "mesh/mesh_io.h"

namespace ssm::correspond {
namespace {

std::string face_path() {
  return std::string(SSM_SOURCE_DIR) + "/tests/data/scalismo-faces/01.stl";
}

Eigen::Vector3d position(const TriangleMesh& mesh, uint32_t v) {
  return Eigen::Vector3d(mesh.positions[3 * v], mesh.positions[3 * v + 1],
                         mesh.positions[3 * v + 2]);
}

// The boundary loop, oriented with the surface on its left (along the faces' own edges).
std::vector<uint32_t> boundary_loop(const TriangleMesh& mesh) {
  std::map<std::pair<uint32_t, uint32_t>, int> directed;
  for (size_t f = 0; f < mesh.face_count(); ++f) {
    for (int k = 0; k < 3; ++k) {
      directed[{mesh.triangles[3 * f + k], mesh.triangles[3 * f + (k + 1) % 3]}] = 1;
    }
  }
  std::map<uint32_t, uint32_t> next;
  for (const auto& [edge, unused] : directed) {
    if (!directed.count({edge.second, edge.first})) next[edge.first] = edge.second;
  }
  std::vector<uint32_t> loop;
  if (next.empty()) return loop;
  const uint32_t start = next.begin()->first;
  uint32_t v = start;
  do {
    loop.push_back(v);
    v = next[v];
  } while (v != start && loop.size() <= next.size());
  return loop;
}

struct Placed {
  CellComplex complex;
  std::vector<uint32_t> landmark_vertex;  // per complex vertex
};

Placed place_landmarks(const TriangleMesh& mesh, double angle, int side, int spokes) {
  const size_t n = mesh.vertex_count();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (uint32_t v = 0; v < n; ++v) centre += position(mesh, v);
  centre /= static_cast<double>(n);
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (uint32_t v = 0; v < n; ++v) {
    const Eigen::Vector3d d = position(mesh, v) - centre;
    covariance += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
  // The face's two in-plane principal axes, turned by `angle`.
  const Eigen::Vector3d e1 = eigen.eigenvectors().col(2), e2 = eigen.eigenvectors().col(1);
  const Eigen::Vector3d axis1 = std::cos(angle) * e1 + std::sin(angle) * e2;
  const Eigen::Vector3d axis2 = -std::sin(angle) * e1 + std::cos(angle) * e2;
  const std::vector<uint32_t> loop = boundary_loop(mesh);
  Eigen::Vector3d rim = Eigen::Vector3d::Zero();
  for (uint32_t v : loop) rim += position(mesh, v);
  rim /= static_cast<double>(loop.size());
  // The face bulges away from its rim: the normal of the rim's plane points to the nose.
  Eigen::Vector3d out = eigen.eigenvectors().col(0);
  if ((centre - rim).dot(out) < 0) out = -out;
  // The centre landmark: not the nose tip (geodesics from it run down either side of the nose
  // almost equally well, so a retessellation can flip them) but the vertex nearest the face's
  // principal axis at 40 % of the way towards one end (the forehead or the chin).
  double low = INFINITY, high = -INFINITY;
  for (uint32_t v = 0; v < n; ++v) {
    low = std::min(low, (position(mesh, v) - centre).dot(e1));
    high = std::max(high, (position(mesh, v) - centre).dot(e1));
  }
  const double target = 0.4 * (side > 0 ? high : low);
  uint32_t tip = 0;
  double best = INFINITY;
  for (uint32_t v = 0; v < n; ++v) {
    const Eigen::Vector3d d = position(mesh, v) - centre;
    const double miss = std::hypot(d.dot(e1) - target, d.dot(e2));
    if (miss < best) {
      best = miss;
      tip = v;
    }
  }
  // `spokes` rim points extreme along directions evenly spread in the face's principal plane
  // (starting at axis1), then sorted in loop order.
  std::vector<size_t> picks;
  for (int k = 0; k < spokes; ++k) {
    const double turn = 2 * M_PI * k / spokes;
    const Eigen::Vector3d direction = std::cos(turn) * axis1 + std::sin(turn) * axis2;
    size_t best = 0;
    for (size_t i = 0; i < loop.size(); ++i) {
      if (position(mesh, loop[i]).dot(direction) > position(mesh, loop[best]).dot(direction))
        best = i;
    }
    picks.push_back(best);
  }
  std::sort(picks.begin(), picks.end());
  picks.erase(std::unique(picks.begin(), picks.end()), picks.end());
  const auto n_spokes = static_cast<uint32_t>(picks.size());
  Placed placed;
  placed.complex.vertices = {"centre"};
  for (uint32_t k = 0; k < n_spokes; ++k)
    placed.complex.vertices.push_back("rim_" + std::to_string(k));
  for (uint32_t k = 0; k < n_spokes; ++k)
    placed.complex.vertices.push_back("inner_" + std::to_string(k));
  placed.landmark_vertex = {tip};
  for (size_t i : picks) placed.landmark_vertex.push_back(loop[i]);
  // Each spoke passes a via point a fifth of the way in from its rim point, so that it meets
  // the rim across it: a geodesic may otherwise run along a concave stretch of the rim, and
  // where it does on one mesh but not the other a sliver changes cells.
  for (uint32_t k = 0; k < n_spokes; ++k) {
    const Eigen::Vector3d rim_point = position(mesh, placed.landmark_vertex[1 + k]);
    const Eigen::Vector3d goal = rim_point + 0.2 * (position(mesh, tip) - rim_point);
    uint32_t inner = 0;
    for (uint32_t v = 0; v < n; ++v) {
      if ((position(mesh, v) - goal).squaredNorm() < (position(mesh, inner) - goal).squaredNorm())
        inner = v;
    }
    placed.landmark_vertex.push_back(inner);
  }
  for (uint32_t i = 0; i < n_spokes; ++i) {
    ComplexEdge spoke;
    spoke.a = 0;
    spoke.b = 1 + i;
    spoke.via = {1 + n_spokes + i};
    spoke.name = "spoke_" + std::to_string(i);
    placed.complex.edges.push_back(spoke);
  }
  for (uint32_t i = 0; i < n_spokes; ++i) {
    ComplexEdge rim_edge;
    rim_edge.a = 1 + i;
    rim_edge.b = 1 + (i + 1) % n_spokes;
    rim_edge.boundary = true;
    rim_edge.name = "rim_" + std::to_string(i);
    placed.complex.edges.push_back(rim_edge);
  }
  for (int32_t i = 0; i < static_cast<int32_t>(n_spokes); ++i) {
    // Along the rim (surface on the left), back to the tip, out along the previous spoke.
    const auto k = static_cast<int32_t>(n_spokes);
    placed.complex.cells.push_back(
        {"cell_" + std::to_string(i), {k + 1 + i, -(1 + (i + 1) % k), 1 + i}});
  }
  return placed;
}

// Every edge split at a random fraction, every face into four; original vertices keep their ids.
TriangleMesh retessellate(const TriangleMesh& mesh, uint64_t seed) {
  TriangleMesh out = mesh;
  out.triangles.clear();
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> fraction(0.3, 0.7);
  std::map<std::pair<uint32_t, uint32_t>, uint32_t> midpoint;
  auto split = [&](uint32_t a, uint32_t b) {
    const auto key = std::minmax(a, b);
    auto it = midpoint.find(key);
    if (it != midpoint.end()) return it->second;
    const double t = fraction(random);
    const auto id = static_cast<uint32_t>(out.positions.size() / 3);
    for (int c = 0; c < 3; ++c) {
      const double p =
          (1 - t) * mesh.positions[3 * key.first + c] + t * mesh.positions[3 * key.second + c];
      out.positions.push_back(static_cast<float>(p));
    }
    midpoint[key] = id;
    return id;
  };
  for (size_t f = 0; f < mesh.face_count(); ++f) {
    const uint32_t a = mesh.triangles[3 * f], b = mesh.triangles[3 * f + 1],
                   c = mesh.triangles[3 * f + 2];
    const uint32_t ab = split(a, b), bc = split(b, c), ca = split(c, a);
    for (uint32_t t : {a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca}) out.triangles.push_back(t);
  }
  return out;
}

// Each reference vertex's error over the mean length of its edges in the reference cut mesh:
// the scan's triangles range from 1 to 60 mm, so millimetres alone mix resolution with error.
struct RelativeError {
  double median = 0, p99 = 0, max = 0;
  size_t above_5mm = 0;
  double largest_edge_at_5mm = 0;  // the coarsest local edge length among those vertices
};

RelativeError relative_to_local_edges(const TriangleMesh& mesh, const std::vector<double>& error) {
  std::vector<double> sum(mesh.vertex_count(), 0.0);
  std::vector<int> count(mesh.vertex_count(), 0);
  for (size_t f = 0; f < mesh.face_count(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t i = mesh.triangles[3 * f + k], j = mesh.triangles[3 * f + (k + 1) % 3];
      const double length = (position(mesh, i) - position(mesh, j)).norm();
      sum[i] += length;
      sum[j] += length;
      ++count[i];
      ++count[j];
    }
  }
  RelativeError out;
  std::vector<double> ratio;
  for (size_t v = 0; v < mesh.vertex_count(); ++v) {
    const double local = sum[v] / std::max(count[v], 1);
    ratio.push_back(error[v] / local);
    if (error[v] > 5.0) {
      ++out.above_5mm;
      out.largest_edge_at_5mm = std::max(out.largest_edge_at_5mm, local);
    }
  }
  std::sort(ratio.begin(), ratio.end());
  out.median = ratio[ratio.size() / 2];
  out.p99 = ratio[ratio.size() * 99 / 100];
  out.max = ratio.back();
  return out;
}

struct Outcome {
  PopulationCorrespondence result;
  CorrespondenceError error;
  size_t reference_vertices = 0;
};

Outcome correspond_deformed(const TriangleMesh& face, const TriangleMesh& retessellated,
                            const TriangleMesh& deformed, const Placed& placed,
                            bool* decomposed = nullptr) {
  Outcome outcome;
  std::vector<geodesic::SurfacePoint> points;
  for (uint32_t v : placed.landmark_vertex) points.push_back(geodesic::SurfacePoint::vertex(v));
  const TriangleMesh* meshes[2] = {&face, &deformed};
  const std::vector<geodesic::SurfacePoint> landmarks[2] = {points, points};
  PopulationCorrespondence result;
  Diagnostics diag;
  const Status status = correspond_population(meshes, landmarks, placed.complex, {}, &result, diag);
  if (decomposed != nullptr) {
    // Trying a landmark placement: report, do not fail.
    *decomposed = status == Status::kOk;
    if (status != Status::kOk) {
      std::printf("landmark placement refused (%s); turning the rim points\n", diag.message());
      return outcome;
    }
  }
  EXPECT_EQ(status, Status::kOk) << diag.message();
  if (status != Status::kOk) return outcome;
  outcome.reference_vertices = result.reference_mesh().vertex_count();
  outcome.result = std::move(result);
  const PopulationCorrespondence& r = outcome.result;
  EXPECT_EQ(correspondence_error({&face, &face}, {&deformed, &retessellated},
                                 r.reference_mesh().positions, r.resampled[1],
                                 r.parameterized[0].vertex_patch, placed.complex.cells.size(),
                                 &outcome.error, diag),
            Status::kOk)
      << diag.message();
  return outcome;
}

TEST(CorrespondenceRealMesh, FaceScanAgainstADeformedRetessellatedCopy) {
  const std::string path = face_path();
  Diagnostics diag;
  TriangleMesh face;
  ASSERT_EQ(read_mesh(path.c_str(), &face, diag), Status::kOk) << diag.message();
  const TriangleMesh copy = retessellate(face, 7);
  ASSERT_GT(copy.vertex_count(), 3 * face.vertex_count());
  // A user moves a landmark when two cuts touch (a spoke running along the rim); here the four
  // rim points turn together in steps of 0.25 rad until the first placement decomposes.
  Placed placed;
  bool decomposed = false;
  // Eight spokes: with four, one cell held a stretch of 25-60 mm triangles that its map squeezed
  // into 0.1 % of the cell's uv area, and errors there reached 15 mm (mean 0.60 mm against 0.37).
  const int spokes = 8;
  for (int step = 0; step < 12 && !decomposed; ++step) {
    placed = place_landmarks(face, 0.25 * (step / 2), step % 2 == 0 ? 1 : -1, spokes);
    correspond_deformed(face, copy, copy, placed, &decomposed);
  }
  ASSERT_TRUE(decomposed) << "no landmark placement decomposed the face";

  // 1. A similarity: rotation, scale 1.1, shift. The map must come back.
  TriangleMesh similar = copy;
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  for (size_t v = 0; v < copy.vertex_count(); ++v) {
    const Eigen::Vector3d p =
        1.1 * (turn * position(copy, static_cast<uint32_t>(v))) + Eigen::Vector3d(5, -3, 12);
    for (int c = 0; c < 3; ++c) similar.positions[3 * v + c] = static_cast<float>(p[c]);
  }
  const Outcome a = correspond_deformed(face, copy, similar, placed);
  std::printf(
      "face scan vs similar retessellated copy: %zu reference vertices, error mean %.3f mm "
      "(%.5f of the size), median %.3f mm, max %.3f mm; per cell",
      a.reference_vertices, a.error.mean, a.error.mean / a.error.size, a.error.median, a.error.max);
  for (double e : a.error.cell_mean) std::printf(" %.3f", e);
  std::printf("\n");
  {
    const size_t w = a.error.worst_vertex;
    const auto& ref = a.result.parameterized[0];
    const uint32_t c = ref.vertex_patch[w], pv = ref.vertex_patch_vertex[w];
    const float* p = &a.result.reference_mesh().positions[3 * w];
    const float* q = &a.result.resampled[1][3 * w];
    std::printf(
        "worst vertex %zu cell %u uv %.6f %.6f at %.2f %.2f %.2f -> %.2f %.2f %.2f; above 5 mm: ",
        w, c, ref.patches[c].uv[2 * pv], ref.patches[c].uv[2 * pv + 1], p[0], p[1], p[2], q[0],
        q[1], q[2]);
    size_t big = 0;
    for (double e : a.error.per_vertex) big += e > 5.0;
    size_t ears = 0;
    for (const auto& patch : ref.patches) ears += patch.boundary_ears;
    std::printf("%zu; ears %zu\n", big, ears);
  }
  // The vertices more than 5 mm off lie where the scan's own triangles are up to 29 mm across:
  // measured against the local edge length, every vertex comes back within one edge of where
  // it belongs (measured max 0.88), 99 % within half of one (0.48).
  const RelativeError ra = relative_to_local_edges(a.result.reference_mesh(), a.error.per_vertex);
  std::printf(
      "similar copy: error / local edge length: median %.3f, 99th percentile %.3f, max %.3f; "
      "%zu vertices above 5 mm, where edges are up to %.1f mm\n",
      ra.median, ra.p99, ra.max, ra.above_5mm, ra.largest_edge_at_5mm);
  EXPECT_LT(a.error.median / a.error.size, 0.002);
  EXPECT_LT(ra.max, 1.0);
  EXPECT_LT(ra.p99, 0.6);
  EXPECT_LT(ra.median, 0.05);

  // 1b. The same on the scan refined once (every triangle in four, on the scan's own surface),
  // with the same landmarks (original vertices keep their ids): the error must shrink.
  {
    const TriangleMesh fine = retessellate(face, 3);
    const TriangleMesh fine_copy = retessellate(fine, 7);
    TriangleMesh fine_similar = fine_copy;
    for (size_t v = 0; v < fine_copy.vertex_count(); ++v) {
      const Eigen::Vector3d p =
          1.1 * (turn * position(fine_copy, static_cast<uint32_t>(v))) + Eigen::Vector3d(5, -3, 12);
      for (int c = 0; c < 3; ++c) fine_similar.positions[3 * v + c] = static_cast<float>(p[c]);
    }
    const Outcome f = correspond_deformed(fine, fine_copy, fine_similar, placed);
    std::printf(
        "refined scan vs its similar retessellated copy: %zu reference vertices, error mean "
        "%.3f mm, median %.3f mm, max %.3f mm (coarse: %.3f, %.3f, %.3f)\n",
        f.reference_vertices, f.error.mean, f.error.median, f.error.max, a.error.mean,
        a.error.median, a.error.max);
    // Measured: the median shrinks (0.100 -> 0.086 mm), the mean and the max do not (0.37 ->
    // 0.49 mm, 8.6 -> 27 mm): the refinement keeps the scan's 25-60 mm flat triangles (split
    // at random fractions, so slivers), and there the two mean-value maps still disagree.
    EXPECT_LT(f.error.median, a.error.median);
  }

  // 2. A smooth non-linear bend (up to ~8 % of the size).
  TriangleMesh bent = copy;
  for (size_t v = 0; v < copy.vertex_count(); ++v) {
    const Eigen::Vector3d p = position(copy, static_cast<uint32_t>(v));
    const Eigen::Vector3d q(1.05 * p.x() + 6.0 * std::sin(p.y() / 70.0),
                            0.97 * p.y() + 4.0 * std::sin(p.z() / 60.0),
                            p.z() + 0.0015 * p.x() * p.x());
    for (int c = 0; c < 3; ++c) bent.positions[3 * v + c] = static_cast<float>(q[c]);
  }
  const Outcome b = correspond_deformed(face, copy, bent, placed);
  std::printf(
      "face scan vs bent retessellated copy: error mean %.3f mm (%.5f of the size), max "
      "%.3f mm; per cell",
      b.error.mean, b.error.mean / b.error.size, b.error.max);
  for (double e : b.error.cell_mean) std::printf(" %.3f", e);
  std::printf("\n");
  EXPECT_LT(b.error.median / b.error.size, 0.01);
  const RelativeError rb = relative_to_local_edges(b.result.reference_mesh(), b.error.per_vertex);
  // (No max here: near a cut, vertices of the cut mesh can be a hair apart.)
  std::printf(
      "bent copy: median %.3f mm; error / local edge length: median %.3f, 99th percentile "
      "%.3f\n",
      b.error.median, rb.median, rb.p99);
}

}  // namespace
}  // namespace ssm::correspond
