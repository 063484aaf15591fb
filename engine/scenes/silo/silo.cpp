// The silo scene's descriptor: its parameters, presets, rules, observables and events, and
// the hooks that build, restore and estimate its runs (silo_state.cpp).
#include <algorithm>
#include <cmath>

#include "silo/silo_state.hpp"

namespace granular::scenes {
namespace {

class SiloScene final : public SceneOf<SiloState> {
 public:
  std::string_view name() const override { return "silo"; }

  std::vector<ParamEntry> parameters() const override {
    std::vector<ParamEntry> t;
    t.push_back(number_param("/silo/width", "L", 1.0, 1e5, "inner width W of the silo between its side walls",
                             [](ScenarioParams& p) -> double& { return silo_spec(p).width; }));
    t.push_back(number_param("/silo/orifice", "L", 0.0, 1e5,
                             "clear width D_o of the orifice in the middle of the flat floor (between the rim "
                             "spheres, on their centre line)",
                             [](ScenarioParams& p) -> double& { return silo_spec(p).orifice; }));
    t.push_back(number_param("/silo/wall_size_sd", "", 0.0, 0.45,
                             "relative standard deviation of the wall sphere radii (their mean is the mean grain "
                             "size, truncated at +-2 sd)",
                             [](ScenarioParams& p) -> double& { return silo_spec(p).wall_size_sd; }));
    t.push_back(number_param("/silo/fill_rate", "1/T", 0.0, 1e6,
                             "grains rained in per T onto the closed floor; 0 = one layer (W/d grains) every two "
                             "grain-fall times sqrt(d/g)",
                             [](ScenarioParams& p) -> double& { return silo_spec(p).fill_rate; }));
    t.push_back(number_param("/silo/settle_max_time", "T", 0.0, 1e6,
                             "the gate under the orifice opens at the latest this long after the last grain is in",
                             [](ScenarioParams& p) -> double& { return silo_spec(p).settle_max_time; }));
    t.push_back(number_param("/silo/settle_ke_per_grain", "M L^2/T^2", 0.0, 1e9,
                             "the gate opens early once the kinetic energy per grain is below this; 0 = always "
                             "wait settle_max_time",
                             [](ScenarioParams& p) -> double& { return silo_spec(p).settle_ke_per_grain; }));
    t.push_back(boolean_param("/silo/recycle",
                              "grains that fell out are put back on top (a steady discharge); false = the silo drains",
                              [](ScenarioParams& p) -> bool& { return silo_spec(p).recycle; }));
    t.push_back(number_param("/silo/clog_time", "T", 1e-3, 1e6,
                             "no grain leaving for longer than this is a clog (event clog)",
                             [](ScenarioParams& p) -> double& { return silo_spec(p).clog_time; }));
    t.push_back(boolean_param("/silo/end_on_clog",
                              "a clog ends the run; false = it goes on (a restart is event flow_resumed)",
                              [](ScenarioParams& p) -> bool& { return silo_spec(p).end_on_clog; }));
    t.push_back(number_param("/silo/transient", "T", 0.0, 1e6,
                             "the steady flow-rate window starts this long after the gate opens",
                             [](ScenarioParams& p) -> double& { return silo_spec(p).transient; }));
    t.push_back(integer_param("/silo/blocks", "", 2, 1e4,
                              "equal blocks of the window whose rates give the flow rate's error (their standard "
                              "deviation over sqrt(blocks))",
                              [](ScenarioParams& p) -> std::int64_t& { return silo_spec(p).blocks; }));
    return t;
  }

  WallEstimate walls(const ScenarioParams& p) const override {
    // Touching spheres of mean radius r: the floor from the orifice's rims to the side
    // walls, two side columns as tall as the fill makes them (silo_wall_top), the gate.
    const auto& s = silo_spec(p);
    const double r = std::max(p.grains.size_mean, 1e-300);
    const double floor = std::max(0.0, s.width - s.orifice) / (2.0 * r) + 2.0;
    const double sides = 2.0 * (silo_wall_top(p) / (2.0 * r) + 2.0);
    const double gate = std::ceil(s.orifice / (2.0 * r));
    return {floor + sides + gate, sides > floor ? "/grains/count" : "/silo/width"};
  }

  std::string describe(std::string_view pointer) const override {
    if (pointer == "/grains/count") return "number of grains, rained into the silo with its orifice closed";
    if (pointer == "/duration/sim_time")
      return "discharge time after the gate opens; 0 = until the silo drains or clogs (recycle false only)";
    return {};
  }

  bool apply_preset(std::string_view name, ScenarioParams& p) const override {
    auto& s = silo_spec(p);
    if (name == "paper") {
      // The paper has no silo: its grains and material in a silo as wide as its drum, a bed
      // about as deep as the drum's (600 composite grains, ~40 L).
      p.grains.count = 600;
      s.width = 260.0;
      s.orifice = 30.0;
      p.duration.sim_time = 50.0;
      return true;
    }
    if (name == "quick") {
      // Stiffer contacts than the quick drum (Y = alpha = 1e5, not 1e4): in a bed 40-100 L
      // deep a composite grain's corner sphere is pressed past the 0.8 overlap limit at 1e4,
      // and at 4e4 the discharge reached 0.61 (docs/scenes.md, "Silo"). dt is set by the
      // damping, so it costs no steps.
      p.material.Y = 1e5;
      p.material.alpha = 1e5;
      p.grains.count = 400;
      s.width = 80.0;
      s.orifice = 24.0;  // 8 L: composite grains clog at 16 (docs/scenes.md)
      s.settle_max_time = 5.0;
      p.duration.sim_time = 40.0;
      return true;
    }
    return false;
  }

  std::string preset_description(std::string_view name) const override {
    if (name == "paper") return "silo: 600 grains in W = 260, D_o = 30, 50 T of discharge (the paper has no silo)";
    if (name == "quick")
      return "silo: 400 grains in W = 80, D_o = 24, 40 T of discharge; Y = alpha = 1e5 (a deep bed, see "
             "docs/scenes.md)";
    return {};
  }

  void validate(const ScenarioParams& p, std::vector<FieldError>& errors) const override {
    const auto& s = silo_spec(p);
    const auto& g = p.grains;
    if (!(p.material.g > 0.0)) errors.push_back({"/material/g", "a silo discharges under gravity; accepted: g > 0"});
    if (!(s.orifice > 0.0)) errors.push_back({"/silo/orifice", "accepted: > 0"});
    const double wall_max = g.size_mean * (1.0 + 2.0 * s.wall_size_sd);
    const double floor_min = 4.0 * wall_max;  // each side of the orifice: at least two wall spheres
    if (s.width - s.orifice < 2.0 * floor_min)
      errors.push_back({"/silo/orifice", "is " + fmt_num(s.orifice) + " in a silo of width " + fmt_num(s.width) +
                                             "; accepted: at most width - " + fmt_num(2.0 * floor_min) +
                                             " L (a floor on each side)"});
    if (s.width < 4.0 * bound_radius(g, g.size_max))
      errors.push_back({"/silo/width", "is " + fmt_num(s.width) + "; accepted: >= 4 x the largest grain's radius = " +
                                           fmt_num(4.0 * bound_radius(g, g.size_max)) + " L"});
    if (s.recycle && !(p.duration.sim_time > 0.0))
      errors.push_back({"/duration/sim_time", "a recycling silo never drains: give the discharge time, sim_time > 0"});
    if (p.duration.sim_time > 0.0 && s.transient >= p.duration.sim_time)
      errors.push_back({"/silo/transient", "is " + fmt_num(s.transient) + " >= duration.sim_time " +
                                               fmt_num(p.duration.sim_time) + ": no steady window is left"});
  }

  std::vector<ObservableInfo> observables() const override {
    return {
        {"discharged_mass", "M", "mass of the grains that left through the orifice since the gate opened"},
        {"flow_rate", "M/T", "mass that left in the last sampling interval over its length"},
        {"grains_in_silo", "", "grains with their centre above the floor"},
        {"kinetic_energy", "M L^2/T^2", "translational plus rotational kinetic energy of the grains"},
        {"contacts", "", "contacts between different grains or with walls"},
    };
  }

  std::vector<EventTypeInfo> event_types() const override {
    return {
        {"gate_opened", "the fill has settled and the gate under the orifice opens", {"grains"}},
        {"clog", "no grain has left for clog_time: an arch blocks the orifice", {"last_discharge", "discharged_mass", "grains_discharged"}},
        {"flow_resumed", "grains leave again after a clog (end_on_clog false)", {"clog_duration"}},
        {"drained", "the flow stopped with no grain left over the orifice (recycle false)", {"grains", "discharged_mass"}},
    };
  }

  void configure(const ScenarioParams&, engine::SimulationConfig& c) const override { c.effects.moving_walls = true; }
};

}  // namespace

const Scene& silo_scene() {
  static const SiloScene scene;
  return scene;
}

}  // namespace granular::scenes
