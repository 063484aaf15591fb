// The rotating drum (Poeschel & Buchholtz's Fig. 2-3): its own parameters and typed access
// to them in ScenarioParams; the scene itself is registered as drum_scene().
#pragma once

#include "granular/scenes/scenario.hpp"

namespace granular::scenes {

struct DrumSpec {
  double diameter = 260.0;        ///< inner diameter D (unit: L)
  double omega = 0.002;           ///< angular velocity, clockwise (unit: 1/T)
  double wall_size_sd = 0.3;      ///< relative sd of wall sphere radii (mean = grains.size_mean, as the paper says)
  double settle_max_time = 20.0;  ///< settling phase cap (unit: T)
  double settle_ke_per_grain = 1e-4;  ///< settled when kinetic energy per grain below (unit: M L^2/T^2)
  /// Without sim_time and revolutions the drum turns until the transient is over
  /// (steady_state.hpp), then this many revolutions more...
  double revolutions_after_transient = 1.0;
  /// ...and at most this many revolutions in all.
  double max_revolutions = 3.0;
};

inline DrumSpec& drum_spec(ScenarioParams& p) { return p.scene.get<DrumSpec>(); }
inline const DrumSpec& drum_spec(const ScenarioParams& p) { return p.scene.get<DrumSpec>(); }

}  // namespace granular::scenes
