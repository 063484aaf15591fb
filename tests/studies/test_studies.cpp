// The studies layer without long runs: the pool's order and callbacks (jobs that fail at
// build), the sweeps' jobs and seed means on made-up results, reproduce's option checks
// and dry run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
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
  EXPECT_DOUBLE_EQ(sw.phi_max.mean, 25.0);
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
  // A budget bounds this process's pool; a daemon's runner runs the plan itself.
  o.only = {"lammps"};
  o.budget_minutes = 10;
  o.runner = [](const std::vector<Job>&, const std::function<void(std::size_t, const RunOutput&)>&) { return std::vector<RunOutput>{}; };
  EXPECT_EQ(reproduce(o, log), 2);
  EXPECT_NE(log.str().find("--budget-minutes bounds the runs of this process"), std::string::npos) << log.str();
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

namespace {

// Theta = Theta_c + B Omega^(1/m) at 6 Omega over 1.5 decades, 5 seeds each with Gaussian
// noise of sd `noise` deg (the test's own stream).
std::vector<SweepPoint> critical_points(double theta_c, double B, double m, double noise, std::uint32_t seed) {
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> e(0.0, noise);
  std::vector<SweepPoint> pts;
  for (double f : {1.0, 2.0, 4.0, 8.0, 16.0, 32.0}) {
    SweepPoint p;
    p.x = 0.0036 * f;
    for (int s = 0; s < 5; ++s) p.values.push_back(theta_c + B * std::pow(p.x, 1.0 / m) + e(gen));
    p.y = scenes::mean_sd(p.values);
    pts.push_back(p);
  }
  return pts;
}

}  // namespace

TEST(Reproduce, TheDryRunListsTheStartOrderCheapestFirstWithinAPriority) {
  // heap_growth (one priority): its 40 runs start by their estimate, rising, so that a session
  // ends with as many heaps finished as it could; the dearest, the 2000-grain composite heaps
  // (whose first run a stop once killed), last.
  std::ostringstream log;
  ASSERT_EQ(reproduce({.preset = "standard", .out_dir = "unused", .dry_run = true, .only = {"heap_growth"}, .runner = {}}, log), 0);
  const std::string text = log.str();
  const auto from = text.find("start order (local runs: by the plan's priority, then cheapest first by the estimate");
  ASSERT_NE(from, std::string::npos) << text;
  std::istringstream lines(text.substr(from));
  std::string line;
  std::getline(lines, line);
  std::vector<std::string> rows;
  while (std::getline(lines, line) && line.rfind("  ", 0) == 0) rows.push_back(line);
  ASSERT_EQ(rows.size(), 40u) << text;
  EXPECT_NE(rows.front().find("heap_growth sphere_haff_werner N 250 seed 1: ~"), std::string::npos) << rows.front();
  EXPECT_NE(rows.back().find("heap_growth composite N 2000 seed"), std::string::npos) << rows.back();
  // Rising estimates: each row's cumulated time (in parentheses) grows by its own, so the
  // rows' own estimates, in minutes or hours, never fall.
  const auto minutes = [](const std::string& r) {
    const auto a = r.find(": ~") + 3;
    const double v = std::stod(r.substr(a));
    const auto unit = r.substr(r.find(' ', a) + 1, 1);
    return unit == "h" ? 60 * v : unit == "m" ? v : v / 60;
  };
  for (std::size_t k = 1; k < rows.size(); ++k) EXPECT_LE(minutes(rows[k - 1]), minutes(rows[k]) + 0.06) << rows[k - 1] << "\n" << rows[k];
  EXPECT_FALSE(std::filesystem::exists("unused"));
}

TEST(Sweeps, ThetaOmegaBootstrapRecoversAKnownExponent) {
  // m = 2, Theta_c = 25 deg, B = 40: Theta from 27.4 to 38.6 deg, noise 0.3 deg per run.
  // The 95 % interval should cover the truth for most data sets; three fixed sets must
  // each cover it (a miss has a chance of about 5 % per set, so the seeds were not picked:
  // they are the first three).
  for (std::uint32_t seed = 1; seed <= 3; ++seed) {
    const auto pts = critical_points(25.0, 40.0, 2.0, 0.3, seed);
    const auto b = bootstrap_theta_omega(pts, 400, 15);
    ASSERT_TRUE(b.determined) << b.verdict;
    EXPECT_LE(b.m_lo, 2.0) << b.verdict;
    EXPECT_GE(b.m_hi, 2.0) << b.verdict;
    EXPECT_LE(b.theta_c_lo, 25.0) << b.verdict;
    EXPECT_GE(b.theta_c_hi, 25.0) << b.verdict;
    EXPECT_EQ(b.verdict.rfind("m = ", 0), 0u) << b.verdict;
    // The same seed gives the same interval.
    const auto again = bootstrap_theta_omega(pts, 400, 15);
    EXPECT_EQ(again.m_lo, b.m_lo);
    EXPECT_EQ(again.m_hi, b.m_hi);
  }
}

TEST(Sweeps, ThetaOmegaBootstrapSaysNotDeterminedForAFlatSeries) {
  // Theta independent of Omega (30 deg + noise of 1 deg): any m fits as well as any other.
  const auto flat = critical_points(30.0, 0.0, 2.0, 1.0, 4);
  const auto b = bootstrap_theta_omega(flat, 400, 15);
  EXPECT_FALSE(b.determined) << b.verdict;
  EXPECT_EQ(b.verdict.rfind("m not determined: ", 0), 0u) << b.verdict;
  // One run per Omega: the resamples are the data themselves, a zero-width interval that
  // says nothing; not determined however well the curve fits.
  auto single = critical_points(25.0, 40.0, 2.0, 0.3, 1);
  for (auto& p : single) p.values.resize(1), p.y = scenes::mean_sd(p.values);
  const auto one = bootstrap_theta_omega(single, 50, 15);
  EXPECT_FALSE(one.determined) << one.verdict;
  EXPECT_NE(one.verdict.find("fewer than 3 runs"), std::string::npos) << one.verdict;
  // Fewer than 4 Omega: the fit itself does not run.
  const std::vector<SweepPoint> three(flat.begin(), flat.begin() + 3);
  const auto c = bootstrap_theta_omega(three, 50, 15);
  EXPECT_FALSE(c.determined);
  EXPECT_NE(c.verdict.find("does not converge"), std::string::npos) << c.verdict;
}

TEST(Reproduce, StandardPresetMeetsTheIssuesSizesAndPrintsItsCost) {
  ReproduceOptions o;
  o.preset = "standard";
  o.dry_run = true;
  o.seeds = 1;  // raised to 5
  o.out_dir = "unused";
  std::ostringstream log;
  EXPECT_EQ(reproduce(o, log), 0);
  const auto s = log.str();
  EXPECT_NE(s.find("preset standard, 5 seed(s)"), std::string::npos) << s;
  // 6 Omega x 3 models x 5 seeds; Phi(N) at 4 counts x 2 models x 5; Phi(S) 7 L/r x 5.
  EXPECT_NE(s.find("  theta_omega/composite: 30 runs"), std::string::npos) << s;
  EXPECT_NE(s.find("  theta_omega/sphere_cundall_strack: 30 runs"), std::string::npos) << s;
  EXPECT_NE(s.find("  heap_growth/composite: 20 runs"), std::string::npos) << s;
  EXPECT_NE(s.find("  phi_shape/composite: 35 runs"), std::string::npos) << s;
  EXPECT_NE(s.find("  part xi_map: 120 runs"), std::string::npos) << s;
  EXPECT_NE(s.find("estimated cost: "), std::string::npos) << s;
}

TEST(Reproduce, StandardPlanChecksTheDrumsStiffnessAndSaysWhatItCosts) {
  ReproduceOptions o;
  o.preset = "standard";
  o.dry_run = true;
  o.out_dir = "unused";
  o.only = {"theta_stiffness"};
  std::ostringstream log;
  EXPECT_EQ(reproduce(o, log), 0);
  const auto s = log.str();
  // 3 models x 2 factors (x 16, x 64; theta_omega's own runs are x 4) x seeds 1-3, and the
  // two sphere laws at x 256 (their slope had not converged by x 64).
  EXPECT_NE(s.find("preset standard, 5 seed(s), 24 runs"), std::string::npos) << s;
  for (const char* m : {"composite", "sphere_haff_werner", "sphere_cundall_strack"})
    for (const char* y : {" Y x16: 3 runs", " Y x64: 3 runs", " Y x256: 3 runs"})
      EXPECT_EQ(s.find("  theta_stiffness/" + std::string(m) + y) != std::string::npos, std::string(m) != "composite" || std::string(y) != " Y x256: 3 runs")
          << m << y << "\n" << s;
}

TEST(Reproduce, StiffnessJobsAreTheOmega0DrumsStiffenedAndStartAfterItsSeedsOneToThree) {
  const auto dir = std::filesystem::temp_directory_path() / ("granular-studies-stiffness-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  ReproduceOptions o;
  o.preset = "standard";
  o.out_dir = dir.string();
  o.only = {"theta_omega", "theta_stiffness", "xi_map"};
  std::vector<Job> seen;
  o.runner = [&](const std::vector<Job>& jobs, const std::function<void(std::size_t, const RunOutput&)>&) {
    seen = jobs;  // runs none: the report is then partial
    return std::vector<RunOutput>(jobs.size());
  };
  std::ostringstream log;
  EXPECT_EQ(reproduce(o, log), 3) << log.str();
  std::vector<const Job*> stiff, omega0;
  double om0 = 1e300;
  for (const auto& j : seen)
    if (j.tag == "theta_omega") om0 = std::min(om0, scenes::drum_spec(j.params).omega);
  for (const auto& j : seen) {
    if (j.tag == "theta_stiffness") stiff.push_back(&j);
    if (j.tag == "theta_omega" && scenes::drum_spec(j.params).omega == om0) omega0.push_back(&j);
  }
  ASSERT_EQ(stiff.size(), 24u);
  ASSERT_EQ(omega0.size(), 15u);
  std::map<std::pair<std::string, double>, int> per_factor;
  for (const auto* j : stiff) {
    // Its twin: theta_omega's drum of the same model and seed at Omega_0.
    const Job* twin = nullptr;
    for (const auto* t : omega0)
      if (t->params.seed == j->params.seed && t->params.grains.model == j->params.grains.model &&
          t->params.grains.friction == j->params.grains.friction)
        twin = t;
    ASSERT_NE(twin, nullptr);
    const auto &p = j->params, &q = twin->params;
    const double extra = p.material.Y / q.material.Y;
    // x 16 and x 64 over x 4; the spheres also x 256
    EXPECT_TRUE(extra == 4.0 || extra == 16.0 || (extra == 64.0 && p.grains.model == scenes::GrainModel::sphere)) << extra;
    EXPECT_EQ(p.material.alpha, q.material.alpha * extra);
    EXPECT_EQ(p.material.k_t, q.material.k_t * extra);
    EXPECT_EQ(p.material.gamma, q.material.gamma);
    EXPECT_EQ(p.material.gamma_s, q.material.gamma_s);
    EXPECT_EQ(p.material.mu, q.material.mu);
    EXPECT_EQ(p.grains.count, q.grains.count);
    EXPECT_EQ(p.grains.size_sd, q.grains.size_sd);
    EXPECT_EQ(scenes::drum_spec(p).omega, om0);
    EXPECT_EQ(scenes::drum_spec(p).diameter, scenes::drum_spec(q).diameter);
    EXPECT_EQ(scenes::drum_spec(p).max_revolutions, scenes::drum_spec(q).max_revolutions);
    EXPECT_EQ(scenes::drum_spec(p).revolutions_after_transient, scenes::drum_spec(q).revolutions_after_transient);
    EXPECT_EQ(p.integrator.scheme, q.integrator.scheme);
    EXPECT_LE(p.seed, 3u);
    ++per_factor[{std::to_string(static_cast<int>(p.grains.model)) + std::string(engine::friction_name(p.grains.friction)), extra}];
    // Order: after every drum at Omega_0 of seeds 1-3, before its seeds 4-5 and the Xi map.
    for (const auto* t : omega0) {
      if (t->params.seed <= 3) {
        EXPECT_LT(t->priority, j->priority);
      } else {
        EXPECT_GT(t->priority, j->priority);
      }
    }
    for (const auto& x : seen) {
      if (x.tag == "xi_map") {
        EXPECT_GT(x.priority, j->priority);
      }
    }
  }
  EXPECT_EQ(per_factor.size(), 8u);
  std::filesystem::remove_all(dir);
}

namespace {

std::filesystem::path copy_committed_runs(const std::string& name, const std::vector<std::string>& keys) {
  const auto dir = std::filesystem::temp_directory_path() / ("granular-studies-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "runs");
  for (const auto& e : std::filesystem::directory_iterator(STANDARD_RUNS_DIR)) {
    const auto key = e.path().stem().string();
    if (keys.empty() || std::find(keys.begin(), keys.end(), key) != keys.end())
      std::filesystem::copy_file(e.path(), dir / "runs" / e.path().filename());
  }
  return dir;
}

std::string slurp_file(const std::filesystem::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace

TEST(Reproduce, StandardPlanStillReadsEveryCommittedRunOfTheStandardStudy) {
  // The committed runs (docs/reproduction/standard/runs/) are named by their keys, made by
  // the plan before the stiffness check was added: the plan must still ask for every one
  // (a change of an existing job's parameters or tag would leave its file unread).
  const auto dir = copy_committed_runs("committed", {});
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir / "runs")) ++files;
  ASSERT_GE(files, 80u);
  ReproduceOptions o;
  o.preset = "standard";
  o.out_dir = dir.string();
  // Every part the study has committed runs of; the study grows session by session, so the
  // report is complete (0) or partial (3), and every committed file must be among the reused.
  o.only = {"theta_omega", "theta_stiffness", "xi_map", "heap_platform", "lammps", "heap_growth", "phi_shape"};
  o.report_only = true;
  std::ostringstream log;
  const int status = reproduce(o, log);
  EXPECT_TRUE(status == 0 || status == 3) << log.str();
  // These parts plan 329 runs: 254 committed for the drum parts, heap_platform and lammps, and
  // heap_growth's 40 and phi_shape's 35, committed as they finish, session by session.
  EXPECT_NE(log.str().find("reused " + std::to_string(files) + " of 329 runs"), std::string::npos) << log.str();
  EXPECT_EQ(log.str().find("ignored"), std::string::npos) << log.str();
  // The Verdicts read the complete parts and say which are pending: the composite drums at
  // Omega_0 slip 21-26 times each (issue 15: at least 5), Phi(S) is partial, the Haff-Werner
  // spheres' slope is converged by x 256 (x 64 - x 256 = 0.12 +- 0.32 deg) at a ratio of 1.17,
  // and no Haff-Werner cell of the Xi map reaches 19/7 (largest 1.98).
  const auto md = slurp_file(dir / "results.md");
  for (const char* want : {"## Verdicts", "**holds**: every composite run at Omega_0 has at least 5 slip events",
                           "pending: part phi_shape not complete", "**does not hold**: composite / Haff-Werner 1.17",
                           "the paper's ratio 2.71 **appears nowhere** on the map"})
    EXPECT_NE(md.find(want), std::string::npos) << want << "\n" << md;
  // Fig. 6's sphere line compares heaps of the Phi(S) heaps' grain count (heap_growth's N = 2000
  // at half its count); the N = 250 and 500 heaps committed so far are not that, so no line.
  EXPECT_EQ(slurp_file(dir / "fig6_phi_shape.svg").find("same grain count"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(Reproduce, AMeanOfOneSeedHasNoErrorAndNoRatioError) {
  // Omega_0's composite drum of seed 1 and the Haff-Werner spheres of seeds 1 and 2 (keys of
  // the committed runs): the composite mean has n = 1, so neither it nor the ratio has an error.
  const auto dir = copy_committed_runs("one-seed", {"cce2e449b7d88746", "cb63f33fb542154a", "a2c620546ea107a9"});
  ReproduceOptions o;
  o.preset = "standard";
  o.out_dir = dir.string();
  o.only = {"theta_omega", "theta_stiffness"};
  o.report_only = true;
  std::ostringstream log;
  EXPECT_EQ(reproduce(o, log), 3) << log.str();
  EXPECT_NE(log.str().find("reused 3 of 114 runs"), std::string::npos) << log.str();
  const auto md = slurp_file(dir / "results.md");
  EXPECT_EQ(md.find("± 0.0"), std::string::npos) << md;
  // The slopes and ratio at Omega_0, then the stiffness table's x 4 points (no verdict while
  // the part is partial).
  for (const char* want : {"| 19 | about 27 | 28.6 (n = 1) (partial", "| 7 | | 26.0 ± 0.3 (n = 2) (partial",
                           "| 2.7 (19/7) | | 1.10 (n = 1 composite, 2 spheres: no error)",
                           "| composite | 28.64 (n = 1) | pending (0 of 3 seeds) |", "| sphere_haff_werner | 25.96 ± 0.27 (n = 2) |",
                           "pending: part theta_stiffness not complete (x 4: 1 of 3 seeds)"})
    EXPECT_NE(md.find(want), std::string::npos) << want << "\n" << md;
  const auto csv = slurp_file(dir / "theta_stiffness.csv");
  EXPECT_NE(csv.find("\ncomposite,4,28.645,,,1\n"), std::string::npos) << csv;
  std::filesystem::remove_all(dir);
}
