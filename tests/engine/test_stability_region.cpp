// The enforced stable regions (stability_region.hpp): the table's rectangles lie in the region
// and a little more does not; every scheme at 0.95 of its enforced limit keeps its energy.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "granular/engine/integrator.hpp"
#include "granular/engine/stability_region.hpp"

using namespace granular::engine;

namespace {

using Variant = SchemeVariant;
const auto kVariants = scheme_variants();

bool inside(const Variant& v, double a, double b) {
  return spectral_radius(v.scheme, v.corrector, a, b) <= 1.0 + region_policy(v.scheme, v.corrector).rho_tolerance;
}

// Samples of the rectangle [0, a] x [0, b]: its top and right edges (denser near b = 0,
// where Gear 5/6 leave the region first) and an interior grid. True when all are inside.
bool rectangle_inside(const Variant& v, double a, double b, int edge_points) {
  for (int i = 0; i <= edge_points; ++i) {
    const double f = static_cast<double>(i) / edge_points;
    if (!inside(v, f * a, b) || !inside(v, a, f * f * b)) return false;
  }
  for (int i = 1; i < 8; ++i)
    for (int j = 1; j < 8; ++j)
      if (!inside(v, a * i / 8.0, b * j / 8.0)) return false;
  return true;
}

TEST(TestEquation, StepsBitForBitAsIntegrateOscillator) {
  // The matrix is built from TestEquation::step: it must be the engine's kernels' step.
  for (const auto& v : kVariants) {
    const double w = 3.0, g = 1.7, dt = 0.05;
    const TestEquation eq(v.scheme, v.corrector, w, g, dt);
    auto s = eq.start(0.4, -1.3);
    for (int n = 0; n < 1000; ++n) eq.step(s);
    const OscillatorState o = integrate_oscillator(v.scheme, v.corrector, w, g, dt, 1000, 0.4, -1.3);
    EXPECT_EQ(s[0], o.x) << v.name;
    EXPECT_EQ(s[1], o.v) << v.name;
  }
}

TEST(TestEquation, OneStepMatrixAppliedToAStateIsOneStep) {
  for (const auto& v : kVariants) {
    const double a = 0.21, b = 0.07;
    const TestEquation eq(v.scheme, v.corrector, a, b, 1.0);
    const std::vector<double> m = one_step_matrix(v.scheme, v.corrector, a, b);
    const std::size_t n = static_cast<std::size_t>(eq.size());
    ASSERT_EQ(m.size(), n * n);
    std::array<double, 6> s{0.3, -0.8, 0.05, -0.01, 0.002, 0.0004};
    for (std::size_t k = n; k < 6; ++k) s[k] = 0.0;
    std::array<double, 6> ms{};
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < n; ++j) ms[i] += m[j * n + i] * s[j];
    eq.step(s);
    // The step is linear: the two differ by round-off of a few terms of size <= 1.
    for (std::size_t i = 0; i < n; ++i) EXPECT_NEAR(ms[i], s[i], 1e-15) << v.name << " row " << i;
  }
}

TEST(StabilityRegion, UndampedAxisStrictSchemesStayAtOneGrowthSchemesAmplify) {
  for (const auto& v : kVariants) {
    const RegionPolicy p = region_policy(v.scheme, v.corrector);
    const double axis = region_table(v.scheme, v.corrector).omega_dt_axis;
    if (p.strictly_stable) {
      for (int i = 1; i <= 400; ++i) {
        const double a = axis * i / 400.0;
        const double r = spectral_radius(v.scheme, v.corrector, a, 0.0);
        ASSERT_LE(r, 1.0 + kRoundoffTolerance) << v.name << " at omega dt " << a;
        // Velocity Verlet (and Gear 3, the same algebra) conserve the amplitude exactly:
        // rho is 1 to within the tolerance, not below it.
        if (v.scheme == Scheme::velocity_verlet || v.scheme == Scheme::gear3) {
          EXPECT_GE(r, 1.0 - kRoundoffTolerance) << v.name << " at omega dt " << a;
        }
      }
    } else {
      // Amplifying: far above round-off at 0.1-0.2, with the power of omega dt the truncation
      // error gives (rho - 1 ~ (omega dt)^6 for Gear 5, ^8 for Gear 6 with c0 = 3/20).
      const double r1 = spectral_radius(v.scheme, v.corrector, 0.1, 0.0) - 1.0;
      const double r2 = spectral_radius(v.scheme, v.corrector, 0.2, 0.0) - 1.0;
      EXPECT_GT(r1, 100 * kRoundoffTolerance) << v.name;
      const double power = std::log2(r2 / r1);
      EXPECT_NEAR(power, v.scheme == Scheme::gear5 ? 6.0 : 8.0, 0.15) << v.name;
      // The enforced axis limit is where the growth per step reaches the stated bound.
      EXPECT_LE(spectral_radius(v.scheme, v.corrector, axis, 0.0) - 1.0, kStatedGrowthPerStep) << v.name;
      EXPECT_GT(spectral_radius(v.scheme, v.corrector, 1.02 * axis, 0.0) - 1.0, kStatedGrowthPerStep) << v.name;
    }
  }
}

TEST(StabilityRegion, TableRectanglesAreInsideAndTwoPercentMoreIsNot) {
  for (const auto& v : kVariants) {
    const RegionTable& t = region_table(v.scheme, v.corrector);
    for (int k = 0; k < RegionTable::kRays; k += 8) {
      const double a = t.omega_dt[static_cast<std::size_t>(k)], b = region_ray(k) * a;
      EXPECT_TRUE(rectangle_inside(v, a, b, 60)) << v.name << " ray " << k;
      // 2 % more on both sides: the table's grid and rounding lose < 0.1 % on its rays
      // (`granulard bench stability`), so the enlarged rectangle must reach outside.
      EXPECT_FALSE(rectangle_inside(v, 1.02 * a, 1.02 * b, 200)) << v.name << " ray " << k;
    }
    EXPECT_TRUE(rectangle_inside(v, t.omega_dt_axis, 0.0, 200)) << v.name;
    EXPECT_FALSE(inside(v, 1.02 * t.omega_dt_axis, 0.0)) << v.name;
    // implicit_damping's pure damper never leaves (its axis is +infinity): inside at 1e6.
    if (v.scheme != Scheme::implicit_damping) {
      EXPECT_TRUE(inside(v, 0.0, t.gamma_dt_axis)) << v.name;
      EXPECT_FALSE(inside(v, 0.0, 1.02 * t.gamma_dt_axis)) << v.name;
    } else {
      EXPECT_TRUE(inside(v, 0.0, 1e6)) << v.name;
    }
  }
}

TEST(StableDt, BetweenTheRaysTheInterpolatedLimitStaysInside) {
  // Random ratios gamma/omega, most between the table's rays: the interpolation must never
  // give a rectangle that leaves the region.
  std::mt19937_64 rng(14);
  std::uniform_real_distribution<double> log_q(-4.0, 5.0);
  for (const auto& v : kVariants)
    for (int i = 0; i < 60; ++i) {
      const double q = std::pow(10.0, log_q(rng)), omega = 40.0;
      const double dt = stable_dt(v.scheme, v.corrector, omega, q * omega);
      EXPECT_TRUE(rectangle_inside(v, omega * dt, q * omega * dt, 40)) << v.name << " q " << q;
    }
}

TEST(StableDt, ScalesWithTheRatesFallsWithEitherAndReadsTheAxes) {
  for (const auto& v : kVariants) {
    const RegionTable& t = region_table(v.scheme, v.corrector);
    EXPECT_EQ(stable_dt(v.scheme, v.corrector, 0.0, 0.0), std::numeric_limits<double>::infinity());
    EXPECT_DOUBLE_EQ(stable_dt(v.scheme, v.corrector, 50.0, 0.0), t.omega_dt_axis / 50.0);
    EXPECT_DOUBLE_EQ(stable_dt(v.scheme, v.corrector, 0.0, 50.0), t.gamma_dt_axis / 50.0);
    EXPECT_NEAR(stable_dt(v.scheme, v.corrector, 20.0, 60.0), 0.5 * stable_dt(v.scheme, v.corrector, 10.0, 30.0),
                1e-14);
    // More damping or more stiffness never allows a larger dt (the region's core is
    // down-closed and the interpolation keeps that).
    double prev = std::numeric_limits<double>::infinity();
    for (double g = 1e-5; g < 1e6; g *= 1.07) {
      const double dt = stable_dt(v.scheme, v.corrector, 1.0, g);
      EXPECT_LE(dt, prev * (1 + 1e-15)) << v.name << " gamma " << g;
      prev = dt;
    }
    prev = std::numeric_limits<double>::infinity();
    for (double w = 1e-5; w < 1e6; w *= 1.07) {
      const double dt = stable_dt(v.scheme, v.corrector, w, 1.0);
      EXPECT_LE(dt, prev * (1 + 1e-15)) << v.name << " omega " << w;
      prev = dt;
    }
  }
}

// Issue 14 item 3 on the test equation (the oscillator driver, unit mass): every scheme at
// 0.95 of its enforced limit for 1e6 steps at damping ratios 0, 0.1, 1, 10 and 70.
TEST(StabilityRegion, EverySchemeAtNinetyFivePercentOfItsLimitKeepsItsEnergyOver1e6Steps) {
  constexpr std::int64_t kSteps = 1000000;
  for (const auto& v : kVariants)
    for (double zeta : {0.0, 0.1, 1.0, 10.0, 70.0}) {
      const double omega = 1.0, gamma = 2.0 * zeta * omega;
      const double dt = 0.95 * stable_dt(v.scheme, v.corrector, omega, gamma);
      const TestEquation eq(v.scheme, v.corrector, omega, gamma, dt);
      // From rest at x = 1: the energy must never exceed 1.01 E0. (For a scheme with no
      // strictly stable region that bounds its growth over the 1e6 steps.)
      auto s = eq.start(1.0, 0.0);
      const double E0 = eq.energy(s);
      double E_max = E0;
      for (std::int64_t n = 0; n < kSteps; ++n) {
        eq.step(s);
        E_max = std::max(E_max, eq.energy(s));
      }
      EXPECT_LE(E_max, 1.01 * E0) << v.name << " zeta " << zeta << " omega dt " << omega * dt;
      // From x = 0 at speed 1 the discrete energy (v^2 + omega^2 x^2)/2 of velocity Verlet
      // and Gear 3/4 overshoots E0 within the first period near the limit (Verlet: by
      // 1/(1 - (omega dt/2)^2), 10x at omega dt = 1.9) without growing: that is accuracy
      // (docs/stability.md), so here the check is that the envelope does not grow: the
      // largest energy of the last 1e5 steps is at most 1.01 that of the first 1e5.
      s = eq.start(0.0, 1.0);
      double first = 0.0, last = 0.0;
      for (std::int64_t n = 0; n < kSteps; ++n) {
        eq.step(s);
        const double E = eq.energy(s);
        if (n < kSteps / 10) first = std::max(first, E);
        if (n >= kSteps - kSteps / 10) last = std::max(last, E);
      }
      EXPECT_LE(last, 1.01 * first) << v.name << " zeta " << zeta << " (velocity start)";
      if (!region_policy(v.scheme, v.corrector).strictly_stable) {
        EXPECT_LE(last, 1.01 * 0.5) << v.name << " zeta " << zeta << " growth from the velocity start";
      }
    }
}

}  // namespace
