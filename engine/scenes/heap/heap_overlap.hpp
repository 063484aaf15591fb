// The static overlap at a heap's base, predicted from its final height and the contact
// stiffness before anything is built (docs/scenes.md, "Static overlap at the base").
#pragma once

#include "granular/scenes/scenario.hpp"

namespace granular::scenes {

struct StaticOverlap {
  bool predicted = false;  ///< false for normal laws other than linear (not modelled)
  double height = 0.0;     ///< final heap height H (unit: L)
  double force = 0.0;      ///< force on the most loaded contact at the base (unit: M L/T^2)
  double overlap = 0.0;    ///< that contact's overlap over the smallest radius
};
/// H from the final grain count at 30 deg (capped by a finite platform), the base pressure
/// rho_b g H over one grain width shared by two contacts, times the calibrated
/// concentration kHeapForceConcentration, over Y and the smallest sphere radius.
StaticOverlap heap_static_overlap(const ScenarioParams& P);
/// Measured: a quick heap of composite grains on an unbounded plane failed at 630 grains
/// with an overlap of 0.80 where the hydrostatic estimate gives 0.47 (docs/scenes.md).
inline constexpr double kHeapForceConcentration = 1.7;

}  // namespace granular::scenes
