// The silo scene: its pure analysis (flow rate by blocks, clog rule, Beverloo fit, truncated
// moments) and tiny silo runs (fill, gate, discharge, recycling, clogs, drain, checkpoint).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <string>

#include "granular/scenes/scenario.hpp"
#include "helpers.hpp"
#include "silo/flow.hpp"
#include "silo/silo.hpp"

using namespace granular::scenes;
using granular::scenes::testing::must_build;

namespace {

TEST(SiloFlow, BlockRatesAndTheirError) {
  // Grains of mass 2 at t = 0.5, 1.5, ..., 9.5; blocks [0,5) and [5,10): five each.
  std::vector<double> t, m;
  for (int i = 0; i < 10; ++i) t.push_back(i + 0.5), m.push_back(2.0);
  auto f = flow_rate(t, m, 0.0, 10.0, 2);
  ASSERT_TRUE(f.ok);
  EXPECT_DOUBLE_EQ(f.rate, 2.0);
  EXPECT_DOUBLE_EQ(f.error, 0.0);
  EXPECT_EQ(f.grains, 10u);
  // One extra grain of mass 4 in the second block: rates 2 and 2.8; mean 2.4 = 24/10;
  // sd = 0.8/sqrt(2), error = sd/sqrt(2) = 0.4.
  t.push_back(9.7), m.push_back(4.0);
  f = flow_rate(t, m, 0.0, 10.0, 2);
  EXPECT_DOUBLE_EQ(f.rate, 2.4);
  EXPECT_NEAR(f.error, 0.4, 1e-12);
  // The window's ends: t = start counts, t = end does not.
  f = flow_rate(t, m, 0.5, 9.5, 3);
  EXPECT_EQ(f.grains, 9u);
  EXPECT_FALSE(flow_rate(t, m, 3.0, 3.0, 2).ok);
  EXPECT_FALSE(flow_rate(t, m, 0.0, 1.0, 1).ok);
}

TEST(SiloFlow, ClogIsAStopLongerThanClogTime) {
  ClogDetector c;
  c.clog_time = 2.0;
  c.start(10.0);
  EXPECT_FALSE(c.poll(11.9));
  EXPECT_FALSE(c.discharge(11.95).has_value());
  EXPECT_FALSE(c.poll(13.9));  // 1.95 since the last grain
  EXPECT_TRUE(c.poll(14.0));   // 2.05: stopped
  EXPECT_FALSE(c.poll(20.0));  // reported once
  EXPECT_DOUBLE_EQ(c.clog_start, 11.95);
  const auto ended = c.discharge(21.0);
  ASSERT_TRUE(ended.has_value());
  EXPECT_DOUBLE_EQ(*ended, 21.0 - 11.95);
  EXPECT_FALSE(c.poll(22.5));
}

TEST(SiloFlow, BeverlooFitRecoversCAndK) {
  // Exact data W = 2 (D - 1.5 d)^1.5 with d = 2.4: C and k come back, chi2 = 0.
  const double d = 2.4;
  std::vector<double> D{9, 12, 15, 18, 22, 26}, W, E;
  for (double x : D) W.push_back(2.0 * std::pow(x - 1.5 * d, 1.5)), E.push_back(0.03 * W.back());
  auto f = fit_beverloo(D, W, E, d);
  ASSERT_TRUE(f.ok) << f.reason;
  EXPECT_NEAR(f.C, 2.0, 1e-6);
  EXPECT_NEAR(f.k, 1.5, 1e-6);
  EXPECT_NEAR(f.chi2, 0.0, 1e-9);
  EXPECT_EQ(f.dof, 4);
  ASSERT_EQ(f.residuals.size(), D.size());
  // Errors: a 3 % error on each rate gives k to a few hundredths here; the covariance is
  // that of the linearised model, checked against a finite-difference chi2 curvature:
  // chi2(k + k_err) - chi2_min = 1 when C is refitted (profile), within 1 %.
  EXPECT_GT(f.k_err, 0.0);
  EXPECT_GT(f.C_err, 0.0);
  std::vector<double> W2 = W;
  // Shift each rate by +1 error alternately: the fit moves within its errors, chi2 = 6.
  for (std::size_t i = 0; i < W2.size(); ++i) W2[i] += (i % 2 ? 1.0 : -1.0) * E[i];
  auto g = fit_beverloo(D, W2, E, d);
  ASSERT_TRUE(g.ok);
  EXPECT_LT(std::fabs(g.k - 1.5), 3 * f.k_err);
  EXPECT_LT(g.chi2, 6.0);  // a 2-parameter fit absorbs part of the +-1 sigma pattern
  EXPECT_GT(g.chi2, 1.0);
  // Data that cannot be fitted: too few points, an error of zero.
  EXPECT_FALSE(fit_beverloo(std::vector<double>{9, 12}, std::vector<double>{1, 2}, std::vector<double>{1, 1}, d).ok);
  E[2] = 0.0;
  EXPECT_FALSE(fit_beverloo(D, W, E, d).ok);
}

TEST(SiloFlow, BeverlooErrorsAreTheChi2Curvature) {
  // The profile chi2 (C refitted) rises by 1 at k +- k_err for a linear-enough model.
  const double d = 2.0;
  std::vector<double> D{8, 10, 12, 14, 16}, W, E;
  for (double x : D) W.push_back(3.0 * std::pow(x - 2.0 * d, 1.5)), E.push_back(0.05 * W.back());
  W[1] *= 1.04, W[3] *= 0.97;
  const auto f = fit_beverloo(D, W, E, d);
  ASSERT_TRUE(f.ok);
  const auto profile = [&](double k) {
    double swf = 0, sff = 0;
    for (std::size_t i = 0; i < D.size(); ++i) {
      const double u = std::pow(D[i] - k * d, 1.5), w = 1 / (E[i] * E[i]);
      swf += w * W[i] * u, sff += w * u * u;
    }
    double c2 = 0;
    for (std::size_t i = 0; i < D.size(); ++i) c2 += std::pow((W[i] - swf / sff * std::pow(D[i] - k * d, 1.5)) / E[i], 2);
    return c2;
  };
  // The model is curved in k, so the profile rises a little more on one side than on the
  // other (here +7 % and -6 %); the covariance is its symmetric part, the curvature at the
  // minimum: their mean is 1 within 2 %, each side within 10 %.
  const double up = profile(f.k + f.k_err) - f.chi2, down = profile(f.k - f.k_err) - f.chi2;
  EXPECT_NEAR(0.5 * (up + down), 1.0, 0.02);
  EXPECT_NEAR(up, 1.0, 0.1);
  EXPECT_NEAR(down, 1.0, 0.1);
}

TEST(SiloFlow, TruncatedNormalMoments) {
  // Against a midpoint sum of the truncated density (1e5 cells: error far below 1e-6).
  const auto numeric = [](double mu, double sd, double lo, double hi) {
    double z = 0, m1 = 0, m2 = 0;
    const int n = 100000;
    for (int i = 0; i < n; ++i) {
      const double x = lo + (hi - lo) * (i + 0.5) / n, p = std::exp(-0.5 * std::pow((x - mu) / sd, 2));
      z += p, m1 += p * x, m2 += p * x * x;
    }
    return Moments{m1 / z, m2 / z};
  };
  for (const auto& [mu, sd, lo, hi] : {std::array{1.0, 1.0, 0.5, 2.0}, std::array{3.0, 1.0, 1.0, 5.0}, std::array{2.0, 0.3, 1.0, 2.2}}) {
    const auto a = truncated_normal_moments(mu, sd, lo, hi), b = numeric(mu, sd, lo, hi);
    EXPECT_NEAR(a.mean, b.mean, 1e-6);
    EXPECT_NEAR(a.mean_square, b.mean_square, 1e-6);
  }
  EXPECT_NEAR(truncated_normal_moments(1.0, 1.0, 0.5, 2.0).mean, 1.2066, 1e-4);  // the sphere preset's R
  EXPECT_DOUBLE_EQ(truncated_normal_moments(3.0, 0.0, 1.0, 5.0).mean, 3.0);
}

// ---- runs ----

/// A small silo of round grains: 60 grains in W = 30 over an orifice of 10 (~4 d), rained in
/// fast, the gate opened after at most 1 T, a few T of discharge.
ScenarioParams tiny_silo(std::uint64_t seed = 1) {
  ScenarioParams p = *preset("silo", "quick");
  use_model(p, GrainModel::sphere);
  p.seed = seed;
  p.grains.count = 60;
  auto& s = silo_spec(p);
  s.width = 30.0;
  s.orifice = 10.0;
  s.fill_rate = 60.0;
  s.settle_max_time = 1.0;
  s.transient = 1.0;
  s.blocks = 4;
  p.duration.sim_time = 4.0;
  p.sampling.interval = 0.25;
  return p;
}

struct Outcome {
  std::vector<Sample> samples;
  std::vector<DomainEvent> events;
  Summary summary;
  std::string failure;
};

Outcome run_to_end(ScenarioRun& run, std::uint64_t chunk = 5000) {
  Outcome o;
  while (!run.finished()) {
    const auto st = run.advance(chunk);
    for (auto& s : run.drain_samples()) o.samples.push_back(s);
    for (auto& e : run.drain_events()) o.events.push_back(e);
    if (!st.ok) {
      o.failure = st.reason;
      break;
    }
  }
  if (const auto st = run.advance(0); o.failure.empty() && !st.ok) o.failure = st.reason;
  o.summary = run.summary();
  return o;
}

double summary_value(const Summary& s, const std::string& name) {
  for (const auto& [k, v] : s)
    if (k == name) return v;
  ADD_FAILURE() << "no summary value " << name;
  return NAN;
}

std::vector<const DomainEvent*> events_of(const Outcome& o, const std::string& type) {
  std::vector<const DomainEvent*> out;
  for (const auto& e : o.events)
    if (e.type == type) out.push_back(&e);
  return out;
}

TEST(SiloRun, FillsOpensDischargesAndRecycles) {
  auto run = must_build(tiny_silo());
  const auto o = run_to_end(run);
  ASSERT_TRUE(o.failure.empty()) << o.failure;
  const auto gate = events_of(o, "gate_opened");
  ASSERT_EQ(gate.size(), 1u);
  // Filled at 60 grains per T from t = 0, then at most settle_max_time.
  EXPECT_GT(gate[0]->t, 59.0 / 60.0);
  EXPECT_LT(gate[0]->t, 1.0 + 1.0 + 0.05);
  EXPECT_DOUBLE_EQ(gate[0]->fields[0].second, 60.0);
  EXPECT_TRUE(events_of(o, "clog").empty());
  // The run lasts sim_time after the gate opened (to a check step).
  EXPECT_NEAR(run.simulation().time(), gate[0]->t + 4.0, 0.021);
  // Beverloo with C ~ 0.6, k ~ 1.5 and a bulk density 0.8 says ~5 grains per T leave through
  // D_o = 4.1 d: about 20 in 4 T; more than 10 says it flows.
  const double out = summary_value(o.summary, "grains_discharged");
  EXPECT_GT(out, 10.0);
  // Recycling: every grain that left is put back (or waits to be), none is lost or made.
  EXPECT_LE(run.simulation().grains().size(), 60u);
  EXPECT_GE(run.simulation().grains().size(), 50u);
  // discharged_mass grows from 0 and flow_rate is its increments over the interval.
  double last = -1;
  bool opened = false;
  for (const auto& s : o.samples) {
    if (s.name == "discharged_mass") {
      EXPECT_GE(s.value, last);
      last = s.value;
    }
  }
  EXPECT_NEAR(last, summary_value(o.summary, "discharged_mass"), 1e-9);
  for (const auto& s : o.samples) {
    if (s.name != "flow_rate") continue;
    if (!opened && s.t < gate[0]->t) {
      EXPECT_EQ(s.value, 0.0);
    }
    opened = opened || s.t > gate[0]->t;
  }
  const double rate = summary_value(o.summary, "flow_rate_mean"), err = summary_value(o.summary, "flow_rate_err");
  EXPECT_GT(rate, 0.0);
  EXPECT_GT(err, 0.0);
  EXPECT_LT(err, rate);
  EXPECT_NEAR(summary_value(o.summary, "flow_window_start"), gate[0]->t + 1.0, 1e-9);
  EXPECT_NEAR(summary_value(o.summary, "grain_width_d"), 2 * 1.2066, 1e-3);
  EXPECT_LT(summary_value(o.summary, "max_overlap"), 0.5);
}

TEST(SiloRun, AnOrificeSmallerThanAGrainClogsAndEndsTheRun) {
  auto p = tiny_silo();
  silo_spec(p).orifice = 1.5;  // below the smallest grain's diameter (1.0) plus the rims' curve
  silo_spec(p).clog_time = 0.5;
  auto run = must_build(p);
  const auto o = run_to_end(run);
  ASSERT_TRUE(o.failure.empty()) << o.failure;
  const auto clog = events_of(o, "clog");
  ASSERT_EQ(clog.size(), 1u);
  const auto gate = events_of(o, "gate_opened");
  ASSERT_EQ(gate.size(), 1u);
  EXPECT_GT(clog[0]->t - gate[0]->t, 0.5);
  EXPECT_LT(clog[0]->t - gate[0]->t, 0.5 + 0.05 + 1.0);  // at most a few grains pass first
  EXPECT_NEAR(run.simulation().time(), clog[0]->t, 1e-9);  // end_on_clog: the run ends there
  EXPECT_EQ(summary_value(o.summary, "clogs"), 1.0);
}

TEST(SiloRun, WithoutEndOnClogTheRunGoesOn) {
  auto p = tiny_silo();
  silo_spec(p).orifice = 1.5;
  silo_spec(p).clog_time = 0.5;
  silo_spec(p).end_on_clog = false;
  p.duration.sim_time = 2.0;
  auto run = must_build(p);
  const auto o = run_to_end(run);
  ASSERT_TRUE(o.failure.empty()) << o.failure;
  ASSERT_EQ(events_of(o, "clog").size(), 1u);
  const auto gate = events_of(o, "gate_opened");
  EXPECT_NEAR(run.simulation().time(), gate[0]->t + 2.0, 0.021);
  EXPECT_GT(summary_value(o.summary, "clogged_time"), 0.5);
}

TEST(SiloRun, WithoutRecyclingTheSiloDrains) {
  auto p = tiny_silo();
  auto& s = silo_spec(p);
  s.recycle = false;
  s.orifice = 14.0;
  s.clog_time = 1.0;
  p.duration.sim_time = 0.0;  // until it drains or clogs
  auto run = must_build(p);
  const auto o = run_to_end(run, 20000);
  ASSERT_TRUE(o.failure.empty()) << o.failure;
  const auto drained = events_of(o, "drained"), clogged = events_of(o, "clog");
  ASSERT_EQ(drained.size() + clogged.size(), 1u);
  const double out = summary_value(o.summary, "grains_discharged");
  EXPECT_EQ(static_cast<double>(run.simulation().grains().size()), 60.0 - out);  // nothing put back
  // A flat floor keeps two heaps at the angle of repose beside the orifice.
  if (!drained.empty()) {
    EXPECT_GT(out, 20.0);
  }
}

TEST(SiloRun, CheckpointRestoresBitForBit) {
  // Interrupted once while filling and once while the gate swings open.
  const auto p = tiny_silo(3);
  auto whole = must_build(p);
  const auto a = run_to_end(whole, 3000);
  auto first = must_build(p);
  Outcome b;
  const auto stop_at = [&](ScenarioRun& run, double t) {
    while (!run.finished() && run.simulation().time() < t) {
      run.advance(1000);
      for (auto& s : run.drain_samples()) b.samples.push_back(s);
      for (auto& e : run.drain_events()) b.events.push_back(e);
    }
  };
  stop_at(first, 0.5);
  auto second = ScenarioRun::restore(p, first.checkpoint());
  const double gate_t = events_of(a, "gate_opened").at(0)->t;
  stop_at(second, gate_t + 0.3);
  auto third = ScenarioRun::restore(p, second.checkpoint());
  const auto rest = run_to_end(third, 7000);
  for (auto& s : rest.samples) b.samples.push_back(s);
  for (auto& e : rest.events) b.events.push_back(e);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t i = 0; i < a.samples.size(); ++i) {
    EXPECT_EQ(a.samples[i].name, b.samples[i].name);
    EXPECT_EQ(std::memcmp(&a.samples[i].value, &b.samples[i].value, sizeof(double)), 0) << a.samples[i].name << " at " << a.samples[i].t;
  }
  ASSERT_EQ(a.events.size(), b.events.size());
  const auto sa = a.summary, sb = rest.summary;
  for (const char* k : {"discharged_mass", "flow_rate_mean", "flow_rate_err", "grains_discharged"})
    EXPECT_EQ(summary_value(sa, k), summary_value(sb, k)) << k;
}

TEST(SiloRun, CompositeGrainsFillAndFlow) {
  auto p = *preset("silo", "quick");
  use_model(p, GrainModel::composite);
  p.grains.count = 40;
  auto& s = silo_spec(p);
  s.width = 70.0;    // a floor of two wall spheres (mean radius 3) on each side
  s.orifice = 27.0;  // 9 L: composite grains flow
  s.fill_rate = 40.0;
  s.settle_max_time = 1.0;
  s.transient = 0.5;
  s.blocks = 4;
  p.duration.sim_time = 3.0;  // the first grains need ~1.4 T to fall to the removal depth
  auto run = must_build(p);
  const auto o = run_to_end(run);
  ASSERT_TRUE(o.failure.empty()) << o.failure;
  EXPECT_EQ(events_of(o, "gate_opened").size(), 1u);
  EXPECT_GT(summary_value(o.summary, "grains_discharged"), 5.0);
  EXPECT_DOUBLE_EQ(summary_value(o.summary, "grain_width_d"), 3.0);  // L ~ N(3,1) on [1,5]: mean 3
}

TEST(SiloParams, SetupCostCountsTheWallsTheFillMakesTall) {
  // The estimate from the parameters alone against the walls build() places, for a tiny
  // silo of spheres and the quick preset's composite grains (walls ~3x taller than the
  // floor is wide). Random radii of relative sd 0.3 (truncated at +-2 sd) put a column's
  // count within a few % of length / (2 mean) over tens of spheres: 15 % covers it.
  auto tall = *preset("silo", "quick");
  for (const auto& p : {tiny_silo(), tall}) {
    const auto cost = setup_cost(p);
    auto built = ScenarioRun::build(p);
    ASSERT_TRUE(std::holds_alternative<ScenarioRun>(built));
    const auto placed = static_cast<double>(std::get<ScenarioRun>(built).simulation().wall_sphere_count());
    EXPECT_NEAR(cost.wall_spheres, placed, 0.15 * placed) << "width " << silo_spec(p).width;
    // The side walls outnumber the floor: the grain count is what makes them many.
    EXPECT_EQ(cost.wall_pointer, "/grains/count");
  }
}

TEST(SiloParams, RulesNameTheField) {
  const auto first_error = [](const ScenarioParams& p) {
    const auto errors = validate(p);
    return errors.empty() ? std::string() : errors.front().pointer;
  };
  auto p = tiny_silo();
  EXPECT_EQ(first_error(p), "");
  auto q = p;
  silo_spec(q).orifice = 29.0;  // no floor left beside it
  EXPECT_EQ(first_error(q), "/silo/orifice");
  q = p;
  q.duration.sim_time = 0.0;  // recycling never ends
  EXPECT_EQ(first_error(q), "/duration/sim_time");
  q = p;
  q.material.g = 0.0;
  EXPECT_EQ(first_error(q), "/material/g");
  q = p;
  silo_spec(q).transient = 4.0;
  EXPECT_EQ(first_error(q), "/silo/transient");
  q = p;
  silo_spec(q).blocks = 1;
  EXPECT_EQ(first_error(q), "/silo/blocks");
  // The table lists the silo's fields with units.
  bool found = false;
  for (const auto& info : parameter_table("silo"))
    if (info.pointer == "/silo/orifice") {
      found = true;
      EXPECT_EQ(info.unit, "L");
    }
  EXPECT_TRUE(found);
}

}  // namespace
