// Gravity: free fall, the ramped g (gravity_ramp), and the static overlaps of a resting column (physics.md, "Analytic
// checks": the overlaps follow from the weight above each contact).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <vector>
#include <numbers>

#include "granular/engine/simulation.hpp"

using namespace granular::engine;

namespace {

class Gravity : public ::testing::TestWithParam<Scheme> {};

TEST_P(Gravity, FreeFallIsTheParabola) {
  // Constant acceleration: every scheme reproduces a quadratic exactly (Gear: the
  // consistent start gives r_2 = g dt^2/2 and the correction vanishes; Verlet is exact
  // for constant a), so only round-off remains: 1e-12 relative.
  SimulationConfig c;
  c.integrator.scheme = GetParam();
  c.contact.gamma = 0.0;  // no contacts: keep the automatic dt (~1e-3) from the damping limit
  Simulation s(c);
  const double x0 = 0.5, y0 = 100.0, vx0 = 1.5, vy0 = 4.0;
  s.add_sphere_grain({x0, y0}, {vx0, vy0}, 1.0, 1.0);
  ASSERT_FALSE(s.prepare().has_value());
  ASSERT_TRUE(s.advance(static_cast<std::uint64_t>(2.0 / s.dt())).ok);
  const double t = s.time(), g = 9.81;
  EXPECT_NEAR(s.x()[0], x0 + vx0 * t, 1e-12 * (std::abs(x0) + std::abs(vx0 * t)));
  EXPECT_NEAR(s.y()[0], y0 + vy0 * t - 0.5 * g * t * t, 1e-12 * (y0 + 0.5 * g * t * t));
  EXPECT_NEAR(s.vx()[0], vx0, 1e-12 * vx0);
  EXPECT_NEAR(s.vy()[0], vy0 - g * t, 1e-12 * g * t);
}

TEST_P(Gravity, RestingColumnOverlapsCarryTheWeightAbove) {
  // N unit disks stacked at x = 0 on a fixed wall sphere. At rest, contact k (counted from
  // the floor, k = 0 is the floor contact) carries the weight of the N - k disks above it:
  // Y xi_k = (N - k) m g. The column starts just touching and settles; gamma = 600 makes
  // the slowest mode decay at ~5/T, so after 6 T the transient is ~e^-30 of the overlap.
  // An equilibrium is a fixed point of every scheme, so what is left is round-off of
  // positions ~15 against overlaps ~3e-3 (~1e-12 relative); measured 4e-11, tolerance 1e-8.
  SimulationConfig c;
  c.integrator.scheme = GetParam();
  c.contact.Y = 1e4;
  c.contact.gamma = 600.0;
  Simulation s(c);
  const int N = 8;
  s.add_wall_sphere({0.0, -1.0}, 1.0);
  for (int k = 0; k < N; ++k) s.add_sphere_grain({0.0, 1.0 + 2.0 * k}, {0, 0}, 1.0, 1.0);
  ASSERT_FALSE(s.prepare().has_value());
  const auto st = s.advance(static_cast<std::uint64_t>(6.0 / s.dt()));
  ASSERT_TRUE(st.ok) << st.reason;
  const double m = std::numbers::pi, g = 9.81;
  double worst = 0.0;
  for (int k = 0; k < N; ++k) {
    const double below = k == 0 ? 0.0 : s.y()[static_cast<std::size_t>(k - 1)] + 1.0;  // top of the body below
    const double xi = below - (s.y()[static_cast<std::size_t>(k)] - 1.0);
    const double expected = (N - k) * m * g / c.contact.Y;
    EXPECT_NEAR(xi, expected, 1e-8 * expected) << "contact " << k << " " << scheme_name(GetParam());
    worst = std::max(worst, std::abs(xi - expected) / expected);
    EXPECT_EQ(s.x()[static_cast<std::size_t>(k)], 0.0);
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", worst);
  RecordProperty("worst_relative_overlap_error", buf);
  EXPECT_EQ(s.contact_count(), static_cast<std::size_t>(N));
  EXPECT_NEAR(s.max_overlap_fraction(), N * m * g / c.contact.Y, 1e-8 * N * m * g / c.contact.Y);
  EXPECT_LT(s.energy().kinetic, 1e-12 * s.energy().dissipated);  // at rest
}

// gravity_ramp: g(t) = g min(1, t / t_r). Velocity Verlet's kick is the trapezoid of a(t)
// over each step, exact for a piecewise-linear a whose kink falls on a step (t_r = 1000 dt):
// v_y(t) = -g t^2 / (2 t_r) during the ramp and -(g t_r / 2 + g (t - t_r)) after it, up to
// round-off of the time's sum and the products (1e-12 relative).
TEST(GravityRamp, FreeParticleVelocityFollowsTheRampedG) {
  SimulationConfig c;
  c.integrator.scheme = Scheme::velocity_verlet;
  c.integrator.dt = 1e-3;
  c.contact.gamma = 0.0;  // no contacts: dt is bounded by the stiffness alone (Verlet: 2 / sqrt(Y / (m/2)) = 2.5e-2)
  c.gravity_ramp = 1.0;
  Simulation s(c);
  const double y0 = 100.0, vx0 = 0.5, g = 9.81, tr = 1.0;
  s.add_sphere_grain({0.0, y0}, {vx0, 0.0}, 1.0, 1.0);
  const auto err = s.prepare();
  ASSERT_FALSE(err.has_value()) << *err;
  ASSERT_TRUE(s.advance(500).ok);
  double t = s.time();
  EXPECT_NEAR(s.vy()[0], -g * t * t / (2 * tr), 1e-12 * g * t);
  ASSERT_TRUE(s.advance(1000).ok);
  t = s.time();
  EXPECT_NEAR(s.vy()[0], -(g * tr / 2 + g * (t - tr)), 1e-12 * g * t);
  EXPECT_NEAR(s.vx()[0], vx0, 1e-15);
  // The books credit the ramp's work -m x.dg: over the ramp m g / t_r times the integral of
  // y, y(t) = y0 - g t^3 / (6 t_r), so W = m g (y0 - g t_r^2 / 24). Verlet's positions and the
  // trapezoid of sum m y are second order in dt: (dt / t_r)^2 = 1e-6 relative.
  const EnergyLedger e = s.energy();
  const double m = std::numbers::pi, W = m * g * (y0 - g * tr * tr / 24);
  EXPECT_NEAR(e.gravity_work, W, 1e-6 * W);
  // Without that credit the potential's growth (~m g y0 = 3e3) would be an energy gain; with
  // it only the integrator's error is left.
  EXPECT_LT(std::abs(e.residual), 1e-6 * e.moved);
}

TEST(GravityRamp, CheckpointMidRampResumesBitForBit) {
  // A Cundall-Strack column on a floor disk under a ramp of 0.5 T: saved at 0.2 T and run on
  // to 0.8 T, it must equal the uninterrupted run bit for bit (state and the ramp's work).
  SimulationConfig c;
  c.integrator.scheme = Scheme::velocity_verlet;
  c.integrator.dt = 2e-4;
  c.effects.friction = FrictionModel::cundall_strack;
  c.effects.rotation = true;
  c.contact.gamma = 50.0;
  c.contact.gamma_s = 50.0;
  c.gravity_ramp = 0.5;
  Simulation a(c);
  a.add_wall_sphere({0.0, -1.0}, 1.0);
  for (int k = 0; k < 6; ++k) a.add_sphere_grain({0.05 * k, 1.0 + 2.0 * k}, {0, 0}, 1.0, 1.0);
  const auto err = a.prepare();
  ASSERT_FALSE(err.has_value()) << *err;
  ASSERT_TRUE(a.advance(1000).ok);
  const std::vector<std::uint8_t> blob = a.save();
  ASSERT_TRUE(a.advance(3000).ok);
  Simulation b = Simulation::load(blob);
  ASSERT_TRUE(b.advance(3000).ok);
  ASSERT_GT(a.contact_count(), 0u);
  for (std::size_t i = 0; i < a.sphere_count(); ++i) {
    EXPECT_EQ(a.x()[i], b.x()[i]);
    EXPECT_EQ(a.vy()[i], b.vy()[i]);
    EXPECT_EQ(a.omega()[i], b.omega()[i]);
  }
  EXPECT_EQ(a.energy().gravity_work, b.energy().gravity_work);
  EXPECT_GT(a.energy().gravity_work, 0.0);
  EXPECT_EQ(b.config().gravity_ramp, 0.5);
}

TEST(GravityRamp, BadRampIsRefused) {
  SimulationConfig c;
  c.gravity_ramp = -1.0;
  EXPECT_THROW(Simulation{c}, std::invalid_argument);
  c.gravity_ramp = std::numeric_limits<double>::infinity();
  EXPECT_THROW(Simulation{c}, std::invalid_argument);
  c.gravity_ramp = 1.0;
  c.integrator.scheme = Scheme::implicit_damping;
  EXPECT_THROW(Simulation{c}, std::invalid_argument);
}

INSTANTIATE_TEST_SUITE_P(Schemes, Gravity,
                         ::testing::Values(Scheme::velocity_verlet, Scheme::gear4, Scheme::gear6));

}  // namespace
