// Composite grains, shape value, rolling disk.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "granular/engine/simulation.hpp"
#include "helpers.hpp"

using namespace granular::engine;

namespace {

TEST(ShapeValue, CheckValuesOfPhysicsMd) {
  // physics.md quotes four digits: tolerance half a unit of the last digit.
  EXPECT_NEAR(shape_value(4.0), 0.2164, 5e-5);
  EXPECT_NEAR(shape_value(8.0), 0.2489, 5e-5);
  EXPECT_NEAR(shape_value(12.0), 0.2109, 5e-5);
  EXPECT_NEAR(shape_value(24.0), 0.1113, 5e-5);
  const double x_m = 2.0 / (1.0 / std::numbers::sqrt2 - 0.5);
  EXPECT_NEAR(x_m, 9.657, 5e-4);
  EXPECT_NEAR(shape_value(x_m), 0.2554, 1e-4);  // physics.md truncates S_m = 0.25548
  for (double x = 2.0; x < 30.0; x += 0.25)  // x_m is the maximum
    EXPECT_LE(shape_value(x), shape_value(x_m) + 1e-15) << x;
}

TEST(CompositeGrain, BuiltAsPhysicsMdSays) {
  SimulationConfig c;
  c.effects.springs = true;
  Simulation s(c);
  const double L = 3.0, r = 0.75;
  s.add_composite_grain({1.0, 2.0}, {0.0, 0.0}, L, r, 0.3, 2.0);
  ASSERT_EQ(s.sphere_count(), 5u);
  const double rm = L / std::numbers::sqrt2 - r;
  EXPECT_DOUBLE_EQ(s.radius()[4], rm);
  for (int k = 0; k < 4; ++k) {
    EXPECT_DOUBLE_EQ(s.radius()[k], r);
    EXPECT_NEAR(s.mass()[k], 2.0 * std::numbers::pi * r * r, 1e-12);
    // Central sphere touches each corner at rest; edges have length L.
    EXPECT_NEAR(std::hypot(s.x()[k] - s.x()[4], s.y()[k] - s.y()[4]), r + rm, 1e-12);
    const int k2 = (k + 1) % 4;
    EXPECT_NEAR(std::hypot(s.x()[k] - s.x()[k2], s.y()[k] - s.y()[k2]), L, 1e-12);
  }
  EXPECT_THROW(s.add_composite_grain({0, 0}, {0, 0}, 1.0, 0.8, 0.0, 1.0), std::invalid_argument);
}

TEST(CompositeGrain, KeepsItsSquareShapeUnderALoadOfManyGrains) {
  SimulationConfig c;
  c.effects.springs = true;
  c.contact.Y = 1e5;
  c.contact.gamma = 200.0;
  c.spring.alpha = 1e5;
  c.spring.gamma_sp = 200.0;
  Simulation s(c);
  const double L = 3.0, r = 0.75, rho = 1.0;
  const int n_load = 15;
  const double half = 0.5 * (L + 2 * r) + 0.05;
  for (double y = 0.5; y < (n_load + 2) * 4.6; y += 1.0) {
    s.add_wall_sphere({-half - 0.5, y}, 0.5);
    s.add_wall_sphere({half + 0.5, y}, 0.5);
  }
  for (double x = -half - 0.5; x <= half + 0.5; x += 1.0) s.add_wall_sphere({x, -0.5}, 0.5);
  for (int k = 0; k <= n_load; ++k) s.add_composite_grain({0.0, 2.3 + 4.55 * k}, {0.0, 0.0}, L, r, 0.0, rho);
  ASSERT_FALSE(s.prepare().has_value());
  const auto st = s.advance(static_cast<std::uint64_t>(1.5 / s.dt()));
  ASSERT_TRUE(st.ok) << st.reason;
  // The bottom grain (spheres 0..4). Static estimate of the edge strain: the weight of the
  // grains above, W = n m_grain g, shared by the two vertical edges: W / (2 alpha L).
  const double m_grain = rho * std::numbers::pi * (4 * r * r + std::pow(L / std::numbers::sqrt2 - r, 2));
  const double strain_est = n_load * m_grain * 9.81 / (2 * c.spring.alpha * L);
  double max_strain = 0.0, max_angle = 0.0;
  // Sample the last 1.5 s: the column still bounces slowly on its contacts (its lowest
  // mode is barely damped, since damping acts on relative velocities only), so the load
  // swings around the static weight.
  for (int q = 0; q < 100; ++q) {
    ASSERT_TRUE(s.advance(static_cast<std::uint64_t>(0.015 / s.dt())).ok);
    for (int k = 0; k < 4; ++k) {
      const int a = k, b = (k + 1) % 4, p = (k + 3) % 4;
      const double ex = s.x()[b] - s.x()[a], ey = s.y()[b] - s.y()[a];
      const double fx = s.x()[p] - s.x()[a], fy = s.y()[p] - s.y()[a];
      max_strain = std::max(max_strain, std::abs(std::hypot(ex, ey) - L) / L);
      const double cosang = (ex * fx + ey * fy) / (std::hypot(ex, ey) * std::hypot(fx, fy));
      max_angle = std::max(max_angle, std::abs(std::acos(cosang) - std::numbers::pi / 2));
    }
  }
  // Tolerances: edges within 3x the static estimate (the bounce adds up to ~2x the static
  // load; the centre springs and contacts carry part of it); corners square within 1 degree.
  EXPECT_GT(strain_est, 1e-3);  // the load is real
  EXPECT_LT(max_strain, 3.0 * strain_est) << "estimate " << strain_est;
  EXPECT_LT(max_angle, std::numbers::pi / 180.0);
}

class RollingDisk : public ::testing::TestWithParam<FrictionModel> {};

TEST_P(RollingDisk, SlidingDiskEndsRollingAtTwoThirdsOfItsSpeed) {
  SimulationConfig c;
  c.effects.friction = GetParam();
  c.effects.rotation = true;
  c.contact.Y = 1e5;
  c.contact.gamma = 50.0;
  c.contact.gamma_s = 50.0;
  c.contact.k_t = 2.0 / 7.0 * 1e5;
  c.contact.mu = 0.5;
  Simulation s(c);
  // Floor: one wall sphere of radius 1e6 (flat to 1e-6 over the run's path).
  const double R_floor = 1e6, u0 = 1.0;
  s.add_wall_sphere({0.0, -R_floor}, R_floor);
  const double m = std::numbers::pi;
  s.add_sphere_grain({0.0, 1.0 - m * 9.81 / c.contact.Y}, {u0, 0.0}, 1.0, 1.0);
  ASSERT_FALSE(s.prepare().has_value());
  const auto st = s.advance(static_cast<std::uint64_t>(1.0 / s.dt()));
  ASSERT_TRUE(st.ok) << st.reason;
  // Angular momentum about the contact point is conserved: m u0 r = m u r + (m r^2/2) w,
  // and rolling means w r = -u, so u = 2 u0 / 3 (a 2D disk, not 5/7 of a 3D sphere).
  // Tolerance 2e-3: the start-up bounce into the static overlap and the floor's curvature.
  EXPECT_NEAR(s.vx()[0], 2.0 / 3.0 * u0, 2e-3);
  EXPECT_NEAR(s.omega()[0] * 1.0, -s.vx()[0], 2e-3);
}

INSTANTIATE_TEST_SUITE_P(BothFrictionModels, RollingDisk,
                         ::testing::Values(FrictionModel::haff_werner, FrictionModel::cundall_strack));

}  // namespace
