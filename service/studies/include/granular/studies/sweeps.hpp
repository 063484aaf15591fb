// Sweeps of the paper's figures 3 and 6: the jobs of a sweep over one parameter and the
// seed means (and the fit) of their results. Used by `granulard reproduce`.
#pragma once

#include <cstdint>
#include <string>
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
/// The fit's bootstrap (issue 15, item 2): `resamples` times, the runs of each Omega are
/// drawn with replacement (as many as there are), the seed means and their standard errors
/// retaken and the fit redone; the interval is the 2.5 and 97.5 percentiles of the fits
/// that converged. A fit converges when fit_critical succeeds with m inside its scanned
/// range (not at an edge). m is determined when the fit to the data converges, every Omega
/// has at least kMinRuns runs (fewer give no useful resampling: one run resamples to
/// itself), at least 90 % of the resamples converge, and the interval spans at most
/// kMaxSpan (m_hi / m_lo).
/// Reproducible: the draws come from mt19937_64(seed).
struct CriticalBootstrap {
  static constexpr double kMaxSpan = 3.0;
  static constexpr std::size_t kMinRuns = 3;
  int resamples = 0, converged = 0;
  double m_lo = 0.0, m_hi = 0.0;              ///< 95 % percentile interval of m
  double theta_c_lo = 0.0, theta_c_hi = 0.0;  ///< of Theta_c (deg)
  bool determined = false;
  std::string verdict;  ///< "m = ... (95 % bootstrap ...)" or "m not determined: <why>"
};
/// fit_critical on the seed means (weights 1 / max(0.1 deg, standard error)^2), with a
/// false `ok` also when m lies at an edge of the scanned range (it did not converge).
scenes::CriticalFit fit_theta_omega(const std::vector<SweepPoint>& points);
CriticalBootstrap bootstrap_theta_omega(const std::vector<SweepPoint>& points, int resamples = 1000,
                                        std::uint64_t seed = 15);
struct ThetaOmegaSweep {
  std::vector<SweepPoint> points;  ///< x = Omega (1/T), y = mean Theta (deg)
  scenes::CriticalFit fit;         ///< Omega ~ (Theta - Theta_c)^m
  CriticalBootstrap boot;          ///< its interval and verdict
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
  scenes::MeanSd phi_max;                ///< Phi over seeds at that ratio (deg)
};
PhiShapeSweep phi_shape_analyse(const std::vector<const RunOutput*>& runs);

}  // namespace granular::studies
