// Parameter table, validation and presets.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "granular/scenes/analysis.hpp"
#include "drum/drum.hpp"
#include "granular/scenes/scene.hpp"
#include "heap/heap.hpp"

using namespace granular::scenes;

namespace {
ScenarioParams drum() {
  ScenarioParams p;
  p.scenario = "drum";
  p.duration.sim_time = 10.0;
  return p;
}
bool names(const std::vector<FieldError>& e, const std::string& pointer) {
  return std::any_of(e.begin(), e.end(), [&](const FieldError& f) { return f.pointer == pointer; });
}
const ParamInfo& info(std::string_view s, const std::string& pointer) {
  for (const auto& i : parameter_table(s))
    if (i.pointer == pointer) return i;
  throw std::runtime_error("missing " + pointer);
}
}  // namespace

TEST(Params, TableCoversEveryFieldWithUnitsAndBounds) {
  const std::set<std::string> want_drum = {
      "/seed", "/threads", "/preset", "/grains/model", "/grains/count", "/grains/size_mean", "/grains/size_sd",
      "/grains/size_min", "/grains/size_max", "/grains/L_over_r", "/grains/shape", "/grains/shape_branch_above",
      "/grains/fixed_mass", "/grains/density", "/grains/friction", "/material/Y", "/material/gamma",
      "/material/alpha", "/material/gamma_sp", "/material/gamma_s", "/material/mu", "/material/k_t",
      "/material/g", "/material/clip_attractive", "/material/normal_law", "/material/hertz/k_n",
      "/material/hertz/gamma_n", "/material/hertz/v_impact", "/drum/diameter", "/drum/omega", "/drum/wall_size_sd",
      "/drum/settle_max_time", "/drum/settle_ke_per_grain", "/duration/sim_time", "/duration/revolutions",
      "/duration/revolutions_after_transient", "/duration/max_revolutions", "/integrator/scheme", "/integrator/corrector", "/integrator/dt", "/integrator/tolerance",
      "/integrator/safety", "/integrator/solver_tolerance", "/sampling/interval", "/output/trajectory_interval", "/health/max_overlap"};
  std::set<std::string> got;
  for (const auto& i : parameter_table("drum")) {
    got.insert(i.pointer);
    EXPECT_FALSE(i.description.empty()) << i.pointer;
    if (i.type == ParamType::number || i.type == ParamType::integer) {
      EXPECT_LE(i.min, i.max) << i.pointer;
    }
    if (i.type == ParamType::choice) {
      EXPECT_FALSE(i.choices.empty()) << i.pointer;
    }
  }
  EXPECT_EQ(got, want_drum);
  std::set<std::string> heap;
  for (const auto& i : parameter_table("heap")) heap.insert(i.pointer);
  for (const char* p : {"/heap/platform_length", "/heap/v_max", "/heap/drop_height", "/heap/max_wait", "/heap/wall_size_sd",
                        "/heap/avalanche_quiet"})
    EXPECT_TRUE(heap.count(p)) << p;
  EXPECT_FALSE(heap.count("/drum/omega"));
  EXPECT_EQ(info("drum", "/drum/omega").unit, "1/T");
  EXPECT_EQ(info("drum", "/material/Y").unit, "M/T^2");
  EXPECT_EQ(info("drum", "/integrator/scheme").choices,
            (std::vector<std::string>{"velocity_verlet", "gear3", "gear4", "gear5", "gear6", "implicit_damping"}));
}

TEST(Params, DefaultsAreThePapersValuesAndInsideTheBounds) {
  const ScenarioParams p = drum();
  EXPECT_EQ(std::get<double>(get_param(p, info("drum", "/drum/diameter"))), 260.0);
  EXPECT_EQ(std::get<double>(get_param(p, info("drum", "/drum/omega"))), 0.002);
  EXPECT_EQ(std::get<std::int64_t>(get_param(p, info("drum", "/grains/count"))), 1000);
  EXPECT_EQ(std::get<double>(get_param(p, info("drum", "/material/gamma"))), 1.5e4);
  EXPECT_EQ(std::get<double>(get_param(p, info("drum", "/material/gamma_s"))), 3e4);
  EXPECT_EQ(std::get<std::string>(get_param(p, info("drum", "/integrator/scheme"))), "gear6");
  EXPECT_TRUE(validate(p).empty());
  for (const char* s : {"drum", "heap"})
    for (const auto& name : preset_names()) {
      auto q = preset(s, name);
      ASSERT_TRUE(q.has_value());
      EXPECT_TRUE(validate(*q).empty()) << name << ": " << validate(*q).front().pointer;
      use_model(*q, GrainModel::sphere);
      EXPECT_TRUE(validate(*q).empty()) << name << " sphere: " << validate(*q).front().pointer;
    }
  EXPECT_FALSE(preset("drum", "nope").has_value());
}

TEST(Params, GetSetRoundTripForEveryEntry) {
  for (const char* s : {"drum", "heap"}) {
    ScenarioParams p = *preset(s, "quick");
    for (const auto& i : parameter_table(s)) {
      const ParamValue v = get_param(p, i);
      ScenarioParams q = p;
      set_param(q, i, v);
      EXPECT_EQ(get_param(q, i), v) << i.pointer;
    }
  }
  ScenarioParams p = drum();
  set_param(p, info("drum", "/grains/model"), std::string("sphere"));
  EXPECT_EQ(p.grains.model, GrainModel::sphere);
  set_param(p, info("drum", "/drum/omega"), std::int64_t{1});  // integers accepted for numbers
  EXPECT_EQ(drum_spec(p).omega, 1.0);
  EXPECT_THROW(set_param(p, info("drum", "/grains/model"), std::string("cube")), std::invalid_argument);
  EXPECT_THROW(set_param(p, info("drum", "/drum/omega"), std::string("fast")), std::invalid_argument);
}

TEST(Params, BoundsNameThePointer) {
  ScenarioParams p = drum();
  drum_spec(p).omega = -1.0;
  p.material.mu = 11.0;
  p.grains.count = 0;
  const auto e = validate(p);
  EXPECT_TRUE(names(e, "/drum/omega"));
  EXPECT_TRUE(names(e, "/material/mu"));
  EXPECT_TRUE(names(e, "/grains/count"));
  for (const auto& f : e) EXPECT_NE(f.message.find("accepted"), std::string::npos) << f.pointer;
}

TEST(Params, CrossFieldRules) {
  {  // size distribution must stay above zero and be ordered
    auto p = drum();
    p.grains.size_min = 0.0;
    EXPECT_TRUE(names(validate(p), "/grains/size_min"));
    p = drum();
    p.grains.size_min = 3.5;
    EXPECT_TRUE(names(validate(p), "/grains/size_min"));
    p = drum();
    p.grains.size_max = 2.5;
    EXPECT_TRUE(names(validate(p), "/grains/size_max"));
  }
  {  // composite needs L/r > 2
    auto p = drum();
    p.grains.L_over_r = 2.0;
    EXPECT_TRUE(names(validate(p), "/grains/L_over_r"));
  }
  {  // friction only for spheres
    auto p = drum();
    p.grains.friction = granular::engine::FrictionModel::haff_werner;
    EXPECT_TRUE(names(validate(p), "/grains/friction"));
    use_model(p, GrainModel::sphere);
    EXPECT_TRUE(validate(p).empty());
    p.grains.fixed_mass = true;
    EXPECT_TRUE(names(validate(p), "/grains/fixed_mass"));
  }
  {  // no duration: the steady-state protocol, which needs omega > 0; revolutions need omega > 0
    auto p = drum();
    p.duration.sim_time = 0.0, p.duration.revolutions = 0.0;
    EXPECT_TRUE(validate(p).empty());
    drum_spec(p).omega = 0.0;
    EXPECT_TRUE(names(validate(p), "/duration/sim_time"));
    p.duration.revolutions = 1.0;
    EXPECT_TRUE(names(validate(p), "/drum/omega"));
    drum_spec(p).omega = 0.01;
    EXPECT_TRUE(validate(p).empty());
  }
  {  // the literal damping law injects energy on unloading: not with implicit_damping
    auto p = drum();
    p.material.normal_law = "linear_literal_damping";
    EXPECT_TRUE(validate(p).empty());
    p.integrator.scheme = granular::engine::Scheme::implicit_damping;
    EXPECT_TRUE(names(validate(p), "/material/normal_law"));
  }
  {  // heap: a platform must hold a few grains; a heap needs no duration
    ScenarioParams p;
    p.scenario = "heap";
    EXPECT_TRUE(validate(p).empty());
    heap_spec(p).platform_length = 5.0;
    EXPECT_TRUE(names(validate(p), "/heap/platform_length"));
  }
  {  // a tolerance replaces dt, it does not combine with it; below 1e-6 the model is extrapolated
    auto p = drum();
    p.integrator.tolerance = 1e-3;
    EXPECT_TRUE(validate(p).empty());
    p.integrator.dt = 1e-4;
    EXPECT_TRUE(names(validate(p), "/integrator/tolerance"));
    p.integrator.dt = 0.0;
    p.integrator.tolerance = 1e-8;
    EXPECT_TRUE(names(validate(p), "/integrator/tolerance"));
  }
  {  // shape value above S_m is impossible
    auto p = drum();
    p.grains.shape = 0.3;
    EXPECT_TRUE(names(validate(p), "/grains/shape"));
    p.grains.shape = 0.2;
    EXPECT_TRUE(validate(p).empty());
  }
}

TEST(Params, NamesAndObservables) {
  ASSERT_NE(find_scene("drum"), nullptr);
  ASSERT_NE(find_scene("heap"), nullptr);
  EXPECT_EQ(find_scene("drum")->name(), "drum");
  EXPECT_EQ(find_scene("heap")->name(), "heap");
  EXPECT_EQ(find_scene("nope"), nullptr);
  std::set<std::string> d;
  for (const auto& o : observables("drum")) d.insert(o.name);
  EXPECT_EQ(d, (std::set<std::string>{"theta", "v_bar", "kinetic_energy", "contacts"}));
  std::set<std::string> h;
  for (const auto& o : observables("heap")) h.insert(o.name);
  EXPECT_TRUE(h.count("heap_mass") && h.count("grains_on_platform") && h.count("phi"));
  EXPECT_FALSE(preset_description("drum", "quick").empty());
}
