// Decomposition along geodesic cuts: analytic oracles (great-circle arcs on a sphere, straight
// cuts of a flat disc, a cylinder cut open along a seam), the generated infant cap against the
// generator's own regions, and the error paths.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <string>

#include "correspond/cell_complex.h"
#include "correspond/decompose.h"
#include "correspond_test_support.h"
#include "population/population.h"
#include "mesh/topology.h"
#include "support/sanitized.h"

namespace ssm::correspond {
namespace {

using test::add_edge;
using test::vertex_of;
constexpr double kPi = 3.14159265358979323846;

using ssm::test::kSanitized;

// Checks shared by every successful decomposition: each face in exactly one cell, patches
// partition the faces, areas add up, every patch a disc whose loop starts each cell edge at its
// corner, landmarks and cut vertices where the polylines say.
void expect_consistent(const TriangleMesh& input, const CellComplex& k, const Decomposition& d,
                       double area_tol) {
  ASSERT_EQ(d.patches.size(), k.cells.size());
  ASSERT_EQ(d.face_cell.size(), d.mesh.face_count());
  std::vector<int> seen(d.mesh.face_count(), 0);
  double area = 0;
  for (size_t c = 0; c < d.patches.size(); ++c) {
    const Patch& p = d.patches[c];
    for (uint32_t f : p.faces) {
      ++seen[f];
      EXPECT_EQ(d.face_cell[f], static_cast<int32_t>(c));
    }
    area += p.area;
    EXPECT_NEAR(surface_area(p.mesh.view()), p.area, 1e-4 * p.area);
    // Independent topology check of the patch mesh.
    TopologyReport t;
    Diagnostics diag;
    ASSERT_EQ(compute_topology(p.mesh.view(), &t, diag), Status::kOk) << diag.message();
    EXPECT_EQ(t.boundary_loops.size(), 1u) << k.cells[c].name;
    EXPECT_EQ(t.euler_characteristic, 1) << k.cells[c].name;
    EXPECT_EQ(t.boundary_loops[0].size(), p.loop.size()) << k.cells[c].name;
    ASSERT_EQ(p.corners.size(), k.cells[c].edges.size());
    for (size_t i = 0; i < p.corners.size(); ++i) {
      const uint32_t start = signed_edge_start(k, k.cells[c].edges[i]);
      EXPECT_EQ(p.to_cut_vertex[p.loop[p.corners[i]]], d.landmark_vertex[start])
          << k.cells[c].name << " corner " << i;
    }
    // Loop runs with the patch on its left: the half-edge loop[i] -> loop[i+1] is a face side.
    std::set<std::pair<uint32_t, uint32_t>> sides;
    for (size_t f = 0; f < p.mesh.face_count(); ++f) {
      for (int j = 0; j < 3; ++j)
        sides.emplace(p.mesh.triangles[3 * f + j], p.mesh.triangles[3 * f + (j + 1) % 3]);
    }
    for (size_t i = 0; i < p.loop.size(); ++i) {
      EXPECT_TRUE(sides.count({p.loop[i], p.loop[(i + 1) % p.loop.size()]})) << k.cells[c].name;
    }
  }
  for (size_t f = 0; f < seen.size(); ++f) ASSERT_EQ(seen[f], 1) << "face " << f;
  const double in_area = surface_area(input.view());
  EXPECT_NEAR(surface_area(d.mesh.view()), in_area, area_tol * in_area);
  EXPECT_NEAR(area, in_area, area_tol * in_area);
  for (size_t e = 0; e < k.edges.size(); ++e) {
    ASSERT_GE(d.edge_vertices[e].size(), 2u);
    EXPECT_EQ(d.edge_vertices[e].front(), d.landmark_vertex[k.edges[e].a]);
    EXPECT_EQ(d.edge_vertices[e].back(), d.landmark_vertex[k.edges[e].b]);
    for (uint32_t v : d.edge_vertices[e]) EXPECT_TRUE(d.cut_vertex[v]);
  }
}

// The octahedral complex: landmarks at the six axis ends, 12 edges, 8 octant cells.
CellComplex octahedral_complex() {
  CellComplex k;
  k.vertices = {"px", "nx", "py", "ny", "pz", "nz"};
  std::map<std::pair<std::string, std::string>, int32_t> id;
  const char* axes[3][2] = {{"px", "nx"}, {"py", "ny"}, {"pz", "nz"}};
  for (int a = 0; a < 3; ++a) {
    for (int b = a + 1; b < 3; ++b) {
      for (int sa = 0; sa < 2; ++sa) {
        for (int sb = 0; sb < 2; ++sb) {
          id[{axes[a][sa], axes[b][sb]}] = add_edge(&k, axes[a][sa], axes[b][sb]);
        }
      }
    }
  }
  auto signed_id = [&](const std::string& u, const std::string& w) {
    auto it = id.find({u, w});
    return it != id.end() ? it->second : -id.at({w, u});
  };
  for (int sx = 0; sx < 2; ++sx) {
    for (int sy = 0; sy < 2; ++sy) {
      for (int sz = 0; sz < 2; ++sz) {
        const std::string X = axes[0][sx], Y = axes[1][sy], Z = axes[2][sz];
        // X -> Y -> Z is counter-clockwise seen from outside when the octant's sign product is +.
        const bool ccw = ((sx + sy + sz) % 2) == 0;
        ComplexCell cell;
        cell.name = "octant_" + X + Y + Z;
        if (ccw) {
          cell.edges = {signed_id(X, Y), signed_id(Y, Z), signed_id(Z, X)};
        } else {
          cell.edges = {signed_id(X, Z), signed_id(Z, Y), signed_id(Y, X)};
        }
        k.cells.push_back(cell);
      }
    }
  }
  return k;
}

std::vector<geodesic::SurfacePoint> axis_landmarks(const TriangleMesh& m) {
  const Eigen::Vector3d dirs[6] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                   {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
  std::vector<geodesic::SurfacePoint> lm;
  // Slightly off the axes so the landmarks are inside faces, not at icosphere vertices.
  for (const auto& d : dirs)
    lm.push_back(test::radial_point(m, d + Eigen::Vector3d(0.0031, 0.0017, 0.0023)));
  return lm;
}

TEST(CorrespondDecompose, OctahedralComplexOnIcosphere) {
  const double r = 50.0;
  const TriangleMesh sphere = test::to_mesh(test::icosphere(4, r));
  const CellComplex k = octahedral_complex();
  Diagnostics diag;
  ASSERT_EQ(validate_complex(k, diag), Status::kOk) << diag.message();
  const auto lm = axis_landmarks(sphere);
  for (bool remesh : {false, true}) {
    DecomposeOptions options;
    options.remesh = remesh;
    Decomposition d;
    ASSERT_EQ(decompose(sphere, lm, k, options, &d, diag), Status::kOk) << diag.message();
    expect_consistent(sphere, k, d, remesh ? 2e-3 : 1e-6);
    const double total = surface_area(sphere.view());
    double worst_plane = 0;  // largest distance of a cut vertex from its great-circle plane
    for (size_t e = 0; e < k.edges.size(); ++e) {
      // A quarter great circle (the landmarks sit ~0.004 rad off the axes); the polyhedral
      // geodesic runs just inside the sphere, so it is a little shorter.
      const Eigen::Vector3d a = vertex_of(d.mesh, d.edge_vertices[e].front()).normalized();
      const Eigen::Vector3d b = vertex_of(d.mesh, d.edge_vertices[e].back()).normalized();
      const double arc = r * std::acos(a.dot(b));
      EXPECT_NEAR(d.edge_lengths[e], arc, 0.01 * arc) << e;
      // Every cut vertex lies close to the great circle through the two ends.
      const Eigen::Vector3d n = a.cross(b).normalized();
      double worst = 0;
      for (uint32_t v : d.edge_vertices[e])
        worst = std::max(worst, std::fabs(n.dot(vertex_of(d.mesh, v))));
      EXPECT_LT(worst, 0.01 * r) << e;
      worst_plane = std::max(worst_plane, worst);
    }
    // The polyhedral sphere is not octant-symmetric, so the cells are not exact eighths: each
    // may differ by at most the strip between its three curves and their great-circle planes.
    const double arc = kPi / 2 * r;
    for (const Patch& p : d.patches) {
      EXPECT_NEAR(p.area, total / 8, 3 * arc * worst_plane)
          << "worst plane distance " << worst_plane;
      EXPECT_NEAR(p.area, 4 * kPi * r * r / 8, 0.03 * 4 * kPi * r * r / 8);
    }
    if (remesh) {
      EXPECT_GE(d.report.min_angle_after_deg, d.report.min_angle_before_deg);
    } else {
      EXPECT_EQ(d.report.min_angle_after_deg, d.report.min_angle_before_deg);
    }
    EXPECT_EQ(d.report.landmarks_inserted, 6u);
  }
}

// Curvature weighting: on a sphere the angle defect is nearly uniform, so the weighted metric is
// nearly a scaled Euclidean one and the cuts stay on the great circles.
TEST(CorrespondDecompose, CurvatureWeightedCutsOnSphere) {
  const double r = 50.0;
  const TriangleMesh sphere = test::to_mesh(test::icosphere(3, r));
  const CellComplex k = octahedral_complex();
  DecomposeOptions options;
  options.curvature_weight = 2.0;
  // Landmarks at the mesh vertices nearest the axis ends (a landmark inserted inside a face is a
  // flat vertex, i.e. cheap in this metric, and draws the curves leaving it together).
  std::vector<geodesic::SurfacePoint> lm;
  for (const auto& p : axis_landmarks(sphere)) {
    int jb = 0;
    for (int j = 1; j < 3; ++j) {
      if (p.bary[j] > p.bary[jb]) jb = j;
    }
    lm.push_back(
        geodesic::SurfacePoint::vertex(sphere.triangles[3 * p.index + static_cast<uint32_t>(jb)]));
  }
  Decomposition d;
  Diagnostics diag;
  ASSERT_EQ(decompose(sphere, lm, k, options, &d, diag), Status::kOk) << diag.message();
  expect_consistent(sphere, k, d, 2e-3);
  for (size_t e = 0; e < k.edges.size(); ++e) {
    const Eigen::Vector3d a = vertex_of(d.mesh, d.edge_vertices[e].front()).normalized();
    const Eigen::Vector3d b = vertex_of(d.mesh, d.edge_vertices[e].back()).normalized();
    const Eigen::Vector3d n = a.cross(b).normalized();
    for (uint32_t v : d.edge_vertices[e])
      EXPECT_LT(std::fabs(n.dot(vertex_of(d.mesh, v))), 0.03 * r) << e;
  }
  options.curvature_weight = -1.0;
  EXPECT_EQ(decompose(sphere, lm, k, options, &d, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("curvature_weight"), std::string::npos)
      << diag.message();
}

// A tube cut open along one seam: one cell that uses the seam twice (once each way).
TEST(CorrespondDecompose, SelfTouchingCellOnTube) {
  const uint32_t nu = 24, nv = 10;
  const TriangleMesh tube = test::tube(10.0, 30.0, nu, nv);
  CellComplex k;
  k.vertices = {"a1", "a2", "b1", "b2"};
  const int32_t bottom1 = add_edge(&k, "a1", "a2", true), bottom2 = add_edge(&k, "a2", "a1", true);
  const int32_t top1 = add_edge(&k, "b1", "b2", true), top2 = add_edge(&k, "b2", "b1", true);
  const int32_t seam = add_edge(&k, "a1", "b1");
  k.cells.push_back({"sheet", {bottom1, bottom2, seam, top1, top2, -seam}});
  const std::vector<geodesic::SurfacePoint> lm = {
      geodesic::SurfacePoint::vertex(0), geodesic::SurfacePoint::vertex(nu / 2),
      geodesic::SurfacePoint::vertex(nv * nu), geodesic::SurfacePoint::vertex(nv * nu + nu / 2)};
  Diagnostics diag;
  for (bool remesh : {false, true}) {
    DecomposeOptions options;
    options.remesh = remesh;
    Decomposition d;
    ASSERT_EQ(decompose(tube, lm, k, options, &d, diag), Status::kOk) << diag.message();
    expect_consistent(tube, k, d, 1e-6);
    const Patch& p = d.patches[0];
    // The seam's vertices appear twice in the patch, every other vertex once.
    EXPECT_EQ(d.edge_vertices[static_cast<size_t>(seam) - 1].size(), nv + 1);
    EXPECT_EQ(p.to_cut_vertex.size(), d.mesh.vertex_count() + nv + 1);
    EXPECT_NEAR(d.edge_lengths[static_cast<size_t>(seam) - 1], 30.0, 1e-4);
    // Bottom and top curves each half the polygon's perimeter.
    const double half = nu / 2 * 2 * 10.0 * std::sin(kPi / nu);
    for (int32_t id : {bottom1, bottom2, top1, top2}) {
      EXPECT_NEAR(d.edge_lengths[static_cast<size_t>(id) - 1], half, 1e-4);
    }
  }
}

// A flat, jittered disc in four quadrants: straight spokes and boundary arcs.
struct DiscCase {
  TriangleMesh mesh;
  CellComplex complex;
  std::vector<geodesic::SurfacePoint> landmarks;
};

DiscCase disc_case(double jitter) {
  DiscCase c;
  const uint32_t rings = 12;
  c.mesh = test::flat_disc(20.0, rings, jitter, 7);
  CellComplex& k = c.complex;
  k.vertices = {"centre", "e", "n", "w", "s"};
  const int32_t se = add_edge(&k, "centre", "e"), sn = add_edge(&k, "centre", "n"),
                sw = add_edge(&k, "centre", "w"), ss = add_edge(&k, "centre", "s");
  const int32_t en = add_edge(&k, "e", "n", true), nw = add_edge(&k, "n", "w", true),
                ws = add_edge(&k, "w", "s", true), s_e = add_edge(&k, "s", "e", true);
  k.cells.push_back({"q1", {se, en, -sn}});
  k.cells.push_back({"q2", {sn, nw, -sw}});
  k.cells.push_back({"q3", {sw, ws, -ss}});
  k.cells.push_back({"q4", {ss, s_e, -se}});
  // The centre vertex and the outer ring's vertices on the axes.
  const uint32_t outer = 1 + 2 * rings * (rings - 1);  // first vertex of the last ring
  c.landmarks.push_back(geodesic::SurfacePoint::vertex(0));
  for (uint32_t q = 0; q < 4; ++q)
    c.landmarks.push_back(geodesic::SurfacePoint::vertex(outer + q * rings));
  return c;
}

TEST(CorrespondDecompose, FlatDiscQuadrantsWithBoundaryEdges) {
  const DiscCase c = disc_case(0.2);
  Diagnostics diag;
  for (size_t f = 0; f < c.mesh.face_count(); ++f) {
    const Eigen::Vector3d a = vertex_of(c.mesh, c.mesh.triangles[3 * f]),
                          b = vertex_of(c.mesh, c.mesh.triangles[3 * f + 1]),
                          cc = vertex_of(c.mesh, c.mesh.triangles[3 * f + 2]);
    ASSERT_GT((b - a).cross(cc - a).z(), 0.0) << "test mesh folds at face " << f;
  }
  Decomposition plain, remeshed;
  DecomposeOptions options;
  options.remesh = false;
  ASSERT_EQ(decompose(c.mesh, c.landmarks, c.complex, options, &plain, diag), Status::kOk)
      << diag.message();
  options.remesh = true;
  ASSERT_EQ(decompose(c.mesh, c.landmarks, c.complex, options, &remeshed, diag), Status::kOk)
      << diag.message();
  for (const Decomposition* d : {&plain, &remeshed}) {
    expect_consistent(c.mesh, c.complex, *d, 1e-6);
    const double total = surface_area(c.mesh.view());
    // The outline is symmetric under quarter turns and the spokes are straight: exact quarters.
    for (const Patch& p : d->patches) EXPECT_NEAR(p.area, total / 4, 1e-5 * total);
    // Spokes lie on the axes.
    for (int s = 0; s < 4; ++s) {
      for (uint32_t v : d->edge_vertices[static_cast<size_t>(s)]) {
        const Eigen::Vector3d x = vertex_of(d->mesh, v);
        EXPECT_LT(std::fabs(s % 2 == 0 ? x.y() : x.x()), 1e-5) << "spoke " << s;
      }
      EXPECT_NEAR(d->edge_lengths[static_cast<size_t>(s)], 20.0, 1e-4);
    }
  }
  // Remeshing: the smallest angle does not drop, cut vertices stay where they were.
  EXPECT_GE(remeshed.report.min_angle_after_deg, remeshed.report.min_angle_before_deg);
  EXPECT_GT(remeshed.report.min_angle_after_deg, remeshed.report.min_angle_before_deg);
  EXPECT_GT(remeshed.report.flips + remeshed.report.collapses + remeshed.report.smoothed, 0u);
  EXPECT_GE(min_face_angle_deg(remeshed.mesh), min_face_angle_deg(plain.mesh) - 1e-9);
  for (size_t e = 0; e < c.complex.edges.size(); ++e) {
    ASSERT_EQ(plain.edge_vertices[e].size(), remeshed.edge_vertices[e].size());
    for (size_t i = 0; i < plain.edge_vertices[e].size(); ++i) {
      EXPECT_EQ(vertex_of(plain.mesh, plain.edge_vertices[e][i]),
                vertex_of(remeshed.mesh, remeshed.edge_vertices[e][i]));
    }
  }
}

TEST(CorrespondDecompose, CrossingCurvesAreReported) {
  const TriangleMesh sphere = test::to_mesh(test::icosphere(3, 10.0));
  CellComplex k;
  k.vertices = {"a", "b", "c", "d"};
  // a-b and c-d both run over the north pole.
  const int32_t ab = add_edge(&k, "a", "b"), bc = add_edge(&k, "b", "c"),
                cd = add_edge(&k, "c", "d"), da = add_edge(&k, "d", "a");
  k.cells.push_back({"one", {ab, bc, cd, da}});
  k.cells.push_back({"two", {-da, -cd, -bc, -ab}});
  std::vector<geodesic::SurfacePoint> lm;
  for (const Eigen::Vector3d& d :
       {Eigen::Vector3d(1, 0.05, 0.6), Eigen::Vector3d(-1, -0.05, 0.6),
        Eigen::Vector3d(0.05, 1, 0.6), Eigen::Vector3d(-0.05, -1, 0.6)}) {
    lm.push_back(test::radial_point(sphere, d));
  }
  Decomposition d;
  Diagnostics diag;
  ASSERT_EQ(decompose(sphere, lm, k, {}, &d, diag), Status::kInvalidArgument);
  const std::string msg = diag.message();
  EXPECT_TRUE(msg.find("cross") != std::string::npos || msg.find("touch") != std::string::npos)
      << msg;
  EXPECT_NE(msg.find("edge 1 'a-b'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("edge 3 'c-d'"), std::string::npos) << msg;
}

TEST(CorrespondDecompose, CurveThroughLandmarkIsReported) {
  // The tube's seam runs up the grid line through vertex (0, 5), made a landmark here.
  const uint32_t nu = 24, nv = 10;
  const TriangleMesh tube = test::tube(10.0, 30.0, nu, nv);
  CellComplex k;
  k.vertices = {"a1", "a2", "b1", "b2", "middle"};
  const int32_t bottom1 = add_edge(&k, "a1", "a2", true), bottom2 = add_edge(&k, "a2", "a1", true);
  const int32_t top1 = add_edge(&k, "b1", "b2", true), top2 = add_edge(&k, "b2", "b1", true);
  const int32_t seam = add_edge(&k, "a1", "b1", false, "seam");
  k.cells.push_back({"sheet", {bottom1, bottom2, seam, top1, top2, -seam}});
  const std::vector<geodesic::SurfacePoint> lm = {
      geodesic::SurfacePoint::vertex(0), geodesic::SurfacePoint::vertex(nu / 2),
      geodesic::SurfacePoint::vertex(nv * nu), geodesic::SurfacePoint::vertex(nv * nu + nu / 2),
      geodesic::SurfacePoint::vertex(5 * nu)};
  Decomposition d;
  Diagnostics diag;
  EXPECT_EQ(decompose(tube, lm, k, {}, &d, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("'seam' (a1 - b1) passes through landmark 'middle'"),
            std::string::npos)
      << diag.message();
  // Via the middle landmark it is fine.
  k.edges[static_cast<size_t>(seam) - 1].via = {4};
  EXPECT_EQ(decompose(tube, lm, k, {}, &d, diag), Status::kOk) << diag.message();
}

TEST(CorrespondDecompose, AnnulusCellIsReportedByName) {
  const TriangleMesh tube = test::tube(10.0, 30.0, 24, 10);
  CellComplex k;
  k.vertices = {"a1", "a2"};
  const int32_t b1 = add_edge(&k, "a1", "a2", true), b2 = add_edge(&k, "a2", "a1", true);
  k.cells.push_back({"ring_cell", {b1, b2}});
  Decomposition d;
  Diagnostics diag;
  EXPECT_EQ(
      decompose(tube,
                std::vector{geodesic::SurfacePoint::vertex(0), geodesic::SurfacePoint::vertex(12)},
                k, {}, &d, diag),
      Status::kInvalidArgument);
  const std::string msg = diag.message();
  EXPECT_NE(msg.find("ring_cell"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not a topological disc"), std::string::npos) << msg;
  EXPECT_NE(msg.find("2 boundary loop"), std::string::npos) << msg;
}

TEST(CorrespondDecompose, BadInputIsNamed) {
  const DiscCase c = disc_case(0.0);
  Decomposition d;
  Diagnostics diag;
  // Wrong landmark count.
  EXPECT_EQ(decompose(c.mesh, std::span(c.landmarks).first(3), c.complex, {}, &d, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("3 landmark points for 5"), std::string::npos)
      << diag.message();
  // A landmark out of range.
  auto lm = c.landmarks;
  lm[1] = geodesic::SurfacePoint::vertex(1000000);
  EXPECT_NE(decompose(c.mesh, lm, c.complex, {}, &d, diag), Status::kOk);
  EXPECT_NE(std::string(diag.message()).find("'e'"), std::string::npos) << diag.message();
  // A boundary edge whose end is inside the disc.
  lm = c.landmarks;
  lm[1] = geodesic::SurfacePoint::vertex(5);
  EXPECT_EQ(decompose(c.mesh, lm, c.complex, {}, &d, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("not on a (simple) mesh boundary"), std::string::npos)
      << diag.message();
  // Cells listed clockwise: no face on their left along the boundary.
  CellComplex flipped = c.complex;
  for (ComplexCell& cell : flipped.cells) {
    std::reverse(cell.edges.begin(), cell.edges.end());
    for (int32_t& id : cell.edges) id = -id;
  }
  EXPECT_EQ(decompose(c.mesh, c.landmarks, flipped, {}, &d, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("no face on the left"), std::string::npos)
      << diag.message();
}

// ---- The generated infant cap with the 4-cell skull complex ----

std::vector<geodesic::SurfacePoint> cap_landmarks(const cranio::Instance& inst,
                                                  const CellComplex& k, bool* ok) {
  std::vector<geodesic::SurfacePoint> lm;
  *ok = true;
  for (const std::string& name : k.vertices) {
    const cranio::Landmark* found = nullptr;
    for (const auto& l : inst.landmarks) {
      if (l.name == name) found = &l;
    }
    if (found == nullptr || found->vertex < 0 || !found->exact_vertex) {
      *ok = false;
      return lm;
    }
    lm.push_back(geodesic::SurfacePoint::vertex(static_cast<uint32_t>(found->vertex)));
  }
  return lm;
}

void check_cap(const char* complex_file, uint32_t index, double tolerance, bool print) {
  CellComplex k;
  Diagnostics diag;
  ASSERT_EQ(
      read_complex_json((std::string(SSM_SOURCE_DIR) + "/data/complexes/" + complex_file).c_str(),
                        &k, diag),
      Status::kOk)
      << diag.message();
  cranio::PopulationOptions options;
  options.min_frequency = 16;
  options.max_frequency = 22;
  cranio::InstanceParameters params;
  ASSERT_EQ(cranio::sample_instance_parameters(options, index, &params, diag), Status::kOk)
      << diag.message();
  cranio::Instance inst;
  ASSERT_EQ(cranio::generate_instance(options, params, &inst, diag), Status::kOk) << diag.message();
  bool ok = false;
  const auto lm = cap_landmarks(inst, k, &ok);
  ASSERT_TRUE(ok) << "a landmark of the complex is missing or not a vertex";
  Decomposition d;
  ASSERT_EQ(decompose(inst.mesh, lm, k, {}, &d, diag), Status::kOk)
      << complex_file << " instance " << index << ": " << diag.message();
  expect_consistent(inst.mesh, k, d, 2e-3);
  EXPECT_GE(d.report.min_angle_after_deg, d.report.min_angle_before_deg);
  // Cells named like the generator's regions are compared with them.
  double region_area[cranio::kRegionCount] = {};
  for (size_t f = 0; f < inst.mesh.face_count(); ++f)
    region_area[inst.face_region[f]] += triangle_area(inst.mesh.view(), f);
  for (size_t c = 0; c < k.cells.size(); ++c) {
    for (int r = 0; r < cranio::kRegionCount; ++r) {
      if (k.cells[c].name != cranio::region_name(r)) continue;
      if (print) {
        std::printf(
            "instance %u %s: geodesic cell %.1f mm^2, generator region %.1f mm^2 (%.2f %%)\n",
            index, k.cells[c].name.c_str(), d.patches[c].area, region_area[r],
            100.0 * (d.patches[c].area - region_area[r]) / region_area[r]);
      }
      EXPECT_NEAR(d.patches[c].area, region_area[r], tolerance * region_area[r]) << k.cells[c].name;
    }
  }
  // Oracle for the geodesics: the generator's plane-section border between the two cells' regions
  // is another path on the surface between the same landmarks, so it cannot be shorter.
  for (size_t e = 0; e < k.edges.size(); ++e) {
    if (k.edges[e].boundary) continue;
    int regions[2] = {-1, -1}, found = 0;
    for (const ComplexCell& cell : k.cells) {
      for (int32_t id : cell.edges) {
        if (static_cast<size_t>(std::abs(id)) != e + 1) continue;
        for (int r = 0; r < cranio::kRegionCount; ++r) {
          if (cell.name == cranio::region_name(r) && found < 2) regions[found++] = r;
        }
      }
    }
    if (found != 2) continue;
    std::map<std::pair<uint32_t, uint32_t>, int> sides;  // undirected mesh edge -> region bits
    for (size_t f = 0; f < inst.mesh.face_count(); ++f) {
      const int r = inst.face_region[f];
      if (r != regions[0] && r != regions[1]) continue;
      for (int j = 0; j < 3; ++j) {
        const uint32_t u = inst.mesh.triangles[3 * f + j],
                       w = inst.mesh.triangles[3 * f + (j + 1) % 3];
        sides[{std::min(u, w), std::max(u, w)}] |= r == regions[0] ? 1 : 2;
      }
    }
    double border = 0;
    for (const auto& s : sides) {
      if (s.second == 3)
        border +=
            (vertex_of(inst.mesh, s.first.first) - vertex_of(inst.mesh, s.first.second)).norm();
    }
    if (print) {
      std::printf("instance %u %s: geodesic %.2f mm, generator's plane border %.2f mm\n", index,
                  k.edges[e].name.c_str(), d.edge_lengths[e], border);
    }
    EXPECT_LE(d.edge_lengths[e], border * (1 + 1e-3)) << k.edges[e].name;
    EXPECT_GE(d.edge_lengths[e], 0.8 * border) << k.edges[e].name;
  }
  if (print) {
    std::printf(
        "instance %u: %zu -> %zu faces, min angle input %.2f, cut %.2f, remeshed %.2f deg; flips "
        "%zu "
        "collapses %zu smoothed %zu; faces under 10 deg: input %zu, cut %zu, remeshed %zu\n",
        index, inst.mesh.face_count(), d.mesh.face_count(), d.report.min_angle_input_deg,
        d.report.min_angle_before_deg, d.report.min_angle_after_deg, d.report.flips,
        d.report.collapses, d.report.smoothed, d.report.small_angle_faces_input,
        d.report.small_angle_faces_before, d.report.small_angle_faces_after);
  }
}

// The generator cuts by planes, the decomposition by geodesics between the same corner landmarks.
// The geodesics are checked against the plane borders (never longer, within 1 % in practice) but
// run up to ~12 mm beside them: near-equal lengths with a lateral offset (the length changes only
// to second order in the offset), so cell areas differ from the generator's regions by up to 16 %
// on the seeds tried (instances 0-2: -15.8 % .. +14.8 %). Tolerance 20 %.
TEST(CorrespondDecompose, InfantCapFourCells) {
  const std::vector<uint32_t> instances =
      kSanitized ? std::vector<uint32_t>{0u} : std::vector<uint32_t>{0u, 1u, 2u};
  for (uint32_t index : instances) check_cap("infant-neurocranium.json", index, 0.20, true);
}

// The richer suture complex must decompose every instance tried without crossings.
TEST(CorrespondDecompose, InfantCapSutureCells) {
  const uint32_t count = kSanitized ? 1u : 5u;
  for (uint32_t index = 0; index < count; ++index)
    check_cap("infant-neurocranium-sutures.json", index, 0.0, index == 0);
}

}  // namespace
}  // namespace ssm::correspond
