// Contact history between the list slots and the store keyed by stable ids: the one harvest
// (collect) used at list rebuilds, grain edits and checkpoints, and its inverse (distribute).
#include "contact_history.hpp"

#include <algorithm>

#include "particles.hpp"

namespace granular::engine {

namespace {
// Stable id of partner j of the list (walls are nl.n + w). nl.n, not the current sphere
// count: after a grain was appended, the springs are collected with the count already grown.
std::uint32_t partner_uid(const NeighborList& nl, std::span<const std::uint32_t> uid, std::uint32_t j) {
  return j < nl.n ? uid[j] : kWallUidBase + (j - nl.n);
}
}  // namespace

std::vector<HistEntry> ContactHistory::collect(const NeighborList& nl, std::span<const std::uint32_t> uid,
                                               std::span<const double> slot) {
  std::vector<HistEntry> out;
  for (std::uint32_t i = 0; i < nl.n; ++i)
    for (auto k = nl.row_start[i]; k < nl.row_start[i + 1]; ++k)
      if (slot[k] != 0.0) out.push_back({pair_key(uid[i], partner_uid(nl, uid, nl.partner[k])), slot[k]});
  std::sort(out.begin(), out.end());
  return out;
}

void ContactHistory::distribute(const NeighborList& nl, std::span<const std::uint32_t> uid) {
  slot.assign(nl.size(), 0.0);
  if (store.empty()) return;
  for (std::uint32_t i = 0; i < nl.n; ++i)
    for (auto k = nl.row_start[i]; k < nl.row_start[i + 1]; ++k) {
      const std::uint64_t key = pair_key(uid[i], partner_uid(nl, uid, nl.partner[k]));
      auto it = std::lower_bound(store.begin(), store.end(), HistEntry{key, 0.0});
      if (it != store.end() && it->key == key) slot[k] = it->s;
    }
  store.clear();
}

}  // namespace granular::engine
