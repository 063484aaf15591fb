// The accuracy study behind `granulard bench accuracy`: the problems (each measured with
// the engine's own integrators), their analytic or small-dt references, and the cost
// measured in the same run. Shared by the bench driver (accuracy.cpp) and tests/accuracy.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "granular/engine/simulation.hpp"

namespace granular::bench::accuracy {

/// A scheme with its corrector (vv, gear3 and gear4 have one corrector only).
struct Variant {
  engine::Scheme scheme = engine::Scheme::gear6;
  engine::Corrector corrector = engine::Corrector::velocity_dependent;
  std::string name;  ///< e.g. "gear6_vel", "gear5_pos", "velocity_verlet"
};
/// velocity_verlet, gear3, gear4, gear5_pos, gear5_vel, gear6_pos, gear6_vel.
std::vector<Variant> all_variants();

/// dt limit of a scheme for the rates omega (1/T) and gamma (1/T), exactly as the engine's
/// stability() combines them: min(omega_dt/omega, gamma_dt/gamma).
double dt_limit(const Variant& v, double omega, double gamma);

/// dt grid from 0.9 x the limit down to below a tenth of the scheme's default dt, each
/// step a factor `ratio` (> 1).
std::vector<double> dt_grid(const Variant& v, double omega, double gamma, double ratio);

// ---- two-sphere head-on collision (engine Simulation, two disks, no gravity) ----
struct CollisionCase {
  std::string name;
  double Y = 1e4;        ///< unit: M/T^2
  double gamma = 20.0;   ///< unit: 1/T
  double r1 = 1.0, r2 = 1.0;      ///< radii (unit: L)
  double rho1 = 1.0, rho2 = 1.0;  ///< 2D densities (unit: M/L^2)
  double v0 = 1.0;       ///< approach speed (unit: L/T)
  double m_eff() const;
  double omega0() const;
};
/// Errors of one collision at one dt, averaged over `phases` offsets of the step grid
/// against the contact start (mean of |err|) and their maximum.
struct CollisionErrors {
  bool ok = false;           ///< false when the engine refused dt or a run failed
  std::string failure;
  double e_err = 0.0, e_err_max = 0.0;    ///< |e - e_exact| / e_exact (underdamped/undamped)
  double tc_err = 0.0, tc_err_max = 0.0;  ///< |t_c - t_c_exact| / t_c_exact
  /// Overdamped only: |xi(t) - xi_exact(t)| / xi_max_exact at t = time of the exact maximum
  /// and at t = 1/|lambda_slow|, the larger of the two.
  double xi_err = 0.0, xi_err_max = 0.0;
  double steps_per_contact = 0.0;  ///< t_c/dt (underdamped) or t_slow/dt (overdamped)
};
CollisionErrors collide(const Variant& v, const CollisionCase& c, double dt, int phases);

/// Analytic restitution and contact time of an underdamped case (physics.md).
double exact_restitution(const CollisionCase& c);
double exact_contact_time(const CollisionCase& c);

// ---- oscillator (the engine's kernels through integrate_oscillator) ----
struct OscillatorErrors {
  bool ok = false;
  double phase_err = 0.0;  ///< undamped, omega0 = 1, after 10 periods: |phase error| (rad)
  double damped_err = 0.0; ///< zeta = 0.1, after 2 periods: |z - z_exact|/|z_exact|, z = x + i v/omega0
};
OscillatorErrors oscillator(const Variant& v, double omega_dt);

// ---- energy drift of an undamped frictionless polydisperse gas in a box ----
struct GasResult {
  bool ok = false;
  std::string failure;
  double drift = 0.0;            ///< max over samples of |E(t) - E0| / E0
  double wall_seconds = 0.0;     ///< advance() time only
  double sim_seconds = 0.0;
  double sphere_steps_per_s = 0.0;
  std::size_t spheres = 0;
  std::uint64_t steps = 0;
};
struct GasSetup {
  int spheres = 144;
  double sim_time = 4.0;  ///< unit: T
  std::uint64_t seed = 7;
};
/// omega_max and gamma_max the engine derives for the gas (for the dt grid).
engine::StabilityInfo gas_stability(const Variant& v, const GasSetup& g);
GasResult gas(const Variant& v, const GasSetup& g, double dt);

// ---- scene observable: mean Theta of a small composite-grain drum (ScenarioRun) ----
struct DrumSetup {
  int grains = 12;
  double diameter = 34.0;     ///< unit: L (the scenes accept >= 4 (size_max + size_mean) = 32)
  double omega = 0.2;         ///< unit: 1/T
  double rotate_time = 1.0;   ///< unit: T (statistics over its second half, as the scenes do)
  double settle_max_time = 1.0;
  /// Damping of the study's drum (unit: 1/T): weaker than the quick preset's 1e3 so that a
  /// dt grid and its small-dt reference fit in minutes (contacts of an L = 3 grain stay
  /// near critical damping, zeta ~ 0.9); gamma_sp = gamma_s = 2 gamma as in the paper.
  double gamma = 200.0;
  /// true = the paper's material (gamma = 1.5e4, gamma_sp = gamma_s = 3e4); overrides gamma.
  bool paper_material = false;
  std::uint64_t seed = 3;
};
struct DrumResult {
  bool ok = false;
  std::string failure;
  double theta_mean_deg = 0.0;
  double dt = 0.0, dt_limit = 0.0;
  double sim_seconds = 0.0, wall_seconds = 0.0, sphere_steps_per_s = 0.0;
  std::size_t spheres = 0;
  std::uint64_t steps = 0;
  double max_overlap = 0.0, energy_residual_relative = 0.0;
  double kinetic_end = 0.0;            ///< kinetic + rotational energy at the end (unit: M L^2/T^2)
  std::vector<double> grain0_x, grain0_y;  ///< COM of grain 0 at the sample times
  std::vector<double> sample_t;
};
engine::StabilityInfo drum_stability(const Variant& v, const DrumSetup& d);
DrumResult drum(const Variant& v, const DrumSetup& d, double dt);
/// Largest distance between grain 0 of `a` and of `ref` over their common sample times,
/// in mean grain sizes (3 L).
double divergence(const DrumResult& a, const DrumResult& ref);

// ---- fits ----
/// Least-squares fit of log(err) = log(C) + p log(x) over the points with err > floor.
struct PowerFit {
  bool ok = false;
  double C = 0.0, p = 0.0;
  int points = 0;
};
PowerFit fit_power(const std::vector<double>& x, const std::vector<double>& err, double floor = 1e-13);

}  // namespace granular::bench::accuracy
