// Checkpoint round trip, determinism, dt validation, effects bookkeeping.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <random>

#include "granular/engine/simulation.hpp"
#include "granular/engine/stability_region.hpp"
#include "helpers.hpp"

using namespace granular::engine;
using namespace granular::engine::testing;

namespace {

// Everything on: composite and round grains, Cundall-Strack history (or another friction
// law), rotation, a rotating drum wall, gravity, and a grain removed and one inserted
// during the run.
Simulation busy_scene(Scheme scheme, double tolerance = 0.0, std::uint64_t reorder_interval = 0,
                      FrictionModel friction = FrictionModel::cundall_strack) {
  SimulationConfig c;
  c.integrator.scheme = scheme;
  c.integrator.tolerance = tolerance;
  c.reorder_interval = reorder_interval;
  c.effects.friction = friction;
  Simulation s = turning_ring_scene(c);
  for (int k = 0; k < 30; ++k) s.add_sphere_grain({-7.15 + 1.3 * (k % 12), 5.5 + 1.3 * (k / 12)}, {0.1, 0}, 0.55, 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  return s;
}

void events(Simulation& s, std::uint64_t from, std::uint64_t to) { run_with_events(s, from, to, {0.3, 10.5}); }

class Checkpoint : public ::testing::TestWithParam<Scheme> {};

// Haff-Werner takes the two-pairs-at-a-time kernel, Cundall-Strack the one-pair law: the
// restored run rebuilds its neighbour list at step k, so the energy books must not depend
// on which pairs that do not touch are listed.
TEST_P(Checkpoint, RunNEqualsRunKSaveLoadRunNMinusKBitForBit) {
  const std::uint64_t N = 600;
  for (FrictionModel fr : {FrictionModel::cundall_strack, FrictionModel::haff_werner})
    for (std::uint64_t k : {std::uint64_t{50}, std::uint64_t{120}, std::uint64_t{400}}) {
      Simulation a = busy_scene(GetParam(), 0.0, 0, fr);
      events(a, 0, N);
      Simulation b = busy_scene(GetParam(), 0.0, 0, fr);
      events(b, 0, k);
      const std::vector<std::uint8_t> blob = b.save();
      Simulation c = Simulation::load(blob);
      events(c, k, N);
      EXPECT_TRUE(same_state(a, c)) << friction_name(fr) << ", k = " << k;
      const EnergyLedger ea = a.energy(), ec = c.energy();
      EXPECT_EQ(std::memcmp(&ea, &ec, sizeof(EnergyLedger)), 0) << "energy books differ, " << friction_name(fr) << ", k = " << k;
      EXPECT_TRUE(a.save() == c.save()) << friction_name(fr) << ", k = " << k;
    }
}

INSTANTIATE_TEST_SUITE_P(Schemes, Checkpoint, ::testing::Values(Scheme::velocity_verlet, Scheme::gear6));

// A bed of disks pressed against a rotating drum wall from the first step: every step has
// wall contacts beside grain contacts. A restored run rebuilds its neighbour list at the
// load step, so it lists other pairs that do not touch; with the two-pairs-at-a-time
// kernel (Haff-Werner) the energy books must still come out bit for bit.
TEST(Checkpoint, WalledBedEnergyBooksDoNotDependOnWhenTheListWasBuilt) {
  auto bed = [] {
    SimulationConfig c;
    c.integrator.scheme = Scheme::velocity_verlet;
    c.effects.friction = FrictionModel::haff_werner;
    c.effects.rotation = true;
    c.effects.moving_walls = true;
    c.contact.gamma = 20.0;
    c.contact.gamma_s = 20.0;
    Simulation s(c);
    const double R = 10.0;
    add_ring(s, {0.0, 0.0}, R, 0.5, s.add_wall_motion({{0.0, 0.0}, -2.0}));
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> U(-1.0, 1.0);
    // Jittered sites and radii: a disordered bed, whose list holds a changing set of
    // pairs that do not touch.
    for (double y = -R + 0.5; y < 0.0; y += 0.95)
      for (double x = -R; x <= R; x += 0.95) {
        const Vec2 p{x + 0.04 * U(rng), y + 0.04 * U(rng)};
        const double r = 0.45 + 0.04 * U(rng);
        if (std::hypot(p.x, p.y) <= R - r + 0.01) s.add_sphere_grain(p, {U(rng), U(rng)}, r, 1.0);
      }
    EXPECT_FALSE(s.prepare().has_value());
    return s;
  };
  // Per-step books (mean overlap, step dissipation) are compared: a cumulative total
  // could hide a last-bit difference of one step.
  const std::uint64_t N = 500;
  Simulation a = bed();
  std::vector<double> mean_ovl, diss;
  for (std::uint64_t k = 0; k < N; ++k) {
    const double d0 = a.energy().dissipated;
    ASSERT_TRUE(a.advance(1).ok);
    mean_ovl.push_back(a.mean_overlap_fraction());
    diss.push_back(a.energy().dissipated - d0);
  }
  ASSERT_GT(a.neighbor_rebuilds(), 50u);  // lists are built at different steps in the two runs
  for (std::uint64_t k = 37; k < N; k += 61) {
    Simulation b = bed();
    ASSERT_TRUE(b.advance(k).ok);
    Simulation c = Simulation::load(b.save());
    int differ = 0;
    for (std::uint64_t q = k; q < N; ++q) {
      const double d0 = c.energy().dissipated;
      ASSERT_TRUE(c.advance(1).ok);
      differ += c.mean_overlap_fraction() != mean_ovl[q] || c.energy().dissipated - d0 != diss[q];
    }
    EXPECT_EQ(differ, 0) << "steps whose books differ after a restore at k = " << k;
    EXPECT_TRUE(same_state(a, c)) << "k = " << k;
    const EnergyLedger ea = a.energy(), ec = c.energy();
    EXPECT_EQ(std::memcmp(&ea, &ec, sizeof(EnergyLedger)), 0) << "energy books differ, k = " << k;
  }
}

// A tolerance-driven dt survives the checkpoint: the loaded run keeps its tolerance and
// re-derives nothing differently when the inserted grain re-checks the step.
TEST(Checkpoint, ToleranceRunContinuesBitForBit) {
  Simulation a = busy_scene(Scheme::gear6, 1e-3);
  EXPECT_EQ(a.dt_source(), "tolerance");
  events(a, 0, 300);
  Simulation b = busy_scene(Scheme::gear6, 1e-3);
  events(b, 0, 120);
  Simulation c = Simulation::load(b.save());
  EXPECT_EQ(c.config().integrator.tolerance, 1e-3);
  events(c, 120, 300);
  EXPECT_TRUE(same_state(a, c));
  EXPECT_EQ(a.dt(), c.dt());
}

// Renumbering at fixed steps: a restored run renumbers at the same steps as the run that
// wrote the checkpoint (k = 111 is a renumbering step itself, 150 is not).
TEST(Checkpoint, ReorderingRunContinuesBitForBit) {
  const std::uint64_t N = 400, every = 37;
  Simulation a = busy_scene(Scheme::velocity_verlet, 0.0, every);
  events(a, 0, N);
  EXPECT_GT(a.reorders(), 0u);  // the grains mixed: the order did change
  for (std::uint64_t k : {std::uint64_t{111}, std::uint64_t{150}}) {
    Simulation b = busy_scene(Scheme::velocity_verlet, 0.0, every);
    events(b, 0, k);
    Simulation c = Simulation::load(b.save());
    EXPECT_EQ(c.config().reorder_interval, every);
    events(c, k, N);
    EXPECT_TRUE(same_state(a, c)) << "k = " << k;
    EXPECT_TRUE(a.save() == c.save()) << "k = " << k;
  }
}

// Per grain id: centre of mass, velocity and spin summed over its spheres.
struct GrainSums {
  double x, y, vx, vy, spin, angle;
  std::uint32_t spheres;
};
std::map<std::int64_t, GrainSums> by_grain_id(const Simulation& s) {
  std::map<std::int64_t, GrainSums> out;
  const auto X = s.x(), Y = s.y(), VX = s.vx(), VY = s.vy(), W = s.omega(), TH = s.angle();
  for (const GrainInfo& g : s.grains()) {
    GrainSums q{0, 0, 0, 0, 0, 0, g.sphere_count};
    for (std::uint32_t i = g.first_sphere; i < g.first_sphere + g.sphere_count; ++i) {
      q.x += X[i], q.y += Y[i], q.vx += VX[i], q.vy += VY[i];
      if (!W.empty()) q.spin += W[i], q.angle += TH[i];
    }
    out[g.id] = q;
  }
  return out;
}

// Renumbering changes sphere indices and the order of grains(), nothing physical: after
// the same steps, every grain (by id) is where the run without renumbering has it, and the
// friction springs carried over (the elastic energy, springs included, agrees). Only the
// order of the force sums differs, so the runs agree to rounding: 1e-9 (grain sizes ~1,
// speeds ~1) is far above what 60 steps of this damped flow make of 1e-16 per-step
// differences (measured: 4e-14), and far below any physical change (a sphere's state
// left unpermuted moves its grain by far more).
TEST(Reorder, RenumbersGrainsWithoutChangingThePhysics) {
  // A dense bed of round grains with Cundall-Strack springs, and composite grains on top,
  // shaken: many contacts per sphere, so the order of the force sums matters.
  auto make = [](std::uint64_t reorder_interval) {
    SimulationConfig c = frictional(FrictionModel::cundall_strack);
    c.reorder_interval = reorder_interval;
    c.effects.springs = true;
    c.spring.gamma_sp = 50.0;
    Simulation s(c);
    add_box(s, -15.0, 15.0, 0.0, 60.0, 0.5);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> U(-0.5, 0.5);
    for (int k = 0; k < 600; ++k)
      s.add_sphere_grain({-14.5 + 0.98 * (k % 30), 0.5 + 0.9 * (k / 30)}, {U(rng), U(rng)}, 0.5 + 0.02 * U(rng), 1.0);
    // Sides L from 2.0 to 3.1: a grain given another's L after renumbering changes shape.
    for (int k = 0; k < 12; ++k) {
      const double L = 2.0 + 0.1 * k;
      s.add_composite_grain({-12.5 + 5.0 * (k % 6), 21.0 + 5.0 * (k / 6)}, {0, 0}, L, L / 4, 0.3 * k, 1.0);
    }
    EXPECT_FALSE(s.prepare().has_value());
    return s;
  };
  Simulation plain = make(0), sorted = make(100);
  ASSERT_TRUE(plain.advance(160).ok);
  ASSERT_TRUE(sorted.advance(160).ok);
  EXPECT_EQ(sorted.reorders(), 1u);  // at step 100
  EXPECT_GT(sorted.contact_count(), 900u);
  bool moved = false;  // some grain changed place in grains()
  for (std::size_t q = 0; q < plain.grains().size(); ++q) moved = moved || plain.grains()[q].id != sorted.grains()[q].id;
  EXPECT_TRUE(moved);
  const auto a = by_grain_id(plain), b = by_grain_id(sorted);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [id, qa] : a) {
    ASSERT_TRUE(b.count(id)) << "grain " << id;
    const GrainSums& qb = b.at(id);
    EXPECT_EQ(qa.spheres, qb.spheres);
    EXPECT_NEAR(qa.x, qb.x, 1e-9) << id;
    EXPECT_NEAR(qa.y, qb.y, 1e-9) << id;
    EXPECT_NEAR(qa.vx, qb.vx, 1e-9) << id;
    EXPECT_NEAR(qa.vy, qb.vy, 1e-9) << id;
    EXPECT_NEAR(qa.spin, qb.spin, 1e-9) << id;
    EXPECT_NEAR(qa.angle, qb.angle, 1e-9) << id;
  }
  // grain_of() follows the renumbering.
  for (const GrainInfo& g : sorted.grains())
    for (std::uint32_t i = g.first_sphere; i < g.first_sphere + g.sphere_count; ++i) EXPECT_EQ(sorted.grain_of()[i], g.id);
  const EnergyLedger ea = plain.energy(), eb = sorted.energy();
  EXPECT_NEAR(ea.elastic_contact, eb.elastic_contact, 1e-9 * (1.0 + ea.elastic_contact));
  EXPECT_NEAR(ea.kinetic, eb.kinetic, 1e-9 * (1.0 + ea.kinetic));
  EXPECT_NEAR(ea.dissipated, eb.dissipated, 1e-9 * (1.0 + ea.dissipated));
}

TEST(Checkpoint, RejectsWrongMagicAndUnknownVersion) {
  Simulation s = busy_scene(Scheme::gear6);
  std::vector<std::uint8_t> blob = s.save();
  auto bad = blob;
  bad[0] ^= 0xff;
  EXPECT_THROW(Simulation::load(bad), std::runtime_error);
  bad = blob;
  bad[4] = 99;  // version field follows the 4-byte magic
  EXPECT_THROW(Simulation::load(bad), std::runtime_error);
  bad = blob;
  bad.resize(blob.size() / 2);
  EXPECT_THROW(Simulation::load(bad), std::runtime_error);
}

TEST(Determinism, SameResultOnOneAndTwoThreads) {
  // 4500 spheres: above the sizes where the predictor, pair kernel and corrector go
  // parallel. Pair forces are gathered per sphere in partner order, so the sums do not
  // depend on how the loop was split.
  Simulation a = big_packing(1), b = big_packing(2), c = big_packing(2);
  ASSERT_TRUE(a.advance(150).ok);
  ASSERT_TRUE(b.advance(150).ok);
  ASSERT_TRUE(c.advance(150).ok);
  EXPECT_GT(a.contact_count(), 3000u);  // a dense, interacting packing
  EXPECT_TRUE(same_state(b, c));
  EXPECT_TRUE(same_state(a, b));
  EXPECT_EQ(a.energy().dissipated, b.energy().dissipated);
  // Three threads split the grain blocks elsewhere, so other grains wait for the barrier.
  Simulation d = big_packing(3);
  ASSERT_TRUE(d.advance(150).ok);
  EXPECT_TRUE(same_state(a, d));
  EXPECT_EQ(a.energy().dissipated, d.energy().dissipated);
}

// Renumbering is serial and at fixed steps: it keeps the thread counts in step.
TEST(Determinism, RenumberedRunSameOnOneAndTwoThreads) {
  Simulation a = big_packing(1, 50), b = big_packing(2, 50);
  ASSERT_TRUE(a.advance(150).ok);
  ASSERT_TRUE(b.advance(150).ok);
  EXPECT_GT(a.reorders(), 0u);
  EXPECT_TRUE(same_state(a, b));
  EXPECT_EQ(a.energy().dissipated, b.energy().dissipated);
}

// Composite grains (springs, Gear 6) above the parallel threshold: a grain is gathered and
// corrected in the pair pass unless a row of an earlier thread lists one of its spheres.
TEST(Determinism, CompositeGrainsSameResultOnOneTwoAndThreeThreads) {
  auto make = [](int threads) {
    SimulationConfig c;
    c.threads = threads;
    c.effects.springs = true;
    c.contact.gamma = 50.0;
    c.spring.gamma_sp = 50.0;
    Simulation s(c);
    add_box(s, -60.0, 60.0, 0.0, 200.0, 0.5);
    for (int k = 0; k < 560; ++k)
      s.add_composite_grain({-56.0 + 3.05 * (k % 28), 1.6 + 3.05 * (k / 28)}, {0.0, -0.5}, 2.0, 0.5, 0.0, 1.0);
    EXPECT_FALSE(s.prepare().has_value());
    return s;
  };
  Simulation a = make(1), b = make(2), c = make(3);
  for (Simulation* s : {&a, &b, &c}) {
    const StepStatus st = s->advance(700);
    ASSERT_TRUE(st.ok) << st.reason;
  }
  EXPECT_GT(a.sphere_count(), 2000u);
  EXPECT_GT(a.contact_count(), 100u);  // the grains have landed on each other
  EXPECT_TRUE(same_state(a, b));
  EXPECT_TRUE(same_state(a, c));
  EXPECT_EQ(a.energy().dissipated, b.energy().dissipated);
  EXPECT_EQ(a.energy().dissipated, c.energy().dissipated);
}

TEST(TimeStep, ExplicitDtAboveTheLimitIsRefusedNamingTheLimit) {
  SimulationConfig c;
  c.integrator.dt = 1.0;
  Simulation s(c);
  s.add_sphere_grain({0, 0}, {0, 0}, 1.0, 1.0);
  const auto err = s.prepare();
  ASSERT_TRUE(err.has_value());
  EXPECT_NE(err->find("stability limit"), std::string::npos) << *err;
  EXPECT_NE(err->find("gear6"), std::string::npos) << *err;
  const StabilityInfo st = s.stability();
  EXPECT_FALSE(s.advance(1).ok);
  // Just below the limit is accepted.
  SimulationConfig ok = c;
  ok.integrator.dt = 0.99 * st.dt_limit;
  Simulation s2(ok);
  s2.add_sphere_grain({0, 0}, {0, 0}, 1.0, 1.0);
  EXPECT_FALSE(s2.prepare().has_value());
  EXPECT_DOUBLE_EQ(s2.dt(), 0.99 * st.dt_limit);
}

TEST(TimeStep, PaperDampingLimitsTheStepNotTheStiffness) {
  SimulationConfig c;  // defaults are the paper's values
  c.effects.friction = FrictionModel::haff_werner;
  c.effects.rotation = true;
  Simulation s(c);
  s.add_sphere_grain({0, 0}, {0, 0}, 1.0, 1.0);
  const StabilityInfo st = s.stability();
  const Scheme g6 = Scheme::gear6;
  const Corrector vel = Corrector::velocity_dependent;
  // Disks: tangential pair rate 3 gamma_s (1/m + r^2/I = 3/m), x2 for many-contact modes.
  EXPECT_DOUBLE_EQ(st.gamma_max, 2.0 * 3.0 * 3e4);
  // The enforced limit is the measured region at the run's rates ...
  EXPECT_DOUBLE_EQ(st.dt_limit, stable_dt(g6, vel, st.omega_max, st.gamma_max));
  // ... and the damping sets it: the pure damper alone gives it to within 1 % (the region's
  // boundary near the damper axis), the springs alone would allow over 10 times more.
  EXPECT_NEAR(st.dt_limit, stable_dt(g6, vel, 0.0, st.gamma_max), 0.01 * st.dt_limit);
  EXPECT_GT(stable_dt(g6, vel, st.omega_max, 0.0), 10.0 * st.dt_limit);
}

TEST(Effects, OnlyWhatTheSceneAsksForIsComputedAndListed) {
  SimulationConfig c;
  c.effects.gravity = false;
  Simulation s(c);
  s.add_sphere_grain({0, 0}, {0, 0}, 1.0, 1.0);
  EXPECT_EQ(s.active_effects(), (std::vector<std::string>{"spring_dashpot"}));
  EXPECT_TRUE(s.omega().empty());  // no rotation arrays without rotation
  Simulation b = busy_scene(Scheme::gear6);
  EXPECT_EQ(b.active_effects(), (std::vector<std::string>{"spring_dashpot", "gravity", "damped_spring",
                                                          "cundall_strack", "rotation", "moving_walls"}));
  EXPECT_EQ(b.omega().size(), b.sphere_count());
  for (const auto& name : b.active_effects()) {
    bool known = name == "rotation" || name == "moving_walls";
    for (const auto& law : force_law_registry()) known = known || law.name == name;
    EXPECT_TRUE(known) << name;
  }
  EXPECT_EQ(scheme_from_name("gear5"), Scheme::gear5);
  EXPECT_EQ(friction_from_name("haff_werner"), FrictionModel::haff_werner);
  EXPECT_FALSE(scheme_from_name("rk4").has_value());
}

}  // namespace
