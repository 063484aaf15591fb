// Hard cases: each stays finite and never gains energy without a source.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "granular/engine/simulation.hpp"
#include "helpers.hpp"

using namespace granular::engine;
using namespace granular::engine::testing;

namespace {

// Runs `T` time units in 50 chunks, checking finiteness and the energy bound after each:
// E_now <= E_start + wall work + inserted - removed, within 1% of the energy moved (the
// integrator's error on the books at the automatic dt; a real instability grows by orders
// of magnitude).
void run_checked(Simulation& s, double T) {
  const auto err = s.prepare();
  ASSERT_FALSE(err.has_value()) << *err;
  const double E0 = mechanical(s.energy());
  const auto chunk = static_cast<std::uint64_t>(T / s.dt() / 50.0) + 1;
  for (int k = 0; k < 50; ++k) {
    const StepStatus st = s.advance(chunk);
    ASSERT_TRUE(st.ok) << st.reason;
    ASSERT_TRUE(all_finite(s));
    const EnergyLedger e = s.energy();
    const double gain = mechanical(e) - (E0 + e.wall_work + e.inserted - e.removed);
    ASSERT_LE(gain, 1e-2 * e.moved) << "chunk " << k << " E " << mechanical(e) << " E0 " << E0;
  }
}

SimulationConfig paper() {  // physics.md's parameters, literally (rho = 1, g = 9.81)
  SimulationConfig c;
  c.contact.Y = 1e4;
  c.contact.gamma = 1.5e4;
  c.spring.alpha = 1e4;
  c.spring.gamma_sp = 3e4;
  c.contact.gamma_s = 3e4;
  c.contact.mu = 0.5;
  return c;
}

TEST(HardCases, PaperLiteralParametersCompositeGrains) {
  SimulationConfig c = paper();
  c.effects.springs = true;
  Simulation s(c);
  add_box(s, -20.0, 20.0, 0.0, 30.0, 0.5);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> Ld(3.0, 1.0);
  for (int k = 0; k < 12; ++k) {
    const double L = std::clamp(Ld(rng), 1.5, 4.5);  // truncated N(3, 1)
    s.add_composite_grain({-15.0 + 7.5 * (k % 5), 4.0 + 7.5 * (k / 5)}, {0.0, -2.0}, L, L / 4, 0.1 * k, 1.0);
  }
  // Overdamped: gamma/2 >> sqrt(Y/m_eff); the damping sets dt.
  EXPECT_GT(c.contact.gamma / 2, 10 * std::sqrt(c.contact.Y / s.mass()[0]));
  run_checked(s, 0.02);
}

TEST(HardCases, PaperLiteralParametersFrictionalSpheres) {
  SimulationConfig c = paper();
  c.effects.friction = FrictionModel::haff_werner;
  c.effects.rotation = true;
  Simulation s(c);
  add_box(s, -10.0, 10.0, 0.0, 20.0, 0.5);
  std::mt19937_64 rng(6);
  std::normal_distribution<double> Rd(1.0, 1.0);
  for (int k = 0; k < 24; ++k)
    s.add_sphere_grain({-8.0 + 3.2 * (k % 6), 1.6 + 3.2 * (k / 6)}, {0.5, -2.0}, std::clamp(Rd(rng), 0.3, 1.5), 1.0);
  run_checked(s, 0.02);
}

TEST(HardCases, HeadOnImpactAtTenTimesTypicalSpeed) {
  // Typical impact speed in the scenes: sqrt(2 g h) with h ~ 3 grain sizes, ~ 5 L/T.
  for (double gamma : {20.0, 1.5e4}) {
    SimulationConfig c;
    c.effects.gravity = false;
    c.contact.gamma = gamma;
    c.health.max_overlap_fraction = 1.0;  // the weakly damped impact overlaps ~0.6 r
    Simulation s(c);
    s.add_sphere_grain({-1.2, 0.0}, {25.0, 0.0}, 1.0, 1.0);
    s.add_sphere_grain({1.2, 0.0}, {-25.0, 0.0}, 1.0, 1.0);
    run_checked(s, 0.1);
    EXPECT_LT(s.vx()[0], 0.0);  // bounced (or stopped and pushed apart)
  }
  // With the default limit the same impact ends the run cleanly, naming the check.
  SimulationConfig c;
  c.effects.gravity = false;
  c.contact.gamma = 20.0;
  Simulation s(c);
  s.add_sphere_grain({-1.2, 0.0}, {25.0, 0.0}, 1.0, 1.0);
  s.add_sphere_grain({1.2, 0.0}, {-25.0, 0.0}, 1.0, 1.0);
  ASSERT_FALSE(s.prepare().has_value());
  const StepStatus st = s.advance(static_cast<std::uint64_t>(0.1 / s.dt()));
  EXPECT_FALSE(st.ok);
  EXPECT_NE(st.reason.find("overlap"), std::string::npos) << st.reason;
  EXPECT_TRUE(all_finite(s));
}

TEST(HardCases, TenToOneSizeRatio) {
  SimulationConfig c = frictional(FrictionModel::haff_werner);
  Simulation s(c);
  add_box(s, -15.0, 15.0, 0.0, 40.0, 0.5);
  for (int k = 0; k < 60; ++k) s.add_sphere_grain({-14.0 + 2.05 * (k % 14), 1.0 + 2.05 * (k / 14)}, {0, 0}, 1.0, 1.0);
  s.add_sphere_grain({0.0, 22.0}, {0.0, -3.0}, 10.0, 1.0);  // lands on the small ones
  run_checked(s, 1.0);
}

TEST(HardCases, InitialOverlapOfHalfARadius) {
  for (double gamma : {0.0, 20.0, 1.5e4}) {
    SimulationConfig c;
    c.effects.gravity = false;
    c.contact.gamma = gamma;
    c.health.max_overlap_fraction = 0.6;  // starts at exactly 0.5
    Simulation s(c);
    s.add_sphere_grain({-0.75, 0.0}, {0.0, 0.0}, 1.0, 1.0);
    s.add_sphere_grain({0.75, 0.0}, {0.0, 0.0}, 1.0, 1.0);
    run_checked(s, 0.2);
    EXPECT_GE(s.x()[1] - s.x()[0], 1.5);  // pushed apart
  }
}

TEST(HardCases, ColumnOfTwoHundredGrainsSettles) {
  SimulationConfig c = frictional(FrictionModel::haff_werner);
  Simulation s(c);
  add_box(s, -5.0, 5.0, 0.0, 60.0, 0.5);
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> U(0.4, 0.5);
  for (int k = 0; k < 200; ++k)  // jittered, so the packing is disordered and grains roll
    s.add_sphere_grain({-4.5 + 1.0 * (k % 10) + 0.5 * (U(rng) - 0.45), 0.5 + 1.1 * (k / 10)}, {0, 0}, U(rng), 1.0);
  run_checked(s, 4.0);
  // Settled: the kinetic energy is a tiny fraction of the potential energy released,
  // and the books close (a numerical limit cycle would show as a growing residual).
  const EnergyLedger e = s.energy();
  EXPECT_LT(e.kinetic + e.rotational, 1e-3 * e.dissipated);
  EXPECT_LT(std::abs(e.residual), 1e-2 * e.moved);
}

TEST(HardCases, DrumSpinningFastEnoughToCentrifuge) {
  SimulationConfig c = frictional(FrictionModel::haff_werner);
  c.effects.moving_walls = true;
  Simulation s(c);
  const double R = 15.0, Omega = 3.0;  // Omega^2 R = 135 >> g
  const int motion = s.add_wall_motion({{0.0, 0.0}, Omega});
  add_ring(s, {0.0, 0.0}, R, 0.5, motion);
  for (double x = -12.0; x <= 12.0; x += 1.5)
    for (double y = -12.0; y <= -3.0; y += 1.5)
      if (std::hypot(x, y) < 13.0) s.add_sphere_grain({x, y}, {0, 0}, 0.6, 1.0);
  ASSERT_GT(s.sphere_count(), 50u);
  run_checked(s, 8.0);  // the bed spins up in ~7 s (Haff-Werner friction slips)
  double mean_r = 0.0, mean_w = 0.0;
  for (std::size_t i = 0; i < s.sphere_count(); ++i) {
    const double rr = std::hypot(s.x()[i], s.y()[i]);
    mean_r += rr;
    mean_w += (s.x()[i] * s.vy()[i] - s.y()[i] * s.vx()[i]) / (rr * rr);
  }
  mean_r /= static_cast<double>(s.sphere_count());
  mean_w /= static_cast<double>(s.sphere_count());
  // Centrifuged: 80 grains form ~2 layers against the wall (mean radius > R - 2.5 d)
  // and co-rotate with the drum (within 10%).
  EXPECT_GT(mean_r, R - 2.5 * 1.2);
  EXPECT_NEAR(mean_w, Omega, 0.1 * Omega);
  EXPECT_GT(s.energy().wall_work, 0.0);
}

TEST(HardCases, GrainsAtTheBoundsOfATruncatedSizeDistribution) {
  // R ~ N(1, 1) truncated to [0.1, 3]: grains drawn at both bounds (size ratio 30).
  SimulationConfig c = frictional(FrictionModel::cundall_strack);
  Simulation s(c);
  add_box(s, -15.0, 15.0, 0.0, 40.0, 0.5);
  for (int k = 0; k < 8; ++k) s.add_sphere_grain({-12.0 + 3.3 * (k % 8), 3.0}, {0, 0}, 3.0 * 0.49, 1.0);
  for (int k = 0; k < 4; ++k) s.add_sphere_grain({-11.0 + 6.5 * k, 8.5}, {0, 0}, 3.0, 1.0);
  for (int k = 0; k < 60; ++k) s.add_sphere_grain({-14.0 + 0.45 * k, 13.0}, {0, 0}, 0.1, 1.0);
  run_checked(s, 0.5);
}

}  // namespace
