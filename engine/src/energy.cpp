// Energy books: kinetic, rotational, gravitational and elastic energy of the state, the energy
// that grains bring or take when added or removed, and the health checks that read them.
#include <algorithm>
#include <cmath>
#include <string>

#include "simulation_impl.hpp"
#include "springs.hpp"

namespace granular::engine {

double SimulationImpl::sphere_mech_energy(std::size_t i) const {
  const Vec2 gg = g();
  const double m = ps.m[i];
  double e = 0.5 * m * (ps.vx[i] * ps.vx[i] + ps.vy[i] * ps.vy[i]) - m * (gg.x * ps.x[i] + gg.y * ps.y[i]);
  if (rotation()) e += 0.25 * m * ps.r[i] * ps.r[i] * ps.om[i] * ps.om[i];
  return e;
}

// Elastic energy of the contacts that touch spheres f..f+cnt-1 (other grains, walls, and the
// grain's own corner-centre contacts, each pair once) plus their friction springs: the energy
// that appears or vanishes with those spheres. O(N cnt): insertion and removal are rare next
// to steps.
double SimulationImpl::contact_energy_of(std::size_t f, std::size_t cnt) const {
  const auto& x = ps.x;
  const auto& y = ps.y;
  const auto& r = ps.r;
  double e = 0.0;
  with_normal_law(cfg.contact, normal, [&](const auto& nrm) {
    for (std::size_t i = f; i < f + cnt; ++i) {
      for (std::size_t j = 0; j < n(); ++j) {
        if (j == i || (j >= f && j < f + cnt && j < i)) continue;
        const double ex = x[i] - x[j], ey = y[i] - y[j];
        const double ov = r[i] + r[j] - std::sqrt(ex * ex + ey * ey);
        if (ov > 0.0) e += nrm.energy(ov);
      }
      for (std::size_t w = 0; w < walls.size(); ++w) {
        const double ex = x[i] - walls.wx[w], ey = y[i] - walls.wy[w];
        const double ov = r[i] + walls.wr[w] - std::sqrt(ex * ex + ey * ey);
        if (ov > 0.0) e += nrm.energy(ov);
      }
    }
  });
  if (history()) {  // the store is current: callers harvest first
    const law::CundallStrack cs{cfg.contact.k_t, cfg.contact.gamma_s, cfg.contact.mu};
    for (const HistEntry& h : hist.store) {
      const std::uint32_t a = key_first(h.key), b = key_second(h.key);
      bool mine = false;
      for (std::size_t i = f; i < f + cnt && !mine; ++i) mine = ps.uid[i] == a || ps.uid[i] == b;
      if (mine) e += cs.energy(h.s);
    }
  }
  return e;
}

double SimulationImpl::grain_spring_energy(std::size_t q) const {
  return spring_energy(law::DampedSpring{cfg.spring.alpha, cfg.spring.gamma_sp}, ps.grain_L[q], ps.grains[q].first_sphere,
                       ps.x.data(), ps.y.data());
}

EnergyLedger SimulationImpl::energy_now() {
  ensure_list();
  EnergyLedger e;
  const Vec2 gg = g();
  const auto& x = ps.x;
  const auto& y = ps.y;
  const auto& r = ps.r;
  const auto& m = ps.m;
  for (std::size_t i = 0; i < n(); ++i) {
    e.kinetic += 0.5 * m[i] * (ps.vx[i] * ps.vx[i] + ps.vy[i] * ps.vy[i]);
    if (rotation()) e.rotational += 0.25 * m[i] * r[i] * r[i] * ps.om[i] * ps.om[i];
    e.gravitational -= m[i] * (gg.x * x[i] + gg.y * y[i]);
  }
  const law::CundallStrack cs{cfg.contact.k_t, cfg.contact.gamma_s, cfg.contact.mu};
  const auto nn = static_cast<std::uint32_t>(n());
  with_normal_law(cfg.contact, normal, [&](const auto& nrm) {
    for (std::uint32_t i = 0; i < nn; ++i)
      for (auto k = nl.row_start[i]; k < nl.row_start[i + 1]; ++k) {
        const std::uint32_t j = nl.partner[k];
        const double xj = j < nn ? x[j] : walls.wx[j - nn], yj = j < nn ? y[j] : walls.wy[j - nn];
        const double rj = j < nn ? r[j] : walls.wr[j - nn];
        const double ex = x[i] - xj, ey = y[i] - yj;
        const double ov = r[i] + rj - std::sqrt(ex * ex + ey * ey);  // not hypot: 5x slower
        if (ov > 0.0) e.elastic_contact += nrm.energy(ov);
        if (history()) e.elastic_contact += cs.energy(hist.slot[k]);
      }
  });
  if (cfg.effects.springs)
    for (std::size_t q = 0; q < ps.grains.size(); ++q)
      if (ps.grains[q].composite) e.elastic_spring += grain_spring_energy(q);
  const EnergyBooks& b = books;
  e.dissipated = b.dissipated;
  e.wall_work = b.wall_work;
  e.inserted = b.inserted;
  e.removed = b.removed;
  e.gravity_work = b.gravity_work;
  e.literal_dissipated = b.literal_dissipated;
  e.literal_injected = b.literal_injected;
  const double E = e.kinetic + e.rotational + e.elastic_contact + e.elastic_spring + e.gravitational;
  if (prepared) {
    e.residual = (E + b.dissipated + b.removed) - (b.E_start + b.wall_work + b.inserted + b.gravity_work);
    const double free_now = E - e.gravitational;
    e.moved = std::max(b.E_free_start, free_now) + b.dissipated + std::abs(b.wall_work) + std::abs(b.inserted) +
              std::abs(b.removed) + std::abs(e.gravitational - b.E_grav_start) + std::abs(b.gravity_work);
  }
  return e;
}

std::optional<std::string> SimulationImpl::health_check(bool energy_check) {
  for (std::size_t i = 0; i < n(); ++i) {
    if (!std::isfinite(ps.x[i]) || !std::isfinite(ps.y[i]) || !std::isfinite(ps.vx[i]) || !std::isfinite(ps.vy[i]) ||
        (rotation() && !std::isfinite(ps.om[i])))
      return "non-finite state: sphere " + std::to_string(i) + " of grain " + std::to_string(ps.grain_id[i]) +
             " at step " + std::to_string(step_);
  }
  if (energy_check) {
    // Mechanical energy above everything the sources supplied. The dissipation estimate
    // (power at the predicted velocities, summed over steps) carries the integrator's error,
    // so it is not credited here: a false alarm would end good runs, and an instability
    // grows exponentially and crosses this bound quickly anyway.
    const EnergyLedger e = energy_now();
    const double gain = e.residual - e.dissipated;
    const double tol = cfg.health.max_energy_gain * e.moved + 1e-12 * (1.0 + e.moved);
    if (gain > tol)
      return "energy gain without a source at step " + std::to_string(step_) + ": E - (E_start + sources) = " +
             fmt(gain) + " > " + fmt(cfg.health.max_energy_gain) + " x energy moved " + fmt(e.moved);
  }
  return std::nullopt;
}

}  // namespace granular::engine
