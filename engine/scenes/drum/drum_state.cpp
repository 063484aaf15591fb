// The drum's run: rows poured into the drum at rest, settling (kinetic energy or time cap),
// clockwise rotation; Theta, v_bar and their statistics; the drum's steps for the estimate.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "drum/drum_state.hpp"
#include "granular/scenes/analysis.hpp"
#include "granular/scenes/steady_state.hpp"

namespace granular::scenes {
namespace {

/// One revolution at omega (unit: T); 0 for a drum at rest.
double revolution(const ScenarioParams& P) {
  const double om = drum_spec(P).omega;
  return om > 0 ? 2.0 * std::numbers::pi / om : 0.0;
}

/// Rotation time after settling: sim_time, else the revolutions at omega, else (the
/// steady-state protocol) its cap max_revolutions (unit: T).
double rotation_time(const ScenarioParams& P) {
  if (P.duration.sim_time > 0) return P.duration.sim_time;
  if (P.duration.revolutions > 0) return P.duration.revolutions * revolution(P);
  return drum_spec(P).max_revolutions * revolution(P);
}

}  // namespace

bool DrumState::protocol(const ScenarioParams& P) { return !(P.duration.sim_time > 0) && !(P.duration.revolutions > 0); }

StationarityRule DrumState::stationarity_rule(const ScenarioParams& P) {
  StationarityRule r;
  r.window = kWindowRevolutions * revolution(P);  // 0 at rest: nothing is ever tested
  // No window before the pile's first failure: a fall of the slip drop from a turning
  // maximum, at any speed (a creeping pile fails slowly; the rigid ramp never falls).
  r.gated = true;
  r.first_fall = slip_rule(P);
  r.first_fall.max_duration = 0.0;
  return r;
}

SlipRule DrumState::slip_rule(const ScenarioParams& P) {
  SlipRule r;
  r.drop = kSlipDropDeg;
  r.reversal = kSlipReversalDeg;
  r.max_duration = kSlipMaxRevolutions * revolution(P);
  return r;
}

double DrumState::row_wait_of(const ScenarioParams& P) {
  // A row falls about its own height 2 h_max; wait twice that fall time between rows.
  const double h_max = half_extent(P.grains, P.grains.size_max);
  return P.material.g > 0 ? 2.0 * std::sqrt(2.0 * 2.0 * h_max / P.material.g) : 0.0;
}

std::optional<BuildError> DrumState::build(RunCore& core) {
  const auto& P = core.params;
  const auto& g = P.grains;
  const auto& d = drum_spec(P);
  wall_motion = core.sim.add_wall_motion({{0.0, 0.0}, 0.0});  // at rest while settling
  build_ring(core.sim, core.rng, d.diameter, g.size_mean, d.wall_size_sd, wall_motion, core.cancel);
  // Grains are poured in rows, each grain in its own axis-aligned box (half-side
  // half_extent(), composite grains tilted by at most 0.1 rad), boxes a small gap apart,
  // so no two bodies overlap. Capacity check first: every grain must fit with the rows
  // stacked unsettled. Then the first row goes in at the bottom; check() adds the next row
  // just above the bed each row_wait, so no grain falls further than about a row
  // (dropping a drum-full at once hits the wall at ~sqrt(2 g D) and overlaps deeply).
  pending_sizes.resize(static_cast<std::size_t>(g.count));
  for (auto& v : pending_sizes) v = draw_size(core.rng, g);
  const double gap = 0.02 * g.size_mean;
  const double R_in = d.diameter / 2 - gap;
  const double h_max = half_extent(g, g.size_max);
  std::size_t fit = 0;
  double y_bottom = -R_in;
  while (fit < pending_sizes.size() && y_bottom + 2 * h_max <= R_in) {
    check_cancel(core.cancel);
    const double y_far = std::max(std::fabs(y_bottom), std::fabs(y_bottom + 2 * h_max));
    const double half_chord = std::sqrt(std::max(0.0, R_in * R_in - y_far * y_far));
    double x = -half_chord, row_h = 0;
    while (fit < pending_sizes.size()) {
      const double h = half_extent(g, pending_sizes[fit]);
      if (x + 2 * h > half_chord) break;
      x += 2 * h + gap;
      row_h = std::max(row_h, 2 * h);
      ++fit;
    }
    y_bottom += (row_h > 0 ? row_h : 2 * h_max) + gap;
  }
  if (fit < pending_sizes.size())
    return BuildError{"/grains/count", "is " + std::to_string(g.count) + "; only " + std::to_string(fit) +
                                           " grains fit in a drum of diameter " + fmt_num(d.diameter) +
                                           " when placed without overlap; accepted: fewer grains or a larger "
                                           "/drum/diameter"};
  phase_ = Phase::settling;
  row_wait = row_wait_of(P);
  pour_row(core, -R_in);
  return std::nullopt;
}

DrumState::RowBand DrumState::row_band(const ScenarioParams& P, const std::vector<double>& sizes, std::size_t from,
                                       double y_bottom) {
  const auto& g = P.grains;
  const double gap = 0.02 * g.size_mean;
  const double R_in = drum_spec(P).diameter / 2 - gap;
  const double h_max = half_extent(g, g.size_max);
  // Raise the band until the chord holds at least the next grain (the bottom of a circle
  // holds nothing).
  auto chord_at = [&](double yb) {
    const double y_far = std::max(std::fabs(yb), std::fabs(yb + 2 * h_max));
    return std::sqrt(std::max(0.0, R_in * R_in - y_far * y_far));
  };
  if (from < sizes.size()) {
    const double need = 2 * half_extent(g, sizes[from]);
    while (y_bottom + 2 * h_max <= R_in && 2 * chord_at(y_bottom) < need) y_bottom += 0.1 * h_max;
  }
  RowBand b{y_bottom, chord_at(y_bottom), 0};
  for (double x = -b.half_chord; from + b.count < sizes.size(); ++b.count) {
    const double h = half_extent(g, sizes[from + b.count]);
    if (x + 2 * h > b.half_chord) break;
    x += 2 * h + gap;
  }
  return b;
}

std::size_t DrumState::pour_row(RunCore& core, double y_bottom) {
  const auto& P = core.params;
  const auto& g = P.grains;
  const double gap = 0.02 * g.size_mean;
  const double h_max = half_extent(g, g.size_max);
  const RowBand band = row_band(P, pending_sizes, next_pending, y_bottom);
  double x = -band.half_chord;
  for (std::size_t placed = 0; placed < band.count; ++placed) {
    const double size = pending_sizes[next_pending];
    const double h = half_extent(g, size);
    const double angle = g.model == GrainModel::composite ? (core.rng.uniform() - 0.5) * 0.2 : 0.0;
    add_grain(core.sim, g, {x + h, band.y_bottom + h}, size, angle);
    x += 2 * h + gap;
    ++next_pending;
  }
  last_insert = core.sim.time();
  settle_min_time = last_insert + (P.material.g > 0 ? std::sqrt(2 * 2 * h_max / P.material.g) : 0.0);
  return band.count;
}

std::size_t DrumState::pour_next_row(RunCore& core) {
  const auto& P = core.params;
  return pour_row(core, grain_top(core.sim, -drum_spec(P).diameter / 2) + 0.02 * P.grains.size_mean);
}

void DrumState::check(RunCore& core) {
  auto& sim = core.sim;
  const double t = sim.time();
  const auto& P = core.params;
  const auto& d = drum_spec(P);
  if (phase_ == Phase::settling) {
    if (next_pending < pending_sizes.size()) {
      if (t - last_insert >= row_wait - 0.5 * sim.dt()) {
        if (pour_next_row(core) == 0)
          core.fail("pouring: no room above the bed for the remaining " +
                    std::to_string(pending_sizes.size() - next_pending) + " grains (/grains/count)");
      }
      return;
    }
    // Settled: kinetic energy per grain below the threshold once the last row has had
    // its fall time, or settle_max_time after the last row went in.
    const double n = static_cast<double>(std::max<std::size_t>(1, sim.grains().size()));
    const bool calm = d.settle_ke_per_grain > 0 && t >= settle_min_time &&
                      kinetic_energy(sim) / n < d.settle_ke_per_grain;
    if (calm || t - last_insert >= d.settle_max_time - 0.5 * sim.dt()) {
      phase_ = Phase::rotating;
      rotate_start = t;
      rotate_end = t + rotation_time(P);
      sim.set_wall_omega(wall_motion, -d.omega);  // engine: negative = clockwise
      core.events.push_back({"rotation_started", t, {{"omega", d.omega}}});
    }
  } else {
    // The protocol: once a window of Theta is stationary, turn revolutions_after_transient
    // more from its start (capped at max_revolutions). Not checkpointed: a restored run
    // finds the same window again from the samples it kept.
    if (protocol(P) && transient_at < 0) {
      transient_at = transient_end(theta_t, theta_v, rotate_start, t, stationarity_rule(P), windows_tested);
      if (transient_at >= 0)
        rotate_end = std::min(rotate_end, transient_at + d.revolutions_after_transient * revolution(P));
    }
    if (t >= rotate_end - 0.5 * sim.dt()) core.finish();
  }
}

void DrumState::sample(RunCore& core) {
  const auto& sim = core.sim;
  const auto gs = grain_state(sim);
  double M = 0, cx = 0, cy = 0;
  for (std::size_t i = 0; i < gs.m.size(); ++i) M += gs.m[i], cx += gs.m[i] * gs.x[i], cy += gs.m[i] * gs.y[i];
  if (!(M > 0)) return;
  const double theta = drum_theta(cx / M, cy / M, 0.0, 0.0);
  // Surface layer: columns two mean sizes wide, grains within one mean size of the top.
  const double s = mean_grain_width(core.params.grains);
  const auto layer = surface_layer(gs.x, gs.y, 0.0, 0.0, theta, 2.0 * s, s);
  double vbar = 0;
  for (auto i : layer) vbar += std::hypot(gs.vx[i], gs.vy[i]);
  if (!layer.empty()) vbar /= static_cast<double>(layer.size());
  const double deg = theta * 180.0 / std::numbers::pi;
  core.push("theta", deg);
  core.push("v_bar", vbar);
  core.push("kinetic_energy", kinetic_energy(sim));
  core.push("contacts", static_cast<double>(sim.contact_count()));
  if (phase_ == Phase::rotating && !core.done) {
    theta_t.push_back(sim.time());
    theta_v.push_back(deg);
    vbar_v.push_back(vbar);
  }
}

void DrumState::progress(const RunCore& core, Progress& p) const {
  const auto& P = core.params;
  const auto& d = drum_spec(P);
  const double rot = P.duration.sim_time > 0 ? P.duration.sim_time : (d.omega > 0 ? rotation_time(P) : 0);
  p.sim_time_end = rotate_start >= 0 ? rotate_end : d.settle_max_time + rot;
  p.fraction = p.sim_time_end > 0 ? std::min(1.0, p.sim_time / p.sim_time_end) : 0.0;
}

void DrumState::summarize(const RunCore& core, Summary& out) const {
  const auto& P = core.params;
  const auto& d = drum_spec(P);
  const double rev = revolution(P), t_end = core.sim.time();
  // The measured window starts where the transient ends (the first stationary window); a
  // run in which no window is stationary (too short, or still drifting) is summarised over
  // the second half of its rotation, as before the protocol, with steady_state = 0.
  std::size_t tested = 0;
  const double ts = rotate_start >= 0 ? transient_end(theta_t, theta_v, rotate_start, t_end, stationarity_rule(P), tested) : -1.0;
  const bool steady = ts >= 0;
  const double from = steady ? ts : rotate_start + 0.5 * (rotate_end - rotate_start);
  const auto first = static_cast<std::size_t>(std::lower_bound(theta_t.begin(), theta_t.end(), from) - theta_t.begin());
  const std::span<const double> tw(theta_t.data() + first, theta_t.size() - first);
  const std::span<const double> th(theta_v.data() + first, theta_v.size() - first);
  const std::span<const double> vb(vbar_v.data() + first, vbar_v.size() - first);
  const double interval = tw.size() > 1 ? (tw.back() - tw.front()) / static_cast<double>(tw.size() - 1) : 0.0;
  const auto T = correlated_mean(th), V = correlated_mean(vb);
  const auto slips = slip_events(tw, th, slip_rule(P));
  const auto S = mean_sd(slips.size);
  out.emplace_back("steady_state", steady ? 1.0 : 0.0);
  out.emplace_back("transient_time", steady ? ts - rotate_start : std::max(0.0, t_end - rotate_start));
  out.emplace_back("measure_start", from);
  out.emplace_back("revolutions_measured", steady && rev > 0 ? (t_end - ts) / rev : 0.0);
  out.emplace_back("theta_mean_deg", T.mean);
  out.emplace_back("theta_sd_deg", T.sd);
  out.emplace_back("theta_sem_deg", T.sem);
  out.emplace_back("theta_autocorrelation_time", T.tau_samples * interval);
  out.emplace_back("theta_samples", static_cast<double>(T.n));
  out.emplace_back("slip_events", static_cast<double>(slips.size.size()));
  out.emplace_back("slip_size_mean_deg", S.mean);
  out.emplace_back("slip_size_sd_deg", S.sd);
  out.emplace_back("slip_size_max_deg", slips.size.empty() ? 0.0 : *std::max_element(slips.size.begin(), slips.size.end()));
  out.emplace_back("slips_per_revolution",
                   rev > 0 && tw.size() > 1 ? static_cast<double>(slips.size.size()) / ((t_end - from) / rev) : 0.0);
  out.emplace_back("v_bar_mean", V.mean);
  out.emplace_back("v_bar_sd", V.sd);
  out.emplace_back("v_bar_sem", V.sem);
  out.emplace_back("v_bar_max", vb.empty() ? 0.0 : *std::max_element(vb.begin(), vb.end()));
  out.emplace_back("rotation_start", rotate_start);
  out.emplace_back("rotation_end", rotate_end);
  out.emplace_back("omega", d.omega);
  if (const double xi = creep_number(P); xi > 0) {
    out.emplace_back("creep_number", xi);
    // Only Haff-Werner spheres slide at any speed below v*; for the others Xi is the
    // material's label, not the regime (docs/scenes.md).
    const bool hw = P.grains.model == GrainModel::sphere && P.grains.friction == engine::FrictionModel::haff_werner;
    out.emplace_back("creep_number_label_only", hw ? 0.0 : 1.0);
  }
}

double DrumState::creep_number(const ScenarioParams& P) {
  // Xi = v* / (Omega D/2), v* = mu |F_n| / (gamma_s m_eff) with |F_n| = m g, the weight of
  // one grain at the free surface, against a grain of the same mass: m / m_eff = 2.
  const auto& d = drum_spec(P);
  const double wall_speed = d.omega * d.diameter / 2.0;
  if (!(wall_speed > 0) || !(P.material.gamma_s > 0) || !(P.material.g > 0)) return 0.0;
  return P.material.mu * P.material.g * 2.0 / (P.material.gamma_s * wall_speed);
}

void DrumState::save(CheckpointWriter& w) const {
  w.put(phase_);
  w.put(wall_motion), w.put(settle_min_time), w.put(rotate_start), w.put(rotate_end);
  w.vec(pending_sizes), w.put<std::uint64_t>(next_pending), w.put(last_insert), w.put(row_wait);
  w.vec(theta_t), w.vec(theta_v), w.vec(vbar_v);
}

void DrumState::load(CheckpointReader& r) {
  phase_ = r.get<Phase>();
  wall_motion = r.get<int>(), settle_min_time = r.get<double>(), rotate_start = r.get<double>();
  rotate_end = r.get<double>();
  pending_sizes = r.vec<double>(), next_pending = r.get<std::uint64_t>(), last_insert = r.get<double>();
  row_wait = r.get<double>();
  theta_t = r.vec<double>(), theta_v = r.vec<double>(), vbar_v = r.vec<double>();
}

DrawnSizes DrumState::drawn_sizes(const ScenarioParams& P) {
  // build()'s draws in its order: the ring's radii (into a scratch engine: the ring's loop
  // decides how many it draws), then every grain's size; the first row as pour_row() fills it.
  const auto& d = drum_spec(P);
  const auto& g = P.grains;
  Rng rng(P.seed);
  engine::Simulation ring{engine::SimulationConfig{}};
  build_ring(ring, rng, d.diameter, g.size_mean, d.wall_size_sd, ring.add_wall_motion({{0.0, 0.0}, 0.0}), nullptr);
  DrawnSizes out;
  out.sizes.resize(static_cast<std::size_t>(std::max(0, g.count)));
  for (auto& v : out.sizes) v = draw_size(rng, g);
  out.first = row_band(P, out.sizes, 0, -(d.diameter / 2 - 0.02 * g.size_mean)).count;
  return out;
}

PhaseEstimate DrumState::estimate(const ScenarioParams& P, const EstimateClock& clock) {
  const auto& g = P.grains;
  const double dt = clock.dt;
  const double check = static_cast<double>(clock.check_every) * dt;  // the scene's rules act on checks
  const auto round_up = [&](double t) { return std::ceil(t / check - 1e-9) * check; };
  // The rows pour_row() places, with every grain at size_mean: each row as wide as the chord
  // at its far edge (2 h_max above its bottom), the first raised in steps of 0.1 h_max until
  // it holds a grain, each next one a mean grain's height above the last. The real run
  // pours one every row_wait onto a bed that settles lower, so it may pour a row or two
  // more (tests/scenes/test_scenes.cpp, Estimate).
  const double gap = 0.02 * g.size_mean;
  const double R_in = drum_spec(P).diameter / 2 - gap;
  const double h_max = half_extent(g, g.size_max);
  const double box = 2 * half_extent(g, g.size_mean);
  const double n = static_cast<double>(g.count);
  double rows = 0, placed = 0;
  for (double y = -R_in; placed < n && y + 2 * h_max <= R_in;) {
    const double y_far = std::max(std::fabs(y), std::fabs(y + 2 * h_max));
    const double chord = 2 * std::sqrt(std::max(0.0, R_in * R_in - y_far * y_far));
    const double per_row = std::floor((chord + gap) / (box + gap));
    if (per_row < 1) {  // the bottom of a circle holds nothing
      y += 0.1 * h_max;
      continue;
    }
    placed += per_row, ++rows;
    y += box + gap;
  }
  // A bed that leaves no room for the rest (the run would fail there): rows in proportion.
  const double rows_all = placed >= n || placed <= 0 ? std::max(1.0, rows) : std::ceil(rows * n / placed);
  const double pour = (rows_all - 1) * row_wait_of(P);
  const double rot = rotation_time(P);  // the protocol's cap: an upper bound
  PhaseEstimate e;
  // Settling: the cap settle_max_time after the last row (the kinetic-energy rule may end
  // it earlier), then the rotation.
  e.sim_time = round_up(round_up(round_up(pour) + drum_spec(P).settle_max_time) + rot);
  e.max_spheres = n * (g.model == GrainModel::composite ? 5.0 : 1.0);
  e.steps = std::ceil(e.sim_time / dt);
  const double pour_steps = std::min(e.steps, pour / dt);
  e.sphere_steps = pour_steps * 0.5 * e.max_spheres + (e.steps - pour_steps) * e.max_spheres;  // rows fill the drum linearly
  return e;
}

}  // namespace granular::scenes
