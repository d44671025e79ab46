// Every exported function of libssm.so driven with what a careless caller passes: NULL for each
// pointer, NaN / inf / huge numbers, wrong struct_size (0, 1, huge), wrong counts and sizes,
// and stale handles (closed, destroyed context, context re-created in the same block, made-up
// values, the wrong kind). Each call must return the documented status, with a message that
// names the function and the argument, and must not crash. The list of covered functions is
// checked against libssm.so's export table, so a new export without cases fails here.
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "fit/head_model.h"
#include "ssm/ssm.h"
#include "support/analytic_meshes.h"

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

struct Case {
  std::string function;
  std::string what;
  std::function<ssm_status()> call;
  ssm_status expected;
  std::string needle;  // must appear in the message (with the function's name)
};

// The C ABI's objects, live and stale, that the cases use.
struct World {
  ssm::fit::testing::HeadModel head = ssm::fit::testing::head_model(true);
  ssm::test::SimpleMesh mesh = ssm::test::icosphere(2);
  std::vector<unsigned char> block, old_block;
  ssm_context* context = nullptr;
  ssm_model* model = nullptr;
  ssm_scene* scene = nullptr;
  ssm_scene* open_scene = nullptr;  // not closed: signed queries are unsupported on it
  // Stale handles.
  ssm_model* closed_model = nullptr;
  ssm_scene* destroyed_scene = nullptr;
  ssm_context* destroyed_context = nullptr;  // its block then holds a new context
  ssm_model* orphan_model = nullptr;         // its context was destroyed
  ssm_scene* orphan_scene = nullptr;
  std::vector<unsigned char> garbage = std::vector<unsigned char>(4096, 0x5a);
  uint32_t m = 0, d = 0;

  World() {
    m = head.view.point_count;
    d = head.view.mode_count;
    ssm_context_options options;
    ssm_context_options_default(&options);
    options.arena_bytes = size_t{96} << 20;
    options.thread_count = 2;
    size_t bytes = 0;
    ssm_context_memory_required(&options, &bytes);
    block.resize(bytes);
    // A context whose handles all go stale, then a new context in the same block.
    EXPECT_EQ(ssm_context_create(block.data(), bytes, &options, &destroyed_context), SSM_OK);
    EXPECT_EQ(
        ssm_model_open(destroyed_context, head.bytes.data(), head.bytes.size(), &orphan_model),
        SSM_OK);
    orphan_scene = scene_in(destroyed_context, mesh);
    EXPECT_EQ(ssm_context_destroy(destroyed_context), SSM_OK);
    EXPECT_EQ(ssm_context_create(block.data(), bytes, &options, &context), SSM_OK);
    EXPECT_EQ(ssm_model_open(context, head.bytes.data(), head.bytes.size(), &closed_model), SSM_OK);
    EXPECT_EQ(ssm_model_close(closed_model), SSM_OK);
    destroyed_scene = scene_in(context, mesh);
    EXPECT_EQ(ssm_scene_destroy(destroyed_scene), SSM_OK);
    ssm_model_open_options open_options;
    ssm_model_open_options_default(&open_options);
    EXPECT_EQ(ssm_model_open_with_options(context, head.bytes.data(), head.bytes.size(),
                                          &open_options, &model),
              SSM_OK)
        << ssm_last_error(context);
    scene = scene_in(context, mesh);
    auto open_mesh = mesh;
    open_mesh.triangles.resize(open_mesh.triangles.size() - 3);
    open_scene = scene_in(context, open_mesh);
  }
  ~World() { ssm_context_destroy(context); }

  static ssm_scene* scene_in(ssm_context* c, const ssm::test::SimpleMesh& mesh) {
    ssm_scene* s = nullptr;
    EXPECT_EQ(ssm_scene_create(c, mesh.positions.data(), mesh.vertex_count(), mesh.triangles.data(),
                               mesh.triangle_count(), nullptr, &s),
              SSM_OK)
        << ssm_last_error(c);
    return s;
  }
  ssm_model* fake_model() { return reinterpret_cast<ssm_model*>(garbage.data()); }
  ssm_scene* fake_scene() { return reinterpret_cast<ssm_scene*>(garbage.data()); }
  ssm_context* fake_context() { return reinterpret_cast<ssm_context*>(garbage.data()); }
};

// Stale and NULL handles for a function taking one handle of type H.
template <typename H>
void add_handle_cases(std::vector<Case>& cases, const std::string& function,
                      const std::string& name, const std::vector<std::pair<std::string, H*>>& bad,
                      std::function<ssm_status(H*)> call) {
  cases.push_back({function, name + " NULL", [=] { return call(nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   name + " is NULL"});
  for (const auto& [what, handle] : bad) {
    H* h = handle;
    cases.push_back(
        {function, name + " " + what, [=] { return call(h); }, SSM_ERROR_INVALID_HANDLE, name});
  }
}

std::vector<std::string> exported_functions() {
  Dl_info info{};
  EXPECT_NE(dladdr(reinterpret_cast<void*>(&ssm_version), &info), 0);
  const std::string command =
      std::string("nm -D --defined-only '") + info.dli_fname + "' | awk '$2 == \"T\" {print $3}'";
  std::vector<std::string> names;
  FILE* pipe = popen(command.c_str(), "r");
  EXPECT_NE(pipe, nullptr);
  if (pipe == nullptr) return names;
  char line[256];
  while (std::fgets(line, sizeof line, pipe) != nullptr) {
    std::string name(line);
    while (!name.empty() && (name.back() == '\n' || name.back() == '\r')) name.pop_back();
    const size_t at = name.find('@');
    if (at != std::string::npos) name.resize(at);
    if (!name.empty()) names.push_back(name);
  }
  pclose(pipe);
  return names;
}

TEST(AbiMisuse, EveryExportedFunctionRefusesBadArgumentsByName) {
  World w;
  std::vector<Case> cases;
  const std::vector<std::pair<std::string, ssm_model*>> bad_models = {
      {"closed", w.closed_model},
      {"of a destroyed context", w.orphan_model},
      {"made up", w.fake_model()},
      {"a scene handle", reinterpret_cast<ssm_model*>(w.scene)},
      {"a context handle", reinterpret_cast<ssm_model*>(w.context)}};
  const std::vector<std::pair<std::string, ssm_scene*>> bad_scenes = {
      {"destroyed", w.destroyed_scene},
      {"of a destroyed context", w.orphan_scene},
      {"made up", w.fake_scene()},
      {"a model handle", reinterpret_cast<ssm_scene*>(w.model)}};
  const std::vector<std::pair<std::string, ssm_context*>> bad_contexts = {
      {"destroyed (block re-used)", w.destroyed_context},
      {"made up", w.fake_context()},
      {"a model handle", reinterpret_cast<ssm_context*>(w.model)}};
  const uint32_t m = w.m, d = w.d;
  std::vector<float> weights(d), vertices(3 * size_t{m}), sd(m), points(3 * size_t{m});
  std::vector<uint32_t> ids(m);
  for (uint32_t i = 0; i < m; ++i) ids[i] = i;
  ssm_similarity identity = {1, {1, 0, 0, 0, 1, 0, 0, 0, 1}, {0, 0, 0}};
  const double skin[3] = {127, 152, 84};
  ssm_memory_usage usage{};
  ssm_model_properties properties{};
  ssm_landmark landmark{};
  ssm_scene_info scene_info{};
  ssm_scene_memory scene_memory{};
  ssm_surface_distance_report report{};
  ssm_template_result template_result{};
  ssm_fit_result fit_result{};
  ssm_projection projection{};
  const char* key = nullptr;
  const char* value = nullptr;
  const uint32_t* region = nullptr;
  size_t count = 0;
  uint32_t crc = 0;
  size_t bytes = 0;
  float q[3] = {0, 0, 3}, dir[3] = {0, 0, -1}, out_t[8];
  uint32_t out_tri[8];
  ssm_context* out_context = nullptr;
  ssm_model* out_model = nullptr;
  ssm_scene* out_scene = nullptr;
  const auto& mesh = w.mesh;
  const auto& head = w.head;
  ssm_context* c = w.context;
  ssm_model* model = w.model;
  ssm_scene* scene = w.scene;

  // Struct sizes callers get wrong, for the options / output structs.
  const size_t bad_sizes[] = {0, 1, size_t{1} << 40};
  const auto sized = [](auto s, size_t size) {
    s.struct_size = size;
    return s;
  };

  // ---- status, version, errors ----
  cases.push_back({"ssm_version", "no arguments",
                   [] { return ssm_version() != 0 ? SSM_OK : SSM_ERROR_INTERNAL; }, SSM_OK, ""});
  cases.push_back({"ssm_version_string", "no arguments",
                   [] { return ssm_version_string()[0] != '\0' ? SSM_OK : SSM_ERROR_INTERNAL; },
                   SSM_OK, ""});
  for (const int code : {-1, static_cast<int>(SSM_STATUS_COUNT), INT_MAX, INT_MIN}) {
    cases.push_back({"ssm_status_name", "code " + std::to_string(code),
                     [code] {
                       return std::strcmp(ssm_status_name(static_cast<ssm_status>(code)),
                                          "SSM_STATUS_UNKNOWN") == 0
                                  ? SSM_OK
                                  : SSM_ERROR_INTERNAL;
                     },
                     SSM_OK, ""});
    cases.push_back({"ssm_status_str", "code " + std::to_string(code),
                     [code] {
                       return std::strcmp(ssm_status_str(static_cast<ssm_status>(code)),
                                          "unknown status") == 0
                                  ? SSM_OK
                                  : SSM_ERROR_INTERNAL;
                     },
                     SSM_OK, ""});
  }
  for (const auto& [what, handle] : bad_contexts) {
    ssm_context* h = handle;
    cases.push_back({"ssm_last_error", "context " + what,
                     [h] { return ssm_last_error(h) != nullptr ? SSM_OK : SSM_ERROR_INTERNAL; },
                     SSM_OK, ""});
  }
  cases.push_back({"ssm_last_error", "context NULL",
                   [] { return ssm_last_error(nullptr) != nullptr ? SSM_OK : SSM_ERROR_INTERNAL; },
                   SSM_OK, ""});
  cases.push_back({"ssm_crc32c", "out_crc NULL", [] { return ssm_crc32c("a", 1, 0, nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "out_crc is NULL"});
  cases.push_back({"ssm_crc32c", "data NULL, size 5",
                   [&] { return ssm_crc32c(nullptr, 5, 0, &crc); }, SSM_ERROR_NULL_ARGUMENT,
                   "data is NULL"});

  // ---- context ----
  cases.push_back({"ssm_context_options_default", "options NULL",
                   [] { return ssm_context_options_default(nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "options is NULL"});
  cases.push_back({"ssm_context_memory_required", "out_bytes NULL",
                   [] { return ssm_context_memory_required(nullptr, nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "out_bytes is NULL"});
  ssm_context_options context_options;
  ssm_context_options_default(&context_options);
  for (const size_t size : bad_sizes) {
    const ssm_context_options o = sized(context_options, size);
    cases.push_back({"ssm_context_memory_required", "struct_size " + std::to_string(size),
                     [o, &bytes] { return ssm_context_memory_required(&o, &bytes); },
                     SSM_ERROR_VERSION_MISMATCH, "struct_size"});
    std::vector<unsigned char>* block = &w.old_block;
    cases.push_back({"ssm_context_create", "struct_size " + std::to_string(size),
                     [o, block, &out_context] {
                       block->resize(1 << 16);
                       return ssm_context_create(block->data(), block->size(), &o, &out_context);
                     },
                     SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  }
  {
    ssm_context_options o = context_options;
    o.arena_bytes = SIZE_MAX;
    cases.push_back({"ssm_context_memory_required", "arena_bytes SIZE_MAX",
                     [o, &bytes] { return ssm_context_memory_required(&o, &bytes); },
                     SSM_ERROR_INVALID_ARGUMENT, "arena_bytes"});
    ssm_context_options level = context_options;
    int bad_level = 99;
    std::memcpy(&level.log_level, &bad_level, sizeof bad_level);
    cases.push_back({"ssm_context_memory_required", "log_level 99",
                     [level, &bytes] { return ssm_context_memory_required(&level, &bytes); },
                     SSM_ERROR_INVALID_ARGUMENT, "log_level"});
  }
  cases.push_back({"ssm_context_create", "out_context NULL",
                   [&] { return ssm_context_create(w.garbage.data(), 16, nullptr, nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "out_context is NULL"});
  cases.push_back({"ssm_context_create", "memory NULL",
                   [&] { return ssm_context_create(nullptr, 1 << 20, nullptr, &out_context); },
                   SSM_ERROR_NULL_ARGUMENT, "memory block is NULL"});
  cases.push_back(
      {"ssm_context_create", "memory_size too small",
       [&] { return ssm_context_create(w.garbage.data(), 4096, nullptr, &out_context); },
       SSM_ERROR_BUFFER_TOO_SMALL, "memory block of 4096 bytes"});
  add_handle_cases<ssm_context>(cases, "ssm_context_destroy", "context", bad_contexts,
                                [](ssm_context* h) { return ssm_context_destroy(h); });
  add_handle_cases<ssm_context>(cases, "ssm_clear_error", "context", bad_contexts,
                                [](ssm_context* h) { return ssm_clear_error(h); });
  add_handle_cases<ssm_context>(cases, "ssm_context_memory_usage", "context", bad_contexts,
                                [&](ssm_context* h) {
                                  usage.struct_size = sizeof usage;
                                  return ssm_context_memory_usage(h, &usage);
                                });
  cases.push_back({"ssm_context_memory_usage", "out_usage NULL",
                   [c] { return ssm_context_memory_usage(c, nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "out_usage is NULL"});
  for (const size_t size : {size_t{0}, size_t{1}}) {
    cases.push_back({"ssm_context_memory_usage", "struct_size " + std::to_string(size),
                     [c, size, &usage] {
                       usage.struct_size = size;
                       return ssm_context_memory_usage(c, &usage);
                     },
                     SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  }
  add_handle_cases<ssm_context>(
      cases, "ssm_context_set_log_callback", "context", bad_contexts, [](ssm_context* h) {
        return ssm_context_set_log_callback(h, nullptr, nullptr, SSM_LOG_OFF);
      });
  for (const int level : {-1, 5, INT_MAX}) {
    cases.push_back({"ssm_context_set_log_callback", "level " + std::to_string(level),
                     [c, level] {
                       ssm_log_level l;
                       std::memcpy(&l, &level, sizeof l);
                       return ssm_context_set_log_callback(c, nullptr, nullptr, l);
                     },
                     SSM_ERROR_INVALID_ARGUMENT, "level"});
  }

  // ---- scenes ----
  cases.push_back({"ssm_scene_options_default", "options NULL",
                   [] { return ssm_scene_options_default(nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "options is NULL"});
  ssm_scene_options scene_options;
  ssm_scene_options_default(&scene_options);
  add_handle_cases<ssm_context>(cases, "ssm_scene_memory_required", "context", bad_contexts,
                                [&](ssm_context* h) {
                                  scene_memory.struct_size = sizeof scene_memory;
                                  return ssm_scene_memory_required(h, 3, 1, nullptr, &scene_memory);
                                });
  cases.push_back({"ssm_scene_memory_required", "out_memory NULL",
                   [c] { return ssm_scene_memory_required(c, 3, 1, nullptr, nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "out_memory is NULL"});
  cases.push_back({"ssm_scene_memory_required", "out_memory struct_size 0",
                   [&] {
                     scene_memory.struct_size = 0;
                     return ssm_scene_memory_required(c, 3, 1, nullptr, &scene_memory);
                   },
                   SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  cases.push_back({"ssm_scene_memory_required", "counts UINT32_MAX",
                   [&] {
                     scene_memory.struct_size = sizeof scene_memory;
                     const ssm_status s = ssm_scene_memory_required(c, UINT32_MAX, UINT32_MAX,
                                                                    nullptr, &scene_memory);
                     // A size, not an allocation: must not wrap to a small number.
                     return s == SSM_OK && scene_memory.arena_bytes >= (size_t{1} << 36)
                                ? SSM_OK
                                : SSM_ERROR_INTERNAL;
                   },
                   SSM_OK, ""});
  for (const size_t size : bad_sizes) {
    const ssm_scene_options o = sized(scene_options, size);
    cases.push_back({"ssm_scene_create", "options struct_size " + std::to_string(size),
                     [&, o] {
                       return ssm_scene_create(c, mesh.positions.data(), mesh.vertex_count(),
                                               mesh.triangles.data(), mesh.triangle_count(), &o,
                                               &out_scene);
                     },
                     SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  }
  {
    ssm_scene_options o = scene_options;
    o.max_hits_per_ray = 0;
    cases.push_back({"ssm_scene_create", "max_hits_per_ray 0",
                     [&, o] {
                       return ssm_scene_create(c, mesh.positions.data(), mesh.vertex_count(),
                                               mesh.triangles.data(), mesh.triangle_count(), &o,
                                               &out_scene);
                     },
                     SSM_ERROR_INVALID_ARGUMENT, "max_hits_per_ray"});
  }
  add_handle_cases<ssm_context>(
      cases, "ssm_scene_create", "context", bad_contexts, [&](ssm_context* h) {
        return ssm_scene_create(h, mesh.positions.data(), mesh.vertex_count(),
                                mesh.triangles.data(), mesh.triangle_count(), nullptr, &out_scene);
      });
  cases.push_back({"ssm_scene_create", "out_scene NULL",
                   [&] {
                     return ssm_scene_create(c, mesh.positions.data(), mesh.vertex_count(),
                                             mesh.triangles.data(), mesh.triangle_count(), nullptr,
                                             nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "out_scene is NULL"});
  cases.push_back({"ssm_scene_create", "vertices NULL",
                   [&] {
                     return ssm_scene_create(c, nullptr, mesh.vertex_count(), mesh.triangles.data(),
                                             mesh.triangle_count(), nullptr, &out_scene);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "NULL"});
  cases.push_back({"ssm_scene_create", "triangles NULL",
                   [&] {
                     return ssm_scene_create(c, mesh.positions.data(), mesh.vertex_count(), nullptr,
                                             mesh.triangle_count(), nullptr, &out_scene);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "NULL"});
  for (const float bad : {kNaN, kInf, 1e30f}) {
    cases.push_back(
        {"ssm_scene_create", "vertex " + std::to_string(bad),
         [&, bad] {
           auto positions = mesh.positions;
           positions[4] = bad;
           return ssm_scene_create(c, positions.data(), mesh.vertex_count(), mesh.triangles.data(),
                                   mesh.triangle_count(), nullptr, &out_scene);
         },
         std::isfinite(bad) ? SSM_ERROR_INVALID_ARGUMENT : SSM_ERROR_NON_FINITE, "vertex 1"});
  }
  cases.push_back({"ssm_scene_create", "triangle index out of range",
                   [&] {
                     auto triangles = mesh.triangles;
                     triangles[7] = mesh.vertex_count();
                     return ssm_scene_create(c, mesh.positions.data(), mesh.vertex_count(),
                                             triangles.data(), mesh.triangle_count(), nullptr,
                                             &out_scene);
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "triangle 2"});
  add_handle_cases<ssm_scene>(cases, "ssm_scene_destroy", "scene", bad_scenes,
                              [](ssm_scene* h) { return ssm_scene_destroy(h); });
  add_handle_cases<ssm_scene>(cases, "ssm_scene_get_info", "scene", bad_scenes, [&](ssm_scene* h) {
    scene_info.struct_size = sizeof scene_info;
    return ssm_scene_get_info(h, &scene_info);
  });
  cases.push_back({"ssm_scene_get_info", "out_info NULL",
                   [scene] { return ssm_scene_get_info(scene, nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "out_info is NULL"});
  cases.push_back({"ssm_scene_get_info", "struct_size 1",
                   [&] {
                     scene_info.struct_size = 1;
                     return ssm_scene_get_info(scene, &scene_info);
                   },
                   SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  add_handle_cases<ssm_scene>(
      cases, "ssm_scene_closest_points", "scene", bad_scenes, [&](ssm_scene* h) {
        return ssm_scene_closest_points(h, q, 1, kInf, 0, nullptr, nullptr, nullptr, out_t);
      });
  cases.push_back({"ssm_scene_closest_points", "points NULL",
                   [&] {
                     return ssm_scene_closest_points(scene, nullptr, 1, kInf, 0, nullptr, nullptr,
                                                     nullptr, out_t);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "points is NULL"});
  for (const float bad : {kNaN, -1.0f}) {
    cases.push_back({"ssm_scene_closest_points", "max_distance " + std::to_string(bad),
                     [&, bad] {
                       return ssm_scene_closest_points(scene, q, 1, bad, 0, nullptr, nullptr,
                                                       nullptr, out_t);
                     },
                     SSM_ERROR_INVALID_ARGUMENT, "max_distance"});
  }
  for (const float bad : {kNaN, kInf, -kInf}) {
    cases.push_back({"ssm_scene_closest_points", "point " + std::to_string(bad),
                     [&, bad] {
                       const float p[3] = {0, bad, 0};
                       return ssm_scene_closest_points(scene, p, 1, kInf, 0, nullptr, nullptr,
                                                       nullptr, out_t);
                     },
                     SSM_ERROR_NON_FINITE, "point 0"});
  }
  cases.push_back({"ssm_scene_closest_points", "signed on an open mesh",
                   [&] {
                     return ssm_scene_closest_points(w.open_scene, q, 1, kInf, 1, nullptr, nullptr,
                                                     nullptr, out_t);
                   },
                   SSM_ERROR_UNSUPPORTED, "signed distances"});
  const auto ray_cases = [&](const std::string& function,
                             std::function<ssm_status(const float*, const float*)> call) {
    for (const float bad : {kNaN, kInf, 2e18f, -1e30f, std::numeric_limits<float>::max()}) {
      const ssm_status expected =
          std::isfinite(bad) ? SSM_ERROR_INVALID_ARGUMENT : SSM_ERROR_NON_FINITE;
      cases.push_back({function, "origin " + std::to_string(bad),
                       [=] {
                         const float o[3] = {0, bad, 3};
                         const float v[3] = {0, 0, -1};
                         return call(o, v);
                       },
                       expected, "ray 0 origin y"});
      cases.push_back({function, "direction " + std::to_string(bad),
                       [=] {
                         const float o[3] = {0, 0, 3};
                         const float v[3] = {0, 0, bad};
                         return call(o, v);
                       },
                       expected, "ray 0 direction z"});
    }
    cases.push_back({function, "direction zero",
                     [=] {
                       const float o[3] = {0, 0, 3};
                       const float v[3] = {0, 0, 0};
                       return call(o, v);
                     },
                     SSM_ERROR_INVALID_ARGUMENT, "ray direction 0 is zero"});
    cases.push_back({function, "origins NULL", [=] { return call(nullptr, dir); },
                     SSM_ERROR_NULL_ARGUMENT, "is NULL"});
    cases.push_back({function, "directions NULL", [=] { return call(q, nullptr); },
                     SSM_ERROR_NULL_ARGUMENT, "is NULL"});
  };
  add_handle_cases<ssm_scene>(
      cases, "ssm_scene_first_hits", "scene", bad_scenes, [&](ssm_scene* h) {
        return ssm_scene_first_hits(h, q, dir, 1, kInf, out_t, nullptr, nullptr, nullptr);
      });
  ray_cases("ssm_scene_first_hits", [&](const float* o, const float* v) {
    return ssm_scene_first_hits(scene, o, v, 1, kInf, out_t, out_tri, nullptr, nullptr);
  });
  for (const float bad : {kNaN, 0.0f, -1.0f}) {
    cases.push_back({"ssm_scene_first_hits", "t_far " + std::to_string(bad),
                     [&, bad] {
                       return ssm_scene_first_hits(scene, q, dir, 1, bad, out_t, nullptr, nullptr,
                                                   nullptr);
                     },
                     SSM_ERROR_INVALID_ARGUMENT, "t_far"});
  }
  add_handle_cases<ssm_scene>(cases, "ssm_scene_thickness", "scene", bad_scenes, [&](ssm_scene* h) {
    return ssm_scene_thickness(h, q, dir, 1, out_t, nullptr, nullptr);
  });
  ray_cases("ssm_scene_thickness", [&](const float* o, const float* v) {
    return ssm_scene_thickness(scene, o, v, 1, out_t, nullptr, nullptr);
  });
  cases.push_back({"ssm_scene_thickness", "out_thickness NULL",
                   [&] { return ssm_scene_thickness(scene, q, dir, 1, nullptr, nullptr, nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "out_thickness is NULL"});
  cases.push_back(
      {"ssm_scene_thickness", "open mesh",
       [&] { return ssm_scene_thickness(w.open_scene, q, dir, 1, out_t, nullptr, nullptr); },
       SSM_ERROR_UNSUPPORTED, "closed mesh"});
  add_handle_cases<ssm_scene>(cases, "ssm_scene_all_hits", "scene", bad_scenes, [&](ssm_scene* h) {
    return ssm_scene_all_hits(h, q, dir, out_t, out_tri, 8, &count);
  });
  ray_cases("ssm_scene_all_hits", [&](const float* o, const float* v) {
    return ssm_scene_all_hits(scene, o, v, out_t, out_tri, 8, &count);
  });
  cases.push_back({"ssm_scene_all_hits", "out_count NULL",
                   [&] { return ssm_scene_all_hits(scene, q, dir, out_t, out_tri, 8, nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "out_count is NULL"});
  cases.push_back({"ssm_scene_all_hits", "out_t NULL with capacity",
                   [&] { return ssm_scene_all_hits(scene, q, dir, nullptr, out_tri, 8, &count); },
                   SSM_ERROR_NULL_ARGUMENT, "out_t is NULL"});
  cases.push_back({"ssm_scene_all_hits", "capacity 0",
                   [&] { return ssm_scene_all_hits(scene, q, dir, out_t, out_tri, 0, &count); },
                   SSM_ERROR_BUFFER_TOO_SMALL, "capacity is 0"});
  for (const auto& [what, handle] : bad_scenes) {
    ssm_scene* h = handle;
    cases.push_back({"ssm_surface_distance", "a " + what,
                     [&, h] {
                       report.struct_size = sizeof report;
                       return ssm_surface_distance(h, scene, nullptr, nullptr, nullptr, nullptr,
                                                   &report);
                     },
                     SSM_ERROR_INVALID_HANDLE, "a"});
    cases.push_back({"ssm_surface_distance", "b " + what,
                     [&, h] {
                       report.struct_size = sizeof report;
                       return ssm_surface_distance(scene, h, nullptr, nullptr, nullptr, nullptr,
                                                   &report);
                     },
                     SSM_ERROR_INVALID_HANDLE, "b"});
  }
  cases.push_back({"ssm_surface_distance", "a NULL",
                   [&] {
                     return ssm_surface_distance(nullptr, scene, nullptr, nullptr, nullptr, nullptr,
                                                 &report);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "a is NULL"});
  cases.push_back({"ssm_surface_distance", "b NULL",
                   [&] {
                     return ssm_surface_distance(scene, nullptr, nullptr, nullptr, nullptr, nullptr,
                                                 &report);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "b is NULL"});
  cases.push_back({"ssm_surface_distance", "out_report NULL",
                   [&] {
                     return ssm_surface_distance(scene, scene, nullptr, nullptr, nullptr, nullptr,
                                                 nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "out_report is NULL"});
  cases.push_back({"ssm_surface_distance", "struct_size 0",
                   [&] {
                     report.struct_size = 0;
                     return ssm_surface_distance(scene, scene, nullptr, nullptr, nullptr, nullptr,
                                                 &report);
                   },
                   SSM_ERROR_VERSION_MISMATCH, "struct_size"});

  // ---- models ----
  cases.push_back({"ssm_model_open_options_default", "options NULL",
                   [] { return ssm_model_open_options_default(nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "options is NULL"});
  cases.push_back(
      {"ssm_model_memory_required", "out_bytes NULL",
       [&] { return ssm_model_memory_required(head.bytes.data(), head.bytes.size(), nullptr); },
       SSM_ERROR_NULL_ARGUMENT, "out_bytes is NULL"});
  cases.push_back({"ssm_model_memory_required", "data NULL",
                   [&] { return ssm_model_memory_required(nullptr, 100, &bytes); },
                   SSM_ERROR_NULL_ARGUMENT, "data is NULL"});
  for (const size_t size : {size_t{0}, size_t{1}, size_t{63}}) {
    cases.push_back(
        {"ssm_model_memory_required", "size " + std::to_string(size),
         [&, size] { return ssm_model_memory_required(head.bytes.data(), size, &bytes); },
         SSM_ERROR_MALFORMED, "ssm_model_memory_required"});
  }
  ssm_model_open_options open_options;
  ssm_model_open_options_default(&open_options);
  for (const size_t size : bad_sizes) {
    const ssm_model_open_options o = sized(open_options, size);
    cases.push_back({"ssm_model_memory_required_with_options",
                     "struct_size " + std::to_string(size),
                     [&, o] {
                       return ssm_model_memory_required_with_options(head.bytes.data(),
                                                                     head.bytes.size(), &o, &bytes);
                     },
                     SSM_ERROR_VERSION_MISMATCH, "struct_size"});
    cases.push_back({"ssm_model_open_with_options", "struct_size " + std::to_string(size),
                     [&, o] {
                       return ssm_model_open_with_options(c, head.bytes.data(), head.bytes.size(),
                                                          &o, &out_model);
                     },
                     SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  }
  cases.push_back({"ssm_model_memory_required_with_options", "out_bytes NULL",
                   [&] {
                     return ssm_model_memory_required_with_options(
                         head.bytes.data(), head.bytes.size(), nullptr, nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "out_bytes is NULL"});
  add_handle_cases<ssm_context>(
      cases, "ssm_model_open", "context", bad_contexts, [&](ssm_context* h) {
        return ssm_model_open(h, head.bytes.data(), head.bytes.size(), &out_model);
      });
  add_handle_cases<ssm_context>(cases, "ssm_model_open_with_options", "context", bad_contexts,
                                [&](ssm_context* h) {
                                  return ssm_model_open_with_options(
                                      h, head.bytes.data(), head.bytes.size(), nullptr, &out_model);
                                });
  cases.push_back({"ssm_model_open", "out_model NULL",
                   [&] { return ssm_model_open(c, head.bytes.data(), head.bytes.size(), nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "out_model is NULL"});
  cases.push_back({"ssm_model_open", "data NULL",
                   [&] { return ssm_model_open(c, nullptr, 100, &out_model); },
                   SSM_ERROR_NULL_ARGUMENT, "data is NULL"});
  cases.push_back(
      {"ssm_model_open", "size truncated",
       [&] { return ssm_model_open(c, head.bytes.data(), head.bytes.size() - 1, &out_model); },
       SSM_ERROR_MALFORMED, "ssm_model_open"});
  add_handle_cases<ssm_model>(cases, "ssm_model_close", "model", bad_models,
                              [](ssm_model* h) { return ssm_model_close(h); });
  add_handle_cases<ssm_model>(cases, "ssm_model_info", "model", bad_models, [&](ssm_model* h) {
    properties.struct_size = sizeof properties;
    return ssm_model_info(h, &properties);
  });
  cases.push_back({"ssm_model_info", "out_info NULL",
                   [model] { return ssm_model_info(model, nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "out_info is NULL"});
  for (const size_t size : {size_t{0}, size_t{1}}) {
    cases.push_back({"ssm_model_info", "struct_size " + std::to_string(size),
                     [&, size] {
                       properties.struct_size = size;
                       return ssm_model_info(model, &properties);
                     },
                     SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  }
  add_handle_cases<ssm_model>(cases, "ssm_model_metadata", "model", bad_models,
                              [&](ssm_model* h) { return ssm_model_metadata(h, 0, &key, &value); });
  cases.push_back({"ssm_model_metadata", "out_key NULL",
                   [&] { return ssm_model_metadata(model, 0, nullptr, &value); },
                   SSM_ERROR_NULL_ARGUMENT, "out_key is NULL"});
  cases.push_back({"ssm_model_metadata", "out_value NULL",
                   [&] { return ssm_model_metadata(model, 0, &key, nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "out_value is NULL"});
  cases.push_back({"ssm_model_metadata", "index UINT32_MAX",
                   [&] { return ssm_model_metadata(model, UINT32_MAX, &key, &value); },
                   SSM_ERROR_NOT_FOUND, "index 4294967295"});
  add_handle_cases<ssm_model>(cases, "ssm_model_landmark", "model", bad_models, [&](ssm_model* h) {
    landmark.struct_size = sizeof landmark;
    return ssm_model_landmark(h, 0, &landmark);
  });
  cases.push_back({"ssm_model_landmark", "out_landmark NULL",
                   [&] { return ssm_model_landmark(model, 0, nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "out_landmark is NULL"});
  cases.push_back({"ssm_model_landmark", "struct_size 0",
                   [&] {
                     landmark.struct_size = 0;
                     return ssm_model_landmark(model, 0, &landmark);
                   },
                   SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  cases.push_back({"ssm_model_landmark", "index UINT32_MAX",
                   [&] {
                     landmark.struct_size = sizeof landmark;
                     return ssm_model_landmark(model, UINT32_MAX, &landmark);
                   },
                   SSM_ERROR_NOT_FOUND, "index 4294967295"});
  add_handle_cases<ssm_model>(cases, "ssm_model_region", "model", bad_models, [&](ssm_model* h) {
    return ssm_model_region(h, 0, &key, &region, &count);
  });
  cases.push_back({"ssm_model_region", "out_name NULL",
                   [&] { return ssm_model_region(model, 0, nullptr, &region, &count); },
                   SSM_ERROR_NULL_ARGUMENT, "out_name is NULL"});
  cases.push_back({"ssm_model_region", "out_vertices NULL",
                   [&] { return ssm_model_region(model, 0, &key, nullptr, &count); },
                   SSM_ERROR_NULL_ARGUMENT, "out_vertices is NULL"});
  cases.push_back({"ssm_model_region", "out_count NULL",
                   [&] { return ssm_model_region(model, 0, &key, &region, nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "out_count is NULL"});
  cases.push_back({"ssm_model_region", "index UINT32_MAX",
                   [&] { return ssm_model_region(model, UINT32_MAX, &key, &region, &count); },
                   SSM_ERROR_NOT_FOUND, "index 4294967295"});
  uint32_t found = 0;
  double position[3] = {0, 0, 0};
  add_handle_cases<ssm_model>(
      cases, "ssm_model_find_landmark", "model", bad_models,
      [&](ssm_model* h) { return ssm_model_find_landmark(h, "nasion", &found); });
  cases.push_back({"ssm_model_find_landmark", "name NULL",
                   [&] { return ssm_model_find_landmark(model, nullptr, &found); },
                   SSM_ERROR_NULL_ARGUMENT, "name is NULL"});
  cases.push_back({"ssm_model_find_landmark", "out_index NULL",
                   [&] { return ssm_model_find_landmark(model, "nasion", nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "out_index is NULL"});
  cases.push_back({"ssm_model_find_landmark", "unknown name",
                   [&] { return ssm_model_find_landmark(model, "glabella?", &found); },
                   SSM_ERROR_NOT_FOUND, "no landmark named \"glabella?\""});
  add_handle_cases<ssm_model>(
      cases, "ssm_model_find_region", "model", bad_models,
      [&](ssm_model* h) { return ssm_model_find_region(h, "frontal", &found); });
  cases.push_back({"ssm_model_find_region", "name NULL",
                   [&] { return ssm_model_find_region(model, nullptr, &found); },
                   SSM_ERROR_NULL_ARGUMENT, "name is NULL"});
  cases.push_back({"ssm_model_find_region", "out_index NULL",
                   [&] { return ssm_model_find_region(model, "frontal", nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "out_index is NULL"});
  cases.push_back({"ssm_model_find_region", "unknown name",
                   [&] { return ssm_model_find_region(model, "", &found); }, SSM_ERROR_NOT_FOUND,
                   "no region named \"\""});
  add_handle_cases<ssm_model>(
      cases, "ssm_model_landmark_position", "model", bad_models, [&](ssm_model* h) {
        return ssm_model_landmark_position(h, 0, points.data(), points.size(), position);
      });
  cases.push_back(
      {"ssm_model_landmark_position", "vertices NULL",
       [&] { return ssm_model_landmark_position(model, 0, nullptr, points.size(), position); },
       SSM_ERROR_NULL_ARGUMENT, "vertices is NULL"});
  cases.push_back(
      {"ssm_model_landmark_position", "out_position NULL",
       [&] { return ssm_model_landmark_position(model, 0, points.data(), points.size(), nullptr); },
       SSM_ERROR_NULL_ARGUMENT, "out_position is NULL"});
  cases.push_back({"ssm_model_landmark_position", "index UINT32_MAX",
                   [&] {
                     return ssm_model_landmark_position(model, UINT32_MAX, points.data(),
                                                        points.size(), position);
                   },
                   SSM_ERROR_NOT_FOUND, "index 4294967295"});
  cases.push_back({"ssm_model_landmark_position", "vertex_float_count short",
                   [&] {
                     return ssm_model_landmark_position(model, 0, points.data(), points.size() - 1,
                                                        position);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "vertex_float_count"});
  add_handle_cases<ssm_model>(cases, "ssm_model_instance", "model", bad_models, [&](ssm_model* h) {
    return ssm_model_instance(h, nullptr, 0, nullptr, points.data(), points.size());
  });
  cases.push_back({"ssm_model_instance", "out_points NULL",
                   [&] { return ssm_model_instance(model, nullptr, 0, nullptr, nullptr, 0); },
                   SSM_ERROR_NULL_ARGUMENT, "out_points is NULL"});
  cases.push_back(
      {"ssm_model_instance", "weights NULL, weight_count 3",
       [&] { return ssm_model_instance(model, nullptr, 3, nullptr, points.data(), points.size()); },
       SSM_ERROR_NULL_ARGUMENT, "weights is NULL"});
  cases.push_back({"ssm_model_instance", "out_float_count too small",
                   [&] { return ssm_model_instance(model, nullptr, 0, nullptr, points.data(), 3); },
                   SSM_ERROR_BUFFER_TOO_SMALL, "ssm_model_instance"});
  cases.push_back({"ssm_model_instance", "weight_count > modes",
                   [&] {
                     std::vector<float> many(size_t{d} + 1);
                     return ssm_model_instance(model, many.data(), many.size(), nullptr,
                                               points.data(), points.size());
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "ssm_model_instance"});
  for (const float bad : {kNaN, kInf}) {
    cases.push_back({"ssm_model_instance", "weight " + std::to_string(bad),
                     [&, bad] {
                       std::vector<float> b(d, 0.0f);
                       b[0] = bad;
                       return ssm_model_instance(model, b.data(), b.size(), nullptr, points.data(),
                                                 points.size());
                     },
                     SSM_ERROR_NON_FINITE, "ssm_model_instance"});
  }
  for (const double bad : {std::nan(""), 0.0, -1.0, HUGE_VAL, 1e300}) {
    cases.push_back(
        {"ssm_model_instance", "scale " + std::to_string(bad),
         [&, bad] {
           ssm_similarity t = identity;
           t.scale = bad;
           return ssm_model_instance(model, nullptr, 0, &t, points.data(), points.size());
         },
         std::isnan(bad) || std::isinf(bad) ? SSM_ERROR_NON_FINITE : SSM_ERROR_INVALID_ARGUMENT,
         "scale"});
  }
  cases.push_back({"ssm_model_instance", "rotation not orthonormal",
                   [&] {
                     ssm_similarity t = identity;
                     t.rotation[0] = 2;
                     return ssm_model_instance(model, nullptr, 0, &t, points.data(), points.size());
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "rotation"});
  cases.push_back({"ssm_model_instance", "translation 1e300",
                   [&] {
                     ssm_similarity t = identity;
                     t.translation[2] = 1e300;
                     return ssm_model_instance(model, nullptr, 0, &t, points.data(), points.size());
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "translation"});
  cases.push_back({"ssm_model_project_options_default", "options NULL",
                   [] { return ssm_model_project_options_default(nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "options is NULL"});
  ssm_project_options project_options;
  ssm_model_project_options_default(&project_options);
  add_handle_cases<ssm_model>(cases, "ssm_model_project", "model", bad_models, [&](ssm_model* h) {
    return ssm_model_project(h, vertices.data(), nullptr, m, nullptr, weights.data(), d, nullptr);
  });
  cases.push_back({"ssm_model_project", "points NULL",
                   [&] {
                     return ssm_model_project(model, nullptr, nullptr, m, nullptr, weights.data(),
                                              d, nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "is NULL"});
  cases.push_back({"ssm_model_project", "out_weights NULL",
                   [&] {
                     return ssm_model_project(model, vertices.data(), nullptr, m, nullptr, nullptr,
                                              d, nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "is NULL"});
  cases.push_back({"ssm_model_project", "weight_count too small",
                   [&] {
                     return ssm_model_project(model, vertices.data(), nullptr, m, nullptr,
                                              weights.data(), d - 1, nullptr);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "weight_count"});
  cases.push_back({"ssm_model_project", "point_count too large without ids",
                   [&] {
                     std::vector<float> many(3 * (size_t{m} + 1));
                     return ssm_model_project(model, many.data(), nullptr, m + 1, nullptr,
                                              weights.data(), d, nullptr);
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "point"});
  cases.push_back({"ssm_model_project", "point id out of range",
                   [&] {
                     auto bad_ids = ids;
                     bad_ids[3] = m;
                     return ssm_model_project(model, vertices.data(), bad_ids.data(), m, nullptr,
                                              weights.data(), d, nullptr);
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "ssm_model_project"});
  for (const float bad : {kNaN, kInf}) {
    cases.push_back({"ssm_model_project", "point " + std::to_string(bad),
                     [&, bad] {
                       auto p = vertices;
                       p[5] = bad;
                       return ssm_model_project(model, p.data(), nullptr, m, nullptr,
                                                weights.data(), d, nullptr);
                     },
                     SSM_ERROR_NON_FINITE, "ssm_model_project"});
  }
  for (const size_t size : bad_sizes) {
    const ssm_project_options o = sized(project_options, size);
    cases.push_back({"ssm_model_project", "options struct_size " + std::to_string(size),
                     [&, o] {
                       return ssm_model_project(model, vertices.data(), nullptr, m, &o,
                                                weights.data(), d, nullptr);
                     },
                     SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  }
  cases.push_back({"ssm_model_project", "out_projection struct_size 0",
                   [&] {
                     projection.struct_size = 0;
                     return ssm_model_project(model, vertices.data(), nullptr, m, nullptr,
                                              weights.data(), d, &projection);
                   },
                   SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  {
    ssm_project_options o = project_options;
    int pose = 7;
    std::memcpy(&o.pose, &pose, sizeof pose);
    cases.push_back({"ssm_model_project", "pose 7",
                     [&, o] {
                       return ssm_model_project(model, vertices.data(), nullptr, m, &o,
                                                weights.data(), d, nullptr);
                     },
                     SSM_ERROR_INVALID_ARGUMENT, "pose"});
  }
  cases.push_back({"ssm_template_options_default", "options NULL",
                   [] { return ssm_template_options_default(nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "options is NULL"});
  ssm_template_options template_options;
  ssm_template_options_default(&template_options);
  add_handle_cases<ssm_model>(
      cases, "ssm_template_from_measurements", "model", bad_models, [&](ssm_model* h) {
        return ssm_template_from_measurements(h, skin, nullptr, weights.data(), d, nullptr, 0,
                                              nullptr, 0, nullptr);
      });
  cases.push_back({"ssm_template_from_measurements", "measurements_mm NULL",
                   [&] {
                     return ssm_template_from_measurements(model, nullptr, nullptr, weights.data(),
                                                           d, nullptr, 0, nullptr, 0, nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "measurements_mm is NULL"});
  cases.push_back({"ssm_template_from_measurements", "out_weights NULL",
                   [&] {
                     return ssm_template_from_measurements(model, skin, nullptr, nullptr, d,
                                                           nullptr, 0, nullptr, 0, nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "out_weights is NULL"});
  cases.push_back({"ssm_template_from_measurements", "weight_count 0",
                   [&] {
                     return ssm_template_from_measurements(model, skin, nullptr, weights.data(), 0,
                                                           nullptr, 0, nullptr, 0, nullptr);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "weight_count"});
  cases.push_back({"ssm_template_from_measurements", "vertex_float_count too small",
                   [&] {
                     return ssm_template_from_measurements(model, skin, nullptr, weights.data(), d,
                                                           vertices.data(), 3, nullptr, 0, nullptr);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "vertex_float_count"});
  cases.push_back({"ssm_template_from_measurements", "sd_count too small",
                   [&] {
                     return ssm_template_from_measurements(model, skin, nullptr, weights.data(), d,
                                                           nullptr, 0, sd.data(), 1, nullptr);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "sd_count"});
  cases.push_back({"ssm_template_from_measurements", "out_result struct_size 1",
                   [&] {
                     template_result.struct_size = 1;
                     return ssm_template_from_measurements(model, skin, nullptr, weights.data(), d,
                                                           nullptr, 0, nullptr, 0,
                                                           &template_result);
                   },
                   SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  for (const size_t size : bad_sizes) {
    const ssm_template_options o = sized(template_options, size);
    cases.push_back({"ssm_template_from_measurements",
                     "options struct_size " + std::to_string(size),
                     [&, o] {
                       return ssm_template_from_measurements(model, skin, &o, weights.data(), d,
                                                             nullptr, 0, nullptr, 0, nullptr);
                     },
                     SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  }
  for (const double bad : {std::nan(""), HUGE_VAL, 1e300, -5.0}) {
    cases.push_back({"ssm_template_from_measurements", "measurement " + std::to_string(bad),
                     [&, bad] {
                       const double mm[3] = {127, bad, 84};
                       return ssm_template_from_measurements(model, mm, nullptr, weights.data(), d,
                                                             nullptr, 0, nullptr, 0, nullptr);
                     },
                     std::isfinite(bad) ? SSM_ERROR_IMPLAUSIBLE : SSM_ERROR_NON_FINITE,
                     "ssm_template_from_measurements"});
  }
  cases.push_back({"ssm_measurement_count", "out_count NULL",
                   [] { return ssm_measurement_count(nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "out_count is NULL"});
  cases.push_back({"ssm_measurement_describe", "out_info NULL",
                   [] { return ssm_measurement_describe(0, nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "out_info is NULL"});
  for (const int32_t id : {-1, 6, INT32_MAX, INT32_MIN}) {
    cases.push_back({"ssm_measurement_describe", "id " + std::to_string(id),
                     [id] {
                       ssm_measurement_info info;
                       info.struct_size = sizeof info;
                       return ssm_measurement_describe(id, &info);
                     },
                     SSM_ERROR_NOT_FOUND, "id"});
  }
  for (const size_t size : {size_t{0}, size_t{1}}) {
    cases.push_back({"ssm_measurement_describe", "struct_size " + std::to_string(size),
                     [size] {
                       ssm_measurement_info info;
                       info.struct_size = size;
                       return ssm_measurement_describe(0, &info);
                     },
                     SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  }
  cases.push_back({"ssm_measurement_find", "name NULL",
                   [] {
                     int32_t id = 0;
                     return ssm_measurement_find(nullptr, &id);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "name is NULL"});
  cases.push_back({"ssm_measurement_find", "out_id NULL",
                   [] { return ssm_measurement_find("head_length", nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "out_id is NULL"});
  cases.push_back({"ssm_measurement_find", "unknown name",
                   [] {
                     int32_t id = 0;
                     return ssm_measurement_find("head_girth", &id);
                   },
                   SSM_ERROR_NOT_FOUND, "head_girth"});
  cases.push_back({"ssm_template_set_options_default", "options NULL",
                   [] { return ssm_template_set_options_default(nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "options is NULL"});
  ssm_template_set_options set_options;
  ssm_template_set_options_default(&set_options);
  const ssm_measurement_value readings[2] = {{SSM_MEASUREMENT_PORION_WIDTH, 127, 0},
                                             {SSM_MEASUREMENT_NASION_OCCIPUT, 152, 0}};
  add_handle_cases<ssm_model>(
      cases, "ssm_template_from_measurement_set", "model", bad_models, [&](ssm_model* h) {
        return ssm_template_from_measurement_set(h, readings, 2, nullptr, weights.data(), d,
                                                 nullptr, 0, nullptr, 0, nullptr);
      });
  cases.push_back({"ssm_template_from_measurement_set", "values NULL",
                   [&] {
                     return ssm_template_from_measurement_set(model, nullptr, 2, nullptr,
                                                              weights.data(), d, nullptr, 0,
                                                              nullptr, 0, nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "values is NULL"});
  cases.push_back({"ssm_template_from_measurement_set", "out_weights NULL",
                   [&] {
                     return ssm_template_from_measurement_set(model, readings, 2, nullptr, nullptr,
                                                              d, nullptr, 0, nullptr, 0, nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "out_weights is NULL"});
  for (const size_t count : {size_t{0}, size_t{1}, size_t{7}, SIZE_MAX}) {
    cases.push_back({"ssm_template_from_measurement_set", "value_count " + std::to_string(count),
                     [&, count] {
                       return ssm_template_from_measurement_set(model, readings, count, nullptr,
                                                                weights.data(), d, nullptr, 0,
                                                                nullptr, 0, nullptr);
                     },
                     SSM_ERROR_INVALID_ARGUMENT, "value_count"});
  }
  // With an age and sex a set may hold 0 or 1 readings, but no more than the registry's, and
  // values may be NULL only for none.
  ssm_template_set_options aged;
  ssm_template_set_options_default(&aged);
  aged.age_months = 20;
  aged.sex = SSM_SEX_MALE;
  cases.push_back({"ssm_template_from_measurement_set", "value_count 7 with an age",
                   [&] {
                     return ssm_template_from_measurement_set(model, readings, 7, &aged,
                                                              weights.data(), d, nullptr, 0,
                                                              nullptr, 0, nullptr);
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "value_count"});
  cases.push_back({"ssm_template_from_measurement_set", "values NULL for 1 reading with an age",
                   [&] {
                     return ssm_template_from_measurement_set(model, nullptr, 1, &aged,
                                                              weights.data(), d, nullptr, 0,
                                                              nullptr, 0, nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "values is NULL"});
  cases.push_back({"ssm_template_from_measurement_set", "weight_count 0",
                   [&] {
                     return ssm_template_from_measurement_set(model, readings, 2, nullptr,
                                                              weights.data(), 0, nullptr, 0,
                                                              nullptr, 0, nullptr);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "weight_count"});
  cases.push_back({"ssm_template_from_measurement_set", "vertex_float_count too small",
                   [&] {
                     return ssm_template_from_measurement_set(model, readings, 2, nullptr,
                                                              weights.data(), d, vertices.data(), 3,
                                                              nullptr, 0, nullptr);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "vertex_float_count"});
  cases.push_back({"ssm_template_from_measurement_set", "sd_count too small",
                   [&] {
                     return ssm_template_from_measurement_set(model, readings, 2, nullptr,
                                                              weights.data(), d, nullptr, 0,
                                                              sd.data(), 1, nullptr);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "sd_count"});
  cases.push_back({"ssm_template_from_measurement_set", "out_result struct_size 1",
                   [&] {
                     ssm_template_set_result result;
                     result.struct_size = 1;
                     return ssm_template_from_measurement_set(model, readings, 2, nullptr,
                                                              weights.data(), d, nullptr, 0,
                                                              nullptr, 0, &result);
                   },
                   SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  for (const size_t size : bad_sizes) {
    const ssm_template_set_options o = sized(set_options, size);
    cases.push_back(
        {"ssm_template_from_measurement_set", "options struct_size " + std::to_string(size),
         [&, o] {
           return ssm_template_from_measurement_set(model, readings, 2, &o, weights.data(), d,
                                                    nullptr, 0, nullptr, 0, nullptr);
         },
         SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  }
  {
    ssm_template_set_options o = set_options;
    o.head_frame = 2;
    cases.push_back({"ssm_template_from_measurement_set", "head_frame 2",
                     [&, o] {
                       return ssm_template_from_measurement_set(model, readings, 2, &o,
                                                                weights.data(), d, nullptr, 0,
                                                                nullptr, 0, nullptr);
                     },
                     SSM_ERROR_INVALID_ARGUMENT, "head_frame"});
  }
  for (const double bad : {std::nan(""), HUGE_VAL, 1e300, -5.0}) {
    cases.push_back(
        {"ssm_template_from_measurement_set", "value " + std::to_string(bad),
         [&, bad] {
           const ssm_measurement_value values[2] = {{SSM_MEASUREMENT_PORION_WIDTH, 127, 0},
                                                    {SSM_MEASUREMENT_HEAD_LENGTH, bad, 0}};
           return ssm_template_from_measurement_set(model, values, 2, nullptr, weights.data(), d,
                                                    nullptr, 0, nullptr, 0, nullptr);
         },
         std::isfinite(bad) ? SSM_ERROR_IMPLAUSIBLE : SSM_ERROR_NON_FINITE, "head_length"});
  }
  for (const int32_t id : {-1, 6, INT32_MAX}) {
    cases.push_back({"ssm_template_from_measurement_set", "id " + std::to_string(id),
                     [&, id] {
                       const ssm_measurement_value values[2] = {
                           {SSM_MEASUREMENT_PORION_WIDTH, 127, 0}, {id, 150, 0}};
                       return ssm_template_from_measurement_set(model, values, 2, nullptr,
                                                                weights.data(), d, nullptr, 0,
                                                                nullptr, 0, nullptr);
                     },
                     SSM_ERROR_INVALID_ARGUMENT, "unknown id"});
  }
  cases.push_back({"ssm_fit_options_default", "options NULL",
                   [] { return ssm_fit_options_default(nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "options is NULL"});
  ssm_fit_options fit_options;
  ssm_fit_options_default(&fit_options);
  const auto fit = [&](ssm_model* h, const float* target, size_t n, const uint32_t* triangles,
                       size_t tn, const ssm_fit_options* o, float* out_w, size_t wn,
                       ssm_fit_result* result) {
    return ssm_fit_surface(h, target, n, triangles, tn, nullptr, 0, o, out_w, wn, nullptr, 0,
                           result);
  };
  add_handle_cases<ssm_model>(cases, "ssm_fit_surface", "model", bad_models, [&](ssm_model* h) {
    return fit(h, mesh.positions.data(), mesh.vertex_count(), nullptr, 0, nullptr, weights.data(),
               d, nullptr);
  });
  cases.push_back(
      {"ssm_fit_surface", "target_positions NULL",
       [&] { return fit(model, nullptr, 10, nullptr, 0, nullptr, weights.data(), d, nullptr); },
       SSM_ERROR_NULL_ARGUMENT, "target_positions is NULL"});
  cases.push_back({"ssm_fit_surface", "out_weights NULL",
                   [&] {
                     return fit(model, mesh.positions.data(), mesh.vertex_count(), nullptr, 0,
                                nullptr, nullptr, d, nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "out_weights is NULL"});
  cases.push_back({"ssm_fit_surface", "target_triangles NULL with a count",
                   [&] {
                     return fit(model, mesh.positions.data(), mesh.vertex_count(), nullptr, 5,
                                nullptr, weights.data(), d, nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "target_triangles is NULL"});
  cases.push_back({"ssm_fit_surface", "roi NULL with a count",
                   [&] {
                     return ssm_fit_surface(model, mesh.positions.data(), mesh.vertex_count(),
                                            nullptr, 0, nullptr, 4, nullptr, weights.data(), d,
                                            nullptr, 0, nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "roi is NULL"});
  cases.push_back({"ssm_fit_surface", "point_count 0",
                   [&] {
                     return fit(model, mesh.positions.data(), 0, nullptr, 0, nullptr,
                                weights.data(), d, nullptr);
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "point_count 0"});
  cases.push_back({"ssm_fit_surface", "point_count beyond capacity",
                   [&] {
                     std::vector<float> many(3 * size_t{SSM_FIT_DEFAULT_MAX_POINTS + 1});
                     return fit(model, many.data(), SSM_FIT_DEFAULT_MAX_POINTS + 1, nullptr, 0,
                                nullptr, weights.data(), d, nullptr);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "max_fit_points"});
  cases.push_back({"ssm_fit_surface", "weight_count too small",
                   [&] {
                     return fit(model, mesh.positions.data(), mesh.vertex_count(), nullptr, 0,
                                nullptr, weights.data(), 0, nullptr);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "weight_count"});
  cases.push_back({"ssm_fit_surface", "out_result struct_size 0",
                   [&] {
                     fit_result.struct_size = 0;
                     return fit(model, mesh.positions.data(), mesh.vertex_count(), nullptr, 0,
                                nullptr, weights.data(), d, &fit_result);
                   },
                   SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  for (const size_t size : bad_sizes) {
    const ssm_fit_options o = sized(fit_options, size);
    cases.push_back({"ssm_fit_surface", "options struct_size " + std::to_string(size),
                     [&, o] {
                       return fit(model, mesh.positions.data(), mesh.vertex_count(), nullptr, 0, &o,
                                  weights.data(), d, nullptr);
                     },
                     SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  }
  for (const float bad : {kNaN, kInf}) {
    cases.push_back({"ssm_fit_surface", "target point " + std::to_string(bad),
                     [&, bad] {
                       auto p = mesh.positions;
                       p[7] = bad;
                       return fit(model, p.data(), mesh.vertex_count(), nullptr, 0, nullptr,
                                  weights.data(), d, nullptr);
                     },
                     SSM_ERROR_NON_FINITE, "ssm_fit_surface"});
  }
  cases.push_back({"ssm_fit_surface", "triangle id out of range",
                   [&] {
                     auto t = mesh.triangles;
                     t[1] = mesh.vertex_count() + 5;
                     return fit(model, mesh.positions.data(), mesh.vertex_count(), t.data(),
                                mesh.triangle_count(), nullptr, weights.data(), d, nullptr);
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "ssm_fit_surface"});

  // ---- X-ray projections: the camera, its calibration, thickness and silhouette images ----
  cases.push_back({"ssm_camera_default", "camera NULL", [] { return ssm_camera_default(nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "camera is NULL"});
  cases.push_back({"ssm_calibration_options_default", "options NULL",
                   [] { return ssm_calibration_options_default(nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "options is NULL"});
  // A 16 x 16 detector 10 units beyond the unit sphere, the source 10 units before it.
  ssm_camera camera;
  ssm_camera_default(&camera);
  camera.source[2] = -10;
  camera.detector_origin[0] = camera.detector_origin[1] = -1.5;
  camera.detector_origin[2] = 10;
  camera.pixel_size[0] = camera.pixel_size[1] = 0.2;
  camera.width = camera.height = 16;
  const auto with_camera = [&](auto change) {
    ssm_camera changed = camera;
    change(&changed);
    return changed;
  };
  const double point[3] = {0.1, 0.2, 0.3};
  double pixel[2] = {0, 0};
  const double nan_point[3] = {0, kNaN, 0};
  add_handle_cases<ssm_context>(
      cases, "ssm_camera_project", "context", bad_contexts,
      [&](ssm_context* h) { return ssm_camera_project(h, &camera, point, 1, pixel, nullptr); });
  cases.push_back({"ssm_camera_project", "camera NULL",
                   [&] { return ssm_camera_project(c, nullptr, point, 1, pixel, nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "camera is NULL"});
  cases.push_back({"ssm_camera_project", "points NULL",
                   [&] { return ssm_camera_project(c, &camera, nullptr, 1, pixel, nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "points is NULL"});
  cases.push_back({"ssm_camera_project", "out_pixels NULL",
                   [&] { return ssm_camera_project(c, &camera, point, 1, nullptr, nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "out_pixels is NULL"});
  cases.push_back({"ssm_camera_project", "NaN point",
                   [&] { return ssm_camera_project(c, &camera, nan_point, 1, pixel, nullptr); },
                   SSM_ERROR_NON_FINITE, "point 0"});
  cases.push_back({"ssm_camera_project", "no pixels",
                   [&] {
                     const ssm_camera bad = with_camera([](ssm_camera* k) { k->width = 0; });
                     return ssm_camera_project(c, &bad, point, 1, pixel, nullptr);
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "pixels"});
  cases.push_back({"ssm_camera_project", "NaN source",
                   [&] {
                     const ssm_camera bad = with_camera([](ssm_camera* k) { k->source[1] = kNaN; });
                     return ssm_camera_project(c, &bad, point, 1, pixel, nullptr);
                   },
                   SSM_ERROR_NON_FINITE, "source"});
  cases.push_back({"ssm_camera_project", "struct_size 0",
                   [&] {
                     const ssm_camera bad = with_camera([](ssm_camera* k) { k->struct_size = 0; });
                     return ssm_camera_project(c, &bad, point, 1, pixel, nullptr);
                   },
                   SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  // Eight markers of a cube and their images through the camera.
  double markers[8 * 3], marker_pixels[8 * 2];
  for (int i = 0; i < 8; ++i) {
    markers[3 * i + 0] = (i & 1) ? 1 : -1;
    markers[3 * i + 1] = (i & 2) ? 1 : -1;
    markers[3 * i + 2] = (i & 4) ? 1 : -1;
  }
  EXPECT_EQ(ssm_camera_project(c, &camera, markers, 8, marker_pixels, nullptr), SSM_OK);
  ssm_camera calibrated;
  calibrated.struct_size = sizeof calibrated;
  const auto calibrate = [&](ssm_context* h, const double* pts, const double* px, size_t n,
                             const ssm_camera* detector, const ssm_calibration_options* o,
                             ssm_camera* out) {
    return ssm_camera_calibrate(h, pts, px, n, detector, o, out, nullptr);
  };
  add_handle_cases<ssm_context>(
      cases, "ssm_camera_calibrate", "context", bad_contexts, [&](ssm_context* h) {
        return calibrate(h, markers, marker_pixels, 8, &camera, nullptr, &calibrated);
      });
  cases.push_back(
      {"ssm_camera_calibrate", "points NULL",
       [&] { return calibrate(c, nullptr, marker_pixels, 8, &camera, nullptr, &calibrated); },
       SSM_ERROR_NULL_ARGUMENT, "points is NULL"});
  cases.push_back(
      {"ssm_camera_calibrate", "out_camera NULL",
       [&] { return calibrate(c, markers, marker_pixels, 8, &camera, nullptr, nullptr); },
       SSM_ERROR_NULL_ARGUMENT, "out_camera is NULL"});
  cases.push_back(
      {"ssm_camera_calibrate", "detector NULL",
       [&] { return calibrate(c, markers, marker_pixels, 8, nullptr, nullptr, &calibrated); },
       SSM_ERROR_NULL_ARGUMENT, "detector is NULL"});
  cases.push_back(
      {"ssm_camera_calibrate", "five markers",
       [&] { return calibrate(c, markers, marker_pixels, 5, &camera, nullptr, &calibrated); },
       SSM_ERROR_INVALID_ARGUMENT, "at least 6 markers"});
  cases.push_back({"ssm_camera_calibrate", "detector pixel size 0",
                   [&] {
                     const ssm_camera bad =
                         with_camera([](ssm_camera* k) { k->pixel_size[1] = 0; });
                     return calibrate(c, markers, marker_pixels, 8, &bad, nullptr, &calibrated);
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "pixel_size[1]"});
  cases.push_back({"ssm_camera_calibrate", "max_iterations beyond 10000",
                   [&] {
                     ssm_calibration_options o;
                     ssm_calibration_options_default(&o);
                     o.max_iterations = 20000;
                     return calibrate(c, markers, marker_pixels, 8, &camera, &o, &calibrated);
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "max_iterations"});
  cases.push_back({"ssm_camera_calibrate", "out_camera struct_size too small",
                   [&] {
                     ssm_camera small;
                     small.struct_size = 4;
                     return calibrate(c, markers, marker_pixels, 8, &camera, nullptr, &small);
                   },
                   SSM_ERROR_VERSION_MISMATCH, "out_camera"});
  std::vector<float> thickness(size_t{camera.width} * camera.height);
  std::vector<uint8_t> mask(thickness.size());
  add_handle_cases<ssm_scene>(
      cases, "ssm_scene_thickness_image", "scene", bad_scenes, [&](ssm_scene* h) {
        return ssm_scene_thickness_image(h, &camera, thickness.data(), thickness.size(), nullptr);
      });
  cases.push_back({"ssm_scene_thickness_image", "camera NULL",
                   [&] {
                     return ssm_scene_thickness_image(scene, nullptr, thickness.data(),
                                                      thickness.size(), nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "camera is NULL"});
  cases.push_back({"ssm_scene_thickness_image", "out_image NULL",
                   [&] {
                     return ssm_scene_thickness_image(scene, &camera, nullptr, thickness.size(),
                                                      nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "output image is NULL"});
  cases.push_back({"ssm_scene_thickness_image", "image too small",
                   [&] {
                     return ssm_scene_thickness_image(scene, &camera, thickness.data(),
                                                      thickness.size() - 1, nullptr);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "needs 256"});
  cases.push_back({"ssm_scene_thickness_image", "open mesh",
                   [&] {
                     return ssm_scene_thickness_image(w.open_scene, &camera, thickness.data(),
                                                      thickness.size(), nullptr);
                   },
                   SSM_ERROR_UNSUPPORTED, "closed mesh"});
  add_handle_cases<ssm_scene>(
      cases, "ssm_scene_silhouette_image", "scene", bad_scenes, [&](ssm_scene* h) {
        return ssm_scene_silhouette_image(h, &camera, mask.data(), mask.size(), nullptr);
      });
  cases.push_back({"ssm_scene_silhouette_image", "camera NULL",
                   [&] {
                     return ssm_scene_silhouette_image(scene, nullptr, mask.data(), mask.size(),
                                                       nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "camera is NULL"});
  cases.push_back(
      {"ssm_scene_silhouette_image", "image too small",
       [&] { return ssm_scene_silhouette_image(scene, &camera, mask.data(), 10, nullptr); },
       SSM_ERROR_BUFFER_TOO_SMALL, "needs 256"});
  cases.push_back({"ssm_scene_silhouette_image", "axes not orthogonal",
                   [&] {
                     const ssm_camera bad = with_camera([](ssm_camera* k) { k->axis_v[0] = 0.5; });
                     return ssm_scene_silhouette_image(scene, &bad, mask.data(), mask.size(),
                                                       nullptr);
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "axis"});

  // ---- the DRR of a volume, Canny edges, the X-ray fit ----
  cases.push_back({"ssm_drr_options_default", "options NULL",
                   [] { return ssm_drr_options_default(nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "options is NULL"});
  cases.push_back({"ssm_canny_options_default", "options NULL",
                   [] { return ssm_canny_options_default(nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "options is NULL"});
  cases.push_back({"ssm_xray_fit_options_default", "options NULL",
                   [] { return ssm_xray_fit_options_default(nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "options is NULL"});
  float voxels[8] = {1, 1, 1, 1, 1, 1, 1, 1};
  ssm_volume volume;
  volume.struct_size = sizeof volume;
  volume.values = voxels;
  for (int a = 0; a < 3; ++a) {
    volume.size[a] = 2;
    volume.spacing[a] = 1;
    volume.origin[a] = 0;
  }
  for (int k = 0; k < 9; ++k) volume.axes[k] = (k % 4 == 0) ? 1 : 0;
  std::vector<float> drr(size_t{camera.width} * camera.height);
  add_handle_cases<ssm_context>(
      cases, "ssm_volume_drr", "context", bad_contexts, [&](ssm_context* h) {
        return ssm_volume_drr(h, &volume, &camera, nullptr, drr.data(), drr.size(), nullptr);
      });
  cases.push_back({"ssm_volume_drr", "volume NULL",
                   [&] {
                     return ssm_volume_drr(c, nullptr, &camera, nullptr, drr.data(), drr.size(),
                                           nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "volume is NULL"});
  cases.push_back(
      {"ssm_volume_drr", "image too small",
       [&] { return ssm_volume_drr(c, &volume, &camera, nullptr, drr.data(), 10, nullptr); },
       SSM_ERROR_BUFFER_TOO_SMALL, "output holds 10"});
  cases.push_back({"ssm_volume_drr", "negative i0",
                   [&] {
                     ssm_drr_options o;
                     ssm_drr_options_default(&o);
                     o.i0 = -1;
                     return ssm_volume_drr(c, &volume, &camera, &o, drr.data(), drr.size(),
                                           nullptr);
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "i0"});
  size_t canny_bytes = 0;
  cases.push_back({"ssm_canny_workspace_bytes", "out_bytes NULL",
                   [] { return ssm_canny_workspace_bytes(4, 4, nullptr); }, SSM_ERROR_NULL_ARGUMENT,
                   "out_bytes is NULL"});
  cases.push_back({"ssm_canny_workspace_bytes", "empty image",
                   [&] { return ssm_canny_workspace_bytes(0, 4, &canny_bytes); },
                   SSM_ERROR_INVALID_ARGUMENT, "0 x 4"});
  std::vector<std::byte> canny_workspace(8192);
  std::vector<uint8_t> edges(drr.size());
  add_handle_cases<ssm_context>(
      cases, "ssm_canny_edges", "context", bad_contexts, [&](ssm_context* h) {
        return ssm_canny_edges(h, drr.data(), 16, 16, nullptr, canny_workspace.data(),
                               canny_workspace.size(), edges.data(), edges.size(), nullptr, 0,
                               nullptr, nullptr);
      });
  cases.push_back({"ssm_canny_edges", "image NULL",
                   [&] {
                     return ssm_canny_edges(c, nullptr, 16, 16, nullptr, canny_workspace.data(),
                                            canny_workspace.size(), edges.data(), edges.size(),
                                            nullptr, 0, nullptr, nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "image is NULL"});
  cases.push_back({"ssm_canny_edges", "workspace too small",
                   [&] {
                     return ssm_canny_edges(c, drr.data(), 16, 16, nullptr, canny_workspace.data(),
                                            100, edges.data(), edges.size(), nullptr, 0, nullptr,
                                            nullptr);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "workspace holds 100"});
  cases.push_back({"ssm_canny_edges", "edges too small",
                   [&] {
                     return ssm_canny_edges(c, drr.data(), 16, 16, nullptr, canny_workspace.data(),
                                            canny_workspace.size(), edges.data(), 10, nullptr, 0,
                                            nullptr, nullptr);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "out_edges holds 10"});
  size_t distance_bytes = 0;
  cases.push_back({"ssm_distance_transform_workspace_bytes", "out_bytes NULL",
                   [] { return ssm_distance_transform_workspace_bytes(4, 4, nullptr); },
                   SSM_ERROR_NULL_ARGUMENT, "out_bytes is NULL"});
  cases.push_back({"ssm_distance_transform_workspace_bytes", "empty image",
                   [&] { return ssm_distance_transform_workspace_bytes(4, 0, &distance_bytes); },
                   SSM_ERROR_INVALID_ARGUMENT, "4 x 0"});
  cases.push_back({"ssm_distance_transform_workspace_bytes", "too wide for exact floats",
                   [&] { return ssm_distance_transform_workspace_bytes(4000, 4, &distance_bytes); },
                   SSM_ERROR_INVALID_ARGUMENT, "4000 x 4"});
  std::vector<std::byte> distance_workspace(16384);
  std::vector<float> distances(drr.size()), distances_b(drr.size());
  std::vector<uint8_t> features(drr.size(), 0);
  features[37] = 1;
  add_handle_cases<ssm_context>(
      cases, "ssm_distance_transform", "context", bad_contexts, [&](ssm_context* h) {
        return ssm_distance_transform(h, features.data(), 16, 16, distance_workspace.data(),
                                      distance_workspace.size(), distances.data(), distances.size(),
                                      nullptr);
      });
  cases.push_back({"ssm_distance_transform", "features NULL",
                   [&] {
                     return ssm_distance_transform(c, nullptr, 16, 16, distance_workspace.data(),
                                                   distance_workspace.size(), distances.data(),
                                                   distances.size(), nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "features is NULL"});
  cases.push_back({"ssm_distance_transform", "output too small",
                   [&] {
                     return ssm_distance_transform(
                         c, features.data(), 16, 16, distance_workspace.data(),
                         distance_workspace.size(), distances.data(), 10, nullptr);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "holds 10 floats"});
  cases.push_back({"ssm_distance_transform", "workspace too small",
                   [&] {
                     return ssm_distance_transform(c, features.data(), 16, 16,
                                                   distance_workspace.data(), 100, distances.data(),
                                                   distances.size(), nullptr);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "workspace holds 100"});
  cases.push_back({"ssm_distance_transform", "empty image",
                   [&] {
                     return ssm_distance_transform(
                         c, features.data(), 0, 16, distance_workspace.data(),
                         distance_workspace.size(), distances.data(), distances.size(), nullptr);
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "0 x 16"});
  ssm_contour_distance_report contour_report;
  const auto contour_call = [&](ssm_context* h, const uint8_t* a, size_t workspace_size,
                                size_t count, ssm_contour_distance_report* report) {
    return ssm_contour_distance(h, a, features.data(), 16, 16, distance_workspace.data(),
                                workspace_size, distances.data(), distances_b.data(), count,
                                report);
  };
  add_handle_cases<ssm_context>(cases, "ssm_contour_distance", "context", bad_contexts,
                                [&](ssm_context* h) {
                                  contour_report.struct_size = sizeof contour_report;
                                  return contour_call(h, features.data(), distance_workspace.size(),
                                                      distances.size(), &contour_report);
                                });
  cases.push_back({"ssm_contour_distance", "mask_a NULL",
                   [&] {
                     contour_report.struct_size = sizeof contour_report;
                     return contour_call(c, nullptr, distance_workspace.size(), distances.size(),
                                         &contour_report);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "mask_a is NULL"});
  cases.push_back({"ssm_contour_distance", "out_report NULL",
                   [&] {
                     return contour_call(c, features.data(), distance_workspace.size(),
                                         distances.size(), nullptr);
                   },
                   SSM_ERROR_NULL_ARGUMENT, "out_report is NULL"});
  cases.push_back({"ssm_contour_distance", "out_report struct_size 1",
                   [&] {
                     contour_report.struct_size = 1;
                     return contour_call(c, features.data(), distance_workspace.size(),
                                         distances.size(), &contour_report);
                   },
                   SSM_ERROR_VERSION_MISMATCH, "out_report->struct_size is 1"});
  cases.push_back({"ssm_contour_distance", "distance images too small",
                   [&] {
                     contour_report.struct_size = sizeof contour_report;
                     return contour_call(c, features.data(), distance_workspace.size(), 10,
                                         &contour_report);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "hold 10 floats"});
  cases.push_back({"ssm_contour_distance", "workspace too small",
                   [&] {
                     contour_report.struct_size = sizeof contour_report;
                     return contour_call(c, features.data(), 64, distances.size(), &contour_report);
                   },
                   SSM_ERROR_BUFFER_TOO_SMALL, "workspace holds 64"});
  size_t fit_bytes = 0;
  add_handle_cases<ssm_model>(
      cases, "ssm_xray_fit_workspace_bytes", "model", bad_models, [&](ssm_model* h) {
        return ssm_xray_fit_workspace_bytes(h, &camera, 1, nullptr, &fit_bytes);
      });
  cases.push_back(
      {"ssm_xray_fit_workspace_bytes", "cameras NULL",
       [&] { return ssm_xray_fit_workspace_bytes(model, nullptr, 1, nullptr, &fit_bytes); },
       SSM_ERROR_NULL_ARGUMENT, "cameras is NULL"});
  cases.push_back(
      {"ssm_xray_fit_workspace_bytes", "three views",
       [&] { return ssm_xray_fit_workspace_bytes(model, &camera, 3, nullptr, &fit_bytes); },
       SSM_ERROR_INVALID_ARGUMENT, "view_count 3"});
  cases.push_back({"ssm_xray_fit_workspace_bytes", "bad camera",
                   [&] {
                     const ssm_camera bad = with_camera([](ssm_camera* k) { k->width = 0; });
                     return ssm_xray_fit_workspace_bytes(model, &bad, 1, nullptr, &fit_bytes);
                   },
                   SSM_ERROR_INVALID_ARGUMENT, "cameras[0]"});
  cases.push_back({"ssm_xray_fit_workspace_bytes", "options struct_size too large",
                   [&] {
                     ssm_xray_fit_options o;
                     ssm_xray_fit_options_default(&o);
                     o.struct_size = sizeof o + 8;
                     return ssm_xray_fit_workspace_bytes(model, &camera, 1, &o, &fit_bytes);
                   },
                   SSM_ERROR_VERSION_MISMATCH, "struct_size"});
  std::vector<uint8_t> target_mask(drr.size(), 1);
  const ssm_xray_target target = {target_mask.data(), target_mask.size(), SSM_XRAY_SILHOUETTE, 0};
  std::vector<std::byte> fit_workspace(1024);
  std::vector<float> fit_weights(64);
  ssm_xray_fit_options xray_options;
  ssm_xray_fit_options_default(&xray_options);
  xray_options.modes = 2;
  const auto xray_fit = [&](ssm_model* h, const ssm_xray_target* t, void* workspace,
                            size_t workspace_size) {
    return ssm_xray_fit(h, &camera, t, 1, nullptr, nullptr, 0, &xray_options, workspace,
                        workspace_size, fit_weights.data(), fit_weights.size(), nullptr, 0,
                        nullptr);
  };
  add_handle_cases<ssm_model>(cases, "ssm_xray_fit", "model", bad_models, [&](ssm_model* h) {
    return xray_fit(h, &target, fit_workspace.data(), fit_workspace.size());
  });
  cases.push_back(
      {"ssm_xray_fit", "targets NULL",
       [&] { return xray_fit(model, nullptr, fit_workspace.data(), fit_workspace.size()); },
       SSM_ERROR_NULL_ARGUMENT, "targets is NULL"});
  cases.push_back({"ssm_xray_fit", "workspace NULL",
                   [&] { return xray_fit(model, &target, nullptr, 0); }, SSM_ERROR_NULL_ARGUMENT,
                   "workspace is NULL"});

  // ---- run every case ----
  std::map<std::string, int> per_function;
  int failures = 0;
  for (const Case& test : cases) {
    ssm_clear_error(c);
    const ssm_status status = test.call();
    ++per_function[test.function];
    const std::string context_error = ssm_last_error(c);
    const std::string thread_error = ssm_last_error(nullptr);
    const std::string needle = test.needle;
    const auto names = [&](const std::string& message) {
      return message.find(test.function) != std::string::npos &&
             message.find(needle) != std::string::npos;
    };
    const bool message_ok = test.expected == SSM_OK || names(context_error) ||
                            names(thread_error) ||
                            // the _with_options variants report under the plain name
                            (test.function.find("_with_options") != std::string::npos &&
                             (context_error.find(needle) != std::string::npos ||
                              thread_error.find(needle) != std::string::npos));
    if (status != test.expected || !message_ok) {
      ++failures;
      ADD_FAILURE() << test.function << " (" << test.what << "): " << ssm_status_name(status)
                    << ", expected " << ssm_status_name(test.expected) << "; messages: context '"
                    << context_error << "', thread '" << thread_error << "', wanted '" << needle
                    << "'";
    }
  }
  // Nothing of that changed the context's objects: they still work.
  properties.struct_size = sizeof properties;
  EXPECT_EQ(ssm_model_info(model, &properties), SSM_OK);
  scene_info.struct_size = sizeof scene_info;
  EXPECT_EQ(ssm_scene_get_info(scene, &scene_info), SSM_OK);
  EXPECT_EQ(ssm_scene_first_hits(scene, q, dir, 1, kInf, out_t, nullptr, nullptr, nullptr), SSM_OK);
  EXPECT_NEAR(out_t[0], 2.0f, 0.02f);

  // Every exported function is covered.
  const auto exported = exported_functions();
  EXPECT_GE(exported.size(), 40u);
  for (const auto& name : exported) {
    EXPECT_GT(per_function.count(name), 0u) << name << " is exported but has no misuse cases";
  }
  std::printf("[ misuse  ] %zu exported functions, %zu cases, %d failures\n", exported.size(),
              cases.size(), failures);
  RecordProperty("functions", static_cast<int>(exported.size()));
  RecordProperty("cases", static_cast<int>(cases.size()));
}

}  // namespace
