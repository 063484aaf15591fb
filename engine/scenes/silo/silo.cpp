// The silo scene's descriptor: its parameters, presets, rules, observables and events, and
// the hooks that build, restore and estimate its runs (silo_state.cpp).
#include <algorithm>
#include <cmath>

#include "silo/silo_state.hpp"

namespace granular::scenes {
namespace {

class SiloScene final : public SceneOf<SiloState> {
 public:
  SiloScene()
      : SceneOf({
            .name = "silo",
            .parameters = {
                {"/silo/width", "L", 1.0, 1e5, own<&SiloSpec::width>(), "inner width W of the silo between its side walls"},
                {"/silo/orifice", "L", 0.0, 1e5, own<&SiloSpec::orifice>(), "clear width D_o of the orifice in the middle of the flat floor (between the rim spheres, on their centre line)"},
                wall_size_sd_row("/silo/wall_size_sd", own<&SiloSpec::wall_size_sd>()),
                {"/silo/fill_rate", "1/T", 0.0, 1e6, own<&SiloSpec::fill_rate>(), "grains rained in per T onto the closed floor; 0 = one layer (W/d grains) every two grain-fall times sqrt(d/g)"},
                {"/silo/settle_max_time", "T", 0.0, 1e6, own<&SiloSpec::settle_max_time>(), "the gate under the orifice opens at the latest this long after the last grain is in"},
                {"/silo/settle_ke_per_grain", "M L^2/T^2", 0.0, 1e9, own<&SiloSpec::settle_ke_per_grain>(), "the gate opens early once the kinetic energy per grain is below this; 0 = always wait settle_max_time"},
                {"/silo/recycle", "", 0, 1, own<&SiloSpec::recycle>(), "grains that fell out are put back on top (a steady discharge); false = the silo drains"},
                {"/silo/clog_time", "T", 1e-3, 1e6, own<&SiloSpec::clog_time>(), "no grain leaving for longer than this is a clog (event clog)"},
                {"/silo/end_on_clog", "", 0, 1, own<&SiloSpec::end_on_clog>(), "a clog ends the run; false = it goes on (a restart is event flow_resumed)"},
                {"/silo/transient", "T", 0.0, 1e6, own<&SiloSpec::transient>(), "the steady flow-rate window starts this long after the gate opens"},
                {"/silo/blocks", "", 2, 1e4, own<&SiloSpec::blocks>(), "equal blocks of the window whose rates give the flow rate's error (their standard deviation over sqrt(blocks))"},
            },
            .observables = {
                {"discharged_mass", "M", "mass of the grains that left through the orifice since the gate opened"},
                {"flow_rate", "M/T", "mass that left in the last sampling interval over its length"},
                {"grains_in_silo", "", "grains with their centre above the floor"},
            },
            .event_types = {
                {"gate_opened", "the fill has settled and the gate under the orifice opens", {"grains"}},
                {"clog", "no grain has left for clog_time: an arch blocks the orifice", {"last_discharge", "discharged_mass", "grains_discharged"}},
                {"flow_resumed", "grains leave again after a clog (end_on_clog false)", {"clog_duration"}},
                {"drained", "the flow stopped with no grain left over the orifice (recycle false)", {"grains", "discharged_mass"}},
            },
        }) {}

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

  std::vector<std::pair<std::string, std::string>> descriptions() const override {
    return {{"/grains/count", "number of grains, rained into the silo with its orifice closed"},
            {"/duration/sim_time",
             "discharge time after the gate opens; 0 = until the silo drains or clogs (recycle false only)"}};
  }

  ScenePresets presets() const override {
    // paper: the paper has no silo: its grains and material in a silo as wide as its drum, a
    // bed about as deep as the drum's (600 composite grains, ~40 L).
    // quick: stiffer contacts than the quick drum (Y = alpha = 1e5, not 1e4): in a bed 40-100 L
    // deep a composite grain's corner sphere is pressed past the 0.8 overlap limit at 1e4,
    // and at 4e4 the discharge reached 0.61 (docs/scenes.md, "Silo"). dt is set by the
    // damping, so it costs no steps. D_o = 8 L: composite grains clog at 16 (docs/scenes.md).
    return {.paper = {"silo: 600 grains in W = 260, D_o = 30, 50 T of discharge (the paper has no silo)",
                      {{"/grains/count", 600.0}, {"/silo/width", 260.0}, {"/silo/orifice", 30.0},
                       {"/duration/sim_time", 50.0}}},
            .quick = {"silo: 400 grains in W = 80, D_o = 24, 40 T of discharge; Y = alpha = 1e5 (a deep bed, see "
                      "docs/scenes.md)",
                      {{"/material/Y", 1e5}, {"/material/alpha", 1e5}, {"/grains/count", 400.0},
                       {"/silo/width", 80.0}, {"/silo/orifice", 24.0}, {"/silo/settle_max_time", 5.0},
                       {"/duration/sim_time", 40.0}}}};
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

  void configure(const ScenarioParams&, engine::SimulationConfig& c) const override { c.effects.moving_walls = true; }
};

}  // namespace

const Scene& silo_scene() { return scene_instance<SiloScene>(); }

}  // namespace granular::scenes
