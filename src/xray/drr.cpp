#include "xray/drr.h"

#include <algorithm>
#include <cmath>

namespace ssm::xray {

namespace {

struct DrrJob {
  const VolumeView* volume;
  const Camera* camera;
  DrrOptions options;
  double inverse[3][3];  // world -> index: index = inverse * (x - origin)
  double step;
  float* out;
};

// The trilinear interpolant at continuous index q, inside [0, size - 1]^3 (clamped there).
float trilinear(const VolumeView& v, const double q[3]) {
  size_t base[3];
  double f[3];
  for (int a = 0; a < 3; ++a) {
    const double top = static_cast<double>(v.size[a] - 1);
    const double x = std::clamp(q[a], 0.0, top);
    size_t i = static_cast<size_t>(x);
    if (v.size[a] > 1 && i >= v.size[a] - 1) i = v.size[a] - 2;
    if (v.size[a] == 1) i = 0;
    base[a] = i;
    f[a] = v.size[a] == 1 ? 0.0 : x - static_cast<double>(i);
  }
  const size_t sx = 1, sy = v.size[0], sz = size_t{v.size[0]} * v.size[1];
  const size_t dx = v.size[0] > 1 ? sx : 0, dy = v.size[1] > 1 ? sy : 0,
               dz = v.size[2] > 1 ? sz : 0;
  const float* p = v.values + base[0] * sx + base[1] * sy + base[2] * sz;
  const double c00 = p[0] + f[0] * (p[dx] - p[0]);
  const double c10 = p[dy] + f[0] * (p[dy + dx] - p[dy]);
  const double c01 = p[dz] + f[0] * (p[dz + dx] - p[dz]);
  const double c11 = p[dz + dy] + f[0] * (p[dz + dy + dx] - p[dz + dy]);
  const double c0 = c00 + f[1] * (c10 - c00);
  const double c1 = c01 + f[1] * (c11 - c01);
  return static_cast<float>(c0 + f[2] * (c1 - c0));
}

double attenuation(const DrrOptions& o, double value) {
  if (o.values == VolumeValues::kHounsfield) {
    return std::max(0.0, o.mu_water * (1.0 + value / 1000.0));
  }
  return o.scale * value;
}

void drr_rows(void* user, size_t begin, size_t end, unsigned) {
  const auto* job = static_cast<const DrrJob*>(user);
  const Camera& c = *job->camera;
  const VolumeView& v = *job->volume;
  double source_index[3];
  for (int a = 0; a < 3; ++a) {
    source_index[a] = 0;
    for (int k = 0; k < 3; ++k) {
      source_index[a] += job->inverse[a][k] * (c.source[k] - v.origin[k]);
    }
  }
  for (size_t row = begin; row < end; ++row) {
    for (uint32_t column = 0; column < c.width; ++column) {
      double pixel[3];
      detector_point(c, column, static_cast<double>(row), pixel);
      double d[3], length = 0;
      for (int k = 0; k < 3; ++k) {
        d[k] = pixel[k] - c.source[k];
        length += d[k] * d[k];
      }
      length = std::sqrt(length);
      for (double& x : d) x /= length;
      // The ray in index space: q(t) = source_index + t dq, t in length units.
      double dq[3];
      for (int a = 0; a < 3; ++a) {
        dq[a] = 0;
        for (int k = 0; k < 3; ++k) dq[a] += job->inverse[a][k] * d[k];
      }
      double t0 = 0, t1 = length;
      for (int a = 0; a < 3 && t0 < t1; ++a) {
        const double top = static_cast<double>(v.size[a] - 1);
        if (std::fabs(dq[a]) < 1e-300) {
          if (source_index[a] < 0 || source_index[a] > top) t1 = t0;
          continue;
        }
        double ta = (0 - source_index[a]) / dq[a], tb = (top - source_index[a]) / dq[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
      }
      double sum = 0;
      if (t1 > t0) {
        const double span = t1 - t0;
        const double steps = std::max(1.0, std::ceil(span / job->step));
        const double ds = span / steps;
        const auto n = static_cast<size_t>(steps);
        for (size_t s = 0; s < n; ++s) {
          const double t = t0 + (static_cast<double>(s) + 0.5) * ds;
          const double q[3] = {source_index[0] + t * dq[0], source_index[1] + t * dq[1],
                               source_index[2] + t * dq[2]};
          sum += attenuation(job->options, trilinear(v, q));
        }
        sum *= ds;
      }
      job->out[row * c.width + column] = static_cast<float>(sum);
    }
  }
}

bool finite3(const double x[3]) {
  return std::isfinite(x[0]) && std::isfinite(x[1]) && std::isfinite(x[2]);
}

}  // namespace

Status drr_line_integrals(const VolumeView& volume, const Camera& camera, const DrrOptions& options,
                          float* out, size_t count, ThreadPool* pool, DrrReport* report,
                          Diagnostics& diag) {
  if (out == nullptr) return diag.fail(Status::kNullArgument, "DRR: the output image is NULL");
  if (volume.values == nullptr) return diag.fail(Status::kNullArgument, "DRR: volume values NULL");
  if (validate_camera(camera, diag) != Status::kOk) return diag.add_context("DRR: ");
  const size_t pixels = size_t{camera.width} * camera.height;
  if (count < pixels) {
    return diag.fail(Status::kBufferTooSmall, "DRR: output holds %zu floats, the camera has %zu",
                     count, pixels);
  }
  for (int a = 0; a < 3; ++a) {
    if (volume.size[a] == 0) {
      return diag.fail(Status::kInvalidArgument, "DRR: volume size[%d] is 0", a);
    }
    if (!std::isfinite(volume.spacing[a]) || !(volume.spacing[a] > 0)) {
      return diag.fail(Status::kInvalidArgument, "DRR: volume spacing[%d] is %g (must be > 0)", a,
                       volume.spacing[a]);
    }
    if (!finite3(volume.axis[a])) {
      return diag.fail(Status::kNonFinite, "DRR: volume axis[%d] is not finite", a);
    }
  }
  if (!finite3(volume.origin)) return diag.fail(Status::kNonFinite, "DRR: volume origin");
  if (!std::isfinite(options.step) || options.step < 0) {
    return diag.fail(Status::kInvalidArgument, "DRR: step %g (must be >= 0)", options.step);
  }
  if (!std::isfinite(options.scale) || !std::isfinite(options.mu_water) || options.mu_water < 0) {
    return diag.fail(Status::kInvalidArgument, "DRR: scale %g / mu_water %g", options.scale,
                     options.mu_water);
  }
  if (options.values != VolumeValues::kAttenuation && options.values != VolumeValues::kHounsfield) {
    return diag.fail(Status::kInvalidArgument, "DRR: unknown volume value kind %u",
                     static_cast<unsigned>(options.values));
  }
  // M: columns axis[a] * spacing[a]; its inverse maps world offsets to index offsets.
  double m[3][3];
  for (int r = 0; r < 3; ++r) {
    for (int a = 0; a < 3; ++a) m[r][a] = volume.axis[a][r] * volume.spacing[a];
  }
  const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                     m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                     m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  double scale = 1;
  for (int a = 0; a < 3; ++a) scale *= volume.spacing[a];
  if (!(std::fabs(det) > 1e-9 * scale)) {
    return diag.fail(Status::kInvalidArgument, "DRR: the volume axes do not span 3-D");
  }
  DrrJob job;
  job.volume = &volume;
  job.camera = &camera;
  job.options = options;
  job.out = out;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      const int r1 = (c + 1) % 3, r2 = (c + 2) % 3, c1 = (r + 1) % 3, c2 = (r + 2) % 3;
      job.inverse[r][c] = (m[r1][c1] * m[r2][c2] - m[r1][c2] * m[r2][c1]) / det;
    }
  }
  const double finest = std::min({volume.spacing[0], volume.spacing[1], volume.spacing[2]});
  job.step = options.step > 0 ? options.step : 0.5 * finest;
  if (pool != nullptr) {
    pool->parallel_for(camera.height, 1, drr_rows, &job);
  } else {
    drr_rows(&job, 0, camera.height, 0);
  }
  if (report != nullptr) {
    *report = DrrReport{};
    for (size_t i = 0; i < pixels; ++i) {
      if (out[i] > 0) ++report->covered;
      report->max_line_integral = std::max(report->max_line_integral, double{out[i]});
    }
  }
  return Status::kOk;
}

void drr_intensity(const float* line_integral, size_t count, double i0, float* intensity) {
  for (size_t i = 0; i < count; ++i) {
    intensity[i] = static_cast<float>(i0 * std::exp(-double{line_integral[i]}));
  }
}

}  // namespace ssm::xray
