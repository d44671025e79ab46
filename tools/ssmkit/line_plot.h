// Line plots as PNG (cairo), for the CLI reports: panels side by side, each with axes, ticks,
// a title and series with optional +-1 SD bands.
#pragma once

#include <string>
#include <vector>

namespace ssmkit {

struct PlotSeries {
  std::string label;
  double rgb[3] = {0, 0, 0};
  std::vector<double> x, y;
  std::vector<double> sd;  // empty, or one per point: a shaded band y +- sd
};

struct PlotPanel {
  std::string title, x_label, y_label;
  std::vector<PlotSeries> series;
  bool y_from_zero = true;
  bool legend_bottom = false;  // legend at the bottom right (for rising curves)
};

// Renders the panels in a row and writes the PNG atomically. Prints the error and returns false
// on failure.
bool write_line_plot_png(const char* command, const char* path,
                         const std::vector<PlotPanel>& panels, const std::string& caption);

// The same PNG in memory (`path` only names it in messages), for a caller that writes it as
// part of a set of outputs.
bool render_line_plot_png(const char* command, const char* path,
                          const std::vector<PlotPanel>& panels, const std::string& caption,
                          std::string* png);

}  // namespace ssmkit
