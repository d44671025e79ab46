#include "correspond/correspondence_map.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace ssm::correspond {
namespace {

param::DiscPatch disc_of(const Patch& patch, std::vector<double>* positions) {
  positions->assign(patch.mesh.positions.begin(), patch.mesh.positions.end());
  return param::DiscPatch{*positions, patch.mesh.triangles};
}

}  // namespace

Status average_base_domains(std::span<const Decomposition* const> meshes, BaseDomains* out,
                            Diagnostics& diag) {
  if (meshes.empty()) {
    return diag.fail(Status::kInvalidArgument, "base domains: no decomposed meshes");
  }
  const size_t cells = meshes[0]->patches.size();
  std::vector<std::vector<double>> sums(cells);
  for (size_t c = 0; c < cells; ++c) sums[c].assign(meshes[0]->patches[c].edge_lengths.size(), 0.0);
  for (size_t i = 0; i < meshes.size(); ++i) {
    const Decomposition& mesh = *meshes[i];
    if (mesh.patches.size() != cells) {
      return diag.fail(Status::kInvalidArgument,
                       "base domains: mesh %zu has %zu cells, mesh 0 has %zu (not one complex)", i,
                       mesh.patches.size(), cells);
    }
    for (size_t c = 0; c < cells; ++c) {
      const std::vector<double>& lengths = mesh.patches[c].edge_lengths;
      if (lengths.size() != sums[c].size()) {
        return diag.fail(
            Status::kInvalidArgument,
            "base domains: cell %zu has %zu boundary curves on mesh %zu, %zu on mesh 0", c,
            lengths.size(), i, sums[c].size());
      }
      double perimeter = 0;
      for (double l : lengths) perimeter += l;
      if (!(perimeter > 0) || !std::isfinite(perimeter)) {
        return diag.fail(Status::kInvalidArgument,
                         "base domains: cell %zu of mesh %zu has no boundary length", c, i);
      }
      // Relative lengths, so that meshes of different sizes weigh the same.
      for (size_t k = 0; k < lengths.size(); ++k) sums[c][k] += lengths[k] / perimeter;
    }
  }
  out->corner_fraction.assign(cells, {});
  out->kind.assign(cells, param::BaseDomain::kPolygon);
  for (size_t c = 0; c < cells; ++c) {
    const size_t corners = sums[c].size();
    double total = 0;
    for (double s : sums[c]) total += s;
    std::vector<double>& fraction = out->corner_fraction[c];
    fraction.resize(corners);
    double run = 0;
    for (size_t k = 0; k < corners; ++k) {
      fraction[k] = run / total;
      run += sums[c][k];
    }
    // A polygon needs three corners to be a convex domain with an interior.
    if (corners < 3) out->kind[c] = param::BaseDomain::kCircle;
  }
  return Status::kOk;
}

Status parameterize_mesh(const Decomposition& decomposition, const BaseDomains& domains,
                         ParameterizedMesh* out, Diagnostics& diag) {
  const size_t cells = decomposition.patches.size();
  if (domains.corner_fraction.size() != cells || domains.kind.size() != cells) {
    return diag.fail(Status::kInvalidArgument, "parameterize: %zu base domains for %zu cells",
                     domains.corner_fraction.size(), cells);
  }
  out->decomposition = &decomposition;
  out->patches.clear();
  out->patches.resize(cells);
  const size_t vertices = decomposition.mesh.vertex_count();
  out->vertex_patch.assign(vertices, UINT32_MAX);
  out->vertex_patch_vertex.assign(vertices, UINT32_MAX);
  std::vector<double> positions, boundary_uv;
  std::vector<uint32_t> loop, corners;
  for (size_t c = 0; c < cells; ++c) {
    const Patch& patch = decomposition.patches[c];
    PatchParameterization& result = out->patches[c];
    const auto start = std::chrono::steady_clock::now();
    const param::DiscPatch disc = disc_of(patch, &positions);
    if (patch.corners.size() != domains.corner_fraction[c].size()) {
      return diag.fail(Status::kInvalidArgument,
                       "parameterize: cell %zu has %zu corners, its base domain %zu", c,
                       patch.corners.size(), domains.corner_fraction[c].size());
    }
    // The loop rotated to start at corner 0, so the corners' loop indices increase.
    const size_t shift = patch.corners.empty() ? 0 : patch.corners[0];
    loop.resize(patch.loop.size());
    for (size_t i = 0; i < loop.size(); ++i) loop[i] = patch.loop[(i + shift) % loop.size()];
    corners.resize(patch.corners.size());
    for (size_t k = 0; k < corners.size(); ++k) {
      corners[k] = static_cast<uint32_t>((patch.corners[k] + loop.size() - shift) % loop.size());
    }
    if (param::place_boundary(disc, loop, corners, domains.corner_fraction[c], domains.kind[c],
                              &boundary_uv, diag) != Status::kOk) {
      return diag.add_context("parameterize: cell %zu: ", c);
    }
    param::ParameterizeReport report{};
    if (param::parameterize_mean_value(disc, loop, boundary_uv, &result.uv, &report, diag) !=
        Status::kOk) {
      return diag.add_context("parameterize: cell %zu: ", c);
    }
    result.orientation = param::check_orientation(disc, result.uv);
    if (result.orientation.flipped != 0) {
      // A face whose three corners all lie on one straight side of the polygon (an "ear" of
      // the cut: two cut edges and a chord) has zero parameter area by construction. It is
      // harmless - it maps onto a stretch of the side - and is allowed; anything else that is
      // not positively oriented means the map is not bijective.
      std::vector<uint8_t> on_boundary(patch.mesh.vertex_count(), 0);
      for (uint32_t v : loop) on_boundary[v] = 1;
      size_t bad = 0;
      double worst = 0;
      for (size_t f = 0; f < patch.mesh.face_count(); ++f) {
        const uint32_t* t = &patch.mesh.triangles[3 * f];
        const double* a = &result.uv[2 * size_t{t[0]}];
        const double* b = &result.uv[2 * size_t{t[1]}];
        const double* q = &result.uv[2 * size_t{t[2]}];
        const double area = 0.5 * ((b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]));
        if (area > 0) continue;
        const bool ear =
            on_boundary[t[0]] && on_boundary[t[1]] && on_boundary[t[2]] && std::fabs(area) < 1e-12;
        if (ear) {
          ++result.boundary_ears;
        } else {
          ++bad;
          worst = std::min(worst, area);
        }
      }
      if (bad != 0) {
        return diag.fail(Status::kInvalidArgument,
                         "parameterize: cell %zu: %zu parameter triangles are not positively "
                         "oriented (min signed area %.3g): the map is not bijective",
                         c, bad, worst);
      }
    }
    result.distortion = param::measure_distortion(disc, result.uv);
    if (result.locator.build(result.uv, patch.mesh.triangles, diag) != Status::kOk) {
      return diag.add_context("parameterize: cell %zu: ", c);
    }
    result.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    for (size_t v = 0; v < patch.to_cut_vertex.size(); ++v) {
      const uint32_t cut = patch.to_cut_vertex[v];
      if (out->vertex_patch[cut] == UINT32_MAX) {
        out->vertex_patch[cut] = static_cast<uint32_t>(c);
        out->vertex_patch_vertex[cut] = static_cast<uint32_t>(v);
      }
    }
  }
  for (size_t v = 0; v < vertices; ++v) {
    if (out->vertex_patch[v] == UINT32_MAX) {
      return diag.fail(Status::kInvalidArgument,
                       "parameterize: vertex %zu of the cut mesh is in no cell", v);
    }
  }
  return Status::kOk;
}

Status map_into_target(const ParameterizedMesh& reference, const ParameterizedMesh& target,
                       std::vector<MappedPoint>* mapped, std::vector<float>* positions,
                       Diagnostics& diag) {
  if (reference.patches.size() != target.patches.size()) {
    return diag.fail(Status::kInvalidArgument,
                     "correspondence: the reference has %zu cells, the target %zu",
                     reference.patches.size(), target.patches.size());
  }
  const size_t vertices = reference.vertex_patch.size();
  mapped->resize(vertices);
  positions->resize(3 * vertices);
  const Decomposition& into = *target.decomposition;
  for (size_t v = 0; v < vertices; ++v) {
    const uint32_t c = reference.vertex_patch[v];
    const uint32_t pv = reference.vertex_patch_vertex[v];
    const double u = reference.patches[c].uv[2 * size_t{pv}];
    const double w = reference.patches[c].uv[2 * size_t{pv} + 1];
    uint32_t face = 0;
    double bary[3];
    if (!target.patches[c].locator.locate(u, w, &face, bary)) {
      return diag.fail(Status::kInvalidArgument,
                       "correspondence: reference vertex %zu (cell %u, parameter %.6f %.6f) is "
                       "outside the target's base domain",
                       v, c, u, w);
    }
    const Patch& patch = into.patches[c];
    MappedPoint& point = (*mapped)[v];
    point.face = patch.faces[face];
    const uint32_t* corners = &patch.mesh.triangles[3 * size_t{face}];
    const uint32_t* cut_corners = &into.mesh.triangles[3 * size_t{point.face}];
    for (int axis = 0; axis < 3; ++axis) {
      double x = 0;
      for (int k = 0; k < 3; ++k)
        x += bary[k] * patch.mesh.positions[3 * size_t{corners[k]} + axis];
      (*positions)[3 * v + axis] = static_cast<float>(x);
    }
    // The weights in the cut mesh's corner order (patch faces keep the corners' order, but the
    // patch's vertex ids differ: match them through to_cut_vertex).
    for (int k = 0; k < 3; ++k) {
      const uint32_t cut = patch.to_cut_vertex[corners[k]];
      int slot = 0;
      while (slot < 3 && cut_corners[slot] != cut) ++slot;
      if (slot == 3) {
        return diag.fail(Status::kInternal,
                         "correspondence: patch face %u of cell %u does not match cut-mesh face %u",
                         face, c, point.face);
      }
      point.bary[slot] = bary[k];
    }
  }
  return Status::kOk;
}

}  // namespace ssm::correspond
