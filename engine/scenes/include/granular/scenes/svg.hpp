// SVG rendering shared by the daemon's plot routes and `granulard reproduce`.
#pragma once

#include <string>
#include <vector>

#include "granular/scenes/scenario.hpp"

namespace granular::scenes {

struct Series {
  std::string label;
  std::vector<double> x, y;
  std::vector<double> y_err;  ///< optional error bars (same length as y, or empty)
  bool markers = false;       ///< points instead of a line
};

struct PlotSpec {
  std::string title;
  std::string x_label;  ///< with unit, e.g. "t (T)"
  std::string y_label;
  std::vector<Series> series;
  bool log_x = false, log_y = false;
  int width = 720, height = 440;
};

/// A complete, well-formed SVG document with axes, ticks, labels, title and legend.
std::string render_plot(const PlotSpec& spec);
/// Grains and walls of a frame as disks (composite grains as their five disks).
std::string render_snapshot(const Frame& frame, const std::string& title);

}  // namespace granular::scenes
