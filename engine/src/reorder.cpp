// Memory order: the grains renumbered along rows of cells at fixed steps, so that neighbours
// in space are neighbours in memory (SimulationConfig::reorder_interval).
#include <algorithm>
#include <cmath>
#include <numeric>

#include "simulation_impl.hpp"

namespace granular::engine {

// Grains renumbered by the cell of their first sphere, cells taken row by row (one grain per
// cell on average), ties in the old order: spheres close in space become close in memory.
// Runs at fixed steps, so a run restored from a checkpoint renumbers at the same steps as the
// run that wrote it. Friction springs are keyed by the stable sphere ids.
void SimulationImpl::reorder() {
  const auto& grains = ps.grains;
  const auto& x = ps.x;
  const auto& y = ps.y;
  const std::size_t G = grains.size();
  if (G < 2) return;
  double x0 = x[0], x1 = x[0], y0 = y[0], y1 = y[0];
  for (const GrainInfo& gi : grains) {
    const std::size_t f = gi.first_sphere;
    if (!std::isfinite(x[f]) || !std::isfinite(y[f])) return;  // the health check reports it
    x0 = std::min(x0, x[f]); x1 = std::max(x1, x[f]);
    y0 = std::min(y0, y[f]); y1 = std::max(y1, y[f]);
  }
  // One grain per cell on average; on a line of grains, one per cell along it.
  const double h = std::max({std::sqrt((x1 - x0) * (y1 - y0) / static_cast<double>(G)),
                             std::max(x1 - x0, y1 - y0) / static_cast<double>(G), 1e-300});
  if (!std::isfinite(h) || !std::isfinite((x1 - x0) / h) || !std::isfinite((y1 - y0) / h)) return;
  const auto ncx = static_cast<std::uint64_t>(std::min((x1 - x0) / h, 1e9)) + 1;
  const auto ncy = static_cast<std::uint64_t>(std::min((y1 - y0) / h, 1e9)) + 1;
  std::vector<std::uint64_t> key(G);
  for (std::size_t q = 0; q < G; ++q) {
    const std::size_t f = grains[q].first_sphere;
    const auto cx = std::min(ncx - 1, static_cast<std::uint64_t>((x[f] - x0) / h));
    const auto cy = std::min(ncy - 1, static_cast<std::uint64_t>((y[f] - y0) / h));
    key[q] = cy * ncx + cx;
  }
  std::vector<std::uint32_t> order(G);
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return key[a] < key[b]; });
  bool same = true;
  for (std::size_t q = 0; q < G && same; ++q) same = order[q] == q;
  if (same) return;
  harvest_history();
  nl_valid = false;
  ps.permute_grains(order);
  ++reorders;
}

}  // namespace granular::engine
