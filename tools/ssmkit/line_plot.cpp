#include "line_plot.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/diagnostics.h"
#include "core/file_io.h"

namespace ssmkit {
namespace {

constexpr int kPanelWidth = 520;
constexpr int kPanelHeight = 420;
constexpr int kCaptionHeight = 34;

// A "nice" tick step (1, 2 or 5 times a power of ten) giving about `count` ticks over `span`.
double tick_step(double span, int count) {
  const double raw = span / count;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  const double fraction = raw / power;
  return power * (fraction < 1.5 ? 1 : fraction < 3.5 ? 2 : fraction < 7.5 ? 5 : 10);
}

void text_at(cairo_t* cr, double x, double y, const std::string& text, double align_x,
             double align_y) {
  cairo_text_extents_t extents;
  cairo_text_extents(cr, text.c_str(), &extents);
  cairo_move_to(cr, x - align_x * extents.width - extents.x_bearing,
                y - align_y * extents.height - extents.y_bearing);
  cairo_show_text(cr, text.c_str());
}

std::string number_text(double value, double step) {
  char text[32];
  const int decimals = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step)));
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

void draw_panel(cairo_t* cr, const PlotPanel& panel, double left, double top) {
  const double x0 = left + 70, x1 = left + kPanelWidth - 20;
  const double y0 = top + kPanelHeight - 55, y1 = top + 40;  // y0: bottom of the plot area

  double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
  for (const auto& s : panel.series) {
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i])) continue;
      const double sd = s.sd.empty() ? 0 : s.sd[i];
      xmin = std::min(xmin, s.x[i]);
      xmax = std::max(xmax, s.x[i]);
      ymin = std::min(ymin, s.y[i] - sd);
      ymax = std::max(ymax, s.y[i] + sd);
    }
  }
  if (!std::isfinite(xmin)) {
    xmin = 0, xmax = 1, ymin = 0, ymax = 1;
  }
  if (panel.y_from_zero) ymin = std::min(0.0, ymin);
  if (xmax <= xmin) xmax = xmin + 1;
  if (ymax <= ymin) ymax = ymin + 1;
  const double ystep = tick_step(ymax - ymin, 6);
  ymin = std::floor(ymin / ystep) * ystep;
  ymax = std::ceil(ymax / ystep) * ystep;
  const double xstep = std::max(1.0, std::round(tick_step(xmax - xmin, 8)));
  auto px = [&](double x) { return x0 + (x - xmin) / (xmax - xmin) * (x1 - x0); };
  auto py = [&](double y) { return y0 - (y - ymin) / (ymax - ymin) * (y0 - y1); };

  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_line_width(cr, 1);
  cairo_set_font_size(cr, 12);
  for (double y = ymin; y <= ymax + 1e-9 * ystep; y += ystep) {
    cairo_set_source_rgb(cr, 0.88, 0.88, 0.88);
    cairo_move_to(cr, x0, std::round(py(y)) + 0.5);
    cairo_line_to(cr, x1, std::round(py(y)) + 0.5);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
    text_at(cr, x0 - 6, py(y), number_text(y, ystep), 1.0, 0.5);
  }
  for (double x = std::ceil(xmin / xstep) * xstep; x <= xmax + 1e-9; x += xstep) {
    cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
    cairo_move_to(cr, std::round(px(x)) + 0.5, y0);
    cairo_line_to(cr, std::round(px(x)) + 0.5, y0 + 5);
    cairo_stroke(cr);
    text_at(cr, px(x), y0 + 8, number_text(x, 1), 0.5, 0.0);
  }
  cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
  cairo_rectangle(cr, x0 + 0.5, y1 + 0.5, x1 - x0, y0 - y1);
  cairo_stroke(cr);
  text_at(cr, (x0 + x1) / 2, y0 + 30, panel.x_label, 0.5, 0.0);
  cairo_save(cr);
  cairo_move_to(cr, left + 16, (y0 + y1) / 2);
  cairo_rotate(cr, -M_PI / 2);
  cairo_text_extents_t extents;
  cairo_text_extents(cr, panel.y_label.c_str(), &extents);
  cairo_rel_move_to(cr, -extents.width / 2, 0);
  cairo_show_text(cr, panel.y_label.c_str());
  cairo_restore(cr);
  cairo_set_font_size(cr, 15);
  text_at(cr, (x0 + x1) / 2, top + 14, panel.title, 0.5, 0.0);

  cairo_save(cr);
  cairo_rectangle(cr, x0, y1, x1 - x0, y0 - y1);
  cairo_clip(cr);
  for (const auto& s : panel.series) {
    if (!s.sd.empty() && s.x.size() > 1) {
      cairo_set_source_rgba(cr, s.rgb[0], s.rgb[1], s.rgb[2], 0.18);
      for (size_t i = 0; i < s.x.size(); ++i) cairo_line_to(cr, px(s.x[i]), py(s.y[i] + s.sd[i]));
      for (size_t i = s.x.size(); i-- > 0;) cairo_line_to(cr, px(s.x[i]), py(s.y[i] - s.sd[i]));
      cairo_close_path(cr);
      cairo_fill(cr);
    }
    cairo_set_source_rgb(cr, s.rgb[0], s.rgb[1], s.rgb[2]);
    cairo_set_line_width(cr, 2);
    for (size_t i = 0; i < s.x.size(); ++i) cairo_line_to(cr, px(s.x[i]), py(s.y[i]));
    cairo_stroke(cr);
    for (size_t i = 0; i < s.x.size(); ++i) {
      cairo_arc(cr, px(s.x[i]), py(s.y[i]), 3, 0, 2 * M_PI);
      cairo_fill(cr);
    }
  }
  cairo_restore(cr);

  // Legend, top right inside the plot.
  cairo_set_font_size(cr, 12);
  double ly = panel.legend_bottom ? y0 - 16 - 18.0 * (panel.series.size() - 1) : y1 + 16;
  for (const auto& s : panel.series) {
    cairo_text_extents_t e;
    cairo_text_extents(cr, s.label.c_str(), &e);
    cairo_set_source_rgb(cr, s.rgb[0], s.rgb[1], s.rgb[2]);
    cairo_set_line_width(cr, 2);
    cairo_move_to(cr, x1 - e.width - 40, ly);
    cairo_line_to(cr, x1 - e.width - 16, ly);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    text_at(cr, x1 - 10, ly, s.label, 1.0, 0.5);
    ly += 18;
  }
}

cairo_status_t append_bytes(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

}  // namespace

bool write_line_plot_png(const char* command, const char* path,
                         const std::vector<PlotPanel>& panels, const std::string& caption) {
  std::string png;
  if (!render_line_plot_png(command, path, panels, caption, &png)) return false;
  ssm::Diagnostics diag;
  if (ssm::write_file_atomically(path, png, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit %s: %s\n", command, diag.message());
    return false;
  }
  return true;
}

bool render_line_plot_png(const char* command, const char* path,
                          const std::vector<PlotPanel>& panels, const std::string& caption,
                          std::string* png_out) {
  const int width = kPanelWidth * static_cast<int>(std::max<size_t>(panels.size(), 1));
  const int height = kPanelHeight + kCaptionHeight;
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height);
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  for (size_t p = 0; p < panels.size(); ++p) {
    draw_panel(cr, panels[p], static_cast<double>(p) * kPanelWidth, 0);
  }
  cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
  cairo_set_font_size(cr, 12);
  text_at(cr, 12, kPanelHeight + kCaptionHeight / 2.0, caption, 0.0, 0.5);
  std::string png;
  const cairo_status_t status =
      cairo_status(cr) != CAIRO_STATUS_SUCCESS
          ? cairo_status(cr)
          : cairo_surface_write_to_png_stream(surface, append_bytes, &png);
  cairo_destroy(cr);
  cairo_surface_destroy(surface);
  if (status != CAIRO_STATUS_SUCCESS) {
    std::fprintf(stderr, "ssmkit %s: drawing %s failed: %s\n", command, path,
                 cairo_status_to_string(status));
    return false;
  }
  *png_out = std::move(png);
  return true;
}

}  // namespace ssmkit
