// The folded prediction (step.cpp): inside advance() a step's pass also predicts the next
// step. It must give the bits of stepping one call at a time (which never folds), and a run
// that fails must stop at the corrected state of its last step.
#include <gtest/gtest.h>

#include "helpers.hpp"

namespace granular::engine::testing {
namespace {

// A turning drum of composite and round grains (checkpoint tests' scene), each scheme and law.
void expect_same_as_single_steps(SimulationConfig c) {
  Simulation a = turning_ring_scene(c), b = turning_ring_scene(c);
  for (Simulation* s : {&a, &b})
    for (int k = 0; k < 12; ++k) s->add_sphere_grain({-6.0 + 1.1 * k, 7.5}, {0.0, -1.0}, 0.5, 1.0);
  constexpr std::uint64_t kSteps = 8000;  // 1.3 T at dt = 1.6e-4: the grains have landed
  const StepStatus st = a.advance(kSteps);
  ASSERT_TRUE(st.ok) << st.reason;
  for (std::uint64_t k = 0; k < kSteps; ++k) ASSERT_TRUE(b.advance(1).ok);
  // Every step but the first, the last and those before the health checks (every 64 steps).
  EXPECT_EQ(a.folded_steps(), kSteps - 2 - (kSteps - 1) / 64);
  EXPECT_EQ(b.folded_steps(), 0u);
  EXPECT_GT(a.contact_count(), 5u);  // the grains have landed on the ring and each other
  EXPECT_TRUE(same_state(a, b));
  EXPECT_EQ(a.energy().dissipated, b.energy().dissipated);
  EXPECT_EQ(a.energy().wall_work, b.energy().wall_work);
}

TEST(FoldedPrediction, VerletHaffWernerSameBitsAsSingleSteps) {
  SimulationConfig c = frictional(FrictionModel::haff_werner);
  c.integrator.scheme = Scheme::velocity_verlet;
  expect_same_as_single_steps(c);
}

TEST(FoldedPrediction, Gear6CundallStrackSameBitsAsSingleSteps) {
  SimulationConfig c = frictional(FrictionModel::cundall_strack);
  c.integrator.scheme = Scheme::gear6;
  expect_same_as_single_steps(c);
}

// Above the sizes where the step runs on a team: the folded prediction of grains corrected
// after the barrier, on two and three threads.
TEST(FoldedPrediction, ThreadedBedSameBitsAsSingleSteps) {
  auto make = [](int threads) { return big_packing(threads, 0, FrictionModel::cundall_strack); };
  Simulation one = make(1);
  for (int k = 0; k < 120; ++k) ASSERT_TRUE(one.advance(1).ok);
  for (int threads : {2, 3}) {
    Simulation s = make(threads);
    ASSERT_TRUE(s.advance(120).ok);
    EXPECT_EQ(s.folded_steps(), 117u);  // not the first, the last, the one before step 64
    EXPECT_TRUE(same_state(one, s)) << threads << " threads";
    EXPECT_EQ(one.energy().dissipated, s.energy().dissipated);
  }
}

// Two disks closing at 20 L/T with an overlap limit of 0.05: the steps of the approach fold;
// the step that fails must not, or the state returned would be the next step's prediction.
TEST(FoldedPrediction, OverlapFailureStopsAtTheCorrectedState) {
  SimulationConfig c;
  c.effects.gravity = false;
  c.health.max_overlap_fraction = 0.05;
  c.contact.gamma = 20.0;
  c.integrator.dt = 1e-3;  // omega_n dt = 0.16 at Y = 1e4, m_eff = 0.39
  auto make = [&] {
    Simulation s(c);
    s.add_sphere_grain({-3.0, 0.0}, {10.0, 0.0}, 0.5, 1.0);
    s.add_sphere_grain({3.0, 0.0}, {-10.0, 0.0}, 0.5, 1.0);
    EXPECT_FALSE(s.prepare().has_value());
    return s;
  };
  Simulation a = make(), b = make();
  const StepStatus sa = a.advance(100000);
  ASSERT_FALSE(sa.ok);
  StepStatus sb;
  while (sb.ok) sb = b.advance(1);
  EXPECT_EQ(sa.reason, sb.reason);
  EXPECT_GT(a.folded_steps(), 10u);
  EXPECT_TRUE(same_state(a, b));
}

}  // namespace
}  // namespace granular::engine::testing
