// The drum's steady-state protocol: the stationarity test, the transient's end and the mean's
// error on synthetic series with a known answer, slip events on a known sawtooth, and a small
// real drum run that turns until steady and reports the protocol's fields consistently.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <string>

#include "drum/drum.hpp"
#include "drum/drum_state.hpp"
#include "granular/scenes/scenario.hpp"
#include "granular/scenes/steady_state.hpp"

using namespace granular::scenes;

namespace {

// AR(1) noise x_{i+1} = phi x_i + sqrt(1 - phi^2) sigma e: stationary with sd sigma and
// integrated autocorrelation time tau = (1 + phi) / (2 (1 - phi)) samples.
std::vector<double> ar1(std::size_t n, double phi, double sigma, std::uint32_t seed) {
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> e(0.0, 1.0);  // the test's own noise: any stream will do
  std::vector<double> x(n);
  double v = sigma * e(gen);
  for (auto& a : x) {
    a = v;
    v = phi * v + std::sqrt(1 - phi * phi) * sigma * e(gen);
  }
  return x;
}

// Theta(t): a ramp from 0 to 30 deg over [0, t_r) (the pile turning rigidly), then 30 deg
// plus AR(1) noise of sd 1 deg, sampled every 0.5 T.
struct Synthetic {
  std::vector<double> t, v;
};
Synthetic ramp_then_noise(double t_r, double t_end, double phi, std::uint32_t seed) {
  Synthetic s;
  const auto n = static_cast<std::size_t>(t_end / 0.5);
  const auto noise = ar1(n, phi, 1.0, seed);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = 0.5 * static_cast<double>(i);
    s.t.push_back(t);
    s.v.push_back(t < t_r ? 30.0 * t / t_r : 30.0 + noise[i]);
  }
  return s;
}

}  // namespace

TEST(SteadyState, TransientEndsWhereTheRampEnds) {
  // Windows of 500 T in blocks of 62.5 T (a drum of 1000 T per revolution); the ramp ends at
  // 200 T. No window starts before the first fall of 2 deg has ended (a few to 25 T after
  // the ramp's end in this noise), so the first candidate is the grid point after it. Over
  // 100 noise seeds, a stationary window fails the two 95 % tests about 1 time in 10, so
  // the end is found within a block of the ramp's end for most seeds, and within one
  // window of the first fall's end for all.
  StationarityRule rule;
  rule.window = 500.0;
  const double block = rule.window / rule.blocks, t_r = 200.0;
  int within_one_block = 0;
  for (std::uint32_t seed = 1; seed <= 100; ++seed) {
    const auto s = ramp_then_noise(t_r, 2000.0, 0.8, seed);
    std::size_t tested = 0;
    const double ts = transient_end(s.t, s.v, 0.0, s.t.back(), rule, tested);
    const double gate = first_fall_end(s.t, s.v, 0.0, s.t.back(), rule.first_fall);
    ASSERT_GE(gate, t_r) << "seed " << seed << ": the ramp has no fall of 2 deg";
    ASSERT_GE(ts, gate) << "seed " << seed << ": a window starting before the first fall passed";
    EXPECT_LE(ts, gate + rule.window) << "seed " << seed;
    if (ts <= t_r + block) ++within_one_block;
    // Asking again with more data, window by window, finds the same end.
    std::size_t again = 0;
    double online = -1;
    for (double now = 0; now <= s.t.back() && online < 0; now += 10.0)
      online = transient_end(s.t, s.v, 0.0, now, rule, again);
    EXPECT_EQ(online, ts) << "seed " << seed;
  }
  EXPECT_GE(within_one_block, 85);  // 93 measured; 90 % expected, less for correlated windows
  // A ramp that never ends is never stationary.
  Synthetic ramp;
  for (int i = 0; i < 4000; ++i) ramp.t.push_back(0.5 * i), ramp.v.push_back(0.01 * i);
  std::size_t tested = 0;
  EXPECT_LT(transient_end(ramp.t, ramp.v, 0.0, ramp.t.back(), rule, tested), 0.0);
}

namespace {

// The failure of the ungated half-revolution rule in the quick drum at 8 Omega_0
// (docs/reproduction/steady/): Theta rises with the drum turning the pile rigidly, at
// 360 deg per revolution, from 0 to a first avalanche at 33-37 deg (about 0.1 revolution);
// then stick-slip: drops of 4-9 deg within 0.005 revolution, reloading at 60 deg per
// revolution to the next failure at 31-35 deg (about 10 slips per revolution, mean about
// 29 deg, sd about 2 deg), plus AR(1) noise of sd 0.5 deg (phi = 0.8). One revolution is
// 1000 T, sampled every 0.5 T. first_slip_end is where the first drop ends.
struct StickSlip {
  std::vector<double> t, v;
  double first_slip_end = 0;
};
StickSlip ramp_then_stick_slip(double rigid_revolutions, double revolutions, std::uint32_t seed) {
  StickSlip s;
  const double rev = 1000.0, dt = 0.5, rigid = 360.0 / rev, reload = 60.0 / rev, fall_time = 0.005 * rev;
  std::mt19937_64 gen(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const auto n = static_cast<std::size_t>(revolutions * rev / dt);
  const auto noise = ar1(n, 0.8, 0.5, seed + 7777);
  double theta = 0, top = 33 + 4 * U(gen), drop = 0, fall_left = 0;
  bool ramp = true;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = dt * static_cast<double>(i);
    if (fall_left > 0) {
      theta -= drop * dt / fall_time, fall_left -= dt;
      if (fall_left <= 0 && s.first_slip_end == 0) s.first_slip_end = t;
    } else if (theta >= top && !(ramp && t < rigid_revolutions * rev)) {
      ramp = false;
      drop = 4 + 5 * U(gen), fall_left = fall_time, top = 31 + 4 * U(gen);
    } else {
      theta += (ramp ? rigid : reload) * dt;
    }
    s.t.push_back(t), s.v.push_back(theta + noise[i]);
  }
  return s;
}

}  // namespace

TEST(SteadyState, RigidRampBeforeTheFirstAvalancheIsNeverStationary) {
  // The drum's own rule (one-revolution windows of 8 blocks, gated on the first fall of
  // 2 deg) at a revolution of 1000 T.
  ScenarioParams p = *preset("drum", "quick");
  drum_spec(p).omega = 2 * std::numbers::pi / 1000.0;
  const auto rule = DrumState::stationarity_rule(p);
  ASSERT_NEAR(rule.window, 1000.0, 1e-9);
  const double block = rule.window / rule.blocks;
  // The half-revolution rule without the gate (last session's) on the same series: it
  // declares the transient over inside the ramp for many seeds, as it did in the real runs.
  StationarityRule old_rule;
  old_rule.window = 500.0, old_rule.gated = false;
  int old_inside_ramp = 0, within_one_block = 0;
  double latest = 0;
  for (std::uint32_t seed = 1; seed <= 100; ++seed) {
    const auto s = ramp_then_stick_slip(0.0, 4.0, seed);
    std::size_t tested_old = 0;
    const double ts_old = transient_end(s.t, s.v, 0.0, s.t.back(), old_rule, tested_old);
    if (ts_old >= 0 && ts_old < s.first_slip_end) ++old_inside_ramp;
    std::size_t tested = 0;
    const double ts = transient_end(s.t, s.v, 0.0, s.t.back(), rule, tested);
    ASSERT_GE(ts, s.first_slip_end) << "seed " << seed << ": a window holding the rigid ramp passed";
    // Found on the first grid point after the first slip or a few blocks later: a
    // stationary window fails the two 95 % tests about 1 time in 10.
    if (ts <= s.first_slip_end + block) ++within_one_block;
    latest = std::max(latest, ts - s.first_slip_end);
    // Online, window by window, the same end.
    std::size_t again = 0;
    double online = -1;
    for (double now = 0; now <= s.t.back() && online < 0; now += 10.0) online = transient_end(s.t, s.v, 0.0, now, rule, again);
    EXPECT_EQ(online, ts) << "seed " << seed;
  }
  EXPECT_GE(old_inside_ramp, 20) << "the synthetic series no longer reproduces the failure";
  // Measured: the old rule inside the ramp for 95 of 100 seeds; the drum's rule within a
  // block of the first slip's end for 89, at most 3.2 blocks after it.
  EXPECT_GE(within_one_block, 80);  // on the first candidate, or the next
  EXPECT_LE(latest, rule.window);   // always within one window of the first slip's end
  // A pile turning rigidly for longer than the windows (3 revolutions, with noise, no
  // avalanche) is never stationary, nor one turning rigidly for 1.5 revolutions when the
  // series ends before a window after its first avalanche has passed.
  for (std::uint32_t seed = 1; seed <= 20; ++seed) {
    const auto r = ramp_then_stick_slip(10.0, 3.0, seed);
    std::size_t tested = 0;
    EXPECT_LT(transient_end(r.t, r.v, 0.0, r.t.back(), rule, tested), 0.0) << "seed " << seed;
    const auto q = ramp_then_stick_slip(1.5, 2.4, seed);
    tested = 0;
    EXPECT_LT(transient_end(q.t, q.v, 0.0, q.t.back(), rule, tested), 0.0) << "seed " << seed;
  }
}

TEST(SteadyState, StandardErrorFollowsTheAutocorrelationTime) {
  // AR(1), phi = 0.8: tau = 4.5 samples, so the mean's standard error is sigma sqrt(9 / n).
  const double phi = 0.8, tau = (1 + phi) / (2 * (1 - phi));
  {
    const std::size_t n = 40000;
    const auto m = correlated_mean(ar1(n, phi, 1.0, 7));
    // The windowed tau estimate has a relative sd of about sqrt(2 (2M + 1) / n) = 0.05 at
    // M = 5 tau, and the sd's own error is below 1 %: 15 % is 3 sd.
    EXPECT_NEAR(m.tau_samples, tau, 0.15 * tau);
    EXPECT_NEAR(m.sem, std::sqrt(2 * tau / static_cast<double>(n)), 0.15 * std::sqrt(2 * tau / static_cast<double>(n)));
  }
  // Coverage: the true mean (0) lies within 1.96 sem in about 95 % of series. 400 series of
  // 2000 samples: the binomial sd of the fraction is 1.1 %; the window's small negative
  // bias (the tail past M is cut) lowers it by a percent or two, so [0.90, 0.98].
  int inside = 0;
  for (std::uint32_t seed = 1; seed <= 400; ++seed) {
    const auto m = correlated_mean(ar1(2000, phi, 1.0, 1000 + seed));
    if (std::fabs(m.mean) <= 1.96 * m.sem) ++inside;
  }
  EXPECT_GE(inside, 360);
  EXPECT_LE(inside, 392);
  // Uncorrelated data: tau = 1/2, sem = sd / sqrt(n).
  const auto w = correlated_mean(ar1(20000, 0.0, 2.0, 3));
  EXPECT_NEAR(w.tau_samples, 0.5, 0.1);
  EXPECT_NEAR(w.sem, w.sd / std::sqrt(20000.0), 0.2 * w.sd / std::sqrt(20000.0));
}

TEST(SteadyState, SlipEventsOfASawtooth) {
  // Loads at 0.2 deg/T for 15 T (3 deg), then falls 3 deg in 2 T: 10 teeth. Every fall of
  // 3 deg is an event; a 1 deg dip is not (below the 2 deg drop), nor a 3 deg fall that
  // takes 40 T when the rule allows 20.
  Synthetic s;
  double t = 0, v = 20;
  const auto push = [&](double dt, double dv, int n) {
    for (int i = 0; i < n; ++i) t += dt, v += dv, s.t.push_back(t), s.v.push_back(v);
  };
  for (int k = 0; k < 10; ++k) push(0.5, 0.1, 30), push(0.5, -0.75, 4);
  push(0.5, 0.1, 30), push(0.5, -0.25, 4);   // a 1 deg dip
  push(0.5, 0.1, 30), push(0.5, -0.0375, 80);  // 3 deg in 40 T
  push(0.5, 0.1, 10);
  SlipRule rule;
  rule.max_duration = 20.0;
  const auto e = slip_events(s.t, s.v, rule);
  ASSERT_EQ(e.size.size(), 10u);
  for (std::size_t i = 0; i < e.size.size(); ++i) {
    EXPECT_NEAR(e.size[i], 3.0, 1e-9);
    EXPECT_NEAR(e.duration[i], 2.0, 1e-9);
  }
  rule.max_duration = 0;  // no bound: the slow fall counts too
  EXPECT_EQ(slip_events(s.t, s.v, rule).size.size(), 11u);
}

namespace {

// A small, fast drum: 24 spheres of R ~ 0.8 in D = 16 under strong gravity (as the golden
// series), turning at 1 rad/T (6.28 T per revolution), sampled every 0.02 T.
ScenarioParams protocol_drum(std::uint64_t seed) {
  ScenarioParams p = *preset("drum", "quick");
  use_model(p, GrainModel::sphere);
  p.seed = seed;
  p.grains.count = 24;
  p.grains.size_mean = 0.8, p.grains.size_sd = 0.15, p.grains.size_min = 0.6, p.grains.size_max = 1.0;
  drum_spec(p).diameter = 16.0;
  drum_spec(p).omega = 1.0;
  drum_spec(p).settle_max_time = 0.6;
  p.material.g = 200.0;
  p.sampling.interval = 0.02;
  p.duration.sim_time = 0.0, p.duration.revolutions = 0.0;  // the protocol
  return p;
}

std::map<std::string, double> run_to_end(ScenarioRun& run) {
  while (!run.finished()) {
    const auto s = run.advance(20000);
    if (!s.ok) ADD_FAILURE() << s.reason;
    if (!s.ok) break;
    run.drain_samples(), run.drain_events();
  }
  std::map<std::string, double> m;
  for (const auto& [k, v] : run.summary()) m[k] = v;
  return m;
}

}  // namespace

TEST(SteadyState, DrumTurnsUntilSteadyThenOneRevolution) {
  const auto p = protocol_drum(3);
  const double rev = 2 * std::numbers::pi / drum_spec(p).omega;
  auto built = ScenarioRun::build(p);
  ASSERT_TRUE(std::holds_alternative<ScenarioRun>(built));
  auto& run = std::get<ScenarioRun>(built);
  const auto s = run_to_end(run);
  for (const char* k : {"transient_time", "revolutions_measured", "theta_mean_deg", "theta_sem_deg", "slip_events",
                        "slip_size_mean_deg", "slip_size_max_deg", "v_bar_mean", "v_bar_sem", "steady_state",
                        "measure_start", "creep_number", "creep_number_label_only"})
    ASSERT_TRUE(s.count(k)) << k;
  ASSERT_EQ(s.at("steady_state"), 1.0);
  // The run ends at the first check (0.02 T) at or after the transient's end + 1 revolution.
  EXPECT_NEAR(s.at("revolutions_measured"), 1.0, 0.021 / rev);
  EXPECT_NEAR(s.at("measure_start"), s.at("rotation_start") + s.at("transient_time"), 1e-9);
  EXPECT_LE(s.at("sim_time") - s.at("rotation_start"), drum_spec(p).max_revolutions * rev + 0.021);
  // The transient starts on the test's grid (multiples of 1/8 revolution).
  const double k = s.at("transient_time") / (rev / 8);
  EXPECT_NEAR(k, std::round(k), 1e-6);
  EXPECT_GT(s.at("theta_sem_deg"), 0.0);
  EXPECT_LE(s.at("theta_sem_deg"), s.at("theta_sd_deg"));
  EXPECT_NEAR(s.at("slips_per_revolution") * s.at("revolutions_measured"), s.at("slip_events"), 1e-9);
  if (s.at("slip_events") > 0) {
    EXPECT_GE(s.at("slip_size_mean_deg"), 2.0);
    EXPECT_GE(s.at("slip_size_max_deg"), s.at("slip_size_mean_deg"));
  }
  EXPECT_EQ(s.at("creep_number_label_only"), 0.0);  // Haff-Werner spheres
  // Xi = mu g 2 / (gamma_s Omega D / 2).
  EXPECT_NEAR(s.at("creep_number"), p.material.mu * p.material.g * 2 / (p.material.gamma_s * 1.0 * 8.0), 1e-12);
}

TEST(SteadyState, RestoredProtocolRunEndsAsTheUninterruptedOne) {
  // The transient's end is not checkpointed; a restored run finds it again from its samples.
  const auto p = protocol_drum(5);
  auto a = std::get<ScenarioRun>(ScenarioRun::build(p));
  const auto whole = run_to_end(a);
  const double rev = 2 * std::numbers::pi / drum_spec(p).omega;
  // Checkpointed while the windows are still being tested (0.2 revolution into the
  // rotation: the first window ends at 1 at the earliest) and after the transient's end was found.
  for (const double t_stop : {whole.at("rotation_start") + 0.2 * rev, whole.at("measure_start") + 0.6 * rev}) {
    auto b = std::get<ScenarioRun>(ScenarioRun::build(p));
    while (!b.finished() && b.progress().sim_time < t_stop) b.advance(500), b.drain_samples(), b.drain_events();
    ASSERT_FALSE(b.finished());
    auto c = ScenarioRun::restore(p, b.checkpoint());
    const auto resumed = run_to_end(c);
    for (const char* k : {"transient_time", "rotation_end", "theta_mean_deg", "theta_sem_deg", "slip_events", "sim_time"})
      EXPECT_EQ(resumed.at(k), whole.at(k)) << k << " resumed at " << t_stop;
  }
}

TEST(SteadyState, DryRunCountsTheRevolutionCap) {
  auto p = protocol_drum(1);
  const auto e3 = std::get<Estimate>(estimate(p));
  drum_spec(p).max_revolutions = 6.0;
  const auto e6 = std::get<Estimate>(estimate(p));
  const double rev = 2 * std::numbers::pi;
  // Three more revolutions at the same dt, to within one check step per phase.
  EXPECT_NEAR(e6.sim_time - e3.sim_time, 3 * rev, 0.1);
  // Refusals: a cap below the measurement, a drum at rest, sampling too coarse to test.
  drum_spec(p).max_revolutions = 0.5;
  auto errs = validate(p);
  ASSERT_FALSE(errs.empty());
  EXPECT_EQ(errs.front().pointer, "/duration/max_revolutions");
  p = protocol_drum(1);
  drum_spec(p).omega = 0.0;
  errs = validate(p);
  ASSERT_FALSE(errs.empty());
  EXPECT_EQ(errs.front().pointer, "/duration/sim_time");
  p = protocol_drum(1);
  p.sampling.interval = 0.4;  // > 2 pi / 1 / 8 / 4 = 0.196
  errs = validate(p);
  ASSERT_FALSE(errs.empty());
  EXPECT_EQ(errs.front().pointer, "/sampling/interval");
}

// ---- the heap's predicted static overlap (heap_overlap.hpp) ----
#include "heap/heap.hpp"
#include "heap/heap_overlap.hpp"

TEST(HeapOverlap, PredictsTheMeasuredFailureAndScalesWithHeightOverStiffness) {
  ScenarioParams p = *preset("heap", "quick");
  heap_spec(p).platform_length = 0.0;
  p.grains.count = 630;
  // The calibration point: a quick composite heap on the unbounded plane failed at 630
  // grains with an overlap of 0.80 (issue 15); c = 1.7 is 0.80 / 0.47, rounded to 2 digits.
  const auto at630 = heap_static_overlap(p);
  ASSERT_TRUE(at630.predicted);
  EXPECT_NEAR(at630.overlap, 0.80, 0.02);
  EXPECT_NEAR(at630.height, 65.0, 1.5);
  // H ~ sqrt(N): 1000 grains are over the limit, 250 over half of it, the reproduction's
  // 160 (0.3997) just under half.
  p.grains.count = 1000;
  EXPECT_NEAR(heap_static_overlap(p).overlap / at630.overlap, std::sqrt(1000.0 / 630.0), 1e-9);
  EXPECT_GE(heap_static_overlap(p).overlap, p.health.max_overlap);
  EXPECT_GE(std::get<Estimate>(estimate(p)).static_overlap, p.health.max_overlap);
  p.grains.count = 250;
  EXPECT_GE(heap_static_overlap(p).overlap, 0.5 * p.health.max_overlap);
  p.grains.count = 160;
  EXPECT_LT(heap_static_overlap(p).overlap, 0.5 * p.health.max_overlap);
  // Overlap ~ 1/Y; a finite platform caps the height at (P/2) tan 30 deg.
  p.grains.count = 1000;
  p.material.Y *= 4;
  EXPECT_NEAR(heap_static_overlap(p).overlap * 4, at630.overlap * std::sqrt(1000.0 / 630.0), 1e-9);
  p.material.Y /= 4;
  heap_spec(p).platform_length = 100.0;
  EXPECT_NEAR(heap_static_overlap(p).height, 50.0 * std::tan(std::numbers::pi / 6), 1e-9);
  EXPECT_LT(heap_static_overlap(p).overlap, 0.5 * p.health.max_overlap);
  // Other normal laws are not predicted (nothing refused or warned).
  p.material.normal_law = "hertz";
  EXPECT_FALSE(heap_static_overlap(p).predicted);
  EXPECT_EQ(std::get<Estimate>(estimate(p)).static_overlap, 0.0);
}
