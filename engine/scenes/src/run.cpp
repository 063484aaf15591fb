// ScenarioRun: builds a scene from the registry and drives the engine through its phases
// (check and sample cadence, health, progress, summary, frames), and the scenes' checkpoint.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "granular/engine/laws/law.hpp"
#include "granular/scenes/checkpoint_v2.hpp"
#include "granular/scenes/scene.hpp"

namespace granular::scenes {
namespace {

constexpr std::uint32_t kMagic = 0x4e435347;  // "GSCN"
/// 2: avalanche detector (quiet-interval rule); 3: the scene's state after the common
/// state, one layout per scene (version 2 is still read: checkpoint_v2.cpp).
constexpr std::uint32_t kVersion = 3;

const Scene& scene_of(const ScenarioParams& p) {
  const Scene* s = find_scene(p.scenario);
  if (!s) throw std::invalid_argument("unknown scenario '" + p.scenario + "'");
  return *s;
}

}  // namespace

engine::SimulationConfig make_config(const Scene& scene, const ScenarioParams& p) {
  engine::SimulationConfig c;
  c.contact.Y = p.material.Y;
  c.contact.gamma = p.material.gamma;
  c.contact.clip_attractive = p.material.clip_attractive;
  c.contact.gamma_s = p.material.gamma_s;
  c.contact.mu = p.material.mu;
  c.contact.k_t = p.material.k_t;
  c.contact.normal_law = p.material.normal_law;
  if (const engine::LawInfo* law = engine::find_normal_law(p.material.normal_law))
    for (const engine::LawParameter& lp : law->parameters) {  // the chosen law's own, defaults filled in
      const auto it = p.material.normal_params.find(std::string(law->name) + "/" + std::string(lp.name));
      c.contact.normal_params[std::string(lp.name)] = it == p.material.normal_params.end() ? lp.default_value : it->second;
    }
  c.spring.alpha = p.material.alpha;
  c.spring.gamma_sp = p.material.gamma_sp;
  c.gravity = {0.0, -p.material.g};
  c.effects.gravity = p.material.g > 0.0;
  c.effects.springs = p.grains.model == GrainModel::composite;
  c.effects.friction = p.grains.model == GrainModel::sphere ? p.grains.friction : engine::FrictionModel::none;
  c.effects.rotation = c.effects.friction != engine::FrictionModel::none;
  c.integrator = p.integrator;
  c.threads = p.threads;
  c.health.max_overlap_fraction = p.health.max_overlap;
  // Grains circulate in a drum and pile up in drop order on a heap: renumbering them by
  // cell keeps partners close in memory (~2x at 1e5 spheres, ~10x at 1e6 when mixed;
  // docs/engine.md). Every 2000 steps costs well under 1% of the steps between.
  c.reorder_interval = 2000;
  scene.configure(p, c);
  return c;
}

namespace {

void save_core(CheckpointWriter& w, const RunCore& c) {
  for (auto v : c.rng.s) w.put(v);
  w.put<std::uint8_t>(c.done ? 1 : 0);
  w.str(c.failure);
  w.put(c.check_every), w.put(c.sample_every);
  w.put(c.max_overlap), w.put(c.wall_seconds), w.put(c.steps_run);
  w.put<std::uint64_t>(c.samples.size());
  for (const auto& s : c.samples) w.str(s.name), w.put(s.t), w.put(s.value);
  w.put<std::uint64_t>(c.events.size());
  for (const auto& e : c.events) {
    w.str(e.type), w.put(e.t);
    w.put<std::uint64_t>(e.fields.size());
    for (const auto& [k, v] : e.fields) w.str(k), w.put(v);
  }
}

void load_core(CheckpointReader& r, RunCore& c) {
  for (auto& v : c.rng.s) v = r.get<std::uint64_t>();
  c.done = r.get<std::uint8_t>() != 0;
  c.failure = r.str();
  c.check_every = r.get<std::uint64_t>(), c.sample_every = r.get<std::uint64_t>();
  c.max_overlap = r.get<double>(), c.wall_seconds = r.get<double>(), c.steps_run = r.get<std::uint64_t>();
  read_run_buffers(r, c);
}

// Trajectory frames fall on check steps, like samples, so taking them changes no step.
void set_frame_every(RunCore& c) {
  const double interval = c.params.output.trajectory_interval;
  c.frame_every = interval > 0 ? std::max<std::uint64_t>(1, c.steps_for(interval) / c.check_every) * c.check_every : 0;
}

Frame frame_of(const engine::Simulation& sim) {
  Frame f;
  f.t = sim.time();
  f.step = sim.step_count();
  const auto X = sim.x(), Y = sim.y(), VX = sim.vx(), VY = sim.vy(), R = sim.radius(), W = sim.omega();
  const auto G = sim.grain_of();
  const auto WX = sim.wall_x(), WY = sim.wall_y(), WR = sim.wall_radius();
  bool walls_inside = false;
  for (std::size_t i = 0; i < G.size() && !walls_inside; ++i) walls_inside = G[i] < 0;
  const std::size_t n = X.size() + (walls_inside ? 0 : WX.size());
  for (auto* v : {&f.x, &f.y, &f.vx, &f.vy, &f.radius, &f.wz}) v->reserve(n);
  f.grain.reserve(n), f.kind.reserve(n);
  for (std::size_t i = 0; i < X.size(); ++i) {
    f.x.push_back(X[i]), f.y.push_back(Y[i]), f.vx.push_back(VX[i]), f.vy.push_back(VY[i]);
    f.radius.push_back(R[i]);
    f.wz.push_back(i < W.size() ? W[i] : 0.0);
    const std::int64_t g = i < G.size() ? G[i] : 0;
    f.grain.push_back(g);
    f.kind.push_back(g < 0 ? SphereKind::wall : SphereKind::grain);
  }
  if (!walls_inside) {
    for (std::size_t i = 0; i < WX.size(); ++i) {
      f.x.push_back(WX[i]), f.y.push_back(WY[i]), f.vx.push_back(0), f.vy.push_back(0), f.wz.push_back(0);
      f.radius.push_back(WR[i]);
      f.grain.push_back(-1);
      f.kind.push_back(SphereKind::wall);
    }
  }
  return f;
}

}  // namespace

void read_run_buffers(CheckpointReader& r, RunCore& c) {
  c.samples.resize(r.get<std::uint64_t>());
  for (auto& s : c.samples) s.name = r.str(), s.t = r.get<double>(), s.value = r.get<double>();
  c.events.resize(r.get<std::uint64_t>());
  for (auto& e : c.events) {
    e.type = r.str(), e.t = r.get<double>();
    e.fields.resize(r.get<std::uint64_t>());
    for (auto& [k, v] : e.fields) k = r.str(), v = r.get<double>();
  }
}

ScenarioRun::ScenarioRun(std::unique_ptr<RunCore> core, std::unique_ptr<SceneState> scene)
    : core_(std::move(core)), scene_(std::move(scene)) {}
ScenarioRun::ScenarioRun(ScenarioRun&&) noexcept = default;
ScenarioRun& ScenarioRun::operator=(ScenarioRun&&) noexcept = default;
ScenarioRun::~ScenarioRun() = default;

std::variant<ScenarioRun, BuildError> ScenarioRun::build(const ScenarioParams& params, const std::atomic<bool>* cancel) {
  const auto errors = validate(params);
  if (!errors.empty()) return BuildError{errors.front().pointer, errors.front().message};
  const Scene& scene = scene_of(params);
  auto core = std::make_unique<RunCore>(params, engine::Simulation(make_config(scene, params)));
  core->cancel = cancel;
  std::variant<std::unique_ptr<SceneState>, BuildError> built;
  try {
    built = scene.build(*core);
  } catch (const BuildCancelled&) {
    return BuildError{"", kBuildCancelled};
  }
  core->cancel = nullptr;  // the pointer is the caller's: not kept past the build
  if (auto* e = std::get_if<BuildError>(&built)) return *e;
  auto state = std::move(std::get<std::unique_ptr<SceneState>>(built));
  if (auto msg = core->sim.prepare()) return BuildError{"/integrator/dt", *msg};
  core->check_every = core->steps_for(std::min(0.02, params.sampling.interval));
  core->sample_every = core->steps_for(params.sampling.interval);
  core->sample_every = std::max<std::uint64_t>(1, core->sample_every / core->check_every) * core->check_every;
  state->sample(*core);
  set_frame_every(*core);
  if (core->frame_every > 0) core->frames.push_back(frame_of(core->sim));
  return ScenarioRun(std::move(core), std::move(state));
}

ScenarioRun ScenarioRun::restore(const ScenarioParams& params, std::span<const std::uint8_t> blob) {
  const Scene& scene = scene_of(params);
  CheckpointReader r(blob, kMagic, 2, kVersion, "scenes checkpoint");
  const auto version = r.version();
  auto core = std::make_unique<RunCore>(params, engine::Simulation::load(r.bytes()));
  // The threads are the request's (a daemon's grant), not the saving run's: the engine's
  // checkpoint keeps its own count, and a run resumed where fewer are granted ran on it.
  core->sim.set_threads(params.threads);
  std::unique_ptr<SceneState> state;
  if (version == 2) {
    LegacyCheckpointV2 legacy;
    read_checkpoint_v2(r, *core, legacy);
    state = scene.restore_v2(legacy);
    if (!state) throw std::runtime_error("scenes checkpoint: version 2 has no " + params.scenario + " state");
  } else {
    if (const auto name = r.str(); name != params.scenario)
      throw std::runtime_error("scenes checkpoint: of a " + name + " run, not " + params.scenario);
    load_core(r, *core);
    state = scene.restore(*core, r);
  }
  set_frame_every(*core);
  return ScenarioRun(std::move(core), std::move(state));
}

std::vector<std::uint8_t> ScenarioRun::checkpoint() const {
  CheckpointWriter w(kMagic, kVersion);
  w.bytes(core_->sim.save());
  w.str(core_->params.scenario);
  save_core(w, *core_);
  scene_->save(w);
  return std::move(w).take();
}

engine::StepStatus ScenarioRun::advance(std::uint64_t max_steps) {
  auto& c = *core_;
  engine::StepStatus status;
  if (c.done) {
    if (!c.failure.empty()) status = {false, c.failure};
    return status;
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::uint64_t done = 0;
  while (done < max_steps && !c.done) {
    const std::uint64_t step = c.sim.step_count();
    const std::uint64_t to_check = c.check_every - step % c.check_every;
    const std::uint64_t chunk = std::min(to_check, max_steps - done);
    status = c.sim.advance(chunk);
    done += chunk;
    c.steps_run += chunk;
    if (!status.ok) {
      c.fail(status.reason);
      break;
    }
    const std::uint64_t now = c.sim.step_count();
    if (now % c.check_every == 0) {
      c.max_overlap = std::max(c.max_overlap, c.sim.max_overlap_fraction());
      scene_->check(c);
    }
    if (now % c.sample_every == 0) scene_->sample(c);
    if (c.frame_every > 0 && now % c.frame_every == 0) c.frames.push_back(frame_of(c.sim));
  }
  c.wall_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // A scene's rules may end the run with core.fail() between steps (a drum with no room to
  // pour, a silo full to its walls): the engine's status was ok, the run's is not.
  if (!c.failure.empty()) status = {false, c.failure};
  return status;
}

bool ScenarioRun::finished() const { return core_->done; }

Progress ScenarioRun::progress() const {
  const auto& c = *core_;
  Progress p;
  p.phase = c.done ? "done" : std::string(scene_->phase());
  p.step = c.sim.step_count();
  p.sim_time = c.sim.time();
  scene_->progress(c, p);
  // A run ends at the first check at or after its end time (up to min(0.02, interval) later):
  // the end a finished run reports is the time it ended, never below its sim_time.
  if (c.done) {
    p.fraction = 1.0;
    if (std::isfinite(p.sim_time_end) && p.sim_time_end < p.sim_time) p.sim_time_end = p.sim_time;
  }
  return p;
}

std::vector<Sample> ScenarioRun::drain_samples() { return std::exchange(core_->samples, {}); }
std::vector<DomainEvent> ScenarioRun::drain_events() { return std::exchange(core_->events, {}); }
std::vector<Frame> ScenarioRun::drain_frames() { return std::exchange(core_->frames, {}); }
std::uint64_t ScenarioRun::frame_every() const { return core_->frame_every; }

Summary ScenarioRun::summary() const {
  const auto& c = *core_;
  const auto& sim = c.sim;
  Summary out;
  scene_->summarize(c, out);
  const auto e = sim.energy();
  out.emplace_back("dt", sim.dt());
  const auto stab = sim.stability();
  out.emplace_back("dt_limit", stab.dt_limit);
  out.emplace_back("dt_over_limit", stab.dt_limit > 0 ? sim.dt() / stab.dt_limit : 0.0);
  out.emplace_back("dt_from_tolerance", sim.dt_source() == "tolerance" ? 1.0 : 0.0);
  if (c.params.integrator.tolerance > 0) out.emplace_back("tolerance", c.params.integrator.tolerance);
  out.emplace_back("predicted_error", sim.predicted_error());
  out.emplace_back("steps", static_cast<double>(sim.step_count()));
  out.emplace_back("sim_time", sim.time());
  out.emplace_back("energy_residual", e.residual);
  out.emplace_back("energy_residual_relative", e.moved > 0 ? e.residual / e.moved : 0.0);
  if (c.params.material.normal_law == "linear_literal_damping") {
    // Its dashpot injects while contacts unload: the two parts of its net (issue 15.6).
    out.emplace_back("energy_literal_dissipated", e.literal_dissipated);
    out.emplace_back("energy_literal_injected", e.literal_injected);
  }
  out.emplace_back("max_overlap", std::max(c.max_overlap, sim.max_overlap_fraction()));
  out.emplace_back("mean_overlap", sim.mean_overlap_fraction());
  if (c.params.grains.model == GrainModel::composite)
    out.emplace_back("max_intra_grain_overlap", sim.max_intra_grain_overlap_fraction());
  out.emplace_back("wall_seconds", c.wall_seconds);
  out.emplace_back("spheres", static_cast<double>(sim.sphere_count()));
  out.emplace_back("grains", static_cast<double>(sim.grains().size()));
  out.emplace_back("wall_spheres", static_cast<double>(sim.wall_sphere_count()));
  out.emplace_back("sphere_steps_per_second",
                   c.wall_seconds > 0 ? static_cast<double>(sim.sphere_count()) * static_cast<double>(c.steps_run) / c.wall_seconds : 0.0);
  if (c.params.integrator.scheme == engine::Scheme::implicit_damping) {
    // The solver's work since the run was built or resumed (issue 14: a bounded, reported count).
    const auto st = sim.solver_stats();
    const double steps = static_cast<double>(std::max<std::uint64_t>(st.steps, 1));
    out.emplace_back("solver_cg_per_step", static_cast<double>(st.cg_iterations) / steps);
    out.emplace_back("solver_cg_max_per_step", static_cast<double>(st.cg_max_per_step));
    out.emplace_back("solver_outer_max", static_cast<double>(st.outer_max_per_step));
    out.emplace_back("solver_unconverged_solves", static_cast<double>(st.unconverged_solves));
    out.emplace_back("solver_residual_max", st.residual_max);
  }
  for (const auto& eff : sim.active_effects()) out.emplace_back("effect_" + eff, 1.0);
  out.emplace_back("failed", c.failure.empty() ? 0.0 : 1.0);
  return out;
}

Frame ScenarioRun::frame() const { return frame_of(core_->sim); }

const engine::Simulation& ScenarioRun::simulation() const { return core_->sim; }
const ScenarioParams& ScenarioRun::params() const { return core_->params; }

}  // namespace granular::scenes
