// Parameter table, validation, presets and observable lists of the drum and heap scenes.
// One table entry per field of ScenarioParams: the table drives validate(), the API's
// JSON mapping (get_param/set_param by JSON pointer) and GET /scenarios.
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "granular/scenes/analysis.hpp"
#include "granular/scenes/scenario.hpp"

namespace granular::scenes {
namespace {

using engine::Corrector;
using engine::FrictionModel;
using engine::Scheme;

enum Applies : unsigned { kDrum = 1u, kHeap = 2u, kBoth = 3u };

struct Entry {
  ParamInfo info;
  unsigned applies = kBoth;
  std::function<ParamValue(const ScenarioParams&)> get;
  std::function<void(ScenarioParams&, const ParamValue&)> set;
};

double as_number(const ParamValue& v) {
  if (const auto* d = std::get_if<double>(&v)) return *d;
  if (const auto* i = std::get_if<std::int64_t>(&v)) return static_cast<double>(*i);
  throw std::invalid_argument("expected a number");
}
std::int64_t as_integer(const ParamValue& v) {
  if (const auto* i = std::get_if<std::int64_t>(&v)) return *i;
  if (const auto* d = std::get_if<double>(&v)) {
    if (std::floor(*d) == *d && std::fabs(*d) < 9.2e18) return static_cast<std::int64_t>(*d);
  }
  throw std::invalid_argument("expected an integer");
}
bool as_bool(const ParamValue& v) {
  if (const auto* b = std::get_if<bool>(&v)) return *b;
  throw std::invalid_argument("expected true or false");
}
const std::string& as_text(const ParamValue& v) {
  if (const auto* s = std::get_if<std::string>(&v)) return *s;
  throw std::invalid_argument("expected a string");
}

// Builders for the common field kinds; `field` projects the params onto the double.
template <class F>
Entry num(std::string pointer, std::string unit, double lo, double hi, std::string description,
          unsigned applies, F field) {
  Entry e;
  e.info = ParamInfo{std::move(pointer), ParamType::number, std::move(unit), std::move(description), lo, hi, {}};
  e.applies = applies;
  e.get = [field](const ScenarioParams& p) { return ParamValue{field(const_cast<ScenarioParams&>(p))}; };
  e.set = [field](ScenarioParams& p, const ParamValue& v) { field(p) = as_number(v); };
  return e;
}
template <class F>
Entry boolean(std::string pointer, std::string description, unsigned applies, F field) {
  Entry e;
  e.info = ParamInfo{std::move(pointer), ParamType::boolean, "", std::move(description), 0, 1, {}};
  e.applies = applies;
  e.get = [field](const ScenarioParams& p) { return ParamValue{field(const_cast<ScenarioParams&>(p))}; };
  e.set = [field](ScenarioParams& p, const ParamValue& v) { field(p) = as_bool(v); };
  return e;
}

std::string_view model_name(GrainModel m) { return m == GrainModel::composite ? "composite" : "sphere"; }
std::string_view corrector_name(Corrector c) {
  return c == Corrector::position_only ? "position_only" : "velocity_dependent";
}

constexpr double kMaxSeed = 9007199254740991.0;  // 2^53 - 1: exact in a JSON number

std::vector<Entry> make_entries() {
  std::vector<Entry> t;
  // ---- common ----
  {
    Entry e;
    e.info = ParamInfo{"/seed", ParamType::integer, "",
                       "random seed: sizes, placement, wall radii, drop positions (same seed, same run)",
                       0, kMaxSeed, {}};
    e.get = [](const ScenarioParams& p) { return ParamValue{static_cast<std::int64_t>(p.seed)}; };
    e.set = [](ScenarioParams& p, const ParamValue& v) {
      const auto i = as_integer(v);
      if (i < 0) throw std::invalid_argument("seed must be >= 0");
      p.seed = static_cast<std::uint64_t>(i);
    };
    t.push_back(std::move(e));
  }
  {
    Entry e;
    e.info = ParamInfo{"/threads", ParamType::integer, "", "engine worker threads", 1, 64, {}};
    e.get = [](const ScenarioParams& p) { return ParamValue{static_cast<std::int64_t>(p.threads)}; };
    e.set = [](ScenarioParams& p, const ParamValue& v) { p.threads = static_cast<int>(as_integer(v)); };
    t.push_back(std::move(e));
  }
  {
    Entry e;
    e.info = ParamInfo{"/preset", ParamType::choice, "",
                       "preset the other values were taken from (informational once set)", 0, 0,
                       preset_names()};
    e.get = [](const ScenarioParams& p) { return ParamValue{p.preset}; };
    e.set = [](ScenarioParams& p, const ParamValue& v) { p.preset = as_text(v); };
    t.push_back(std::move(e));
  }
  // ---- grains ----
  {
    Entry e;
    e.info = ParamInfo{"/grains/model", ParamType::choice, "",
                       "composite: four corner spheres and one central sphere joined by eight damped "
                       "springs; sphere: one disk (with rotation when friction is on)",
                       0, 0, {"composite", "sphere"}};
    e.get = [](const ScenarioParams& p) { return ParamValue{std::string(model_name(p.grains.model))}; };
    e.set = [](ScenarioParams& p, const ParamValue& v) {
      const auto& s = as_text(v);
      if (s == "composite") p.grains.model = GrainModel::composite;
      else if (s == "sphere") p.grains.model = GrainModel::sphere;
      else throw std::invalid_argument("expected composite or sphere");
    };
    t.push_back(std::move(e));
  }
  {
    Entry e;
    e.info = ParamInfo{"/grains/count", ParamType::integer, "",
                       "number of grains (drum: placed at once; heap: dropped one at a time)", 1, 200000, {}};
    e.get = [](const ScenarioParams& p) { return ParamValue{static_cast<std::int64_t>(p.grains.count)}; };
    e.set = [](ScenarioParams& p, const ParamValue& v) { p.grains.count = static_cast<int>(as_integer(v)); };
    t.push_back(std::move(e));
  }
  t.push_back(num("/grains/size_mean", "L", 1e-3, 1e3,
                  "mean grain size: the square side L of a composite grain, the radius R of a sphere",
                  kBoth, [](ScenarioParams& p) -> double& { return p.grains.size_mean; }));
  t.push_back(num("/grains/size_sd", "L", 0.0, 1e3,
                  "standard deviation of the (untruncated) normal size distribution", kBoth,
                  [](ScenarioParams& p) -> double& { return p.grains.size_sd; }));
  t.push_back(num("/grains/size_min", "L", 1e-3, 1e3,
                  "lower truncation of the size distribution (redraw below), > 0", kBoth,
                  [](ScenarioParams& p) -> double& { return p.grains.size_min; }));
  t.push_back(num("/grains/size_max", "L", 1e-3, 1e3,
                  "upper truncation of the size distribution (redraw above)", kBoth,
                  [](ScenarioParams& p) -> double& { return p.grains.size_max; }));
  t.push_back(num("/grains/L_over_r", "", 2.0, 1000.0,
                  "composite grains: ratio L/r of the square side to the corner radius (paper: 4); "
                  "must exceed 2 so corner spheres do not overlap and r_m = L/sqrt(2) - r > 0",
                  kBoth, [](ScenarioParams& p) -> double& { return p.grains.L_over_r; }));
  t.push_back(num("/grains/shape", "", 0.0, kShapeMax,
                  "composite grains: shape value S = 1 - R_min/R_max; 0 = derive S from L_over_r, "
                  "else L_over_r is derived from S on the branch chosen by shape_branch_above",
                  kBoth, [](ScenarioParams& p) -> double& { return p.grains.shape; }));
  t.push_back(boolean("/grains/shape_branch_above",
                      "for a given shape value S take the branch L/r >= 9.657 (else L/r <= 9.657)", kBoth,
                      [](ScenarioParams& p) -> bool& { return p.grains.shape_branch_above; }));
  t.push_back(boolean("/grains/fixed_mass",
                      "composite grains: scale the density per grain so its mass equals that of the "
                      "reference shape L/r = 4 of the same L", kBoth,
                      [](ScenarioParams& p) -> bool& { return p.grains.fixed_mass; }));
  t.push_back(num("/grains/density", "M/L^2", 1e-6, 1e6,
                  "2D density rho of every grain sphere (mass rho*pi*r^2); the paper gives none", kBoth,
                  [](ScenarioParams& p) -> double& { return p.grains.density; }));
  {
    Entry e;
    e.info = ParamInfo{"/grains/friction", ParamType::choice, "",
                       "tangential friction between spheres (sphere model only): haff_werner is the "
                       "paper's law, cundall_strack adds a tangential spring with history",
                       0, 0, {"none", "haff_werner", "cundall_strack"}};
    e.get = [](const ScenarioParams& p) { return ParamValue{std::string(engine::friction_name(p.grains.friction))}; };
    e.set = [](ScenarioParams& p, const ParamValue& v) {
      const auto f = engine::friction_from_name(as_text(v));
      if (!f) throw std::invalid_argument("expected none, haff_werner or cundall_strack");
      p.grains.friction = *f;
    };
    t.push_back(std::move(e));
  }
  // ---- material ----
  t.push_back(num("/material/Y", "M/T^2", 1e-6, 1e12, "normal contact stiffness Y", kBoth,
                  [](ScenarioParams& p) -> double& { return p.material.Y; }));
  t.push_back(num("/material/gamma", "1/T", 0.0, 1e9,
                  "normal damping rate gamma (force gamma*m_eff*v_n)", kBoth,
                  [](ScenarioParams& p) -> double& { return p.material.gamma; }));
  t.push_back(num("/material/alpha", "M/T^2", 1e-6, 1e12, "intra-grain spring constant alpha", kBoth,
                  [](ScenarioParams& p) -> double& { return p.material.alpha; }));
  t.push_back(num("/material/gamma_sp", "1/T", 0.0, 1e9,
                  "intra-grain spring damping rate gamma_sp (force gamma_sp*(m_i/2)*v_n)", kBoth,
                  [](ScenarioParams& p) -> double& { return p.material.gamma_sp; }));
  t.push_back(num("/material/gamma_s", "1/T", 0.0, 1e9,
                  "tangential (shear) damping rate gamma_s of the friction law", kBoth,
                  [](ScenarioParams& p) -> double& { return p.material.gamma_s; }));
  t.push_back(num("/material/mu", "", 0.0, 10.0, "Coulomb coefficient mu", kBoth,
                  [](ScenarioParams& p) -> double& { return p.material.mu; }));
  t.push_back(num("/material/k_t", "M/T^2", 0.0, 1e12,
                  "Cundall-Strack tangential spring stiffness (cundall_strack only)", kBoth,
                  [](ScenarioParams& p) -> double& { return p.material.k_t; }));
  t.push_back(num("/material/g", "L/T^2", 0.0, 1e6, "gravitational acceleration, along -y", kBoth,
                  [](ScenarioParams& p) -> double& { return p.material.g; }));
  t.push_back(boolean("/material/clip_attractive",
                      "clip a net attractive normal contact force to zero", kBoth,
                      [](ScenarioParams& p) -> bool& { return p.material.clip_attractive; }));
  // ---- drum ----
  t.push_back(num("/drum/diameter", "L", 1.0, 1e5,
                  "inner diameter D of the drum (the innermost points of the wall spheres)", kDrum,
                  [](ScenarioParams& p) -> double& { return p.drum.diameter; }));
  t.push_back(num("/drum/omega", "1/T", 0.0, 100.0,
                  "angular velocity Omega of the clockwise rotation (magnitude)", kDrum,
                  [](ScenarioParams& p) -> double& { return p.drum.omega; }));
  t.push_back(num("/drum/wall_size_sd", "", 0.0, 0.45,
                  "relative standard deviation of the wall sphere radii (their mean is the mean grain "
                  "size, truncated at +-2 sd)", kDrum,
                  [](ScenarioParams& p) -> double& { return p.drum.wall_size_sd; }));
  t.push_back(num("/drum/settle_max_time", "T", 0.0, 1e6,
                  "grains are poured row by row (the drum at rest); settling ends at the latest this long after the last row", kDrum,
                  [](ScenarioParams& p) -> double& { return p.drum.settle_max_time; }));
  t.push_back(num("/drum/settle_ke_per_grain", "M L^2/T^2", 0.0, 1e6,
                  "settling ends early once the kinetic energy per grain is below this (and the last "
                  "row has had its fall time); 0 = always settle for settle_max_time", kDrum,
                  [](ScenarioParams& p) -> double& { return p.drum.settle_ke_per_grain; }));
  // ---- heap ----
  t.push_back(num("/heap/platform_length", "L", 0.0, 1e6,
                  "length P of the rough platform; grains leaving it are removed and counted; "
                  "0 = unbounded plane", kHeap,
                  [](ScenarioParams& p) -> double& { return p.heap.platform_length; }));
  t.push_back(num("/heap/v_max", "L/T", 1e-9, 1e3,
                  "the next grain drops when the maximum grain speed is below v_max", kHeap,
                  [](ScenarioParams& p) -> double& { return p.heap.v_max; }));
  t.push_back(num("/heap/drop_height", "L", 0.0, 1e5,
                  "gap between the heap top and the lowest point of a dropped grain", kHeap,
                  [](ScenarioParams& p) -> double& { return p.heap.drop_height; }));
  t.push_back(num("/heap/max_wait", "T", 1e-6, 1e6,
                  "drop the next grain anyway after this long since the last drop", kHeap,
                  [](ScenarioParams& p) -> double& { return p.heap.max_wait; }));
  t.push_back(num("/heap/wall_size_sd", "", 0.0, 0.45,
                  "relative standard deviation of the radii of the plane's fixed spheres (their mean is "
                  "the mean grain size, truncated at +-2 sd)", kHeap,
                  [](ScenarioParams& p) -> double& { return p.heap.wall_size_sd; }));
  t.push_back(num("/heap/avalanche_quiet", "", 0.0, 1e6,
                  "quiet interval that ends an avalanche, in grain-fall times sqrt(w/g) (w = L, or 2R, "
                  "of the mean grain): grain losses further apart than this are separate avalanches", kHeap,
                  [](ScenarioParams& p) -> double& { return p.heap.avalanche_quiet; }));
  // ---- duration ----
  t.push_back(num("/duration/sim_time", "T", 0.0, 1e9,
                  "drum: rotation time after settling; heap: cap on the simulated time (0 = until "
                  "every grain is dropped and at rest)", kBoth,
                  [](ScenarioParams& p) -> double& { return p.duration.sim_time; }));
  t.push_back(num("/duration/revolutions", "", 0.0, 1e6,
                  "drum: rotation in revolutions after settling (used when sim_time is 0)", kDrum,
                  [](ScenarioParams& p) -> double& { return p.duration.revolutions; }));
  // ---- integrator ----
  {
    Entry e;
    e.info = ParamInfo{"/integrator/scheme", ParamType::choice, "",
                       "time integration scheme (the paper: gear6, a six-value Gear predictor-corrector)",
                       0, 0, {"velocity_verlet", "gear3", "gear4", "gear5", "gear6"}};
    e.get = [](const ScenarioParams& p) { return ParamValue{std::string(engine::scheme_name(p.integrator.scheme))}; };
    e.set = [](ScenarioParams& p, const ParamValue& v) {
      const auto s = engine::scheme_from_name(as_text(v));
      if (!s) throw std::invalid_argument("expected velocity_verlet, gear3, gear4, gear5 or gear6");
      p.integrator.scheme = *s;
    };
    t.push_back(std::move(e));
  }
  {
    Entry e;
    e.info = ParamInfo{"/integrator/corrector", ParamType::choice, "",
                       "first Gear corrector coefficient: Allen & Tildesley's for position-only forces, "
                       "or the one recommended for velocity-dependent forces (gear5/gear6 only)",
                       0, 0, {"position_only", "velocity_dependent"}};
    e.get = [](const ScenarioParams& p) { return ParamValue{std::string(corrector_name(p.integrator.corrector))}; };
    e.set = [](ScenarioParams& p, const ParamValue& v) {
      const auto& s = as_text(v);
      if (s == "position_only") p.integrator.corrector = Corrector::position_only;
      else if (s == "velocity_dependent") p.integrator.corrector = Corrector::velocity_dependent;
      else throw std::invalid_argument("expected position_only or velocity_dependent");
    };
    t.push_back(std::move(e));
  }
  t.push_back(num("/integrator/dt", "T", 0.0, 10.0,
                  "explicit time step; 0 = the engine's stability limit times the safety factor", kBoth,
                  [](ScenarioParams& p) -> double& { return p.integrator.dt; }));
  t.push_back(num("/integrator/tolerance", "", 0.0, 1.0,
                  "target relative error of a collision's restitution and contact time; dt is then the largest the measured error model (docs/accuracy.md) allows, at most the default; 0 = not used", kBoth,
                  [](ScenarioParams& p) -> double& { return p.integrator.tolerance; }));
  t.push_back(num("/integrator/safety", "", 0.0, 1.0,
                  "fraction of the measured stability limit used for the automatic dt; 0 = scheme default",
                  kBoth, [](ScenarioParams& p) -> double& { return p.integrator.safety; }));
  // ---- sampling ----
  t.push_back(num("/sampling/interval", "T", 1e-6, 1e6, "observable sampling interval", kBoth,
                  [](ScenarioParams& p) -> double& { return p.sampling.interval; }));
  t.push_back(num("/health/max_overlap", "", 0.01, 0.95,
                  "the run fails when any overlap exceeds this fraction of the smaller radius", kBoth,
                  [](ScenarioParams& p) -> double& { return p.health.max_overlap; }));
  return t;
}

const std::vector<Entry>& entries() {
  static const std::vector<Entry> e = make_entries();
  return e;
}

const Entry* find_entry(std::string_view pointer) {
  for (const auto& e : entries())
    if (e.info.pointer == pointer) return &e;
  return nullptr;
}

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

}  // namespace

const std::vector<ParamInfo>& parameter_table(Scenario scenario) {
  static const auto build = [](unsigned mask) {
    std::vector<ParamInfo> out;
    for (const auto& e : entries())
      if (e.applies & mask) out.push_back(e.info);
    return out;
  };
  static const std::vector<ParamInfo> drum = build(kDrum);
  static const std::vector<ParamInfo> heap = build(kHeap);
  return scenario == Scenario::drum ? drum : heap;
}

ParamValue get_param(const ScenarioParams& params, const ParamInfo& info) {
  const Entry* e = find_entry(info.pointer);
  if (!e) throw std::invalid_argument("unknown parameter " + info.pointer);
  return e->get(params);
}

void set_param(ScenarioParams& params, const ParamInfo& info, const ParamValue& value) {
  const Entry* e = find_entry(info.pointer);
  if (!e) throw std::invalid_argument("unknown parameter " + info.pointer);
  try {
    e->set(params, value);
  } catch (const std::invalid_argument& err) {
    throw std::invalid_argument(info.pointer + ": " + err.what());
  }
}

std::vector<FieldError> validate(const ScenarioParams& p) {
  std::vector<FieldError> errors;
  const unsigned mask = p.scenario == Scenario::drum ? kDrum : kHeap;
  // Bounds of every numeric field of this scenario.
  for (const auto& e : entries()) {
    if (!(e.applies & mask)) continue;
    const auto& info = e.info;
    if (info.type == ParamType::number || info.type == ParamType::integer) {
      const double v = as_number(e.get(p));
      if (!std::isfinite(v) || v < info.min || v > info.max)
        errors.push_back({info.pointer, "is " + fmt(v) + "; accepted: " + fmt(info.min) + " <= value <= " +
                                            fmt(info.max) + (info.unit.empty() ? "" : " " + info.unit)});
    }
  }
  if (preset(p.scenario, p.preset) == std::nullopt && !p.preset.empty())
    errors.push_back({"/preset", "unknown preset '" + p.preset + "'; accepted: paper, quick, or empty"});
  const auto& g = p.grains;
  // Size distribution strictly above zero and ordered.
  if (!(g.size_min > 0.0)) errors.push_back({"/grains/size_min", "must be > 0 so no grain has a size <= 0"});
  if (g.size_min > g.size_mean)
    errors.push_back({"/grains/size_min", "is " + fmt(g.size_min) + " > size_mean " + fmt(g.size_mean) +
                                              "; accepted: size_min <= size_mean"});
  if (g.size_max < g.size_mean)
    errors.push_back({"/grains/size_max", "is " + fmt(g.size_max) + " < size_mean " + fmt(g.size_mean) +
                                              "; accepted: size_max >= size_mean"});
  if (g.size_sd > 0.0 && g.size_max - g.size_min < 1e-3 * g.size_sd)
    errors.push_back({"/grains/size_max", "truncation window [size_min, size_max] is too narrow for size_sd " +
                                              fmt(g.size_sd) + "; set size_sd = 0 for monodisperse grains"});
  if (g.model == GrainModel::composite) {
    if (!(g.L_over_r > 2.0))
      errors.push_back({"/grains/L_over_r", "is " + fmt(g.L_over_r) +
                                                "; accepted: > 2 (corner spheres apart, r_m = L/sqrt(2) - r > 0)"});
    if (g.shape > kShapeMax)
      errors.push_back({"/grains/shape", "is " + fmt(g.shape) + "; accepted: 0 (derive from L_over_r) or " +
                                             "0 < S <= S_m = " + fmt(kShapeMax)});
    if (g.shape > 0.0 && g.shape < 0.02)
      errors.push_back({"/grains/shape", "is " + fmt(g.shape) +
                                             "; S < 0.02 needs L/r below 2.3 or above 500; accepted: 0 or 0.02 <= S <= " +
                                             fmt(kShapeMax)});
    if (g.friction != FrictionModel::none)
      errors.push_back({"/grains/friction", "is " + std::string(engine::friction_name(g.friction)) +
                                                "; composite grains have no tangential friction (the paper's point); "
                                                "accepted: none, or grains.model = sphere"});
  } else {
    if (g.shape != 0.0)
      errors.push_back({"/grains/shape", "applies to composite grains only; accepted: 0 for spheres"});
    if (g.fixed_mass)
      errors.push_back({"/grains/fixed_mass", "applies to composite grains only; accepted: false for spheres"});
  }
  if (g.friction == FrictionModel::cundall_strack && !(p.material.k_t > 0.0))
    errors.push_back({"/material/k_t", "cundall_strack needs k_t > 0"});
  if (p.scenario == Scenario::drum) {
    if (!(p.duration.sim_time > 0.0) && !(p.duration.revolutions > 0.0))
      errors.push_back({"/duration/sim_time", "a drum needs a duration: sim_time > 0 or revolutions > 0"});
    if (p.duration.sim_time == 0.0 && p.duration.revolutions > 0.0 && !(p.drum.omega > 0.0))
      errors.push_back({"/drum/omega", "revolutions need omega > 0; give sim_time instead for a drum at rest"});
    const double wall_mean = g.size_mean;
    if (p.drum.diameter < 4.0 * (g.size_max + wall_mean))
      errors.push_back({"/drum/diameter", "is " + fmt(p.drum.diameter) + "; accepted: >= 4 (size_max + size_mean) = " +
                                              fmt(4.0 * (g.size_max + wall_mean)) + " L"});
  } else {
    if (p.heap.platform_length > 0.0 && p.heap.platform_length < 4.0 * g.size_max)
      errors.push_back({"/heap/platform_length", "is " + fmt(p.heap.platform_length) + "; accepted: 0 (unbounded) or >= 4 size_max = " +
                                                     fmt(4.0 * g.size_max) + " L"});
  }
  if (p.integrator.tolerance != 0.0) {
    // Below 1e-6 the error model is extrapolated past the dt range it was fitted on
    // (about a tenth of the default dt and a little below).
    if (p.integrator.tolerance < 1e-6)
      errors.push_back({"/integrator/tolerance", "is " + fmt(p.integrator.tolerance) + "; accepted: 0 (not used) or >= 1e-6"});
    if (p.integrator.dt > 0.0)
      errors.push_back({"/integrator/tolerance", "give either integrator.dt or integrator.tolerance, not both"});
  }
  return errors;
}

std::optional<Scenario> scenario_from_name(std::string_view name) {
  if (name == "drum") return Scenario::drum;
  if (name == "heap") return Scenario::heap;
  return std::nullopt;
}

std::string_view scenario_name(Scenario scenario) { return scenario == Scenario::drum ? "drum" : "heap"; }

std::vector<std::string> preset_names() { return {"paper", "quick"}; }

void use_model(ScenarioParams& p, GrainModel model) {
  p.grains.model = model;
  if (model == GrainModel::composite) {
    // The paper: L ~ N(3, 1); truncated at +-2 sd (the paper gives no truncation).
    p.grains.size_mean = 3.0;
    p.grains.size_sd = 1.0;
    p.grains.size_min = 1.0;
    p.grains.size_max = 5.0;
    p.grains.friction = FrictionModel::none;
  } else {
    // The paper: R ~ N(1, 1). Truncated to [0.5, 2]: the lower cut keeps the smallest
    // sphere's mass (and so the time step) within 4x of the mean one's; the paper is silent.
    p.grains.size_mean = 1.0;
    p.grains.size_sd = 1.0;
    p.grains.size_min = 0.5;
    p.grains.size_max = 2.0;
    p.grains.friction = FrictionModel::haff_werner;
    p.grains.shape = 0.0;
    p.grains.fixed_mass = false;
  }
}

std::optional<ScenarioParams> preset(Scenario scenario, std::string_view name) {
  ScenarioParams p;
  p.scenario = scenario;
  if (name == "paper" || name.empty()) {
    p.preset = std::string(name);
    if (!name.empty()) p.health.max_overlap = 0.8;
    // Struct defaults are the paper's values; durations are our choice (the paper gives none).
    if (scenario == Scenario::drum) {
      p.duration.revolutions = 0.5;
      p.sampling.interval = 1.0;
    } else {
      // P = 820 at Phi ~ 23 deg holds about 7000 grains of L ~ N(3,1) before grains spill over.
      p.grains.count = 10000;
      p.sampling.interval = 1.0;
    }
    return p;
  }
  if (name == "quick") {
    p.preset = "quick";
    p.health.max_overlap = 0.8;
    // Same physics scaled down (docs/scenes.md, "quick"): smaller system, damping softened
    // from gamma = 1.5e4 to 1e3 so dt is set by the stiffness, not by the damping. Contacts
    // stay overdamped for every pair in the size range (restitution 0 as in the paper),
    // gamma_s/gamma = 2 and gamma_sp/gamma = 2 as in the paper, mu kept.
    p.material.gamma = 1.0e3;
    p.material.gamma_sp = 2.0e3;
    p.material.gamma_s = 2.0e3;
    p.integrator.scheme = Scheme::velocity_verlet;
    // Half the engine's measured stability limit (its default safety is 0.15).
    p.integrator.safety = 0.5;
    p.sampling.interval = 0.5;
    if (scenario == Scenario::drum) {
      // 100 grains fill the drum to about the paper's 30 % (1000 grains in D = 260).
      p.grains.count = 100;
      p.drum.diameter = 80.0;
      // Omega / sqrt(g/D) kept at the paper's 0.002 / sqrt(9.81/260) = 0.0103.
      p.drum.omega = 0.002 * std::sqrt(260.0 / 80.0);
      p.drum.settle_max_time = 10.0;
      p.duration.revolutions = 0.10;  // 0.63 rad: the slope builds up, then ~0.31 rad of statistics
    } else {
      p.grains.count = 120;
      p.heap.platform_length = 80.0;
      p.heap.drop_height = 0.5;
      p.heap.v_max = 0.5;
      p.heap.max_wait = 2.0;
    }
    return p;
  }
  return std::nullopt;
}

std::string preset_description(std::string_view name) {
  if (name == "paper")
    return "the paper's parameters literally (D = 260, 1000 grains, L ~ N(3,1), Omega = 0.002, P = 820, "
           "Y = 1e4, gamma = 1.5e4, alpha = 1e4, gamma_sp = 3e4, gamma_s = 3e4, mu = 0.5, gear6); "
           "open choices: rho = 1, g = 9.81, sizes truncated at +-2 sd, v_max = 0.05, half a revolution";
  if (name == "quick")
    return "the same physics scaled to minutes on 2 cores: fewer grains, smaller drum (Omega/sqrt(g/D) kept), "
           "damping softened to gamma = 1e3 (still overdamped: restitution 0), friction kept; gives up D/L, "
           "the grain count and the damping-to-stiffness ratio (see docs/scenes.md)";
  return {};
}

const std::vector<ObservableInfo>& observables(Scenario scenario) {
  static const std::vector<ObservableInfo> drum = {
      {"theta", "deg", "slope Theta: angle between gravity and the line from the drum centre to the grains' "
                       "centre of mass, positive towards the side the clockwise drum lifts"},
      {"v_bar", "L/T", "mean speed of the grains in the surface layer (docs/scenes.md)"},
      {"kinetic_energy", "M L^2/T^2", "translational plus rotational kinetic energy of the grains"},
      {"contacts", "", "contacts between different grains or with walls"},
  };
  static const std::vector<ObservableInfo> heap = {
      {"heap_mass", "M", "mass m_h of the grains above the platform"},
      {"grains_on_platform", "", "number of grains above the platform"},
      {"phi", "deg", "heap slope Phi from line fits to both flanks, sampled before a drop (at most once per interval)"},
      {"kinetic_energy", "M L^2/T^2", "translational plus rotational kinetic energy of the grains"},
      {"contacts", "", "contacts between different grains or with walls"},
  };
  return scenario == Scenario::drum ? drum : heap;
}

}  // namespace granular::scenes
