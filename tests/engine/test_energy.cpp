// Energy books: conservation in an undamped frictionless gas, the balance with damping.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "granular/engine/simulation.hpp"
#include "helpers.hpp"

using namespace granular::engine;
using namespace granular::engine::testing;

namespace {

// 144 disks with random velocities in a ring of wall spheres (radius 20), no gravity.
void fill_gas(Simulation& s) {
  add_ring(s, {0, 0}, 20.0, 0.5);
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j) {
      const double x = -13.2 + 2.4 * i, y = -13.2 + 2.4 * j;
      s.add_sphere_grain({x, y}, {3.0 * U(rng), 3.0 * U(rng)}, 0.8 + 0.3 * std::abs(U(rng)), 1.0);
    }
}

Simulation gas(Scheme scheme, double gamma, double dt_factor) {
  SimulationConfig c;
  c.effects.gravity = false;
  c.contact.gamma = gamma;
  c.integrator.scheme = scheme;
  c.integrator.dt = default_dt(c) * dt_factor;
  Simulation s(c);
  fill_gas(s);
  EXPECT_FALSE(s.prepare().has_value());
  return s;
}

// Largest relative energy error over 2 time units of a dense undamped gas (~1e3 collisions).
double max_drift(Scheme scheme, double dt_factor) {
  Simulation s = gas(scheme, 0.0, dt_factor);
  const double E0 = mechanical(s.energy());
  double worst = 0.0;
  const auto chunk = static_cast<std::uint64_t>(0.02 / s.dt()) + 1;
  for (int k = 0; k < 100; ++k) {
    EXPECT_TRUE(s.advance(chunk).ok);
    worst = std::max(worst, std::abs(mechanical(s.energy()) - E0) / E0);
  }
  return worst;
}

class UndampedGas : public ::testing::TestWithParam<Scheme> {};

TEST_P(UndampedGas, EnergyConservedToIntegratorAccuracy) {
  const double d1 = max_drift(GetParam(), 1.0), d2 = max_drift(GetParam(), 0.25);
  // At the automatic dt the energy stays within 0.5% (measured ~1e-3); quartering dt must
  // shrink the error at least 3x (the force switches on between steps, so the collision
  // error is about first order for every scheme, and the worst sample is noisy).
  EXPECT_LT(d1, 5e-3) << scheme_name(GetParam());
  EXPECT_LT(d2, d1 / 3.0) << scheme_name(GetParam()) << " " << d1 << " " << d2;
  RecordProperty("drift", std::to_string(d1) + " " + std::to_string(d2));
}

INSTANTIATE_TEST_SUITE_P(AllSchemes, UndampedGas,
                         ::testing::Values(Scheme::velocity_verlet, Scheme::gear4, Scheme::gear5, Scheme::gear6));

TEST(EnergyBooks, DampedGasBalancesDissipation) {
  // With damping the books must close: E_now + dissipated = E_start, to the accuracy of
  // the dissipation estimate (power at the predicted velocity, summed per step): 2% at the
  // automatic dt, shrinking with dt.
  for (double f : {1.0, 0.25}) {
    Simulation s = gas(Scheme::gear6, 30.0, f);
    const auto st = s.advance(static_cast<std::uint64_t>(2.0 / s.dt()));
    ASSERT_TRUE(st.ok) << st.reason;
    const EnergyLedger e = s.energy();
    EXPECT_GT(e.dissipated, 0.5 * e.moved * 0.5);  // most of the energy went
    EXPECT_LT(std::abs(e.residual), (f == 1.0 ? 2e-2 : 5e-3) * e.moved) << "dt factor " << f;
  }
}

}  // namespace

namespace {

// A grain that appears in contact, or leaves while in contact, brings or takes the elastic
// energy of those contacts (and of its friction springs): the residual must not jump.
// Static scene (no gravity, zero velocities) so nothing else changes between the books.
TEST(EnergyBooks, InsertionAndRemovalInContactKeepTheResidual) {
  for (FrictionModel fm : {FrictionModel::none, FrictionModel::cundall_strack}) {
    SimulationConfig c;
    c.effects.gravity = false;
    c.effects.springs = true;
    c.effects.friction = fm;
    c.effects.rotation = fm != FrictionModel::none;
    Simulation s(c);
    s.add_wall_sphere({0.0, -1.0}, 1.0);
    const auto a = s.add_sphere_grain({0.0, 0.9}, {0.0, 0.0}, 1.0, 1.0);  // overlap 0.1 with the wall
    ASSERT_FALSE(s.prepare().has_value());
    ASSERT_TRUE(s.advance(1).ok);
    const double r0 = s.energy().residual;
    // One sphere overlapping `a` by 0.05, one composite grain whose corner overlaps `a`.
    s.add_sphere_grain({1.95, 0.9}, {0.0, 0.3}, 1.0, 1.0);  // sliding past a: loads the a-b spring
    s.add_composite_grain({-2.55, 0.9}, {0.0, 0.0}, 2.0, 0.5, 0.0, 1.0);
    const EnergyLedger after_insert = s.energy();
    ASSERT_GT(after_insert.elastic_contact, 0.0);
    // The books before any step: what was inserted is exactly what appeared.
    EXPECT_NEAR(after_insert.residual, r0, 1e-12 * after_insert.moved) << friction_name(fm);
    ASSERT_TRUE(s.advance(20).ok);  // contacts push apart a little
    const double r1 = s.energy().residual;
    s.remove_grain(a);  // in contact with the wall, b and the composite grain
    const EnergyLedger after_remove = s.energy();
    EXPECT_NEAR(after_remove.residual, r1, 1e-12 * after_remove.moved) << friction_name(fm);
  }
}

}  // namespace

// Issue 14's default-dt check: at the automatic dt an elastic gas keeps its energy within 1 %
// over 1e4 collisions, for every scheme and corrector. The energy error of a collision is of
// order dt/t_c with a sign set by the phase of the step grid at contact onset, so over many
// collisions it walks; the default safety (scheme_limits) was chosen from this walk (at the
// default dt, worst over 6 seeds 0.4 % for Verlet and Gear 3, 0.5 % for Gear 4) and this test
// guards it.
struct VariantCase {
  Scheme scheme;
  Corrector corrector;
};
class ElasticGas : public ::testing::TestWithParam<VariantCase> {};

TEST_P(ElasticGas, DefaultDtKeepsEnergyWithinOnePercentOverTenThousandCollisions) {
  SimulationConfig c;
  c.effects.gravity = false;
  c.contact.gamma = 0.0;
  c.integrator.scheme = GetParam().scheme;
  c.integrator.corrector = GetParam().corrector;
  Simulation s(c);  // automatic dt
  fill_gas(s);
  ASSERT_FALSE(s.prepare().has_value());
  ASSERT_EQ(s.dt_source(), "default");
  const double E0 = mechanical(s.energy());
  // Collisions counted as increases of the contact count between steps: a lower bound
  // (two contacts that start and end in the same step would not count).
  std::size_t contacts = s.contact_count();
  double collisions = 0.0, worst = 0.0;
  while (collisions < 1e4) {
    ASSERT_TRUE(s.advance(1).ok);
    const std::size_t now = s.contact_count();
    if (now > contacts) collisions += static_cast<double>(now - contacts);
    contacts = now;
    if (s.step_count() % 200 == 0) worst = std::max(worst, std::abs(mechanical(s.energy()) - E0) / E0);
    ASSERT_LT(s.step_count(), 2000000u) << "too few collisions";
  }
  worst = std::max(worst, std::abs(mechanical(s.energy()) - E0) / E0);
  EXPECT_LT(worst, 0.01) << scheme_name(GetParam().scheme) << " dt " << s.dt();
  RecordProperty("worst_relative_energy_error", std::to_string(worst));
}

INSTANTIATE_TEST_SUITE_P(
    AllVariants, ElasticGas,
    ::testing::Values(VariantCase{Scheme::velocity_verlet, Corrector::position_only},
                      VariantCase{Scheme::gear3, Corrector::position_only},
                      VariantCase{Scheme::gear4, Corrector::position_only},
                      VariantCase{Scheme::gear5, Corrector::position_only},
                      VariantCase{Scheme::gear5, Corrector::velocity_dependent},
                      VariantCase{Scheme::gear6, Corrector::position_only},
                      VariantCase{Scheme::gear6, Corrector::velocity_dependent}));
