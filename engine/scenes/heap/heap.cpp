// The heap scene's descriptor: its parameters, presets, rules, observables and events, and
// the hooks that build, restore and estimate its runs (heap_state.cpp).
#include <algorithm>

#include "granular/scenes/checkpoint_v2.hpp"
#include "heap/heap_state.hpp"

namespace granular::scenes {
namespace {

class HeapScene final : public SceneOf<HeapState> {
 public:
  std::string_view name() const override { return "heap"; }

  std::vector<ParamEntry> parameters() const override {
    std::vector<ParamEntry> t;
    t.push_back(number_param("/heap/platform_length", "L", 0.0, 1e6,
                             "length P of the rough platform; grains leaving it are removed and counted; "
                             "0 = unbounded plane",
                             [](ScenarioParams& p) -> double& { return heap_spec(p).platform_length; }));
    t.push_back(number_param("/heap/v_max", "L/T", 1e-9, 1e3,
                             "the next grain drops when the maximum grain speed is below v_max",
                             [](ScenarioParams& p) -> double& { return heap_spec(p).v_max; }));
    t.push_back(number_param("/heap/drop_height", "L", 0.0, 1e5,
                             "gap between the heap top and the lowest point of a dropped grain",
                             [](ScenarioParams& p) -> double& { return heap_spec(p).drop_height; }));
    t.push_back(number_param("/heap/max_wait", "T", 1e-6, 1e6,
                             "drop the next grain anyway after this long since the last drop",
                             [](ScenarioParams& p) -> double& { return heap_spec(p).max_wait; }));
    t.push_back(number_param("/heap/wall_size_sd", "", 0.0, 0.45,
                             "relative standard deviation of the radii of the plane's fixed spheres (their mean "
                             "is the mean grain size, truncated at +-2 sd)",
                             [](ScenarioParams& p) -> double& { return heap_spec(p).wall_size_sd; }));
    t.push_back(number_param("/heap/avalanche_quiet", "", 0.0, 1e6,
                             "quiet interval that ends an avalanche, in grain-fall times sqrt(w/g) (w = L, or 2R, "
                             "of the mean grain): grain losses further apart than this are separate avalanches",
                             [](ScenarioParams& p) -> double& { return heap_spec(p).avalanche_quiet; }));
    return t;
  }

  WallEstimate walls(const ScenarioParams& p) const override {
    // One floor of touching spheres of mean radius r along the platform (or the unbounded
    // plane's stand-in length).
    const auto& h = heap_spec(p);
    const double r = std::max(p.grains.size_mean, 1e-300);
    const double length = h.platform_length > 0 ? h.platform_length : unbounded_plane_length(p.grains);
    return {length / (2.0 * r) + 2.0, "/heap/platform_length"};
  }

  std::string describe(std::string_view pointer) const override {
    if (pointer == "/grains/count") return "number of grains, dropped one at a time";
    if (pointer == "/duration/sim_time")
      return "cap on the simulated time (0 = until every grain is dropped and at rest)";
    return {};
  }

  bool apply_preset(std::string_view name, ScenarioParams& p) const override {
    auto& h = heap_spec(p);
    if (name == "paper") {
      // P = 820 at Phi ~ 23 deg holds about 7000 grains of L ~ N(3,1) before grains spill over.
      p.grains.count = 10000;
      return true;
    }
    if (name == "quick") {
      p.grains.count = 120;
      h.platform_length = 80.0;
      h.drop_height = 0.5;
      h.v_max = 0.5;
      h.max_wait = 2.0;
      return true;
    }
    return false;
  }

  std::string preset_description(std::string_view name) const override {
    if (name == "paper") return "heap: P = 820, 10000 grains dropped, v_max = 0.05";
    if (name == "quick") return "heap: 120 grains onto P = 80, dropped from 0.5 L when slower than 0.5 L/T";
    return {};
  }

  void validate(const ScenarioParams& p, std::vector<FieldError>& errors) const override {
    const auto& h = heap_spec(p);
    const double size_max = p.grains.size_max;
    if (h.platform_length > 0.0 && h.platform_length < 4.0 * size_max)
      errors.push_back({"/heap/platform_length", "is " + fmt_num(h.platform_length, 10) +
                                                     "; accepted: 0 (unbounded) or >= 4 size_max = " +
                                                     fmt_num(4.0 * size_max, 10) + " L"});
  }

  std::vector<ObservableInfo> observables() const override {
    return {
        {"heap_mass", "M", "mass m_h of the grains above the platform"},
        {"grains_on_platform", "", "number of grains above the platform"},
        {"phi", "deg", "heap slope Phi from line fits to both flanks, sampled before a drop (at most once per interval)"},
        {"kinetic_energy", "M L^2/T^2", "translational plus rotational kinetic energy of the grains"},
        {"contacts", "", "contacts between different grains or with walls"},
    };
  }

  std::vector<EventTypeInfo> event_types() const override {
    return {{"avalanche", "grains lost over the platform edges with no quiet interval between them",
             {"size_grains", "mass", "end_time"}}};
  }

  std::unique_ptr<SceneState> restore_v2(const LegacyCheckpointV2& v) const override {
    auto s = std::make_unique<HeapState>();
    s->plane_lo = v.plane_lo, s->plane_hi = v.plane_hi, s->base_y = v.base_y, s->remove_below = v.remove_below;
    s->dropped = v.dropped, s->removed = v.removed, s->removed_mass = v.removed_mass;
    s->last_drop = v.last_drop, s->min_fall_time = v.min_fall_time;
    s->av = v.av;
    s->avalanche_sizes = v.avalanche_sizes, s->avalanche_masses = v.avalanche_masses;
    s->avalanche_times = v.avalanche_times;
    s->phi_n = v.phi_n, s->phi_deg = v.phi_deg, s->phi_err = v.phi_err, s->next_phi_time = v.next_phi_time;
    return s;
  }
};

}  // namespace

const Scene& heap_scene() {
  static const HeapScene scene;
  return scene;
}

}  // namespace granular::scenes
