// What a scene implements (Scene, SceneState) and the shared machinery it calls: parameter
// entries, the run's common state (RunCore), the seeded RNG, grain placement and wall rings.
// A scene is one folder under engine/scenes/ plus one line in src/registry.cpp (docs/scenes.md).
#pragma once

#include <atomic>
#include <cmath>
#include <functional>
#include <initializer_list>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "granular/engine/codec.hpp"
#include "granular/scenes/scenario.hpp"

namespace granular::scenes {

// The scenes' checkpoint is written with the engine's one codec (magic + version, bounds-checked).
using CheckpointWriter = engine::ByteWriter;
using CheckpointReader = engine::ByteReader;


// ---- deterministic random numbers (own transforms: std distributions are implementation-defined) ----
struct Rng {
  std::uint64_t s[4]{};  // xoshiro256** state
  explicit Rng(std::uint64_t seed = 1);
  std::uint64_t next();
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double normal();  ///< Box-Muller, one value per call (no cached state)
  /// Normal(mean, sd) truncated to [lo, hi] by redrawing.
  double truncated(double mean, double sd, double lo, double hi);
};

// ---- parameter entries: a scene lists its own, the common blocks are listed once ----
struct ParamEntry {
  ParamInfo info;
  std::function<ParamValue(const ScenarioParams&)> get;
  std::function<void(ScenarioParams&, const ParamValue&)> set;
};
/// Where a parameter lives in ScenarioParams: a number, an integer or a boolean field.
struct FieldRef {
  using Number = double& (*)(ScenarioParams&);
  using Integer = std::int64_t& (*)(ScenarioParams&);
  using Boolean = bool& (*)(ScenarioParams&);
  using Count = int& (*)(ScenarioParams&);  ///< an integer kept as int (read and written as one)
  FieldRef(Number f) : field(f) {}
  FieldRef(Integer f) : field(f) {}
  FieldRef(Boolean f) : field(f) {}
  FieldRef(Count f) : field(f) {}
  std::variant<Number, Integer, Boolean, Count> field;
};
/// A field of the common blocks by its path: at<&ScenarioParams::grains, &GrainSpec::size_mean>().
template <auto... Path>
FieldRef at() {
  return FieldRef(+[](ScenarioParams& p) -> auto& { return (p .* ... .* Path); });
}
template <class>
struct SpecOfMember;
template <class Spec, class T>
struct SpecOfMember<T Spec::*> {
  using type = Spec;
};
/// A field of the scene's own struct: own<&DrumSpec::diameter>().
template <auto Field>
FieldRef own() {
  using Spec = typename SpecOfMember<decltype(Field)>::type;
  return FieldRef(+[](ScenarioParams& p) -> auto& { return p.scene.get<Spec>().*Field; });
}
/// One row of a parameter table: pointer, unit, inclusive bounds (a boolean's are 0 and 1),
/// the field, the description.
struct FieldRow {
  const char* pointer;
  const char* unit;
  double lo, hi;
  FieldRef field;
  std::string description;
};
/// The entries of `rows`, in their order, appended to `t`.
void add_fields(std::vector<ParamEntry>& t, std::initializer_list<FieldRow> rows);
/// The entries of `rows`, in their order.
std::vector<ParamEntry> fields(std::initializer_list<FieldRow> rows);
std::vector<ParamEntry> fields(const std::vector<FieldRow>& rows);
/// The row every scene with walls of random spheres has (build_ring, build_floor): the
/// relative sd of their radii, `spheres` naming them in the description. Below 0.45, so
/// that the radii, truncated at +-2 sd, stay above a tenth of their mean.
FieldRow wall_size_sd_row(const char* pointer, FieldRef field, std::string_view spheres = "the wall sphere radii");

// ---- the run's common state ----
/// What every scene's run shares: the engine, the seeded RNG (placement draws from it in
/// build order), the check/sample cadence in steps, the health high-water mark and the
/// sample and event buffers the service drains.
struct RunCore {
  ScenarioParams params;
  engine::Simulation sim;
  Rng rng;
  bool done = false;
  std::string failure;
  std::uint64_t check_every = 1, sample_every = 1;
  double max_overlap = 0;
  double wall_seconds = 0;
  std::uint64_t steps_run = 0;
  std::vector<Sample> samples;
  std::vector<DomainEvent> events;
  std::uint64_t frame_every = 0;  ///< steps between trajectory frames, a multiple of check_every; 0 = none
  std::vector<Frame> frames;

  /// Set while the scene is built on a worker: the placement loops stop when it turns true.
  const std::atomic<bool>* cancel = nullptr;

  RunCore(const ScenarioParams& p, engine::Simulation s) : params(p), sim(std::move(s)), rng(p.seed) {}
  /// Steps for `t` of simulated time at the run's dt, at least 1.
  std::uint64_t steps_for(double t) const;
  /// A sample of observable `name` at the current time.
  void push(std::string name, double v) { samples.push_back({std::move(name), sim.time(), v}); }
  void finish() { done = true; }
  void fail(std::string reason) {
    failure = std::move(reason);
    done = true;
  }
};

/// A scene's part of one run: its phase, rules and accumulators. Kept on the heap for the
/// run's life; every call gets the common state.
class SceneState {
 public:
  virtual ~SceneState() = default;
  /// The current phase while the run is not done (Progress::phase), e.g. "settling".
  virtual std::string_view phase() const = 0;
  /// At every check step (RunCore::check_every): the scene's rules; ends the run with
  /// core.finish() or core.fail().
  virtual void check(RunCore& core) = 0;
  /// At every sample step, and once right after the build.
  virtual void sample(RunCore& core) = 0;
  /// Sets sim_time_end and fraction (phase, step and sim_time are set already).
  virtual void progress(const RunCore& core, Progress& p) const = 0;
  /// The scene's summary values; the common ones (dt, steps, energy, ...) follow.
  virtual void summarize(const RunCore& core, Summary& out) const = 0;
  /// The state restore() reads back, after the common part of the checkpoint.
  virtual void save(CheckpointWriter& w) const = 0;
};

/// What the estimate knows before anything is built: the run's dt (prepare()'s rule on the
/// lightest grain the run can hold) and the check cadence it gives (RunCore::check_every).
struct EstimateClock {
  double dt = 0.0;  ///< unit: T
  std::uint64_t check_every = 1;
};

/// What the scene's phases give the estimate (the common code adds dt, wall time, memory).
struct PhaseEstimate {
  double sim_time = 0.0;      ///< simulated time of the whole run (unit: T)
  double steps = 0.0;         ///< integration steps
  double sphere_steps = 0.0;  ///< spheres present summed over the steps
  double max_spheres = 0.0;   ///< largest number of grain spheres along the run
  /// Predicted static overlap / smallest radius of the most loaded contact (0: not predicted).
  double static_overlap = 0.0;
};

/// The grain sizes a run adds (unit: L), in the order it adds them, drawn from its seed as its
/// build draws them (no body placed): the estimate's dt follows prepare()'s rule along them.
/// The first `first` are in before the run's first prepare(); each later one comes alone.
struct DrawnSizes {
  std::vector<double> sizes;
  std::size_t first = 1;
};

/// Wall spheres of a scene before it is built, and the field that sets their number.
struct WallEstimate {
  double spheres = 0.0;
  std::string pointer;  ///< e.g. "/drum/diameter"
};

struct LegacyCheckpointV2;  // granular/scenes/checkpoint_v2.hpp

/// A scene's part of one preset: what it means for the scene (appended to the common
/// description) and the values it sets, by JSON pointer, as a request's fields are set.
struct ScenePreset {
  std::string description;
  std::vector<std::pair<std::string, ParamValue>> values;
};
struct ScenePresets {
  ScenePreset paper, quick;
};

/// A scene: one static instance per scene (scene_instance), listed in the registry.
class Scene {
 public:
  virtual ~Scene() = default;
  /// The "scenario" name of requests, and the group of the scene's own parameters.
  virtual std::string_view name() const = 0;
  /// The scene's own parameters: its group (/<name>/...) and any it adds to a common group
  /// (e.g. /duration/revolutions). Getters and setters use the scene's typed block.
  virtual std::vector<ParamEntry> parameters() const = 0;
  /// The scene's wording of common fields, by pointer (e.g. what /duration/sim_time bounds
  /// here); a field not listed keeps the common description.
  virtual std::vector<std::pair<std::string, std::string>> descriptions() const { return {}; }
  /// The scene's part of the presets (the common values are set first).
  virtual ScenePresets presets() const = 0;
  /// Cross-field rules of the scene's own fields (bounds are checked from the table).
  virtual void validate(const ScenarioParams& p, std::vector<FieldError>& errors) const = 0;
  /// The scene's own observables; kinetic_energy and contacts, which every scene samples,
  /// follow them in the table.
  virtual std::vector<ObservableInfo> observables() const = 0;
  /// The domain events the scene emits (DomainEvent::type), with their fields.
  virtual std::vector<EventTypeInfo> event_types() const = 0;
  /// Scene-specific engine settings on top of the common ones (e.g. moving walls).
  virtual void configure(const ScenarioParams&, engine::SimulationConfig&) const {}
  /// Places walls and the first grains into core.sim (not yet prepared); errors name a field.
  virtual std::variant<std::unique_ptr<SceneState>, BuildError> build(RunCore& core) const = 0;
  /// Reads back what SceneState::save() wrote.
  virtual std::unique_ptr<SceneState> restore(RunCore& core, CheckpointReader& r) const = 0;
  /// A version-2 checkpoint's scene state (drum and heap shared one layout then); null for
  /// scenes that came later.
  virtual std::unique_ptr<SceneState> restore_v2(const LegacyCheckpointV2&) const { return nullptr; }
  /// Steps and spheres along the run from the scene's phases, from the parameters and the
  /// run's clock alone: nothing is built (a dry run answers on the HTTP thread).
  virtual PhaseEstimate estimate(const ScenarioParams& p, const EstimateClock& clock) const = 0;
  /// The sizes the run draws (DrawnSizes), O(grains + wall spheres), nothing built; nothing
  /// when the scene does not say (the estimate then takes dt from /grains/size_min).
  virtual std::optional<DrawnSizes> drawn_sizes(const ScenarioParams&) const { return std::nullopt; }
  /// About how many wall spheres build() places, from the parameters alone (nothing is
  /// built: a daemon checks it against its limit first). The default reads the scene's own
  /// length fields as walls of spheres of the mean grain size; a scene whose walls grow
  /// with something else (e.g. the fill height) says so here.
  virtual WallEstimate walls(const ScenarioParams& p) const;
};

/// What a scene is as data (Scene::name(), parameters(), observables(), event_types()).
struct SceneInfo {
  std::string_view name;
  std::vector<FieldRow> parameters;
  std::vector<ObservableInfo> observables;
  std::vector<EventTypeInfo> event_types;
};

/// The Scene a scene folder defines: its data (SceneInfo) and the hooks of its state type
/// `State`, which has `std::optional<BuildError> build(RunCore&)`, `void
/// load(CheckpointReader&)` and `static PhaseEstimate estimate(const ScenarioParams&, const
/// EstimateClock&)`; the scene's class adds its rules (presets, validate, walls, ...).
template <class State>
class SceneOf : public Scene {
 public:
  explicit SceneOf(SceneInfo info)
      : name_(info.name), parameters_(fields(info.parameters)), observables_(std::move(info.observables)),
        event_types_(std::move(info.event_types)) {}
  std::string_view name() const final { return name_; }
  std::vector<ParamEntry> parameters() const final { return parameters_; }
  std::vector<ObservableInfo> observables() const final { return observables_; }
  std::vector<EventTypeInfo> event_types() const final { return event_types_; }
  std::variant<std::unique_ptr<SceneState>, BuildError> build(RunCore& core) const override {
    auto s = std::make_unique<State>();
    if (auto err = s->build(core)) return *err;
    return std::unique_ptr<SceneState>(std::move(s));
  }
  std::unique_ptr<SceneState> restore(RunCore&, CheckpointReader& r) const override {
    auto s = std::make_unique<State>();
    s->load(r);
    return s;
  }
  PhaseEstimate estimate(const ScenarioParams& p, const EstimateClock& clock) const override {
    return State::estimate(p, clock);
  }
  std::optional<DrawnSizes> drawn_sizes(const ScenarioParams& p) const override {
    if constexpr (requires { State::drawn_sizes(p); })
      return State::drawn_sizes(p);
    else
      return std::nullopt;
  }

 private:
  std::string_view name_;
  std::vector<ParamEntry> parameters_;
  std::vector<ObservableInfo> observables_;
  std::vector<EventTypeInfo> event_types_;
};

// ---- shared helpers for scenes ----
/// The engine configuration of a run of `scene` (common fields, then Scene::configure).
engine::SimulationConfig make_config(const Scene& scene, const ScenarioParams& p);
/// Steps for `t` of simulated time at `dt`, at least 1 (RunCore::steps_for at the run's dt).
std::uint64_t steps_for(double t, double dt);
/// Thrown by the placement loops when RunCore::cancel turns true; ScenarioRun::build
/// answers it as BuildError{"", kBuildCancelled}.
struct BuildCancelled {};
/// Throws BuildCancelled when `cancel` is set and true (cheap: one relaxed load).
inline void check_cancel(const std::atomic<bool>* cancel) {
  if (cancel && cancel->load(std::memory_order_relaxed)) throw BuildCancelled{};
}
/// L/r actually used by composite grains (from S when S is given).
double ratio_of(const GrainSpec& g);
/// Radius of the disk around a grain's centre that contains all of it (unit: L).
double bound_radius(const GrainSpec& g, double size);
/// Half-side of an axis-aligned box holding the grain tilted by up to 0.1 rad (unit: L).
double half_extent(const GrainSpec& g, double size);
/// Width of the mean grain: L of a composite grain, 2R of a sphere (unit: L).
inline double mean_grain_width(const GrainSpec& g) {
  return g.size_mean * (g.model == GrainModel::composite ? 1.0 : 2.0);
}
double draw_size(Rng& rng, const GrainSpec& g);
/// A grain of the run's model at `at` with velocity `v` (unit: L/T), tilted by `angle`
/// (rad) when composite.
std::int64_t add_grain(engine::Simulation& sim, const GrainSpec& g, engine::Vec2 at, double size, double angle,
                       engine::Vec2 v = {0.0, 0.0});
/// Ring of touching wall spheres whose innermost points lie on the circle of diameter D
/// about the origin; radii ~ N(mean, rel_sd mean) truncated at +-2 sd.
void build_ring(engine::Simulation& sim, Rng& rng, double D, double mean, double rel_sd, int motion,
                const std::atomic<bool>* cancel = nullptr);
/// Chain of touching fixed spheres resting on y = 0 over [-length/2, length/2]; returns
/// the mean height of their tops (unit: L).
double build_floor(engine::Simulation& sim, Rng& rng, double length, double mean, double rel_sd,
                   const std::atomic<bool>* cancel = nullptr);

/// Per-grain centre of mass, velocity and mass (grains of zero mass skipped).
struct GrainState {
  std::vector<double> x, y, vx, vy, m;
};
GrainState grain_state(const engine::Simulation& sim);
/// Largest speed of a grain sphere (unit: L/T).
double max_grain_speed(const engine::Simulation& sim);
/// Translational plus rotational kinetic energy (unit: M L^2/T^2).
double kinetic_energy(const engine::Simulation& sim);
/// Highest point of any grain sphere, at least `floor` (unit: L).
double grain_top(const engine::Simulation& sim, double floor);
/// A number for messages, with `precision` significant digits.
std::string fmt_num(double v, int precision = 6);

/// The one instance of scene class S, built on first use.
template <class S>
const Scene& scene_instance() {
  static const S scene;
  return scene;
}

}  // namespace granular::scenes
