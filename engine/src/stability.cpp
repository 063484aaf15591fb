// Time-step limits: the measured stability table of each scheme, the fastest rates of a run's
// contacts and springs, and the choice of dt in prepare() (explicit, tolerance or default).
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "granular/engine/error_model.hpp"
#include "granular/engine/integrator.hpp"
#include "granular/engine/stability_region.hpp"
#include "simulation_impl.hpp"

namespace granular::engine {

namespace {
constexpr double kCompositeFactor = 3.0;  // mode rate / pair rate in composite grains
constexpr double kPackingFactor = 2.0;    // damped mode rate / pair rate in dense packings
}  // namespace

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

SchemeLimits scheme_limits(Scheme scheme, Corrector corrector) {
  // Measured by bisection (tests/engine/test_stability.cpp, label "long"; method in
  // docs/stability.md): largest omega0*dt of an undamped oscillator and gamma*dt of a pure
  // damper x'' = -gamma x' that stay bounded over 2e4 steps.
  // default_safety: the fraction of the stability limit (stable_dt, the measured region) the
  // automatic dt uses. stability() already scales the pair rates for many-contact modes (x2
  // damping in packings, x3 in composite grains); the safety adds a margin of >= 2 against
  // what we measured in dense packings (docs/stability.md). For Verlet and Gear 3/4 accuracy
  // sets it: the energy of an undamped gas walks by up to 1.8 % over 1e4 collisions at
  // omega0*dt = 0.3 (Verlet), 0.8 % at 0.2 and 0.1-0.4 % at 0.15 (Verlet, Gear 3, 6 seeds);
  // Gear 4 loses 5.7 % at 0.28 and 0.5 % at 0.14 (its error falls as dt^4). Test ElasticGas.
  const bool vel = corrector == Corrector::velocity_dependent;
  switch (scheme) {
    case Scheme::velocity_verlet: return {2.0000, 1.0004, 0.075};
    case Scheme::gear3: return {2.0000, 1.0004, 0.075};
    case Scheme::gear4: return {1.4146, 0.5460, 0.1};
    case Scheme::gear5: return {vel ? 0.4302 : 0.4801, 0.3004, 0.3};
    case Scheme::gear6: return {vel ? 0.5339 : 0.5243, 0.1638, 0.3};
    // Stable for (omega dt)^2 <= 4 (1 + b^2)/(b (1 + b)), b = 1/(1 + gamma dt/2)
    // (docs/implicit.md): the springs alone bound dt, a pure damper never does. Safety as
    // velocity Verlet's: on elastic contacts it is velocity Verlet, and the accuracy of
    // elastic collisions sets it.
    case Scheme::implicit_damping: return {2.0000, std::numeric_limits<double>::infinity(), 0.075};
  }
  return {};
}

StabilityInfo SimulationImpl::stability() const {
  StabilityInfo s;
  double m_min = std::numeric_limits<double>::infinity();
  for (double v : ps.m) m_min = std::min(m_min, v);
  const double rot_factor = rotation() ? 3.0 : 1.0;  // disks: 1/m + r^2/I = 3/m
  if (std::isfinite(m_min)) {
    // The lightest pair: two of the lightest spheres (m_eff = m/2); walls give m_eff = m.
    const double meff = 0.5 * m_min;
    const LawRates nr = normal_law_rates(cfg.contact, normal, meff);
    s.omega_max = std::sqrt(nr.k / meff);
    if (history()) s.omega_max = std::max(s.omega_max, std::sqrt(rot_factor * cfg.contact.k_t / meff));
    if (cfg.effects.springs) {
      bool any = false;
      double sp_meff = std::numeric_limits<double>::infinity();
      for (const GrainInfo& gi : ps.grains) {
        if (!gi.composite) continue;
        any = true;
        const std::size_t f = gi.first_sphere;
        sp_meff = std::min({sp_meff, 0.5 * ps.m[f], ps.m[f] * ps.m[f + 4] / (ps.m[f] + ps.m[f + 4])});
      }
      if (any) {
        // A sphere of a composite grain carries up to 3 springs and a centre contact besides
        // its outer contacts: the stiffest grain mode has ~3x the pair rate (Gershgorin bound
        // of the 5-sphere grain; measured: a loaded column of composite grains went unstable
        // at 0.28-0.36 of the pair-rate limit, docs/stability.md).
        const LawRates sr = normal_law_rates(cfg.contact, normal, sp_meff);
        s.omega_max = std::max(s.omega_max, std::sqrt(kCompositeFactor * std::max(cfg.spring.alpha, sr.k) / sp_meff));
        s.gamma_max = std::max(s.gamma_max, kCompositeFactor * std::max(cfg.spring.gamma_sp, sr.gamma));
      }
    }
  }
  // Damped modes of a sphere with several contacts decay faster than one pair: a column of
  // frictional disks (Gear 6, Haff-Werner) fell into a limit cycle at 0.35 of the pair-rate
  // limit, i.e. its fastest mode ran at ~2.9x the pair rate (docs/stability.md).
  // Before the first grain: the rate at unit mass (the linear law's depends on no mass).
  const double meff_light = std::isfinite(m_min) ? 0.5 * m_min : 1.0;
  s.gamma_max = std::max(s.gamma_max, kPackingFactor * normal_law_rates(cfg.contact, normal, meff_light).gamma);
  if (friction()) s.gamma_max = std::max(s.gamma_max, kPackingFactor * rot_factor * cfg.contact.gamma_s);
  // The measured stable region, not the rectangle of the two one-dimensional limits: that
  // rectangle is not inside the region (docs/stability.md). stable_dt keeps the whole
  // rectangle [0, omega_max dt] x [0, gamma_max dt] inside, so every softer or less damped
  // contact of the run is stable too.
  const SchemeLimits lim = scheme_limits(cfg.integrator.scheme, cfg.integrator.corrector);
  s.dt_limit = stable_dt(cfg.integrator.scheme, cfg.integrator.corrector, s.omega_max, s.gamma_max);
  s.safety = cfg.integrator.safety > 0 ? cfg.integrator.safety : lim.default_safety;
  s.dt_default = s.dt_limit * s.safety;
  return s;
}

void SimulationImpl::set_dt(double dt_new) {
  if (derivs_ready && dt_new != dt_ && stored_values_scaled(cfg.integrator.scheme)) {
    // Scaled derivatives r_k carry dt^k: rescale by (dt_new/dt)^k.
    const double q = dt_new / dt_;
    double f = q * q;
    for (int k = 0; k < ps.nd; ++k, f *= q) {
      for (auto& v : ps.dx[k]) v *= f;
      for (auto& v : ps.dy[k]) v *= f;
      if (rotation())
        for (auto& v : ps.dth[k]) v *= f;
    }
  }
  const bool first = !derivs_ready;
  dt_ = dt_new;
  derivs_ready = true;
  if (first)
    for (std::size_t i = 0; i < n(); ++i) init_derivs(i);
}

// Consistent start (Allen & Tildesley: derivatives from the forces at t = 0): evaluate the
// forces once at the initial state and set r_2 = a dt^2/2 (Verlet: a). Higher derivatives
// start at zero. A setup pass: friction springs are not advanced, and the dissipation of
// this evaluation is not booked.
void SimulationImpl::init_from_forces() {
  if (n() == 0 || ps.nd == 0) return;  // implicit_damping stores no derivative
  ensure_list();
  const std::size_t N = n();
  if (cfg.effects.springs) grain_diss.resize(ps.grains.size());
  const std::vector<double> hist_keep = hist.slot;
  forces();
  hist.slot = hist_keep;
  std::vector<double> ax(N), ay(N), al(rotation() ? N : 0);
  gather_accelerations(ax, ay, al);
  const double s2 = acceleration_scale(cfg.integrator.scheme, dt_);
  for (std::size_t i = 0; i < N; ++i) {
    ps.dx[0][i] = ax[i] * s2;
    ps.dy[0][i] = ay[i] * s2;
    if (rotation()) ps.dth[0][i] = al[i] * s2;
  }
}

std::optional<std::string> SimulationImpl::prepare() {
  const StabilityInfo s = stability();
  const std::string_view sn = scheme_name(cfg.integrator.scheme);
  double dt_new;
  if (cfg.integrator.scheme == Scheme::implicit_damping && cfg.integrator.tolerance > 0.0 && cfg.integrator.dt == 0.0)
    return std::string("integrator.tolerance is not available with implicit_damping (its collision error model is not "
                       "fitted); set integrator.dt or integrator.safety");
  if (cfg.integrator.dt > 0.0) {
    if (cfg.integrator.dt > s.dt_limit) {
      const double dt = cfg.integrator.dt;
      return "dt = " + fmt(dt) + " exceeds the stability limit dt_limit = " + fmt(s.dt_limit) + " of " +
             std::string(sn) + " (omega_max = " + fmt(s.omega_max) + " 1/T, gamma_max = " + fmt(s.gamma_max) +
             " 1/T: (omega_max*dt, gamma_max*dt) = (" + fmt(s.omega_max * dt) + ", " + fmt(s.gamma_max * dt) +
             ") is outside the scheme's measured stable region; see docs/stability.md)";
    }
    dt_new = cfg.integrator.dt;
  } else {
    if (!std::isfinite(s.dt_default) || !(s.dt_default > 0.0))
      return std::string("cannot derive dt: no stiffness or damping rate to bound it; set integrator.dt");
    dt_new = cfg.integrator.tolerance > 0.0
                 ? dt_for_tolerance(cfg.integrator.scheme, cfg.integrator.corrector, s, cfg.integrator.tolerance).dt
                 : s.dt_default;
  }
  const bool first = !derivs_ready;
  set_dt(dt_new);
  if (first) init_from_forces();
  if (!prepared) {
    const EnergyLedger e = energy_now();
    books.E_grav_start = e.gravitational;
    books.E_free_start = e.kinetic + e.rotational + e.elastic_contact + e.elastic_spring;
    books.E_start = books.E_grav_start + books.E_free_start;
  }
  prepared = true;
  prepared_dirty = false;
  return std::nullopt;
}

double SimulationImpl::predicted_error_now() const {
  const StabilityInfo s = stability();
  return predicted_error(error_model(cfg.integrator.scheme, cfg.integrator.corrector), s.omega_max, s.gamma_max, dt_);
}

// 0.8: dt_for_tolerance aims at 0.8 x the tolerance; re-derive only past the tolerance itself.
bool SimulationImpl::tolerance_missed() const {
  return cfg.integrator.dt == 0.0 && cfg.integrator.tolerance > 0.0 && predicted_error_now() > cfg.integrator.tolerance;
}

}  // namespace granular::engine
