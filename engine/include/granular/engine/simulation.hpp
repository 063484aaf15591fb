// Public API of the MD engine. Depends on the standard library only (Eigen may be
// used inside the implementation). Contract shared by scenes/, storage/, api/, service/.
//
// Units: the engine is unit-agnostic but consistent: length L, mass M, time T (the
// paper's "kg" and "s"). Every parameter below states its unit in those terms.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace granular::engine {

struct Vec2 {
  double x = 0.0;
  double y = 0.0;
};

/// Integration scheme, chosen by name (see scheme_from_name / scheme_name).
/// implicit_damping: the conservative forces (springs, gravity) step explicitly (velocity
/// Verlet: half kick, drift, half kick), every velocity-linear dissipative force (dashpots,
/// Haff-Werner's viscous branch with its Coulomb cap) is solved implicitly in each half kick
/// for its end velocity, so dt is bounded by the springs alone (docs/implicit.md).
enum class Scheme { velocity_verlet, gear3, gear4, gear5, gear6, implicit_damping };

/// First corrector coefficient of the 5- and 6-value Gear schemes:
/// position_only = Allen & Tildesley's values for forces depending on position only
/// (19/120, 3/20); velocity_dependent = the values recommended when forces depend on
/// velocity, as damped contacts do (19/90, 3/16). Ignored by the other schemes.
enum class Corrector { position_only, velocity_dependent };

enum class FrictionModel { none, haff_werner, cundall_strack };

/// Normal contact and tangential friction coefficients (one law for grain-grain,
/// intra-grain sphere-sphere and grain-wall contacts).
struct ContactLaw {
  /// Normal law by keyword (normal_laws(), laws/registry.hpp). "linear" reads Y and gamma.
  std::string normal_law = "linear";
  /// Own parameters of the normal law by name (LawInfo::parameters; unit as declared there);
  /// a parameter left out takes its default. Unknown names or values out of bounds are refused.
  std::map<std::string, double, std::less<>> normal_params;
  double Y = 1e4;           ///< normal stiffness Y (unit: M/T^2)
  double gamma = 1.5e4;     ///< normal damping rate gamma, force gamma*m_eff*v_n (unit: 1/T)
  /// Clip a net attractive normal force to zero. Default off: the analytic restitution
  /// e = exp(-gamma t_c/2) of physics.md holds without clipping.
  bool clip_attractive = false;
  double gamma_s = 3e4;     ///< tangential damping rate gamma_s (unit: 1/T)
  double mu = 0.5;          ///< Coulomb coefficient mu (dimensionless)
  double k_t = 2.0 / 7.0 * 1e4;  ///< Cundall-Strack tangential stiffness (unit: M/T^2)
};

/// Intra-grain damped springs of composite grains.
struct SpringLaw {
  double alpha = 1e4;       ///< spring constant alpha (unit: M/T^2)
  /// spring damping rate gamma_sp (unit: 1/T). Force gamma_sp*m_eff*v_n with the pair's
  /// m_eff: the paper's gamma_sp*(m_i/2) is not symmetric for unequal corner/centre
  /// masses; m_eff equals m/2 on the equal-mass edge springs and keeps Newton's third law.
  double gamma_sp = 3e4;
};

/// The effects a scene asks for. Anything off is neither computed nor stored.
struct Effects {
  bool gravity = true;
  bool springs = false;       ///< intra-grain springs (composite grains)
  FrictionModel friction = FrictionModel::none;
  bool rotation = false;      ///< angular degrees of freedom (needed by friction on spheres)
  bool moving_walls = false;  ///< walls with prescribed rotation
};

struct IntegratorConfig {
  Scheme scheme = Scheme::gear6;
  Corrector corrector = Corrector::velocity_dependent;
  double dt = 0.0;      ///< time step (unit: T); 0 = derived from the stability limit
  double safety = 0.0;  ///< fraction of the stability limit used for auto dt; 0 = scheme default
  /// Target relative error of a binary collision's restitution and contact time (error_model.hpp).
  /// When > 0 and dt == 0, dt is the largest the measured error model allows for it, capped at
  /// the default dt. 0 = not used.
  double tolerance = 0.0;
  /// implicit_damping: a solve also ends once its residual, read as a force on each sphere, is
  /// below this fraction of the sphere's weight m|g| (a norm over all spheres): a coherent error
  /// of that size tilts gravity by at most this many radians. 0 (or no gravity): only the
  /// relative criterion (1e-6 of the solve's first residual), as before checkpoint version 5.
  double solver_tolerance = 1e-3;
};

struct HealthLimits {
  double max_overlap_fraction = 0.5;  ///< overlap / smaller radius above which a run fails
  /// Relative energy growth without a source (in units of the energy moved) that fails a run.
  double max_energy_gain = 0.05;
};

struct SimulationConfig {
  ContactLaw contact;
  SpringLaw spring;
  Vec2 gravity{0.0, -9.81};  ///< gravitational acceleration (unit: L/T^2)
  /// Time t_r over which gravity grows linearly from 0 at t = 0 to `gravity` (unit: T):
  /// g(t) = gravity min(1, t / t_r), so a soft bed packed at zero stress compresses
  /// quasi-statically instead of falling into its own compression. 0 = full g from the start.
  double gravity_ramp = 0.0;
  Effects effects;
  IntegratorConfig integrator;
  HealthLimits health;
  int threads = 1;
  /// Every this many steps (at steps that are multiples of it) the grains are renumbered
  /// along rows of cells, so that neighbours in space are neighbours in memory: as grains
  /// mix (a drum after some revolutions) the partners of a sphere otherwise scatter through
  /// memory, and on 1e5-1e6 spheres a step costs ~2-10x more (docs/engine.md). Sphere
  /// indices and the order of grains() change then; grain ids do not. 0 = never.
  std::uint64_t reorder_interval = 0;
};

/// Prescribed motion of a set of wall spheres: rigid rotation about `centre`.
struct WallMotion {
  Vec2 centre;
  double omega = 0.0;  ///< angular velocity (unit: 1/T), positive = counter-clockwise
};

struct EnergyLedger {   ///< all in M L^2/T^2
  double kinetic = 0.0;
  double rotational = 0.0;
  double elastic_contact = 0.0;
  double elastic_spring = 0.0;
  double gravitational = 0.0;  ///< relative to y = 0
  double dissipated = 0.0;     ///< cumulative, >= 0
  double wall_work = 0.0;      ///< cumulative work done by moving walls on the grains
  double inserted = 0.0;       ///< cumulative mechanical energy of grains added after start
  double removed = 0.0;        ///< cumulative mechanical energy of grains removed
  /// Cumulative energy the growth of g adds to the potential -m g(t).x (gravity_ramp):
  /// -sum_i m_i x_i . dg, zero without a ramp.
  double gravity_work = 0.0;
  /// The normal law linear_literal_damping's dashpot, booked apart (zero under every other law;
  /// its net, literal_dissipated - literal_injected, is inside `dissipated`): the energy it took
  /// while contacts loaded, and the energy it gave while they unloaded (>= 0 both).
  double literal_dissipated = 0.0;
  double literal_injected = 0.0;
  /// (E_now + dissipated + removed) - (E_start + wall_work + inserted + gravity_work)
  double residual = 0.0;
  /// Scale for relative residuals: the larger of |E| moved through the books.
  double moved = 0.0;
};

struct StabilityInfo {
  double omega_max = 0.0;     ///< largest sqrt(k/m) of any contact or spring (unit: 1/T)
  double gamma_max = 0.0;     ///< largest damping rate (unit: 1/T)
  double dt_limit = 0.0;      ///< measured stability limit of the scheme for these rates (unit: T)
  double dt_default = 0.0;    ///< dt_limit * safety
  double safety = 0.0;
};

struct GrainInfo {
  /// Spheres of a composite grain (a round grain has one): the most any grain has. The
  /// implicit solve's grain blocks and the per-grain force arrays are sized by it.
  static constexpr std::uint32_t kMaxSpheres = 5;
  std::int64_t id = 0;         ///< stable id, never reused in a run
  bool composite = false;
  std::uint32_t first_sphere = 0;  ///< spheres of a grain are contiguous
  std::uint32_t sphere_count = 0;
};

/// Work of the implicit_damping scheme's solver (conjugate gradients on the damping system,
/// an outer fixed point on Haff-Werner's capped contacts), since the object was made or
/// loaded (diagnostic; not checkpointed). All zero for the other schemes.
struct SolverStats {
  std::uint64_t steps = 0;
  std::uint64_t cg_iterations = 0;   ///< total over all steps and outer iterations
  std::uint64_t cg_max_per_step = 0; ///< largest count of one step (both half kicks)
  std::uint64_t outer_max_per_step = 0;  ///< largest count of solves of one half kick (1 without friction)
  std::uint64_t unconverged_solves = 0;  ///< solves that stopped at the iteration bound
  double residual_max = 0.0;  ///< largest final relative residual sqrt(r.D^-1 r / r0.D^-1 r0) of a half kick's last solve
};

/// Outcome of advance(): ok, or the reason the run ended.
struct StepStatus {
  bool ok = true;
  std::string reason;  ///< set when !ok: names the check that failed and the values
};

class SimulationImpl;

class Simulation {
 public:
  explicit Simulation(const SimulationConfig& config);
  ~Simulation();
  Simulation(Simulation&&) noexcept;
  Simulation& operator=(Simulation&&) noexcept;
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  // ---- building (may also be called between advance() calls: insertion) ----
  /// Round grain of radius R (unit: L), density rho (unit: M/L^2, mass rho*pi*R^2).
  std::int64_t add_sphere_grain(Vec2 centre, Vec2 velocity, double R, double rho);
  /// Composite grain: corners of a square of side L at `angle` (rad), corner radius r,
  /// central radius L/sqrt(2) - r, eight springs. rho is per-sphere density.
  std::int64_t add_composite_grain(Vec2 centre, Vec2 velocity, double L, double r,
                                   double angle, double rho);
  int add_wall_motion(const WallMotion& motion);
  void set_wall_omega(int motion, double omega);
  /// Wall sphere with prescribed motion `motion` (-1 = fixed). Infinite mass in contacts.
  std::size_t add_wall_sphere(Vec2 position, double radius, int motion = -1);
  void remove_grain(std::int64_t grain_id);

  // ---- time step ----
  StabilityInfo stability() const;
  /// Validates the configured dt against the limit. Returns an error message naming the
  /// limit when an explicit dt is above it. Must be called before advance() (advance()
  /// calls it when it was not). After adding grains an explicit dt is re-validated and an
  /// automatic dt re-derived only if the new bodies lowered the limit below it.
  std::optional<std::string> prepare();
  /// Continues the present state under another integrator (scheme, dt rule), e.g. one state
  /// forked into several schemes to compare them from the same positions and velocities
  /// (`bench accuracy --implicit --forks`). Positions, velocities, spins, walls, friction
  /// history and the energy books carry on; the stored derivatives (Gear's, Verlet's a) start
  /// again from the forces at this state, as at the first prepare(), and dt is re-derived (or
  /// re-validated). Throws std::invalid_argument where the scheme does not support the run's
  /// effects (as the constructor does) or the explicit dt exceeds its limit.
  void set_integrator(const IntegratorConfig& integrator);
  double dt() const;
  /// How dt was chosen: "explicit" (integrator.dt), "tolerance" (integrator.tolerance) or
  /// "default" (safety x the stability limit).
  std::string_view dt_source() const;
  /// Relative error of restitution / contact time that the measured error model
  /// (error_model.hpp) predicts at the current dt for this run's rates (dimensionless).
  double predicted_error() const;

  // ---- running ----
  /// Advances up to `steps` steps; stops early and returns !ok on a health failure.
  StepStatus advance(std::uint64_t steps);
  double time() const;
  std::uint64_t step_count() const;

  // ---- state (structure of arrays, index = sphere) ----
  // Sphere indices shift when grains are removed (later spheres move down, order kept),
  // and change at the reorder steps of SimulationConfig::reorder_interval;
  // use grains()/grain_of() rather than caching indices across remove_grain().
  std::size_t sphere_count() const;
  std::span<const double> x() const;
  std::span<const double> y() const;
  std::span<const double> vx() const;
  std::span<const double> vy() const;
  std::span<const double> radius() const;
  std::span<const double> mass() const;
  /// Angle (rad) and spin (1/T, counter-clockwise > 0) per sphere; empty without rotation.
  std::span<const double> angle() const;
  std::span<const double> omega() const;
  std::span<const std::int64_t> grain_of() const;  ///< -1 for wall spheres
  std::span<const GrainInfo> grains() const;
  std::size_t wall_sphere_count() const;
  std::span<const double> wall_x() const;
  std::span<const double> wall_y() const;
  std::span<const double> wall_radius() const;

  // ---- diagnostics ----
  /// O(N). Not thread-safe against advance() on the same object (it may rebuild the
  /// neighbour list); call it from the thread that advances.
  EnergyLedger energy() const;
  std::size_t contact_count() const;     ///< contacts between different grains or walls
  /// Max overlap / smaller radius over the last step's contacts between different bodies
  /// (grain-grain, grain-wall); the health limit applies to it.
  double max_overlap_fraction() const;
  double mean_overlap_fraction() const;  ///< mean of the same over those contacts
  /// Max corner-centre overlap / corner radius inside composite grains (a shape strain the
  /// springs hold; not health-checked), last step.
  double max_intra_grain_overlap_fraction() const;
  /// Names (force_law_registry() keywords) of the force laws and effects this run computes.
  std::vector<std::string> active_effects() const;
  const SimulationConfig& config() const;
  /// Thread count of the force loop. Results do not depend on it (canonical sums).
  void set_threads(int threads);
  std::size_t neighbor_rebuilds() const;  ///< Verlet-list rebuilds so far (diagnostic)
  std::size_t reorders() const;           ///< renumberings by reorder_interval in this object (diagnostic; not checkpointed)
  std::size_t neighbor_pairs() const;     ///< pairs in the current Verlet list (diagnostic)
  SolverStats solver_stats() const;       ///< implicit_damping's solver work (diagnostic)

  /// Opaque bytes stored in the checkpoint with the state (e.g. a scene's RNG state; the
  /// engine itself draws no random numbers).
  void set_user_data(std::span<const std::uint8_t> data);
  std::span<const std::uint8_t> user_data() const;

  // ---- checkpoint: versioned, full state (Gear derivatives, friction history, counters) ----
  std::vector<std::uint8_t> save() const;
  /// Throws std::runtime_error on a wrong magic or unknown version.
  static Simulation load(std::span<const std::uint8_t> blob);

 private:
  SimulationImpl* impl_;
};

// ---- registries (names are the JSON keywords of the API) ----
std::optional<Scheme> scheme_from_name(std::string_view name);
std::string_view scheme_name(Scheme scheme);
std::optional<FrictionModel> friction_from_name(std::string_view name);
std::string_view friction_name(FrictionModel model);
/// Force laws the engine knows, by name, with a one-line description.
struct ForceLawInfo {
  std::string_view name;
  std::string_view description;
};
std::span<const ForceLawInfo> force_law_registry();

/// Measured stability limits of each scheme (see docs/stability.md).
struct SchemeLimits {
  double omega_dt = 0.0;  ///< limit on omega0*dt for an undamped oscillator
  double gamma_dt = 0.0;  ///< limit on gamma*dt for a pure damper
  double default_safety = 0.0;
};
SchemeLimits scheme_limits(Scheme scheme, Corrector corrector);

/// Version of the checkpoint layout the engine writes (checkpoint.cpp lists what each added).
inline constexpr std::uint32_t kCheckpointVersion = 8;
/// Engine version string stored with every run; names kCheckpointVersion as "blob vN".
std::string_view engine_version();

/// Shape value S = 1 - R_min/R_max of a composite grain as a function of x = L/r
/// (physics.md): R_max = L/sqrt(2) + r; R_min = L/2 + r for x <= 2/(1/sqrt(2) - 1/2),
/// else the central radius r_m = L/sqrt(2) - r. Dimensionless.
double shape_value(double L_over_r);

}  // namespace granular::engine
