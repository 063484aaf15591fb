// Each contact law alone, against values worked out by hand: the law objects' force, energy
// and dissipation, then the pair kernel's composition of a normal and a tangential law
// (evaluate_pair: the same code as the step) for force and torque, signs and caps.
#include <gtest/gtest.h>

#include <cmath>

#include "granular/engine/laws/pair.hpp"
#include "granular/engine/laws/registry.hpp"
#include "granular/engine/simulation.hpp"
#include "helpers.hpp"

using namespace granular::engine;
using granular::engine::testing::tangential_config;

namespace {

// Hand values are sums of a few terms of order 1e-3..1e4: 1e-12 relative is well above the
// rounding of those few operations (~1e-15) and far below any wrong term.
constexpr double kRel = 1e-12;
#define EXPECT_CLOSE(a, b) EXPECT_NEAR((a), (b), kRel * (1.0 + std::abs(b)))

TEST(LinearLaw, ForceEnergyAndDissipationByHand) {
  const law::NormalSpringDashpot nrm{1e4, 100.0, false};
  // xi = 0.1, approaching at v_n = -1, m_eff = 1: 1e4 * 0.1 + 100 * 1 * 1 = 1100.
  EXPECT_CLOSE(nrm.force(0.1, -1.0, 1.0), 1100.0);
  // Separating at v_n = +1: the dashpot pulls, 1000 - 100 = 900.
  EXPECT_CLOSE(nrm.force(0.1, 1.0, 1.0), 900.0);
  EXPECT_EQ(nrm.force(0.0, 0.0, 1.0), 0.0);
  EXPECT_CLOSE(nrm.energy(0.1), 0.5 * 1e4 * 0.01);
  // Dissipation (Y xi - F) v_n: 100 * 1 * v_n^2 = 100 either way.
  EXPECT_CLOSE(nrm.dissipation_rate(0.1, -1.0, 1100.0), 100.0);
  EXPECT_CLOSE(nrm.dissipation_rate(0.1, 1.0, 900.0), 100.0);
  const LawRates r = nrm.rates(3.0);
  EXPECT_EQ(r.k, 1e4);
  EXPECT_EQ(r.gamma, 100.0);
}

TEST(LinearLaw, ClipsOnlyANetAttraction) {
  const law::NormalSpringDashpot clip{1e4, 100.0, true};
  // xi = 0.001, separating at 1: 10 - 100 = -90 -> 0 with clipping.
  EXPECT_EQ(clip.force(0.001, 1.0, 1.0), 0.0);
  const law::NormalSpringDashpot no_clip{1e4, 100.0, false};
  EXPECT_CLOSE(no_clip.force(0.001, 1.0, 1.0), -90.0);
  EXPECT_CLOSE(clip.force(0.1, 1.0, 1.0), 900.0);  // repulsive: untouched
  // Clipped: the whole elastic force is dissipated, (10 - 0) * 1 = 10 >= 0.
  EXPECT_CLOSE(clip.dissipation_rate(0.001, 1.0, 0.0), 10.0);
}

TEST(HaffWerner, ViscousBelowTheCapCoulombAtItOpposingTheSlip) {
  const law::HaffWerner hw{200.0, 0.5};
  // gamma_s m_eff |v_t| = 200 * 1 * 1.5 = 300 < mu F_n = 550: viscous, against the slip.
  EXPECT_CLOSE(hw.force(-1.5, 1.0, 1100.0), 300.0);
  EXPECT_CLOSE(hw.force(1.5, 1.0, 1100.0), -300.0);
  // Above the cap: mu |F_n| = 0.5 * 400 = 200, also for a (clipped-off) negative F_n.
  EXPECT_CLOSE(hw.force(-1.5, 1.0, 400.0), 200.0);
  EXPECT_CLOSE(hw.force(-1.5, 1.0, -400.0), 200.0);
  // No static friction: nothing at v_t = 0.
  EXPECT_EQ(hw.force(0.0, 1.0, 1100.0), 0.0);
  EXPECT_CLOSE(law::HaffWerner::dissipation_rate(300.0, -1.5), 450.0);
  EXPECT_EQ(hw.rates().k, 0.0);
  EXPECT_EQ(hw.rates().gamma, 200.0);
}

TEST(CundallStrack, SpringGrowsWithTheSlipAndIsTruncatedAtTheCap) {
  const law::CundallStrack cs{1e3, 200.0, 0.5};
  const double dt = 1e-3;
  // Sticking: s = 0.01 - 1.5e-3 = 0.0085; F_t = -(1e3 * 0.0085 - 200 * 1.5) = 291.5 < 550.
  auto a = cs.update(0.01, -1.5, 1.0, 1100.0, dt);
  EXPECT_CLOSE(a.s, 0.0085);
  EXPECT_CLOSE(a.f_t, 291.5);
  // Work of the contact less the change of spring energy: -F_t v_t dt - k_t (s^2 - s0^2)/2.
  EXPECT_CLOSE(a.dissipated, 291.5 * 1.5 * dt - 0.5 * 1e3 * (0.0085 * 0.0085 - 0.01 * 0.01));
  // A loaded spring beyond the cap: k_t s = 998.5 > 550, truncated to s = 550/1e3; then
  // F_t = -(550 - 300) = -250, under the cap.
  auto b = cs.update(1.0, -1.5, 1.0, 1100.0, dt);
  EXPECT_CLOSE(b.s, 0.55);
  EXPECT_CLOSE(b.f_t, -250.0);
  // Spring and damping together beyond the cap: the total is capped at mu |F_n| = 100
  // (F_n = 200), the spring at 100 / 1e3.
  auto c = cs.update(0.0, -1.5, 1.0, 200.0, dt);
  EXPECT_CLOSE(c.s, -1.5e-3);
  EXPECT_CLOSE(c.f_t, 100.0);  // -(1e3 * -1.5e-3 - 300) = 301.5 -> 100
  auto d = cs.update(0.5, 0.0, 1.0, 200.0, dt);
  EXPECT_CLOSE(d.s, 0.1);
  EXPECT_CLOSE(d.f_t, -100.0);
  EXPECT_CLOSE(cs.energy(0.1), 0.5 * 1e3 * 0.01);
  EXPECT_EQ(cs.rates().k, 1e3);
}

// ---- the pair kernel's composition: evaluate_pair ----

// Sphere i at the origin moving at (1, 0.5) with spin 2, sphere j at (1.9, 0) at rest with
// spin -1; r = 1, m = 2 each (m_eff = 1). n = (-1, 0), t = (0, -1), xi = 0.1,
// v_n = v . n = -1 (approaching), v_t = v . t - (r_i w_i + r_j w_j) = -0.5 - 1 = -1.5.
const PairBody kI{{0.0, 0.0}, {1.0, 0.5}, 1.0, 2.0, 2.0};
const PairBody kJ{{1.9, 0.0}, {0.0, 0.0}, 1.0, 2.0, -1.0};

SimulationConfig pair_config(FrictionModel friction) {
  SimulationConfig c = tangential_config(friction);
  c.contact.Y = 1e4;
  c.contact.gamma = 100.0;
  return c;
}

TEST(PairKernel, NormalForceAlongNAndNoTorqueWithoutFriction) {
  const PairContact p = evaluate_pair(pair_config(FrictionModel::none), kI, kJ, 0.0, 1e-3);
  ASSERT_TRUE(p.touching);
  EXPECT_CLOSE(p.f_n, 1100.0);
  EXPECT_CLOSE(p.force_on_i.x, -1100.0);  // F_n n, n = (-1, 0): i is pushed away from j
  EXPECT_EQ(p.force_on_i.y, 0.0);
  // A real none: no tangential force, no torque, no spring, only the dashpot's dissipation.
  EXPECT_EQ(p.f_t, 0.0);
  EXPECT_EQ(p.torque_i, 0.0);
  EXPECT_EQ(p.torque_j, 0.0);
  EXPECT_EQ(p.spring, 0.0);
  EXPECT_CLOSE(p.dissipated, 100.0 * 1e-3);
}

TEST(PairKernel, HaffWernerForceAndTorqueByHand) {
  const PairContact p = evaluate_pair(pair_config(FrictionModel::haff_werner), kI, kJ, 0.0, 1e-3);
  ASSERT_TRUE(p.touching);
  EXPECT_CLOSE(p.f_t, 300.0);
  // F_n n + F_t t = (-1100, 0) + 300 (0, -1): the slip of i's contact point is along +y.
  EXPECT_CLOSE(p.force_on_i.x, -1100.0);
  EXPECT_CLOSE(p.force_on_i.y, -300.0);
  // Torque -r F_t on both spheres: both spins are driven to remove the slip.
  EXPECT_CLOSE(p.torque_i, -300.0);
  EXPECT_CLOSE(p.torque_j, -300.0);
  EXPECT_CLOSE(p.dissipated, (100.0 + 300.0 * 1.5) * 1e-3);
  // At the cap: gamma_s 1000 gives 1500 > mu F_n = 550.
  SimulationConfig c = pair_config(FrictionModel::haff_werner);
  c.contact.gamma_s = 1000.0;
  EXPECT_CLOSE(evaluate_pair(c, kI, kJ, 0.0, 1e-3).f_t, 550.0);
}

TEST(PairKernel, CundallStrackHistoryUpdateAndCapByHand) {
  const SimulationConfig c = pair_config(FrictionModel::cundall_strack);
  const PairContact p = evaluate_pair(c, kI, kJ, 0.01, 1e-3);
  EXPECT_CLOSE(p.spring, 0.0085);
  EXPECT_CLOSE(p.f_t, 291.5);
  EXPECT_CLOSE(p.force_on_i.y, -291.5);
  EXPECT_CLOSE(p.torque_i, -291.5);
  const PairContact q = evaluate_pair(c, kI, kJ, 1.0, 1e-3);  // spring truncated at the cap
  EXPECT_CLOSE(q.spring, 0.55);
  EXPECT_CLOSE(q.f_t, -250.0);
  EXPECT_CLOSE(q.torque_j, 250.0);
}

TEST(PairKernel, ZeroAtZeroOverlapAndApart) {
  for (FrictionModel fr : {FrictionModel::none, FrictionModel::haff_werner, FrictionModel::cundall_strack}) {
    PairBody j = kJ;
    j.x = {2.0, 0.0};  // exactly touching: xi = 0
    const PairContact p = evaluate_pair(pair_config(fr), kI, j, 0.0, 1e-3);
    EXPECT_FALSE(p.touching) << friction_name(fr);
    EXPECT_EQ(p.force_on_i.x, 0.0);
    EXPECT_EQ(p.force_on_i.y, 0.0);
    EXPECT_EQ(p.torque_i, 0.0);
    j.x = {2.5, 0.0};
    // A spring of a pair that opened is dropped; its energy k_t s^2/2 counts as dissipated.
    const PairContact q = evaluate_pair(pair_config(fr), kI, j, 0.01, 1e-3);
    EXPECT_FALSE(q.touching);
    EXPECT_EQ(q.spring, 0.0);
    EXPECT_EQ(q.dissipated, fr == FrictionModel::cundall_strack ? 0.5 * 1e3 * 0.01 * 0.01 : 0.0);
  }
}

// "none" is a real no-op in a run: an oblique collision with rotation on leaves every spin
// exactly zero, and the run lists no tangential law.
TEST(PairKernel, NoneLeavesSpinsExactlyZeroInARun) {
  SimulationConfig c = pair_config(FrictionModel::none);
  c.effects.gravity = false;
  Simulation s(c);
  s.add_sphere_grain({0.0, 0.0}, {1.0, 0.0}, 1.0, 1.0);
  s.add_sphere_grain({2.5, 0.8}, {-1.0, 0.0}, 1.0, 1.0);
  ASSERT_FALSE(s.prepare().has_value());
  double max_contacts = 0;
  for (int k = 0; k < 4000; ++k) {
    ASSERT_TRUE(s.advance(1).ok);
    max_contacts = std::max(max_contacts, static_cast<double>(s.contact_count()));
  }
  EXPECT_EQ(max_contacts, 1.0);  // they did collide
  EXPECT_EQ(s.omega()[0], 0.0);
  EXPECT_EQ(s.omega()[1], 0.0);
  EXPECT_EQ(s.active_effects(), (std::vector<std::string>{"spring_dashpot", "rotation"}));
}

TEST(Registry, ListsEachSlotsLawsAndRefusesUnknownOnes) {
  ASSERT_GE(normal_laws().size(), 1u);
  EXPECT_EQ(normal_laws()[0].name, "linear");
  EXPECT_EQ(normal_laws()[0].effect, "spring_dashpot");
  ASSERT_EQ(tangential_laws().size(), 3u);
  // FrictionModel values index the tangential slot.
  for (FrictionModel fr : {FrictionModel::none, FrictionModel::haff_werner, FrictionModel::cundall_strack})
    EXPECT_EQ(tangential_laws()[static_cast<std::size_t>(fr)].name, friction_name(fr));
  EXPECT_EQ(find_normal_law("linear"), &normal_laws()[0]);
  EXPECT_EQ(find_normal_law("rubber"), nullptr);
  SimulationConfig c;
  c.contact.normal_law = "rubber";
  EXPECT_THROW(Simulation{c}, std::invalid_argument);
  c.contact.normal_law = "linear";
  c.contact.normal_params["k_n"] = 1.0;  // the linear law has no own parameters
  EXPECT_THROW(Simulation{c}, std::invalid_argument);
}

}  // namespace
