// The studies layer without long runs: the pool's order and callbacks (jobs that fail at
// build), the sweeps' jobs and seed means on made-up results, reproduce's option checks
// and dry run.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <sstream>

#include "drum/drum.hpp"
#include "granular/scenes/analysis.hpp"
#include "granular/studies/pool.hpp"
#include "granular/studies/reproduce.hpp"
#include "granular/studies/sweeps.hpp"

using namespace granular;
using namespace granular::studies;

namespace {

scenes::ScenarioParams quick_drum() { return *scenes::preset("drum", "quick"); }

RunOutput drum_result(double omega, int seed, double theta_deg, std::string error = {}) {
  RunOutput r;
  r.params = quick_drum();
  scenes::drum_spec(r.params).omega = omega;
  r.params.seed = static_cast<std::uint64_t>(seed);
  r.summary = {{"theta_mean_deg", theta_deg}};
  r.error = std::move(error);
  return r;
}

RunOutput heap_result(double L_over_r, double phi_deg) {
  RunOutput r;
  r.params = *scenes::preset("heap", "quick");
  r.params.grains.L_over_r = L_over_r;
  r.summary = {{"phi_grains", 80}, {"phi_mean_deg", phi_deg}};
  return r;
}

std::vector<const RunOutput*> pointers(const std::vector<RunOutput>& v) {
  std::vector<const RunOutput*> p;
  for (const auto& r : v) p.push_back(&r);
  return p;
}

}  // namespace

TEST(Pool, ResultsComeInJobOrderAndEachIsReportedOnce) {
  // Grain count 0 fails validation, so every job ends at once with its build error.
  std::vector<Job> jobs;
  for (int i = 0; i < 7; ++i) {
    auto p = quick_drum();
    p.grains.count = 0;
    jobs.push_back(seeded_job(p, i + 1, "job" + std::to_string(i), i % 3 == 0 ? 10.0 : 1.0));
  }
  std::map<std::size_t, int> reported;
  const auto out = run_pool(jobs, 3, [&](std::size_t i, const RunOutput& r) {
    ++reported[i];
    EXPECT_EQ(r.tag, jobs[i].tag);
  });
  ASSERT_EQ(out.size(), jobs.size());
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    EXPECT_EQ(out[i].tag, jobs[i].tag);
    EXPECT_EQ(out[i].params.seed, i + 1);
    EXPECT_NE(out[i].error.find("/grains/count"), std::string::npos) << out[i].error;
    EXPECT_EQ(reported[i], 1);
  }
}

TEST(Sweeps, ThetaOmegaJobsCoverEveryOmegaAndSeed) {
  const auto jobs = theta_omega_jobs(quick_drum(), {0.01, 0.02}, 3);
  ASSERT_EQ(jobs.size(), 6u);
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    EXPECT_EQ(jobs[k].tag, "theta_omega");
    EXPECT_EQ(scenes::drum_spec(jobs[k].params).omega, k < 3 ? 0.01 : 0.02);
    EXPECT_EQ(jobs[k].params.seed, k % 3 + 1);
  }
  // Same rotation angle at every Omega, so the slower drum turns longer: it costs more.
  EXPECT_GT(jobs[0].cost, jobs[3].cost);
}

TEST(Sweeps, ThetaOmegaMeansSeedsPerOmegaAndSkipsFailedRuns) {
  const std::vector<RunOutput> runs = {drum_result(0.02, 1, 30.0), drum_result(0.01, 1, 20.0), drum_result(0.01, 2, 22.0),
                                       drum_result(0.02, 2, 32.0), drum_result(0.01, 3, 99.0, "engine failed")};
  const auto sw = theta_omega_analyse(pointers(runs));
  ASSERT_EQ(sw.points.size(), 2u);
  EXPECT_EQ(sw.points[0].x, 0.01);  // ordered by Omega
  EXPECT_EQ(sw.points[0].values, (std::vector<double>{20.0, 22.0}));
  EXPECT_DOUBLE_EQ(sw.points[0].y.mean, 21.0);
  EXPECT_DOUBLE_EQ(sw.points[1].y.mean, 31.0);
  EXPECT_EQ(sw.points[1].y.n, 2u);
}

TEST(Sweeps, PhiShapeJobsStiffenTheMaterialAtConstantMass) {
  auto base = *scenes::preset("heap", "quick");
  const auto jobs = phi_shape_jobs(base, {4.0, 24.0}, 2, 36.0);
  ASSERT_EQ(jobs.size(), 4u);
  for (const auto& j : jobs) {
    EXPECT_EQ(j.params.grains.model, scenes::GrainModel::composite);
    EXPECT_TRUE(j.params.grains.fixed_mass);
    EXPECT_EQ(j.params.material.Y, base.material.Y * 36.0);
    EXPECT_EQ(j.params.material.alpha, base.material.alpha * 36.0);
  }
  EXPECT_EQ(jobs[3].params.grains.L_over_r, 24.0);
  EXPECT_EQ(phi_shape_stiffening(24.0), 36.0);  // (24/4)^2
  EXPECT_EQ(phi_shape_stiffening(3.0), 1.0);    // never softer than the paper's material
}

TEST(Sweeps, PhiShapeSplitsTheBranchesAtTheShapeMaximum) {
  const std::vector<RunOutput> runs = {heap_result(4.0, 20.0), heap_result(scenes::kShapeRatioMax, 25.0), heap_result(14.0, 22.0)};
  const auto sw = phi_shape_analyse(pointers(runs));
  ASSERT_EQ(sw.below.size(), 2u);  // L/r = 4 and 9.657
  ASSERT_EQ(sw.above.size(), 2u);  // L/r = 9.657 and 14: the maximum sits on both branches
  EXPECT_DOUBLE_EQ(sw.below[1].x, scenes::kShapeMax);
  EXPECT_DOUBLE_EQ(sw.ratio_at_max, scenes::kShapeRatioMax);
  EXPECT_DOUBLE_EQ(sw.phi_max, 25.0);
}

TEST(Reproduce, BadOptionsExitTwoAndSayWhy) {
  std::ostringstream log;
  ReproduceOptions o;
  o.out_dir = "unused";
  o.preset = "huge";
  EXPECT_EQ(reproduce(o, log), 2);
  EXPECT_NE(log.str().find("unknown preset 'huge'"), std::string::npos) << log.str();
  o.preset = "quick";
  o.only = {"lammps", "fig7"};
  EXPECT_EQ(reproduce(o, log), 2);
  EXPECT_NE(log.str().find("unknown experiment 'fig7' in --only"), std::string::npos) << log.str();
}

TEST(Reproduce, DryRunPrintsThePlanAndWritesNothing) {
  const auto dir = std::filesystem::temp_directory_path() / "granular-studies-dry-run-never-made";
  std::filesystem::remove_all(dir);
  ReproduceOptions o;
  o.dry_run = true;
  o.seeds = 1;
  o.out_dir = dir.string();
  o.only = {"lammps", "theta_omega"};
  std::ostringstream log;
  EXPECT_EQ(reproduce(o, log), 0);
  EXPECT_FALSE(std::filesystem::exists(dir));
  // LAMMPS: 2 laws x 3 seeds at least; Theta(Omega): 2 models x 4 Omegas x 1 seed.
  EXPECT_NE(log.str().find("preset quick, 1 seed(s), 14 runs on 2 worker(s)"), std::string::npos) << log.str();
  EXPECT_NE(log.str().find("  lammps/sphere_cundall_strack: 3 runs, dt 0.0004 T"), std::string::npos) << log.str();
  EXPECT_NE(log.str().find("  theta_omega/composite: 4 runs"), std::string::npos) << log.str();
  EXPECT_NE(log.str().find("estimated time: "), std::string::npos);
}
