// The drum scene's descriptor: its parameters, presets, rules, observables and events, and
// the hooks that build, restore and estimate its runs (drum_state.cpp).
#include <algorithm>
#include <cmath>
#include <numbers>

#include "drum/drum_state.hpp"
#include "granular/scenes/checkpoint_v2.hpp"

namespace granular::scenes {
namespace {

class DrumScene final : public SceneOf<DrumState> {
 public:
  DrumScene()
      : SceneOf({
            .name = "drum",
            .parameters = {
                {"/drum/diameter", "L", 1.0, 1e5, own<&DrumSpec::diameter>(), "inner diameter D of the drum (the innermost points of the wall spheres)"},
                {"/drum/omega", "1/T", 0.0, 100.0, own<&DrumSpec::omega>(), "angular velocity Omega of the clockwise rotation (magnitude)"},
                wall_size_sd_row("/drum/wall_size_sd", own<&DrumSpec::wall_size_sd>()),
                {"/drum/settle_max_time", "T", 0.0, 1e6, own<&DrumSpec::settle_max_time>(), "grains are poured row by row (the drum at rest); settling ends at the latest this long after the last row"},
                {"/drum/settle_ke_per_grain", "M L^2/T^2", 0.0, 1e6, own<&DrumSpec::settle_ke_per_grain>(), "settling ends early once the kinetic energy per grain is below this (and the last row has had its fall time); 0 = always settle for settle_max_time"},
                {"/duration/revolutions", "", 0.0, 1e6, at<&ScenarioParams::duration, &DurationSpec::revolutions>(), "drum: rotation in revolutions after settling (used when sim_time is 0)"},
                {"/duration/revolutions_after_transient", "", 0.01, 1e4, own<&DrumSpec::revolutions_after_transient>(), "drum without sim_time and revolutions: revolutions turned after the transient ends (the first one-revolution window of Theta without drift after its first fall, docs/scenes.md); the summary's statistics are taken over them"},
                {"/duration/max_revolutions", "", 0.01, 1e6, own<&DrumSpec::max_revolutions>(), "drum without sim_time and revolutions: the rotation stops after this many revolutions even if the transient has not ended (the dry run's estimate counts all of them)"},
            },
            .observables = {
                {"theta", "deg", "slope Theta: angle between gravity and the line from the drum centre to the grains' "
                    "centre of mass, positive towards the side the clockwise drum lifts"},
                {"v_bar", "L/T", "mean speed of the grains in the surface layer (docs/scenes.md)"},
            },
            .event_types = {
                {"rotation_started", "the drum has settled and starts turning", {"omega"}},
            },
        }) {}

  WallEstimate walls(const ScenarioParams& p) const override {
    // One ring of touching spheres of mean radius r with their centres on D/2 + r.
    const double r = std::max(p.grains.size_mean, 1e-300), D = drum_spec(p).diameter;
    return {std::numbers::pi * (D + 2.0 * r) / (2.0 * r) + 1.0, "/drum/diameter"};
  }

  std::vector<std::pair<std::string, std::string>> descriptions() const override {
    return {{"/grains/count", "number of grains, poured in rows into the drum at rest"},
            {"/duration/sim_time", "rotation time after settling; 0 = use revolutions, and with both 0 the steady-state protocol"}};
  }

  ScenePresets presets() const override {
    // Neither sets a duration: both turn by the steady-state protocol.
    return {.paper = {"drum: D = 260, 1000 grains, Omega = 0.002, turned until steady, then one revolution", {}},
            .quick = {"drum: 100 grains in D = 80 (Omega/sqrt(g/D) kept, the fill about the paper's 30 %); gives up "
                      "D/L, the grain count and the damping-to-stiffness ratio (see docs/scenes.md); turned until "
                      "steady, then one revolution",
                      {// 100 grains fill the drum to about the paper's 30 % (1000 grains in D = 260).
                       {"/grains/count", 100.0},
                       {"/drum/diameter", 80.0},
                       // Omega / sqrt(g/D) kept at the paper's 0.002 / sqrt(9.81/260) = 0.0103.
                       {"/drum/omega", 0.002 * std::sqrt(260.0 / 80.0)},
                       {"/drum/settle_max_time", 10.0}}}};
  }

  void validate(const ScenarioParams& p, std::vector<FieldError>& errors) const override {
    const auto& d = drum_spec(p);
    const auto& g = p.grains;
    const bool protocol = DrumState::protocol(p);
    if (protocol && !(d.omega > 0.0))
      errors.push_back({"/duration/sim_time", "a drum at rest needs sim_time > 0 (without sim_time and revolutions "
                                              "the drum turns until its steady state, which needs omega > 0)"});
    if (p.duration.sim_time == 0.0 && p.duration.revolutions > 0.0 && !(d.omega > 0.0))
      errors.push_back({"/drum/omega", "revolutions need omega > 0; give sim_time instead for a drum at rest"});
    if (protocol && d.max_revolutions < d.revolutions_after_transient)
      errors.push_back({"/duration/max_revolutions", "is " + fmt_num(d.max_revolutions, 10) +
                                                         "; accepted: >= revolutions_after_transient = " +
                                                         fmt_num(d.revolutions_after_transient, 10)});
    if (protocol && d.omega > 0.0) {
      // The stationarity test needs samples in each of its 8 blocks of 1/8 revolution.
      const auto rule = DrumState::stationarity_rule(p);
      const double most = rule.window / rule.blocks / static_cast<double>(rule.min_block_samples);
      if (p.sampling.interval > most)
        errors.push_back({"/sampling/interval", "is " + fmt_num(p.sampling.interval, 10) +
                                                    "; the steady-state protocol needs 4 samples per block of 1/8 "
                                                    "revolution: accepted <= " + fmt_num(most, 6) + " T"});
    }
    const double wall_mean = g.size_mean;
    if (d.diameter < 4.0 * (g.size_max + wall_mean))
      errors.push_back({"/drum/diameter", "is " + fmt_num(d.diameter, 10) + "; accepted: >= 4 (size_max + size_mean) = " +
                                              fmt_num(4.0 * (g.size_max + wall_mean), 10) + " L"});
    // Whether the grains fit, as an area bound (no placement): build() puts every grain in
    // its own square of side 2 half_extent(size), the squares disjoint and inside the disk
    // of radius D/2 - gap (rows within the chord at their far edge). So fitting needs
    // count (2 half_extent(size_lo))^2 <= pi (D/2 - gap)^2, size_lo the smallest size drawn:
    // a packing fraction of at most 1 for those squares. A request refused here cannot fit;
    // one that passes may still not fit its drawn sizes, which build() checks exactly.
    const double gap = 0.02 * g.size_mean, R_in = d.diameter / 2 - gap;
    const double side = 2 * half_extent(g, g.size_sd > 0.0 ? g.size_min : g.size_mean);
    const double most = R_in > 0 ? std::floor(std::numbers::pi * R_in * R_in / (side * side)) : 0.0;
    if (static_cast<double>(g.count) > most)
      errors.push_back({"/grains/count", "is " + std::to_string(g.count) + "; at most " + fmt_num(most, 10) +
                                             " grains fit in a drum of diameter " + fmt_num(d.diameter) +
                                             " when placed without overlap (by area); accepted: fewer grains or a "
                                             "larger /drum/diameter"});
  }

  void configure(const ScenarioParams&, engine::SimulationConfig& c) const override { c.effects.moving_walls = true; }

  std::unique_ptr<SceneState> restore_v2(const LegacyCheckpointV2& v) const override {
    auto s = std::make_unique<DrumState>();
    s->phase_ = v.phase == LegacyCheckpointV2::settling ? DrumState::Phase::settling : DrumState::Phase::rotating;
    s->wall_motion = v.wall_motion, s->settle_min_time = v.settle_min_time;
    s->rotate_start = v.rotate_start, s->rotate_end = v.rotate_end;
    s->pending_sizes = v.pending_sizes, s->next_pending = v.next_pending;
    s->last_insert = v.last_insert, s->row_wait = v.row_wait;
    s->theta_t = v.theta_t, s->theta_v = v.theta_v, s->vbar_v = v.vbar_v;
    return s;
  }
};

}  // namespace

const Scene& drum_scene() { return scene_instance<DrumScene>(); }

}  // namespace granular::scenes
