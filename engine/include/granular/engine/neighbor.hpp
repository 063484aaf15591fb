// Neighbour search: a cell list building a Verlet list with skin (O(N)), correct for
// polydisperse systems of any size ratio, and the brute-force O(N^2) reference.
//
// Index space: grain spheres 0..n-1, wall spheres n..n+nw-1. Every pair has one owner,
// the grain sphere of smaller index; wall-wall pairs are never listed. Rows are sorted
// by partner index so force sums can be taken in a canonical order that does not
// depend on when the list was rebuilt.
#pragma once

#include <cstdint>
#include <span>
#include <utility>
#include <vector>

namespace granular::engine {

struct NeighborInput {
  std::span<const double> x, y, r;     ///< grain spheres (unit: L)
  std::span<const double> wx, wy, wr;  ///< wall spheres (unit: L)
  double skin = 0.0;                   ///< pairs with d < r_i + r_j + skin are listed (unit: L)
  int threads = 1;
};

struct NeighborList {
  std::uint32_t n = 0;  ///< grain spheres
  /// Row of owner i: entries [row_start[i], row_start[i+1]); grain partners come first,
  /// wall partners (index >= n) from row_wall[i] on.
  std::vector<std::uint32_t> row_start, row_wall, partner;
  /// Transpose of the grain-grain entries: for sphere j, the entries with partner j,
  /// in increasing owner order.
  std::vector<std::uint32_t> col_start, col_entry;
  std::size_t size() const { return partner.size(); }
};

/// Scratch memory reused across builds (cells, per-thread buffers).
struct NeighborScratch {
  std::vector<std::uint32_t> cell_of, cell_start, cell_items, big, big_cell_start, big_cell_items;
  std::vector<std::vector<std::uint32_t>> part, count;
  std::vector<double> tmp;
};

/// Builds `out` from `in` with a cell list. Spheres larger than twice the median radius
/// are "big": they are registered in every cell within their reach, so the cell size
/// follows the typical sphere, not the largest one.
void build_neighbor_list(const NeighborInput& in, NeighborList& out, NeighborScratch& scratch);

/// Reference: all pairs (a, b), a < b in the index space above, with d < r_a + r_b + skin,
/// by testing every pair. Sorted.
std::vector<std::pair<std::uint32_t, std::uint32_t>> brute_force_pairs(const NeighborInput& in);

/// The pairs of a list, as (owner, partner), sorted; with `touching_only`, only those with
/// d < r_a + r_b (the list itself holds d < r_a + r_b + skin).
std::vector<std::pair<std::uint32_t, std::uint32_t>> list_pairs(const NeighborInput& in,
                                                                 const NeighborList& list,
                                                                 bool touching_only);

}  // namespace granular::engine
