// `granulard bench accuracy --implicit`: issue 14's accuracy check of implicit_damping on the
// paper's material where an explicit reference is affordable, per seed implicit_damping at
// fractions of its limit against velocity Verlet at a fraction of its own (a quarter unless
// --reference-fraction says otherwise):
// - "drum": the stiff case's drum (12 composite grains, D = 34, Omega = 0.2);
// - "spheres": 150 Haff-Werner spheres of R ~ N(1, 1) on [0.5, 2] in D = 48 (the smallest
//   diameter the drum's row placement fits them into), Omega = 0.2;
// - "heap": 200 composite grains dropped onto a platform that holds them, quick-preset drops;
// - "sphere_heap": the same heap of 200 Haff-Werner spheres of R ~ N(1, 1) on [0.5, 2] (at the
//   paper's Y the composite heap presses its base to the overlap limit; docs/accuracy.md).
// The drums run the scene's steady-state protocol (turn until Theta's transient is over,
// then `revolutions` more, Theta over those); the heap's Phi is its mean over the last fifth
// of the growth (phi_mean_deg). Per scheme: the mean over the seeds, the standard error of
// that mean from the seeds' scatter, and the CPU time.
#include <algorithm>
#include <cmath>
#include <ctime>
#include <numbers>
#include <sstream>

#include "accuracy_extra.hpp"
#include "drum/drum.hpp"
#include "granular/bench/accuracy_study.hpp"
#include "granular/scenes/analysis.hpp"
#include "heap/heap.hpp"

namespace granular::bench::accuracy {

using nlohmann::json;

namespace {

double value_of(const scenes::Summary& s, std::string_view name) {
  for (const auto& [k, v] : s)
    if (k == name) return v;
  return NAN;
}

/// Advances `run` by `chunk` steps at a time (samples and events dropped) while `more()` holds;
/// the failure's reason, or empty.
template <class More>
std::string advance_while(scenes::ScenarioRun& run, std::uint64_t chunk, More more) {
  while (more()) {
    const auto st = run.advance(chunk);
    run.drain_samples();
    run.drain_events();
    if (!st.ok) return st.reason;
  }
  return {};
}

struct SceneCase {
  std::string name, observable, description;
  scenes::ScenarioParams params;
};

SceneCase scene_case(const std::string& name, double revolutions, double solver_tolerance) {
  SceneCase c;
  c.name = name;
  auto& p = c.params;
  if (name == "heap" || name == "sphere_heap") {
    p = *scenes::preset("heap", "quick");
    const bool spheres = name == "sphere_heap";
    if (spheres) scenes::use_model(p, scenes::GrainModel::sphere);
    p.grains.count = 200;
    // 200 grains of L ~ N(3, 1) at 30 deg and packing 0.85 (kHeapSlope, kHeapPacking) need a
    // base of about 130 L: the platform holds all of them (and the spheres, smaller, too).
    scenes::heap_spec(p).platform_length = 130.0;
    c.observable = "phi_mean_deg";
    c.description = std::string("heap: 200 ") +
                    (spheres ? "Haff-Werner spheres R ~ N(1, 1) on [0.5, 2]" : "composite grains L ~ N(3, 1) on [1, 5]") +
                    " onto P = 130, dropped from 0.5 L when slower than 0.5 L/T (at most every 2 T); Phi = "
                    "phi_mean_deg, its mean over the last fifth of the growth";
  } else {
    p = *scenes::preset("drum", "quick");
    const bool spheres = name == "spheres";
    if (spheres) scenes::use_model(p, scenes::GrainModel::sphere);
    p.grains.count = spheres ? 150 : 12;
    auto& d = scenes::drum_spec(p);
    d.diameter = spheres ? 48.0 : 34.0;
    d.omega = 0.2;
    d.settle_max_time = 5.0;
    d.revolutions_after_transient = revolutions;
    d.max_revolutions = revolutions + 2.0;  // a transient of up to two revolutions
    p.duration.sim_time = 0.0;
    p.duration.revolutions = 0.0;
    p.sampling.interval = 0.05;
    c.observable = "theta_mean_deg";
    std::ostringstream s;
    s << (spheres ? "drum D = 48, 150 Haff-Werner spheres R ~ N(1, 1) on [0.5, 2]"
                  : "drum D = 34, 12 composite grains L ~ N(3, 1) on [1, 5]")
      << ", Omega = 0.2; Theta over " << revolutions
      << " revolutions after the transient (the scene's steady-state protocol, at most " << revolutions + 2.0
      << " in all)";
    c.description = s.str();
  }
  p.material = scenes::MaterialSpec{};  // the paper's: Y = 1e4, gamma = 1.5e4, alpha = 1e4, gamma_sp = gamma_s = 3e4
  p.integrator.solver_tolerance = solver_tolerance;  // read by implicit_damping alone
  return c;
}

// Revolutions after the transient: the option's, else 6 for the 12-grain drum, 1 for the spheres.
double revolutions_of(const ImplicitOptions& o, const std::string& name) {
  return o.revolutions > 0 ? o.revolutions : name == "drum" ? 6.0 : 1.0;
}

json one_run(const SceneCase& sc, engine::Scheme scheme, double safety, std::uint64_t seed) {
  auto p = sc.params;
  p.seed = seed;
  p.integrator.scheme = scheme;
  p.integrator.safety = safety;
  json r = {{"seed", seed}, {"ok", false}};
  auto built = scenes::ScenarioRun::build(p);
  if (auto* e = std::get_if<scenes::BuildError>(&built)) {
    r["failure"] = e->pointer + ": " + e->message;
    return r;
  }
  auto& run = std::get<scenes::ScenarioRun>(built);
  const std::clock_t c0 = std::clock();
  const auto t0 = std::chrono::steady_clock::now();
  std::string failure = advance_while(run, 20000, [&] { return !run.finished(); });
  r["cpu_seconds"] = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  r["wall_seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto s = run.summary();
  for (const char* k : {"dt", "dt_over_limit", "steps", "max_overlap", "solver_cg_per_step", "theta_sem_deg",
                        "steady_state", "transient_time", "rotation_start", "rotation_end", "phi_deg",
                        "grains_on_platform"}) {
    const double v = value_of(s, k);
    if (std::isfinite(v)) r[k] = v;
  }
  const double obs = value_of(s, sc.observable);
  r["value"] = std::isfinite(obs) ? json(obs) : json(nullptr);
  if (failure.empty() && value_of(s, "failed") != 0.0) failure = "scene failed";
  if (failure.empty() && !std::isfinite(obs)) failure = "no " + sc.observable;
  r["ok"] = failure.empty();
  if (!failure.empty()) r["failure"] = failure;
  return r;
}

}  // namespace

json implicit_study(const ImplicitOptions& o, const Log& log) {
  json scenes_out = json::array();
  for (const auto& name : o.scenes) {
    const SceneCase sc = scene_case(name, revolutions_of(o, name), o.solver_tolerance);
    struct Case {
      engine::Scheme scheme;
      std::string variant;
      double f;
    };
    std::vector<Case> cases;
    if (o.reference) cases.push_back({engine::Scheme::velocity_verlet, "velocity_verlet", o.reference_fraction});
    for (double f : o.fractions) cases.push_back({engine::Scheme::implicit_damping, "implicit_damping", f});
    json rows = json::array();
    for (const auto& c : cases) {
      std::vector<double> v;
      double cpu = 0.0, steps = 0.0;
      json per = json::array();
      for (int s = o.first_seed; s < o.first_seed + o.seeds; ++s) {
        json r = one_run(sc, c.scheme, c.f, static_cast<std::uint64_t>(s));
        if (r["ok"].get<bool>()) v.push_back(r["value"].get<double>());
        cpu += r.value("cpu_seconds", 0.0);
        steps += r.value("steps", 0.0);
        log("implicit " + name + ": " + c.variant + " at " + g3(c.f) + " of its limit, seed " + std::to_string(s) +
            ": " + (r["value"].is_number() ? g3(r["value"]) : "-") + " deg, " + g3(r.value("cpu_seconds", 0.0)) +
            " s CPU" + (r["ok"].get<bool>() ? "" : " (" + r.value("failure", std::string()) + ")"));
        per.push_back(std::move(r));
      }
      const scenes::MeanSd st = scenes::mean_sd(v);
      rows.push_back({{"variant", c.variant}, {"safety", c.f}, {"ok", v.size() == static_cast<std::size_t>(o.seeds)},
                      {"seeds", per}, {"mean_deg", st.n > 0 ? json(st.mean) : json(nullptr)},
                      {"sem_deg", st.n > 1 ? json(st.sem) : json(nullptr)},
                      {"cpu_seconds", cpu}, {"steps", steps}});
    }
    // Against the reference (the first row when it ran): the difference, its standard error
    // (the two SEMs in quadrature: independent seeds' runs), the criterion (|difference| <=
    // 0.5 deg, each SEM <= 0.5 deg) and the CPU speed-up; against Verlet at its limit the
    // same steps cost reference_fraction/0.99 of the reference's.
    if (o.reference && !rows.empty()) {
      const json ref = rows[0];
      for (auto& r : rows) {
        // A row without a finished run (or a reference without one) has nothing to compare.
        if (!r["mean_deg"].is_number() || !ref["mean_deg"].is_number() || !r["ok"].get<bool>()) continue;
        const bool sems = r["sem_deg"].is_number() && ref["sem_deg"].is_number();
        const double d = r["mean_deg"].get<double>() - ref["mean_deg"].get<double>();
        r["minus_reference_deg"] = d;
        if (sems) {
          const double a = r["sem_deg"].get<double>(), b = ref["sem_deg"].get<double>();
          r["minus_reference_sem_deg"] = std::hypot(a, b);
          r["meets_criterion"] = r["ok"].get<bool>() && ref["ok"].get<bool>() && std::fabs(d) <= 0.5 && a <= 0.5 && b <= 0.5;
        }
        r["speedup_vs_reference"] = ref["cpu_seconds"].get<double>() / r["cpu_seconds"].get<double>();
        r["speedup_vs_verlet_at_limit"] = ref["cpu_seconds"].get<double>() * o.reference_fraction / 0.99 / r["cpu_seconds"].get<double>();
      }
    }
    scenes_out.push_back({{"scene", name}, {"description", sc.description}, {"observable", sc.observable},
                          {"rows", rows}});
  }
  return {{"material", "paper (Y = 1e4, gamma = 1.5e4, alpha = 1e4, gamma_sp = gamma_s = 3e4, mu = 0.5, g = 9.81)"},
          {"reference", o.reference ? "velocity_verlet at " + g3(o.reference_fraction) + " of its limit" : "none"},
          {"reference_fraction", o.reference ? json(o.reference_fraction) : json(nullptr)},
          {"criterion", "|mean - reference mean| <= 0.5 deg, the SEM (over seeds) of each mean <= 0.5 deg"},
          {"seeds", o.seeds},
          {"first_seed", o.first_seed},
          {"solver_tolerance", o.solver_tolerance},
          {"scenes", scenes_out}};
}

json fork_study(const ForkOptions& o, const Log& log) {
  const ImplicitOptions& io = o.base;
  const double base_f = *std::max_element(io.fractions.begin(), io.fractions.end());
  struct Branch {
    engine::IntegratorConfig ic;
    std::string name;
    std::vector<double> peak;   // per window
    std::vector<bool> stopped;  // per window: the health check ended the fork early
  };
  json scenes_out = json::array();
  for (const auto& name : io.scenes) {
    const SceneCase sc = scene_case(name, revolutions_of(io, name), io.solver_tolerance);
    std::vector<Branch> br;
    const auto branch = [&](engine::Scheme scheme, double f, const std::string& label) {
      Branch b;
      b.ic = sc.params.integrator;
      b.ic.scheme = scheme;
      b.ic.safety = f;
      b.ic.dt = 0.0;
      b.name = label + " " + g3(f);
      br.push_back(std::move(b));
    };
    branch(engine::Scheme::velocity_verlet, io.reference_fraction, "velocity_verlet");
    for (double f : io.fractions) branch(engine::Scheme::implicit_damping, f, "implicit_damping");
    json per_seed = json::array();
    double cpu = 0.0;
    for (int seed = io.first_seed; seed < io.first_seed + io.seeds; ++seed) {
      auto p = sc.params;
      p.seed = static_cast<std::uint64_t>(seed);
      p.integrator.scheme = engine::Scheme::implicit_damping;
      p.integrator.safety = base_f;
      auto built = scenes::ScenarioRun::build(p);
      if (auto* e = std::get_if<scenes::BuildError>(&built)) {
        per_seed.push_back({{"seed", seed}, {"failure", e->pointer + ": " + e->message}});
        continue;
      }
      auto& run = std::get<scenes::ScenarioRun>(built);
      const std::clock_t c0 = std::clock();
      std::string failure = advance_while(run, 100, [&] { return !run.finished() && run.progress().phase != "rotating"; });
      json windows = json::array();
      while (failure.empty() && !run.finished()) {
        const double t0 = run.simulation().time();
        const std::vector<std::uint8_t> state = run.simulation().save();
        json w = {{"t", t0}};
        for (auto& b : br) {
          double peak = 0.0;
          bool ok = true;
          std::string why;
          try {
            engine::Simulation f = engine::Simulation::load(state);
            f.set_integrator(b.ic);
            while (f.time() < t0 + o.fork_span && ok) {
              const engine::StepStatus st = f.advance(1);  // the peak of every step
              ok = st.ok;
              if (!ok) why = st.reason;
              peak = std::max(peak, f.max_overlap_fraction());
            }
          } catch (const std::exception& e) {  // a fork that cannot be made is this window's, not the study's
            ok = false;
            why = e.what();
          }
          b.peak.push_back(peak);
          b.stopped.push_back(!ok);
          w[b.name] = {{"peak_overlap", peak}, {"stopped", !ok}};
          if (!ok) w[b.name]["reason"] = why;
        }
        windows.push_back(std::move(w));
        failure = advance_while(run, 100, [&] { return !run.finished() && run.simulation().time() < t0 + o.fork_every; });
      }
      const double c = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
      cpu += c;
      log("forks " + name + ": seed " + std::to_string(seed) + ", " + std::to_string(windows.size()) + " windows, " +
          g3(c) + " s CPU" + (failure.empty() ? "" : " (the base run stopped: " + failure + ")"));
      json js = {{"seed", seed}, {"windows", std::move(windows)}, {"cpu_seconds", c}};
      if (!failure.empty()) js["base_failure"] = failure;
      per_seed.push_back(std::move(js));
    }
    // Each implicit branch against Verlet's, paired by window: the mean difference of the peaks
    // and its standard error (windows taken as independent: fork_every >= fork_span), the
    // largest |difference|, the windows whose Verlet peak exceeds 0.35 (the squeezes) and the
    // relative difference there, over the windows where neither fork stopped (a stopped fork's
    // peak covers part of its window); and the windows the health check stopped.
    json rows = json::array();
    const Branch& ref = br[0];
    for (const auto& b : br) {
      std::vector<double> d, rel;
      double worst = 0.0;
      for (std::size_t k = 0; k < b.peak.size(); ++k) {
        if (b.stopped[k] || ref.stopped[k]) continue;
        d.push_back(b.peak[k] - ref.peak[k]);
        worst = std::max(worst, std::fabs(d.back()));
        if (ref.peak[k] > 0.35) rel.push_back(d.back() / ref.peak[k]);
      }
      const scenes::MeanSd md = scenes::mean_sd(d), mr = scenes::mean_sd(rel);
      int above = 0;
      for (double v : b.peak) above += v > 0.6 ? 1 : 0;
      rows.push_back({{"branch", b.name}, {"windows", b.peak.size()}, {"paired_windows", md.n}, {"stopped", std::count(b.stopped.begin(), b.stopped.end(), true)},
                      {"peaks_above_0_6", above},
                      {"peak_minus_reference", md.n > 0 ? json(md.mean) : json(nullptr)},
                      {"peak_minus_reference_sem", md.n > 1 ? json(md.sem) : json(nullptr)},
                      {"largest_abs_difference", worst}, {"squeeze_windows", mr.n},
                      {"squeeze_relative_difference", mr.n > 0 ? json(mr.mean) : json(nullptr)}});
    }
    scenes_out.push_back({{"scene", name}, {"description", sc.description}, {"rows", rows}, {"seeds", per_seed},
                          {"cpu_seconds", cpu}});
  }
  return {{"material", "paper (Y = 1e4, gamma = 1.5e4, alpha = 1e4, gamma_sp = gamma_s = 3e4, mu = 0.5, g = 9.81)"},
          {"base", "implicit_damping at " + g3(base_f) + " of its limit"},
          {"reference", "velocity_verlet at " + g3(io.reference_fraction) + " of its limit"},
          {"fork_every", o.fork_every}, {"fork_span", o.fork_span}, {"seeds", io.seeds}, {"first_seed", io.first_seed},
          {"solver_tolerance", io.solver_tolerance}, {"scenes", scenes_out}};
}

json paper_drum_cost(const PaperCostOptions& o, const Log& log) {
  // Fig. 2's drum (the paper preset: D = 260, 1000 composite grains, Omega = 0.002) with
  // implicit_damping: pour until every grain is in or the pour's wall-time cap is reached,
  // then time `steps_after` steps; the cost of one
  // revolution follows from the step's cost and dt (nothing turns a whole revolution).
  auto p = *scenes::preset("drum", "paper");
  p.integrator.scheme = engine::Scheme::implicit_damping;
  p.integrator.safety = o.safety;
  p.threads = o.threads;
  if (o.grains > 0) p.grains.count = o.grains;
  if (o.g > 0) p.material.g = o.g;
  json out = {{"grains", p.grains.count}, {"threads", p.threads}, {"safety", o.safety}, {"g", p.material.g},
              {"omega", scenes::drum_spec(p).omega}, {"diameter", scenes::drum_spec(p).diameter}};
  auto built = scenes::ScenarioRun::build(p);
  if (auto* e = std::get_if<scenes::BuildError>(&built)) {
    out["failure"] = e->pointer + ": " + e->message;
    return out;
  }
  auto& run = std::get<scenes::ScenarioRun>(built);
  const auto& sim = run.simulation();
  const auto t0 = std::chrono::steady_clock::now();
  auto since = [&](auto t) { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count(); };
  const auto full = static_cast<std::size_t>(p.grains.count);
  const std::string failure =
      advance_while(run, 200, [&] { return sim.grains().size() < full && since(t0) < o.pour_wall_cap; });
  out["pour_wall_seconds"] = since(t0);
  out["pour_sim_time"] = sim.time();
  out["pour_steps"] = sim.step_count();
  out["grains_in"] = sim.grains().size();
  out["spheres"] = sim.sphere_count();
  out["phase"] = run.progress().phase;
  out["dt"] = sim.dt();
  out["dt_limit"] = sim.stability().dt_limit;
  double lightest = INFINITY;
  for (std::size_t i = 0; i < sim.sphere_count(); ++i) lightest = std::min(lightest, sim.mass()[i]);
  out["lightest_sphere_mass"] = lightest;
  log("paper drum: poured " + std::to_string(sim.grains().size()) + " grains to t = " + g3(sim.time()) + " in " +
      g3(since(t0)) + " s" + (failure.empty() ? "" : " (" + failure + ")"));
  if (!failure.empty()) {
    out["failure"] = failure;
    out["max_overlap"] = value_of(run.summary(), "max_overlap");
    return out;
  }
  const auto before = sim.solver_stats();
  const std::clock_t c0 = std::clock();
  const auto t1 = std::chrono::steady_clock::now();
  const auto st = run.advance(o.steps_after);
  const double wall = since(t1), cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  const auto after = sim.solver_stats();
  if (!st.ok) out["failure"] = st.reason;
  const double steps = static_cast<double>(after.steps - before.steps);
  out["timed_steps"] = steps;
  out["timed_wall_seconds"] = wall;
  out["timed_cpu_seconds"] = cpu;
  out["ms_per_step"] = 1e3 * wall / steps;
  out["cg_per_step"] = static_cast<double>(after.cg_iterations - before.cg_iterations) / steps;
  out["cg_max_per_step"] = after.cg_max_per_step;
  out["outer_max"] = after.outer_max_per_step;
  out["unconverged_solves"] = after.unconverged_solves - before.unconverged_solves;
  const double rev_steps = 2.0 * std::numbers::pi / scenes::drum_spec(p).omega / sim.dt();
  out["revolution_steps"] = rev_steps;
  out["revolution_wall_hours"] = rev_steps * wall / steps / 3600.0;
  for (const auto& [k, v] : run.summary())
    if (k == "max_overlap" || k == "mean_overlap") out[k] = v;
  log("paper drum: " + g3(out["ms_per_step"]) + " ms a step, " + g3(out["cg_per_step"]) + " CG iterations a step, "
      "one revolution " + g3(out["revolution_wall_hours"]) + " h");
  return out;
}

std::string implicit_markdown(const json& j) {
  std::ostringstream m;
  m << "## implicit_damping against " << j["reference"].get<std::string>() << ", paper's material\n\n"
    << j["seeds"].get<int>() << " seeds each; criterion: " << j["criterion"].get<std::string>()
    << ". dt/limit is the run's at its end (safety = the fraction asked; a lighter grain poured later can lower "
       "it). CPU seconds summed over the seeds. implicit_damping's solver_tolerance: "
    << (j.contains("solver_tolerance") ? g3(j["solver_tolerance"]) : std::string("1e-3")) << ".\n";
  for (const auto& sc : j["scenes"]) {
    m << "\n### " << sc["scene"].get<std::string>() << ": " << sc["description"].get<std::string>() << "\n\n"
      << "| scheme | safety | dt | dt/limit | ok | mean (deg) | SEM (deg) | minus reference (deg) | its SEM | meets | "
         "CG/step | steps | CPU s | speed-up vs reference | vs Verlet at its limit |\n"
      << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    auto cell = [](const json& r, const char* k) { return r.contains(k) ? g3(r[k]) : std::string("-"); };
    for (const auto& r : sc["rows"]) {
      const auto& s0 = r["seeds"][0];
      m << "| " << r["variant"].get<std::string>() << " | " << g3(r["safety"]) << " | " << cell(s0, "dt") << " | "
        << cell(s0, "dt_over_limit") << " | " << (r["ok"].get<bool>() ? "yes" : "no") << " | " << cell(r, "mean_deg")
        << " | " << cell(r, "sem_deg") << " | " << cell(r, "minus_reference_deg") << " | "
        << cell(r, "minus_reference_sem_deg") << " | "
        << (r.contains("meets_criterion") ? (r["meets_criterion"].get<bool>() ? "yes" : "no") : "-") << " | "
        << cell(s0, "solver_cg_per_step") << " | " << g3(r["steps"]) << " | " << g3(r["cpu_seconds"]) << " | "
        << cell(r, "speedup_vs_reference") << " | " << cell(r, "speedup_vs_verlet_at_limit") << " |\n";
    }
    const auto& s0 = sc["rows"][0]["seeds"];
    m << "\nPer seed (deg; the scene's own SEM of a drum's Theta in brackets):\n\n| scheme | safety |";
    for (const auto& s : s0) m << " seed " << s["seed"].get<int>() << " |";
    m << "\n|---|---|";
    for (std::size_t k = 0; k < s0.size(); ++k) m << "---|";
    m << "\n";
    for (const auto& r : sc["rows"]) {
      m << "| " << r["variant"].get<std::string>() << " | " << g3(r["safety"]) << " |";
      for (const auto& s : r["seeds"]) {
        m << " " << (s["ok"].get<bool>() ? g3(s["value"]) : "failed: " + s.value("failure", std::string()));
        if (s.contains("theta_sem_deg")) m << " (" << g3(s["theta_sem_deg"]) << ")";
        m << " |";
      }
      m << "\n";
    }
  }
  return m.str();
}

}  // namespace granular::bench::accuracy
