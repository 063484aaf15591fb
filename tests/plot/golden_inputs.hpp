// The inputs of the plot golden test: a linear plot, a log-log plot and a snapshot that
// between them reach every branch of the writer (gaps, error bars, markers, legend, ticks).
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#ifndef GOLDEN_PLOT_NAMESPACE
#define GOLDEN_PLOT_NAMESPACE granular::plot
#endif

namespace golden {

inline GOLDEN_PLOT_NAMESPACE::PlotSpec linear_plot() {
  GOLDEN_PLOT_NAMESPACE::PlotSpec p;
  p.title = "Theta(t) <seed 1> & \"fit\"";
  p.x_label = "t since rotation start (T)";
  p.y_label = "Theta (rad)";
  GOLDEN_PLOT_NAMESPACE::Series line{"(a) composite", {}, {}, {}, false};
  for (int i = 0; i <= 40; ++i) {
    const double t = 0.25 * i;
    line.x.push_back(t);
    line.y.push_back(i == 17 ? std::nan("") : 0.4 + 0.05 * std::sin(t));
  }
  GOLDEN_PLOT_NAMESPACE::Series points{"mean ± sd", {1, 3, 5, 7, 9}, {0.41, 0.38, 0.45, 0.40, 0.43}, {0.02, 0.0, 0.03, 0.01, 0.05}, true};
  GOLDEN_PLOT_NAMESPACE::Series unlabelled{"", {0, 10}, {0.36, 0.36}, {}, false};
  p.series = {line, points, unlabelled};
  return p;
}

inline GOLDEN_PLOT_NAMESPACE::PlotSpec loglog_plot() {
  GOLDEN_PLOT_NAMESPACE::PlotSpec p{"Fig. 5: avalanche size distribution", "N_A (grains)", "h(N_A)", {}, true, true, 760, 460};
  GOLDEN_PLOT_NAMESPACE::Series h{"log-binned histogram", {}, {}, {}, true};
  for (double x = 1; x < 300; x *= 2) {
    const double d = 0.5 * std::pow(x, -1.6);
    h.x.push_back(x), h.y.push_back(d), h.y_err.push_back(0.9 * d);
  }
  GOLDEN_PLOT_NAMESPACE::Series fit{"least squares: m = -1.60", {}, {}, {}, false};
  for (double x = 1; x <= 300; x *= 1.2) fit.x.push_back(x), fit.y.push_back(0.5 * std::pow(x, -1.6));
  GOLDEN_PLOT_NAMESPACE::Series bad{"non-positive points are skipped", {-1, 0, 10}, {1e-3, 1e-2, 0.0}, {}, true};
  p.series = {h, fit, bad};
  return p;
}

/// A ring of wall disks (grain -1) around three grains of five disks each.
struct SnapshotInput {
  double t = 12.5;
  std::vector<double> x, y, radius;
  std::vector<std::int64_t> grain;
};

inline SnapshotInput snapshot_input() {
  SnapshotInput s;
  for (int k = 0; k < 24; ++k) {
    const double a = 2 * std::numbers::pi * k / 24;
    s.x.push_back(10 * std::cos(a)), s.y.push_back(10 * std::sin(a)), s.radius.push_back(1.2), s.grain.push_back(-1);
  }
  for (int g = 0; g < 3; ++g)
    for (int d = 0; d < 5; ++d) {
      s.x.push_back(-4.0 + 4.0 * g + (d % 2) * 0.8), s.y.push_back(-6.0 + 0.7 * d + g), s.radius.push_back(0.4 + 0.05 * d);
      s.grain.push_back(g);
    }
  return s;
}

}  // namespace golden
