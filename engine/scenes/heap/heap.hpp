// The heap grown by dropping grains one by one onto a rough platform (Poeschel & Buchholtz's
// Fig. 4-5): its own parameters and typed access to them; registered as heap_scene().
#pragma once

#include <numbers>

#include "granular/scenes/scenario.hpp"

namespace granular::scenes {

struct HeapSpec {
  double platform_length = 820.0; ///< P (unit: L); 0 = unbounded plane
  double v_max = 0.05;            ///< next grain drops when max grain speed below (unit: L/T)
  double drop_height = 10.0;      ///< drop height above the heap top (unit: L)
  double max_wait = 10.0;         ///< drop anyway after this long (unit: T)
  double wall_size_sd = 0.3;      ///< relative sd of the plane's sphere radii (mean = grain size mean)
  /// Losses further apart than this many grain-fall times sqrt(w/g) (w = L, or 2R, of the
  /// mean grain) belong to different avalanches.
  double avalanche_quiet = 3.0;
};

/// The heap's assumed final shape, for what a finite platform holds (the estimate) and the
/// height at its base (heap_overlap.hpp): slope 30 deg (rad; the quick heaps measure 25-40
/// deg, docs/reproduction/quick_transient.md), and a packing fraction of 0.85 (area per grain = its own
/// area / kHeapPacking).
inline constexpr double kHeapSlope = 30.0 * std::numbers::pi / 180.0;
inline constexpr double kHeapPacking = 0.85;

inline HeapSpec& heap_spec(ScenarioParams& p) { return p.scene.get<HeapSpec>(); }
inline const HeapSpec& heap_spec(const ScenarioParams& p) { return p.scene.get<HeapSpec>(); }

}  // namespace granular::scenes
