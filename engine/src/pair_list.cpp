// Verlet-list upkeep of a run: when the list is stale, its rebuild with the per-pair slots
// (forces, m_eff) sized to it, and the friction history carried across through its store.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

#include "simulation_impl.hpp"
#include "team.hpp"

namespace granular::engine {

void SimulationImpl::harvest_history() {
  if (!history() || !nl_valid) return;
  hist.stash(nl, ps.uid);
}

void SimulationImpl::rebuild_list() {
  // A list made stale by motion holds the same spheres in the same order as the new one
  // (every edit of bodies, a renumbering and a load invalidate the list and go through the
  // keyed store): its springs are carried row by row. Both rows are sorted by partner index,
  // so one merge per row finds each pair's spring without the store's sort and searches,
  // the same values.
  const bool carry = history() && nl_valid && nl.n == n();
  if (carry) {
    std::swap(nl, nl_prev);
    hist.slot.swap(slot_prev);
  } else {
    harvest_history();
  }
  if (skin <= 0.0) {
    double s = 0.0;  // 0.2 x the mean grain-sphere radius
    for (double v : ps.r) s += v;
    skin = 0.2 * (ps.r.empty() ? 1.0 : s / static_cast<double>(ps.r.size()));
  }
  NeighborInput in{ps.x, ps.y, ps.r, walls.wx, walls.wy, walls.wr, skin, threads()};
  build_neighbor_list(in, nl, ns);
  bx = ps.x;
  by = ps.y;
  bwx = walls.wx;
  bwy = walls.wy;
  const std::size_t P = nl.size();
  pfx.assign(P, 0.0);
  pfy.assign(P, 0.0);
  if (friction()) pft.assign(P, 0.0);
  pair_meff.resize(P);
  const auto N = static_cast<std::int64_t>(n());
  const double* inv_m = ps.inv_m.data();
  if (carry) hist.slot.assign(P, 0.0);
  // Rows are independent: the same values for every thread count.
  on_team(N > 4096 ? threads() : 1, [&](int t, int nt) {
    for (std::int64_t q = N * t / nt; q < N * (t + 1) / nt; ++q) {
      const auto i = static_cast<std::size_t>(q);
      for (std::uint32_t k = nl.row_start[i]; k < nl.row_wall[i]; ++k) pair_meff[k] = 1.0 / (inv_m[i] + inv_m[nl.partner[k]]);
      for (std::uint32_t k = nl.row_wall[i]; k < nl.row_start[i + 1]; ++k) pair_meff[k] = 1.0 / inv_m[i];  // walls: infinite mass
      if (!carry) continue;
      std::uint32_t a = nl_prev.row_start[i];
      const std::uint32_t ae = nl_prev.row_start[i + 1];
      for (std::uint32_t k = nl.row_start[i]; k < nl.row_start[i + 1]; ++k) {
        const std::uint32_t j = nl.partner[k];
        while (a < ae && nl_prev.partner[a] < j) ++a;
        if (a < ae && nl_prev.partner[a] == j) hist.slot[k] = slot_prev[a];
      }
    }
  });
  if (history() && !carry) hist.distribute(nl, ps.uid);
  nl_valid = true;
  ++rebuilds;
}

// Largest displacement since the last build (grains, walls): max is order-independent.
bool SimulationImpl::list_stale(double sphere_reach, double wall_reach) const {
  if (!nl_valid || bx.size() != n() || bwx.size() != walls.size()) return true;
  double w2 = 0.0;
  for (std::size_t w = 0; w < walls.size(); ++w) {
    const double ex = walls.wx[w] - bwx[w], ey = walls.wy[w] - bwy[w];
    w2 = std::max(w2, ex * ex + ey * ey);
  }
  // Two partners approach by at most the sum of their displacements.
  const double dg = std::sqrt(pred_disp2) + sphere_reach;
  return !(dg + std::max(dg, std::sqrt(w2) + wall_reach) < skin);
}

}  // namespace granular::engine
