// The shipped cell complexes (data/complexes) embedded by virtual cuts on generated infant caps,
// against the exact decomposition (correspond/decompose.h, remeshing off), which cuts the mesh
// along the same geodesics: the same cells, the same areas, and the areas summing to the mesh's.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "correspond/cell_complex.h"
#include "correspond/decompose.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/shortest_path.h"
#include "match/cell_areas.h"
#include "match/embedded_complex.h"
#include "population/population.h"
#include "support/sanitized.h"

namespace ssm::match {
namespace {

void check(const char* complex_file, uint32_t index) {
  correspond::CellComplex k;
  Diagnostics diag;
  ASSERT_EQ(
      correspond::read_complex_json(
          (std::string(SSM_SOURCE_DIR) + "/data/complexes/" + complex_file).c_str(), &k, diag),
      Status::kOk)
      << diag.message();
  cranio::PopulationOptions options;
  options.min_frequency = 16;
  options.max_frequency = 22;
  cranio::InstanceParameters params;
  ASSERT_EQ(cranio::sample_instance_parameters(options, index, &params, diag), Status::kOk);
  cranio::Instance inst;
  ASSERT_EQ(cranio::generate_instance(options, params, &inst, diag), Status::kOk);
  std::vector<geodesic::SurfacePoint> points;
  for (const std::string& name : k.vertices) {
    const cranio::Landmark* found = nullptr;
    for (const auto& l : inst.landmarks) {
      if (l.name == name) found = &l;
    }
    ASSERT_TRUE(found != nullptr && found->vertex >= 0 && found->exact_vertex) << name;
    points.push_back(geodesic::SurfacePoint::vertex(static_cast<uint32_t>(found->vertex)));
  }
  geodesic::GeodesicMesh geo;
  ASSERT_EQ(geo.build(inst.mesh.view(), diag), Status::kOk);
  geodesic::ShortestPath paths;
  ASSERT_EQ(paths.create(geo, diag), Status::kOk);
  EmbeddedComplex emb;
  ASSERT_EQ(embed_complex(geo, k, points, paths, &emb, diag), Status::kOk) << diag.message();
  CellAreas areas;
  ASSERT_EQ(compute_cell_areas(emb, &areas, diag), Status::kOk)
      << complex_file << " " << index << ": " << diag.message();
  double sum = 0.0;
  for (double a : areas.cell_area) sum += a;
  EXPECT_NEAR(sum, areas.mesh_area, 1e-13 * areas.mesh_area);

  correspond::DecomposeOptions exact;
  exact.remesh = false;
  correspond::Decomposition d;
  ASSERT_EQ(correspond::decompose(inst.mesh, points, k, exact, &d, diag), Status::kOk)
      << diag.message();
  for (size_t c = 0; c < k.cells.size(); ++c) {
    // Two computations of the same areas (seen: < 1e-15 relative).
    EXPECT_NEAR(areas.cell_area[c], d.patches[c].area, 1e-12 * d.patches[c].area)
        << k.cells[c].name;
  }
  for (size_t e = 0; e < k.edges.size(); ++e) {
    EXPECT_NEAR(emb.edges[e].length, d.edge_lengths[e], 1e-9 * d.edge_lengths[e]);
  }
}

TEST(MatchInfantCap, ShippedComplexesCutVirtuallyMatchTheExactDecomposition) {
  check("infant-neurocranium.json", 0);
  if (!test::kSanitized) check("infant-neurocranium-sutures.json", 1);
}

}  // namespace
}  // namespace ssm::match
