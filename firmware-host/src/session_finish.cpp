// The one last step of a session: the accepted measurements -> the cranial template through the
// C ABI (ssm_template_from_measurements), written as a binary STL, and the report, each file
// atomically. Without a model (--model) only the measurements are written.
#include "session.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace ssmhost {
namespace {

ssm_status read_file(const std::string& path, std::vector<uint8_t>* out, Error* error) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return fail(error, SSM_ERROR_IO, "cannot open model %s: %s", path.c_str(), std::strerror(errno));
  uint8_t buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out->insert(out->end(), buf, buf + n);
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) return fail(error, SSM_ERROR_IO, "cannot read model %s", path.c_str());
  return SSM_OK;
}

void put_u32(std::string* s, uint32_t v) {
  for (int i = 0; i < 4; ++i) s->push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void put_f32(std::string* s, float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  put_u32(s, u);
}

// Binary STL: facet normals from the vertex order (right hand), zero for a degenerate facet.
std::string binary_stl(const std::vector<float>& v, const uint32_t* triangles, uint32_t count) {
  // The 80-byte header as the mesh writer behind `ssmkit template` writes it.
  std::string s(79, ' ');
  std::memcpy(&s[0], "binary stl file", 15);
  s.push_back('\0');
  put_u32(&s, count);
  for (uint32_t t = 0; t < count; ++t) {
    const float* p[3];
    for (int k = 0; k < 3; ++k) p[k] = &v[3 * static_cast<size_t>(triangles[3 * t + k])];
    // (c - b) x (a - b): the same float operations, in the same order, as the mesh writer
    // behind `ssmkit template`, so that both write byte-identical files.
    const float e1[3] = {p[2][0] - p[1][0], p[2][1] - p[1][1], p[2][2] - p[1][2]};
    const float e2[3] = {p[0][0] - p[1][0], p[0][1] - p[1][1], p[0][2] - p[1][2]};
    float n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    const float len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (float& c : n) c = len > 0 ? c / len : 0.0f;
    for (float c : n) put_f32(&s, c);
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c) put_f32(&s, p[k][c]);
    s.push_back(0);
    s.push_back(0);
  }
  return s;
}

std::string json_array(const double* v, int n) {
  std::string s = "[";
  for (int i = 0; i < n; ++i) s += (i ? ", " : "") + json_number(v[i]);
  return s + "]";
}

struct TemplateOutcome {
  bool computed = false;
  ssm_template_result result{};
  std::string stl;
  uint32_t triangles = 0;
};

// Opens the model in a context of its own and calls the kernel once.
ssm_status compute_template(const SessionOptions& options, const double measurements[3],
                            TemplateOutcome* out, Error* error) {
  std::vector<uint8_t> file;
  ssm_status s = read_file(options.model_path, &file, error);
  if (s != SSM_OK) return s;
  // The model is used in place (zero copy): keep it in 64-byte aligned storage.
  const size_t padded = (file.size() + 63) / 64 * 64;
  void* data = std::aligned_alloc(64, padded == 0 ? 64 : padded);
  if (data == nullptr) return fail(error, SSM_ERROR_OUT_OF_MEMORY, "no memory for the model");
  std::memcpy(data, file.data(), file.size());
  size_t model_bytes = 0;
  s = ssm_model_memory_required(data, file.size(), &model_bytes);
  if (s != SSM_OK) {
    fail(error, s, "model %s: %s", options.model_path.c_str(), ssm_last_error(nullptr));
    std::free(data);
    return s;
  }
  ssm_context_options co;
  (void)ssm_context_options_default(&co);
  co.arena_bytes = model_bytes + (1u << 20);
  co.thread_count = 1;
  size_t context_bytes = 0;
  s = ssm_context_memory_required(&co, &context_bytes);
  void* block = s == SSM_OK ? std::malloc(context_bytes) : nullptr;
  ssm_context* context = nullptr;
  if (s == SSM_OK && block == nullptr) s = SSM_ERROR_OUT_OF_MEMORY;
  if (s == SSM_OK) s = ssm_context_create(block, context_bytes, &co, &context);
  if (s != SSM_OK) {
    fail(error, s, "cannot create a context: %s", ssm_last_error(nullptr));
    std::free(block);
    std::free(data);
    return s;
  }
  ssm_model* model = nullptr;
  ssm_model_properties info{};
  info.struct_size = sizeof info;
  s = ssm_model_open(context, data, file.size(), &model);
  if (s == SSM_OK) s = ssm_model_info(model, &info);
  if (s == SSM_OK && info.triangle_count == 0) {
    s = fail(error, SSM_ERROR_UNSUPPORTED, "model %s has no triangles: no template mesh to write",
             options.model_path.c_str());
  } else if (s != SSM_OK) {
    fail(error, s, "model %s: %s", options.model_path.c_str(), ssm_last_error(context));
  }
  if (s == SSM_OK) {
    std::vector<float> weights(info.mode_count), vertices(3 * static_cast<size_t>(info.point_count));
    ssm_template_options to;
    (void)ssm_template_options_default(&to);
    out->result.struct_size = sizeof out->result;
    s = ssm_template_from_measurements(model, measurements, &to, weights.data(), weights.size(),
                                       vertices.data(), vertices.size(), nullptr, 0, &out->result);
    if (s != SSM_OK) {
      fail(error, s, "ssm_template_from_measurements: %s", ssm_last_error(context));
    } else {
      out->computed = true;
      out->triangles = info.triangle_count;
      out->stl = binary_stl(vertices, info.triangles, info.triangle_count);
    }
    ssm_model_close(model);
  }
  ssm_context_destroy(context);
  std::free(block);
  std::free(data);
  return s;
}

}  // namespace

ssm_status finish_session(const SessionOptions& options, const SessionResult& result,
                          AuditLog* audit, Error* error) {
  const double measurements[3] = {result.measurements[0].value_mm, result.measurements[1].value_mm,
                                  result.measurements[2].value_mm};
  TemplateOutcome outcome;
  ssm_status s = SSM_OK;
  if (!options.model_path.empty()) {
    s = compute_template(options, measurements, &outcome, error);
    JsonLine line;
    line.field("event", "template").field("model", options.model_path).field("status", ssm_status_name(s));
    if (s == SSM_OK) {
      line.raw_field("fitted_mm", json_array(outcome.result.fitted_mm, 3))
          .raw_field("residual_mm", json_array(outcome.result.residual_mm, 3))
          .field("scale", outcome.result.scale)
          .field("mahalanobis", outcome.result.mahalanobis)
          .field("decision", "computed");
    } else {
      line.field("decision", "refused").field("detail", error ? error->message : "");
    }
    Error log_error;
    const ssm_status logged = audit->append(line, &log_error);
    if (s != SSM_OK) return s;
    if (logged != SSM_OK) {
      if (error != nullptr) *error = log_error;
      return logged;
    }
    s = write_file_atomic(options.template_path, outcome.stl, error);
    if (s != SSM_OK) return s;
  }

  std::string json = "{\n  \"format\": \"ssm-host measurements v1\",\n  \"measurements_mm\": {";
  for (size_t m = 0; m < kMeasurements.size(); ++m) {
    json += std::string(m ? ",\n" : "\n") + "    " + json_string(kMeasurements[m].key) + ": " +
            json_number(result.measurements[m].value_mm);
  }
  json += "\n  },\n  \"readings\": {";
  for (size_t m = 0; m < kMeasurements.size(); ++m) {
    json += std::string(m ? ",\n" : "\n") + "    " + json_string(kMeasurements[m].key) + ": [";
    const auto& readings = result.measurements[m].readings;
    for (size_t k = 0; k < readings.size(); ++k) {
      const Reading& r = readings[k];
      json += std::string(k ? ", " : "") + "{\"value_mm\": " + json_number(r.value_mm) +
              ", \"device\": " + json_string(r.device) + ", \"serial\": " + json_string(r.serial) +
              ", \"time\": " + json_string(iso8601_utc(r.timestamp_ns)) + "}";
    }
    json += "]";
  }
  json += "\n  },\n  \"tolerance_mm\": " + json_number(options.tolerance_mm) + ",\n  \"template\": ";
  if (outcome.computed) {
    const ssm_template_result& r = outcome.result;
    json += "{\"file\": " + json_string(options.template_path) + ", \"model\": " + json_string(options.model_path) +
            ", \"triangles\": " + std::to_string(outcome.triangles) +
            ", \"bone_mm\": " + json_array(r.bone_mm, 3) + ", \"fitted_mm\": " + json_array(r.fitted_mm, 3) +
            ", \"residual_mm\": " + json_array(r.residual_mm, 3) + ", \"scale\": " + json_number(r.scale) +
            ", \"mahalanobis\": " + json_number(r.mahalanobis) + ", \"iterations\": " + std::to_string(r.iterations) +
            ", \"converged\": " + std::to_string(r.converged) + "}\n}\n";
  } else {
    json += "null,\n  \"template_status\": " + json_string("not computed: no model given (--model)") + "\n}\n";
  }
  s = write_file_atomic(options.output_path, json, error);
  JsonLine line;
  line.field("event", "session_result").field("status", ssm_status_name(s)).field("output", options.output_path);
  for (size_t m = 0; m < kMeasurements.size(); ++m) line.field(kMeasurements[m].key, result.measurements[m].value_mm);
  line.field("template", outcome.computed ? options.template_path : std::string("none (no model)"));
  Error log_error;
  const ssm_status logged = audit->append(line, &log_error);
  if (s != SSM_OK) return s;
  if (logged != SSM_OK) {
    if (error != nullptr) *error = log_error;
    return logged;
  }
  return SSM_OK;
}

}  // namespace ssmhost
