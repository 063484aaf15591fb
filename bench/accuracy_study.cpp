// Problems of the accuracy study (see accuracy_study.hpp and docs/accuracy.md).
#include "granular/bench/accuracy_study.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <random>
#include <variant>

#include "granular/engine/integrator.hpp"
#include "granular/engine/stability_region.hpp"
#include "drum/drum.hpp"
#include "granular/scenes/analysis.hpp"
#include "granular/scenes/scenario.hpp"

namespace granular::bench::accuracy {

using engine::Corrector;
using engine::Scheme;
using engine::Simulation;
using engine::SimulationConfig;

std::vector<Variant> all_variants() {
  std::vector<Variant> out;
  for (const auto& v : engine::scheme_variants()) out.push_back({v.scheme, v.corrector, std::string(v.name)});
  return out;
}

double dt_limit(const Variant& v, double omega, double gamma) {
  return engine::stable_dt(v.scheme, v.corrector, omega, gamma);  // the region the engine enforces
}

std::vector<double> dt_grid(const Variant& v, double omega, double gamma, double ratio) {
  const double lim = dt_limit(v, omega, gamma);
  const double floor = 0.1 * engine::scheme_limits(v.scheme, v.corrector).default_safety * lim;
  std::vector<double> out;
  for (double dt = 0.9 * lim;; dt /= ratio) {
    out.push_back(dt);
    if (dt < floor) break;
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// collisions

double CollisionCase::m_eff() const {
  const double m1 = rho1 * std::numbers::pi * r1 * r1, m2 = rho2 * std::numbers::pi * r2 * r2;
  return m1 * m2 / (m1 + m2);
}
double CollisionCase::omega0() const { return std::sqrt(Y / m_eff()); }

double exact_contact_time(const CollisionCase& c) {
  const double w0 = c.omega0();
  return std::numbers::pi / std::sqrt(w0 * w0 - 0.25 * c.gamma * c.gamma);
}
double exact_restitution(const CollisionCase& c) { return std::exp(-0.5 * c.gamma * exact_contact_time(c)); }

namespace {

// Cubic Hermite interpolant on [0, 1] of a function with values p0, p1 and derivatives
// (per unit of the real variable) m0, m1 over an interval of length h.
double hermite(double s, double p0, double p1, double m0, double m1, double h) {
  const double s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * m0 + (-2 * s3 + 3 * s2) * p1 +
         (s3 - s2) * h * m1;
}
double hermite_root(double p0, double p1, double m0, double m1, double h) {
  double lo = 0.0, hi = 1.0;  // p0 < 0 <= p1
  for (int k = 0; k < 60; ++k) {
    const double mid = 0.5 * (lo + hi);
    (hermite(mid, p0, p1, m0, m1, h) < 0.0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

CollisionErrors collide(const Variant& v, const CollisionCase& c, double dt, int phases) {
  CollisionErrors out;
  const double w0 = c.omega0(), g = c.gamma;
  const bool over = g > 2.0 * w0;
  double e_x = 0, tc_x = 0, l1 = 0, l2 = 0, t_star = 0, t_slow = 0, xi_max = 0;
  if (over) {
    const double q = std::sqrt(0.25 * g * g - w0 * w0);
    l1 = -0.5 * g + q, l2 = -0.5 * g - q;
    t_star = std::log(l2 / l1) / (l1 - l2);
    t_slow = -1.0 / l1;
    xi_max = c.v0 / (l1 - l2) * (std::exp(l1 * t_star) - std::exp(l2 * t_star));
    out.steps_per_contact = t_slow / dt;
  } else {
    e_x = exact_restitution(c), tc_x = exact_contact_time(c);
    out.steps_per_contact = tc_x / dt;
  }
  auto xi_exact = [&](double t) { return c.v0 / (l1 - l2) * (std::exp(l1 * t) - std::exp(l2 * t)); };
  const double m1 = c.rho1 * std::numbers::pi * c.r1 * c.r1, m2 = c.rho2 * std::numbers::pi * c.r2 * c.r2;
  double se = 0, st = 0, sx = 0;
  for (int ph = 0; ph < phases; ++ph) {
    SimulationConfig cfg;
    cfg.effects.gravity = false;
    cfg.contact.Y = c.Y;
    cfg.contact.gamma = g;
    cfg.integrator.scheme = v.scheme;
    cfg.integrator.corrector = v.corrector;
    cfg.integrator.dt = dt;
    cfg.health.max_energy_gain = 1.0;
    Simulation s(cfg);
    const double frac = (ph + 0.5) / phases;  // contact starts at t0 = frac dt
    const double gap0 = c.v0 * dt * frac, t0 = frac * dt;
    s.add_sphere_grain({-c.r1 - 0.5 * gap0, 0.0}, {c.v0 * m2 / (m1 + m2), 0.0}, c.r1, c.rho1);
    s.add_sphere_grain({c.r2 + 0.5 * gap0, 0.0}, {-c.v0 * m1 / (m1 + m2), 0.0}, c.r2, c.rho2);
    if (auto err = s.prepare()) {
      out.failure = *err;
      return out;
    }
    auto gap = [&] { return s.x()[1] - s.x()[0] - c.r1 - c.r2; };
    auto rate = [&] { return s.vx()[1] - s.vx()[0]; };
    double pg = gap(), pr = rate(), pt = 0.0;
    double t_out = -1.0, xi1 = -1.0, xi2 = -1.0;
    const double horizon = over ? t0 + t_slow : t0 + tc_x;
    const auto max_steps = static_cast<std::int64_t>(4.0 * horizon / dt) + 50;
    for (std::int64_t k = 0; k < max_steps; ++k) {
      const auto stt = s.advance(1);
      if (!stt.ok) {
        out.failure = stt.reason;
        return out;
      }
      const double gq = gap(), rq = rate(), tq = s.time();
      if (!std::isfinite(gq)) {
        out.failure = "non-finite state";
        return out;
      }
      const double h = tq - pt;
      if (over) {
        for (auto [tp, dst] : {std::pair{t0 + t_star, &xi1}, std::pair{t0 + t_slow, &xi2}})
          if (*dst < 0 && tp > pt && tp <= tq) *dst = -hermite((tp - pt) / h, pg, gq, pr, rq, h);
        if (xi2 >= 0 && xi1 >= 0) break;
      } else {
        if (t_out < 0 && pt > t0 && pg < 0.0 && gq >= 0.0) t_out = pt + h * hermite_root(pg, gq, pr, rq, h);
        if (t_out >= 0 && tq > t_out + 2 * dt) break;
      }
      pg = gq, pr = rq, pt = tq;
    }
    if (over) {
      if (xi1 < 0 || xi2 < 0) {
        out.failure = "overlap probes not reached";
        return out;
      }
      const double err = std::max(std::abs(xi1 - xi_exact(t_star)), std::abs(xi2 - xi_exact(t_slow))) / xi_max;
      sx += err;
      out.xi_err_max = std::max(out.xi_err_max, err);
    } else {
      if (t_out < 0) {
        out.failure = "contact did not end";
        return out;
      }
      const double e = rate() / c.v0;
      const double ee = std::abs(e - e_x) / e_x, et = std::abs((t_out - t0) - tc_x) / tc_x;
      se += ee, st += et;
      out.e_err_max = std::max(out.e_err_max, ee);
      out.tc_err_max = std::max(out.tc_err_max, et);
    }
  }
  out.e_err = se / phases;
  out.tc_err = st / phases;
  out.xi_err = sx / phases;
  out.ok = true;
  return out;
}

// ---------------------------------------------------------------------------------------
// oscillator

OscillatorErrors oscillator(const Variant& v, double omega_dt) {
  OscillatorErrors out;
  const double two_pi = 2.0 * std::numbers::pi;
  {
    const auto steps = static_cast<std::int64_t>(std::llround(10.0 * two_pi / omega_dt));
    const double t = static_cast<double>(steps) * omega_dt;
    const auto st = engine::integrate_oscillator(v.scheme, v.corrector, 1.0, 0.0, omega_dt, steps, 1.0, 0.0, 100.0);
    if (!std::isfinite(st.x)) return out;
    const double phase = std::atan2(-st.v, st.x);  // x = A cos(phi), v = -A sin(phi)
    out.phase_err = std::abs(std::remainder(phase - t, two_pi));
  }
  {
    const double gamma = 0.2, wd = std::sqrt(1.0 - 0.25 * gamma * gamma);
    const auto steps = static_cast<std::int64_t>(std::llround(2.0 * two_pi / omega_dt));
    const double t = static_cast<double>(steps) * omega_dt;
    const auto st = engine::integrate_oscillator(v.scheme, v.corrector, 1.0, gamma, omega_dt, steps, 1.0, 0.0, 100.0);
    if (!std::isfinite(st.x)) return out;
    const double env = std::exp(-0.5 * gamma * t);
    const double xe = env * (std::cos(wd * t) + 0.5 * gamma / wd * std::sin(wd * t));
    const double ve = -env / wd * std::sin(wd * t);
    out.damped_err = std::hypot(st.x - xe, st.v - ve) / std::hypot(xe, ve);
  }
  out.ok = true;
  return out;
}

// ---------------------------------------------------------------------------------------
// gas

namespace {

struct Uniform {
  std::mt19937_64 g;
  explicit Uniform(std::uint64_t seed) : g(seed) {}
  double operator()() { return static_cast<double>(g() >> 11) * 0x1.0p-53; }
};

Simulation build_gas(const Variant& v, const GasSetup& gs, double dt) {
  SimulationConfig cfg;
  cfg.effects.gravity = false;
  cfg.contact.gamma = 0.0;
  cfg.integrator.scheme = v.scheme;
  cfg.integrator.corrector = v.corrector;
  cfg.integrator.dt = dt;
  cfg.health.max_energy_gain = 1.0;
  Simulation s(cfg);
  Uniform u(gs.seed);
  const int side = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(gs.spheres))));
  const double pitch = 3.4, W = side * pitch;
  int placed = 0;
  for (int iy = 0; iy < side && placed < gs.spheres; ++iy)
    for (int ix = 0; ix < side && placed < gs.spheres; ++ix, ++placed) {
      const double r = 0.5 + u();  // radii uniform in [0.5, 1.5]: size ratio 3
      const double a = 2.0 * std::numbers::pi * u();
      s.add_sphere_grain({(ix + 0.5) * pitch, (iy + 0.5) * pitch}, {3.0 * std::cos(a), 3.0 * std::sin(a)}, r, 1.0);
    }
  // Closed box of touching fixed wall spheres of radius 1.
  const int nw = static_cast<int>(std::ceil(W / 2.0)) + 1;
  for (int k = 0; k <= nw; ++k) {
    const double p = -1.0 + 2.0 * k;
    s.add_wall_sphere({p, -1.0}, 1.0);
    s.add_wall_sphere({p, W + 1.0}, 1.0);
    if (k > 0 && k < nw) {
      s.add_wall_sphere({-1.0, p}, 1.0);
      s.add_wall_sphere({W + 1.0, p}, 1.0);
    }
  }
  return s;
}

double free_energy(const engine::EnergyLedger& e) {
  return e.kinetic + e.rotational + e.elastic_contact + e.elastic_spring;
}

}  // namespace

engine::StabilityInfo gas_stability(const Variant& v, const GasSetup& g) {
  Simulation s = build_gas(v, g, 0.0);
  return s.stability();
}

GasResult gas(const Variant& v, const GasSetup& gs, double dt) {
  GasResult out;
  Simulation s = build_gas(v, gs, dt);
  if (auto err = s.prepare()) {
    out.failure = *err;
    return out;
  }
  const double E0 = free_energy(s.energy());
  const auto steps = static_cast<std::uint64_t>(std::llround(gs.sim_time / dt));
  const std::uint64_t chunk = 64;
  double drift = 0.0, wall = 0.0;
  for (std::uint64_t done = 0; done < steps;) {
    const std::uint64_t n = std::min(chunk, steps - done);
    const auto t0 = std::chrono::steady_clock::now();
    const auto st = s.advance(n);
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!st.ok) {
      out.failure = st.reason;
      return out;
    }
    done += n;
    drift = std::max(drift, std::abs(free_energy(s.energy()) - E0) / E0);
  }
  out.ok = true;
  out.drift = drift;
  out.wall_seconds = wall;
  out.sim_seconds = s.time();
  out.spheres = s.sphere_count();
  out.steps = steps;
  out.sphere_steps_per_s = wall > 0 ? static_cast<double>(out.spheres) * static_cast<double>(steps) / wall : 0.0;
  return out;
}

// ---------------------------------------------------------------------------------------
// drum

namespace {

scenes::ScenarioParams drum_params(const Variant& v, const DrumSetup& d, double dt) {
  scenes::ScenarioParams p = *scenes::preset("drum", "quick");
  p.material.gamma = d.gamma, p.material.gamma_sp = 2.0 * d.gamma, p.material.gamma_s = 2.0 * d.gamma;
  if (d.paper_material) p.material = scenes::MaterialSpec{};
  p.seed = d.seed;
  p.grains.count = d.grains;
  scenes::drum_spec(p).diameter = d.diameter;
  scenes::drum_spec(p).omega = d.omega;
  scenes::drum_spec(p).settle_max_time = d.settle_max_time;
  p.duration.sim_time = d.rotate_time;
  p.duration.revolutions = 0.0;
  p.sampling.interval = 0.05;
  p.integrator.scheme = v.scheme;
  p.integrator.corrector = v.corrector;
  p.integrator.dt = dt;
  return p;
}

double summary_value(const scenes::Summary& s, std::string_view name) {
  for (const auto& [k, val] : s)
    if (k == name) return val;
  return std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

engine::StabilityInfo drum_stability(const Variant& v, const DrumSetup& d) {
  auto built = scenes::ScenarioRun::build(drum_params(v, d, 0.0));
  if (std::holds_alternative<scenes::BuildError>(built)) return {};
  return std::get<scenes::ScenarioRun>(built).simulation().stability();
}

DrumResult drum(const Variant& v, const DrumSetup& d, double dt) {
  DrumResult out;
  out.dt = dt;
  auto built = scenes::ScenarioRun::build(drum_params(v, d, dt));
  if (auto* e = std::get_if<scenes::BuildError>(&built)) {
    out.failure = e->pointer + ": " + e->message;
    return out;
  }
  auto& run = std::get<scenes::ScenarioRun>(built);
  const auto& sim = run.simulation();
  out.dt_limit = sim.stability().dt_limit;
  const double every = 0.25;  // grain-0 samples, unit: T
  double next = every;
  const auto t0 = std::chrono::steady_clock::now();
  while (!run.finished()) {
    const double left = next - sim.time();
    const auto n = static_cast<std::uint64_t>(std::max<long long>(1, std::llround(left / sim.dt())));
    const auto st = run.advance(n);
    run.drain_samples();
    run.drain_events();
    if (!st.ok) {
      out.failure = st.reason;
      return out;
    }
    if (sim.time() >= next - 0.5 * sim.dt()) {
      const auto& g = sim.grains()[0];
      double m = 0, x = 0, y = 0;
      for (std::uint32_t k = g.first_sphere; k < g.first_sphere + g.sphere_count; ++k)
        m += sim.mass()[k], x += sim.mass()[k] * sim.x()[k], y += sim.mass()[k] * sim.y()[k];
      out.sample_t.push_back(next);
      out.grain0_x.push_back(x / m);
      out.grain0_y.push_back(y / m);
      next += every;
    }
  }
  out.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto s = run.summary();
  if (summary_value(s, "failed") != 0.0) {
    out.failure = "scene failed";
    return out;
  }
  out.theta_mean_deg = summary_value(s, "theta_mean_deg");
  out.max_overlap = summary_value(s, "max_overlap");
  out.energy_residual_relative = summary_value(s, "energy_residual_relative");
  const auto e = sim.energy();
  out.kinetic_end = e.kinetic + e.rotational;
  out.sim_seconds = sim.time();
  out.steps = sim.step_count();
  out.spheres = sim.sphere_count();
  out.sphere_steps_per_s = out.wall_seconds > 0 ? static_cast<double>(out.spheres) * static_cast<double>(out.steps) / out.wall_seconds : 0.0;
  out.ok = std::isfinite(out.theta_mean_deg);
  if (!out.ok) out.failure = "no Theta samples";
  return out;
}

double divergence(const DrumResult& a, const DrumResult& ref) {
  double d = 0.0;
  const std::size_t n = std::min(a.sample_t.size(), ref.sample_t.size());
  for (std::size_t i = 0; i < n; ++i)
    d = std::max(d, std::hypot(a.grain0_x[i] - ref.grain0_x[i], a.grain0_y[i] - ref.grain0_y[i]));
  return d / 3.0;
}

// ---------------------------------------------------------------------------------------

PowerFit fit_power(const std::vector<double>& x, const std::vector<double>& err, double floor) {
  PowerFit f;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (std::size_t i = 0; i < x.size() && i < err.size(); ++i) {
    if (!(err[i] > floor) || !(x[i] > 0) || !std::isfinite(err[i])) continue;
    const double lx = std::log(x[i]), ly = std::log(err[i]);
    sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
    ++n;
  }
  if (n < 2) return f;
  const double den = n * sxx - sx * sx;
  if (!(std::abs(den) > 0)) return f;
  f.p = (n * sxy - sx * sy) / den;
  f.C = std::exp((sy - f.p * sx) / n);
  f.points = n;
  f.ok = true;
  return f;
}

}  // namespace granular::bench::accuracy
