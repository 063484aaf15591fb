// Sweeps of the paper's figures 3 and 6: the jobs of a sweep over one parameter and the
// seed means (and the fit) of their results. Used by `granulard reproduce`.
#pragma once

#include <vector>

#include "granular/scenes/analysis.hpp"
#include "granular/scenes/scenario.hpp"
#include "granular/studies/pool.hpp"

namespace granular::studies {

struct SweepPoint {
  double x = 0.0;             ///< swept value (Omega, S, ...)
  scenes::MeanSd y;           ///< over seeds
  std::vector<double> values; ///< one per seed
};
/// Theta against Omega: one job per (Omega, seed). Duration in revolutions is kept, so
/// every Omega sees the same rotation angle.
std::vector<Job> theta_omega_jobs(const scenes::ScenarioParams& base, const std::vector<double>& omegas, int seeds);
struct ThetaOmegaSweep {
  std::vector<SweepPoint> points;  ///< x = Omega (1/T), y = mean Theta (deg)
  scenes::CriticalFit fit;         ///< Omega ~ (Theta - Theta_c)^m
};
ThetaOmegaSweep theta_omega_analyse(const std::vector<const RunOutput*>& runs);

/// Factor on Y and alpha for Phi(S) heaps of composite grains whose thinnest corner has
/// L/r = x: (x/4)^2 above 4, so that corner's overlap relative to its radius stays as at
/// L/r = 4 with the unscaled Y.
double phi_shape_stiffening(double L_over_r);
/// Phi against S at constant grain mass: one heap per (L/r, seed), fixed_mass on, every
/// ratio with Y and alpha times `stiffening` (one material for the whole series).
std::vector<Job> phi_shape_jobs(const scenes::ScenarioParams& base, const std::vector<double>& ratios, int seeds,
                                double stiffening = 1.0);
struct PhiShapeSweep {
  std::vector<SweepPoint> below, above;  ///< x = S; L/r <= 9.657 and L/r >= 9.657
  double s_at_max = 0.0;                 ///< S of the highest mean Phi
  double ratio_at_max = 0.0;
  double phi_max = 0.0, phi_max_sd = 0.0;
};
PhiShapeSweep phi_shape_analyse(const std::vector<const RunOutput*>& runs);

}  // namespace granular::studies
