// Gear corrector coefficients (the cited table) and the scalar oscillator driver of the tests and
// the stability measurement, on the same scheme interface as the engine's loops.
#include "granular/engine/integrator.hpp"

#include <cmath>
#include <type_traits>

namespace granular::engine {

GearCoefficients gear_coefficients(Scheme scheme, Corrector corrector) {
  const bool vel = corrector == Corrector::velocity_dependent;
  // Table E.2 of Allen & Tildesley (see integrator.hpp for the full citation).
  switch (scheme) {
    case Scheme::velocity_verlet: return {0, {}};
    case Scheme::implicit_damping: return {0, {}};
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

// Starts from the exact derivatives of the ODE at t = 0, d_{k+2} = -w0^2 d_k - gamma d_{k+1}
// (Verlet: the acceleration d_2; Gear: the scaled r_k = d_k dt^k/k!), then steps.
template <class I>
OscillatorState run(const StepConstants& k, double w0, double gamma, std::int64_t steps, double x0, double v0,
                    double blowup) {
  double d[6] = {x0, v0, 0, 0, 0, 0};
  for (int q = 2; q < 6; ++q) d[q] = -w0 * w0 * d[q - 2] - gamma * d[q - 1];
  double store[4] = {0, 0, 0, 0};
  if constexpr (std::is_same_v<I, VelocityVerlet>) {
    store[0] = d[2];
  } else {
    double fact = 1.0, dtk = k.dt;
    for (int q = 2; q < I::kStored + 2; ++q) {
      fact *= q;
      dtk *= k.dt;
      store[q - 2] = d[q] * dtk / fact;
    }
  }
  double* r[4] = {&store[0], &store[1], &store[2], &store[3]};
  double x = x0, v = v0;
  const double scale = w0 > 0 ? w0 : 1.0;
  for (std::int64_t s = 0; s < steps; ++s) {
    I::predict(x, v, r, 0, k);
    I::correct(x, v, r, 0, -w0 * w0 * x - gamma * v, k);
    if (blowup > 0 && !(std::abs(x) + std::abs(v) / scale < blowup)) return {NAN, NAN};
  }
  return {x, v};
}

}  // namespace

OscillatorState integrate_oscillator(Scheme scheme, Corrector corrector, double w0,
                                     double gamma, double dt, std::int64_t steps, double x0,
                                     double v0, double blowup) {
  const StepConstants k = step_constants(scheme, corrector, dt);
  OscillatorState out{x0, v0};
  if (scheme == Scheme::implicit_damping) {
    const double scale = w0 > 0 ? w0 : 1.0;
    for (std::int64_t s = 0; s < steps; ++s) {
      implicit_oscillator_step(out.x, out.v, w0, gamma, dt);
      if (blowup > 0 && !(std::abs(out.x) + std::abs(out.v) / scale < blowup)) return {NAN, NAN};
    }
    return out;
  }
  with_scheme(scheme, [&](auto integrator) {
    out = run<decltype(integrator)>(k, w0, gamma, steps, x0, v0, blowup);
  });
  return out;
}

}  // namespace granular::engine
