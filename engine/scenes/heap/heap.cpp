// The heap scene's descriptor: its parameters, presets, rules, observables and events, and
// the hooks that build, restore and estimate its runs (heap_state.cpp).
#include <algorithm>

#include "granular/scenes/checkpoint_v2.hpp"
#include "heap/heap_state.hpp"

namespace granular::scenes {
namespace {

class HeapScene final : public SceneOf<HeapState> {
 public:
  HeapScene()
      : SceneOf({
            .name = "heap",
            .parameters = {
                {"/heap/platform_length", "L", 0.0, 1e6, own<&HeapSpec::platform_length>(), "length P of the rough platform; grains leaving it are removed and counted; 0 = unbounded plane"},
                {"/heap/v_max", "L/T", 1e-9, 1e3, own<&HeapSpec::v_max>(), "the next grain drops when the maximum grain speed is below v_max"},
                {"/heap/drop_height", "L", 0.0, 1e5, own<&HeapSpec::drop_height>(), "gap between the heap top and the lowest point of a dropped grain"},
                {"/heap/max_wait", "T", 1e-6, 1e6, own<&HeapSpec::max_wait>(), "drop the next grain anyway after this long since the last drop"},
                wall_size_sd_row("/heap/wall_size_sd", own<&HeapSpec::wall_size_sd>(), "the radii of the plane's fixed spheres"),
                {"/heap/avalanche_quiet", "", 0.0, 1e6, own<&HeapSpec::avalanche_quiet>(), "quiet interval that ends an avalanche, in grain-fall times sqrt(w/g) (w = L, or 2R, of the mean grain): grain losses further apart than this are separate avalanches"},
            },
            .observables = {
                {"heap_mass", "M", "mass m_h of the grains above the platform"},
                {"grains_on_platform", "", "number of grains above the platform"},
                {"phi", "deg", "heap slope Phi from line fits to both flanks, sampled before a drop (at most once per interval)"},
            },
            .event_types = {
                {"avalanche", "grains lost over the platform edges with no quiet interval between them",
                 {"size_grains", "mass", "end_time"}},
            },
        }) {}

  WallEstimate walls(const ScenarioParams& p) const override {
    // One floor of touching spheres of mean radius r along the platform (or the unbounded
    // plane's stand-in length).
    const auto& h = heap_spec(p);
    const double r = std::max(p.grains.size_mean, 1e-300);
    const double length = h.platform_length > 0 ? h.platform_length : unbounded_plane_length(p.grains);
    return {length / (2.0 * r) + 2.0, "/heap/platform_length"};
  }

  std::vector<std::pair<std::string, std::string>> descriptions() const override {
    return {{"/grains/count", "number of grains, dropped one at a time"},
            {"/duration/sim_time", "cap on the simulated time (0 = until every grain is dropped and at rest)"}};
  }

  ScenePresets presets() const override {
    // paper: P = 820 at Phi ~ 23 deg holds about 7000 grains of L ~ N(3,1) before grains spill over.
    return {.paper = {"heap: P = 820, 10000 grains dropped, v_max = 0.05", {{"/grains/count", 10000.0}}},
            .quick = {"heap: 120 grains onto P = 80, dropped from 0.5 L when slower than 0.5 L/T",
                      {{"/grains/count", 120.0}, {"/heap/platform_length", 80.0}, {"/heap/drop_height", 0.5},
                       {"/heap/v_max", 0.5}, {"/heap/max_wait", 2.0}}}};
  }

  void validate(const ScenarioParams& p, std::vector<FieldError>& errors) const override {
    const auto& h = heap_spec(p);
    const double size_max = p.grains.size_max;
    if (h.platform_length > 0.0 && h.platform_length < 4.0 * size_max)
      errors.push_back({"/heap/platform_length", "is " + fmt_num(h.platform_length, 10) +
                                                     "; accepted: 0 (unbounded) or >= 4 size_max = " +
                                                     fmt_num(4.0 * size_max, 10) + " L"});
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

const Scene& heap_scene() { return scene_instance<HeapScene>(); }

}  // namespace granular::scenes
