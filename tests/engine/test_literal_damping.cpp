// The normal law linear_literal_damping, F_n = Y xi + gamma m_eff |v_n| (issue 15.6): by hand,
// and a head-on collision against its exact solution. The unloading equation
// xi'' = -w0^2 xi + gamma xi' is the loading one (xi'' = -w0^2 xi - gamma xi') run backwards
// in time, so the unloading retraces the loading: restitution exactly 1, contact time twice
// the damped oscillator's time to maximum overlap, and the energy the loading dissipated
// injected back - which the run's `dissipated` book shows rising and falling to zero.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "granular/engine/laws/literal_damping.hpp"
#include "granular/engine/laws/registry.hpp"
#include "granular/engine/simulation.hpp"

using namespace granular::engine;

TEST(LiteralDamping, AlwaysRepulsiveAndItsBookSaysWhatItInjects) {
  const law::LiteralDamping d{1e4, 100.0};
  // xi = 0.01, m_eff = 1: 100 + 100 |v_n| whether loading or unloading.
  EXPECT_DOUBLE_EQ(d.force(0.01, -1.0, 1.0), 200.0);
  EXPECT_DOUBLE_EQ(d.force(0.01, 1.0, 1.0), 200.0);
  EXPECT_GE(d.force(1e-6, 50.0, 1.0), 0.0);  // where "linear" would pull, it pushes
  // (Y xi - F) v_n: +gamma m_eff v_n^2 dissipated loading, the same injected (negative) unloading.
  EXPECT_DOUBLE_EQ(d.dissipation_rate(0.01, -1.0, 200.0), 100.0);
  EXPECT_DOUBLE_EQ(d.dissipation_rate(0.01, 1.0, 200.0), -100.0);
  ASSERT_NE(find_normal_law("linear_literal_damping"), nullptr);
  EXPECT_NE(normal_laws()[0].name, "linear_literal_damping");  // never the default
  // implicit_damping's solve cannot take a negative damping coefficient.
  SimulationConfig c;
  c.contact.normal_law = "linear_literal_damping";
  c.integrator.scheme = Scheme::implicit_damping;
  EXPECT_THROW(Simulation{c}, std::invalid_argument);
}

namespace {

struct Collision {
  double e = 0, t_c = 0, diss_max = 0, diss_end = 0, residual = 0;
};

// Two unit disks (rho = 1: m = pi, m_eff = pi/2) head on at relative speed 2.
Collision collide(double Y, double gamma, double dt) {
  SimulationConfig c;
  c.effects.gravity = false;
  c.contact.Y = Y, c.contact.gamma = gamma;
  c.contact.normal_law = "linear_literal_damping";
  c.integrator.scheme = Scheme::velocity_verlet;
  c.integrator.dt = dt;
  Simulation s(c);
  s.add_sphere_grain({-1.05, 0.0}, {1.0, 0.0}, 1.0, 1.0);
  s.add_sphere_grain({1.05, 0.0}, {-1.0, 0.0}, 1.0, 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  Collision out;
  double prev_gap = s.x()[1] - s.x()[0] - 2.0, prev_t = 0.0, t_in = -1.0, t_out = -1.0;
  for (int k = 0; k < 400000 && t_out < 0.0; ++k) {
    EXPECT_TRUE(s.advance(1).ok);
    const double gap = s.x()[1] - s.x()[0] - 2.0, t = s.time();
    if (t_in < 0.0 && gap < 0.0) t_in = prev_t + (t - prev_t) * prev_gap / (prev_gap - gap);
    if (t_in >= 0.0 && gap >= 0.0) t_out = prev_t + (t - prev_t) * (-prev_gap) / (gap - prev_gap);
    out.diss_max = std::max(out.diss_max, s.energy().dissipated);
    prev_gap = gap, prev_t = t;
  }
  s.advance(5);
  out.e = (s.vx()[1] - s.vx()[0]) / 2.0;
  out.t_c = t_out - t_in;
  out.diss_end = s.energy().dissipated;
  out.residual = s.energy().residual;
  return out;
}

}  // namespace

TEST(LiteralDamping, HeadOnCollisionRetracesItsLoading) {
  const double Y = 1e4, gamma = 50.0, meff = std::numbers::pi / 2, u0 = 2.0;
  const double w0 = std::sqrt(Y / meff), wd = std::sqrt(w0 * w0 - gamma * gamma / 4);
  // Loading: xi = (u0/wd) e^{-gamma t/2} sin(wd t), xi' = 0 at tan(wd t*) = 2 wd / gamma.
  const double t_star = std::atan(2 * wd / gamma) / wd;
  const double xi_max = u0 / wd * std::exp(-gamma * t_star / 2) * std::sin(wd * t_star);
  const double lost = 0.5 * meff * u0 * u0 - 0.5 * Y * xi_max * xi_max;
  // The damping force jumps at first touch and its |v_n| kinks at maximum overlap; velocity
  // Verlet lags a velocity-dependent force by half a step. Errors are of order gamma dt
  // (4e-3 at the first dt), and fall at least 2x with dt / 4 (first order or better).
  const double dt = 0.002 * std::numbers::pi / wd;
  const auto a = collide(Y, gamma, dt), b = collide(Y, gamma, dt / 4);
  const double tol = 1.5 * gamma * dt;
  EXPECT_NEAR(a.e, 1.0, tol);
  EXPECT_NEAR(a.t_c / (2 * t_star), 1.0, tol);
  EXPECT_NEAR(a.diss_max / lost, 1.0, tol);      // the loading dissipated this much...
  EXPECT_NEAR(a.diss_end / lost, 0.0, 2 * tol);  // ...and the unloading injected it back
  EXPECT_NEAR(a.residual / lost, 0.0, 2 * tol);  // the books close
  EXPECT_LT(std::fabs(b.e - 1.0), 0.5 * std::fabs(a.e - 1.0));
  EXPECT_LT(std::fabs(b.diss_end), 0.5 * std::fabs(a.diss_end));
  EXPECT_LT(std::fabs(b.diss_max / lost - 1.0), 0.5 * std::fabs(a.diss_max / lost - 1.0));
}
