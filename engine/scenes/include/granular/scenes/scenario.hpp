// Scenes: plain parameter structs (one to one with the JSON run request), their
// parameter table (default, unit, bounds, description), presets, and ScenarioRun,
// which builds a Simulation and drives it while sampling the paper's observables.
// Kept out of the engine core; no JSON, HTTP or SQLite here.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "granular/engine/simulation.hpp"

namespace granular::scenes {

enum class Scenario { drum, heap };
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
};

struct DrumSpec {
  double diameter = 260.0;        ///< inner diameter D (unit: L)
  double omega = 0.002;           ///< angular velocity, clockwise (unit: 1/T)
  double wall_size_sd = 0.3;      ///< relative sd of wall sphere radii (mean = grains.size_mean, as the paper says)
  double settle_max_time = 20.0;  ///< settling phase cap (unit: T)
  double settle_ke_per_grain = 1e-4;  ///< settled when kinetic energy per grain below (unit: M L^2/T^2)
};

struct HeapSpec {
  double platform_length = 820.0; ///< P (unit: L); 0 = unbounded plane
  double v_max = 0.05;            ///< next grain drops when max grain speed below (unit: L/T)
  double drop_height = 10.0;      ///< drop height above the heap top (unit: L)
  double max_wait = 10.0;         ///< drop anyway after this long (unit: T)
  double wall_size_sd = 0.3;      ///< relative sd of the plane's sphere radii (mean = grain size mean)
  /// Losses further apart than this many grain-fall times sqrt(w/g) (w = L, or 2R, of the
  /// mean grain) belong to different avalanches.
  double avalanche_quiet = 3.0;
};

struct DurationSpec {
  double sim_time = 0.0;          ///< simulated time after settling (unit: T); 0 = use revolutions
  double revolutions = 0.0;       ///< drum revolutions after settling
};

struct IntegratorSpec {
  engine::Scheme scheme = engine::Scheme::gear6;
  engine::Corrector corrector = engine::Corrector::velocity_dependent;
  double dt = 0.0;                ///< explicit dt (unit: T); 0 = automatic
  double tolerance = 0.0;         ///< target relative collision error (dt chosen by the error model); 0 = not used
  double safety = 0.0;            ///< fraction of the stability limit; 0 = scheme default
};

struct SamplingSpec {
  double interval = 0.1;          ///< observable sampling interval (unit: T)
};

struct HealthSpec {
  /// Largest overlap / smaller radius before the run fails (the engine's check). The
  /// presets raise it to 0.8: with rho = 1, g = 9.81 and Y = 1e4 a corner sphere under a
  /// deep bed creeps to 0.5 (docs/scenes.md).
  double max_overlap = 0.5;
};

struct ScenarioParams {
  Scenario scenario = Scenario::drum;
  std::uint64_t seed = 1;
  std::string preset = "paper";
  int threads = 1;
  GrainSpec grains;
  MaterialSpec material;
  DrumSpec drum;
  HeapSpec heap;
  DurationSpec duration;
  IntegratorSpec integrator;
  SamplingSpec sampling;
  HealthSpec health;
};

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

/// Parameters that apply to `scenario` (common ones plus drum/ or heap/).
const std::vector<ParamInfo>& parameter_table(Scenario scenario);
ParamValue get_param(const ScenarioParams& params, const ParamInfo& info);
/// Sets a value of the right type (no bound check; see validate()).
void set_param(ScenarioParams& params, const ParamInfo& info, const ParamValue& value);

struct FieldError {
  std::string pointer;  ///< JSON pointer of the offending field
  std::string message;  ///< what is wrong and what would be accepted
};
/// Bounds, cross-field rules (size distribution above zero, ...). Empty = valid.
std::vector<FieldError> validate(const ScenarioParams& params);

std::optional<Scenario> scenario_from_name(std::string_view name);
std::string_view scenario_name(Scenario scenario);
std::vector<std::string> preset_names();
/// Defaults overridden by the named preset; nullopt for an unknown name.
std::optional<ScenarioParams> preset(Scenario scenario, std::string_view name);
std::string preset_description(std::string_view name);
/// Sets grains.model and the paper's size distribution for it (composite: L ~ N(3,1) on
/// [1,5]; sphere: R ~ N(1,1) on [0.5,2] with haff_werner friction).
void use_model(ScenarioParams& params, GrainModel model);

// ---- observables ----
struct ObservableInfo {
  std::string name;   ///< e.g. "theta", "v_bar", "kinetic_energy", "contacts", "heap_mass"
  std::string unit;
  std::string description;
};
const std::vector<ObservableInfo>& observables(Scenario scenario);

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
  std::string phase;        ///< "settling", "rotating", "dropping", "done"
  std::uint64_t step = 0;
  double sim_time = 0.0;
  double sim_time_end = 0.0;  ///< estimate of the final simulated time
  double fraction = 0.0;      ///< 0..1
};

/// A frame for snapshots (SVG, extended XYZ).
struct Frame {
  double t = 0.0;
  std::vector<double> x, y, vx, vy, radius;
  std::vector<std::int64_t> grain;   ///< -1 for walls
};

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
  /// Measured cost model behind wall_seconds: seconds per step = step_seconds +
  /// sphere_step_seconds * spheres (probed on the built scene and on a packed one).
  double step_seconds = 0.0;
  double sphere_step_seconds = 0.0;
};

struct BuildError {
  std::string pointer;   ///< offending parameter
  std::string message;
};

/// Summary values of a run (name -> value), e.g. theta_mean_deg, phi_deg, dt, steps.
using Summary = std::vector<std::pair<std::string, double>>;

class ScenarioRun {
 public:
  /// Builds the scene (placement, walls) and prepares the engine. Errors name a field.
  static std::variant<ScenarioRun, BuildError> build(const ScenarioParams& params);
  /// Restores a run from checkpoint() output, for the same params.
  static ScenarioRun restore(const ScenarioParams& params, std::span<const std::uint8_t> blob);

  /// Advances at most `max_steps` steps (stopping early at phase changes is allowed).
  engine::StepStatus advance(std::uint64_t max_steps);
  bool finished() const;
  Progress progress() const;
  std::vector<Sample> drain_samples();
  std::vector<DomainEvent> drain_events();
  Summary summary() const;
  std::vector<std::uint8_t> checkpoint() const;
  Frame frame() const;
  const engine::Simulation& simulation() const;
  const ScenarioParams& params() const;

  ScenarioRun(ScenarioRun&&) noexcept;
  ScenarioRun& operator=(ScenarioRun&&) noexcept;
  ~ScenarioRun();  // defined where State is complete

 private:
  struct State;
  explicit ScenarioRun(std::unique_ptr<State> state);
  // Pours or piles the whole final packing into a throw-away run to probe the throughput.
  friend std::variant<Estimate, BuildError> estimate(const ScenarioParams& params, const Estimate* cost_from);
  std::unique_ptr<State> state_;
};

/// dt, steps, wall time and memory a run would need, without running it. Steps and
/// sim_time follow the scene's own phases (drum: pouring, settling cap, rotation; heap:
/// per drop the settle rule's fall time, or max_wait when the heap does not come to rest,
/// see docs/scenes.md); wall_seconds adds the measured per-step and per-sphere cost over
/// the number of spheres present along the run. Costs a short probe (< ~1 s on the paper's
/// sizes) unless `cost_from` gives the cost model of a scene with the same grains.
std::variant<Estimate, BuildError> estimate(const ScenarioParams& params, const Estimate* cost_from = nullptr);

}  // namespace granular::scenes
