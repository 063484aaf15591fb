// Integrators of the engine: Gear predictor-corrector (3..6 values) and velocity Verlet behind
// one interface (Gear<V>, VelocityVerlet) that the engine's loops and integrate_oscillator() use.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <stdexcept>

#include "granular/engine/simulation.hpp"

namespace granular::engine {

/// Gear corrector coefficients for second-order equations (x'' = f), in the scaled
/// variables r_k = dt^k/k! d^k x/dt^k. Source: M. P. Allen & D. J. Tildesley, Computer
/// Simulation of Liquids (1987), appendix E, table E.2, after C. W. Gear (1966, 1971):
///
///   values | c0                    c1       c2  c3     c4    c5
///   3      | 0                     1        1
///   4      | 1/6                   5/6      1   1/3
///   5      | 19/120 (19/90 *)      3/4      1   1/2    1/12
///   6      | 3/20   (3/16 *)       251/360  1   11/18  1/6   1/60
///
/// (*) Allen & Tildesley (and Gear 1971) recommend the starred c0 when the forces depend
/// on velocity; damped contacts do, so Corrector::velocity_dependent is the default.
struct GearCoefficients {
  int values = 0;  ///< number of stored values (3..6); 0 for velocity Verlet
  std::array<double, 6> c{};
};
GearCoefficients gear_coefficients(Scheme scheme, Corrector corrector);

/// Number of stored values of a scheme (velocity Verlet: x, v, a = 3).
constexpr int scheme_values(Scheme s) {
  switch (s) {
    case Scheme::velocity_verlet: return 3;
    case Scheme::gear3: return 3;
    case Scheme::gear4: return 4;
    case Scheme::gear5: return 5;
    case Scheme::gear6: return 6;
    case Scheme::implicit_damping: return 2;  // x, v: nothing stored beyond the state
  }
  return 0;
}

/// Order of the global error of a scheme on a smooth problem.
constexpr int scheme_order(Scheme s) {
  switch (s) {
    case Scheme::velocity_verlet: return 2;
    case Scheme::gear3: return 2;
    case Scheme::gear4: return 3;
    case Scheme::gear5: return 4;
    case Scheme::gear6: return 5;
    case Scheme::implicit_damping: return 1;  // 2 on the springs, 1 on the damping (backward Euler)
  }
  return 0;
}

namespace detail {
constexpr double binom(int n, int k) {
  double b = 1.0;
  for (int i = 1; i <= k; ++i) b = b * (n - k + i) / i;
  return b;
}
}  // namespace detail

/// Gear predictor for one component (always inlined: inside on_team's lambda, which is
/// instantiated twice, GCC left it out of line, 5 % of a composite step). x and v are unscaled (v = r1/dt); r[0..V-3] hold
/// r_2..r_{V-1} scaled. Taylor (Pascal-triangle) update: r_k^p = sum_{j>=k} C(j,k) r_j.
template <int V>
[[gnu::always_inline]] inline void gear_predict(double& x, double& v, double* const* r, std::size_t i, double dt,
                         double inv_dt) {
  static_assert(V >= 3 && V <= 6);
  double rr[6];
  rr[0] = x;
  rr[1] = v * dt;
  for (int k = 2; k < V; ++k) rr[k] = r[k - 2][i];
  double p[6];
  for (int k = 0; k < V; ++k) {
    double s = rr[V - 1] * detail::binom(V - 1, k);
    for (int j = V - 2; j >= k; --j) s += rr[j] * detail::binom(j, k);
    p[k] = s;
  }
  x = p[0];
  v = p[1] * inv_dt;
  for (int k = 2; k < V; ++k) r[k - 2][i] = p[k];
}

/// Gear corrector: delta = a dt^2/2 - r_2^p; r_k += c_k delta.
template <int V>
[[gnu::always_inline]] inline void gear_correct(double& x, double& v, double* const* r, std::size_t i, double a,
                         double half_dt2, double inv_dt, const std::array<double, 6>& c) {
  const double delta = a * half_dt2 - r[0][i];
  x += c[0] * delta;
  v += c[1] * delta * inv_dt;
  for (int k = 2; k < V; ++k) r[k - 2][i] += c[k] * delta;
}

/// Velocity Verlet split as predictor/corrector so velocity-dependent forces are
/// evaluated at the predicted velocity v + a dt (the end-of-step velocity to first order).
/// a_old is the acceleration stored from the previous step.
[[gnu::always_inline]] inline void verlet_predict(double& x, double& v, double a_old, double dt) {
  const double v_half = v + a_old * (0.5 * dt);
  x += v_half * dt;
  v = v_half + a_old * (0.5 * dt);
}
/// v_new = v_half + a_new dt/2 = v_pred + (a_new - a_old) dt/2.
[[gnu::always_inline]] inline void verlet_correct(double& v, double& a_store, double a_new, double dt) {
  v += (a_new - a_store) * (0.5 * dt);
  a_store = a_new;
}

/// Constants of one step of a scheme (unit of dt: T; c: the Gear corrector coefficients).
struct StepConstants {
  double dt = 0.0, inv_dt = 0.0, half_dt2 = 0.0;
  std::array<double, 6> c{};
};
inline StepConstants step_constants(Scheme scheme, Corrector corrector, double dt) {
  return {dt, 1.0 / dt, 0.5 * dt * dt, gear_coefficients(scheme, corrector).c};
}

/// The one interface of the schemes, for the loops templated on a scheme: predict and
/// correct one component (x, v) of entry i in place, given its stored values r[0..kStored).
/// Gear: r_2..r_{V-1}, scaled (r_k = dt^k/k! d^k x/dt^k).
template <int V>
struct Gear {
  static constexpr int kStored = V - 2;
  [[gnu::always_inline]] static void predict(double& x, double& v, double* const* r, std::size_t i, const StepConstants& k) {
    gear_predict<V>(x, v, r, i, k.dt, k.inv_dt);
  }
  [[gnu::always_inline]] static void correct(double& x, double& v, double* const* r, std::size_t i, double a, const StepConstants& k) {
    gear_correct<V>(x, v, r, i, a, k.half_dt2, k.inv_dt, k.c);
  }
};
/// Velocity Verlet: r[0] holds the acceleration of the previous step (not scaled).
struct VelocityVerlet {
  static constexpr int kStored = 1;
  [[gnu::always_inline]] static void predict(double& x, double& v, double* const* r, std::size_t i, const StepConstants& k) {
    verlet_predict(x, v, r[0][i], k.dt);
  }
  [[gnu::always_inline]] static void correct(double& /*x*/, double& v, double* const* r, std::size_t i, double a, const StepConstants& k) {
    verlet_correct(v, r[0][i], a, k.dt);
  }
};

/// Calls f with the scheme's policy (Gear<V>{} or VelocityVerlet{}): the one switch from a
/// run's Scheme to the templated loops.
template <class F>
void with_scheme(Scheme scheme, F&& f) {
  switch (scheme) {
    case Scheme::velocity_verlet: f(VelocityVerlet{}); break;
    case Scheme::gear3: f(Gear<3>{}); break;
    case Scheme::gear4: f(Gear<4>{}); break;
    case Scheme::gear5: f(Gear<5>{}); break;
    case Scheme::gear6: f(Gear<6>{}); break;
    case Scheme::implicit_damping: throw std::logic_error("implicit_damping is not a predictor-corrector");
  }
}

/// One step of implicit_damping on x'' = -omega^2 x - gamma x' (unit mass), the engine's
/// arithmetic (implicit_step.cpp): two implicit half kicks around the drift, each solving the
/// damping for its end velocity v* and kicking with the forces at v*.
inline void implicit_oscillator_step(double& x, double& v, double omega, double gamma, double dt) {
  const double h = 0.5 * dt;
  auto half_kick = [&] {
    const double f_el = -omega * omega * x;
    const double vs = (v + h * f_el) / (1.0 + h * gamma);
    v = v + h * (f_el - gamma * vs);
  };
  half_kick();
  x = x + dt * v;
  half_kick();
}

/// Stored value of an acceleration a (r_2 = a dt^2/2 for Gear, a for Verlet): the factor.
inline double acceleration_scale(Scheme scheme, double dt) {
  return scheme == Scheme::velocity_verlet || scheme == Scheme::implicit_damping ? 1.0 : 0.5 * dt * dt;
}
/// Whether the stored values carry powers of dt (Gear) and must be rescaled when dt changes.
inline bool stored_values_scaled(Scheme scheme) {
  return scheme != Scheme::velocity_verlet && scheme != Scheme::implicit_damping;
}

/// Scalar driver: x'' = -omega0^2 x - gamma x', integrated with the engine's kernels.
struct OscillatorState {
  double x = 0.0;
  double v = 0.0;
};
/// Integrates `steps` steps from (x0, v0) at t = 0 with consistent initial derivatives
/// (r_k from the exact solution's derivatives at t = 0). Returns the final state.
/// `blowup` (if > 0) stops early and returns a non-finite x when |x|+|v|/omega exceeds it.
OscillatorState integrate_oscillator(Scheme scheme, Corrector corrector, double omega0,
                                     double gamma, double dt, std::int64_t steps, double x0,
                                     double v0, double blowup = 0.0);

}  // namespace granular::engine
