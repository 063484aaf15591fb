// Long validation (label "long"): re-measures each scheme's stability limits by bisection
// and checks them against the table in scheme_limits() (docs/stability.md).
#include <gtest/gtest.h>

#include <cmath>

#include "granular/engine/integrator.hpp"

using namespace granular::engine;

namespace {

// Largest x in [lo, hi] with stable(x), by bisection to 1e-4 relative (assumes one
// stable interval starting at lo, which the scans in docs/stability.md confirmed).
template <class F>
double bisect(F stable, double lo, double hi) {
  while (hi - lo > 1e-4 * lo) {
    const double mid = 0.5 * (lo + hi);
    (stable(mid) ? lo : hi) = mid;
  }
  return lo;
}

TEST(StabilityLimits, BisectionReproducesTheTable) {
  for (Scheme s : {Scheme::velocity_verlet, Scheme::gear3, Scheme::gear4, Scheme::gear5, Scheme::gear6})
    for (Corrector c : {Corrector::position_only, Corrector::velocity_dependent}) {
      // Undamped oscillator omega0 = 1: bounded (|x| + |v| < 1e3 from amplitude 1) for 2e4 steps.
      const double w = bisect(
          [&](double dt) { return std::isfinite(integrate_oscillator(s, c, 1.0, 0.0, dt, 20000, 1.0, 0.0, 1e3).x); },
          1e-3, 4.0);
      // Pure damper x'' = -x' (gamma = 1) from v = -1.
      const double g = bisect(
          [&](double dt) { return std::isfinite(integrate_oscillator(s, c, 0.0, 1.0, dt, 20000, 1.0, -1.0, 1e3).x); },
          1e-3, 4.0);
      const SchemeLimits L = scheme_limits(s, c);
      // The table carries 4-5 digits; the bisection criterion (growth by 1e3 in 2e4
      // steps) moves the edge by less than 0.2%.
      EXPECT_NEAR(w, L.omega_dt, 2e-3 * L.omega_dt) << scheme_name(s) << " corrector " << static_cast<int>(c);
      EXPECT_NEAR(g, L.gamma_dt, 2e-3 * L.gamma_dt) << scheme_name(s) << " corrector " << static_cast<int>(c);
      std::printf("%-16s %-18s omega*dt < %.4f  gamma*dt < %.4f\n", std::string(scheme_name(s)).c_str(),
                  c == Corrector::position_only ? "position_only" : "velocity_dependent", w, g);
    }
}

}  // namespace
