// The unit hypotheses' plan part (issue 15, item 6): its jobs, that it leaves the other parts'
// jobs alone, and that a hypothesis over the overlap limit is listed and not run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "drum/drum.hpp"
#include "standard_harness.hpp"

using namespace granular;
using namespace granular::studies;
using namespace granular::studies::testing;

TEST(Units, PlanRunsEveryHealthyHypothesisAndListsTheOneOverTheOverlapLimit) {
  std::string report;
  const auto jobs = standard_jobs({"units"}, &report);
  // Healthy: m_rho1 (g = 9.81, rho = 1), mm_glass (9810, 5e-6), g1 (1, 1); composite and
  // Haff-Werner spheres, plain with seeds 1-2, clip_attractive and literal damping seed 1 (the
  // cut that fits: units.hpp).
  std::map<std::pair<double, double>, int> per_hypothesis;
  std::set<std::string> configs;
  for (const auto& j : jobs) {
    ASSERT_EQ(j.tag, "units");
    ++per_hypothesis[{j.params.material.g, j.params.grains.density}];
    // The paper's material at the study's drum and fig. 2's Omega x 260/80: fig. 2's Xi.
    EXPECT_EQ(j.params.material.Y, 1e4);
    EXPECT_EQ(j.params.material.gamma, 1.5e4);
    EXPECT_EQ(j.params.material.gamma_s, 3e4);
    EXPECT_EQ(scenes::drum_spec(j.params).diameter, 80.0);
    EXPECT_EQ(j.params.grains.count, 100);
    EXPECT_NEAR(scenes::drum_spec(j.params).omega, 0.002 * 260.0 / 80.0, 1e-12);
    EXPECT_GE(j.params.seed, 1u);
    EXPECT_LE(j.params.seed, j.params.material.clip_attractive || j.params.material.normal_law != "linear" ? 1u : 2u);
    configs.insert(std::string(j.params.grains.model == scenes::GrainModel::composite ? "c" : "s") +
                   (j.params.material.clip_attractive ? "+clip" : "") + "/" + j.params.material.normal_law);
  }
  EXPECT_EQ(jobs.size(), 24u);
  EXPECT_EQ(per_hypothesis.size(), 3u);
  for (const auto& [h, n] : per_hypothesis) EXPECT_EQ(n, 8) << h.first << " " << h.second;
  EXPECT_EQ(configs, (std::set<std::string>{"c/linear", "c+clip/linear", "c/linear_literal_damping", "s/linear",
                                            "s+clip/linear", "s/linear_literal_damping"}));
  // m_glass (glass disks of metre size: 5000 kg/m^2) crushes the bed: listed, not run.
  EXPECT_EQ(per_hypothesis.count({9.81, 5000.0}), 0u);
  EXPECT_NE(report.find("### m_glass"), std::string::npos) << report;
  EXPECT_NE(report.find("over the health limit 0.80: not run"), std::string::npos) << report;
  EXPECT_NE(report.find("Which hypothesis gives the paper's 19 and 7 deg"), std::string::npos) << report;
}

TEST(Units, PartStartsAfterEveryOtherPartAndTheDryRunSaysWhatItCosts) {
  const auto all = standard_jobs({});
  int last_other = -1000000, first_units = 1000000;
  for (const auto& j : all) (j.tag == "units" ? first_units : last_other) = j.tag == "units" ? std::min(first_units, j.priority) : std::max(last_other, j.priority);
  EXPECT_GT(first_units, last_other);
  std::ostringstream dry;
  EXPECT_EQ(reproduce({.preset = "standard", .out_dir = "unused", .dry_run = true, .only = {"units"}, .runner = {}}, dry), 0);
  const auto s = dry.str();
  EXPECT_NE(s.find("part units: 24 runs"), std::string::npos) << s;
  EXPECT_NE(s.find(" of one core; CUT to fit (was 54 runs, 173.3 h at Omega_0 with seeds 1-3)"), std::string::npos) << s;
  EXPECT_NE(s.find("units m_glass: "), std::string::npos) << s;
  EXPECT_NE(s.find("OVER THE LIMIT"), std::string::npos) << s;
  for (const char* k : {"units/mm_glass composite: 2 runs", "units/g1 spheres_haff_werner literal_damping: 1 runs",
                        "units/m_rho1 composite clip_attractive: 1 runs"})
    EXPECT_NE(s.find(k), std::string::npos) << k << "\n" << s;
}

TEST(Units, ReportNamesTheHypothesisWhoseSlopesReadAsThePapers) {
  // The report's reading, on made-up slopes (no engine run): at mm_glass the plain composite
  // grains stand at 19 -+ 0.25 deg and the spheres at 7 -+ 0.25 (seeds 1, 2), everywhere
  // else both at 27 but for g1's literal damping (19 and 7 at its one seed); the line names
  // mm_glass plain and g1 literal_damping and nothing else, and the table gives
  // the ratio 19/7 = 2.71 with its error.
  const auto made_up = [](const std::vector<Job>& jobs, const std::function<void(std::size_t, const RunOutput&)>& on_done) {
    std::vector<RunOutput> out(jobs.size());
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      const auto& p = jobs[i].params;
      // ...and g1 with the literal damping, whose one seed (kUnitsVariantSeeds) is enough.
      const bool paper_point = (p.material.g == 9810.0 && !p.material.clip_attractive && p.material.normal_law == "linear") ||
                               (p.material.g == 1.0 && p.material.normal_law == "linear_literal_damping");
      const double base = !paper_point ? 27.0 : p.grains.model == scenes::GrainModel::composite ? 19.0 : 7.0;
      out[i].params = p, out[i].tag = jobs[i].tag;
      out[i].summary = {{"theta_mean_deg", base + 0.5 * (static_cast<double>(p.seed) - 1.5)}, {"steady_state", 1.0}};
      on_done(i, out[i]);
    }
    return out;
  };
  std::string s;
  EXPECT_EQ(reproduce_standard({"units"}, made_up, s, [](const auto& dir) { EXPECT_TRUE(std::filesystem::exists(dir / "units.csv")); }), 0) << s;
  EXPECT_NE(s.find("2 deg of them, n >= 1): mm_glass plain, g1 literal_damping.\n"), std::string::npos) << s;
  EXPECT_NE(s.find("| plain (linear, no clipping) | 19.0 ± 0.2 (n = 2) | 7.0 ± 0.2 (n = 2) | 2.71 ± 0.10 |"), std::string::npos) << s;
}
