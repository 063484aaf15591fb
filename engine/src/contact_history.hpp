// Contact history (Cundall-Strack springs): one slot per listed pair while the Verlet list is
// valid, and a store keyed by the pair's stable sphere ids across rebuilds, edits and checkpoints.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "granular/engine/neighbor.hpp"

namespace granular::engine {

struct HistEntry {  // one spring, keyed by the pair's stable ids
  std::uint64_t key;
  double s;  ///< spring (unit: L)
  bool operator<(const HistEntry& o) const { return key < o.key; }
};

inline std::uint64_t pair_key(std::uint32_t a, std::uint32_t b) {
  return (static_cast<std::uint64_t>(a < b ? a : b) << 32) | (a < b ? b : a);
}
inline std::uint32_t key_first(std::uint64_t key) { return static_cast<std::uint32_t>(key >> 32); }
inline std::uint32_t key_second(std::uint64_t key) { return static_cast<std::uint32_t>(key & 0xffffffffu); }

struct ContactHistory {
  std::vector<double> slot;      // spring per listed pair, aligned with the list
  std::vector<HistEntry> store;  // pair key -> spring, while the list is invalid

  /// The non-zero springs of the list's pairs, keyed by stable ids, sorted. `uid` holds the
  /// stable ids of the list's grain spheres (walls are kWallUidBase + wall index).
  static std::vector<HistEntry> collect(const NeighborList& nl, std::span<const std::uint32_t> uid,
                                        std::span<const double> slot);
  /// Moves the springs from the list slots into the store (before the list is invalidated).
  void stash(const NeighborList& nl, std::span<const std::uint32_t> uid) { store = collect(nl, uid, slot); }
  /// Moves the stored springs into the slots of a new list; pairs not stored start at 0.
  void distribute(const NeighborList& nl, std::span<const std::uint32_t> uid);
};

}  // namespace granular::engine
