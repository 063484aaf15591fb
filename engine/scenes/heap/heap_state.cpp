// The heap's run: a grain dropped when the heap is at rest (or after max_wait), grains that
// leave the platform removed and grouped into avalanches, Phi before drops; its estimate.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "heap/heap_overlap.hpp"
#include "heap/heap_state.hpp"

namespace granular::scenes {

double unbounded_plane_length(const GrainSpec& g) {
  const double ext = 2.0 * bound_radius(g, g.size_mean);
  const double area = static_cast<double>(g.count) * ext * ext * 0.8;
  return std::max(200.0 * g.size_mean, 2.0 * std::sqrt(area / std::tan(5.0 * std::numbers::pi / 180.0)));
}

namespace {

/// Mean area a grain takes in a heap: L^2 (composite) or pi R^2 (sphere) over the truncated
/// size distribution, over the packing fraction kHeapPacking (unit: L^2).
double grain_area_in_heap(const GrainSpec& g) {
  Rng rng(12345);
  double s2 = 0;
  constexpr int n = 2000;
  for (int i = 0; i < n; ++i) s2 += std::pow(draw_size(rng, g), 2) / n;
  return (g.model == GrainModel::composite ? s2 : std::numbers::pi * s2) / kHeapPacking;
}

}  // namespace

std::optional<BuildError> HeapState::build(RunCore& core) {
  const auto& P = core.params;
  const auto& g = P.grains;
  const auto& h = heap_spec(P);
  const double length = h.platform_length > 0 ? h.platform_length : unbounded_plane_length(g);
  base_y = build_floor(core.sim, core.rng, length, g.size_mean, h.wall_size_sd, core.cancel);  // mean top of the plane spheres
  plane_lo = -length / 2;
  plane_hi = length / 2;
  remove_below = -2.0 * g.size_max;
  // Avalanches: losses separated by more than avalanche_quiet grain-fall times sqrt(w/g)
  // (w = L or 2R of the mean grain, the Phi column width) are separate avalanches.
  av.quiet = h.avalanche_quiet * (P.material.g > 0 ? std::sqrt(mean_grain_width(g) / P.material.g) : 1.0);
  min_fall_time = P.material.g > 0 ? std::sqrt(2 * (h.drop_height + g.size_mean) / P.material.g) : 0.0;
  drop_grain(core);
  return std::nullopt;
}

DrawnSizes HeapState::drawn_sizes(const ScenarioParams& P) {
  // build()'s and drop_grain()'s draws in their order: the plane's radii (into a scratch
  // engine: the floor's loop decides how many it draws), then per grain its size, jitter and
  // angle. Nothing else in the run draws.
  const auto& g = P.grains;
  const auto& h = heap_spec(P);
  Rng rng(P.seed);
  engine::Simulation plane{engine::SimulationConfig{}};
  build_floor(plane, rng, h.platform_length > 0 ? h.platform_length : unbounded_plane_length(g), g.size_mean,
              h.wall_size_sd, nullptr);
  DrawnSizes out;
  out.sizes.resize(static_cast<std::size_t>(std::max(0, g.count)));
  for (auto& v : out.sizes) {
    v = draw_size(rng, g);
    for (int k = 0; k < 2; ++k) rng.uniform();  // the drop's jitter and angle
  }
  return out;
}

void HeapState::drop_grain(RunCore& core) {
  auto& sim = core.sim;
  const auto& g = core.params.grains;
  double top = grain_top(sim, base_y);
  const double size = draw_size(core.rng, g);
  const double jitter = (core.rng.uniform() - 0.5) * g.size_mean;
  const double angle = core.rng.uniform() * 0.5 * std::numbers::pi;
  const double rb = bound_radius(g, size);
  // The plane's spheres count too: a tall one under an empty drop point.
  const auto WX = sim.wall_x(), WY = sim.wall_y(), WR = sim.wall_radius();
  for (std::size_t i = 0; i < WX.size(); ++i)
    if (std::fabs(WX[i] - jitter) < rb + WR[i]) top = std::max(top, WY[i] + WR[i]);
  const double at_y = top + heap_spec(core.params).drop_height + rb;
  add_grain(sim, g, {jitter, at_y}, size, angle);
  ++dropped;
  last_drop = sim.time();
}

void HeapState::remove_lost(RunCore& core) {
  auto& sim = core.sim;
  const double size_max = core.params.grains.size_max;
  // Grains whose centre fell below the plane, or far beyond its ends, left the platform.
  const auto gs_list = sim.grains();
  std::vector<std::int64_t> lost;
  std::vector<double> lost_mass;
  const auto X = sim.x(), Y = sim.y(), M = sim.mass();
  for (const auto& g : gs_list) {
    double m = 0, x = 0, y = 0;
    for (std::uint32_t k = g.first_sphere; k < g.first_sphere + g.sphere_count; ++k)
      m += M[k], x += M[k] * X[k], y += M[k] * Y[k];
    x /= m, y /= m;
    if (y < remove_below || x < plane_lo - 4 * size_max || x > plane_hi + 4 * size_max) {
      lost.push_back(g.id);
      lost_mass.push_back(m);
    }
  }
  for (std::size_t i = 0; i < lost.size(); ++i) {
    sim.remove_grain(lost[i]);
    record_avalanche(core, av.loss(sim.time(), lost_mass[i]));
    ++removed;
    removed_mass += lost_mass[i];
  }
}

void HeapState::record_avalanche(RunCore& core, const std::optional<Avalanche>& a) {
  if (!a) return;
  core.events.push_back({"avalanche", a->start,
                         {{"size_grains", static_cast<double>(a->grains)}, {"mass", a->mass}, {"end_time", a->end}}});
  avalanche_sizes.push_back(static_cast<double>(a->grains));
  avalanche_masses.push_back(a->mass);
  avalanche_times.push_back(a->start);
}

void HeapState::heap_counts(const RunCore& core, double& mass, std::int64_t& n) const {
  const auto gs = grain_state(core.sim);
  const double size_max = core.params.grains.size_max;
  mass = 0, n = 0;
  for (std::size_t i = 0; i < gs.m.size(); ++i)
    if (gs.x[i] >= plane_lo && gs.x[i] <= plane_hi && gs.y[i] > base_y - size_max) {
      mass += gs.m[i];
      ++n;
    }
}

SlopeFit HeapState::current_slope(const RunCore& core) const {
  const auto& sim = core.sim;
  const auto G = sim.grain_of();
  const auto X = sim.x(), Y = sim.y(), R = sim.radius();
  std::vector<double> x, y, r;
  for (std::size_t i = 0; i < X.size(); ++i)
    if (i >= G.size() || G[i] >= 0) x.push_back(X[i]), y.push_back(Y[i]), r.push_back(R[i]);
  return heap_slope(heap_profile(x, y, r, plane_lo, plane_hi, mean_grain_width(core.params.grains), base_y));
}

void HeapState::record_phi(RunCore& core) {
  double mass = 0;
  std::int64_t n = 0;
  heap_counts(core, mass, n);
  const SlopeFit f = current_slope(core);
  if (!f.ok) return;
  phi_n.push_back(static_cast<double>(n));
  phi_deg.push_back(f.phi_deg);
  phi_err.push_back(f.phi_err_deg);
  core.push("phi", f.phi_deg);
}

void HeapState::check(RunCore& core) {
  const double t = core.sim.time();
  const auto& P = core.params;
  const auto& h = heap_spec(P);
  remove_lost(core);
  record_avalanche(core, av.poll(t));
  const double since = t - last_drop;
  const bool landed = dropped == 0 || since >= min_fall_time;
  const bool at_rest = landed && max_grain_speed(core.sim) < h.v_max;
  const bool timed_out = since >= h.max_wait;
  if (P.duration.sim_time > 0 && t >= P.duration.sim_time - 0.5 * core.sim.dt()) {
    record_avalanche(core, av.flush());
    record_phi(core);
    core.finish();
    return;
  }
  if (at_rest || timed_out) {
    // Phi before each drop (at most once per interval), also before a drop forced by
    // max_wait: a heap that rarely comes to rest would otherwise have no Phi(N).
    if (t >= next_phi_time || dropped >= P.grains.count) {
      record_phi(core);
      next_phi_time = t + P.sampling.interval;
    }
    if (dropped >= P.grains.count) {
      record_avalanche(core, av.flush());
      core.finish();
      return;
    }
    drop_grain(core);
  }
}

void HeapState::sample(RunCore& core) {
  double mass = 0;
  std::int64_t n = 0;
  heap_counts(core, mass, n);
  core.push("heap_mass", mass);
  core.push("grains_on_platform", static_cast<double>(n));
  core.push("kinetic_energy", kinetic_energy(core.sim));
  core.push("contacts", static_cast<double>(core.sim.contact_count()));
}

void HeapState::progress(const RunCore& core, Progress& p) const {
  const auto& P = core.params;
  const double per_grain = dropped > 0 ? p.sim_time / static_cast<double>(dropped) : min_fall_time;
  p.sim_time_end = P.duration.sim_time > 0 ? P.duration.sim_time : per_grain * P.grains.count;
  p.fraction = std::min(1.0, static_cast<double>(dropped) / std::max(1, P.grains.count));
  if (P.duration.sim_time > 0) p.fraction = std::max(p.fraction, std::min(1.0, p.sim_time / P.duration.sim_time));
}

void HeapState::summarize(const RunCore& core, Summary& out) const {
  if (!phi_deg.empty()) {
    out.emplace_back("phi_deg", phi_deg.back());
    out.emplace_back("phi_err_deg", phi_err.back());
    out.emplace_back("phi_grains", phi_n.back());
    // Phi when the heap held about half the final number of grains.
    const double half = 0.5 * phi_n.back();
    std::size_t best = 0;
    for (std::size_t i = 0; i < phi_n.size(); ++i)
      if (std::fabs(phi_n[i] - half) < std::fabs(phi_n[best] - half)) best = i;
    out.emplace_back("phi_half_deg", phi_deg[best]);
    out.emplace_back("phi_half_grains", phi_n[best]);
    // One heap's slope jumps by several degrees from drop to drop (docs/reproduction/quick_transient.md):
    // means over a window of the growth, at (0.8 .. 1] and (0.4 .. 0.5] of the final count.
    const auto window_mean = [&](double lo, double hi, const char* name) {
      std::vector<double> in_window;
      for (std::size_t i = 0; i < phi_n.size(); ++i)
        if (phi_n[i] > lo * phi_n.back() && phi_n[i] <= hi * phi_n.back()) in_window.push_back(phi_deg[i]);
      if (in_window.empty()) return;
      const auto w = mean_sd(in_window);
      out.emplace_back(std::string(name) + "_deg", w.mean);
      out.emplace_back(std::string(name) + "_sd_deg", w.sd);
      out.emplace_back(std::string(name) + "_samples", static_cast<double>(w.n));
    };
    window_mean(0.8, 1.0, "phi_mean");
    window_mean(0.4, 0.5, "phi_half_mean");
  }
  out.emplace_back("grains_dropped", static_cast<double>(dropped));
  out.emplace_back("grains_removed", static_cast<double>(removed));
  out.emplace_back("mass_removed", removed_mass);
  double mass = 0;
  std::int64_t n = 0;
  heap_counts(core, mass, n);
  out.emplace_back("heap_mass", mass);
  out.emplace_back("grains_on_platform", static_cast<double>(n));
  out.emplace_back("avalanche_quiet_time", av.quiet);
  out.emplace_back("avalanches", static_cast<double>(avalanche_sizes.size()));
  if (!avalanche_sizes.empty()) {
    out.emplace_back("avalanche_max", *std::max_element(avalanche_sizes.begin(), avalanche_sizes.end()));
    out.emplace_back("avalanche_decades", decades_spanned(avalanche_sizes));
    const auto mle = fit_power_law_mle(avalanche_sizes);
    if (mle.ok) {
      out.emplace_back("avalanche_exponent_mle", mle.exponent);
      out.emplace_back("avalanche_exponent_mle_err", mle.error);
      out.emplace_back("avalanche_exponent_mle_xmin", mle.x_min);
    }
    const auto lsq = fit_power_law_lsq(avalanche_sizes);
    if (lsq.ok) {
      out.emplace_back("avalanche_exponent_lsq", lsq.exponent);
      out.emplace_back("avalanche_exponent_lsq_err", lsq.error);
    }
  }
}

void HeapState::save(CheckpointWriter& w) const {
  w.put(plane_lo), w.put(plane_hi), w.put(base_y), w.put(remove_below);
  w.put(dropped), w.put(removed), w.put(removed_mass), w.put(last_drop), w.put(min_fall_time);
  w.put(av.quiet), w.put<std::uint8_t>(av.open ? 1 : 0), w.put(av.current.start), w.put(av.current.end);
  w.put<std::int64_t>(av.current.grains), w.put(av.current.mass);
  w.vec(avalanche_sizes), w.vec(avalanche_masses), w.vec(avalanche_times);
  w.vec(phi_n), w.vec(phi_deg), w.vec(phi_err), w.put(next_phi_time);
}

void HeapState::load(CheckpointReader& r) {
  plane_lo = r.get<double>(), plane_hi = r.get<double>(), base_y = r.get<double>(), remove_below = r.get<double>();
  dropped = r.get<std::int64_t>(), removed = r.get<std::int64_t>(), removed_mass = r.get<double>();
  last_drop = r.get<double>(), min_fall_time = r.get<double>();
  av.quiet = r.get<double>(), av.open = r.get<std::uint8_t>() != 0;
  av.current.start = r.get<double>(), av.current.end = r.get<double>();
  av.current.grains = r.get<std::int64_t>(), av.current.mass = r.get<double>();
  avalanche_sizes = r.vec<double>(), avalanche_masses = r.vec<double>(), avalanche_times = r.vec<double>();
  phi_n = r.vec<double>(), phi_deg = r.vec<double>(), phi_err = r.vec<double>(), next_phi_time = r.get<double>();
}

PhaseEstimate HeapState::estimate(const ScenarioParams& P, const EstimateClock& clock) {
  const auto& g = P.grains;
  const auto& h = heap_spec(P);
  const double per_grain = g.model == GrainModel::composite ? 5.0 : 1.0;
  const double dt = clock.dt;
  const double check = static_cast<double>(clock.check_every) * dt;  // the scene's rules act on checks
  const auto round_up = [&](double t) { return std::ceil(t / check - 1e-9) * check; };
  // Drops: the settle rule (check()) drops the next grain at the first check after
  // min_fall_time at which no grain is faster than v_max, or after max_wait. On a growing
  // heap something is nearly always still sliding: the quick heaps averaged 0.87-1.0 of
  // max_wait per drop (docs/reproduction.md), so each drop is taken to last max_wait.
  const double per_drop = round_up(h.max_wait);  // a timed-out drop does not wait for the landing
  // What the platform holds: a triangle at kHeapSlope over its length; beyond that the
  // surplus spills off the ends and is removed. An unbounded plane holds every grain.
  double cap = g.count;
  if (h.platform_length > 0) {
    const double half = h.platform_length / 2;
    cap = std::min(cap, std::max(1.0, half * half * std::tan(kHeapSlope) / grain_area_in_heap(g)));
  }
  PhaseEstimate e;
  // The run ends after the last drop's wait, or at duration.sim_time when that comes first.
  double drops = g.count;
  e.sim_time = drops * per_drop;
  if (P.duration.sim_time > 0 && P.duration.sim_time < e.sim_time) {
    e.sim_time = P.duration.sim_time;
    drops = std::ceil(e.sim_time / per_drop);
  }
  e.steps = std::ceil(e.sim_time / dt);
  // Grains present during drop k: min(k, cap); sum over k = 1..drops.
  const double c = std::min(cap, drops);
  const double grain_drops = c * (c + 1) / 2 + (drops - c) * c;
  e.sphere_steps = grain_drops * per_grain * (e.steps / std::max(1.0, drops));
  e.max_spheres = c * per_grain;
  e.static_overlap = heap_static_overlap(P).overlap;
  return e;
}

}  // namespace granular::scenes
