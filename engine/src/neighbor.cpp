// Neighbour search: the cell list that builds the Verlet list with skin (big spheres in every
// cell they reach), its transpose for the gather, and the O(N^2) reference.
#include "granular/engine/neighbor.hpp"
#include "team.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>


namespace granular::engine {

namespace {

struct View {
  const NeighborInput& in;
  std::uint32_t n;
  double X(std::uint32_t a) const { return a < n ? in.x[a] : in.wx[a - n]; }
  double Y(std::uint32_t a) const { return a < n ? in.y[a] : in.wy[a - n]; }
  double R(std::uint32_t a) const { return a < n ? in.r[a] : in.wr[a - n]; }
  bool near(std::uint32_t a, std::uint32_t b, double skin) const {
    const double dx = X(a) - X(b), dy = Y(a) - Y(b), c = R(a) + R(b) + skin;
    return dx * dx + dy * dy < c * c;
  }
};

// Lower and upper quantile of the finite values (robust grid bounds: a few escaped
// spheres must not blow up the grid; they are clamped into the border cells, which
// keeps the 3x3 search complete because clamping never increases distances).
std::pair<double, double> robust_range(std::vector<double>& v, double lo_q) {
  if (v.empty()) return {0.0, 0.0};
  const auto lo_i = static_cast<std::size_t>(lo_q * static_cast<double>(v.size() - 1));
  const auto hi_i = v.size() - 1 - lo_i;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(lo_i), v.end());
  const double lo = v[lo_i];
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(hi_i), v.end());
  return {lo, v[hi_i]};
}

}  // namespace

void build_neighbor_list(const NeighborInput& in, NeighborList& out, NeighborScratch& sc) {
  const auto n = static_cast<std::uint32_t>(in.x.size());
  const auto nw = static_cast<std::uint32_t>(in.wx.size());
  const std::uint32_t N = n + nw;
  const View V{in, n};
  out.n = n;
  out.row_start.assign(n + 1, 0);
  out.row_wall.assign(n, 0);
  out.partner.clear();
  out.col_start.assign(n + 1, 0);
  out.col_entry.clear();
  if (n == 0) return;
  const double skin = std::max(in.skin, 0.0);

  // Cell size from the typical sphere: twice the median radius caps the "small" class.
  auto& tmp = sc.tmp;
  tmp.resize(N);
  for (std::uint32_t a = 0; a < N; ++a) tmp[a] = V.R(a);
  std::nth_element(tmp.begin(), tmp.begin() + N / 2, tmp.end());
  const double median = tmp[N / 2];
  double r_max = 0.0;
  for (std::uint32_t a = 0; a < N; ++a) r_max = std::max(r_max, V.R(a));
  const double r_small = std::min(r_max, 2.0 * median);
  double h = 2.0 * r_small + skin;
  if (!(h > 0.0)) h = 1.0;

  // Grid bounds.
  auto range = [&](bool ycoord, double q) {
    tmp.clear();
    for (std::uint32_t a = 0; a < N; ++a) {
      const double c = ycoord ? V.Y(a) : V.X(a);
      if (std::isfinite(c)) tmp.push_back(c);
    }
    return robust_range(tmp, q);
  };
  // Plain variables, not structured bindings: the lambdas below capture them, which clang 14
  // (the fuzz build) does not allow for bindings.
  const auto [x_lo, x_hi] = range(false, 0.0);
  const auto [y_lo, y_hi] = range(true, 0.0);
  double x0 = x_lo, x1 = x_hi, y0 = y_lo, y1 = y_hi;  // narrowed below when the box is too big
  const double cap = 4.0 * N + 64.0;
  auto ncells = [&](double hx) {
    return (std::floor((x1 - x0) / hx) + 1.0) * (std::floor((y1 - y0) / hx) + 1.0);
  };
  if (ncells(h) > cap) {
    std::tie(x0, x1) = range(false, 0.001);
    std::tie(y0, y1) = range(true, 0.001);
    while (ncells(h) > cap) h *= 1.5;
  }
  const auto nx = static_cast<std::int64_t>(std::floor((x1 - x0) / h)) + 1;
  const auto ny = static_cast<std::int64_t>(std::floor((y1 - y0) / h)) + 1;
  const double inv_h = 1.0 / h;
  auto cell_coord = [&](double c, double c0, std::int64_t nc) -> std::int64_t {
    double f = std::floor((c - c0) * inv_h);
    if (!(f >= 0.0)) f = 0.0;  // also catches NaN
    if (f > static_cast<double>(nc - 1)) f = static_cast<double>(nc - 1);
    return static_cast<std::int64_t>(f);
  };
  const auto total_cells = static_cast<std::size_t>(nx * ny);

  // Small spheres: counting sort into cells (stable, so increasing index per cell).
  sc.cell_of.assign(N, std::numeric_limits<std::uint32_t>::max());
  sc.cell_start.assign(total_cells + 1, 0);
  sc.big.clear();
  for (std::uint32_t a = 0; a < N; ++a) {
    if (V.R(a) > r_small) {
      sc.big.push_back(a);
      continue;
    }
    const auto c = static_cast<std::uint32_t>(cell_coord(V.Y(a), y0, ny) * nx +
                                              cell_coord(V.X(a), x0, nx));
    sc.cell_of[a] = c;
    ++sc.cell_start[c + 1];
  }
  for (std::size_t c = 0; c < total_cells; ++c) sc.cell_start[c + 1] += sc.cell_start[c];
  sc.cell_items.resize(sc.cell_start[total_cells]);
  {
    std::vector<std::uint32_t> fill(sc.cell_start.begin(), sc.cell_start.end() - 1);
    for (std::uint32_t a = 0; a < N; ++a)
      if (sc.cell_of[a] != std::numeric_limits<std::uint32_t>::max())
        sc.cell_items[fill[sc.cell_of[a]]++] = a;
  }

  // Big spheres: registered in every cell a small partner could occupy.
  auto reach_box = [&](std::uint32_t b, std::int64_t& cx0, std::int64_t& cx1, std::int64_t& cy0,
                       std::int64_t& cy1) {
    const double reach = V.R(b) + r_small + skin;
    cx0 = cell_coord(V.X(b) - reach, x0, nx);
    cx1 = cell_coord(V.X(b) + reach, x0, nx);
    cy0 = cell_coord(V.Y(b) - reach, y0, ny);
    cy1 = cell_coord(V.Y(b) + reach, y0, ny);
  };
  sc.big_cell_start.assign(total_cells + 1, 0);
  for (const std::uint32_t b : sc.big) {
    std::int64_t cx0, cx1, cy0, cy1;
    reach_box(b, cx0, cx1, cy0, cy1);
    for (auto cy = cy0; cy <= cy1; ++cy)
      for (auto cx = cx0; cx <= cx1; ++cx) ++sc.big_cell_start[static_cast<std::size_t>(cy * nx + cx) + 1];
  }
  for (std::size_t c = 0; c < total_cells; ++c) sc.big_cell_start[c + 1] += sc.big_cell_start[c];
  sc.big_cell_items.resize(sc.big_cell_start[total_cells]);
  {
    std::vector<std::uint32_t> fill(sc.big_cell_start.begin(), sc.big_cell_start.end() - 1);
    for (const std::uint32_t b : sc.big) {
      std::int64_t cx0, cx1, cy0, cy1;
      reach_box(b, cx0, cx1, cy0, cy1);
      for (auto cy = cy0; cy <= cy1; ++cy)
        for (auto cx = cx0; cx <= cx1; ++cx)
          sc.big_cell_items[fill[static_cast<std::size_t>(cy * nx + cx)]++] = b;
    }
  }

  // Rows, in contiguous owner chunks per thread, concatenated in owner order.
  const int T = std::max(1, std::min(in.threads, static_cast<int>(n / 256 + 1)));
  sc.part.resize(static_cast<std::size_t>(T));
  sc.count.resize(static_cast<std::size_t>(T));
  on_team(T, [&](int t, int) {
    const std::uint32_t lo = static_cast<std::uint32_t>(static_cast<std::uint64_t>(n) * t / T);
    const std::uint32_t hi = static_cast<std::uint32_t>(static_cast<std::uint64_t>(n) * (t + 1) / T);
    auto& part = sc.part[static_cast<std::size_t>(t)];
    auto& count = sc.count[static_cast<std::size_t>(t)];
    part.clear();
    count.assign(hi - lo, 0);
    for (std::uint32_t i = lo; i < hi; ++i) {
      const std::size_t begin = part.size();
      if (sc.cell_of[i] != std::numeric_limits<std::uint32_t>::max()) {
        const std::int64_t c = sc.cell_of[i];
        const std::int64_t cx = c % nx, cy = c / nx;
        for (auto yy = std::max<std::int64_t>(cy - 1, 0); yy <= std::min(cy + 1, ny - 1); ++yy)
          for (auto xx = std::max<std::int64_t>(cx - 1, 0); xx <= std::min(cx + 1, nx - 1); ++xx) {
            const auto cc = static_cast<std::size_t>(yy * nx + xx);
            for (auto k = sc.cell_start[cc]; k < sc.cell_start[cc + 1]; ++k) {
              const std::uint32_t b = sc.cell_items[k];
              if (b > i && V.near(i, b, skin)) part.push_back(b);
            }
          }
        for (auto k = sc.big_cell_start[static_cast<std::size_t>(c)];
             k < sc.big_cell_start[static_cast<std::size_t>(c) + 1]; ++k) {
          const std::uint32_t b = sc.big_cell_items[k];
          if (b > i && V.near(i, b, skin)) part.push_back(b);
        }
      } else {
        std::int64_t cx0, cx1, cy0, cy1;
        reach_box(i, cx0, cx1, cy0, cy1);
        for (auto yy = cy0; yy <= cy1; ++yy)
          for (auto xx = cx0; xx <= cx1; ++xx) {
            const auto cc = static_cast<std::size_t>(yy * nx + xx);
            for (auto k = sc.cell_start[cc]; k < sc.cell_start[cc + 1]; ++k) {
              const std::uint32_t b = sc.cell_items[k];
              if (b > i && V.near(i, b, skin)) part.push_back(b);
            }
          }
        for (const std::uint32_t b : sc.big)
          if (b > i && V.near(i, b, skin)) part.push_back(b);
      }
      // Rows are short: insertion sort.
      for (std::size_t a = begin + 1; a < part.size(); ++a) {
        const std::uint32_t v = part[a];
        std::size_t p = a;
        while (p > begin && part[p - 1] > v) {
          part[p] = part[p - 1];
          --p;
        }
        part[p] = v;
      }
      count[i - lo] = static_cast<std::uint32_t>(part.size() - begin);
    }
  });
  for (int t = 0; t < T; ++t) {
    const std::uint32_t lo = static_cast<std::uint32_t>(static_cast<std::uint64_t>(n) * t / T);
    const auto& count = sc.count[static_cast<std::size_t>(t)];
    for (std::size_t k = 0; k < count.size(); ++k)
      out.row_start[lo + k + 1] = out.row_start[lo + k] + count[k];
  }
  out.partner.resize(out.row_start[n]);
  for (int t = 0; t < T; ++t) {
    const std::uint32_t lo = static_cast<std::uint32_t>(static_cast<std::uint64_t>(n) * t / T);
    const auto& part = sc.part[static_cast<std::size_t>(t)];
    std::copy(part.begin(), part.end(), out.partner.begin() + out.row_start[lo]);
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    std::uint32_t k = out.row_start[i];
    while (k < out.row_start[i + 1] && out.partner[k] < n) ++k;
    out.row_wall[i] = k;
  }
  // Transpose of the grain-grain entries.
  for (std::uint32_t i = 0; i < n; ++i)
    for (auto k = out.row_start[i]; k < out.row_wall[i]; ++k) ++out.col_start[out.partner[k] + 1];
  for (std::uint32_t j = 0; j < n; ++j) out.col_start[j + 1] += out.col_start[j];
  out.col_entry.resize(out.col_start[n]);
  std::vector<std::uint32_t> fill(out.col_start.begin(), out.col_start.end() - 1);
  for (std::uint32_t i = 0; i < n; ++i)
    for (auto k = out.row_start[i]; k < out.row_wall[i]; ++k) out.col_entry[fill[out.partner[k]]++] = k;
}

std::vector<std::pair<std::uint32_t, std::uint32_t>> brute_force_pairs(const NeighborInput& in) {
  const auto n = static_cast<std::uint32_t>(in.x.size());
  const auto N = n + static_cast<std::uint32_t>(in.wx.size());
  const View V{in, n};
  std::vector<std::pair<std::uint32_t, std::uint32_t>> out;
  for (std::uint32_t a = 0; a < n; ++a)
    for (std::uint32_t b = a + 1; b < N; ++b)
      if (V.near(a, b, in.skin)) out.emplace_back(a, b);
  return out;
}

std::vector<std::pair<std::uint32_t, std::uint32_t>> list_pairs(const NeighborInput& in,
                                                                 const NeighborList& list,
                                                                 bool touching_only) {
  const View V{in, list.n};
  std::vector<std::pair<std::uint32_t, std::uint32_t>> out;
  for (std::uint32_t i = 0; i < list.n; ++i)
    for (auto k = list.row_start[i]; k < list.row_start[i + 1]; ++k) {
      const std::uint32_t b = list.partner[k];
      if (!touching_only || V.near(i, b, 0.0)) out.emplace_back(i, b);
    }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace granular::engine
