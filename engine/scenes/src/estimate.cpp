// The cost estimate of a run from its parameters alone (dt by the engine's rule on the
// lightest grain, steps from the scene's phases, wall time from a cost model), the probe
// that calibrates the cost model, and the setup cost (before anything is built).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <stdexcept>

#include "granular/scenes/scene.hpp"

namespace granular::scenes {
namespace {

// Bytes a checkpoint takes per sphere (grain or wall), rounded up from the largest measured
// (tests/scenes/test_estimate.cpp: every preset of every scene, both grain models).
constexpr double kCheckpointSphereBytes = 400.0;
// The paper's normal damping (unit: 1/T), the material implicit_damping's built-in rates are of.
constexpr double kPaperGamma = 1.5e4;

/// Wall seconds per step of `sim` (median of three timed stretches after a few warm-up
/// steps); about 1e6 sphere-steps in all, at least 30 and at most 600 steps.
double seconds_per_step(engine::Simulation& sim, const std::atomic<bool>* stop) {
  const double n = static_cast<double>(std::max<std::size_t>(1, sim.sphere_count()));
  const auto per = static_cast<std::uint64_t>(std::clamp(3.3e5 / n, 10.0, 200.0));
  if (!sim.advance(5).ok) return 0.0;
  double t[3];
  for (double& v : t) {
    if (stop && stop->load()) return 0.0;
    const auto t0 = std::chrono::steady_clock::now();
    const bool ok = sim.advance(per).ok;
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    v = ok ? secs / static_cast<double>(per) : 0.0;
  }
  std::sort(t, t + 3);
  return t[1];
}

/// A bed of `grains` grains of the model on a floor of wall spheres, in rows of touching
/// boxes: the packing a step costs most like (every sphere with its neighbours listed).
engine::Simulation probe_bed(GrainModel model, engine::Scheme scheme, int grains) {
  ScenarioParams p;
  use_model(p, model);
  p.grains.size_sd = 0.0;  // equal grains: a regular bed, the same on every machine
  // The quick presets' material (the paper's gamma = 1.5e4 lowers dt, not the cost of a step).
  engine::SimulationConfig c;
  c.contact.gamma = 1e3;
  c.contact.gamma_s = 2e3;
  c.spring.gamma_sp = 2e3;
  c.effects.springs = model == GrainModel::composite;
  c.effects.friction = model == GrainModel::sphere ? engine::FrictionModel::haff_werner : engine::FrictionModel::none;
  c.effects.rotation = c.effects.friction != engine::FrictionModel::none;
  c.integrator.scheme = scheme;
  c.integrator.safety = 0.5;
  c.reorder_interval = 2000;
  engine::Simulation sim(c);
  const auto& g = p.grains;
  const double box = 2 * half_extent(g, g.size_mean) + 0.02 * g.size_mean;
  const int per_row = std::max(1, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(grains)))));
  Rng rng(1);
  const double top = build_floor(sim, rng, (per_row + 2) * box, g.size_mean, 0.0);
  for (int i = 0; i < grains; ++i) {
    const double x = (i % per_row - 0.5 * (per_row - 1)) * box, y = top + (i / per_row + 0.5) * box;
    add_grain(sim, g, {x, y}, g.size_mean, 0.0);
  }
  sim.prepare();
  return sim;
}

CostRate probe_rate(GrainModel model, engine::Scheme scheme, const std::atomic<bool>* stop) {
  // Two beds, ~1e2 and ~4e3 spheres: seconds per step = a + b spheres through the two.
  const int per_grain = model == GrainModel::composite ? 5 : 1;
  auto small = probe_bed(model, scheme, 100 / per_grain);
  auto large = probe_bed(model, scheme, 4000 / per_grain);
  const double n0 = static_cast<double>(small.sphere_count()), n1 = static_cast<double>(large.sphere_count());
  const double t0 = seconds_per_step(small, stop), t1 = seconds_per_step(large, stop);
  CostRate r;
  if (t1 > t0 && t0 > 0) {
    r.sphere_step_seconds = (t1 - t0) / (n1 - n0);
    r.step_seconds = std::max(0.0, t0 - r.sphere_step_seconds * n0);
  } else {
    r.sphere_step_seconds = t1 / n1;  // timer noise on a loaded machine: all per sphere
  }
  return r;
}

}  // namespace

CostRate CostModel::rate(GrainModel model, engine::Scheme scheme) const {
  const bool composite = model == GrainModel::composite;
  const CostRate& low = composite ? composite_verlet : sphere_verlet;
  const CostRate& high = composite ? composite_gear6 : sphere_gear6;
  switch (scheme) {
    case engine::Scheme::velocity_verlet:
    case engine::Scheme::gear3: return low;
    case engine::Scheme::gear4:
      return {0.5 * (low.step_seconds + high.step_seconds), 0.5 * (low.sphere_step_seconds + high.sphere_step_seconds)};
    case engine::Scheme::gear5:
    case engine::Scheme::gear6: return high;
    case engine::Scheme::implicit_damping: return composite ? composite_implicit : sphere_implicit;
  }
  return high;
}

const CostModel& builtin_cost_model() {
  // 36 ns per sphere-step for frictional disks with Verlet and composite grains with Gear 6
  // at 1e3-1e4 spheres on one thread (docs/engine.md), the other integrator 1.3x apart (the
  // probe's ratio); ~2 us a step of fixed cost (neighbour-list checks, the scene's rules).
  // implicit_damping on the paper's material at a quarter of its limit (two solves a step,
  // stopped against the weight: docs/implicit.md, "The estimate"): 4.9e-7 s of CPU per
  // composite sphere-step (drums of 12 grains, heaps of 60; refitted 2026-12-25 after the
  // product by blocks, the warm start and the CG's recursion made them 2x cheaper), 1.1e-5
  // per Haff-Werner sphere-step (a drum of 150, a heap of 60: ~10x the CG iterations).
  // estimate_validated() scales them with dt/limit, the damping and the scene's size.
  static const CostModel m{{2e-6, 2.8e-8}, {2e-6, 3.6e-8}, {2e-6, 3.6e-8}, {2e-6, 4.7e-8}, {2e-6, 4.9e-7}, {2e-6, 1.1e-5}};
  return m;
}

std::optional<CostModel> probe_cost_model(const std::atomic<bool>* stop) {
  using engine::Scheme;
  // Each rate times a few hundred steps; a set stop flag ends the probe between them.
  // implicit_damping keeps the built-in rates: its beds took seconds of CPU on every daemon
  // start (a solve a half kick on the overdamped material), and its rate is set by the CG
  // iterations a scene needs more than by the machine, which a bed does not show.
  const std::pair<GrainModel, Scheme> order[] = {{GrainModel::composite, Scheme::velocity_verlet},
                                                 {GrainModel::composite, Scheme::gear6},
                                                 {GrainModel::sphere, Scheme::velocity_verlet},
                                                 {GrainModel::sphere, Scheme::gear6}};
  CostRate r[std::size(order)];
  for (std::size_t k = 0; k < std::size(order); ++k) {
    r[k] = probe_rate(order[k].first, order[k].second, stop);
    if (stop && stop->load()) return std::nullopt;
  }
  const CostModel& b = builtin_cost_model();
  return CostModel{r[0], r[1], r[2], r[3], b.composite_implicit, b.sphere_implicit};
}

std::variant<Estimate, BuildError> estimate(const ScenarioParams& params, const CostModel& cost) {
  const auto errors = validate(params);
  if (!errors.empty()) return BuildError{errors.front().pointer, errors.front().message};
  return estimate_validated(params, cost);
}

std::variant<Estimate, BuildError> estimate_validated(const ScenarioParams& params, const CostModel& cost) {
  const Scene& scene = *find_scene(params.scenario);
  // dt by prepare()'s own rule along the grains the seed draws (Scene::drawn_sizes): the
  // first prepare() sees the first grains and takes its dt from the lightest of them; a
  // later grain re-derives it only when its own limit is below that dt (advance()), and then
  // from itself. stability() reads only the lightest sphere mass and (composite grains) the
  // lightest spring pair, so one grain of a size alone in an engine of the run's
  // configuration gives that size's limit and dt. Without drawn sizes: one grain of the
  // lightest size the run can hold (size_min), never above the dt of any built scene.
  // O(grains + wall spheres) and a probe per new lightest grain: nothing placed or stepped.
  const auto& g = params.grains;
  const engine::SimulationConfig config = make_config(scene, params);
  auto probe_of = [&](double size) {
    auto sim = std::make_unique<engine::Simulation>(config);
    add_grain(*sim, g, {0.0, 0.0}, size, 0.0);
    return sim;
  };
  // `probe` gives dt; `lightest` the limit once every grain is in (dt_limit: a later lighter
  // grain lowers the limit without re-deriving dt while dt stays below it).
  std::unique_ptr<engine::Simulation> probe, lightest;
  if (const auto drawn = scene.drawn_sizes(params); drawn && !drawn->sizes.empty()) {
    const auto& s = drawn->sizes;
    const std::size_t first = std::clamp<std::size_t>(drawn->first, 1, s.size());
    double size = *std::min_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(first));
    probe = probe_of(size);
    if (auto msg = probe->prepare()) return BuildError{"/integrator/dt", *msg};
    for (std::size_t i = first; i < s.size(); ++i) {
      if (!(s[i] < size)) continue;
      size = s[i];
      lightest = probe_of(size);
      if (auto msg = lightest->prepare()) return BuildError{"/integrator/dt", *msg};
      // advance()'s rule: past the limit, or (implicit_damping, auto dt) past safety x limit.
      const bool implicit = config.integrator.scheme == engine::Scheme::implicit_damping && config.integrator.dt == 0.0;
      if ((implicit ? lightest->dt() : lightest->stability().dt_limit) < probe->dt()) probe = std::move(lightest);
    }
  } else {
    probe = probe_of(g.size_sd > 0.0 ? g.size_min : g.size_mean);
    if (auto msg = probe->prepare()) return BuildError{"/integrator/dt", *msg};
  }
  if (!lightest) lightest = std::move(probe), probe = nullptr;
  const engine::Simulation& at_dt = probe ? *probe : *lightest;
  Estimate est;
  est.dt = at_dt.dt();
  est.dt_limit = lightest->stability().dt_limit;
  est.dt_source = std::string(at_dt.dt_source());
  est.tolerance = params.integrator.tolerance;
  est.predicted_error = at_dt.predicted_error();
  const EstimateClock clock{est.dt, steps_for(std::min(0.02, params.sampling.interval), est.dt)};
  const auto phases = scene.estimate(params, clock);
  CostRate rate = cost.rate(params.grains.model, params.integrator.scheme);
  est.model_sphere_step_seconds = rate.sphere_step_seconds;
  // implicit_damping's rates are at a quarter of its limit on the paper's damping; a step's
  // CG iterations grow with dt/limit and, weakly, with the damping. Fitted to the CPU time of
  // eight short runs of drums and heaps of both models (docs/implicit.md, "The estimate"):
  // (dt/limit / 0.25)^0.25 (0.77 -> 1.15 us per composite sphere-step from 0.12 to 0.62 of
  // the limit, 8.2 -> 10.1 us per Haff-Werner sphere from 0.11 to 0.27) and (gamma / 1.5e4)^0.1
  // (the quick material, gamma = 1e3, 0.7-0.9x the paper's: the stop against the weight took
  // away most of the damping's effect; sqrt(gamma) before it).
  if (params.integrator.scheme == engine::Scheme::implicit_damping) {
    const double f = est.dt_limit > 0.0 ? est.dt / est.dt_limit : 0.25;
    rate.sphere_step_seconds *= std::clamp(std::pow(f / 0.25, 0.25) * std::pow(params.material.gamma / kPaperGamma, 0.1), 0.1, 10.0);
    // Beyond about 1000 spheres a sphere-step costs more: the solve's vectors and grain blocks
    // (about 1 kB a sphere) no longer fit the caches. (N / 1000)^0.3 takes fig. 2's bed of
    // 5000 composite spheres (7.9e-7 s a sphere-step on one thread at a quarter of the limit,
    // from its measured revolution) from the small scenes' 4.9e-7 (docs/implicit.md, "The
    // estimate"); Haff-Werner spheres were not measured beyond 150 and take the same factor.
    rate.sphere_step_seconds *= std::pow(std::max(1.0, phases.max_spheres / 1000.0), 0.3);
    // Its half kicks run as a team from 384 grains and 1000 spheres (implicit_solve.hpp): two
    // threads measured 1.6x one (a lattice of 1000 composite grains, `bench throughput
    // --implicit`) to 2.1x (fig. 2's full bed, `bench accuracy --paper-cost`); 1.8x is taken,
    // and each further thread as worth as much (not measured: this machine has two cores).
    if (params.threads > 1 && phases.max_spheres > 1000.0 && phases.max_spheres >= 384.0 * (params.grains.model == GrainModel::composite ? 5.0 : 1.0))
      rate.sphere_step_seconds /= 1.0 + 0.8 * static_cast<double>(params.threads - 1);
  }
  est.sim_time = phases.sim_time;
  est.static_overlap = phases.static_overlap;
  // A cast of a double at or beyond 2^64 is undefined (and reads 0 on x86-64, which would
  // pass the max_steps check): saturate.
  const double steps = phases.steps;
  est.steps = steps < 1.8e19 ? static_cast<std::uint64_t>(steps) : std::numeric_limits<std::uint64_t>::max();
  est.spheres = static_cast<std::size_t>(std::llround(steps > 0 ? phases.sphere_steps / steps : 0.0));
  est.step_seconds = rate.step_seconds;
  est.sphere_step_seconds = rate.sphere_step_seconds;
  est.wall_seconds = steps * rate.step_seconds + phases.sphere_steps * rate.sphere_step_seconds;
  // Memory: the checkpoint of the fullest scene, at the bytes per sphere a checkpoint takes
  // (kCheckpointSphereBytes), three times over (the state, its checkpoint, the stored copy).
  const double bodies = phases.max_spheres + scene.walls(params).spheres;
  est.memory_bytes = static_cast<std::size_t>(3 * kCheckpointSphereBytes * bodies);
  return est;
}

std::variant<Estimate, BuildError> estimate(const ScenarioParams& params, const Estimate* cost_from) {
  if (!cost_from) return estimate(params, builtin_cost_model());
  const CostRate rate{cost_from->step_seconds, cost_from->model_sphere_step_seconds};
  return estimate(params, CostModel{rate, rate, rate, rate, rate, rate});
}

WallEstimate Scene::walls(const ScenarioParams& p) const {
  // Each of the scene's own lengths as a wall of touching spheres of the mean grain size
  // (radius size_mean), a ring's circumference counted for safety: pi l / (2 r) + 1.
  WallEstimate w;
  const std::string group = "/" + std::string(name()) + "/";
  const double r = std::max(p.grains.size_mean, 1e-300);
  double longest = -1.0;
  for (const auto& info : parameter_table(name())) {
    if (info.unit != "L" || info.pointer.compare(0, group.size(), group) != 0) continue;
    const double l = std::get<double>(get_param(p, info));
    if (!(l >= 0.0)) continue;
    w.spheres += std::numbers::pi * l / (2.0 * r) + 1.0;
    if (l > longest) longest = l, w.pointer = info.pointer;
  }
  return w;
}

SetupCost setup_cost(const ScenarioParams& params) {
  const Scene* scene = find_scene(params.scenario);
  if (!scene) throw std::invalid_argument("unknown scenario '" + params.scenario + "'");
  SetupCost c;
  const auto w = scene->walls(params);
  c.wall_spheres = w.spheres;
  c.wall_pointer = w.pointer;
  c.grain_spheres = static_cast<double>(params.grains.count) * (params.grains.model == GrainModel::composite ? 5.0 : 1.0);
  c.spheres = c.wall_spheres + c.grain_spheres;
  // Builds timed with `granulard run` of 1e-4 T on the development machine (2 cores, load
  // about 9): drums of 1.6e4, 3.1e4, 6.3e4, 1.3e5 and 2.5e5 wall spheres took 0.32, 0.44,
  // 0.86, 1.78 and 3.82 s, linear at 1.5e-5 s a wall sphere (a ring sphere is placed once);
  // a heap of 1e6 wall spheres 1.83 s. Both rates rounded up bound every scene.
  constexpr double kWallSphereSeconds = 2e-5, kSphereSeconds = 2e-6;
  // The peak RSS growth of that heap's dry run was 215 MB for 1e6 spheres; rounded up.
  constexpr double kBytesPerSphere = 256.0;
  c.seconds = kWallSphereSeconds * c.wall_spheres + kSphereSeconds * c.spheres;
  c.bytes = kBytesPerSphere * c.spheres;
  return c;
}

}  // namespace granular::scenes
