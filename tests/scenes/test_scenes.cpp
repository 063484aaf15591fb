// Scene builders and tiny drum and heap runs through the engine.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "granular/scenes/analysis.hpp"
#include "drum/drum.hpp"
#include "granular/scenes/scenario.hpp"
#include "helpers.hpp"
#include "heap/heap.hpp"

using namespace granular::scenes;
using granular::scenes::testing::must_build;

namespace {

// The tiny runs' grains: `count` of size 2 +- 0.4 (on [1.5, 2.5]).
void tiny_grains(ScenarioParams& p, int count) {
  p.grains.count = count;
  p.grains.size_mean = 2.0;
  p.grains.size_sd = 0.4;
  p.grains.size_min = 1.5;
  p.grains.size_max = 2.5;
}

ScenarioParams tiny_drum(std::uint64_t seed = 1) {
  ScenarioParams p = *preset("drum", "quick");
  p.seed = seed;
  drum_spec(p).diameter = 40.0;
  tiny_grains(p, 25);
  drum_spec(p).omega = 0.05;
  drum_spec(p).settle_max_time = 1.0;
  p.duration.sim_time = 0.5;
  p.duration.revolutions = 0.0;
  p.sampling.interval = 0.1;
  return p;
}

ScenarioParams tiny_heap(std::uint64_t seed = 1) {
  ScenarioParams p = *preset("heap", "quick");
  p.seed = seed;
  tiny_grains(p, 6);
  heap_spec(p).platform_length = 20.0;
  heap_spec(p).drop_height = 0.5;
  heap_spec(p).v_max = 1.0;
  heap_spec(p).max_wait = 1.5;
  p.sampling.interval = 0.1;
  return p;
}

/// Largest overlap between spheres of different bodies (walls are one body), as a
/// fraction of the smaller radius; 0 when nothing touches.
double worst_overlap(const Frame& f) {
  double worst = 0;
  for (std::size_t i = 0; i < f.x.size(); ++i)
    for (std::size_t j = i + 1; j < f.x.size(); ++j) {
      if (f.grain[i] == f.grain[j]) continue;  // same grain, or wall-wall
      const double d = std::hypot(f.x[i] - f.x[j], f.y[i] - f.y[j]);
      const double xi = f.radius[i] + f.radius[j] - d;
      if (xi > 0) worst = std::max(worst, xi / std::min(f.radius[i], f.radius[j]));
    }
  return worst;
}

void run_to_end(ScenarioRun& r, std::uint64_t cap) {
  std::uint64_t n = 0;
  while (!r.finished() && n < cap) {
    const auto st = r.advance(2000);
    ASSERT_TRUE(st.ok) << st.reason;
    n += 2000;
  }
}

double value(const Summary& s, const std::string& k) {
  for (const auto& [name, v] : s)
    if (name == k) return v;
  return std::nan("");
}

}  // namespace

/// Overlap between spheres of grains with index >= first_new and any other body.
double worst_overlap_of_new(const Frame& f, std::int64_t first_new) {
  double worst = 0;
  for (std::size_t i = 0; i < f.x.size(); ++i) {
    if (f.grain[i] < first_new) continue;
    for (std::size_t j = 0; j < f.x.size(); ++j) {
      if (f.grain[i] == f.grain[j]) continue;
      const double d = std::hypot(f.x[i] - f.x[j], f.y[i] - f.y[j]);
      const double xi = f.radius[i] + f.radius[j] - d;
      if (xi > 0) worst = std::max(worst, xi / std::min(f.radius[i], f.radius[j]));
    }
  }
  return worst;
}

TEST(Build, DrumPoursEveryRowWithoutOverlap) {
  struct Dist {
    double mean, sd, lo, hi;
  };
  for (auto model : {GrainModel::composite, GrainModel::sphere})
    for (const Dist d : {Dist{3.0, 1.0, 1.0, 5.0}, Dist{1.0, 0.0, 1.0, 1.0}})
      for (std::uint64_t seed : {1u, 2u}) {
        if (model == GrainModel::sphere && seed > 1) continue;  // spheres are cheap to place; keep CI short
        ScenarioParams p = *preset("drum", "quick");
        use_model(p, model);
        p.seed = seed;
        p.grains.size_mean = d.mean, p.grains.size_sd = d.sd, p.grains.size_min = d.lo, p.grains.size_max = d.hi;
        drum_spec(p).diameter = 60.0;
        p.grains.count = 20;
        auto r = must_build(p);
        // Exactly zero: every grain is placed in its own box, boxes apart, the next row
        // above the highest point of the bed.
        std::size_t have = r.simulation().grains().size();
        ASSERT_GT(have, 0u);
        EXPECT_EQ(worst_overlap(r.frame()), 0.0) << "seed " << seed << " mean " << d.mean;
        for (int k = 0; k < 400000 && have < 20; ++k) {
          ASSERT_TRUE(r.advance(25).ok);
          const std::size_t now = r.simulation().grains().size();
          if (now != have) {
            // Grain ids are 0, 1, ... in insertion order.
            EXPECT_EQ(worst_overlap_of_new(r.frame(), static_cast<std::int64_t>(have)), 0.0)
                << "seed " << seed << " mean " << d.mean << " row at " << have;
            have = now;
          }
        }
        EXPECT_EQ(have, 20u);
        const Frame f = r.frame();
        for (std::size_t i = 0; i < f.x.size(); ++i) {
          const double rr = std::hypot(f.x[i], f.y[i]);
          if (f.grain[i] < 0) {
            EXPECT_NEAR(rr - f.radius[i], 30.0, 1e-9);  // wall spheres' inner points on D/2
          }
          EXPECT_GT(f.radius[i], 0.0);  // no size at or below zero
        }
      }
}

TEST(Build, DrumRingIsClosedAndSpheresHaveTheMeanGrainSize) {
  auto p = *preset("drum", "quick");
  auto r = must_build(p);
  const Frame f = r.frame();
  std::vector<double> wall_r, ang;
  for (std::size_t i = 0; i < f.x.size(); ++i)
    if (f.grain[i] < 0) wall_r.push_back(f.radius[i]), ang.push_back(std::atan2(f.y[i], f.x[i]));
  ASSERT_GT(wall_r.size(), 20u);
  // Mean wall radius = mean grain size L (the paper); sd/mean 0.3 gives a sample mean
  // within 4 standard errors.
  const auto m = mean_sd(wall_r);
  EXPECT_NEAR(m.mean, p.grains.size_mean, 4 * 0.3 * p.grains.size_mean / std::sqrt(double(wall_r.size())));
  // Neighbouring gaps are smaller than the smallest grain, so no grain can leave.
  std::sort(ang.begin(), ang.end());
  const double R = drum_spec(p).diameter / 2;
  for (std::size_t i = 0; i + 1 < ang.size(); ++i) EXPECT_LT((ang[i + 1] - ang[i]) * R, 2.0 * p.grains.size_mean * 1.6);
}

TEST(Build, TooManyGrainsNameTheCount) {
  auto p = tiny_drum();
  p.grains.count = 5000;
  auto b = ScenarioRun::build(p);
  ASSERT_TRUE(std::holds_alternative<BuildError>(b));
  EXPECT_EQ(std::get<BuildError>(b).pointer, "/grains/count");
  auto q = tiny_drum();
  q.grains.size_min = -1;
  auto c = ScenarioRun::build(q);
  ASSERT_TRUE(std::holds_alternative<BuildError>(c));
  EXPECT_EQ(std::get<BuildError>(c).pointer, "/grains/size_min");
}

TEST(Run, TinyDrumSettlesAndRotates) {
  for (auto model : {GrainModel::composite, GrainModel::sphere}) {
    auto p = tiny_drum();
    if (model == GrainModel::sphere) {
      use_model(p, GrainModel::sphere);
      p.grains.size_mean = 1.5, p.grains.size_sd = 0.3, p.grains.size_min = 1.0, p.grains.size_max = 2.0;
    }
    auto r = must_build(p);
    run_to_end(r, 2'000'000);
    ASSERT_TRUE(r.finished());
    const auto samples = r.drain_samples();
    std::size_t thetas = 0;
    for (const auto& s : samples)
      if (s.name == "theta") {
        ++thetas;
        EXPECT_TRUE(std::isfinite(s.value));
      }
    // 1.5 T sampled every 0.1 T (plus the sample at t = 0).
    EXPECT_GE(thetas, 15u);
    const auto events = r.drain_events();
    ASSERT_FALSE(events.empty());
    EXPECT_EQ(events.front().type, "rotation_started");
    // After settling under gravity the bed lies in the lower half of the drum: the centre
    // of mass is below -D/4 and the slope is small for such a short rotation.
    const Frame f = r.frame();
    double m = 0, y = 0;
    for (std::size_t i = 0; i < f.x.size(); ++i)
      if (f.grain[i] >= 0) m += f.radius[i] * f.radius[i], y += f.radius[i] * f.radius[i] * f.y[i];
    EXPECT_LT(y / m, -drum_spec(p).diameter / 4);
    const auto s = r.summary();
    EXPECT_EQ(value(s, "failed"), 0.0);
    EXPECT_LT(std::fabs(value(s, "theta_mean_deg")), 45.0);
    EXPECT_GT(value(s, "steps"), 0.0);
    // At rest each contact carries about one grain's weight m g ~ 60 (L = 2 composite,
    // rho = 1): overlap m g / Y ~ 0.006 L, about 0.012 of a corner radius; 0.05 leaves 4x.
    EXPECT_LT(value(s, "mean_overlap"), 0.05) << "max " << value(s, "max_overlap");
  }
}

TEST(Run, TinyHeapDropsEveryGrainAndCountsLosses) {
  auto p = tiny_heap();
  auto r = must_build(p);
  run_to_end(r, 5'000'000);
  ASSERT_TRUE(r.finished());
  const auto s = r.summary();
  EXPECT_EQ(value(s, "grains_dropped"), 6.0);
  // Every dropped grain is either on the platform or was removed and counted.
  EXPECT_EQ(value(s, "grains_on_platform") + value(s, "grains_removed"), 6.0);
  EXPECT_EQ(value(s, "failed"), 0.0);
  double lost = 0;
  for (const auto& e : r.drain_events())
    if (e.type == "avalanche") lost += e.fields.front().second;
  EXPECT_EQ(lost, value(s, "grains_removed"));
}

// A run of the literal damping reports its dashpot's two books (the drops load and unload
// contacts: both parts > 0); a run of the default law has neither field.
TEST(Run, LiteralDampingRunReportsWhatItsDashpotInjected) {
  auto p = tiny_heap();
  p.material.normal_law = "linear_literal_damping";
  auto r = must_build(p);
  run_to_end(r, 5'000'000);
  ASSERT_TRUE(r.finished());
  const auto s = r.summary();
  EXPECT_EQ(value(s, "failed"), 0.0);
  EXPECT_GT(value(s, "energy_literal_dissipated"), 0.0);
  EXPECT_GT(value(s, "energy_literal_injected"), 0.0);
  auto q = must_build(tiny_heap());
  run_to_end(q, 5'000'000);
  EXPECT_TRUE(std::isnan(value(q.summary(), "energy_literal_injected")));
}

// The window mean of Phi over the last fifth of the growth is a mean of recorded samples:
// inside their range, and equal to the last one when it is the only one.
TEST(Run, HeapPhiWindowMeanIsAMeanOfItsSamples) {
  auto p = tiny_heap(2);
  p.grains.count = 16;
  heap_spec(p).platform_length = 0.0;
  auto r = must_build(p);
  run_to_end(r, 20'000'000);
  ASSERT_TRUE(r.finished());
  const auto s = r.summary();
  std::vector<double> phis;
  for (const auto& smp : r.drain_samples())
    if (smp.name == "phi") phis.push_back(smp.value);
  ASSERT_FALSE(phis.empty());
  ASSERT_GE(value(s, "phi_mean_samples"), 1.0);
  EXPECT_GE(value(s, "phi_mean_deg"), *std::min_element(phis.begin(), phis.end()) - 1e-12);
  EXPECT_LE(value(s, "phi_mean_deg"), *std::max_element(phis.begin(), phis.end()) + 1e-12);
  if (value(s, "phi_mean_samples") == 1.0) {
    EXPECT_EQ(value(s, "phi_mean_deg"), value(s, "phi_deg"));
    EXPECT_EQ(value(s, "phi_mean_sd_deg"), 0.0);
  }
}

ScenarioParams tiny_spilling_heap(std::uint64_t seed) {
  // The shortest platform allowed (4 size_max): grains spill over the edges, so the
  // avalanche detector holds state across the checkpoint.
  ScenarioParams p = tiny_heap(seed);
  heap_spec(p).platform_length = 10.0;
  heap_spec(p).max_wait = 0.5;
  p.grains.count = 20;
  return p;
}

TEST(Run, CheckpointContinuationIsBitIdentical) {
  for (auto make : {tiny_drum, tiny_heap, tiny_spilling_heap}) {
    const auto p = make(3);
    auto a = must_build(p);
    auto b = must_build(p);
    // The drum crosses the settling/rotation switch and the heap several drops in between;
    // the spilling heap is cut just after its first loss, inside the open avalanche.
    const bool spilling = make == tiny_spilling_heap;
    std::uint64_t first = 4001;
    const std::uint64_t second = spilling ? 80000 : 9000;
    if (spilling) {
      // Step to just after the first loss (its step count follows the automatic dt).
      for (first = 0; value(b.summary(), "grains_removed") == 0.0 && first < 400000; first += 500)
        ASSERT_TRUE(b.advance(500).ok);
    } else {
      ASSERT_TRUE(b.advance(first).ok);
    }
    ASSERT_TRUE(a.advance(first + second).ok);
    if (spilling) {
      const auto sb = b.summary();
      EXPECT_GT(value(sb, "grains_removed"), 0.0);
      EXPECT_EQ(value(sb, "avalanches"), 0.0);  // lost, not yet closed: the detector is open
    }
    const auto blob = b.checkpoint();
    auto c = ScenarioRun::restore(p, blob);
    ASSERT_TRUE(c.advance(second).ok);
    const auto& sa = a.simulation();
    const auto& sc = c.simulation();
    ASSERT_EQ(sa.sphere_count(), sc.sphere_count());
    EXPECT_EQ(sa.step_count(), sc.step_count());
    EXPECT_EQ(std::memcmp(sa.x().data(), sc.x().data(), sa.x().size_bytes()), 0);
    EXPECT_EQ(std::memcmp(sa.vy().data(), sc.vy().data(), sa.vy().size_bytes()), 0);
    const auto xa = a.drain_samples(), xc = c.drain_samples();
    ASSERT_EQ(xa.size(), xc.size());
    for (std::size_t i = 0; i < xa.size(); ++i) {
      EXPECT_EQ(xa[i].name, xc[i].name);
      EXPECT_EQ(std::memcmp(&xa[i].value, &xc[i].value, sizeof(double)), 0) << xa[i].name << " at " << i;
    }
    EXPECT_EQ(a.progress().phase, c.progress().phase);
    const auto ea = a.drain_events(), ec = c.drain_events();
    ASSERT_EQ(ea.size(), ec.size());
    for (std::size_t i = 0; i < ea.size(); ++i) {
      EXPECT_EQ(ea[i].type, ec[i].type);
      EXPECT_EQ(std::memcmp(&ea[i].t, &ec[i].t, sizeof(double)), 0) << ea[i].type << " at " << i;
      ASSERT_EQ(ea[i].fields.size(), ec[i].fields.size());
      for (std::size_t k = 0; k < ea[i].fields.size(); ++k)
        EXPECT_EQ(std::memcmp(&ea[i].fields[k].second, &ec[i].fields[k].second, sizeof(double)), 0);
    }
    if (p.scenario == "heap") {
      const auto ua = a.summary(), uc = c.summary();
      EXPECT_EQ(value(ua, "grains_removed"), value(uc, "grains_removed"));
      EXPECT_EQ(value(ua, "avalanches"), value(uc, "avalanches"));
      if (spilling) {
        EXPECT_GT(value(ua, "avalanches"), 0.0);  // the open one closed after the restore
      }
    }
  }
}

// A resumed run runs on the threads its request grants now, not on those of the run that
// saved it (a daemon that grants fewer than before must not be exceeded).
TEST(Run, RestoredRunTakesTheThreadsOfItsParams) {
  auto p = tiny_drum();
  p.threads = 2;
  auto a = must_build(p);
  ASSERT_TRUE(a.advance(50).ok);
  EXPECT_EQ(a.simulation().config().threads, 2);
  p.threads = 1;
  auto b = ScenarioRun::restore(p, a.checkpoint());
  EXPECT_EQ(b.simulation().config().threads, 1);
}

/// Steps and mean sphere count (over the steps) of a run to its end.
struct Ran {
  double steps = 0, spheres = 0;
};
Ran run_counting(ScenarioRun& r, std::uint64_t cap) {
  Ran out;
  double sphere_steps = 0;
  while (!r.finished() && out.steps < static_cast<double>(cap)) {
    const auto before = r.simulation().step_count();
    const double n = static_cast<double>(r.simulation().sphere_count());
    const auto st = r.advance(500);
    EXPECT_TRUE(st.ok) << st.reason;
    if (!st.ok) break;
    const double done = static_cast<double>(r.simulation().step_count() - before);
    out.steps += done;
    sphere_steps += done * n;
  }
  out.spheres = out.steps > 0 ? sphere_steps / out.steps : 0.0;
  return out;
}

TEST(Estimate, GivesTimeStepAndSteps) {
  const auto p = tiny_drum();
  auto e = estimate(p);
  ASSERT_TRUE(std::holds_alternative<Estimate>(e));
  const auto& est = std::get<Estimate>(e);
  EXPECT_GT(est.dt, 0.0);
  EXPECT_LE(est.dt, est.dt_limit);
  // Pouring, then at most settle_max_time (1 T) of settling, then 0.5 T of rotation.
  EXPECT_GE(est.sim_time, 1.5);
  EXPECT_NEAR(static_cast<double>(est.steps), est.sim_time / est.dt, 1.0);
  EXPECT_LE(est.spheres, 25u * 5u);  // all grains once poured
  EXPECT_GT(est.spheres, 25u * 5u / 2);
  EXPECT_GT(est.wall_seconds, 0.0);
  // The real run's steps: settling may end before its cap (fewer), and its rows land on a
  // settled bed, lower than the estimate's unsettled stack, so it may pour a row or two more
  // (here 5 rows against 4: 8.4 T to the rotation against 6.5 T).
  auto r = must_build(p);
  const auto ran = run_counting(r, 2'000'000);
  ASSERT_TRUE(r.finished());
  const double ratio = static_cast<double>(est.steps) / ran.steps;
  EXPECT_GT(ratio, 0.75) << "rotation from " << value(r.summary(), "rotation_start") << " T, estimate " << est.sim_time << " T";
  EXPECT_LT(ratio, 1.5) << "rotation from " << value(r.summary(), "rotation_start") << " T, estimate " << est.sim_time << " T";
}

// implicit_damping on the paper's material at half its limit: the estimate's dt is half the
// engine's analytic limit, its steps a real run's within the same bounds as the default
// scheme's, and its rate is the built-in implicit one, scaled to half the limit (the start-up
// probe does not time implicit beds).
TEST(Estimate, ImplicitDampingStepsFollowARealRunOnThePapersMaterial) {
  auto p = tiny_drum();
  p.material = MaterialSpec{};
  p.integrator.scheme = granular::engine::Scheme::implicit_damping;
  p.integrator.safety = 0.5;
  const auto e = estimate(p);
  ASSERT_TRUE(std::holds_alternative<Estimate>(e)) << std::get<BuildError>(e).message;
  const auto& est = std::get<Estimate>(e);
  // Half the limit of the first row's lightest grain; the lightest grain of all (dt_limit)
  // may lower the limit, but a dt above it would have been re-derived.
  EXPECT_LE(est.dt, est.dt_limit);
  EXPECT_GE(est.dt, 0.5 * est.dt_limit * (1.0 - 1e-12));
  const CostModel& b = builtin_cost_model();
  // The built-in rate is at a quarter of the limit; at dt/limit f the CG iterations grow by
  // (f / 0.25)^(1/4) (the fit in docs/implicit.md), on the paper's damping itself.
  EXPECT_NEAR(est.sphere_step_seconds,
              b.composite_implicit.sphere_step_seconds * std::pow(est.dt / est.dt_limit / 0.25, 0.25),
              1e-12 * est.sphere_step_seconds);
  EXPECT_EQ(est.step_seconds, b.composite_implicit.step_seconds);
  auto r = must_build(p);
  // The estimate's dt follows the grains the seed draws: never above the built scene's, and
  // the run's own once every grain is in (it was size_min's, 3x too small, before).
  EXPECT_LE(est.dt, r.simulation().dt() * (1.0 + 1e-12));
  const auto ran = run_counting(r, 2'000'000);
  ASSERT_TRUE(r.finished());
  EXPECT_EQ(est.dt, r.simulation().dt());
  const double ratio = static_cast<double>(est.steps) / ran.steps;
  EXPECT_GT(ratio, 0.75) << "estimated " << est.steps << " steps, ran " << ran.steps;
  EXPECT_LT(ratio, 1.5) << "estimated " << est.steps << " steps, ran " << ran.steps;
  // The summary reports the solver's work: at least one CG iteration a step (every step has
  // grains in contact or falling under gravity), within the bound of 100 per solve, two solves a
  // step (both half kicks), up to 4 outer solves each.
  const auto sum = r.summary();
  EXPECT_GE(value(sum, "solver_cg_per_step"), 1.0);
  EXPECT_LE(value(sum, "solver_cg_max_per_step"), 2.0 * 4.0 * 100.0);
  EXPECT_GE(value(sum, "solver_cg_max_per_step"), value(sum, "solver_cg_per_step"));
  EXPECT_EQ(value(sum, "solver_unconverged_solves"), 0.0);
}

// The heap estimate follows the drop rule (max_wait per drop on a heap that keeps
// sliding) and what a short platform holds (the surplus spills off and is removed): the
// steps and the mean sphere count over the steps of a real run, within a factor of 2.
TEST(Estimate, HeapStepsAndSpheresFollowARealRun) {
  auto p = tiny_heap(3);
  p.grains.count = 40;  // a platform of 20 L holds about 10 of them
  const auto e = estimate(p);
  ASSERT_TRUE(std::holds_alternative<Estimate>(e)) << std::get<BuildError>(e).message;
  const auto& est = std::get<Estimate>(e);
  EXPECT_NEAR(static_cast<double>(est.steps), est.sim_time / est.dt, 1.0);
  auto r = must_build(p);
  const auto ran = run_counting(r, 20'000'000);
  ASSERT_TRUE(r.finished());
  EXPECT_EQ(value(r.summary(), "grains_dropped"), 40.0);
  const double steps_ratio = static_cast<double>(est.steps) / ran.steps;
  EXPECT_GT(steps_ratio, 0.5) << "estimated " << est.steps << " steps, ran " << ran.steps;
  EXPECT_LT(steps_ratio, 2.0) << "estimated " << est.steps << " steps, ran " << ran.steps;
  const double spheres_ratio = static_cast<double>(est.spheres) / ran.spheres;
  EXPECT_GT(spheres_ratio, 0.5) << "estimated " << est.spheres << " spheres, ran with " << ran.spheres;
  EXPECT_LT(spheres_ratio, 2.0) << "estimated " << est.spheres << " spheres, ran with " << ran.spheres;
  // Not the whole count on the platform: the mean stays below half the grains' spheres.
  EXPECT_LT(static_cast<double>(est.spheres), 0.5 * 40 * 5);
}

// A sweep reuses one probe: the cost model is taken over, the steps are the run's own.
TEST(Estimate, CostFromAnotherRunKeepsItsCostModel) {
  auto p = tiny_drum();
  const auto first = std::get<Estimate>(estimate(p));
  p.duration.sim_time *= 2;
  const auto second = std::get<Estimate>(estimate(p, &first));
  EXPECT_EQ(second.step_seconds, first.step_seconds);
  EXPECT_EQ(second.sphere_step_seconds, first.sphere_step_seconds);
  EXPECT_NEAR(second.sim_time - first.sim_time, 0.5, 0.05);  // ends fall on checks (0.02 T)
  // wall = steps * step_seconds + sphere-steps * sphere_step_seconds (spheres is rounded).
  const double steps = static_cast<double>(second.steps);
  EXPECT_NEAR(second.wall_seconds,
              steps * second.step_seconds + steps * static_cast<double>(second.spheres) * second.sphere_step_seconds,
              0.01 * second.wall_seconds);
}

// The same for implicit_damping, whose rate takes the run's own factors (dt / limit, damping,
// size, threads): a second estimate of the same run from the first's cost is the first, not
// those factors twice (reproduce's dry run read the paper preset's implicit drums 2x over).
TEST(Estimate, CostFromAnImplicitRunTakesItsFactorsOnce) {
  auto p = tiny_drum();
  p.integrator.scheme = granular::engine::Scheme::implicit_damping;
  p.integrator.safety = 0.75;
  const auto first = std::get<Estimate>(estimate(p));
  const auto second = std::get<Estimate>(estimate(p, &first));
  EXPECT_NE(first.sphere_step_seconds, first.model_sphere_step_seconds);  // the factors apply here
  EXPECT_EQ(second.sphere_step_seconds, first.sphere_step_seconds);
  EXPECT_EQ(second.wall_seconds, first.wall_seconds);
}

// A tolerance instead of a dt: the dt is the error model's choice for this scene's rates
// (not above the default), the dry-run estimate and the run summary both say so, and a
// tighter tolerance gives a smaller dt.
TEST(Estimate, ToleranceChoosesDtFromTheErrorModel) {
  auto p = tiny_drum();
  p.integrator.scheme = granular::engine::Scheme::gear6;
  const auto plain = std::get<Estimate>(estimate(p));
  EXPECT_EQ(plain.dt_source, "default");
  double previous_dt = plain.dt;
  for (double tol : {1e-2, 1e-3, 1e-4}) {
    p.integrator.tolerance = tol;
    const auto e = estimate(p);
    ASSERT_TRUE(std::holds_alternative<Estimate>(e)) << std::get<BuildError>(e).message;
    const auto& est = std::get<Estimate>(e);
    EXPECT_EQ(est.dt_source, "tolerance");
    EXPECT_EQ(est.tolerance, tol);
    EXPECT_LE(est.dt, plain.dt);
    EXPECT_LE(est.dt, previous_dt);
    // dt_for_tolerance aims at 0.8 x the tolerance unless the default dt already meets it.
    EXPECT_LE(est.predicted_error, tol);
    if (est.dt < plain.dt) {
      EXPECT_NEAR(est.predicted_error, 0.8 * tol, 1e-6 * tol);
    }
    previous_dt = est.dt;
  }
  EXPECT_LT(previous_dt, plain.dt) << "1e-4 must need a smaller dt than the default";
  auto r = must_build(p);
  r.advance(50);
  const auto s = r.summary();
  EXPECT_EQ(value(s, "dt_from_tolerance"), 1.0);
  EXPECT_EQ(value(s, "tolerance"), 1e-4);
  EXPECT_LE(value(s, "predicted_error"), 1e-4);
  EXPECT_NEAR(value(s, "dt_over_limit"), value(s, "dt") / value(s, "dt_limit"), 1e-15);
  EXPECT_LT(value(s, "dt_over_limit"), 1.0);
}
