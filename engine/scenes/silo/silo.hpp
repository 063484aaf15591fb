// The flat-bottomed 2D silo discharged through a central orifice (Beverloo's law): its own
// parameters and typed access to them in ScenarioParams; the scene is silo_scene().
#pragma once

#include "granular/scenes/scenario.hpp"

namespace granular::scenes {

struct SiloSpec {
  double width = 260.0;         ///< inner width W between the side walls (unit: L)
  double orifice = 30.0;        ///< clear width D_o of the central orifice in the floor (unit: L)
  double wall_size_sd = 0.3;    ///< relative sd of the wall sphere radii (mean = grains.size_mean)
  double fill_rate = 0.0;       ///< grains rained in per T while filling (unit: 1/T); 0 = automatic
  double settle_max_time = 10.0;  ///< the gate opens at the latest this long after the fill (unit: T)
  double settle_ke_per_grain = 0.1;  ///< ... or once the kinetic energy per grain is below this (unit: M L^2/T^2)
  bool recycle = true;          ///< grains that left are put back on top (steady discharge)
  double clog_time = 5.0;       ///< no grain leaving for this long is a clog (unit: T)
  bool end_on_clog = true;      ///< a clog ends the run (else it goes on, and a restart is reported)
  double transient = 10.0;      ///< the flow-rate window starts this long after the gate opens (unit: T)
  std::int64_t blocks = 10;     ///< blocks of the window for the flow rate's error
};

/// The grain width d of Beverloo's law: the mean L (composite) or 2R (sphere) of the
/// truncated size distribution (unit: L).
double silo_grain_width(const GrainSpec& g);

/// Height of the side walls above the floor's centre line: twice the fill stacked loosely
/// (unit: L).
double silo_wall_top(const ScenarioParams& p);

inline SiloSpec& silo_spec(ScenarioParams& p) { return p.scene.get<SiloSpec>(); }
inline const SiloSpec& silo_spec(const ScenarioParams& p) { return p.scene.get<SiloSpec>(); }

}  // namespace granular::scenes
