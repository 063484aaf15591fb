// The measured error model of the schemes on binary collisions (fitted constants and their
// source run) and the largest dt it allows for a tolerance.
#include "granular/engine/error_model.hpp"

#include <algorithm>
#include <cmath>

namespace granular::engine {

namespace {

struct Fit {
  double Cw, pw, Cg, pg;
};
// FITTED_CONSTANTS_BEGIN
// Source: `granulard bench accuracy --no-drum` (full grid: dt from 0.9 x the limit down by
// factors sqrt(2) to below a tenth of the default, 8 phases of the step grid), Release
// build, 2026-12-13, on the "error_model" block of its JSON. C_w, p_w: undamped head-on
// collision of two unit disks (rho = 1, Y = 1e4), worst of the restitution and contact-time
// errors over the phases, points with dt <= the scheme's default dt; p_w by least squares
// in log-log, C_w the upper envelope. C_g: upper envelope of the underdamped (gamma = 20,
// zeta = 0.125) worst error less the stiffness term, divided by gamma dt (p_g = 1: the
// damping force gamma m_eff v0 switches on between two steps, an O(gamma dt) impulse error
// for every scheme). docs/accuracy.md has the table and the rerun command.
constexpr std::string_view kSource =
    "granulard bench accuracy --no-drum, 2026-12-13: undamped and zeta = 0.125 head-on collisions, worst of 8 phases";
constexpr Fit kVerlet{0.0690668, 1.84647, 0.899209, 1};
constexpr Fit kGear3{0.0690668, 1.84647, 0.899209, 1};
constexpr Fit kGear4{0.0643257, 1.81574, 0.859742, 1};
constexpr Fit kGear5Pos{0.0149882, 1.47922, 0.900335, 1};
constexpr Fit kGear5Vel{0.0691182, 1.7876, 0.844179, 1};
constexpr Fit kGear6Pos{0.641221, 2.4614, 0.875351, 1};
constexpr Fit kGear6Vel{0.0574571, 1.81553, 0.900354, 1};
// FITTED_CONSTANTS_END

}  // namespace

ErrorModel error_model(Scheme scheme, Corrector corrector) {
  const bool vel = corrector == Corrector::velocity_dependent;
  ErrorModel m;
  m.scheme = scheme;
  m.corrector = corrector;
  m.source = kSource;
  const Fit* f = nullptr;
  switch (scheme) {
    case Scheme::velocity_verlet: f = &kVerlet; break;
    case Scheme::gear3: f = &kGear3; break;
    case Scheme::gear4: f = &kGear4; break;
    case Scheme::gear5: f = vel ? &kGear5Vel : &kGear5Pos; break;
    case Scheme::gear6: f = vel ? &kGear6Vel : &kGear6Pos; break;
    case Scheme::implicit_damping: break;  // not fitted: prepare() refuses a tolerance with it
  }
  if (f) {
    m.stiffness = {f->Cw, f->pw};
    m.damping = {f->Cg, f->pg};
  }
  return m;
}

double predicted_error(const ErrorModel& m, double omega_max, double gamma_max, double dt) {
  double e = 0.0;
  if (omega_max > 0) e += m.stiffness.C * std::pow(omega_max * dt, m.stiffness.p);
  if (gamma_max > 0) e += m.damping.C * std::pow(gamma_max * dt, m.damping.p);
  return e;
}

ToleranceChoice dt_for_tolerance(Scheme scheme, Corrector corrector, const StabilityInfo& s, double tolerance_in) {
  const ErrorModel m = error_model(scheme, corrector);
  // Aim at 0.8 x the tolerance: the envelope was measured on 8 phases of the step grid and
  // on two damping ratios; on an unfitted collision (tests/accuracy) the measured error
  // reached 1.03 x the model's prediction.
  const double tolerance = 0.8 * tolerance_in;
  ToleranceChoice c;
  c.dt_limit = s.dt_limit;
  const double safety = s.safety > 0 ? s.safety : scheme_limits(scheme, corrector).default_safety;
  c.dt_default = s.dt_limit * safety;
  const double cap = c.dt_default;
  if (!(tolerance > 0) || !std::isfinite(cap) || !(cap > 0)) {
    c.dt = cap;
    c.predicted_error = predicted_error(m, s.omega_max, s.gamma_max, cap);
    c.limited_by_stability = true;
    return c;
  }
  if (predicted_error(m, s.omega_max, s.gamma_max, cap) <= tolerance) {
    c.dt = cap;
    c.limited_by_stability = true;
  } else {
    // The model is increasing in dt: bisect in log(dt) between a dt that meets the
    // tolerance and the cap.
    double lo = cap, hi = cap;
    while (predicted_error(m, s.omega_max, s.gamma_max, lo) > tolerance && lo > cap * 1e-12) lo *= 0.5;
    for (int k = 0; k < 80; ++k) {
      const double mid = std::sqrt(lo * hi);
      (predicted_error(m, s.omega_max, s.gamma_max, mid) <= tolerance ? lo : hi) = mid;
    }
    c.dt = lo;
  }
  c.predicted_error = predicted_error(m, s.omega_max, s.gamma_max, c.dt);
  return c;
}

}  // namespace granular::engine
