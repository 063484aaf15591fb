// The common blocks' parameter entries, each scene's table (common entries and the
// scene's own, in one order), lookup by JSON pointer, validation and presets.
#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include "granular/engine/laws/law.hpp"
#include "granular/scenes/analysis.hpp"
#include "granular/scenes/scene.hpp"

namespace granular::scenes {
namespace {

using engine::Corrector;
using engine::FrictionModel;
using engine::Scheme;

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


/// A choice field: `get` names the current value; `set` takes a name and throws
/// std::invalid_argument for one it does not know.
ParamEntry choice_entry(std::string pointer, std::string description, std::vector<std::string> names,
                        std::function<std::string(const ScenarioParams&)> get,
                        std::function<void(ScenarioParams&, const std::string&)> set) {
  ParamEntry e;
  e.info = ParamInfo{std::move(pointer), ParamType::choice, "", std::move(description), 0, 0, std::move(names)};
  e.get = [get = std::move(get)](const ScenarioParams& p) { return ParamValue{get(p)}; };
  e.set = [set = std::move(set)](ScenarioParams& p, const ParamValue& v) { set(p, as_text(v)); };
  return e;
}

/// A choice field of an enum whose values are 0, 1, ... in the order of `names`.
template <auto... Path>
ParamEntry enum_entry(std::string pointer, std::string description, std::vector<std::string> names) {
  std::string expected = "expected ";
  for (std::size_t i = 0; i < names.size(); ++i)
    expected += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
  auto get = [names](const ScenarioParams& p) { return names.at(static_cast<std::size_t>((p .* ... .* Path))); };
  auto set = [names, expected](ScenarioParams& p, const std::string& s) {
    const auto it = std::find(names.begin(), names.end(), s);
    if (it == names.end()) throw std::invalid_argument(expected);
    auto& field = (p .* ... .* Path);
    field = static_cast<std::remove_reference_t<decltype(field)>>(it - names.begin());
  };
  return choice_entry(std::move(pointer), std::move(description), std::move(names), get, set);
}

constexpr double kMaxSeed = 9007199254740991.0;  // 2^53 - 1: exact in a JSON number

// /material/normal_law and each law's own parameters as /material/<law>/<name>, from the
// engine's law registry: a new law needs no edit here.
void normal_law_entries(std::vector<ParamEntry>& t) {
  std::vector<std::string> names;
  std::string described;
  for (const engine::LawInfo& l : engine::normal_laws()) {
    names.emplace_back(l.name);
    described += (described.empty() ? "" : "; ") + std::string(l.name) + ": " + std::string(l.description);
  }
  t.push_back(choice_entry(
      "/material/normal_law", "normal contact law of every sphere pair (" + described + ")", names,
      [](const ScenarioParams& p) { return p.material.normal_law; },
      [](ScenarioParams& p, const std::string& s) {
        if (!engine::find_normal_law(s)) throw std::invalid_argument("unknown normal law '" + s + "'");
        p.material.normal_law = s;
      }));
  for (const engine::LawInfo& l : engine::normal_laws())
    for (const engine::LawParameter& lp : l.parameters) {
      const std::string key = std::string(l.name) + "/" + std::string(lp.name);
      const double fallback = lp.default_value;
      ParamEntry e;
      e.info = ParamInfo{"/material/" + key, ParamType::number, std::string(lp.unit),
                         std::string(lp.description) + " (normal_law " + std::string(l.name) + " only)", lp.min, lp.max,
                         {}};
      e.get = [key, fallback](const ScenarioParams& p) {
        const auto it = p.material.normal_params.find(key);
        return ParamValue{it == p.material.normal_params.end() ? fallback : it->second};
      };
      e.set = [key](ScenarioParams& p, const ParamValue& v) { p.material.normal_params[key] = as_number(v); };
      t.push_back(std::move(e));
    }
}

std::vector<ParamEntry> common_entries() {
  std::vector<ParamEntry> t;
  // ---- common ----
  {
    ParamEntry e;
    e.info = ParamInfo{"/seed", ParamType::integer, "",
                       "random seed of everything the scene draws: sizes, placement, wall radii (same seed, same run)",
                       0, kMaxSeed, {}};
    e.get = [](const ScenarioParams& p) { return ParamValue{static_cast<std::int64_t>(p.seed)}; };
    e.set = [](ScenarioParams& p, const ParamValue& v) {
      const auto i = as_integer(v);
      if (i < 0) throw std::invalid_argument("seed must be >= 0");
      p.seed = static_cast<std::uint64_t>(i);
    };
    t.push_back(std::move(e));
  }
  add_fields(t, {{"/threads", "", 1, 64, at<&ScenarioParams::threads>(), "engine worker threads"}});
  t.push_back(choice_entry(
      "/preset", "preset the other values were taken from (informational once set)", preset_names(),
      [](const ScenarioParams& p) { return p.preset; }, [](ScenarioParams& p, const std::string& s) { p.preset = s; }));
  // ---- grains ----
  t.push_back(enum_entry<&ScenarioParams::grains, &GrainSpec::model>(
      "/grains/model", "composite: four corner spheres and one central sphere joined by eight damped springs; sphere: one disk (with rotation when friction is on)", {"composite", "sphere"}));
  add_fields(t, {
      {"/grains/count", "", 1, 200000, at<&ScenarioParams::grains, &GrainSpec::count>(), "number of grains"},
      {"/grains/size_mean", "L", 1e-3, 1e3, at<&ScenarioParams::grains, &GrainSpec::size_mean>(), "mean grain size: the square side L of a composite grain, the radius R of a sphere"},
      {"/grains/size_sd", "L", 0.0, 1e3, at<&ScenarioParams::grains, &GrainSpec::size_sd>(), "standard deviation of the (untruncated) normal size distribution"},
      {"/grains/size_min", "L", 1e-3, 1e3, at<&ScenarioParams::grains, &GrainSpec::size_min>(), "lower truncation of the size distribution (redraw below), > 0"},
      {"/grains/size_max", "L", 1e-3, 1e3, at<&ScenarioParams::grains, &GrainSpec::size_max>(), "upper truncation of the size distribution (redraw above)"},
      {"/grains/L_over_r", "", 2.0, 1000.0, at<&ScenarioParams::grains, &GrainSpec::L_over_r>(), "composite grains: ratio L/r of the square side to the corner radius (paper: 4); must exceed 2 so corner spheres do not overlap and r_m = L/sqrt(2) - r > 0"},
      {"/grains/shape", "", 0.0, kShapeMax, at<&ScenarioParams::grains, &GrainSpec::shape>(), "composite grains: shape value S = 1 - R_min/R_max; 0 = derive S from L_over_r, else L_over_r is derived from S on the branch chosen by shape_branch_above"},
      {"/grains/shape_branch_above", "", 0, 1, at<&ScenarioParams::grains, &GrainSpec::shape_branch_above>(), "for a given shape value S take the branch L/r >= 9.657 (else L/r <= 9.657)"},
      {"/grains/fixed_mass", "", 0, 1, at<&ScenarioParams::grains, &GrainSpec::fixed_mass>(), "composite grains: scale the density per grain so its mass equals that of the reference shape L/r = 4 of the same L"},
      {"/grains/density", "M/L^2", 1e-6, 1e6, at<&ScenarioParams::grains, &GrainSpec::density>(), "2D density rho of every grain sphere (mass rho*pi*r^2); the paper gives none"},
  });
  t.push_back(enum_entry<&ScenarioParams::grains, &GrainSpec::friction>(
      "/grains/friction", "tangential friction between spheres (sphere model only): haff_werner is the paper's law, cundall_strack adds a tangential spring with history", {"none", "haff_werner", "cundall_strack"}));
  // ---- material ----
  add_fields(t, {
      {"/material/Y", "M/T^2", 1e-6, 1e12, at<&ScenarioParams::material, &MaterialSpec::Y>(), "normal contact stiffness Y"},
      {"/material/gamma", "1/T", 0.0, 1e9, at<&ScenarioParams::material, &MaterialSpec::gamma>(), "normal damping rate gamma (force gamma*m_eff*v_n)"},
      {"/material/alpha", "M/T^2", 1e-6, 1e12, at<&ScenarioParams::material, &MaterialSpec::alpha>(), "intra-grain spring constant alpha"},
      {"/material/gamma_sp", "1/T", 0.0, 1e9, at<&ScenarioParams::material, &MaterialSpec::gamma_sp>(), "intra-grain spring damping rate gamma_sp (force gamma_sp*(m_i/2)*v_n)"},
      {"/material/gamma_s", "1/T", 0.0, 1e9, at<&ScenarioParams::material, &MaterialSpec::gamma_s>(), "tangential (shear) damping rate gamma_s of the friction law"},
      {"/material/mu", "", 0.0, 10.0, at<&ScenarioParams::material, &MaterialSpec::mu>(), "Coulomb coefficient mu"},
      {"/material/k_t", "M/T^2", 0.0, 1e12, at<&ScenarioParams::material, &MaterialSpec::k_t>(), "Cundall-Strack tangential spring stiffness (cundall_strack only)"},
      {"/material/g", "L/T^2", 0.0, 1e6, at<&ScenarioParams::material, &MaterialSpec::g>(), "gravitational acceleration, along -y"},
      {"/material/clip_attractive", "", 0, 1, at<&ScenarioParams::material, &MaterialSpec::clip_attractive>(), "clip a net attractive normal contact force to zero"},
  });
  normal_law_entries(t);
  // ---- duration ----
  add_fields(t, {
      {"/duration/sim_time", "T", 0.0, 1e9, at<&ScenarioParams::duration, &DurationSpec::sim_time>(), "simulated time of the run; what it counts and what 0 means is the scene's"},
  });
  // ---- integrator ----
  t.push_back(enum_entry<&ScenarioParams::integrator, &IntegratorSpec::scheme>(
      "/integrator/scheme", "time integration scheme (the paper: gear6, a six-value Gear predictor-corrector)",
      {"velocity_verlet", "gear3", "gear4", "gear5", "gear6", "implicit_damping"}));
  t.push_back(enum_entry<&ScenarioParams::integrator, &IntegratorSpec::corrector>(
      "/integrator/corrector", "first Gear corrector coefficient: Allen & Tildesley's for position-only forces, or the one recommended for velocity-dependent forces (gear5/gear6 only)", {"position_only", "velocity_dependent"}));
  add_fields(t, {
      {"/integrator/dt", "T", 0.0, 10.0, at<&ScenarioParams::integrator, &IntegratorSpec::dt>(), "explicit time step; 0 = the engine's stability limit times the safety factor"},
      {"/integrator/tolerance", "", 0.0, 1.0, at<&ScenarioParams::integrator, &IntegratorSpec::tolerance>(), "target relative error of a collision's restitution and contact time; dt is then the largest the measured error model (docs/accuracy.md) allows, at most the default; 0 = not used"},
      {"/integrator/safety", "", 0.0, 1.0, at<&ScenarioParams::integrator, &IntegratorSpec::safety>(), "fraction of the measured stability limit used for the automatic dt; 0 = scheme default"},
      {"/integrator/solver_tolerance", "", 0.0, 0.1, at<&ScenarioParams::integrator, &IntegratorSpec::solver_tolerance>(), "implicit_damping only: a damping solve ends once its residual, as a force on each sphere, is below this fraction of the sphere's weight (a coherent error of that size tilts gravity by at most this many radians), or at 1e-6 of its first residual; 0 = the relative criterion alone (docs/implicit.md)"},
  });
  // ---- sampling ----
  add_fields(t, {
      {"/sampling/interval", "T", 1e-6, 1e6, at<&ScenarioParams::sampling, &SamplingSpec::interval>(), "observable sampling interval"},
      {"/output/trajectory_interval", "T", 0.0, 1e6, at<&ScenarioParams::output, &OutputSpec::trajectory_interval>(), "simulated time between recorded trajectory frames (GET /runs/{id}/trajectory.xyz, .lammpstrj); 0 = no trajectory"},
      {"/health/max_overlap", "", 0.01, 0.95, at<&ScenarioParams::health, &HealthSpec::max_overlap>(), "the run fails when any overlap exceeds this fraction of the smaller radius"},
  });
  return t;
}

/// Group of a pointer: its first token when it has two ("grains" of /grains/count), else "".
std::string group_of(const std::string& pointer) {
  const auto slash = pointer.find('/', 1);
  return slash == std::string::npos ? std::string() : pointer.substr(1, slash - 1);
}

/// One scene's table: the common groups in their order with the scene's entries of a common
/// group after that group's, and the scene's own groups after the material block.
struct SceneTable {
  std::vector<ParamEntry> entries;
  std::vector<ParamInfo> infos;
  std::map<std::string, std::size_t, std::less<>> index;
  std::vector<ObservableInfo> observables;
  std::vector<EventTypeInfo> events;
};

SceneTable make_table(const Scene& scene) {
  auto common = common_entries();
  for (const auto& [pointer, text] : scene.descriptions())
    for (auto& e : common)
      if (e.info.pointer == pointer) e.info.description = text;
  const auto own = scene.parameters();
  static const std::vector<std::string> head = {"", "grains", "material"};
  static const std::vector<std::string> tail = {"duration", "integrator", "sampling", "output", "health"};
  SceneTable t;
  const auto add_group = [&](const std::string& g) {
    for (const auto& e : common)
      if (group_of(e.info.pointer) == g) t.entries.push_back(e);
    for (const auto& e : own)
      if (group_of(e.info.pointer) == g) t.entries.push_back(e);
  };
  for (const auto& g : head) add_group(g);
  for (const auto& e : own) {
    const auto g = group_of(e.info.pointer);
    if (std::find(head.begin(), head.end(), g) == head.end() && std::find(tail.begin(), tail.end(), g) == tail.end())
      t.entries.push_back(e);
  }
  for (const auto& g : tail) add_group(g);
  for (std::size_t i = 0; i < t.entries.size(); ++i) {
    if (!t.index.emplace(t.entries[i].info.pointer, i).second)
      throw std::logic_error("scene " + std::string(scene.name()) + " lists " + t.entries[i].info.pointer + " twice");
    t.infos.push_back(t.entries[i].info);
  }
  // Every scene samples these two after its own.
  t.observables = scene.observables();
  t.observables.push_back({"kinetic_energy", "M L^2/T^2", "translational plus rotational kinetic energy of the grains"});
  t.observables.push_back({"contacts", "", "contacts between different grains or with walls"});
  t.events = scene.event_types();
  return t;
}

const SceneTable& table_of(std::string_view scenario) {
  static const auto all = [] {
    std::map<std::string, SceneTable, std::less<>> m;
    for (const Scene* s : scene_registry()) m.emplace(std::string(s->name()), make_table(*s));
    return m;
  }();
  const auto it = all.find(scenario);
  if (it == all.end()) throw std::invalid_argument("unknown scenario '" + std::string(scenario) + "'");
  return it->second;
}

const ParamEntry& entry_of(const ScenarioParams& params, const std::string& pointer) {
  const auto& t = table_of(params.scenario);
  const auto it = t.index.find(pointer);
  if (it == t.index.end())
    throw std::invalid_argument("unknown parameter " + pointer + " for scenario '" + params.scenario + "'");
  return t.entries[it->second];
}

std::string fmt(double v) { return fmt_num(v, 10); }

/// Sets a scene preset's values through the table, as a request's fields are set.
void apply_values(ScenarioParams& p, const ScenePreset& preset) {
  for (const auto& [pointer, value] : preset.values) entry_of(p, pointer).set(p, value);
}

}  // namespace

namespace {

// The rows' entries, appended to t.
void add_rows(std::vector<ParamEntry>& t, std::span<const FieldRow> rows) {
  for (const FieldRow& r : rows) {
    ParamEntry e;
    std::visit(
        [&](auto field) {
          using T = std::remove_reference_t<decltype(field(std::declval<ScenarioParams&>()))>;
          const ParamType type = std::is_same_v<T, bool>     ? ParamType::boolean
                                 : std::is_same_v<T, double> ? ParamType::number
                                                             : ParamType::integer;
          e.info = ParamInfo{r.pointer, type, r.unit, r.description, r.lo, r.hi, {}};
          using Value = std::conditional_t<std::is_same_v<T, int>, std::int64_t, T>;
          e.get = [field](const ScenarioParams& p) {
            return ParamValue{static_cast<Value>(field(const_cast<ScenarioParams&>(p)))};
          };
          e.set = [field](ScenarioParams& p, const ParamValue& v) {
            if constexpr (std::is_same_v<T, bool>) field(p) = as_bool(v);
            else if constexpr (std::is_same_v<T, double>) field(p) = as_number(v);
            else field(p) = static_cast<T>(as_integer(v));
          };
        },
        r.field.field);
    t.push_back(std::move(e));
  }
}

}  // namespace

void add_fields(std::vector<ParamEntry>& t, std::initializer_list<FieldRow> rows) {
  add_rows(t, std::span<const FieldRow>(rows.begin(), rows.size()));
}

std::vector<ParamEntry> fields(std::initializer_list<FieldRow> rows) {
  std::vector<ParamEntry> t;
  add_fields(t, rows);
  return t;
}

std::vector<ParamEntry> fields(const std::vector<FieldRow>& rows) {
  std::vector<ParamEntry> t;
  add_rows(t, rows);
  return t;
}

FieldRow wall_size_sd_row(const char* pointer, FieldRef field, std::string_view spheres) {
  return {pointer, "", 0.0, 0.45, field,
          "relative standard deviation of " + std::string(spheres) +
              " (their mean is the mean grain size, truncated at +-2 sd)"};
}


const std::vector<ParamInfo>& parameter_table(std::string_view scenario) { return table_of(scenario).infos; }

ParamValue get_param(const ScenarioParams& params, const ParamInfo& info) {
  return entry_of(params, info.pointer).get(params);
}

void set_param(ScenarioParams& params, const ParamInfo& info, const ParamValue& value) {
  const auto& e = entry_of(params, info.pointer);
  try {
    e.set(params, value);
  } catch (const std::invalid_argument& err) {
    throw std::invalid_argument(info.pointer + ": " + err.what());
  }
}

const std::vector<ObservableInfo>& observables(std::string_view scenario) { return table_of(scenario).observables; }
const std::vector<EventTypeInfo>& event_types(std::string_view scenario) { return table_of(scenario).events; }

std::vector<EventTypeInfo> domain_event_types() {
  std::vector<EventTypeInfo> out;
  for (const Scene* s : scene_registry())
    for (const auto& e : event_types(s->name()))
      if (std::none_of(out.begin(), out.end(), [&](const EventTypeInfo& o) { return o.type == e.type; })) out.push_back(e);
  return out;
}

ScenarioParams default_params(std::string_view scenario) {
  if (!find_scene(scenario)) throw std::invalid_argument("unknown scenario '" + std::string(scenario) + "'");
  ScenarioParams p;
  p.scenario = std::string(scenario);
  return p;
}

std::vector<FieldError> validate(const ScenarioParams& p) {
  std::vector<FieldError> errors;
  const Scene* scene = find_scene(p.scenario);
  if (!scene) {
    errors.push_back({"/scenario", "unknown scenario '" + p.scenario + "'"});
    return errors;
  }
  // Bounds of every numeric field of this scenario.
  for (const auto& e : table_of(p.scenario).entries) {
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
  if (p.material.normal_law == "linear_literal_damping" && p.integrator.scheme == Scheme::implicit_damping)
    errors.push_back({"/material/normal_law", "linear_literal_damping injects energy on unloading (negative damping), "
                                              "which implicit_damping's solve cannot take; accepted: an explicit scheme"});
  if (g.friction == FrictionModel::cundall_strack && !(p.material.k_t > 0.0))
    errors.push_back({"/material/k_t", "cundall_strack needs k_t > 0"});
  scene->validate(p, errors);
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

namespace {

// The presets' common values and descriptions; each scene's own part follows (Scene::presets).
ScenePresets common_presets() {
  ScenePresets c;
  // paper: the struct defaults are the paper's values; durations are our choice (the paper gives none).
  c.paper = {"the paper's parameters literally (L ~ N(3,1), Y = 1e4, gamma = 1.5e4, alpha = 1e4, gamma_sp = 3e4, "
             "gamma_s = 3e4, mu = 0.5, gear6); open choices: rho = 1, g = 9.81, sizes truncated at +-2 sd",
             {{"/sampling/interval", 1.0}}};
  // quick: the same physics scaled down (docs/scenes.md, "quick"): smaller system, damping
  // softened from gamma = 1.5e4 to 1e3 so dt is set by the stiffness, not by the damping.
  // Contacts stay overdamped for every pair in the size range (restitution 0 as in the
  // paper), gamma_s/gamma = 2 and gamma_sp/gamma = 2 as in the paper, mu kept; half the
  // engine's measured stability limit (its default safety is 0.15).
  c.quick = {"the same physics scaled to minutes on 2 cores: damping softened to gamma = 1e3 (still overdamped: "
             "restitution 0), friction kept, velocity Verlet at half the stability limit",
             {{"/material/gamma", 1.0e3},
              {"/material/gamma_sp", 2.0e3},
              {"/material/gamma_s", 2.0e3},
              {"/integrator/scheme", std::string("velocity_verlet")},
              {"/integrator/safety", 0.5},
              {"/sampling/interval", 0.5}}};
  return c;
}

}  // namespace

std::optional<ScenarioParams> preset(std::string_view scenario, std::string_view name) {
  const Scene* scene = find_scene(scenario);
  if (!scene || !(name.empty() || name == "paper" || name == "quick")) return std::nullopt;
  ScenarioParams p = default_params(scenario);
  p.preset = std::string(name);
  if (!name.empty()) p.health.max_overlap = 0.8;
  // "" is the paper's values with the default health bound.
  for (const ScenePresets& part : {common_presets(), scene->presets()})
    apply_values(p, name == "quick" ? part.quick : part.paper);
  return p;
}

std::string preset_description(std::string_view scenario, std::string_view name) {
  const Scene* scene = find_scene(scenario);
  if (name != "paper" && name != "quick") return {};
  const auto pick = [&](const ScenePresets& part) { return name == "paper" ? part.paper : part.quick; };
  const std::string common = pick(common_presets()).description;
  if (!scene) return common;
  const std::string own = pick(scene->presets()).description;
  return own.empty() ? common : common + "; " + own;
}

}  // namespace granular::scenes
