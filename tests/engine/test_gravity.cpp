// Gravity: free fall, and the static overlaps of a resting column (physics.md, "Analytic
// checks": the overlaps follow from the weight above each contact).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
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

INSTANTIATE_TEST_SUITE_P(Schemes, Gravity,
                         ::testing::Values(Scheme::velocity_verlet, Scheme::gear4, Scheme::gear6));

}  // namespace
