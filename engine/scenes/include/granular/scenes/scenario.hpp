// Scenes, as the service sees them: the run parameters (common blocks plus the scenario's
// own block), the parameter table (default, unit, bounds, description) of each scenario in
// the registry, presets, observables, event types, the cost estimate and ScenarioRun, which
// builds a Simulation and drives it while sampling the scene's observables. No JSON, HTTP or
// SQLite here; a scene itself implements granular/scenes/scene.hpp in its own folder.
#pragma once

#include <any>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <typeinfo>
#include <utility>
#include <variant>
#include <vector>

#include "granular/engine/simulation.hpp"

namespace granular::scenes {

enum class GrainModel { composite, sphere };

struct GrainSpec {
  GrainModel model = GrainModel::composite;
  int count = 1000;            ///< number of grains (drum: all at once; heap: dropped)
  double size_mean = 3.0;      ///< mean L (composite) or R (sphere) (unit: L)
  double size_sd = 1.0;        ///< standard deviation of the size (unit: L)
  double size_min = 1.0;       ///< truncation, redraw below (unit: L), > 0
  double size_max = 5.0;       ///< truncation, redraw above (unit: L)
  double L_over_r = 4.0;       ///< composite corner ratio L/r
  double shape = 0.0;          ///< shape value S; 0 = derive from L_over_r
  bool shape_branch_above = false;  ///< for a given S: take L/r above 9.657
  bool fixed_mass = false;     ///< scale density so grain mass equals the reference shape's
  double density = 1.0;        ///< rho (unit: M/L^2)
  engine::FrictionModel friction = engine::FrictionModel::none;  ///< spheres only
};

struct MaterialSpec {
  double Y = 1e4, gamma = 1.5e4, alpha = 1e4, gamma_sp = 3e4, gamma_s = 3e4, mu = 0.5;
  double k_t = 2.0 / 7.0 * 1e4;
  double g = 9.81;                ///< unit: L/T^2
  bool clip_attractive = false;
  std::string normal_law = "linear";  ///< engine::normal_laws() keyword
  /// Own parameters of the normal laws, "law/name" -> value (unit as the law declares);
  /// absent = the law's default. Only the chosen law's reach the engine.
  std::map<std::string, double, std::less<>> normal_params;
};

struct DurationSpec {
  double sim_time = 0.0;          ///< simulated time; what it bounds is the scene's (unit: T)
  /// Revolutions of a rotating scene after settling (listed only by scenes that rotate).
  double revolutions = 0.0;
};

/// The run's integrator: the engine's own block (scheme, corrector, dt, tolerance, safety,
/// solver_tolerance; units and meaning in simulation.hpp), handed to it as it is.
using IntegratorSpec = engine::IntegratorConfig;

struct SamplingSpec {
  double interval = 0.1;          ///< observable sampling interval (unit: T)
};

/// What a run records beyond its observables.
struct OutputSpec {
  double trajectory_interval = 0.0;  ///< simulated time between trajectory frames (unit: T); 0 = none
};

struct HealthSpec {
  /// Largest overlap / smaller radius before the run fails (the engine's check). The
  /// presets raise it to 0.8: with rho = 1, g = 9.81 and Y = 1e4 a corner sphere under a
  /// deep bed creeps to 0.5 (docs/scenes.md).
  double max_overlap = 0.5;
};

/// A scenario's own parameter struct, type-erased so that adding a scene adds no member to
/// ScenarioParams. Copyable; empty means the struct's defaults. Typed access lives in the
/// scene's folder (e.g. drum_spec(params)), through get<Spec>().
class SceneBlock {
 public:
  template <class Spec>
  Spec& get() {
    if (!value_.has_value()) value_ = Spec{};
    if (auto* s = std::any_cast<Spec>(&value_)) return *s;
    throw std::logic_error(std::string("scene parameters hold another scene's block, not ") + typeid(Spec).name());
  }
  template <class Spec>
  const Spec& get() const {
    static const Spec defaults{};
    if (!value_.has_value()) return defaults;
    if (const auto* s = std::any_cast<Spec>(&value_)) return *s;
    throw std::logic_error(std::string("scene parameters hold another scene's block, not ") + typeid(Spec).name());
  }

 private:
  std::any value_;
};

struct ScenarioParams {
  std::string scenario;           ///< a name in the scene registry, e.g. "drum"
  std::uint64_t seed = 1;
  std::string preset = "paper";
  int threads = 1;
  GrainSpec grains;
  MaterialSpec material;
  DurationSpec duration;
  IntegratorSpec integrator;
  SamplingSpec sampling;
  OutputSpec output;
  HealthSpec health;
  SceneBlock scene;               ///< the scenario's own fields (its table's /<scenario>/...)
};

// ---- the scenes ----
class Scene;  // granular/scenes/scene.hpp
/// Every scene, in registry order (engine/scenes/src/registry.cpp).
const std::vector<const Scene*>& scene_registry();
const Scene* find_scene(std::string_view name);
std::vector<std::string> scene_names();
/// The struct defaults of `scenario` (before any preset); throws std::invalid_argument for a
/// name not in the registry.
ScenarioParams default_params(std::string_view scenario);

// ---- parameter table: drives validation, the API's JSON mapping and GET /scenarios ----
enum class ParamType { number, integer, boolean, choice, text };
using ParamValue = std::variant<double, std::int64_t, bool, std::string>;

struct ParamInfo {
  std::string pointer;      ///< JSON pointer, e.g. "/drum/diameter"
  ParamType type = ParamType::number;
  std::string unit;         ///< e.g. "L", "1/T", "" for dimensionless
  std::string description;
  double min = 0.0;         ///< inclusive bounds for number/integer
  double max = 0.0;
  std::vector<std::string> choices;  ///< for choice
};

/// Parameters of `scenario`: the common blocks and the scene's own, in one order. Throws
/// std::invalid_argument for a name not in the registry.
const std::vector<ParamInfo>& parameter_table(std::string_view scenario);
/// By params.scenario's table; throws std::invalid_argument for a pointer not in it.
ParamValue get_param(const ScenarioParams& params, const ParamInfo& info);
/// Sets a value of the right type (no bound check; see validate()).
void set_param(ScenarioParams& params, const ParamInfo& info, const ParamValue& value);

struct FieldError {
  std::string pointer;  ///< JSON pointer of the offending field
  std::string message;  ///< what is wrong and what would be accepted
};
/// Bounds, cross-field rules (size distribution above zero, ...), then the scene's own
/// rules. Empty = valid.
std::vector<FieldError> validate(const ScenarioParams& params);

std::vector<std::string> preset_names();
/// Defaults overridden by the named preset; nullopt for an unknown preset or scenario.
std::optional<ScenarioParams> preset(std::string_view scenario, std::string_view name);
std::string preset_description(std::string_view scenario, std::string_view name);
/// Sets grains.model and the paper's size distribution for it (composite: L ~ N(3,1) on
/// [1,5]; sphere: R ~ N(1,1) on [0.5,2] with haff_werner friction).
void use_model(ScenarioParams& params, GrainModel model);

// ---- observables and domain events ----
struct ObservableInfo {
  std::string name;   ///< e.g. "theta", "v_bar", "kinetic_energy", "contacts", "heap_mass"
  std::string unit;
  std::string description;
};
/// Throws std::invalid_argument for a name not in the registry.
const std::vector<ObservableInfo>& observables(std::string_view scenario);

/// A kind of domain event a scene emits (e.g. "avalanche"), with its payload fields.
struct EventTypeInfo {
  std::string type;
  std::string description;
  std::vector<std::string> fields;
};
/// Throws std::invalid_argument for a name not in the registry.
const std::vector<EventTypeInfo>& event_types(std::string_view scenario);
/// The event types of every scene in the registry, each type once.
std::vector<EventTypeInfo> domain_event_types();

struct Sample {
  std::string name;
  double t = 0.0;
  double value = 0.0;
};

struct DomainEvent {   ///< e.g. "avalanche" with fields size_grains, mass
  std::string type;
  double t = 0.0;
  std::vector<std::pair<std::string, double>> fields;
};

struct Progress {
  std::string phase;        ///< the scene's phase ("settling", "rotating", "dropping", ...) or "done"
  std::uint64_t step = 0;
  double sim_time = 0.0;
  double sim_time_end = 0.0;  ///< estimate of the final simulated time
  double fraction = 0.0;      ///< 0..1
};

/// What a sphere of a frame belongs to.
enum class SphereKind : std::uint8_t { grain = 0, wall = 1 };

/// A frame for snapshots and trajectories (SVG, extended XYZ, LAMMPS dump): one entry per
/// sphere in each array, grains' spheres first, then the wall spheres.
struct Frame {
  double t = 0.0;
  std::uint64_t step = 0;
  std::vector<double> x, y, vx, vy, radius;
  std::vector<double> wz;            ///< angular velocity (unit: 1/T), 0 where rotation is off
  std::vector<std::int64_t> grain;   ///< -1 for walls
  std::vector<SphereKind> kind;
};

// ---- cost estimate ----
/// Wall seconds per step on one thread = step_seconds + sphere_step_seconds * spheres.
struct CostRate {
  double step_seconds = 0.0;
  double sphere_step_seconds = 0.0;
};
/// Rates per grain model (a composite sphere carries springs; a frictional sphere spins)
/// and integrator order (a Gear 6 step costs ~1.3x a velocity Verlet step per sphere).
struct CostModel {
  CostRate composite_verlet, composite_gear6, sphere_verlet, sphere_gear6;
  /// implicit_damping: a step is two solves whose iteration count grows with gamma dt; its
  /// rates are the built-in ones, measured on the paper's overdamped material (docs/implicit.md).
  CostRate composite_implicit, sphere_implicit;
  /// velocity_verlet and gear3 take the Verlet rate, gear5 and gear6 the Gear 6 rate, gear4
  /// the mean of the two, implicit_damping its own.
  CostRate rate(GrainModel model, engine::Scheme scheme) const;
};
/// Rates of a quiet development machine (docs/engine.md's throughput tables, docs/scenes.md);
/// what estimate() uses until the caller has probed its own.
const CostModel& builtin_cost_model();
/// Times engine steps of packed beds of both grain models with velocity Verlet and Gear 6 at
/// two sizes (implicit_damping keeps the built-in rates): run it once, off any request path,
/// and pass it to estimate(). Nothing when `stop` was set while it ran.
std::optional<CostModel> probe_cost_model(const std::atomic<bool>* stop = nullptr);

struct Estimate {
  double dt = 0.0;                  ///< unit: T
  double dt_limit = 0.0;            ///< stability limit (unit: T)
  std::string dt_source;            ///< "explicit", "tolerance" or "default"
  double tolerance = 0.0;           ///< requested; 0 = none
  double predicted_error = 0.0;     ///< error model's relative collision error at dt
  std::uint64_t steps = 0;           ///< integration steps of the whole run
  double sim_time = 0.0;             ///< simulated time of the whole run (unit: T)
  std::size_t spheres = 0;           ///< mean spheres over the run's steps
  double wall_seconds = 0.0;         ///< on one thread
  std::size_t memory_bytes = 0;
  /// The cost model's rate for these grains and scheme behind wall_seconds: seconds per step =
  /// step_seconds + sphere_step_seconds * spheres.
  double step_seconds = 0.0;
  double sphere_step_seconds = 0.0;
  /// sphere_step_seconds before this run's own factors (implicit_damping's dt / limit, damping,
  /// size and threads): what estimate(params, cost_from) takes over, so that a sweep's later
  /// runs do not get those factors twice.
  double model_sphere_step_seconds = 0.0;
  /// The scene's predicted static overlap over the smallest radius (a heap's base); 0 when
  /// the scene predicts none. A run with it at /health/max_overlap or above is refused.
  double static_overlap = 0.0;
};

/// What building a run would cost, from its parameters alone (nothing is built), so that a
/// daemon can refuse a run it cannot afford before the placement or an allocation starts.
struct SetupCost {
  double wall_spheres = 0.0;
  std::string wall_pointer;    ///< the field that sets the number of wall spheres
  double grain_spheres = 0.0;  ///< grains times spheres per grain (5 composite, 1 sphere)
  double spheres = 0.0;        ///< wall and grain spheres
  double seconds = 0.0;        ///< wall time of the build and the estimate on one core (bound)
  double bytes = 0.0;          ///< memory of the built scene (bound)
};
/// Throws std::invalid_argument for an unknown scenario.
SetupCost setup_cost(const ScenarioParams& params);

struct BuildError {
  std::string pointer;   ///< offending parameter
  std::string message;
};
/// BuildError::message of a build stopped by its `cancel` flag (pointer "").
inline constexpr const char* kBuildCancelled = "cancelled while the scene was built";

/// Summary values of a run (name -> value), e.g. theta_mean_deg, phi_deg, dt, steps.
using Summary = std::vector<std::pair<std::string, double>>;

struct RunCore;
class SceneState;

class ScenarioRun {
 public:
  /// Builds the scene (placement, walls) and prepares the engine. Errors name a field.
  /// `cancel` (may be null), read by the placement loops while the build runs: when it turns
  /// true the build stops with BuildError{"", kBuildCancelled} (scene.hpp).
  static std::variant<ScenarioRun, BuildError> build(const ScenarioParams& params,
                                                     const std::atomic<bool>* cancel = nullptr);
  /// Restores a run from checkpoint() output (or a version-2 one), for the same params.
  static ScenarioRun restore(const ScenarioParams& params, std::span<const std::uint8_t> blob);

  /// Advances at most `max_steps` steps (stopping early at phase changes is allowed).
  engine::StepStatus advance(std::uint64_t max_steps);
  bool finished() const;
  Progress progress() const;
  std::vector<Sample> drain_samples();
  std::vector<DomainEvent> drain_events();
  /// Trajectory frames taken every /output/trajectory_interval since the last drain (none
  /// when the interval is 0); like samples, drain them before checkpoint().
  std::vector<Frame> drain_frames();
  /// Steps between trajectory frames (0 = none).
  std::uint64_t frame_every() const;
  Summary summary() const;
  std::vector<std::uint8_t> checkpoint() const;
  Frame frame() const;
  const engine::Simulation& simulation() const;
  const ScenarioParams& params() const;

  ScenarioRun(ScenarioRun&&) noexcept;
  ScenarioRun& operator=(ScenarioRun&&) noexcept;
  ~ScenarioRun();  // defined where RunCore and SceneState are complete

 private:
  ScenarioRun(std::unique_ptr<RunCore> core, std::unique_ptr<SceneState> scene);
  std::unique_ptr<RunCore> core_;
  std::unique_ptr<SceneState> scene_;
};

/// dt, steps, wall time and memory a run would need, from its parameters alone: nothing is
/// built and no engine step runs (at most milliseconds: O(grains + wall spheres); a dry run answers on the HTTP thread).
/// dt is prepare()'s rule along the grain sizes the seed draws (Scene::drawn_sizes: the
/// built run's dt once every grain is in, and dt_limit its limit then), or, for a scene that
/// does not list them, on one grain of size_min (size_mean when size_sd = 0), never above
/// the built run's (docs/scenes.md, "Cost estimate"). Steps and
/// sim_time follow the scene's own phases (drum: pouring, settling cap, rotation; heap: per
/// drop the settle rule's fall time, or max_wait when the heap does not come to rest);
/// wall_seconds applies the cost model's rate for the grain model over the spheres present
/// along the run.
std::variant<Estimate, BuildError> estimate(const ScenarioParams& params, const CostModel& cost);
/// estimate() of parameters that validate() accepted already (a parsed request): not again.
std::variant<Estimate, BuildError> estimate_validated(const ScenarioParams& params, const CostModel& cost);
/// The same with the rates of `cost_from` (an estimate of a scene with the same grains), or
/// the built-in cost model when null.
std::variant<Estimate, BuildError> estimate(const ScenarioParams& params, const Estimate* cost_from = nullptr);

}  // namespace granular::scenes
