// The heap grown by dropping grains one by one onto a rough platform (Poeschel & Buchholtz's
// Fig. 4-5): its own parameters and typed access to them; registered as heap_scene().
#pragma once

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

inline HeapSpec& heap_spec(ScenarioParams& p) { return p.scene.get<HeapSpec>(); }
inline const HeapSpec& heap_spec(const ScenarioParams& p) { return p.scene.get<HeapSpec>(); }

}  // namespace granular::scenes
