// match/cell_areas/<impl>: the geodesic cell areas after one complex vertex (bregma) moved, on a
// generated infant cap (population defaults but frequencies 16-22) with the shipped suture
// complex (8 cells; bregma's star is 4 of them). full: compute_cell_areas (the whole mesh cut
// and filled); star: update_cell_areas (only the faces the star covers). The vertex alternates
// between two positions, its curves recomputed outside the timing.
// match/sweep/<impl>: one Gauss-Seidel sweep of the minimiser (Alg. 3.1, one CG step per
// vertex visit, n_LS 8, h_min 1e-6) over the free vertices of both sides, two such caps
// (instances 1 and 2), with MinimiseOptions::incremental_areas off (full) and on (star), both
// with incremental_geodesics off (a new Dijkstra per trial position), and star_trees: incremental
// areas and geodesics (the moving vertex's curves from trees rooted at their fixed ends).
// match/vertex_geodesics/<impl>: bregma's curves recomputed at 72 trial positions on a face
// path leading away from it (about what one line search evaluates), plain: update_vertex_edges
// with ShortestPath::run(), trees: with GeodesicTrees (created outside the timing, so its
// first trees are grown inside it).
// match/face_pair/level3: the whole multi-level matching (minimise_multilevel, levels 1-3, the
// options of `ssmkit match`: flat sigma, at most 20 sweeps per level, relative change 1e-4, h_min
// 1e-5) of two real Scalismo faces (tests/data/scalismo-faces 01 -> 02, 2,999 triangles each,
// split 1:4 into 11,996), reference fixed. K^1: six boundary vertices evenly spaced (by index)
// along the face's boundary loop, fixed, and the nose tip (the vertex farthest from the loop's
// plane) in the middle, joined by six geodesics: six triangles, 1:4 refined twice (96 cells at
// level 3). The faces share their connectivity, so the landmarks are the same vertex indices on
// both.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <map>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "correspond/cell_complex.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/shortest_path.h"
#include "match/cell_areas.h"
#include "match/embedded_complex.h"
#include "match/minimise.h"
#include "match/multilevel.h"
#include "mesh/mesh_io.h"
#include "population/population.h"

namespace {

using ssm::geodesic::SurfacePoint;

struct Cap {
  ssm::cranio::Instance inst;
  ssm::geodesic::GeodesicMesh geo;
  ssm::geodesic::ShortestPath paths;
  std::vector<SurfacePoint> points;
};

struct MatchFixture {
  ssm::correspond::CellComplex complex;
  Cap caps[2];
  MatchFixture() {
    ssm::Diagnostics diag;
    const std::string path =
        std::string(SSM_SOURCE_DIR) + "/data/complexes/infant-neurocranium-sutures.json";
    if (ssm::correspond::read_complex_json(path.c_str(), &complex, diag) != ssm::Status::kOk) {
      std::abort();
    }
    ssm::cranio::PopulationOptions options;
    options.min_frequency = 16;
    options.max_frequency = 22;
    for (uint32_t i = 0; i < 2; ++i) {
      Cap& cap = caps[i];
      ssm::cranio::InstanceParameters params;
      if (ssm::cranio::sample_instance_parameters(options, i + 1, &params, diag) !=
              ssm::Status::kOk ||
          ssm::cranio::generate_instance(options, params, &cap.inst, diag) != ssm::Status::kOk ||
          cap.geo.build(cap.inst.mesh.view(), diag) != ssm::Status::kOk ||
          cap.paths.create(cap.geo, diag) != ssm::Status::kOk) {
        std::abort();
      }
      for (const std::string& name : complex.vertices) {
        int32_t vertex = -1;
        for (const auto& l : cap.inst.landmarks) {
          if (l.name == name) vertex = l.vertex;
        }
        if (vertex < 0) std::abort();
        cap.points.push_back(SurfacePoint::vertex(static_cast<uint32_t>(vertex)));
      }
    }
  }
};

MatchFixture& fixture() {
  static MatchFixture f;
  return f;
}

void cell_areas(benchmark::State& state, bool star) {
  MatchFixture& f = fixture();
  Cap& cap = f.caps[0];
  ssm::Diagnostics diag;
  const uint32_t bregma = static_cast<uint32_t>(f.complex.vertex_index("bregma"));
  // Two embeddings: bregma at its landmark and at the centre of a face two rings away.
  ssm::match::EmbeddedComplex emb[2];
  ssm::match::CellAreas areas[2];
  if (ssm::match::embed_complex(cap.geo, f.complex, cap.points, cap.paths, &emb[0], diag) !=
      ssm::Status::kOk) {
    std::abort();
  }
  uint32_t face = cap.geo.vertex_faces(cap.points[bregma].index)[0];
  for (int step = 0; step < 2; ++step)
    face = ssm::geodesic::GeodesicMesh::face_of(cap.geo.twin(3 * face + 1));
  emb[1] = emb[0];
  emb[1].points[bregma] = SurfacePoint::in_face(face, 1.0 / 3, 1.0 / 3, 1.0 / 3);
  if (ssm::match::update_vertex_edges(emb[1], bregma, cap.paths, diag) != ssm::Status::kOk) {
    std::abort();
  }
  for (int i = 0; i < 2; ++i) {
    if (ssm::match::compute_cell_areas(emb[i], &areas[i], diag) != ssm::Status::kOk) std::abort();
  }
  size_t i = 0;
  ssm::match::CellAreas work;
  for (auto _ : state) {
    const size_t to = ++i % 2;
    ssm::Status st;
    if (star) {
      state.PauseTiming();
      work = areas[1 - to];
      state.ResumeTiming();
      st = ssm::match::update_cell_areas(emb[to], bregma, &work, diag);
    } else {
      st = ssm::match::compute_cell_areas(emb[to], &work, diag);
    }
    if (st != ssm::Status::kOk) std::abort();
    benchmark::DoNotOptimize(work.cell_area.data());
  }
  state.counters["faces"] = static_cast<double>(cap.geo.face_count());
  state.counters["recut_faces"] = static_cast<double>(work.recut_faces);
}

void vertex_geodesics(benchmark::State& state, bool trees) {
  MatchFixture& f = fixture();
  Cap& cap = f.caps[0];
  ssm::Diagnostics diag;
  const uint32_t bregma = static_cast<uint32_t>(f.complex.vertex_index("bregma"));
  ssm::match::EmbeddedComplex emb;
  if (ssm::match::embed_complex(cap.geo, f.complex, cap.points, cap.paths, &emb, diag) !=
      ssm::Status::kOk) {
    std::abort();
  }
  // Trial points: centres of the faces of a walk from bregma's first face, 72 of them (faces
  // revisited when the walk turns back).
  std::vector<SurfacePoint> trial;
  uint32_t face = cap.geo.vertex_faces(cap.points[bregma].index)[0];
  for (int k = 0; k < 72; ++k) {
    trial.push_back(SurfacePoint::in_face(face, 1.0 / 3, 1.0 / 3, 1.0 / 3));
    if (k % 9 == 8) {
      const uint32_t tw = cap.geo.twin(3 * face + static_cast<uint32_t>(k / 9 % 3));
      if (tw != ssm::geodesic::kNone) face = ssm::geodesic::GeodesicMesh::face_of(tw);
    }
  }
  double length = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    ssm::match::GeodesicTrees pool;
    if (pool.create(cap.geo, ssm::match::max_pieces_at_a_vertex(f.complex), diag) !=
        ssm::Status::kOk) {
      std::abort();
    }
    state.ResumeTiming();
    for (const SurfacePoint& p : trial) {
      emb.points[bregma] = p;
      const ssm::Status st = trees ? ssm::match::update_vertex_edges(emb, bregma, pool, diag)
                                   : ssm::match::update_vertex_edges(emb, bregma, cap.paths, diag);
      if (st != ssm::Status::kOk) std::abort();
      length = ssm::match::total_length(emb);
    }
  }
  state.counters["L_last"] = length;
}

void sweep(benchmark::State& state, bool incremental, bool trees = false) {
  MatchFixture& f = fixture();
  ssm::Diagnostics diag;
  for (auto _ : state) {
    state.PauseTiming();
    ssm::match::EmbeddedComplex emb[2];
    ssm::match::CellAreas areas[2];
    ssm::match::MatchSurface surface[2];
    for (int s = 0; s < 2; ++s) {
      Cap& cap = f.caps[s];
      if (ssm::match::embed_complex(cap.geo, f.complex, cap.points, cap.paths, &emb[s], diag) !=
              ssm::Status::kOk ||
          ssm::match::compute_cell_areas(emb[s], &areas[s], diag) != ssm::Status::kOk) {
        std::abort();
      }
      surface[s].embedded = &emb[s];
      surface[s].areas = &areas[s];
      surface[s].paths = &cap.paths;
    }
    ssm::match::MinimiseOptions options;
    options.sigma = ssm::match::AreaSigma::kFlat;
    options.cg_iterations = 1;
    options.max_sweeps = 1;
    options.h_min = 1e-6;
    options.incremental_areas = incremental;
    options.incremental_geodesics = trees;
    ssm::match::MinimiseReport report;
    state.ResumeTiming();
    if (ssm::match::minimise_stretching(surface[0], surface[1], options, &report, diag) !=
        ssm::Status::kOk) {
      std::abort();
    }
    state.counters["F_before"] = report.initial;
    state.counters["F_after"] = report.final;
    state.counters["moves"] = static_cast<double>(report.moves);
  }
  state.counters["faces"] = static_cast<double>(f.caps[0].geo.face_count());
}

// Every triangle split into four at its edge midpoints (the surface unchanged, the old vertices
// keep their indices): the 3k-triangle faces are too coarse for 96 geodesic cells (two curves of
// a level-3 cell then touch at a mesh vertex).
ssm::TriangleMesh split_one_to_four(const ssm::TriangleMesh& in) {
  ssm::TriangleMesh out;
  out.positions = in.positions;
  std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
  auto midpoint = [&](uint32_t a, uint32_t b) {
    const auto key = std::minmax(a, b);
    const auto found = mid.find(key);
    if (found != mid.end()) return found->second;
    const uint32_t id = static_cast<uint32_t>(out.positions.size() / 3);
    for (int c = 0; c < 3; ++c) {
      out.positions.push_back(0.5f * (in.positions[3 * a + c] + in.positions[3 * b + c]));
    }
    mid.emplace(key, id);
    return id;
  };
  for (size_t f = 0; f < in.triangles.size(); f += 3) {
    const uint32_t a = in.triangles[f], b = in.triangles[f + 1], c = in.triangles[f + 2];
    const uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    out.triangles.insert(out.triangles.end(), {a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca});
  }
  return out;
}

void face_pair(benchmark::State& state, bool trees) {
  ssm::Diagnostics diag;
  const std::string dir = std::string(SSM_SOURCE_DIR) + "/tests/data/scalismo-faces/";
  ssm::TriangleMesh mesh[2];
  ssm::geodesic::GeodesicMesh geo[2];
  ssm::geodesic::ShortestPath paths[2];
  const char* names[2] = {"01.stl", "02.stl"};
  for (int s = 0; s < 2; ++s) {
    ssm::TriangleMesh raw;
    if (ssm::read_mesh((dir + names[s]).c_str(), &raw, diag) != ssm::Status::kOk) std::abort();
    mesh[s] = split_one_to_four(raw);
    if (geo[s].build(mesh[s].view(), diag) != ssm::Status::kOk ||
        paths[s].create(geo[s], diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "%s\n", diag.message());
      std::abort();
    }
  }
  // The boundary loop of the reference (boundary half-edges have no twin), walked in its own
  // direction (interior on the left).
  const ssm::geodesic::GeodesicMesh& g = geo[0];
  std::vector<uint32_t> out_of(g.vertex_count(), ssm::geodesic::kNone);
  for (uint32_t h = 0; h < 3 * g.face_count(); ++h) {
    if (g.twin(h) == ssm::geodesic::kNone) out_of[g.origin(h)] = h;
  }
  std::vector<uint32_t> loop;
  uint32_t first = 0;
  while (out_of[first] == ssm::geodesic::kNone) ++first;
  for (uint32_t v = first; loop.size() < g.vertex_count();) {
    loop.push_back(v);
    v = g.target(out_of[v]);
    if (v == first) break;
  }
  Eigen::Vector3d centre = Eigen::Vector3d::Zero(), normal = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < loop.size(); ++i) {
    const Eigen::Vector3d a = g.position(loop[i]), b = g.position(loop[(i + 1) % loop.size()]);
    centre += a / static_cast<double>(loop.size());
    normal += a.cross(b);  // Newell
  }
  normal.normalize();
  uint32_t nose = 0;
  double farthest = -1.0;
  for (uint32_t v = 0; v < g.vertex_count(); ++v) {
    const double d = std::abs((g.position(v) - centre).dot(normal));
    if (out_of[v] == ssm::geodesic::kNone && d > farthest) {
      farthest = d;
      nose = v;
    }
  }
  ssm::correspond::CellComplex k;
  std::vector<SurfacePoint> points;
  const int n = 6;
  // The first boundary vertex 24 steps along the loop from its lowest-numbered vertex: with
  // offsets 0, 4, 8, 16, 40, 60 two curves touch at a mesh vertex on some level (Def. 3.1), on
  // level 1 two spokes near the nose, on level 3 two refined curves.
  const size_t kOffset = 24;
  for (int i = 0; i < n; ++i) {
    k.vertices.push_back("B" + std::to_string(i));
    points.push_back(SurfacePoint::vertex(
        loop[(kOffset + loop.size() * static_cast<size_t>(i) / n) % loop.size()]));
  }
  k.vertices.push_back("N");
  points.push_back(SurfacePoint::vertex(nose));
  for (int i = 0; i < n; ++i) {
    ssm::correspond::ComplexEdge e;
    e.a = static_cast<uint32_t>(i);
    e.b = static_cast<uint32_t>((i + 1) % n);
    e.boundary = true;
    e.name = "B" + std::to_string(i) + "B" + std::to_string((i + 1) % n);
    k.edges.push_back(e);
  }
  for (int i = 0; i < n; ++i) {
    ssm::correspond::ComplexEdge e;
    e.a = n;
    e.b = static_cast<uint32_t>(i);
    e.name = "NB" + std::to_string(i);
    k.edges.push_back(e);
  }
  for (int i = 0; i < n; ++i) {
    k.cells.push_back({"T" + std::to_string(i), {i + 1, -(n + 1 + (i + 1) % n), n + 1 + i}});
  }
  ssm::match::MultilevelOptions options;
  options.levels = 3;
  options.fixed_side = 0;
  options.minimise.sigma = ssm::match::AreaSigma::kFlat;
  options.minimise.max_sweeps = 20;
  options.minimise.relative_change = 1e-4;
  options.minimise.h_min = 1e-5;
  options.minimise.incremental_geodesics = trees;
  const std::vector<SurfacePoint> start[2] = {points, points};
  const std::vector<uint8_t> fixed[2] = {{}, std::vector<uint8_t>(points.size(), 1)};
  for (auto _ : state) {
    ssm::match::MultilevelResult result;
    for (int s = 0; s < 2; ++s) {
      result.sides[s].mesh = &geo[s];
      result.sides[s].paths = &paths[s];
    }
    if (ssm::match::minimise_multilevel(k, start, fixed, options, &result, diag) !=
        ssm::Status::kOk) {
      std::fprintf(stderr, "face pair: %s\n", diag.message());
      std::abort();
    }
    for (size_t l = 0; l < result.levels.size(); ++l) {
      const ssm::match::LevelReport& r = result.levels[l];
      const std::string level = "L" + std::to_string(l + 1) + "_";
      state.counters[level + "F_start"] = r.prolonged;
      state.counters[level + "F_end"] = r.minimise.final;
      state.counters[level + "sweeps"] = r.minimise.sweeps;
      state.counters[level + "seconds"] = r.seconds;
    }
    state.counters["cells"] = static_cast<double>(result.complexes.back()->cells.size());
  }
  state.counters["faces"] = static_cast<double>(geo[0].face_count());
}

void BM_CellAreasFull(benchmark::State& state) { cell_areas(state, false); }
void BM_CellAreasStar(benchmark::State& state) { cell_areas(state, true); }
void BM_SweepFull(benchmark::State& state) { sweep(state, false); }
void BM_SweepStar(benchmark::State& state) { sweep(state, true); }
void BM_SweepStarTrees(benchmark::State& state) { sweep(state, true, true); }
void BM_VertexGeodesicsPlain(benchmark::State& state) { vertex_geodesics(state, false); }
void BM_VertexGeodesicsTrees(benchmark::State& state) { vertex_geodesics(state, true); }

BENCHMARK(BM_CellAreasFull)->Name("match/cell_areas/full")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CellAreasStar)->Name("match/cell_areas/star")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SweepFull)->Name("match/sweep/full")->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_SweepStar)->Name("match/sweep/star")->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_SweepStarTrees)
    ->Name("match/sweep/star_trees")
    ->Unit(benchmark::kSecond)
    ->Iterations(1);
void BM_FacePairTrees(benchmark::State& state) { face_pair(state, true); }
void BM_FacePairPlain(benchmark::State& state) { face_pair(state, false); }
BENCHMARK(BM_FacePairTrees)
    ->Name("match/face_pair/level3")
    ->Unit(benchmark::kSecond)
    ->Iterations(1);
BENCHMARK(BM_FacePairPlain)
    ->Name("match/face_pair/level3_plain")
    ->Unit(benchmark::kSecond)
    ->Iterations(1);
BENCHMARK(BM_VertexGeodesicsPlain)
    ->Name("match/vertex_geodesics/plain")
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_VertexGeodesicsTrees)
    ->Name("match/vertex_geodesics/trees")
    ->Unit(benchmark::kMillisecond);

}  // namespace
