// Fig. 2 on the paper's own material (issue 15, item 5): the standard preset's paper_drum part
// (its jobs and its report on made-up runs) and the paper preset's drums on implicit_damping.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "drum/drum.hpp"
#include "standard_harness.hpp"

using namespace granular;
using namespace granular::studies;
using namespace granular::studies::testing;

TEST(PaperDrum, PlanTurnsFig2OnThePapersMaterialOnImplicitDampingAtTheValidatedFractions) {
  std::string log;
  const auto jobs = standard_jobs({"paper_drum"}, &log);
  ASSERT_EQ(jobs.size(), 2u) << log;
  for (const auto& j : jobs) {
    const auto& p = j.params;
    EXPECT_EQ(j.tag, "paper_drum");
    EXPECT_EQ(p.seed, 1u);
    // The paper's drum and material (fig. 2), not the study's quick material.
    EXPECT_EQ(scenes::drum_spec(p).diameter, 260.0);
    EXPECT_EQ(p.grains.count, 1000);
    EXPECT_EQ(scenes::drum_spec(p).omega, 0.002);
    EXPECT_EQ(p.material.Y, 1e4);
    EXPECT_EQ(p.material.gamma, 1.5e4);
    EXPECT_EQ(p.material.gamma_sp, 3e4);
    EXPECT_EQ(p.material.gamma_s, 3e4);
    EXPECT_EQ(p.material.g, 1.0);  // the unit hypothesis g1: at the preset's 9.81 the bed is over the overlap limit
    EXPECT_EQ(p.grains.density, 1.0);
    EXPECT_EQ(p.integrator.scheme, engine::Scheme::implicit_damping);
    // By the steady-state protocol: no duration, one revolution after the transient, at most 3.
    EXPECT_EQ(p.duration.revolutions, 0.0);
    EXPECT_EQ(p.duration.sim_time, 0.0);
    EXPECT_EQ(scenes::drum_spec(p).revolutions_after_transient, 1.0);
    EXPECT_EQ(scenes::drum_spec(p).max_revolutions, 3.0);
    if (p.grains.model == scenes::GrainModel::composite) {
      EXPECT_EQ(p.integrator.safety, 0.75);
      EXPECT_EQ(p.grains.size_mean, 3.0);
    } else {
      EXPECT_EQ(p.integrator.safety, 0.5);
      EXPECT_EQ(p.grains.friction, engine::FrictionModel::haff_werner);
      EXPECT_EQ(p.grains.size_mean, 1.0);
      EXPECT_EQ(p.grains.size_sd, 1.0);
    }
  }
  EXPECT_NE(jobs[0].params.grains.model, jobs[1].params.grains.model);
}

TEST(PaperDrum, StartsAfterTheStudysDrumsAndBeforeTheHeapsWhichKeepTheirSchemes) {
  // The paper's own numbers before the heap parts (hours a run, many runs) and the unit
  // hypotheses, after the study's own drums.
  int paper = -1, last_drum = -1, first_heap = 1 << 30, first_units = 1 << 30;
  for (const auto& j : standard_jobs({})) {
    // Every other part keeps its scheme (their stored runs' keys).
    if (j.tag != "paper_drum") {
      EXPECT_NE(j.params.integrator.scheme, engine::Scheme::implicit_damping) << j.tag;
    }
    if (j.tag == "paper_drum") paper = std::max(paper, j.priority);
    else if (j.tag == "units") first_units = std::min(first_units, j.priority);
    else if (j.params.scenario == "drum" && j.tag != "lammps") last_drum = std::max(last_drum, j.priority);
    else if (j.params.scenario == "heap") first_heap = std::min(first_heap, j.priority);
  }
  EXPECT_GT(paper, last_drum);
  EXPECT_LT(paper, first_heap);
  EXPECT_LT(paper, first_units);
}

TEST(PaperDrum, ThePaperPresetsDrumsRunOnImplicitDampingAndItsHeapsStayExplicit) {
  std::vector<Job> seen;
  ReproduceOptions o;
  o.preset = "paper";
  o.seeds = 1;
  o.out_dir = (std::filesystem::temp_directory_path() / ("granular-studies-paper-" + std::to_string(::getpid()))).string();
  o.runner = [&](const std::vector<Job>& jobs, const std::function<void(std::size_t, const RunOutput&)>&) {
    seen = jobs;
    return std::vector<RunOutput>(jobs.size());
  };
  std::ostringstream out;
  reproduce(o, out);
  std::filesystem::remove_all(o.out_dir);
  int drums = 0, heaps = 0;
  for (const auto& j : seen) {
    if (j.tag == "theta_omega") {
      ++drums;
      EXPECT_EQ(j.params.integrator.scheme, engine::Scheme::implicit_damping);
      EXPECT_EQ(j.params.integrator.safety, j.params.grains.model == scenes::GrainModel::composite ? 0.75 : 0.5);
    } else if (j.params.scenario == "heap") {
      ++heaps;
      EXPECT_NE(j.params.integrator.scheme, engine::Scheme::implicit_damping);
    }
  }
  EXPECT_EQ(drums, 8);  // 4 Omega, composite and Haff-Werner spheres, one seed
  EXPECT_GT(heaps, 0);
}

TEST(PaperDrum, ReportGivesEachModelsSlopeAgainstThePapersAndTheRatioWithItsError) {
  // Made-up runs: composite grains at 19.5 +- 0.5 deg, spheres at 8 +- 0.4 (each its run's
  // block-averaged error), with Theta(t) series: the report reads 19.5 as the paper's 19 (within
  // 2 deg) and 8 as its 7, and gives the ratio 2.44 +- 0.14; with one seed a model the 2-sigma
  // interval (2.16 to 2.71, above 1.5) is indicated, not read as a verdict.
  const auto made_up = [](const std::vector<Job>& jobs, const std::function<void(std::size_t, const RunOutput&)>& on_done) {
    std::vector<RunOutput> out(jobs.size());
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      const bool composite = jobs[i].params.grains.model == scenes::GrainModel::composite;
      out[i].params = jobs[i].params, out[i].tag = jobs[i].tag;
      out[i].summary = {{"theta_mean_deg", composite ? 19.5 : 8.0}, {"theta_sem_deg", composite ? 0.5 : 0.4}, {"steady_state", 1.0},
                        {"transient_time", 1000.0}, {"revolutions_measured", 1.0}, {"slip_events", composite ? 9.0 : 0.0},
                        {"rotation_start", 200.0}, {"dt_over_limit", jobs[i].params.integrator.safety}, {"max_overlap", 0.3}};
      for (int k = 0; k < 50; ++k)
        out[i].samples.push_back({"theta", 200.0 + 100.0 * k, composite ? 19.5 : 8.0}), out[i].samples.push_back({"v_bar", 200.0 + 100.0 * k, 0.1});
      out[i].wall_seconds = 3600.0, out[i].cpu_seconds = 1800.0;
      on_done(i, out[i]);
    }
    return out;
  };
  std::string s;
  bool figure = false;
  EXPECT_EQ(reproduce_standard({"paper_drum"}, made_up, s, [&](const auto& dir) {
    figure = std::filesystem::exists(dir / "fig2_paper_theta_t.svg") && std::filesystem::exists(dir / "fig2_paper_vbar_t.svg");
    std::ifstream svg(dir / "fig2_paper_theta_t.svg");
    const std::string text((std::istreambuf_iterator<char>(svg)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("spheres, Haff-Werner"), std::string::npos);
    EXPECT_NE(text.find("Fig. 2, paper&apos;s material: Theta(t)"), std::string::npos);
  }), 0) << s;
  EXPECT_TRUE(figure);
  EXPECT_NE(s.find("## Fig. 2 on the paper's own material (issue 15, item 5)\n"), std::string::npos) << s;
  EXPECT_NE(s.find("| Theta_ns, composite grains (deg) | 19 | 19.5 ± 0.5 (n = 1; the run's block-averaged s.e.) | yes |"), std::string::npos) << s;
  EXPECT_NE(s.find("| Theta_sp, Haff-Werner spheres (deg) | 7 | 8.0 ± 0.4 (n = 1; the run's block-averaged s.e.) | yes |"), std::string::npos) << s;
  EXPECT_NE(s.find("| ratio composite / spheres | 2.7 (19/7) | 2.44 ± 0.14 | |"), std::string::npos) << s;
  // One seed a model: no verdict, the interval from the runs' own errors only indicated.
  EXPECT_NE(s.find("Composite slope >= 1.5 x sphere slope on the paper's material: not determined (one seed a model; from the "
                   "runs' own block-averaged errors, which leave out the seed-to-seed spread, the 2-sigma interval is 2.16 to 2.71)."),
            std::string::npos) << s;
  // Each run in the table, at its fraction of the limit.
  EXPECT_NE(s.find("| composite | 1 | 0.750 | yes | 0.318 | 1.000 | 19.50 ± 0.50 | 9 | 0.300 | 1.00 | 0.50 |"), std::string::npos) << s;
  EXPECT_NE(s.find("| sphere_haff_werner | 1 | 0.500 | yes |"), std::string::npos) << s;
}

TEST(PaperDrum, BeforeAnyRunTheSectionSaysSo) {
  std::string s;
  EXPECT_EQ(reproduce_standard({"paper_drum"}, [](const std::vector<Job>& jobs, const std::function<void(std::size_t, const RunOutput&)>&) {
              return std::vector<RunOutput>(jobs.size());  // none run
            }, s), 3) << s;
  EXPECT_NE(s.find("## Fig. 2 on the paper's own material (issue 15, item 5) (partial: 0 of 2 runs; not final)"), std::string::npos) << s;
  EXPECT_NE(s.find("| (no run done yet) |"), std::string::npos) << s;
  EXPECT_NE(s.find("mu = 0.5, rho = 1, g = 1)"), std::string::npos) << s;  // the plan's g, not the preset's 9.81
  EXPECT_NE(s.find("| Theta_ns, composite grains (deg) | 19 | not run | - |"), std::string::npos) << s;
  EXPECT_NE(s.find("| Theta_sp, Haff-Werner spheres (deg) | 7 | not run | - |"), std::string::npos) << s;
}

TEST(PaperDrum, ARunOutsideSteadyStateIsListedAndNotCounted) {
  const auto made_up = [](const std::vector<Job>& jobs, const std::function<void(std::size_t, const RunOutput&)>& on_done) {
    std::vector<RunOutput> out(jobs.size());
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      const bool composite = jobs[i].params.grains.model == scenes::GrainModel::composite;
      out[i].params = jobs[i].params, out[i].tag = jobs[i].tag;
      out[i].summary = {{"theta_mean_deg", 26.0}, {"theta_sem_deg", 0.3}, {"steady_state", composite ? 0.0 : 1.0}};
      on_done(i, out[i]);
    }
    return out;
  };
  std::string s;
  EXPECT_EQ(reproduce_standard({"paper_drum"}, made_up, s), 0) << s;
  EXPECT_NE(s.find("| composite | 1 | 0.000 | NO |"), std::string::npos) << s;
  EXPECT_NE(s.find("| Theta_ns, composite grains (deg) | 19 | no run in steady state (listed above) | - |"), std::string::npos) << s;
  EXPECT_NE(s.find("on the paper's material: not determined (a model not measured)"), std::string::npos) << s;
}
