#include "cranio_model/default_model.h"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>

#include "core/result.h"
#include "core/thread_pool.h"
#include "correspond/correspond_population.h"
#include "query/heap_scene.h"
#include "query/query_device.h"

namespace ssm::cranio_model {
namespace {

struct Generation {
  const cranio::PopulationOptions* options;
  std::vector<cranio::Instance>* instances;
  std::vector<Status> status;
  std::vector<std::string> error;
};

void generate_range(void* user, size_t begin, size_t end, unsigned /*worker*/) {
  auto* g = static_cast<Generation*>(user);
  for (size_t i = begin; i < end; ++i) {
    Diagnostics diag;
    cranio::InstanceParameters parameters;
    g->status[i] = cranio::sample_instance_parameters(*g->options, static_cast<uint32_t>(i),
                                                      &parameters, diag);
    if (g->status[i] == Status::kOk) {
      g->status[i] = cranio::generate_instance(*g->options, parameters, &(*g->instances)[i], diag);
    }
    if (g->status[i] != Status::kOk) g->error[i] = diag.message();
  }
}

// The reference instance's named landmarks on its cut mesh: complex vertices exactly, the
// other on-surface landmarks as the closest surface point (triangle + barycentric weights).
Status model_landmarks(const correspond::CellComplex& complex,
                       const correspond::Decomposition& reference, const cranio::Instance& instance,
                       std::vector<model::Landmark>* out, Diagnostics& diag) {
  query::QueryDevice device;
  query::HeapScene scene;
  const TriangleMesh& cut = reference.mesh;
  SSM_TRY(device.create(1, diag));
  SSM_TRY(scene.build(device, cut.positions.data(), static_cast<uint32_t>(cut.vertex_count()),
                      cut.triangles, diag));
  for (size_t k = 0; k < complex.vertices.size(); ++k) {
    model::Landmark landmark;
    landmark.name = complex.vertices[k];
    landmark.kind = model::LandmarkKind::kVertex;
    landmark.element = reference.landmark_vertex[k];
    out->push_back(landmark);
  }
  for (const cranio::Landmark& source : instance.landmarks) {
    const bool in_complex = std::find(complex.vertices.begin(), complex.vertices.end(),
                                      source.name) != complex.vertices.end();
    if (in_complex || !source.on_surface) continue;  // sella is inside the skull
    const float p[3] = {static_cast<float>(source.position.x),
                        static_cast<float>(source.position.y),
                        static_cast<float>(source.position.z)};
    query::ClosestPoint hit;
    if (!scene.scene().closest_point(p, INFINITY, &hit)) {
      return diag.fail(Status::kInternal, "landmarks: no surface point for landmark %s",
                       source.name.c_str());
    }
    model::Landmark landmark;
    landmark.name = source.name;
    landmark.kind = model::LandmarkKind::kSurfacePoint;
    landmark.element = hit.triangle;
    landmark.barycentric[0] = 1.0f - hit.u - hit.v;
    landmark.barycentric[1] = hit.u;
    landmark.barycentric[2] = hit.v;
    out->push_back(landmark);
  }
  return Status::kOk;
}

}  // namespace

Status generate_healthy_population(const cranio::PopulationOptions& options, uint32_t count,
                                   unsigned threads, std::vector<cranio::Instance>* out,
                                   Diagnostics& diag) {
  out->assign(count, cranio::Instance{});
  Generation generation{&options, out, std::vector<Status>(count, Status::kOk),
                        std::vector<std::string>(count)};
  ThreadPool pool;
  SSM_TRY(pool.start(threads, diag));
  pool.parallel_for(count, 1, generate_range, &generation);
  pool.stop();
  for (uint32_t i = 0; i < count; ++i) {
    if (generation.status[i] != Status::kOk) {
      return diag.fail(generation.status[i], "instance %u: %s", i, generation.error[i].c_str());
    }
  }
  return Status::kOk;
}

Status complex_landmark_points(const correspond::CellComplex& complex,
                               const std::vector<cranio::Landmark>& landmarks,
                               const TriangleMesh& mesh,
                               std::vector<geodesic::SurfacePoint>* points, Diagnostics& diag) {
  points->clear();
  query::QueryDevice device;
  query::HeapScene scene;
  bool scene_built = false;
  for (const std::string& name : complex.vertices) {
    const cranio::Landmark* found = nullptr;
    for (const auto& landmark : landmarks) {
      if (landmark.name == name) found = &landmark;
    }
    if (found == nullptr) {
      return diag.fail(Status::kMalformed, "no landmark '%s' (the complex needs it)", name.c_str());
    }
    if (!found->on_surface) {
      return diag.fail(Status::kMalformed,
                       "landmark '%s' is not on the surface and cannot be a complex vertex",
                       name.c_str());
    }
    if (found->exact_vertex && found->vertex >= 0) {
      if (static_cast<size_t>(found->vertex) >= mesh.vertex_count()) {
        return diag.fail(Status::kMalformed,
                         "landmark '%s' names vertex %" PRId64 " but the mesh has %zu",
                         name.c_str(), found->vertex, mesh.vertex_count());
      }
      points->push_back(geodesic::SurfacePoint::vertex(static_cast<uint32_t>(found->vertex)));
      continue;
    }
    if (!scene_built) {
      if (device.create(1, diag) != Status::kOk ||
          scene.build(device, mesh.positions.data(), static_cast<uint32_t>(mesh.vertex_count()),
                      mesh.triangles, diag) != Status::kOk) {
        return diag.add_context("closest-point scene: ");
      }
      scene_built = true;
    }
    const float p[3] = {static_cast<float>(found->position.x),
                        static_cast<float>(found->position.y),
                        static_cast<float>(found->position.z)};
    query::ClosestPoint hit;
    if (!scene.scene().closest_point(p, INFINITY, &hit)) {
      return diag.fail(Status::kMalformed, "landmark '%s': no surface point found", name.c_str());
    }
    points->push_back(
        geodesic::SurfacePoint::in_face(hit.triangle, 1.0 - hit.u - hit.v, hit.u, hit.v));
  }
  return Status::kOk;
}

Status build_default_model(const correspond::CellComplex& complex, const DefaultModelRecipe& recipe,
                           unsigned threads, DefaultModel* out, Diagnostics& diag) {
  if (recipe.count < 10 || !(recipe.variance > 0 && recipe.variance <= 1)) {
    return diag.fail(Status::kInvalidArgument,
                     "default model recipe: count %u (at least 10), variance %g (in (0, 1])",
                     recipe.count, recipe.variance);
  }
  // 1. The healthy population.
  cranio::PopulationOptions population;
  population.seed = recipe.seed;
  population.min_frequency = recipe.min_frequency;
  population.max_frequency = recipe.max_frequency;
  std::vector<cranio::Instance> instances;
  SSM_TRY(generate_healthy_population(population, recipe.count, threads, &instances, diag));

  // 2. Correspondence from the landmarks only (the generator's ground truth is not used).
  std::vector<const TriangleMesh*> meshes(recipe.count);
  std::vector<std::vector<geodesic::SurfacePoint>> points(recipe.count);
  for (uint32_t i = 0; i < recipe.count; ++i) {
    meshes[i] = &instances[i].mesh;
    if (complex_landmark_points(complex, instances[i].landmarks, instances[i].mesh, &points[i],
                                diag) != Status::kOk) {
      return diag.add_context("instance %u: ", i);
    }
  }
  correspond::PopulationCorrespondenceOptions correspond_options;
  correspond_options.threads = threads;
  correspond::PopulationCorrespondence corresponded;
  size_t failed = 0;
  if (correspond::correspond_population(meshes, points, complex, correspond_options, &corresponded,
                                        diag, &failed) != Status::kOk) {
    return diag.add_context("instance %zu: ", failed);
  }
  const TriangleMesh& reference = corresponded.reference_mesh();
  const auto m = static_cast<Eigen::Index>(reference.vertex_count());

  // 3. GPA + PCA.
  out->shapes.assign(recipe.count, Eigen::Matrix3Xd());
  for (uint32_t i = 0; i < recipe.count; ++i) {
    out->shapes[i] =
        Eigen::Map<const Eigen::Matrix3Xf>(corresponded.resampled[i].data(), 3, m).cast<double>();
  }
  out->triangles = reference.triangles;
  model::BuildOptions build;
  build.builder = "ssmkit build-default-model";
  build.date = recipe.date;
  build.pca.variance_fraction = recipe.variance;
  char seed_text[32];
  std::snprintf(seed_text, sizeof seed_text, "%" PRIu64, recipe.seed);
  for (uint32_t i = 0; i < recipe.count; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "healthy_%04u", i);
    build.inputs.push_back(std::string(name) + " (synthetic, seed " + seed_text + ")");
  }
  model::ModelContents& contents = out->contents;
  contents = model::ModelContents{};
  SSM_TRY(
      model::build_model(out->shapes, reference.triangles, build, &contents, &out->build, diag));
  if (model_landmarks(complex, corresponded.decompositions[0], instances[0], &contents.landmarks,
                      diag) != Status::kOk) {
    return diag.add_context("landmarks: ");
  }
  for (size_t c = 0; c < complex.cells.size(); ++c) {
    model::Region region;
    region.name = complex.cells[c].name;
    region.vertices = corresponded.decompositions[0].patches[c].to_cut_vertex;
    std::sort(region.vertices.begin(), region.vertices.end());
    region.vertices.erase(std::unique(region.vertices.begin(), region.vertices.end()),
                          region.vertices.end());
    contents.regions.push_back(std::move(region));
  }
  contents.metadata.emplace_back("name", "infant-neurocranium");
  contents.metadata.emplace_back("data",
                                 "synthetic: ssmkit population (docs/cranio-population.md)");
  contents.metadata.emplace_back("population_seed", seed_text);
  contents.metadata.emplace_back("population_count", std::to_string(recipe.count));
  contents.metadata.emplace_back("correspondence",
                                 "consistent decomposition along geodesic cuts + mean-value "
                                 "parameterization (thesis Sec. 2.6)");
  contents.metadata.emplace_back("complex", recipe.complex_name);
  out->seconds_decompose = corresponded.seconds_decompose;
  out->seconds_parameterize = corresponded.seconds_parameterize;
  out->seconds_map = corresponded.seconds_map;
  return Status::kOk;
}

}  // namespace ssm::cranio_model
