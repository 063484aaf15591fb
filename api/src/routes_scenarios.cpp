// GET /scenarios and GET /scenarios/{name}: every parameter, preset and observable of a
// scenario from the scene's schema.
#include "routes.hpp"

#include "granular/engine/stability_region.hpp"
#include "granular/scenes/scene.hpp"

namespace granular::api::detail {
namespace {

std::string param_type_name(scenes::ParamType t) {
  switch (t) {
    case scenes::ParamType::number: return "number";
    case scenes::ParamType::integer: return "integer";
    case scenes::ParamType::boolean: return "boolean";
    case scenes::ParamType::choice: return "choice";
    case scenes::ParamType::text: return "text";
  }
  return "text";
}

json value_json(const scenes::ParamValue& v) {
  return std::visit([](const auto& x) { return json(x); }, v);
}

// What each scheme's automatic dt and dt_limit mean: the measured stable region, or for the
// schemes with no strictly stable region a stated growth per step (docs/stability.md).
json integrators_json() {
  json list = json::array();
  for (const auto& v : engine::scheme_variants()) {
    const auto policy = engine::region_policy(v.scheme, v.corrector);
    list.push_back({{"name", v.name},
                    {"scheme", engine::scheme_name(v.scheme)},
                    {"corrector", v.corrector == engine::Corrector::velocity_dependent ? "velocity_dependent" : "position_only"},
                    {"strictly_stable", policy.strictly_stable},
                    {"enforced_spectral_radius_max", 1.0 + policy.rho_tolerance},
                    {"growth_per_step_max", policy.strictly_stable ? 0.0 : policy.rho_tolerance},
                    {"default_safety", engine::scheme_limits(v.scheme, v.corrector).default_safety}});
  }
  return list;
}

json scenario_json(const std::string& s) {
  const scenes::ScenarioParams defaults = scenes::default_params(s);
  json params = json::array();
  for (const auto& info : scenes::parameter_table(s)) {
    json p = {{"pointer", info.pointer},
              {"type", param_type_name(info.type)},
              {"unit", info.unit},
              {"description", info.description},
              {"default", value_json(scenes::get_param(defaults, info))}};
    if (info.type == scenes::ParamType::number || info.type == scenes::ParamType::integer) {
      p["min"] = info.min;
      p["max"] = info.max;
    }
    if (!info.choices.empty()) p["choices"] = info.choices;
    params.push_back(std::move(p));
  }
  json presets = json::array();
  for (const auto& name : scenes::preset_names()) {
    const auto pr = scenes::preset(s, name);
    if (!pr) continue;
    json values = json::object();
    for (const auto& info : scenes::parameter_table(s)) {
      const auto a = scenes::get_param(*pr, info), b = scenes::get_param(defaults, info);
      if (a != b) values[info.pointer] = value_json(a);
    }
    presets.push_back({{"name", name}, {"description", scenes::preset_description(s, name)}, {"overrides", values}});
  }
  // What each grain model gets by default (scenes::use_model, applied under the fields given):
  // every field whose value depends on the model, per model, and the size distribution in
  // full (its sd too, though both models have 1) with a sentence saying it.
  json models = json::array();
  {
    std::vector<scenes::ScenarioParams> by_model;
    for (const auto m : {scenes::GrainModel::composite, scenes::GrainModel::sphere}) {
      by_model.push_back(defaults);
      scenes::use_model(by_model.back(), m);
    }
    std::vector<const scenes::ParamInfo*> varying;
    for (const auto& info : scenes::parameter_table(s))
      if (scenes::get_param(by_model[0], info) != scenes::get_param(by_model[1], info) || info.pointer == "/grains/friction" ||
          info.pointer == "/grains/size_sd")
        varying.push_back(&info);
    for (const auto& q : by_model) {
      json values = json::object();
      for (const auto* info : varying) values[info->pointer] = value_json(scenes::get_param(q, *info));
      const bool sphere = q.grains.model == scenes::GrainModel::sphere;
      const auto& g = q.grains;
      const std::string what = std::string(sphere ? "spheres of radius R" : "composite grains of side L") + " ~ N(" +
                               scenes::fmt_num(g.size_mean, 6) + ", " + scenes::fmt_num(g.size_sd, 6) + ") truncated to [" + scenes::fmt_num(g.size_min, 6) +
                               ", " + scenes::fmt_num(g.size_max, 6) + "] (unit: L), friction " +
                               std::string(engine::friction_name(g.friction)) +
                               (sphere ? " (the paper's spheres)" : " (no tangential law: their friction is their shape)");
      models.push_back({{"name", sphere ? "sphere" : "composite"}, {"description", what}, {"defaults", values}});
    }
  }
  json obs = json::array();
  for (const auto& o : scenes::observables(s))
    obs.push_back({{"name", o.name}, {"unit", o.unit}, {"description", o.description}});
  // The scene's domain events and their payload fields (the web page plots them, e.g. a heap's avalanches).
  json events = json::array();
  for (const auto& e : scenes::event_types(s))
    events.push_back({{"type", e.type}, {"description", e.description}, {"fields", e.fields}});
  return {{"name", s},
          {"parameters", params},
          {"presets", presets},
          {"models", models},
          {"observables", obs},
          {"events", events},
          {"integrators", integrators_json()},
          {"fixed", {{"/scenario", "scenario name"}, {"/preset", "preset name, applied before your fields"},
                     {"/seed", "random seed (non-negative integer)"}}}};
}

}  // namespace

void add_scenario_routes(Router& router, const RouteContext&) {
  router.add("GET", "/scenarios", [](const Request& req, Response& res, const PathParams&) {
    if (!check_query(req, res, {})) return;
    json list = json::array();
    for (const auto& s : scenes::scene_names()) list.push_back(scenario_json(s));
    send_json(res, 200, {{"scenarios", list}});
  });

  router.add("GET", "/scenarios/{name}", [](const Request& req, Response& res, const PathParams& p) {
    if (!check_query(req, res, {})) return;
    if (!scenes::find_scene(p[0]))
      return param_problem(res, 404, "name", "no such scenario; known: " + join_names(scenes::scene_names()));
    send_json(res, 200, scenario_json(p[0]));
  });
}

}  // namespace granular::api::detail
