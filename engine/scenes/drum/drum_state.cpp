// The drum's run: rows poured into the drum at rest, settling (kinetic energy or time cap),
// clockwise rotation; Theta, v_bar and their statistics; the drum's steps for the estimate.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "drum/drum_state.hpp"
#include "granular/scenes/analysis.hpp"

namespace granular::scenes {
namespace {

/// Rotation time after settling: sim_time, else the revolutions at omega (unit: T).
double rotation_time(const ScenarioParams& P) {
  const auto& d = drum_spec(P);
  return P.duration.sim_time > 0 ? P.duration.sim_time : P.duration.revolutions * 2.0 * std::numbers::pi / d.omega;
}

}  // namespace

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

std::size_t DrumState::pour_row(RunCore& core, double y_bottom) {
  const auto& P = core.params;
  const auto& g = P.grains;
  const double gap = 0.02 * g.size_mean;
  const double R_in = drum_spec(P).diameter / 2 - gap;
  const double h_max = half_extent(g, g.size_max);
  std::size_t placed = 0;
  // Raise the band until the chord holds at least the next grain (the bottom of a circle
  // holds nothing).
  auto chord_at = [&](double yb) {
    const double y_far = std::max(std::fabs(yb), std::fabs(yb + 2 * h_max));
    return std::sqrt(std::max(0.0, R_in * R_in - y_far * y_far));
  };
  if (next_pending < pending_sizes.size()) {
    const double need = 2 * half_extent(g, pending_sizes[next_pending]);
    while (y_bottom + 2 * h_max <= R_in && 2 * chord_at(y_bottom) < need) y_bottom += 0.1 * h_max;
  }
  const double half_chord = chord_at(y_bottom);
  double x = -half_chord;
  while (next_pending < pending_sizes.size()) {
    const double size = pending_sizes[next_pending];
    const double h = half_extent(g, size);
    if (x + 2 * h > half_chord) break;
    const double angle = g.model == GrainModel::composite ? (core.rng.uniform() - 0.5) * 0.2 : 0.0;
    add_grain(core.sim, g, {x + h, y_bottom + h}, size, angle);
    x += 2 * h + gap;
    ++next_pending;
    ++placed;
  }
  last_insert = core.sim.time();
  settle_min_time = last_insert + (P.material.g > 0 ? std::sqrt(2 * 2 * h_max / P.material.g) : 0.0);
  return placed;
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
  } else if (t >= rotate_end - 0.5 * sim.dt()) {
    core.finish();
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
  // Statistics over the second half of the rotation (the first builds up the slope).
  std::vector<double> th, vb;
  const double from = rotate_start + 0.5 * (rotate_end - rotate_start);
  for (std::size_t i = 0; i < theta_t.size(); ++i)
    if (theta_t[i] >= from) th.push_back(theta_v[i]), vb.push_back(vbar_v[i]);
  const auto T = mean_sd(th), V = mean_sd(vb);
  out.emplace_back("theta_mean_deg", T.mean);
  out.emplace_back("theta_sd_deg", T.sd);
  out.emplace_back("theta_samples", static_cast<double>(T.n));
  out.emplace_back("v_bar_mean", V.mean);
  out.emplace_back("v_bar_sd", V.sd);
  out.emplace_back("rotation_start", rotate_start);
  out.emplace_back("rotation_end", rotate_end);
  out.emplace_back("omega", drum_spec(core.params).omega);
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
  const double rot = P.duration.sim_time > 0 ? P.duration.sim_time
                                             : P.duration.revolutions * 2 * std::numbers::pi / std::max(1e-300, drum_spec(P).omega);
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
