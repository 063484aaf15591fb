// The reproduction's plan: the preset's drum and heap bases varied per experiment, and the
// LAMMPS cross-check scene.
#include "plan.hpp"

#include <algorithm>

#include "drum/drum.hpp"
#include "heap/heap.hpp"
#include "granular/studies/sweeps.hpp"

namespace granular::studies {

using namespace scenes;

namespace {

ScenarioParams preset_of(const std::string& scene, const std::string& preset_name, GrainModel model) {
  ScenarioParams p = *preset(scene, preset_name);
  use_model(p, model);
  return p;
}

/// The LAMMPS cross-check scene (reference/lammps_drum/README.md), for one friction law.
ScenarioParams lammps_scene(engine::FrictionModel law) {
  ScenarioParams p;
  p.scenario = "drum";
  p.preset = "";
  p.grains.model = GrainModel::sphere;
  p.grains.count = 300;
  p.grains.size_mean = 1.0, p.grains.size_sd = 0.2, p.grains.size_min = 0.6, p.grains.size_max = 1.4;
  p.grains.friction = law;
  p.material.Y = 1e4, p.material.gamma = 20, p.material.gamma_s = 20, p.material.mu = 0.5;
  p.material.k_t = 2.0 / 7.0 * 1e4;
  drum_spec(p).diameter = 60, drum_spec(p).omega = 0.02, drum_spec(p).wall_size_sd = 0.2;
  drum_spec(p).settle_max_time = 20, drum_spec(p).settle_ke_per_grain = 0;
  p.duration.sim_time = 60;
  p.integrator.scheme = engine::Scheme::velocity_verlet;
  p.integrator.dt = 4e-4;
  p.sampling.interval = 0.1;
  return p;
}

}  // namespace

std::vector<std::string> experiment_tags() {
  return {"theta_omega", "heap_growth", "heap_platform", "phi_shape", "phi_shape_paper_y", "lammps"};
}

Plan make_plan(const ReproduceOptions& o) {
  if (o.preset == "smoke") return smoke_plan(o);
  Plan plan;
  const bool quick = o.preset == "quick";
  const int S = o.seeds;
  // Theta(Omega), both models; the first Omega is the paper's (scaled) fig. 2 value.
  const double om0 = drum_spec(*preset("drum", o.preset)).omega;
  plan.omegas = {om0, 2 * om0, 4 * om0, 8 * om0};
  for (auto model : {GrainModel::composite, GrainModel::sphere}) {
    ScenarioParams p = preset_of("drum", o.preset, model);
    // The drum presets now turn until steady (docs/scenes.md); the reproduction keeps its
    // fixed rotations (0.1 and 0.5 revolution) and their cost until its plan is redone
    // for the steady-state protocol (issue 15, item 8).
    p.duration.revolutions = quick ? 0.10 : 0.5;
    auto jobs = theta_omega_jobs(p, plan.omegas, S);
    plan.jobs.insert(plan.jobs.end(), jobs.begin(), jobs.end());
  }
  // Heap growth on an unbounded plane, both models: Phi as the grain count doubles.
  for (auto model : {GrainModel::composite, GrainModel::sphere}) {
    ScenarioParams p = preset_of("heap", o.preset, model);
    heap_spec(p).platform_length = 0.0;
    // Half the final count is the Phi(S) heaps' count, so fig. 6's sphere line compares
    // heaps of the same size.
    p.grains.count = quick ? 160 : 2000;
    const double cost = (model == GrainModel::composite ? 5.0 : 3.0) * p.grains.count * p.grains.count;
    for (int s = 1; s <= S; ++s) plan.jobs.push_back(seeded_job(p, s, "heap_growth", cost));
  }
  // Finite platform: heap mass and avalanches (composite), and spheres for comparison.
  for (auto model : {GrainModel::composite, GrainModel::sphere}) {
    ScenarioParams p = preset_of("heap", o.preset, model);
    // Quick: the platform must hold a heap large enough for avalanches of tens of grains
    // (P = 50 gave at most 16, P = 80 at most 23 in 400 drops), and spheres enough drops to
    // reach the edges (60 spheres on P = 50 never spilled).
    p.grains.count = quick ? (model == GrainModel::composite ? 450 : 160) : 20000;
    if (quick) heap_spec(p).platform_length = model == GrainModel::composite ? 100.0 : 40.0;
    const double cost = (model == GrainModel::composite ? 5.0 : 3.0) * p.grains.count * heap_spec(p).platform_length * 1.6;
    for (int s = 1; s <= S; ++s) plan.jobs.push_back(seeded_job(p, s, "heap_platform", cost));
  }
  // Phi(S) at constant grain mass over both branches.
  plan.ratios = {3.0, 4.0, 6.0, kShapeRatioMax, 14.0, kThinnestCornerRatio};
  {
    auto base = preset_of("heap", o.preset, GrainModel::composite);
    heap_spec(base).platform_length = 0.0;
    base.grains.count = quick ? 80 : 1000;
    // A thin corner (r = L/x) carries the same grain weight and impacts as a fat one: its
    // overlap relative to r grows like x / sqrt(Y). At the paper's Y the heaps with
    // L/r >= 9.657 end on the 0.8 r overlap limit (docs/reproduction.md), so the series
    // uses one stiffer material for every ratio, the thinnest corner's stiffening...
    auto jobs = phi_shape_jobs(base, plan.ratios, S, phi_shape_stiffening(kThinnestCornerRatio));
    plan.jobs.insert(plan.jobs.end(), jobs.begin(), jobs.end());
    // ...and, at the paper's Y, the ratios that stay inside the limit: how much the
    // stiffness itself moves Phi.
    auto paper_y = phi_shape_jobs(base, {3.0, 4.0, 6.0}, S);
    for (auto& j : paper_y) j.tag = "phi_shape_paper_y";
    plan.jobs.insert(plan.jobs.end(), paper_y.begin(), paper_y.end());
  }
  // Cross-check against LAMMPS (same scene in both presets: it is cheap).
  for (auto law : {engine::FrictionModel::haff_werner, engine::FrictionModel::cundall_strack})
    for (int s = 1; s <= std::max(3, S); ++s) plan.jobs.push_back(seeded_job(lammps_scene(law), s, "lammps", 3.0 * 300 * 80));
  return plan;
}

}  // namespace granular::studies
