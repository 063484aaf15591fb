#include "granular/engine/integrator.hpp"

#include <cmath>

namespace granular::engine {

GearCoefficients gear_coefficients(Scheme scheme, Corrector corrector) {
  const bool vel = corrector == Corrector::velocity_dependent;
  // Table E.2 of Allen & Tildesley (see integrator.hpp for the full citation).
  switch (scheme) {
    case Scheme::velocity_verlet: return {0, {}};
    case Scheme::gear3: return {3, {0.0, 1.0, 1.0, 0.0, 0.0, 0.0}};
    case Scheme::gear4: return {4, {1.0 / 6.0, 5.0 / 6.0, 1.0, 1.0 / 3.0, 0.0, 0.0}};
    case Scheme::gear5:
      return {5, {vel ? 19.0 / 90.0 : 19.0 / 120.0, 3.0 / 4.0, 1.0, 1.0 / 2.0, 1.0 / 12.0, 0.0}};
    case Scheme::gear6:
      return {6, {vel ? 3.0 / 16.0 : 3.0 / 20.0, 251.0 / 360.0, 1.0, 11.0 / 18.0, 1.0 / 6.0,
                  1.0 / 60.0}};
  }
  return {};
}

namespace {

template <int V>
OscillatorState run_gear(const GearCoefficients& gc, double w0, double gamma, double dt,
                         std::int64_t steps, double x0, double v0, double blowup) {
  // Exact derivatives at t = 0 from the ODE: d_{k+2} = -w0^2 d_k - gamma d_{k+1}.
  double d[6] = {x0, v0, 0, 0, 0, 0};
  for (int k = 2; k < 6; ++k) d[k] = -w0 * w0 * d[k - 2] - gamma * d[k - 1];
  double store[4] = {0, 0, 0, 0};
  double fact = 1.0;
  double dtk = dt;
  for (int k = 2; k < V; ++k) {
    fact *= k;
    dtk *= dt;
    store[k - 2] = d[k] * dtk / fact;
  }
  double* r[4] = {&store[0], &store[1], &store[2], &store[3]};
  double x = x0, v = v0;
  const double inv_dt = 1.0 / dt, half_dt2 = 0.5 * dt * dt;
  const double scale = w0 > 0 ? w0 : 1.0;
  for (std::int64_t s = 0; s < steps; ++s) {
    gear_predict<V>(x, v, r, 0, dt, inv_dt);
    const double a = -w0 * w0 * x - gamma * v;
    gear_correct<V>(x, v, r, 0, a, half_dt2, inv_dt, gc.c);
    if (blowup > 0 && !(std::abs(x) + std::abs(v) / scale < blowup)) return {NAN, NAN};
  }
  return {x, v};
}

}  // namespace

OscillatorState integrate_oscillator(Scheme scheme, Corrector corrector, double w0,
                                     double gamma, double dt, std::int64_t steps, double x0,
                                     double v0, double blowup) {
  const GearCoefficients gc = gear_coefficients(scheme, corrector);
  switch (scheme) {
    case Scheme::velocity_verlet: {
      double x = x0, v = v0, a = -w0 * w0 * x0 - gamma * v0;
      const double scale = w0 > 0 ? w0 : 1.0;
      for (std::int64_t s = 0; s < steps; ++s) {
        verlet_predict(x, v, a, dt);
        const double a_new = -w0 * w0 * x - gamma * v;
        verlet_correct(v, a, a_new, dt);
        if (blowup > 0 && !(std::abs(x) + std::abs(v) / scale < blowup)) return {NAN, NAN};
      }
      return {x, v};
    }
    case Scheme::gear3: return run_gear<3>(gc, w0, gamma, dt, steps, x0, v0, blowup);
    case Scheme::gear4: return run_gear<4>(gc, w0, gamma, dt, steps, x0, v0, blowup);
    case Scheme::gear5: return run_gear<5>(gc, w0, gamma, dt, steps, x0, v0, blowup);
    case Scheme::gear6: return run_gear<6>(gc, w0, gamma, dt, steps, x0, v0, blowup);
  }
  return {x0, v0};
}

}  // namespace granular::engine
