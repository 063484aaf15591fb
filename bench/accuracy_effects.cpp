// Cost of each effect on one scene (`granulard bench accuracy --effects`): the same drum of
// 400 spheres (or 72 composite grains (L 2-2.6)) with one effect switched at a time, timed over the
// same steps from the same start, plus the scenes' observable sampling at several intervals.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <random>
#include <sstream>
#include <variant>

#include "accuracy_extra.hpp"
#include "granular/engine/simulation.hpp"
#include "drum/drum.hpp"
#include "granular/scenes/scenario.hpp"

namespace granular::bench::accuracy {

using nlohmann::json;

namespace {

struct EffectCase {
  std::string name, description;
  bool composite = false;
  engine::Effects effects;
  double wall_omega = 0.0;
};

std::vector<EffectCase> effect_cases() {
  using engine::FrictionModel;
  std::vector<EffectCase> c;
  engine::Effects base;
  base.gravity = true;
  c.push_back({"spheres_base", "spheres: gravity and the normal contact only", false, base});
  auto e = base;
  e.rotation = true;
  c.push_back({"spheres_rotation", "+ rotation (angles and spins integrated, no torque)", false, e});
  e.friction = FrictionModel::haff_werner;
  c.push_back({"spheres_haff_werner", "+ rotation + Haff-Werner friction (the paper's)", false, e});
  e.friction = FrictionModel::cundall_strack;
  c.push_back({"spheres_cundall_strack", "+ rotation + Cundall-Strack friction (spring with history)", false, e});
  e = base;
  e.moving_walls = true;
  c.push_back({"spheres_moving_walls_still", "+ moving-wall path switched on, Omega = 0", false, e});
  c.push_back({"spheres_moving_walls", "+ moving walls turning at Omega = 0.5", false, e, 0.5});
  e = base;
  e.springs = true;
  c.push_back({"composite_springs", "composite grains (40 x 5 spheres) with their 8 springs", true, e});
  e.springs = false;
  c.push_back({"composite_no_springs", "the same spheres without the springs", true, e});
  return c;
}

engine::Simulation build(const EffectCase& ec) {
  engine::SimulationConfig cfg;
  cfg.effects = ec.effects;
  cfg.contact.gamma = 20.0;
  cfg.contact.gamma_s = 20.0;
  cfg.spring.gamma_sp = 40.0;
  cfg.integrator.scheme = engine::Scheme::velocity_verlet;
  cfg.integrator.dt = 1e-4;
  // A timing run: the fall of the lower rows may press overlaps past the default r/2 for
  // an instant (composite spheres without springs, a turning wall), which is not what is
  // measured here.
  cfg.health.max_overlap_fraction = 0.95;
  engine::Simulation s(cfg);
  const int motion = s.add_wall_motion({{0.0, 0.0}, 0.0});
  const double R = 30.0, rw = 1.0;
  const int nw = static_cast<int>(std::ceil(std::numbers::pi * R / rw));
  for (int k = 0; k < nw; ++k) {
    const double a = 2.0 * std::numbers::pi * k / nw;
    s.add_wall_sphere({(R + rw) * std::cos(a), (R + rw) * std::sin(a)}, rw, motion);
  }
  std::mt19937_64 rng(11);
  auto u = [&] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  int placed = 0;
  const int want = ec.composite ? 40 : 200;  // the lower rows only: short falls (overlaps < r/2)
  const double pitch = ec.composite ? 5.1 : 2.5;  // composite: bound radius <= 2.49
  for (double y = -R + pitch; y < R - pitch && placed < want; y += pitch)
    for (double x = -R + pitch; x < R - pitch && placed < want; x += pitch) {
      if (std::hypot(x, y) > R - pitch) continue;
      if (ec.composite) {
        const double L = 2.0 + 0.6 * u();
        s.add_composite_grain({x, y}, {0, 0}, L, L / 4.0, 0.3 * u(), 1.0);
      }
      else s.add_sphere_grain({x, y}, {0, 0}, 0.8 + 0.4 * u(), 1.0);
      ++placed;
    }
  if (ec.wall_omega != 0.0) s.set_wall_omega(motion, ec.wall_omega);
  return s;
}

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

json effects_study(bool quick, const Log& log, const std::string& only, long steps_override, long warmup_override) {
  json rows = json::array();
  const std::uint64_t warm = quick ? 15000 : 30000;  // 1.5-3 T: the bed has landed
  const std::uint64_t steps = steps_override > 0 ? static_cast<std::uint64_t>(steps_override) : (quick ? 2000 : 6000);
  const int repeats = quick ? 2 : 5;
  for (const auto& ec : effect_cases()) {
    if (!only.empty() && ec.name != only) continue;
    std::vector<double> t;
    std::size_t spheres = 0, contacts = 0;
    std::vector<std::string> active;
    bool ok = true;
    std::string failure;
    for (int rep = 0; rep < repeats && ok; ++rep) {
      engine::Simulation s = build(ec);
      if (auto e = s.prepare()) {
        ok = false, failure = *e;
        break;
      }
      const std::uint64_t warm_steps = steps_override > 0 ? static_cast<std::uint64_t>(std::max(0L, warmup_override)) : warm;
      if (warm_steps > 0) {
        const auto st = s.advance(warm_steps);
        if (!st.ok) {
          ok = false, failure = st.reason;
          break;
        }
      }
      const double t0 = now_s();
      const auto st = s.advance(steps);
      t.push_back(now_s() - t0);
      if (!st.ok) ok = false, failure = st.reason;
      spheres = s.sphere_count();
      contacts = s.contact_count();
      active = s.active_effects();
    }
    std::sort(t.begin(), t.end());
    const double best = t.empty() ? NAN : t.front(), med = t.empty() ? NAN : t[t.size() / 2];
    rows.push_back({{"case", ec.name}, {"description", ec.description}, {"ok", ok}, {"failure", failure},
                    {"spheres", spheres}, {"contacts", contacts}, {"steps", steps}, {"repeats", repeats},
                    {"wall_min_s", best}, {"wall_median_s", med},
                    {"ns_per_sphere_step_min", best * 1e9 / static_cast<double>(spheres * steps)},
                    {"ns_per_sphere_step_median", med * 1e9 / static_cast<double>(spheres * steps)},
                    {"active_effects", active}});
    log("effects: " + ec.name);
  }
  // Observable sampling at several intervals on a small scene (ScenarioRun).
  json sampling = json::array();
  if (only.empty()) {
    for (double iv : {0.002, 0.02, 0.2, 2.0}) {
      scenes::ScenarioParams p = *scenes::preset("drum", "quick");
      p.grains.count = 12, scenes::drum_spec(p).diameter = 34.0, scenes::drum_spec(p).omega = 0.2, scenes::drum_spec(p).settle_max_time = 0.5;
      p.material.gamma = 200.0, p.material.gamma_sp = p.material.gamma_s = 400.0;
      scenes::drum_spec(p).settle_ke_per_grain = 0.0, p.duration.sim_time = quick ? 0.5 : 1.0, p.duration.revolutions = 0;
      p.sampling.interval = iv;
      std::vector<double> t;
      std::size_t samples = 0;
      std::uint64_t st_count = 0, spheres = 0;
      for (int rep = 0; rep < (quick ? 1 : 2); ++rep) {
        auto built = scenes::ScenarioRun::build(p);
        auto* run = std::get_if<scenes::ScenarioRun>(&built);
        if (!run) break;
        samples = 0;
        const double t0 = now_s();
        while (!run->finished()) {
          if (!run->advance(5000).ok) break;
          samples += run->drain_samples().size();
        }
        t.push_back(now_s() - t0);
        st_count = run->simulation().step_count();
        spheres = run->simulation().sphere_count();
      }
      std::sort(t.begin(), t.end());
      if (t.empty()) continue;
      sampling.push_back({{"interval", iv}, {"samples", samples}, {"steps", st_count}, {"spheres", spheres},
                          {"wall_min_s", t.front()},
                          {"ns_per_sphere_step", t.front() * 1e9 / static_cast<double>(st_count * spheres)}});
      log("effects: sampling " + std::to_string(iv));
    }
  }
  return {{"scene", "drum D = 60 of 200 spheres (r 0.8-1.2) or 40 composite grains (L 2-2.6), bottom rows, velocity Verlet, dt = 1e-4, "
                    "timed after a warm-up from the same start"},
          {"rows", rows}, {"sampling", sampling}};
}

std::string effects_markdown(const json& j) {
  std::ostringstream m;
  const auto g = g3;
  m << "Scene: " << j["scene"].get<std::string>() << "\n\n"
    << "| case | description | spheres | contacts | ns/sphere-step (min) | (median) | active effects |\n|---|---|---|---|---|---|---|\n";
  for (const auto& r : j["rows"]) {
    std::string eff;
    for (const auto& e : r["active_effects"]) eff += (eff.empty() ? "" : ", ") + e.get<std::string>();
    m << "| " << r["case"].get<std::string>() << " | " << r["description"].get<std::string>() << " | " << r["spheres"]
      << " | " << r["contacts"] << " | " << g(r["ns_per_sphere_step_min"]) << " | " << g(r["ns_per_sphere_step_median"])
      << " | " << eff << " |\n";
  }
  if (!j["sampling"].empty()) {
    m << "\nObservable sampling (ScenarioRun, drum of 12 composite grains, gamma = 200, velocity Verlet at its default dt):\n\n"
      << "| interval (T) | samples | steps | wall s (min) | ns/sphere-step |\n|---|---|---|---|---|\n";
    for (const auto& r : j["sampling"])
      m << "| " << g(r["interval"]) << " | " << r["samples"] << " | " << r["steps"] << " | " << g(r["wall_min_s"]) << " | "
        << g(r["ns_per_sphere_step"]) << " |\n";
  }
  return m.str();
}

}  // namespace granular::bench::accuracy
