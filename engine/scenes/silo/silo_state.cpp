// The silo's run: walls and gate, the rain fill, the gate opening, removal and recycling of
// the grains that left, clogs, the sampled flow and the steady flow rate; its estimate.
#include "silo/silo_state.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "granular/scenes/analysis.hpp"

namespace granular::scenes {
namespace {

using engine::Vec2;

/// Up to this many random places are tried per grain and check before it waits for the next.
constexpr int kTries = 8;

/// The gate's middle accelerates along its arc at this many g: faster than the grains above
/// it fall, so it leaves them, yet from rest, so the dashpots of the contacts it leaves do
/// not yank the grains down (a support removed at once pulls them by gamma times the overlap).
constexpr double kGateAcceleration = 2.0;

struct Offset {
  double x, y, r;
};

/// The spheres of a grain of `size` at `angle` relative to its centre, as the engine builds
/// it (simulation.hpp: a composite grain's corners on a square of side L turned by angle).
std::vector<Offset> grain_spheres(const GrainSpec& g, double size, double angle) {
  if (g.model == GrainModel::sphere) return {{0.0, 0.0, size}};
  const double h = size / std::numbers::sqrt2, r = size / ratio_of(g);
  std::vector<Offset> out;
  for (int k = 0; k < 4; ++k) {
    const double a = angle + std::numbers::pi / 4.0 + k * std::numbers::pi / 2.0;
    out.push_back({h * std::cos(a), h * std::sin(a), r});
  }
  out.push_back({0.0, 0.0, h - r});
  return out;
}

/// The size a removed grain had: R of a sphere, L = r x of a composite grain.
double size_of(const engine::Simulation& sim, const engine::GrainInfo& grain, const GrainSpec& g) {
  const double r = sim.radius()[grain.first_sphere];
  return grain.composite ? r * ratio_of(g) : r;
}

double wall_radius(Rng& rng, double mean, double rel_sd) {
  const double sd = rel_sd * mean;
  return rng.truncated(mean, sd, mean - 2 * sd, mean + 2 * sd);
}

}  // namespace

double silo_wall_top(const ScenarioParams& p) {
  // Walls twice as tall as the fill stacked in boxes of half-side half_extent (a loose
  // packing): room for a rough top and for the grains put back on it. Wall spheres that no
  // grain comes near cost next to nothing.
  const auto& g = p.grains;
  const auto m = truncated_normal_moments(g.size_mean, g.size_sd, g.size_min, g.size_max);
  const double box = 2.0 * half_extent(g, 1.0);
  return 2.0 * static_cast<double>(g.count) * box * box * m.mean_square / silo_spec(p).width + 6.0 * g.size_max;
}

double silo_grain_width(const GrainSpec& g) {
  const double mean = truncated_normal_moments(g.size_mean, g.size_sd, g.size_min, g.size_max).mean;
  return g.model == GrainModel::composite ? mean : 2.0 * mean;
}

std::string_view SiloState::phase() const {
  switch (phase_) {
    case Phase::filling: return "filling";
    case Phase::settling: return "settling";
    case Phase::discharging: return "discharging";
  }
  return "discharging";
}

double SiloState::fill_rate_of(const ScenarioParams& P) {
  // One layer of grains (W/d of them) every two grain-fall times sqrt(d/g): slow enough
  // that a grain has settled before the next lands on it (docs/scenes.md).
  const auto& s = silo_spec(P);
  const double d = silo_grain_width(P.grains);
  return s.fill_rate > 0 ? s.fill_rate : 0.5 * (s.width / d) / std::sqrt(d / P.material.g);
}

std::optional<BuildError> SiloState::build(RunCore& core) {
  const auto& P = core.params;
  const auto& g = P.grains;
  const auto& s = silo_spec(P);
  const double d = silo_grain_width(g);
  half_width = s.width / 2;
  fill_rate = fill_rate_of(P);
  v_support = std::sqrt(P.material.g * d);
  wall_top = silo_wall_top(P);
  // A grain whose centre is this far below the floor's centre line touches no wall sphere
  // and no grain still in the silo (it may touch one falling out just above it).
  const double wall_max = g.size_mean * (1.0 + 2.0 * s.wall_size_sd);
  remove_below = -(bound_radius(g, g.size_max) + wall_max);
  build_walls(core);
  pending.resize(static_cast<std::size_t>(g.count));
  for (auto& v : pending) v = draw_size(core.rng, g);
  // The smallest grain goes in first: the engine derives dt from the bodies present, so the
  // dt of the built scene is already the run's (later grains are no lighter).
  if (!pending.empty()) std::swap(pending.front(), *std::min_element(pending.begin(), pending.end()));
  clog.clog_time = s.clog_time;
  place_pending(core);
  return std::nullopt;
}

void SiloState::build_walls(RunCore& core) {
  auto& sim = core.sim;
  const auto& g = core.params.grains;
  const auto& s = silo_spec(core.params);
  const double mean = g.size_mean, rel = s.wall_size_sd, D = s.orifice;
  // Floor: a chain of touching wall spheres, centres on y = 0, from each rim of the orifice
  // out to the side walls. The rims' innermost points are at x = +-D/2: D is the clear
  // width of the orifice on the floor's centre line.
  for (const double side : {-1.0, 1.0}) {
    double r = wall_radius(core.rng, mean, rel);
    double x = D / 2 + r;
    sim.add_wall_sphere({side * x, 0.0}, r);
    while (x + r < half_width) {
      check_cancel(core.cancel);
      const double next = wall_radius(core.rng, mean, rel);
      x += r + next;
      r = next;
      sim.add_wall_sphere({side * x, 0.0}, r);
    }
  }
  // Side walls: columns of touching spheres whose innermost points lie on x = +-W/2.
  for (const double side : {-1.0, 1.0}) {
    double r = wall_radius(core.rng, mean, rel), y = 0.0;
    sim.add_wall_sphere({side * (half_width + r), y}, r);
    while (y < wall_top) {
      check_cancel(core.cancel);
      const double next = wall_radius(core.rng, mean, rel);
      const double dx = next - r;  // centres at W/2 + r: horizontal offset of neighbours
      y += std::sqrt(std::max(0.0, (r + next) * (r + next) - dx * dx));
      r = next;
      sim.add_wall_sphere({side * (half_width + r), y}, r);
    }
  }
  // Gate: touching spheres across the orifice on the floor's line, hinged at (-gate_hinge, 0).
  // Opened, it swings a quarter turn down and ends hanging left of the orifice, below the
  // depth at which the grains that fell out are removed, so nothing touches it again.
  const int n = std::max(1, static_cast<int>(std::ceil(D / (2.0 * mean))));
  const double rg = D / (2.0 * n);
  gate_hinge = D / 2 - remove_below + 2.0 * mean * (1.0 + 2.0 * rel);
  gate_motion = sim.add_wall_motion({{-gate_hinge, 0.0}, 0.0});
  for (int k = 0; k < n; ++k) sim.add_wall_sphere({-D / 2 + rg * (2 * k + 1), 0.0}, rg, gate_motion);
}

bool SiloState::put_on_top(RunCore& core, double size) {
  auto& sim = core.sim;
  const auto& g = core.params.grains;
  const double gap = 0.02 * g.size_mean;
  const double rb = bound_radius(g, size);
  const double x = -half_width + rb + 2 * gap + core.rng.uniform() * (2 * half_width - 2 * rb - 4 * gap);
  const double angle = g.model == GrainModel::composite ? core.rng.uniform() * 0.5 * std::numbers::pi : 0.0;
  const auto spheres = grain_spheres(g, size, angle);
  // Drop the grain straight down: its centre height when its first sphere touches one below.
  double y = -INFINITY;
  Vec2 v{0.0, 0.0};
  const auto drop_onto = [&](double px, double py, double pr, Vec2 pv) {
    if (std::fabs(px - x) >= rb + pr + gap) return;
    for (const auto& o : spheres) {
      const double dx = std::fabs(px - (x + o.x)), reach = o.r + pr + gap;
      if (dx >= reach) continue;
      const double at = py + std::sqrt(reach * reach - dx * dx) - o.y;
      if (at > y) y = at, v = pv;
    }
  };
  const auto X = sim.x(), Y = sim.y(), R = sim.radius(), VX = sim.vx(), VY = sim.vy();
  for (std::size_t i = 0; i < X.size(); ++i) drop_onto(X[i], Y[i], R[i], {VX[i], VY[i]});
  const auto WX = sim.wall_x(), WY = sim.wall_y(), WR = sim.wall_radius();
  for (std::size_t i = 0; i < WX.size(); ++i) drop_onto(WX[i], WY[i], WR[i], {0.0, 0.0});
  if (!std::isfinite(y) || std::hypot(v.x, v.y) > v_support) return false;
  if (y + rb > wall_top) {
    core.fail("filling: the silo is full up to its walls (" + fmt_num(wall_top) + " L) with " +
              std::to_string(sim.grains().size()) + " grains (/grains/count); accepted: fewer grains or a wider " +
              "/silo/width");
    return false;
  }
  add_grain(sim, g, {x, y}, size, angle, v);
  return true;
}

void SiloState::place_pending(RunCore& core) {
  const std::int64_t count = core.params.grains.count;
  // The fill comes in at fill_rate from t = 0 (one grain at once); recycled grains at once.
  const auto fill_allowed = std::min<std::int64_t>(count, 1 + static_cast<std::int64_t>(fill_rate * core.sim.time()));
  while (next_pending < pending.size() && !core.done) {
    if (filled < count && filled >= fill_allowed) break;
    bool put = false;
    for (int i = 0; i < kTries && !put && !core.done; ++i) put = put_on_top(core, pending[next_pending]);
    if (!put) break;
    ++next_pending;
    if (filled < count) ++filled;
  }
  if (next_pending > 4096) {  // keep the queue short (the fill is long gone by then)
    pending.erase(pending.begin(), pending.begin() + static_cast<std::ptrdiff_t>(next_pending));
    next_pending = 0;
  }
}

void SiloState::remove_discharged(RunCore& core) {
  auto& sim = core.sim;
  const auto& P = core.params;
  const auto Y = sim.y(), M = sim.mass();
  struct Out {
    std::int64_t id;
    double mass, size;
  };
  std::vector<Out> out;
  for (const auto& grain : sim.grains()) {
    double m = 0, y = 0;
    for (std::uint32_t k = grain.first_sphere; k < grain.first_sphere + grain.sphere_count; ++k) m += M[k], y += M[k] * Y[k];
    if (y / m < remove_below) out.push_back({grain.id, m, size_of(sim, grain, P.grains)});
  }
  const double t = sim.time();
  for (const auto& o : out) {
    sim.remove_grain(o.id);
    out_t.push_back(t);
    out_m.push_back(o.mass);
    discharged_mass += o.mass;
    if (const auto ended = clog.discharge(t)) {
      clogged_time += *ended;
      core.events.push_back({"flow_resumed", t, {{"clog_duration", *ended}}});
    }
    if (silo_spec(P).recycle) pending.push_back(o.size);
  }
}

void SiloState::open_gate(RunCore& core) {
  gate_open = core.sim.time();
  gate_moving = true;
  clog.start(gate_open);
  mass_at_sample = discharged_mass, last_sample_time = gate_open;
  core.events.push_back({"gate_opened", gate_open, {{"grains", static_cast<double>(grains_in_silo(core))}}});
}

void SiloState::move_gate(RunCore& core) {
  // Angle a t^2 / (2 hinge) at the gate's middle: omega = a t / hinge until a quarter turn.
  const double a = kGateAcceleration * core.params.material.g;
  const double since = core.sim.time() - gate_open;
  if (since >= std::sqrt(std::numbers::pi * gate_hinge / a)) {
    core.sim.set_wall_omega(gate_motion, 0.0);
    gate_moving = false;
  } else {
    core.sim.set_wall_omega(gate_motion, -a * since / gate_hinge);  // clockwise: down on the right
  }
}

void SiloState::flow_stopped(RunCore& core) {
  const auto& P = core.params;
  const auto& s = silo_spec(P);
  const double t = core.sim.time();
  if (!s.recycle) {
    // Drained rather than clogged: no grain left over the orifice (those beside it rest at
    // their angle of repose on the flat floor and never leave).
    const auto gs = grain_state(core.sim);
    bool over = false;
    for (std::size_t i = 0; i < gs.x.size(); ++i)
      over = over || (std::fabs(gs.x[i]) < s.orifice / 2 && gs.y[i] > 0 && gs.y[i] < 3 * P.grains.size_max);
    if (!over) {
      core.events.push_back({"drained", t, {{"grains", static_cast<double>(grains_in_silo(core))}, {"discharged_mass", discharged_mass}}});
      core.finish();
      return;
    }
  }
  ++clogs;
  if (first_clog < 0) first_clog = clog.clog_start;
  core.events.push_back({"clog", t,
                         {{"last_discharge", clog.clog_start},
                          {"discharged_mass", discharged_mass},
                          {"grains_discharged", static_cast<double>(out_t.size())}}});
  if (s.end_on_clog) core.finish();
}

void SiloState::check(RunCore& core) {
  const auto& P = core.params;
  const auto& s = silo_spec(P);
  const double t = core.sim.time(), dt = core.sim.dt();
  remove_discharged(core);
  place_pending(core);
  if (core.done) return;
  switch (phase_) {
    case Phase::filling:
      if (filled >= P.grains.count) phase_ = Phase::settling, fill_end = t;
      break;
    case Phase::settling: {
      const double d = silo_grain_width(P.grains);
      const double n = static_cast<double>(std::max<std::size_t>(1, core.sim.grains().size()));
      const bool calm = s.settle_ke_per_grain > 0 && t - fill_end >= std::sqrt(2 * d / P.material.g) &&
                        kinetic_energy(core.sim) / n < s.settle_ke_per_grain;
      if (calm || t - fill_end >= s.settle_max_time - 0.5 * dt) {
        open_gate(core);
        phase_ = Phase::discharging;
      }
      break;
    }
    case Phase::discharging:
      if (gate_moving) move_gate(core);
      if (clog.poll(t)) flow_stopped(core);
      if (!core.done && P.duration.sim_time > 0 && t >= gate_open + P.duration.sim_time - 0.5 * dt) core.finish();
      break;
  }
}

std::int64_t SiloState::grains_in_silo(const RunCore& core) const {
  const auto gs = grain_state(core.sim);
  return std::count_if(gs.y.begin(), gs.y.end(), [](double y) { return y > 0.0; });
}

void SiloState::sample(RunCore& core) {
  const double t = core.sim.time();
  core.push("discharged_mass", discharged_mass);
  // Mass that left since the last sample over the time since (0 before the gate opens).
  core.push("flow_rate", t > last_sample_time ? (discharged_mass - mass_at_sample) / (t - last_sample_time) : 0.0);
  mass_at_sample = discharged_mass, last_sample_time = t;
  core.push("grains_in_silo", static_cast<double>(grains_in_silo(core)));
  core.push("kinetic_energy", kinetic_energy(core.sim));
  core.push("contacts", static_cast<double>(core.sim.contact_count()));
}

FlowRate SiloState::steady_rate(const RunCore& core) const {
  const auto& s = silo_spec(core.params);
  if (gate_open < 0) return {};
  // From the end of the transient to the end of the run, or to the last grain before the
  // first clog: Beverloo's law is for a flowing silo.
  const double end = first_clog >= 0 ? first_clog : core.sim.time();
  return flow_rate(out_t, out_m, gate_open + s.transient, end, static_cast<int>(s.blocks));
}

void SiloState::progress(const RunCore& core, Progress& p) const {
  const auto& P = core.params;
  const auto& s = silo_spec(P);
  const double discharge = P.duration.sim_time > 0 ? P.duration.sim_time : s.clog_time;
  p.sim_time_end = gate_open >= 0 ? gate_open + discharge
                                  : static_cast<double>(P.grains.count) / fill_rate + s.settle_max_time + discharge;
  p.fraction = p.sim_time_end > 0 ? std::min(1.0, p.sim_time / p.sim_time_end) : 0.0;
}

void SiloState::summarize(const RunCore& core, Summary& out) const {
  const auto& P = core.params;
  const double d = silo_grain_width(P.grains);
  out.emplace_back("grain_width_d", d);
  out.emplace_back("orifice_over_d", silo_spec(P).orifice / d);
  out.emplace_back("fill_rate", fill_rate);
  out.emplace_back("gate_open_time", gate_open);
  out.emplace_back("grains_in_silo", static_cast<double>(grains_in_silo(core)));
  out.emplace_back("grains_discharged", static_cast<double>(out_t.size()));
  out.emplace_back("discharged_mass", discharged_mass);
  out.emplace_back("clogs", static_cast<double>(clogs));
  out.emplace_back("clogged_time", clogged_time + (clog.clogged ? core.sim.time() - clog.clog_start : 0.0));
  if (first_clog >= 0) out.emplace_back("first_clog_time", first_clog);
  const FlowRate f = steady_rate(core);
  if (f.ok) {
    out.emplace_back("flow_rate_mean", f.rate);
    out.emplace_back("flow_rate_err", f.error);
    out.emplace_back("flow_window_start", f.start);
    out.emplace_back("flow_window_end", f.end);
    out.emplace_back("flow_window_grains", static_cast<double>(f.grains));
    out.emplace_back("flow_blocks", static_cast<double>(f.block_rates.size()));
  }
}

void SiloState::save(CheckpointWriter& w) const {
  w.put(phase_);
  w.put(half_width), w.put(remove_below), w.put(wall_top), w.put(gate_hinge), w.put(v_support), w.put(gate_motion);
  w.vec(pending), w.put(next_pending), w.put(filled), w.put(fill_rate), w.put(fill_end);
  w.put(gate_open), w.put<std::uint8_t>(gate_moving ? 1 : 0);
  w.vec(out_t), w.vec(out_m), w.put(discharged_mass), w.put(mass_at_sample), w.put(last_sample_time);
  w.put(clog.clog_time), w.put(clog.last_discharge), w.put<std::uint8_t>(clog.clogged ? 1 : 0), w.put(clog.clog_start);
  w.put(clogs), w.put(first_clog), w.put(clogged_time);
}

void SiloState::load(CheckpointReader& r) {
  phase_ = r.get<Phase>();
  half_width = r.get<double>(), remove_below = r.get<double>(), wall_top = r.get<double>();
  gate_hinge = r.get<double>(), v_support = r.get<double>(), gate_motion = r.get<int>();
  pending = r.vec<double>(), next_pending = r.get<std::uint64_t>(), filled = r.get<std::int64_t>();
  fill_rate = r.get<double>(), fill_end = r.get<double>();
  gate_open = r.get<double>(), gate_moving = r.get<std::uint8_t>() != 0;
  out_t = r.vec<double>(), out_m = r.vec<double>(), discharged_mass = r.get<double>();
  mass_at_sample = r.get<double>(), last_sample_time = r.get<double>();
  clog.clog_time = r.get<double>(), clog.last_discharge = r.get<double>();
  clog.clogged = r.get<std::uint8_t>() != 0, clog.clog_start = r.get<double>();
  clogs = r.get<std::int64_t>(), first_clog = r.get<double>(), clogged_time = r.get<double>();
}

PhaseEstimate SiloState::estimate(const ScenarioParams& P, const EstimateClock& clock) {
  const auto& g = P.grains;
  const auto& s = silo_spec(P);
  const double per_grain = g.model == GrainModel::composite ? 5.0 : 1.0;
  const double dt = clock.dt;
  const double n = static_cast<double>(g.count) * per_grain;
  const double fill = static_cast<double>(g.count) / fill_rate_of(P);
  double discharge = P.duration.sim_time;
  if (!(discharge > 0)) {
    // A silo that drains: its mass over Beverloo's rate with C = 0.6, k = 1.5 and a bulk
    // density of 0.8 rho (typical 2D values, docs/scenes.md), or clog_time if that is 0.
    const double d = silo_grain_width(g), u = s.orifice - 1.5 * d;
    const auto m = truncated_normal_moments(g.size_mean, g.size_sd, g.size_min, g.size_max);
    const double grain_mass =
        g.density * (g.model == GrainModel::composite ? composite_mass(1.0, ratio_of(g), 1.0) : std::numbers::pi) * m.mean_square;
    const double rate = u > 0 ? 0.6 * 0.8 * g.density * std::sqrt(P.material.g) * std::pow(u, 1.5) : 0.0;
    discharge = (rate > 0 ? static_cast<double>(g.count) * grain_mass / rate : 0.0) + s.clog_time;
  }
  PhaseEstimate e;
  e.sim_time = fill + s.settle_max_time + discharge;
  e.steps = std::ceil(e.sim_time / dt);
  const double fill_steps = std::min(e.steps, fill / dt);
  // The fill grows linearly; recycling keeps the count (a draining silo: taken as full).
  e.sphere_steps = fill_steps * 0.5 * n + (e.steps - fill_steps) * n;
  e.max_spheres = n;
  return e;
}

}  // namespace granular::scenes
