// The reproduction's plan: the preset's drum and heap bases varied per experiment, and the
// LAMMPS cross-check scene.
#include "plan.hpp"

#include <algorithm>
#include <map>

#include "drum/drum.hpp"
#include "heap/heap.hpp"
#include "heap/heap_overlap.hpp"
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

/// Y and alpha times the factor that keeps a heap's predicted static overlap at its base
/// (heap_overlap.hpp) at or below a quarter of the health limit: "well inside" it (issue 15,
/// item 3). Heaps already there are left at their material.
void stiffen_for_overlap(ScenarioParams& p) {
  const auto o = heap_static_overlap(p);
  const double target = 0.25 * p.health.max_overlap;
  if (!o.predicted || !(o.overlap > target)) return;
  const double k = o.overlap / target;
  p.material.Y *= k;
  p.material.alpha *= k;
}

/// A drum job that turns by the steady-state protocol: no duration, so it turns until its
/// transient is over and then revolutions_after_transient, at most max_revolutions.
ScenarioParams steady_drum(ScenarioParams p, double max_revolutions) {
  p.duration.sim_time = 0.0, p.duration.revolutions = 0.0;
  drum_spec(p).revolutions_after_transient = 1.0;
  drum_spec(p).max_revolutions = max_revolutions;
  return p;
}

/// Standard runs over several sessions, each cut by a budget: the runs of the paper's
/// central number start first, seed by seed (every drum model at Omega_0 for seed 1, then
/// seed 2, ...; within a seed the spheres, about 8 times cheaper, before the composite
/// grains, so that a session starved of CPU still finishes runs), so that a cut study has
/// the ratio with as many seeds as it afforded. After seeds 1-3 the stiffness check at
/// Omega_0, seed by seed in the same model order (no ratio can be quoted before the spheres'
/// slope is shown converged in Y), then seeds 4 and 5 at Omega_0; then the Xi map, seed by
/// seed; then the rest of Theta(Omega); then fig. 2 on the paper's material; then every
/// other part (reproduce's local runner then starts each priority's runs cheapest first:
/// order_cheapest_first).
/// Priorities are not part of a run's key: reordering keeps every run file.
void prioritise(Plan& plan) {
  const double om0 = plan.omegas.front();
  for (auto& j : plan.jobs) {
    const int seed = static_cast<int>(j.params.seed);
    const int composite_last = j.params.grains.model == GrainModel::composite ? 1 : 0;
    if (j.tag == "theta_omega" && drum_spec(j.params).omega == om0)
      j.priority = 2 * seed + composite_last + (seed > kStiffnessSeeds ? 40 : 0);
    else if (j.tag == "theta_stiffness") j.priority = 20 + 2 * seed + composite_last;
    else if (j.tag == "xi_map") j.priority = 100 + seed;
    else if (j.tag == "theta_omega") j.priority = 200 + seed;
    else if (j.tag == "paper_drum") j.priority = 500 + seed;  // the paper's own numbers, before the heaps
    else if (j.tag == "units")  // after every existing part: the plain law before its variants, seed by seed, by rank
      j.priority = 2000 + (j.params.material.clip_attractive || j.params.material.normal_law != "linear" ? 100 : 0) + 10 * seed +
                   hypothesis_of(j.params)->rank;
    else j.priority = 1000;
  }
}

}  // namespace

std::vector<std::string> experiment_tags() {
  return {"theta_omega", "theta_stiffness", "xi_map", "heap_growth", "heap_platform", "phi_shape", "phi_shape_paper_y", "lammps", "units",
          "paper_drum"};
}

void on_validated_implicit_damping(ScenarioParams& p) {
  p.integrator.scheme = engine::Scheme::implicit_damping;
  p.integrator.safety = p.grains.model == GrainModel::composite ? kPaperDrumSafetyComposite : kPaperDrumSafetySphere;
}

std::vector<double> stiffness_factors(GrainModel model) {
  std::vector<double> f(std::begin(kStiffnessFactors), std::end(kStiffnessFactors));
  if (model == GrainModel::sphere) f.insert(f.end(), std::begin(kSphereStiffnessFactors), std::end(kSphereStiffnessFactors));
  return f;
}

double drum_stiffening(const ScenarioParams& p) { return p.material.Y / preset("drum", "quick")->material.Y; }

std::string part_scope(const std::string& preset, const std::string& tag) {
  if (preset != "standard") return {};
  static const std::map<std::string, std::string> scope = {
      {"theta_omega", "6 Omega over 1.5 decades (Omega_0 .. 32 Omega_0), composite, Haff-Werner and Cundall-Strack, 5 seeds: the issue's size, not cut"},
      {"theta_stiffness", "Omega_0 at Y x 16 and 64 (spheres also x 256), seeds 1-3: not cut"},
      {"xi_map", "both sphere laws at gamma_s x 0.01, 0.1, 1, mu 0.25, 1, 2 and 16 Omega_0, 5 seeds: not cut"},
      {"heap_growth", "N = 250, 500, 1000, 2000, both models, 5 seeds: the issue's sizes, not cut; a run longer than a session "
                      "(the 2000-grain heaps) goes on across sessions from its checkpoint (--checkpoint-minutes)"},
      {"heap_platform", "1200 drops a seed, both models, 5 seeds: not cut"},
      {"phi_shape", "7 L/r over both branches, 1000 grains, 5 seeds: the issue's sizes, not cut; across sessions by the checkpoints"},
      {"phi_shape_paper_y", "the paper's Y only where the predicted base overlap is under half the limit: none at 1000 grains"},
      {"lammps", "300 disks, both friction laws, 5 seeds: not cut"},
      {"paper_drum", "fig. 2 on the paper's material (D = 260, 1000 grains, Omega = 0.002, g = 1) on implicit_damping, composite "
                     "and Haff-Werner spheres, seed 1 each: CUT to one seed (each run costs hours)"},
      {"units", "CUT to fit (was 54 runs, 173.3 h at Omega_0 with seeds 1-3): the study's drum at fig. 2's Omega x 260/80, so "
                "that Xi is fig. 2's (Fr 1.8x fig. 2's), the plain law seeds 1-2, clip_attractive and the literal damping "
                "seed 1; every hypothesis kept, m_glass refused by its overlap"},
  };
  const auto it = scope.find(tag);
  return it == scope.end() ? std::string() : it->second;
}

std::string material_preset(const std::string& preset) { return preset == "standard" ? "quick" : preset; }

Plan make_plan(const ReproduceOptions& o) {
  if (o.preset == "smoke") return smoke_plan(o);
  Plan plan;
  const bool quick = o.preset == "quick", standard = o.preset == "standard";
  const std::string base = material_preset(o.preset);  // standard: every check on the quick material
  // The sizes need at least 5 seeds per point; quick and paper take --seeds as given.
  const int S = standard ? std::max(5, o.seeds) : o.seeds;
  plan.seeds = S;
  // Theta(Omega) by the steady-state protocol. The first Omega is fig. 2's. quick: the
  // four fastest of standard's six (its lowest, Omega_0, turns 1740 T per revolution:
  // about 12 min of CPU per composite run, which quick cannot afford); standard: six over
  // 1.5 decades from Omega_0 (issue 15, item 2); paper: four from its Omega_0.
  const double om0 = drum_spec(*preset("drum", base)).omega;
  if (standard)
    plan.omegas = {om0, 2 * om0, 4 * om0, 8 * om0, 16 * om0, 32 * om0};
  else if (quick)
    plan.omegas = {4 * om0, 8 * om0, 16 * om0, 32 * om0};
  else
    plan.omegas = {om0, 2 * om0, 4 * om0, 8 * om0};
  const double max_revolutions = quick ? 2.5 : 4.0;
  std::vector<ScenarioParams> drum_models;
  for (auto model : {GrainModel::composite, GrainModel::sphere}) drum_models.push_back(preset_of("drum", base, model));
  // paper: the drums on implicit_damping, hours a run where the explicit schemes' dt, held
  // by the overdamped dashpots, made them years (issue 15, item 5); the heaps stay explicit
  // (no implicit heap meets the accuracy check on engine 1.5.0, docs/accuracy.md).
  if (!quick && !standard)
    for (auto& m : drum_models) on_validated_implicit_damping(m);
  if (standard) {  // and Cundall-Strack spheres, with true static friction (issue 15, item 4)
    ScenarioParams cs = preset_of("drum", base, GrainModel::sphere);
    cs.grains.friction = engine::FrictionModel::cundall_strack;
    drum_models.push_back(cs);
  }
  // The quick material's drums, stiffened: one material for every model, as the heaps'
  // stiffen_for_overlap keeps their overlaps well inside the health limit (k_t with Y, so
  // Cundall-Strack keeps its k_t = 2/7 Y).
  if (quick || standard)
    for (auto& m : drum_models) {
      m.material.Y *= kDrumStiffening, m.material.alpha *= kDrumStiffening;
      m.material.k_t *= kDrumStiffening;
    }
  for (const auto& m : drum_models) {
    auto jobs = theta_omega_jobs(steady_drum(m, max_revolutions), plan.omegas, S);
    plan.jobs.insert(plan.jobs.end(), jobs.begin(), jobs.end());
  }
  // Stiffness convergence (standard): every drum model at Omega_0 as theta_omega's drums
  // but with Y, alpha and k_t x kStiffnessFactors / kDrumStiffening more (x 16 and x 64 of
  // the quick material; theta_omega's own runs are the x 4 point), seeds 1-3: the spheres'
  // slope fell with Y at 16 Omega_0 (docs/scenes.md, "Stiffness of the reproduction's
  // drums"), so the study's x 4 must be shown converged before a ratio is quoted.
  // The spheres go on to kSphereStiffnessFactors: by x 64 their slope had not converged.
  if (standard)
    for (const auto& m : drum_models) {
      for (double factor : stiffness_factors(m.grains.model)) {
        ScenarioParams p = steady_drum(m, max_revolutions);
        const double extra = factor / kDrumStiffening;
        p.material.Y *= extra, p.material.alpha *= extra, p.material.k_t *= extra;
        auto jobs = theta_omega_jobs(p, {om0}, kStiffnessSeeds);
        for (auto& j : jobs) j.tag = "theta_stiffness";
        plan.jobs.insert(plan.jobs.end(), jobs.begin(), jobs.end());
      }
    }
  // The Xi map (standard): spheres of both friction laws over 3.5 decades of Xi = 4 mu g /
  // (gamma_s Omega D), varying gamma_s (x 0.01, 0.1, 1), mu (0.25, 1) and Omega (2 and 16
  // Omega_0); the composite grains have no tangential law, so their Theta(Omega) runs are
  // their points (Xi a label there).
  if (standard) {
    for (std::size_t k = 1; k < drum_models.size(); ++k)
      for (double g : {0.01, 0.1, 1.0})
        for (double mu : {0.25, 1.0}) {
          ScenarioParams p = steady_drum(drum_models[k], max_revolutions);
          p.material.gamma_s *= g;
          p.material.mu = mu;
          auto jobs = theta_omega_jobs(p, {2 * om0, 16 * om0}, S);
          for (auto& j : jobs) j.tag = "xi_map";
          plan.jobs.insert(plan.jobs.end(), jobs.begin(), jobs.end());
        }
  }
  // Heap growth on an unbounded plane, both models: Phi as the grain count doubles;
  // standard: one heap per N = 250, 500, 1000, 2000 (issue 15, item 3), each stiffened so
  // that its predicted base overlap stays within a quarter of the limit.
  const std::vector<int> growth_counts = standard ? std::vector<int>{250, 500, 1000, 2000}
                                                  : std::vector<int>{quick ? 160 : 2000};
  for (auto model : {GrainModel::composite, GrainModel::sphere})
    for (int n : growth_counts) {
      ScenarioParams p = preset_of("heap", base, model);
      heap_spec(p).platform_length = 0.0;
      // quick: half the final count is the Phi(S) heaps' count, so fig. 6's sphere line
      // compares heaps of the same size.
      p.grains.count = n;
      if (standard) stiffen_for_overlap(p);
      const double cost = (model == GrainModel::composite ? 5.0 : 3.0) * p.grains.count * p.grains.count;
      for (int s = 1; s <= S; ++s) plan.jobs.push_back(seeded_job(p, s, "heap_growth", cost));
    }
  // Finite platform: heap mass and avalanches (composite), and spheres for comparison.
  for (auto model : {GrainModel::composite, GrainModel::sphere}) {
    ScenarioParams p = preset_of("heap", base, model);
    // Quick: the platform must hold a heap large enough for avalanches of tens of grains
    // (P = 50 gave at most 16, P = 80 at most 23 in 400 drops), and spheres enough drops to
    // reach the edges (60 spheres on P = 50 never spilled). Standard: the same platforms
    // with 1200 drops per seed (at least 1000, issue 15, item 3).
    p.grains.count = standard ? 1200 : quick ? (model == GrainModel::composite ? 450 : 160) : 20000;
    if (quick || standard) heap_spec(p).platform_length = model == GrainModel::composite ? 100.0 : 40.0;
    if (standard) stiffen_for_overlap(p);
    const double cost = (model == GrainModel::composite ? 5.0 : 3.0) * p.grains.count * heap_spec(p).platform_length * 1.6;
    for (int s = 1; s <= S; ++s) plan.jobs.push_back(seeded_job(p, s, "heap_platform", cost));
  }
  // Phi(S) at constant grain mass over both branches; standard: 7 L/r, 1000 grains.
  plan.ratios = standard ? std::vector<double>{3.0, 4.0, 6.0, kShapeRatioMax, 14.0, 18.0, kThinnestCornerRatio}
                         : std::vector<double>{3.0, 4.0, 6.0, kShapeRatioMax, 14.0, kThinnestCornerRatio};
  {
    auto heap = preset_of("heap", base, GrainModel::composite);
    heap_spec(heap).platform_length = 0.0;
    heap.grains.count = quick ? 80 : 1000;
    // A thin corner (r = L/x) carries the same grain weight and impacts as a fat one: its
    // overlap relative to r grows like x / sqrt(Y). At the paper's Y the heaps with
    // L/r >= 9.657 end on the 0.8 r overlap limit (docs/reproduction/quick_transient.md), so the series
    // uses one stiffer material for every ratio, the thinnest corner's stiffening...
    auto jobs = phi_shape_jobs(heap, plan.ratios, S, phi_shape_stiffening(kThinnestCornerRatio));
    plan.jobs.insert(plan.jobs.end(), jobs.begin(), jobs.end());
    // ...and, at the paper's Y, the ratios that stay inside the limit: how much the
    // stiffness itself moves Phi. Standard keeps only those whose predicted base overlap
    // is below half the limit (the paper's Y only where the overlap limit holds).
    auto paper_y = phi_shape_jobs(heap, {3.0, 4.0, 6.0}, S);
    if (standard)
      std::erase_if(paper_y, [](const Job& j) { return !(heap_static_overlap(j.params).overlap < 0.5 * j.params.health.max_overlap); });
    for (auto& j : paper_y) j.tag = "phi_shape_paper_y";
    plan.jobs.insert(plan.jobs.end(), paper_y.begin(), paper_y.end());
  }
  // The unit hypotheses (standard; issue 15, item 6): the study's own drum at kUnitsOmegaFactor
  // x Omega_0 (the cut that fits, units.hpp) at each hypothesis' dimensionless point, composite
  // against Haff-Werner spheres, plain, with clip_attractive and with the literal damping;
  // fig. 2's drum only estimated.
  if (standard) {
    auto at_units_omega = [&](const ScenarioParams& m) {
      ScenarioParams p = steady_drum(m, max_revolutions);
      drum_spec(p).omega = kUnitsOmegaFactor * om0;
      return p;
    };
    auto jobs = units_jobs(at_units_omega(drum_models[0]), at_units_omega(drum_models[1]), preset_of("drum", "paper", GrainModel::composite),
                           kUnitsSeeds, kUnitsVariantSeeds, plan.units);
    plan.jobs.insert(plan.jobs.end(), jobs.begin(), jobs.end());
  }
  // Fig. 2 on the paper's own material (standard; issue 15, item 5): the paper preset's drum,
  // both models, on implicit_damping at the validated fractions, by the steady-state protocol.
  if (standard)
    for (auto model : {GrainModel::composite, GrainModel::sphere}) {
      ScenarioParams p = preset_of("drum", "paper", model);
      p.material.g = kPaperDrumG;  // the preset's g = 9.81 crushes fig. 2's bed (plan.hpp)
      on_validated_implicit_damping(p);
      auto jobs = theta_omega_jobs(steady_drum(p, kPaperDrumMaxRevolutions), {drum_spec(p).omega}, kPaperDrumSeeds);
      for (auto& j : jobs) j.tag = "paper_drum";
      plan.jobs.insert(plan.jobs.end(), jobs.begin(), jobs.end());
    }
  // Cross-check against LAMMPS (same scene in both presets: it is cheap).
  for (auto law : {engine::FrictionModel::haff_werner, engine::FrictionModel::cundall_strack})
    for (int s = 1; s <= std::max(3, S); ++s) plan.jobs.push_back(seeded_job(lammps_scene(law), s, "lammps", 3.0 * 300 * 80));
  if (standard) prioritise(plan);
  return plan;
}

}  // namespace granular::studies
