// The estimate from the parameters alone against the built scene: the same dt as the
// engine's prepare() on the built scene (every preset of every scene), and the drum's
// area bound on the grains, which refuses no request that fits.
#include <gtest/gtest.h>

#include <atomic>
#include <string>

#include "drum/drum.hpp"
#include "heap/heap.hpp"
#include "granular/scenes/scenario.hpp"
#include "helpers.hpp"

using namespace granular::scenes;
using granular::scenes::testing::must_build;

namespace {

Estimate must_estimate(const ScenarioParams& p) {
  auto e = estimate(p);
  if (auto* b = std::get_if<BuildError>(&e)) ADD_FAILURE() << b->pointer << ": " << b->message;
  return std::get<Estimate>(e);
}

// Equal grains (size_sd = 0): the built scene's lightest grain has the estimate's size, so
// dt, its limit, its source and the predicted error are prepare()'s to the bit; also with
// a tolerance and with an explicit dt. With the presets' size distributions the built
// scene's lightest grain is heavier than size_min, so its dt is at least the estimate's
// (the estimate never promises a larger dt than the run takes).
TEST(EstimateDt, MatchesTheBuiltSceneForEveryPresetOfEveryScene) {
  for (const auto& scene : scene_names())
    for (const auto& name : preset_names()) {
      SCOPED_TRACE(scene + " " + name);
      auto p = *preset(scene, name);
      {
        const auto est = must_estimate(p);
        auto run = must_build(p);
        const auto& sim = run.simulation();
        EXPECT_LE(est.dt, sim.dt());
        EXPECT_EQ(est.dt_source, std::string(sim.dt_source()));
        EXPECT_GE(est.memory_bytes, run.checkpoint().size());
        std::printf("%s %s: estimate dt %.6g, built dt %.6g (ratio %.4f)\n", scene.c_str(), name.c_str(), est.dt,
                    sim.dt(), est.dt / sim.dt());
      }
      p.grains.size_sd = 0.0;
      for (const double tol : {0.0, 1e-3}) {
        p.integrator.tolerance = tol;
        const auto est = must_estimate(p);
        auto run = must_build(p);
        const auto& sim = run.simulation();
        EXPECT_EQ(est.dt, sim.dt()) << "tolerance " << tol;
        EXPECT_EQ(est.dt_limit, sim.stability().dt_limit);
        EXPECT_EQ(est.dt_source, std::string(sim.dt_source()));
        EXPECT_EQ(est.predicted_error, sim.predicted_error());
      }
      p.integrator.tolerance = 0.0;
      p.integrator.dt = 0.5 * must_estimate(p).dt_limit;
      EXPECT_EQ(must_estimate(p).dt, must_build(p).simulation().dt());
    }
}

// The estimate's dt is the one the run ends with, to the bit: prepare()'s rule along the sizes
// the seed draws (Scene::drawn_sizes: the drum's first row, the heap's first grain, then each
// lighter grain whose own limit is below the dt), for the drum and the heap, with the quick
// preset's scheme and with implicit_damping on the paper's material (whose limit scales with
// the lightest sphere: the estimate from size_min was 3x below the run's, docs/implicit.md).
// At the build the run's dt is at least the estimate's (later rows may only lower it); the
// estimate's dt_limit is the run's once every grain is in.
TEST(EstimateDt, IsTheDtTheRunEndsWithAlongTheSeedsGrains) {
  for (const std::string scene : {"drum", "heap"})
    for (const bool implicit : {false, true})
      for (const std::uint64_t seed : {1u, 2u}) {
        SCOPED_TRACE(scene + (implicit ? " implicit_damping" : " quick") + " seed " + std::to_string(seed));
        auto p = *preset(scene, "quick");
        p.seed = seed;
        p.sampling.interval = 0.1;
        if (scene == "drum") {
          p.grains.count = 20;
          drum_spec(p).diameter = 50.0;
          drum_spec(p).settle_max_time = 1.0;
          p.duration.sim_time = 0.2;
          p.duration.revolutions = 0.0;
        } else {
          p.grains.count = 8;
          heap_spec(p).platform_length = 20.0;
          heap_spec(p).max_wait = 1.0;
        }
        if (implicit) {
          p.material = MaterialSpec{};
          p.integrator.scheme = granular::engine::Scheme::implicit_damping;
          p.integrator.safety = 0.5;
        }
        const auto est = must_estimate(p);
        auto run = must_build(p);
        EXPECT_LE(est.dt, run.simulation().dt());
        while (!run.finished()) ASSERT_TRUE(run.advance(2000).ok);
        EXPECT_EQ(est.dt, run.simulation().dt());
        // Its limit is the lightest grain's, whether or not that grain re-derived dt (a heap's
        // grain that fell off the platform took its limit with it).
        double removed = 0.0;
        for (const auto& [k, v] : run.summary())
          if (k == "grains_removed") removed = v;
        if (removed == 0.0) {
          EXPECT_EQ(est.dt_limit, run.simulation().stability().dt_limit);
        }
      }
}

// implicit_damping's half kicks run as a team only from 384 grains and 1000 spheres
// (implicit_solve.hpp): the estimate counts the second thread there (1.8x on the sphere-steps,
// measured 1.6-2.1x) and nowhere else, and not for the explicit schemes, whose rates are one
// thread's.
TEST(EstimateWall, CountsImplicitDampingsSecondThreadWhereItsHalfKicksSplit) {
  auto sphere_seconds = [](int grains, granular::engine::Scheme scheme, int threads) {
    auto p = *preset("drum", "paper");
    p.grains.count = grains;
    p.integrator.scheme = scheme;
    p.threads = threads;
    const auto e = must_estimate(p);
    return e.wall_seconds - static_cast<double>(e.steps) * e.step_seconds;
  };
  using granular::engine::Scheme;
  const double big1 = sphere_seconds(1000, Scheme::implicit_damping, 1), big2 = sphere_seconds(1000, Scheme::implicit_damping, 2);
  EXPECT_NEAR(big1 / big2, 1.8, 1e-9);
  EXPECT_EQ(sphere_seconds(300, Scheme::implicit_damping, 1), sphere_seconds(300, Scheme::implicit_damping, 2));
  EXPECT_EQ(sphere_seconds(1000, Scheme::velocity_verlet, 1), sphere_seconds(1000, Scheme::velocity_verlet, 2));
}

// The area bound refuses only what cannot fit: for a count one above the largest it accepts,
// the build's exact placement (the same draws for the first grains) holds fewer grains still.
TEST(GrainsFit, AreaBoundRefusesNothingThatFits) {
  for (const auto model : {GrainModel::composite, GrainModel::sphere})
    for (const double sd : {0.0, 1.0}) {
      auto p = *preset("drum", "quick");
      use_model(p, model);
      p.grains.size_sd = sd;
      drum_spec(p).diameter = 40.0;
      // The largest count validate() accepts, by bisection.
      int lo = 1, hi = 100000;
      while (hi - lo > 1) {
        p.grains.count = (lo + hi) / 2;
        (validate(p).empty() ? lo : hi) = p.grains.count;
      }
      p.grains.count = hi;
      const auto refused = validate(p);
      ASSERT_FALSE(refused.empty());
      EXPECT_EQ(refused.front().pointer, "/grains/count");
      p.grains.count = lo;  // accepted by the bound; the build's layout holds fewer
      auto b = ScenarioRun::build(p);
      ASSERT_TRUE(std::holds_alternative<BuildError>(b)) << "model " << int(model) << " sd " << sd;
      const auto& e = std::get<BuildError>(b);
      EXPECT_EQ(e.pointer, "/grains/count");
      const auto only = e.message.find("only ");
      ASSERT_NE(only, std::string::npos) << e.message;
      EXPECT_LT(std::stoll(e.message.substr(only + 5)), hi) << e.message;
    }
}

}  // namespace

namespace {

// A build whose cancel flag is set stops in its placement loops (walls, the drum's capacity
// check) with kBuildCancelled and no pointer; a flag that stays false changes nothing.
TEST(BuildCancel, EveryScenesPlacementStopsOnTheFlag) {
  for (const auto& scene : scene_names()) {
    SCOPED_TRACE(scene);
    const auto p = *preset(scene, "quick");
    std::atomic<bool> stop{true};
    auto b = ScenarioRun::build(p, &stop);
    ASSERT_TRUE(std::holds_alternative<BuildError>(b));
    EXPECT_EQ(std::get<BuildError>(b).message, kBuildCancelled);
    EXPECT_EQ(std::get<BuildError>(b).pointer, "");
    stop = false;
    auto run = ScenarioRun::build(p, &stop);
    ASSERT_TRUE(std::holds_alternative<ScenarioRun>(run));
    EXPECT_EQ(std::get<ScenarioRun>(run).checkpoint(), std::get<ScenarioRun>(ScenarioRun::build(p)).checkpoint());
  }
}

}  // namespace
