// SVG line plots and snapshots of disks, shared by the daemon's plot routes, `granulard
// reproduce` and `bench accuracy`. Standard library only: no engine, scene or JSON type.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace granular::plot {

/// Marker shapes, so that series told apart by shape stay apart in grey print.
enum class Marker { circle, square, triangle, diamond };

struct Series {
  std::string label;
  std::vector<double> x, y;
  std::vector<double> y_err;  ///< optional error bars (same length as y, or empty)
  bool markers = false;       ///< points instead of a line
  int colour = -1;            ///< palette index; -1: the series' position (a fit can share its points' colour)
  bool dashed = false;        ///< dashed line, e.g. a fit drawn in its data's colour
  bool dotted = false;        ///< dotted line (when not dashed): a third line style
  Marker shape = Marker::circle;  ///< of the markers (and of the legend's sample)
  bool joined = false;        ///< with markers: also a line through the points in their order
};

struct PlotSpec {
  std::string title;
  std::string x_label;  ///< with unit, e.g. "t (T)"
  std::string y_label;
  std::vector<Series> series;
  bool log_x = false, log_y = false;
  int width = 720, height = 440;
};

/// Disks to draw, as parallel arrays (a view: the caller keeps them alive). Lengths may
/// differ; the shortest of x, y, radius counts.
struct Disks {
  double t = 0.0;                      ///< time shown after the title (unit: T)
  std::span<const double> x, y, radius;
  std::span<const std::int64_t> grain; ///< grain id per disk, -1 for walls (grey); may be empty
};

/// A complete, well-formed SVG document with axes, ticks, labels, title and legend.
std::string render_plot(const PlotSpec& spec);
/// Disks in one colour per grain (the five disks of a composite grain share it), walls grey.
std::string render_snapshot(const Disks& disks, const std::string& title);

}  // namespace granular::plot
