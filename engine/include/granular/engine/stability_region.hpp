// Stable regions of the integrators on the damped test equation x'' + gamma x' + omega^2 x = 0:
// the engine's one-step matrix, its spectral radius, and the largest dt a contact may use.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "granular/engine/simulation.hpp"

namespace granular::engine {

/// The eight integrators the engine distinguishes: velocity Verlet, Gear 3, Gear 4 (one
/// corrector each), Gear 5, Gear 6 with either corrector, and implicit_damping; names as the
/// accuracy study spells them (velocity_verlet, gear3, gear4, gear5_pos, gear5_vel, gear6_pos,
/// gear6_vel, implicit_damping).
struct SchemeVariant {
  Scheme scheme;
  Corrector corrector;
  std::string_view name;
};
std::span<const SchemeVariant> scheme_variants();

/// The test equation stepped with the engine's kernels (integrator.hpp): the force is evaluated
/// at the predicted state, the damping at the predicted velocity, as the pair kernel does.
/// State: s[0] = x, s[1] = v (unscaled), then the scheme's stored values: Gear r_2..r_{V-1}
/// (scaled, r_k = dt^k/k! x^(k)); velocity Verlet the stored acceleration a; implicit_damping
/// none (each half kick solves its damping at its end velocity, implicit_oscillator_step()).
class TestEquation {
 public:
  TestEquation(Scheme scheme, Corrector corrector, double omega, double gamma, double dt);
  /// Number of state values (Gear: V; velocity Verlet: 3; implicit_damping: 2).
  int size() const { return size_; }
  void step(std::array<double, 6>& s) const;
  /// State at t = 0 from (x0, v0) with the derivatives of the exact solution (as
  /// integrate_oscillator() starts).
  std::array<double, 6> start(double x0, double v0) const;
  /// E = (v^2 + omega^2 x^2)/2 (unit mass).
  double energy(const std::array<double, 6>& s) const { return 0.5 * (s[1] * s[1] + omega_ * omega_ * s[0] * s[0]); }

 private:
  Scheme scheme_;
  std::array<double, 6> c_{};
  int size_ = 0;
  double omega_ = 0.0, gamma_ = 0.0, dt_ = 0.0;
};

/// One-step matrix at (omega*dt, gamma*dt) (dt = 1): column j is one step applied to unit
/// vector j of the state. size() x size() values, column-major.
std::vector<double> one_step_matrix(Scheme scheme, Corrector corrector, double omega_dt, double gamma_dt);
/// Spectral radius of one_step_matrix() (Eigen's real Schur form, double precision: on the
/// undamped axis of velocity Verlet, where the exact value is 1, it comes out within 5e-16).
double spectral_radius(Scheme scheme, Corrector corrector, double omega_dt, double gamma_dt);

/// rho <= 1 + kRoundoffTolerance counts as 1 (round-off of spectral_radius(), 2000x its
/// scatter on the unit circle).
inline constexpr double kRoundoffTolerance = 1e-12;
/// The stated growth per step enforced for schemes with no strictly stable region: the
/// amplitude may grow by at most this factor - 1 per step, so the energy grows by at most
/// (1 + 2.5e-9)^(2e6) - 1 = 0.5 % over 1e6 steps (half of the 1 % the tests allow).
inline constexpr double kStatedGrowthPerStep = 2.5e-9;

/// How a scheme's enforced region is defined.
struct RegionPolicy {
  /// rho <= 1 (to round-off) on a stretch of the undamped axis omega*dt in (0, a]. False for
  /// Gear 5 (both correctors) and Gear 6 with c0 = 3/20: they amplify at every omega*dt > 0.
  bool strictly_stable = true;
  /// rho <= 1 + rho_tolerance is the enforced region: kRoundoffTolerance, or
  /// kStatedGrowthPerStep where no strictly stable region exists.
  double rho_tolerance = kRoundoffTolerance;
};
RegionPolicy region_policy(Scheme scheme, Corrector corrector);

/// The precomputed table of the enforced region (stability_table.cpp): on each ray
/// gamma/omega = q_k = 10^(kFirstDecade + k/kRaysPerDecade), k = 0..kRays-1, the largest
/// omega*dt = a_k such that the rectangle [0, a_k] x [0, q_k a_k] of the (omega dt, gamma dt)
/// plane lies in the enforced region. The rectangle, not the point: every contact with less
/// stiffness or less damping than the bound (a heavier pair, a softer mode, another law) is
/// then inside too. Values rounded down to 6 significant digits.
struct RegionTable {
  static constexpr int kRays = 449;
  static constexpr int kFirstDecade = -3;
  static constexpr int kRaysPerDecade = 64;
  double omega_dt_axis = 0.0;  ///< the same on the undamped axis (q = 0)
  double gamma_dt_axis = 0.0;  ///< the same on the pure-damper axis (q = infinity)
  std::array<double, kRays> omega_dt{};
};
const RegionTable& region_table(Scheme scheme, Corrector corrector);
/// implicit_damping's table from its analytic region (docs/implicit.md): (omega dt)^2 <=
/// 4 (1 + c^2)/(c (1 + c)), c = 1/(1 + gamma dt/2), whose rectangles are inside exactly up to
/// omega dt = 2 on every ray; the value is rounded down to 6 digits as the measured tables are
/// (at 2 itself the undamped one-step matrix is a Jordan block: linear growth). The pure
/// damper never leaves: gamma_dt_axis is +infinity.
const RegionTable& implicit_damping_table();
/// q_k of the table's ray k.
double region_ray(int k);

/// The largest dt such that (omega' dt, gamma' dt) is in the enforced region for every
/// omega' <= omega and gamma' <= gamma (omega, gamma >= 0, unit 1/T), from region_table():
/// between two rays the union of their two rectangles, which is inside the region, so the
/// interpolation never overestimates (docs/stability.md says by how much it underestimates).
/// +infinity when omega = gamma = 0.
double stable_dt(Scheme scheme, Corrector corrector, double omega, double gamma);

// ---- measurement (slow; used by the tests and `granulard bench stability` to build and check the table) ----

/// Largest a such that rho(a', b) <= 1 + tol for every a' in [0, a]: a scan in steps of da
/// up to a_cap, then bisection of the first exit to 1e-12. 0 when (0, b) itself is outside;
/// a_cap when no exit was found below it.
double horizontal_exit(Scheme scheme, Corrector corrector, double b, double tol, double a_cap, double da);
/// The same along the ray (s, q s): the first exit in s, scanned in relative steps ds_rel
/// from s = 1e-4 up to s_cap.
double ray_exit(Scheme scheme, Corrector corrector, double q, double tol, double s_cap, double ds_rel);

/// The region's down-closed core {(a, b): [0, a] x [0, b] inside} on a grid of b: the core
/// is a <= a_hat(b) with a_hat(b) = min over b' <= b of horizontal_exit(b').
struct CoreProfile {
  double db = 0.0;            ///< grid step in gamma*dt
  std::vector<double> a_hat;  ///< a_hat at b = j db, j = 0..; the last entry is 0 (past the damper axis)
  double gamma_dt_axis = 0.0; ///< the pure damper's first exit on (0, b)
};
/// cells: grid cells up to the pure damper's limit; da: scan step of each horizontal exit.
CoreProfile measure_core(Scheme scheme, Corrector corrector, double tol, int cells, double da);
/// The largest s with s <= a_hat(b) for every b <= q s (a_hat taken at the grid point at or
/// above q s, so a dip between grid points of a continuous a_hat is missed by at most one cell).
double core_on_ray(const CoreProfile& core, double q);
/// The table of one scheme from a measured core (rounded down to 6 digits).
RegionTable region_table_from(const CoreProfile& core);

}  // namespace granular::engine
