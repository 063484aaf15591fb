// Integrator kernels: coefficient table and order of convergence on an oscillator.
#include <gtest/gtest.h>

#include <cmath>

#include "granular/engine/integrator.hpp"

using namespace granular::engine;

namespace {

double exact_x(double w0, double gamma, double t) {  // x(0) = 1, v(0) = 0
  const double w = std::sqrt(w0 * w0 - gamma * gamma / 4);
  return std::exp(-gamma * t / 2) * (std::cos(w * t) + gamma / (2 * w) * std::sin(w * t));
}

struct Case {
  Scheme scheme;
  Corrector corrector;
  double gamma;
};

class GearOrder : public ::testing::TestWithParam<Case> {};

TEST_P(GearOrder, GlobalErrorFallsAtTheSchemesOrder) {
  const auto [scheme, corrector, gamma] = GetParam();
  const double T = 10.0;
  double err[3];
  const double dts[3] = {0.04, 0.02, 0.01};
  for (int k = 0; k < 3; ++k) {
    const auto steps = std::llround(T / dts[k]);
    const auto r = integrate_oscillator(scheme, corrector, 1.0, gamma, dts[k], steps, 1.0, 0.0);
    err[k] = std::abs(r.x - exact_x(1.0, gamma, T));
  }
  const double p1 = std::log2(err[0] / err[1]), p2 = std::log2(err[1] / err[2]);
  // dt range chosen above the round-off floor (errors >= 1e-12); the observed order may
  // exceed the nominal one (superconvergence on the undamped oscillator), never fall
  // short of it by more than 0.15.
  const double p = scheme_order(scheme);
  EXPECT_GT(p1, p - 0.15) << scheme_name(scheme) << " errors " << err[0] << " " << err[1];
  EXPECT_GT(p2, p - 0.15) << scheme_name(scheme) << " errors " << err[1] << " " << err[2];
  EXPECT_GT(err[2], 1e-14);  // still above round-off, so the orders above mean something
}

INSTANTIATE_TEST_SUITE_P(
    AllSchemes, GearOrder,
    ::testing::Values(Case{Scheme::velocity_verlet, Corrector::velocity_dependent, 0.0},
                      Case{Scheme::velocity_verlet, Corrector::velocity_dependent, 0.5},
                      Case{Scheme::gear3, Corrector::velocity_dependent, 0.0},
                      Case{Scheme::gear3, Corrector::velocity_dependent, 0.5},
                      Case{Scheme::gear4, Corrector::velocity_dependent, 0.0},
                      Case{Scheme::gear4, Corrector::velocity_dependent, 0.5},
                      Case{Scheme::gear5, Corrector::position_only, 0.0},
                      Case{Scheme::gear5, Corrector::velocity_dependent, 0.5},
                      Case{Scheme::gear5, Corrector::position_only, 0.5},
                      Case{Scheme::gear6, Corrector::position_only, 0.0},
                      Case{Scheme::gear6, Corrector::velocity_dependent, 0.5},
                      Case{Scheme::gear6, Corrector::position_only, 0.5}));

TEST(GearCoefficients, TableOfAllenTildesley) {
  // Table E.2 of Allen & Tildesley; starred c0 for velocity-dependent forces.
  const auto g6p = gear_coefficients(Scheme::gear6, Corrector::position_only);
  const auto g6v = gear_coefficients(Scheme::gear6, Corrector::velocity_dependent);
  EXPECT_DOUBLE_EQ(g6p.c[0], 3.0 / 20.0);
  EXPECT_DOUBLE_EQ(g6v.c[0], 3.0 / 16.0);
  EXPECT_DOUBLE_EQ(g6p.c[1], 251.0 / 360.0);
  EXPECT_DOUBLE_EQ(g6p.c[3], 11.0 / 18.0);
  EXPECT_DOUBLE_EQ(g6p.c[5], 1.0 / 60.0);
  EXPECT_DOUBLE_EQ(gear_coefficients(Scheme::gear5, Corrector::position_only).c[0], 19.0 / 120.0);
  EXPECT_DOUBLE_EQ(gear_coefficients(Scheme::gear5, Corrector::velocity_dependent).c[0], 19.0 / 90.0);
  EXPECT_DOUBLE_EQ(gear_coefficients(Scheme::gear4, Corrector::position_only).c[0], 1.0 / 6.0);
  EXPECT_DOUBLE_EQ(gear_coefficients(Scheme::gear3, Corrector::position_only).c[0], 0.0);
}

TEST(SchemeLimits, MeasuredLimitsAreStableJustBelowAndUnstableAbove) {
  // The table in scheme_limits() must describe the kernels: 2% below each limit the
  // oscillator/damper stays bounded for 2e4 steps, 5% above it blows up.
  for (Scheme s : {Scheme::velocity_verlet, Scheme::gear3, Scheme::gear4, Scheme::gear5, Scheme::gear6})
    for (Corrector c : {Corrector::position_only, Corrector::velocity_dependent}) {
      const SchemeLimits L = scheme_limits(s, c);
      auto osc = [&](double f) {
        return std::isfinite(integrate_oscillator(s, c, 1.0, 0.0, f * L.omega_dt, 20000, 1.0, 0.0, 1e3).x);
      };
      auto damp = [&](double f) {
        return std::isfinite(integrate_oscillator(s, c, 0.0, 1.0, f * L.gamma_dt, 20000, 1.0, -1.0, 1e3).x);
      };
      EXPECT_TRUE(osc(0.98)) << scheme_name(s);
      EXPECT_FALSE(osc(1.05)) << scheme_name(s);
      EXPECT_TRUE(damp(0.98)) << scheme_name(s);
      EXPECT_FALSE(damp(1.05)) << scheme_name(s);
      EXPECT_GT(L.default_safety, 0.0);
      EXPECT_LT(L.default_safety, 1.0);
    }
}

}  // namespace
