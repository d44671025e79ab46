#include "template_outputs.h"

#include <cairo.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>

#include "../common/output_set.h"
#include "colour_map.h"
#include "core/arena.h"
#include "core/diagnostics.h"
#include "core/file_io.h"
#include "cranio/measurements.h"
#include "fit/template_readouts.h"
#include "geometry/vec3.h"
#include "json_text.h"
#include "mesh/mesh_io.h"
#include "query/query_device.h"
#include "query/triangle_scene.h"

namespace ssmkit {
namespace {

using Vec = ssm::geometry::Vec3d;

Vec point(const ssm::TriangleMesh& mesh, uint32_t v) {
  return {mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]};
}

// Orthographic views along -forward (front), -lateral (left side) and -up (top), shaded by
// the angle to the viewer and coloured by the posterior SD, rendered with Embree rays.
bool render_picture(const char* path, const TemplateResult& result, std::string* png_out) {
  ssm::Diagnostics diag;
  ssm::query::QueryDevice device;
  if (device.create(0, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit template: picture: %s\n", diag.message());
    return false;
  }
  const auto& mesh = result.mesh;
  const auto vertex_count = static_cast<uint32_t>(mesh.vertex_count());
  const auto triangle_count = static_cast<uint32_t>(mesh.face_count());
  const ssm::query::SceneOptions options;
  const size_t bytes = ssm::query::TriangleScene::arena_bytes_required(
      vertex_count, triangle_count, device.thread_count(), options);
  std::unique_ptr<std::byte[]> memory(new std::byte[bytes]);
  ssm::Arena arena(memory.get(), bytes);
  ssm::query::TriangleScene scene;
  if (scene.build(device, mesh.positions.data(), vertex_count, mesh.triangles.data(),
                  triangle_count, options, arena, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit template: picture: %s\n", diag.message());
    return false;
  }
  // The mesh is in the head frame (describe_template: x lateral, y forward, z up), or, with
  // --frame model, in the model frame with the head frame's axes in result.head_frame.
  const bool head = result.head_frame_output;
  const auto& f = result.head_frame;
  const auto axis = [&](int k, const Vec& in_head) {
    return head ? in_head : Vec{f[k][0], f[k][1], f[k][2]};
  };
  const Vec origin = axis(0, {0, 0, 0});
  const Vec lateral = axis(1, {1, 0, 0});
  const Vec forward = axis(2, {0, 1, 0});
  const Vec up = axis(3, {0, 0, 1});
  struct View {
    const char* title;
    Vec direction, right, image_up;
  };
  const View views[3] = {
      {"front", -1.0 * forward, -1.0 * lateral, up},
      {"left side", -1.0 * lateral, forward, up},
      {"top", -1.0 * up, -1.0 * lateral, forward},
  };
  double radius = 0;
  for (uint32_t v = 0; v < vertex_count; ++v) {
    radius = std::max(radius, ssm::geometry::norm(point(mesh, v) - origin));
  }
  constexpr int kSize = 360, kTitle = 28, kLegend = 40;
  const int width = 3 * kSize, height = kSize + kTitle + kLegend;
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height);
  unsigned char* pixels = cairo_image_surface_get_data(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  std::fill(pixels, pixels + static_cast<size_t>(stride) * height, 255);
  const float top_sd = result.sd_max > 0 ? static_cast<float>(result.sd_max) : 1.0f;
  const double half = 1.1 * radius;
  for (int view = 0; view < 3; ++view) {
    const View& w = views[view];
    for (int y = 0; y < kSize; ++y) {
      for (int x = 0; x < kSize; ++x) {
        const double u = (2.0 * (x + 0.5) / kSize - 1) * half;
        const double v = (1 - 2.0 * (y + 0.5) / kSize) * half;
        ssm::query::Ray ray;
        const Vec from = origin + u * w.right + v * w.image_up - (3 * radius) * w.direction;
        const float origin_xyz[3] = {static_cast<float>(from.x), static_cast<float>(from.y),
                                     static_cast<float>(from.z)};
        const float direction_xyz[3] = {static_cast<float>(w.direction.x),
                                        static_cast<float>(w.direction.y),
                                        static_cast<float>(w.direction.z)};
        for (int c = 0; c < 3; ++c) {
          ray.origin[c] = origin_xyz[c];
          ray.direction[c] = direction_xyz[c];
        }
        ssm::query::RayHit hit;
        if (!scene.first_hit(ray, &hit)) continue;
        const uint32_t* t = &mesh.triangles[3 * size_t{hit.triangle}];
        const Vec a = point(mesh, t[0]), b = point(mesh, t[1]), c = point(mesh, t[2]);
        const Vec n = cross(b - a, c - a);
        const double length = ssm::geometry::norm(n);
        const Vec normal{n.x / length, n.y / length, n.z / length};
        const double shade = 0.35 + 0.65 * std::fabs(dot(normal, w.direction));
        const float sd = (1 - hit.u - hit.v) * result.sd[t[0]] + hit.u * result.sd[t[1]] +
                         hit.v * result.sd[t[2]];
        uint8_t rgb[3];
        colour_map(sd / top_sd, rgb);
        unsigned char* p = pixels + static_cast<size_t>(y + kTitle) * stride +
                           4 * static_cast<size_t>(x + view * kSize);
        p[0] = static_cast<unsigned char>(rgb[2] * shade);  // cairo RGB24: B G R x
        p[1] = static_cast<unsigned char>(rgb[1] * shade);
        p[2] = static_cast<unsigned char>(rgb[0] * shade);
      }
    }
  }
  cairo_surface_mark_dirty(surface);
  cairo_t* cr = cairo_create(surface);
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
  cairo_set_font_size(cr, 15);
  for (int view = 0; view < 3; ++view) {
    cairo_move_to(cr, view * kSize + 12, 20);
    cairo_show_text(cr, views[view].title);
  }
  // Colour legend: posterior SD from 0 to the maximum.
  const int bar_x = 20, bar_y = kTitle + kSize + 8, bar_w = 300, bar_h = 12;
  for (int i = 0; i < bar_w; ++i) {
    uint8_t rgb[3];
    colour_map(static_cast<float>(i) / (bar_w - 1), rgb);
    cairo_set_source_rgb(cr, rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0);
    cairo_rectangle(cr, bar_x + i, bar_y, 1, bar_h);
    cairo_fill(cr);
  }
  cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
  cairo_set_font_size(cr, 12);
  char text[160];
  std::snprintf(text, sizeof text, "posterior SD of the position: 0 .. %.2f mm (mean %.2f mm); %s",
                result.sd_max, result.sd_mean,
                result.model_name.empty()
                    ? result.model_path.substr(result.model_path.rfind('/') + 1).c_str()
                    : result.model_name.c_str());
  cairo_move_to(cr, bar_x + bar_w + 12, bar_y + bar_h - 1);
  cairo_show_text(cr, text);
  std::string png;
  auto append = [](void* closure, const unsigned char* data, unsigned int length) {
    static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
    return CAIRO_STATUS_SUCCESS;
  };
  const cairo_status_t status = cairo_status(cr) != CAIRO_STATUS_SUCCESS
                                    ? cairo_status(cr)
                                    : cairo_surface_write_to_png_stream(surface, append, &png);
  cairo_destroy(cr);
  cairo_surface_destroy(surface);
  if (status != CAIRO_STATUS_SUCCESS) {
    std::fprintf(stderr, "ssmkit template: picture %s: %s\n", path, cairo_status_to_string(status));
    return false;
  }
  *png_out = std::move(png);
  return true;
}

}  // namespace

bool describe_template(const ssm::model::ModelView& view, TemplateResult* result) {
  double sum = 0;
  result->sd_max = 0;
  for (float s : result->sd) {
    sum += s;
    result->sd_max = std::max(result->sd_max, double{s});
  }
  result->sd_mean = result->sd.empty() ? 0 : sum / static_cast<double>(result->sd.size());
  result->mahalanobis = result->from_set ? result->set_fit.mahalanobis : result->fit.mahalanobis;
  // The read-outs on the exact landmark surface points (fit/template_readouts.h); the head
  // indices describe the bone, the circumference at the skin adds the mean contact tissue.
  double tissue = 0;
  for (double t : result->options.soft_tissue_mm) tissue += t / ssm::fit::kContactCount;
  if (result->from_set) tissue = result->set_options.soft_tissue_mm;
  ssm::fit::ReadoutOptions readout_options;
  readout_options.soft_tissue_mm = tissue;
  readout_options.age_months = result->age_months;
  readout_options.sex = result->sex == 'M'   ? ssm::cranio::WhoSex::kMale
                        : result->sex == 'F' ? ssm::cranio::WhoSex::kFemale
                                             : ssm::cranio::WhoSex::kUnknown;
  ssm::fit::TemplateReadouts readouts;
  ssm::Diagnostics diag;
  if (ssm::fit::template_readouts(view, result->mesh, readout_options, &readouts, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit template: %s\n", diag.message());
    return false;
  }
  const double* frame = readouts.head_frame;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 3; ++c) result->head_frame[r][c] = frame[3 * r + c];
  }
  for (int k = 0; k < ssm::cranio::kRegistryMeasurementCount; ++k) {
    result->registry_mm[k] = readouts.registry_mm[k];
  }
  for (int l = 0; l < 4; ++l) {
    const double* model_landmark = readouts.landmarks[l];
    float p[3] = {static_cast<float>(model_landmark[0]), static_cast<float>(model_landmark[1]),
                  static_cast<float>(model_landmark[2])};
    if (result->head_frame_output) ssm::cranio::to_head_frame(frame, p);
    for (int c = 0; c < 3; ++c) {
      result->landmarks[l][c] = result->head_frame_output ? p[c] : model_landmark[c];
    }
  }
  result->measured = readouts.measured;
  result->indices_error = readouts.indices_error;
  result->head_circumference_bone_mm = readouts.head_circumference_bone_mm;
  result->head_circumference_skin_mm = readouts.head_circumference_skin_mm;
  result->cephalic_index = readouts.cephalic_index;
  result->cvai = readouts.cvai;
  result->max_width_mm = readouts.max_width_mm;
  result->max_length_mm = readouts.max_length_mm;
  // The WHO 2006 band of the skin-level circumference (the read-outs' own comparison).
  if (readouts.who.code != ssm::cranio::WhoBand::kUnknown) {
    result->who_p3_cm = readouts.who.p3_cm;
    result->who_p50_cm = readouts.who.p50_cm;
    result->who_p97_cm = readouts.who.p97_cm;
    result->who_band = readouts.who.band;
  }
  // The files are written in the head frame (unless --frame model).
  if (result->head_frame_output) ssm::cranio::to_head_frame(frame, result->mesh.positions);
  return true;
}

namespace {

// The report's "age_sex_prior": which norms conditioned the prior, their values, the template's.
std::string age_prior_json(const ssm::fit::AgePriorReport& p) {
  if (!p.applied) {
    return ", \"age_sex_prior\": {\"applied\": false, \"why\": \"no --age-months and --sex: "
           "the model's own prior (its training population, all ages and both sexes)\"}";
  }
  const auto& n = p.norms;
  return ", \"age_sex_prior\": {\"applied\": true, \"age_months\": " +
         std::to_string(p.age_months) + ", \"sex\": \"" +
         (p.sex == ssm::cranio::WhoSex::kMale ? "M" : "F") +
         "\", \"definition\": \"the prior N(0, I) of the shape weights times Gaussian factors "
         "on the template's own head_circumference (log-normal) and cephalic index 100 "
         "head_breadth / head_length (log-normal) with the norms below; the readings are fitted "
         "on top\", \"factors\": [{\"measurement\": \"head_circumference\", \"source\": "
         "\"WHO 2006 head circumference-for-age, 50th centile; SD = (P97 - P3) / 3.7616\", "
         "\"skin_mm\": " +
         json_number(n.head_circumference_mm) +
         ", \"sd_mm\": " + json_number(n.head_circumference_sd_mm) +
         ", \"bone_mm\": " + json_number(p.head_circumference_bone_mm) +
         ", \"template_bone_mm\": " + json_number(p.template_head_circumference_bone_mm) +
         "}, {\"measurement\": \"cephalic_index\", \"source\": \"normative cranial growth "
         "curves (Liu et al. 2023), mean at this age and sex; SD of the infant head norms "
         "(0-2 years, n = 65)\", \"mean\": " +
         json_number(n.cephalic_index) + ", \"sd\": " + json_number(n.cephalic_index_sd) +
         ", \"template\": " + json_number(p.template_cephalic_index) +
         "}], \"accepted_ranges\": {\"head_circumference\": {\"norm_mm\": " +
         json_number(n.head_circumference_mm) +
         ", \"sd_mm\": " + json_number(n.head_circumference_sd_mm) +
         "}, \"head_breadth\": {\"norm_mm\": " + json_number(p.breadth_mm) +
         ", \"sd_mm\": " + json_number(p.breadth_sd_mm) +
         "}, \"head_length\": {\"norm_mm\": " + json_number(p.length_mm) +
         ", \"sd_mm\": " + json_number(p.length_sd_mm) +
         "}, \"definition\": \"skin level, norm +- 5 SD; breadth and length derived from the "
         "circumference and cephalic-index norms through the model mean's outline "
         "(circumference / (breadth + length)); the other measurements have no norm by age "
         "here and keep the 0-2 year range\"}, \"not_conditioned\": \"porion_width, "
         "nasion_occiput and vertex_height have no age norm here: they follow the model's "
         "correlations only\"}";
}

}  // namespace

std::string template_report_json(const TemplateResult& r) {
  std::string weights = "[";
  for (size_t k = 0; k < r.weights.size(); ++k) {
    weights += (k ? ", " : "") + json_number(r.weights[k]);
  }
  weights += "]";
  const auto& f = r.fit;
  std::string out = "{\"version\": " + json_string(SSM_VERSION_STRING_FROM_BUILD);
  out += ", \"model\": {\"path\": " + json_string(r.model_path.c_str()) +
         ", \"name\": " + json_string(r.model_name.c_str()) + ", \"crc32c\": " +
         json_string([&] {
           char hex[16];
           std::snprintf(hex, sizeof hex, "%08x", r.model_crc32c);
           return std::string(hex);
         }()
                         .c_str()) +
         "}";
  auto vec = [](const double* v) {
    return "[" + json_number(v[0]) + ", " + json_number(v[1]) + ", " + json_number(v[2]) + "]";
  };
  uint32_t iterations = f.iterations;
  double scale = f.scale;
  if (!r.from_set) {
    out += ", \"inputs\": {\"set\": \"thesis\", \"skin_mm\": {\"porion_width\": " +
           json_number(f.skin_mm[0]) + ", \"nasion_occiput\": " + json_number(f.skin_mm[1]) +
           ", \"vertex_height\": " + json_number(f.skin_mm[2]) + "}, \"soft_tissue_mm\": {";
    for (int c = 0; c < ssm::fit::kContactCount; ++c) {
      out += (c ? ", " : "") + json_string(ssm::fit::contact_name(c)) + ": " +
             json_number(r.options.soft_tissue_mm[c]);
    }
    out += "}, \"soft_tissue_is_assumption\": true, \"measurement_sd_mm\": " +
           json_number(r.options.measurement_sd_mm);
  } else {
    const auto& sf = r.set_fit;
    iterations = sf.iterations;
    scale = sf.scale;
    out += ", \"inputs\": {\"set\": \"registry\", \"readings\": [";
    for (int i = 0; i < sf.count; ++i) {
      const auto* def = ssm::cranio::measurement_definition(sf.id[i]);
      out += std::string(i ? ", " : "") + "{\"name\": " + json_string(def->name) +
             ", \"definition_version\": " + std::to_string(def->version) +
             ", \"instrument\": " + json_string(ssm::cranio::instrument_name(def->instrument)) +
             ", \"skin_mm\": " + json_number(sf.skin_mm[i]) +
             ", \"sd_mm\": " + json_number(sf.sd_mm[i]) + "}";
    }
    out += "], \"soft_tissue_mm\": " + json_number(r.set_options.soft_tissue_mm) +
           ", \"soft_tissue_is_assumption\": true, \"reading_sd_is_assumption\": true";
  }
  if (r.age_months >= 0) {
    out += ", \"age_months\": " + std::to_string(r.age_months) + ", \"sex\": \"" +
           std::string(1, r.sex) + "\"";
  }
  out += "}, \"measurements\": {";
  if (!r.from_set) {
    for (int i = 0; i < ssm::fit::kMeasurementCount; ++i) {
      out += (i ? ", " : "") + json_string(ssm::fit::measurement_name(i)) +
             ": {\"bone_mm\": " + json_number(f.bone_mm[i]) +
             ", \"template_mm\": " + json_number(f.fitted_mm[i]) +
             ", \"residual_mm\": " + json_number(f.residual_mm[i]) + "}";
    }
  } else {
    const auto& sf = r.set_fit;
    for (int i = 0; i < sf.count; ++i) {
      out += (i ? ", " : "") + json_string(ssm::cranio::measurement_definition(sf.id[i])->name) +
             ": {\"bone_mm\": " + json_number(sf.bone_mm[i]) +
             ", \"template_mm\": " + json_number(sf.fitted_mm[i]) +
             ", \"residual_mm\": " + json_number(sf.residual_mm[i]) +
             ", \"sd_mm\": " + json_number(sf.sd_mm[i]) + "}";
    }
  }
  // Every registry measurement of the template (bone level, src/cranio/measurement_registry.h).
  out += "}, \"template_measurements_bone_mm\": {";
  for (int i = 0; i < ssm::cranio::kRegistryMeasurementCount; ++i) {
    out += (i ? ", " : "") + json_string(ssm::cranio::measurement_definition(i)->name) + ": " +
           json_number(r.registry_mm[i]);
  }
  out += std::string("}, \"frame\": {\"name\": ") +
         (r.head_frame_output ? "\"head\"" : "\"model\"") +
         ", \"head_frame_definition\": "
         "\"origin the porion midpoint; z up "
         "(normal of the porion-nasion plane, towards the vertex), y forward (in that plane, "
         "perpendicular to the porion line, towards the nasion), x lateral = y x z (along the "
         "porion line, towards porion_left on the shipped model); the outputs are in the "
         "frame named here\", "
         "\"model_frame\": {\"origin_mm\": " +
         vec(r.head_frame[0]) + ", \"lateral\": " + vec(r.head_frame[1]) +
         ", \"forward\": " + vec(r.head_frame[2]) + ", \"up\": " + vec(r.head_frame[3]) +
         "}}, \"landmarks_mm\": {";
  const char* landmark_names[4] = {"porion_left", "porion_right", "nasion", "occiput"};
  for (int l = 0; l < 4; ++l) {
    out += (l ? ", " : "") + json_string(landmark_names[l]) + ": " + vec(r.landmarks[l]);
  }
  out += "}, \"scale\": " + json_number(scale) + ", \"mahalanobis\": " + json_number(r.mahalanobis);
  if (!r.from_set) out += ", \"vertex_id\": " + std::to_string(f.vertex_id);
  out += ", \"iterations\": " + std::to_string(iterations) + ", \"weights\": " + weights +
         ", \"uncertainty\": {\"posterior_sd_mean_mm\": " + json_number(r.sd_mean) +
         ", \"posterior_sd_max_mm\": " + json_number(r.sd_max) + "}";
  if (r.measured) {
    out += ", \"head\": {\"head_circumference_bone_mm\": " +
           json_number(r.head_circumference_bone_mm) +
           ", \"head_circumference_skin_mm\": " + json_number(r.head_circumference_skin_mm) +
           ", \"cephalic_index\": " + json_number(r.cephalic_index) +
           ", \"cvai_percent\": " + json_number(r.cvai) +
           ", \"cvai_definition\": \"100 |d1 - d2| / max(d1, d2), diagonals at +-30 deg\"" +
           ", \"max_width_mm\": " + json_number(r.max_width_mm) +
           ", \"max_length_mm\": " + json_number(r.max_length_mm);
    if (!r.who_band.empty()) {
      out += ", \"who_2006\": {\"p3_cm\": " + json_number(r.who_p3_cm) +
             ", \"p50_cm\": " + json_number(r.who_p50_cm) +
             ", \"p97_cm\": " + json_number(r.who_p97_cm) +
             ", \"band\": " + json_string(r.who_band.c_str()) + "}";
    }
    out += "}";
  } else {
    out += ", \"head\": null, \"head_error\": " + json_string(r.indices_error.c_str());
  }
  out += age_prior_json(r.from_set ? r.set_fit.age_prior : r.fit.age_prior);
  out += ", \"template\": {\"vertices\": " + std::to_string(r.mesh.vertex_count()) +
         ", \"triangles\": " + std::to_string(r.mesh.face_count()) + ", \"units\": \"mm\"}";
  out += "}\n";
  return out;
}

bool write_template_outputs(const char* stl, const char* report, const char* uncertainty,
                            const char* picture, const TemplateResult& result) {
  // Everything is encoded first, then written as one set (tools/common/output_set.h): the
  // report last, carrying the sizes and checksums of the others; a failure before the renames
  // leaves every target as it was.
  ssm::Diagnostics diag;
  ssm_tools::OutputSet set;
  std::string bytes;
  if (ssm::encode_mesh(stl, result.mesh, &bytes, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit template: %s\n", diag.message());
    return false;
  }
  set.add("--out", stl, std::move(bytes));
  if (uncertainty != nullptr) {
    ssm::TriangleMesh coloured = result.mesh;
    coloured.scalar("posterior_sd").values = result.sd;
    coloured.color_channels = 3;
    coloured.colors.assign(3 * coloured.vertex_count(), 0);
    const float top = result.sd_max > 0 ? static_cast<float>(result.sd_max) : 1.0f;
    for (size_t v = 0; v < coloured.vertex_count(); ++v) {
      colour_map(result.sd[v] / top, &coloured.colors[3 * v]);
    }
    std::string ply;
    if (ssm::encode_mesh(uncertainty, coloured, &ply, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit template: %s\n", diag.message());
      return false;
    }
    set.add("--uncertainty", uncertainty, std::move(ply));
  }
  if (picture != nullptr) {
    std::string png;
    if (!render_picture(picture, result, &png)) return false;
    set.add("--picture", picture, std::move(png));
  }
  if (report != nullptr) {
    std::string json = template_report_json(result);
    json.insert(json.rfind('}'), ", \"outputs\": " + set.outputs_json());
    set.report("--report", report, std::move(json));
  }
  std::string error;
  if (!set.write(&error)) {
    std::fprintf(stderr, "ssmkit template: %s\n", error.c_str());
    return false;
  }
  return true;
}

void print_template_summary(const TemplateResult& r, const char* stl) {
  const auto& f = r.fit;
  std::printf("template       %s (%zu vertices, %zu triangles, mm)\n", stl, r.mesh.vertex_count(),
              r.mesh.face_count());
  std::printf("model          %s (crc32c %08x)\n", r.model_path.c_str(), r.model_crc32c);
  std::printf("                        skin     bone  template  residual (mm)\n");
  if (!r.from_set) {
    for (int i = 0; i < ssm::fit::kMeasurementCount; ++i) {
      std::printf("%-18s %8.2f %8.2f %9.2f %+9.3f\n", ssm::fit::measurement_name(i), f.skin_mm[i],
                  f.bone_mm[i], f.fitted_mm[i], f.residual_mm[i]);
    }
  } else {
    const auto& sf = r.set_fit;
    for (int i = 0; i < sf.count; ++i) {
      std::printf("%-18s %8.2f %8.2f %9.2f %+9.3f  (SD %.2f)\n",
                  ssm::cranio::measurement_definition(sf.id[i])->name, sf.skin_mm[i], sf.bone_mm[i],
                  sf.fitted_mm[i], sf.residual_mm[i], sf.sd_mm[i]);
    }
  }
  std::printf("shape          %.2f SD from the mean shape (Mahalanobis), scale %.4f\n",
              r.mahalanobis, r.from_set ? r.set_fit.scale : f.scale);
  std::printf("frame          %s\n", r.head_frame_output
                                         ? "head frame: origin the porion midpoint, x lateral, "
                                           "y forward, z up"
                                         : "the model's (--frame model)");
  std::printf("uncertainty    posterior SD mean %.2f mm, max %.2f mm\n", r.sd_mean, r.sd_max);
  if (r.measured) {
    std::printf(
        "head           circumference %.1f mm at the bone, %.1f mm at the skin; cephalic "
        "index %.1f; CVAI %.1f %%\n",
        r.head_circumference_bone_mm, r.head_circumference_skin_mm, r.cephalic_index, r.cvai);
  } else {
    std::printf("head           indices not measurable: %s\n", r.indices_error.c_str());
  }
  const ssm::fit::AgePriorReport& prior = r.from_set ? r.set_fit.age_prior : r.fit.age_prior;
  if (prior.applied) {
    std::printf(
        "age/sex prior  %d months, %s: head circumference %.1f +- %.1f mm (WHO 2006, skin), "
        "cephalic index %.1f +- %.1f (growth curves); template %.1f mm (bone) / %.1f\n",
        prior.age_months, prior.sex == ssm::cranio::WhoSex::kMale ? "boys" : "girls",
        prior.norms.head_circumference_mm, prior.norms.head_circumference_sd_mm,
        prior.norms.cephalic_index, prior.norms.cephalic_index_sd,
        prior.template_head_circumference_bone_mm, prior.template_cephalic_index);
  }
  if (!r.who_band.empty()) {
    std::printf("WHO 2006       %d months, %s: 3rd %.1f / 50th %.1f / 97th %.1f cm -> %s\n",
                r.age_months, r.sex == 'M' ? "boys" : "girls", r.who_p3_cm, r.who_p50_cm,
                r.who_p97_cm, r.who_band.c_str());
    if (r.who_band != "3rd-97th centile") {
      std::fprintf(stderr,
                   "ssmkit template: warning: the predicted head circumference (%.1f cm "
                   "at the skin) is %s for %d months (WHO 2006)\n",
                   r.head_circumference_skin_mm / 10, r.who_band.c_str(), r.age_months);
    }
  }
}

}  // namespace ssmkit
