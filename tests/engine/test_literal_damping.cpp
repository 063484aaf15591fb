// The normal law linear_literal_damping, F_n = Y xi + gamma m_eff |v_n| (issue 15.6): by hand,
// and a head-on collision against its exact solution. The unloading equation
// xi'' = -w0^2 xi + gamma xi' is the loading one (xi'' = -w0^2 xi - gamma xi') run backwards
// in time, so the unloading retraces the loading: restitution exactly 1, contact time twice
// the damped oscillator's time to maximum overlap, and the energy the loading dissipated
// injected back - which the run's `dissipated` book shows rising and falling to zero, and
// its two books literal_dissipated and literal_injected show apart.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <vector>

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
  double lit_diss = 0, lit_inj = 0;  // the split books at the end
  double inj_quadrature = 0;         // gamma m_eff v_n^2 over the unloading, trapezoid of the recorded v_n
};

SimulationConfig literal(double Y, double gamma, double dt) {
  SimulationConfig c;
  c.effects.gravity = false;
  c.contact.Y = Y, c.contact.gamma = gamma;
  c.contact.normal_law = "linear_literal_damping";
  c.integrator.scheme = Scheme::velocity_verlet;
  c.integrator.dt = dt;
  return c;
}

// Two unit disks (rho = 1: m = pi, m_eff = pi/2) head on at relative speed 2.
Simulation pair(const SimulationConfig& c) {
  Simulation s(c);
  s.add_sphere_grain({-1.05, 0.0}, {1.0, 0.0}, 1.0, 1.0);
  s.add_sphere_grain({1.05, 0.0}, {-1.0, 0.0}, 1.0, 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  return s;
}

Collision collide(double Y, double gamma, double dt) {
  Simulation s = pair(literal(Y, gamma, dt));
  const double meff = std::numbers::pi / 2;
  Collision out;
  double prev_gap = s.x()[1] - s.x()[0] - 2.0, prev_t = 0.0, t_in = -1.0, t_out = -1.0, prev_p = 0.0;
  for (int k = 0; k < 400000 && t_out < 0.0; ++k) {
    EXPECT_TRUE(s.advance(1).ok);
    const double gap = s.x()[1] - s.x()[0] - 2.0, t = s.time();
    if (t_in < 0.0 && gap < 0.0) t_in = prev_t + (t - prev_t) * prev_gap / (prev_gap - gap);
    if (t_in >= 0.0 && gap >= 0.0) t_out = prev_t + (t - prev_t) * (-prev_gap) / (gap - prev_gap);
    // The dashpot's power gamma m_eff |v_n| v_n while the pair separates in contact (v_n > 0).
    const double vn = s.vx()[1] - s.vx()[0];
    const double p = gap < 0.0 && vn > 0.0 ? gamma * meff * vn * vn : 0.0;
    out.inj_quadrature += 0.5 * (p + prev_p) * (t - prev_t);
    out.diss_max = std::max(out.diss_max, s.energy().dissipated);
    prev_gap = gap, prev_t = t, prev_p = p;
  }
  s.advance(5);
  out.e = (s.vx()[1] - s.vx()[0]) / 2.0;
  out.t_c = t_out - t_in;
  const EnergyLedger e = s.energy();
  out.diss_end = e.dissipated;
  out.residual = e.residual;
  out.lit_diss = e.literal_dissipated;
  out.lit_inj = e.literal_injected;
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
  // The split books: the loading took `lost`, the unloading gave it back. Their difference is
  // the net book to rounding (1e-12: ~1e3 steps of sums of O(lost) terms, 1e-16 each), since
  // the scene has no other dissipation. Each part carries the integrator's O(gamma dt).
  for (const Collision* c : {&a, &b}) {
    EXPECT_NEAR(c->lit_diss - c->lit_inj, c->diss_end, 1e-12 * lost);
    EXPECT_GT(c->lit_inj, 0.0);
  }
  EXPECT_NEAR(a.lit_diss / lost, 1.0, tol);
  EXPECT_NEAR(a.lit_inj / lost, 1.0, tol);
  // The same integral by the trapezoid of the recorded velocities: an estimate independent of
  // the kernel's book (velocities at step ends, not the predicted ones the kernel sees).
  EXPECT_NEAR(a.inj_quadrature / lost, 1.0, tol);
  EXPECT_NEAR(a.lit_inj / a.inj_quadrature, 1.0, tol);
  EXPECT_LT(std::fabs(b.lit_inj / lost - 1.0), 0.5 * std::fabs(a.lit_inj / lost - 1.0));
}

// Other laws book nothing apart; a literal run's split books go through a checkpoint bit for
// bit, and a blob of version 6 (before the split) still loads, its split books zero.
TEST(LiteralDamping, SplitBooksAreCheckpointedAndOnlyTheLiteralLawHasThem) {
  SimulationConfig lin = literal(1e4, 50.0, 1e-4);
  lin.contact.normal_law = "linear";
  Simulation l = pair(lin);
  ASSERT_TRUE(l.advance(2000).ok);
  EXPECT_GT(l.energy().dissipated, 0.0);
  EXPECT_EQ(l.energy().literal_dissipated, 0.0);
  EXPECT_EQ(l.energy().literal_injected, 0.0);

  Simulation a = pair(literal(1e4, 50.0, 1e-4));
  ASSERT_TRUE(a.advance(600).ok);  // in contact from ~500 steps: loading
  const std::vector<std::uint8_t> blob = a.save();
  ASSERT_TRUE(a.advance(1400).ok);
  Simulation b = Simulation::load(blob);
  ASSERT_TRUE(b.advance(1400).ok);
  EXPECT_GT(a.energy().literal_injected, 0.0);
  EXPECT_EQ(a.energy().literal_dissipated, b.energy().literal_dissipated);
  EXPECT_EQ(a.energy().literal_injected, b.energy().literal_injected);
  EXPECT_EQ(a.energy().dissipated, b.energy().dissipated);

  // v6: the same bytes without the two books, which sit just before the user data (an empty
  // vector: its 8-byte count) and version 8's flag byte (0: no implicit v_1/2), which end the blob.
  std::vector<std::uint8_t> v6 = blob;
  const std::uint32_t six = 6;
  std::memcpy(v6.data() + 4, &six, sizeof six);
  ASSERT_EQ(v6.back(), 0);
  v6.pop_back();
  v6.erase(v6.end() - 8 - 16, v6.end() - 8);
  Simulation c = Simulation::load(v6);
  EXPECT_EQ(c.energy().literal_dissipated, 0.0);
  EXPECT_EQ(c.energy().literal_injected, 0.0);
  EXPECT_EQ(c.energy().dissipated, Simulation::load(blob).energy().dissipated);
  ASSERT_TRUE(c.advance(1400).ok);
  EXPECT_EQ(c.x()[0], b.x()[0]);  // the state is the same; only the split starts from zero
}
