#include "granular/studies/sweeps.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <numbers>
#include <sstream>
#include <thread>

#include "drum/drum.hpp"
#include "granular/plot/svg.hpp"
#include "heap/heap.hpp"

namespace granular::studies {

using namespace scenes;
using plot::PlotSpec;
using plot::Series;

double RunOutput::get(const std::string& key, double fallback) const {
  for (const auto& [k, v] : summary)
    if (k == key) return v;
  return fallback;
}

RunOutput run_to_completion(const ScenarioParams& params, const std::string& tag) {
  RunOutput out;
  out.params = params;
  out.tag = tag;
  const auto t0 = std::chrono::steady_clock::now();
  auto built = ScenarioRun::build(params);
  if (auto* e = std::get_if<BuildError>(&built)) {
    out.error = e->pointer + ": " + e->message;
    return out;
  }
  auto& run = std::get<ScenarioRun>(built);
  while (!run.finished()) {
    const auto st = run.advance(50000);
    auto s = run.drain_samples();
    out.samples.insert(out.samples.end(), s.begin(), s.end());
    auto e = run.drain_events();
    out.events.insert(out.events.end(), e.begin(), e.end());
    if (!st.ok) {
      out.error = st.reason;
      break;
    }
  }
  auto s = run.drain_samples();
  out.samples.insert(out.samples.end(), s.begin(), s.end());
  auto e = run.drain_events();
  out.events.insert(out.events.end(), e.begin(), e.end());
  out.summary = run.summary();
  out.final_frame = run.frame();
  out.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

std::vector<RunOutput> run_pool(const std::vector<Job>& jobs, int workers,
                                const std::function<void(std::size_t, const RunOutput&)>& on_done) {
  std::vector<RunOutput> out(jobs.size());
  std::vector<std::size_t> order(jobs.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  // Dearest first, so the pool does not end on one long job.
  std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return jobs[a].cost > jobs[b].cost; });
  std::atomic<std::size_t> next{0};
  std::mutex mu;
  auto work = [&] {
    for (std::size_t k; (k = next.fetch_add(1)) < order.size();) {
      const std::size_t i = order[k];
      RunOutput r = run_to_completion(jobs[i].params, jobs[i].tag);
      std::lock_guard lock(mu);
      out[i] = std::move(r);
      if (on_done) on_done(i, out[i]);
    }
  };
  std::vector<std::thread> pool;
  for (int w = 0; w < std::max(1, workers); ++w) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  return out;
}

// ---------------- sweeps ----------------
std::vector<Job> theta_omega_jobs(const ScenarioParams& base, const std::vector<double>& omegas, int seeds) {
  std::vector<Job> jobs;
  for (double om : omegas)
    for (int s = 1; s <= seeds; ++s) {
      Job j;
      j.params = base;
      drum_spec(j.params).omega = om;
      j.params.seed = static_cast<std::uint64_t>(s);
      j.tag = "theta_omega";
      const double rot = base.duration.sim_time > 0 ? base.duration.sim_time
                                                    : base.duration.revolutions * 2 * std::numbers::pi / om;
      const double per_grain = base.grains.model == GrainModel::composite ? 5.0 : 3.0;  // spheres x dt penalty
      j.cost = per_grain * base.grains.count * (drum_spec(base).settle_max_time + rot);
      jobs.push_back(std::move(j));
    }
  return jobs;
}

ThetaOmegaSweep theta_omega_analyse(const std::vector<const RunOutput*>& runs) {
  ThetaOmegaSweep sw;
  std::map<double, std::vector<double>> by;
  for (const auto* r : runs)
    if (r->error.empty()) by[drum_spec(r->params).omega].push_back(r->get("theta_mean_deg"));
  std::vector<double> om, th, er;
  for (auto& [o, v] : by) {
    SweepPoint p;
    p.x = o;
    p.values = v;
    p.y = mean_sd(v);
    sw.points.push_back(p);
    om.push_back(o);
    th.push_back(p.y.mean);
    // Seed-to-seed standard error; floor 0.1 deg so one lucky agreement does not get
    // an infinite weight.
    er.push_back(std::max(0.1, p.y.sem));
  }
  sw.fit = fit_critical(om, th, er);
  return sw;
}

double phi_shape_stiffening(double L_over_r) { return std::max(1.0, (L_over_r / 4.0) * (L_over_r / 4.0)); }

namespace {
constexpr double kThinnestCornerRatio = 24.0;  // the largest L/r of the reproduction's Phi(S)
}

std::vector<Job> phi_shape_jobs(const ScenarioParams& base, const std::vector<double>& ratios, int seeds, double stiffening) {
  std::vector<Job> jobs;
  for (double x : ratios)
    for (int s = 1; s <= seeds; ++s) {
      Job j;
      j.params = base;
      j.params.grains.model = GrainModel::composite;
      j.params.grains.L_over_r = x;
      j.params.grains.shape = 0.0;
      j.params.grains.fixed_mass = true;
      j.params.material.Y *= stiffening;
      j.params.material.alpha *= stiffening;
      j.params.seed = static_cast<std::uint64_t>(s);
      j.tag = "phi_shape";
      j.cost = 5.0 * base.grains.count * base.grains.count;
      jobs.push_back(std::move(j));
    }
  return jobs;
}

PhiShapeSweep phi_shape_analyse(const std::vector<const RunOutput*>& runs) {
  PhiShapeSweep sw;
  std::map<double, std::vector<double>> by;
  for (const auto* r : runs)
    if (r->error.empty() && r->get("phi_grains", 0) > 0) by[r->params.grains.L_over_r].push_back(r->get("phi_mean_deg", r->get("phi_deg")));
  double best = -1e300;
  for (auto& [x, v] : by) {
    SweepPoint p;
    p.x = shape_value(x);
    p.values = v;
    p.y = mean_sd(v);
    if (x <= kShapeRatioMax + 1e-9) sw.below.push_back(p);
    if (x >= kShapeRatioMax - 1e-9) sw.above.push_back(p);
    if (p.y.mean > best) {
      best = p.y.mean;
      sw.s_at_max = p.x;
      sw.ratio_at_max = x;
      sw.phi_max = p.y.mean;
      sw.phi_max_sd = p.y.sd;
    }
  }
  return sw;
}

// ---------------- reproduction ----------------
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

struct Plan {
  std::vector<Job> jobs;
  std::vector<double> omegas;
  std::vector<double> ratios;
};

ScenarioParams drum_base(const std::string& preset_name, GrainModel model) {
  ScenarioParams p = *preset("drum", preset_name);
  use_model(p, model);
  return p;
}

ScenarioParams heap_base(const std::string& preset_name, GrainModel model) {
  ScenarioParams p = *preset("heap", preset_name);
  use_model(p, model);
  return p;
}

/// The LAMMPS cross-check scene (reference/lammps_drum/README.md), for one friction law.
ScenarioParams lammps_scene(engine::FrictionModel law, int seed) {
  ScenarioParams p;
  p.scenario = "drum";
  p.preset = "";
  p.seed = static_cast<std::uint64_t>(seed);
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

namespace {

Plan make_plan(const ReproduceOptions& o) {
  Plan plan;
  const bool quick = o.preset == "quick";
  const int S = o.seeds;
  // Theta(Omega), both models; the first Omega is the paper's (scaled) fig. 2 value.
  const double om0 = drum_spec(*preset("drum", o.preset)).omega;
  plan.omegas = {om0, 2 * om0, 4 * om0, 8 * om0};
  for (auto model : {GrainModel::composite, GrainModel::sphere}) {
    auto jobs = theta_omega_jobs(drum_base(o.preset, model), plan.omegas, S);
    plan.jobs.insert(plan.jobs.end(), jobs.begin(), jobs.end());
  }
  // Heap growth on an unbounded plane, both models: Phi as the grain count doubles.
  for (auto model : {GrainModel::composite, GrainModel::sphere})
    for (int s = 1; s <= S; ++s) {
      Job j;
      j.params = heap_base(o.preset, model);
      heap_spec(j.params).platform_length = 0.0;
      // Half the final count is the Phi(S) heaps' count, so fig. 6's sphere line compares
      // heaps of the same size.
      j.params.grains.count = quick ? 160 : 2000;
      j.params.seed = static_cast<std::uint64_t>(s);
      j.tag = "heap_growth";
      j.cost = (model == GrainModel::composite ? 5.0 : 3.0) * j.params.grains.count * j.params.grains.count;
      plan.jobs.push_back(j);
    }
  // Finite platform: heap mass and avalanches (composite), and spheres for comparison.
  for (auto model : {GrainModel::composite, GrainModel::sphere})
    for (int s = 1; s <= S; ++s) {
      Job j;
      j.params = heap_base(o.preset, model);
      // Quick: the platform must hold a heap large enough for avalanches of tens of grains
      // (P = 50 gave at most 16, P = 80 at most 23 in 400 drops), and spheres enough drops to
      // reach the edges (60 spheres on P = 50 never spilled).
      j.params.grains.count = quick ? (model == GrainModel::composite ? 450 : 160) : 20000;
      if (quick) heap_spec(j.params).platform_length = model == GrainModel::composite ? 100.0 : 40.0;
      j.params.seed = static_cast<std::uint64_t>(s);
      j.tag = "heap_platform";
      j.cost = (model == GrainModel::composite ? 5.0 : 3.0) * j.params.grains.count * heap_spec(j.params).platform_length * 1.6;
      plan.jobs.push_back(j);
    }
  // Phi(S) at constant grain mass over both branches.
  plan.ratios = {3.0, 4.0, 6.0, kShapeRatioMax, 14.0, kThinnestCornerRatio};
  {
    auto base = heap_base(o.preset, GrainModel::composite);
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
    for (int s = 1; s <= std::max(3, S); ++s) {
      Job j;
      j.params = lammps_scene(law, s);
      j.tag = "lammps";
      j.cost = 3.0 * 300 * 80;
      plan.jobs.push_back(j);
    }
  return plan;
}

std::string model_label(const ScenarioParams& p) {
  if (p.grains.model == GrainModel::composite) return "composite";
  return "sphere_" + std::string(engine::friction_name(p.grains.friction));
}

std::string f3(double v, int prec = 3) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}
std::string pm(const MeanSd& m, int prec = 1) {
  if (m.n == 0) return "- (not run or no result)";
  return f3(m.mean, prec) + " ± " + f3(m.sd, prec) + " (n=" + std::to_string(m.n) + ")";
}

void write_file(const std::filesystem::path& p, const std::string& s) {
  std::ofstream f(p);
  f << s;
}

std::vector<double> samples_of(const RunOutput& r, const std::string& name, std::vector<double>* t = nullptr) {
  std::vector<double> v;
  for (const auto& s : r.samples)
    if (s.name == name) {
      v.push_back(s.value);
      if (t) t->push_back(s.t);
    }
  return v;
}

}  // namespace

int reproduce(const ReproduceOptions& o, std::ostream& log) {
  namespace fs = std::filesystem;
  if (o.preset != "quick" && o.preset != "paper") {
    log << "reproduce: unknown preset '" << o.preset << "' (quick or paper)\n";
    return 2;
  }
  if (o.seeds < 1 || o.out_dir.empty()) {
    log << "reproduce: need --seeds >= 1 and --out DIR\n";
    return 2;
  }
  const auto tags = experiment_tags();
  for (const auto& tag : o.only)
    if (std::find(tags.begin(), tags.end(), tag) == tags.end()) {
      log << "reproduce: unknown experiment '" << tag << "' in --only\n";
      return 2;
    }
  Plan plan = make_plan(o);
  if (!o.only.empty())
    std::erase_if(plan.jobs, [&](const Job& j) { return std::find(o.only.begin(), o.only.end(), j.tag) == o.only.end(); });
  log << "reproduce: preset " << o.preset << ", " << o.seeds << " seed(s), " << plan.jobs.size() << " runs on "
      << o.workers << " worker(s)\n";
  if (o.preset == "paper" || o.dry_run) {
    // Estimate every run: steps from its own parameters, the cost per step (a throughput
    // probe) measured once per experiment and model.
    struct PerKey {
      Estimate first;
      int runs = 0;
      double seconds = 0, steps = 0;
    };
    std::map<std::string, PerKey> per_key;
    for (const auto& j : plan.jobs) {
      const std::string key = j.tag + "/" + model_label(j.params);
      auto& k = per_key[key];
      auto e = estimate(j.params, k.runs > 0 ? &k.first : nullptr);
      if (auto* est = std::get_if<Estimate>(&e)) {
        if (k.runs == 0) k.first = *est;
        ++k.runs;
        k.seconds += est->wall_seconds;
        k.steps += static_cast<double>(est->steps);
      } else {
        log << "  " << key << ": build error " << std::get<BuildError>(e).pointer << "\n";
      }
    }
    const auto readable = [](double secs) {
      if (secs < 120) return f3(secs, 0) + " s";
      if (secs < 7200) return f3(secs / 60.0, 1) + " min";
      return f3(secs / 3600.0, 1) + " h";
    };
    double total = 0;
    for (const auto& [key, k] : per_key) {
      if (k.runs == 0) continue;
      log << "  " << key << ": " << k.runs << " runs, dt " << k.first.dt << " T, " << f3(k.steps / k.runs, 0)
          << " steps, " << k.first.spheres << " spheres (mean over the steps), ~" << readable(k.seconds / k.runs) << " each\n";
      total += k.seconds;
    }
    log << "estimated time: " << f3(total / 3600.0 / std::max(1, o.workers), 1) << " h on " << o.workers
        << " worker(s) (" << f3(total / 86400.0 / 365.0 / std::max(1, o.workers), 2) << " years)\n";
    log.flush();
    if (o.dry_run) return 0;
  }
  fs::create_directories(o.out_dir);
  const fs::path out(o.out_dir);
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t finished = 0;
  auto results = run_pool(plan.jobs, o.workers, [&](std::size_t, const RunOutput& r) {
    ++finished;
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    log << "  [" << finished << "/" << plan.jobs.size() << " " << f3(el / 60.0, 1) << " min] " << r.tag << " "
        << model_label(r.params) << " seed " << r.params.seed << ": " << f3(r.wall_seconds, 1) << " s"
        << (r.error.empty() ? "" : "  FAILED: " + r.error);
    for (const char* k : {"theta_mean_deg", "phi_deg", "phi_half_deg", "avalanches", "avalanche_max", "grains_removed", "max_overlap",
                          "rotation_start", "sim_time", "steps"}) {
      const double v = r.get(k, std::nan(""));
      if (!std::isnan(v)) log << " " << k << "=" << f3(v, 2);
    }
    log << "\n";
    log.flush();
  });
  const double total_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  int failures = 0;
  for (const auto& r : results) failures += !r.error.empty();

  auto select = [&](const std::string& tag, std::function<bool(const RunOutput&)> pred = {}) {
    std::vector<const RunOutput*> v;
    for (const auto& r : results)
      if (r.tag == tag && (!pred || pred(r))) v.push_back(&r);
    return v;
  };
  auto is_model = [](GrainModel m) { return [m](const RunOutput& r) { return r.params.grains.model == m; }; };
  const double om0 = plan.omegas.front();

  // ---- drum: Theta(t), v_bar(t) (fig. 2); Theta(Omega) (fig. 3) ----
  std::ostringstream drum_csv, ts_csv, to_csv;
  drum_csv << "model,omega,seed,theta_mean_deg,theta_sd_deg,v_bar_mean,dt,steps,wall_seconds,energy_residual_relative,max_overlap,error\n";
  ts_csv << "model,seed,t_since_rotation,theta_rad,v_bar\n";
  for (const auto* r : select("theta_omega")) {
    drum_csv << model_label(r->params) << ',' << drum_spec(r->params).omega << ',' << r->params.seed << ','
             << r->get("theta_mean_deg") << ',' << r->get("theta_sd_deg") << ',' << r->get("v_bar_mean") << ','
             << r->get("dt") << ',' << r->get("steps") << ',' << r->wall_seconds << ','
             << r->get("energy_residual_relative") << ',' << r->get("max_overlap") << ",\"" << r->error << "\"\n";
  }
  PlotSpec fig2a{"Fig. 2: slope Theta(t) at Omega = " + f3(om0, 5) + " 1/T (seed 1)", "t since rotation start (T)",
                 "Theta (rad)", {}, false, false, 760, 440};
  PlotSpec fig2b{"Fig. 2: mean surface speed v_bar(t) (seed 1)", "t since rotation start (T)", "v_bar (L/T)", {}, false, false, 760, 440};
  for (auto m : {GrainModel::composite, GrainModel::sphere}) {
    for (const auto* r : select("theta_omega", is_model(m))) {
      if (drum_spec(r->params).omega != om0) continue;
      std::vector<double> t, tv;
      const auto th = samples_of(*r, "theta", &t);
      const auto vb = samples_of(*r, "v_bar");
      const double t_rot = r->get("rotation_start");
      Series a{(m == GrainModel::composite ? "(a) composite" : "(b) spheres, Haff-Werner"), {}, {}, {}, false};
      Series b = a;
      for (std::size_t i = 0; i < th.size() && i < vb.size(); ++i) {
        if (t[i] < t_rot) continue;
        ts_csv << model_label(r->params) << ',' << r->params.seed << ',' << t[i] - t_rot << ',' << th[i] / kDeg << ','
               << vb[i] << '\n';
        if (r->params.seed == 1) {
          a.x.push_back(t[i] - t_rot), a.y.push_back(th[i] / kDeg);
          b.x.push_back(t[i] - t_rot), b.y.push_back(vb[i]);
        }
      }
      if (!a.x.empty()) fig2a.series.push_back(a), fig2b.series.push_back(b);
    }
  }
  write_file(out / "fig2_theta_t.svg", plot::render_plot(fig2a));
  write_file(out / "fig2_vbar_t.svg", plot::render_plot(fig2b));
  write_file(out / "drum_runs.csv", drum_csv.str());
  write_file(out / "drum_timeseries.csv", ts_csv.str());

  const auto sw_c = theta_omega_analyse(select("theta_omega", is_model(GrainModel::composite)));
  const auto sw_s = theta_omega_analyse(select("theta_omega", is_model(GrainModel::sphere)));
  PlotSpec fig3{"Fig. 3: Theta against Omega (mean ± sd over seeds) and fit Omega ~ (Theta - Theta_c)^m",
                "Omega (1/T)", "Theta (deg)", {}, false, false, 760, 460};
  to_csv << "model,omega,theta_mean_deg,theta_sd_deg,n\n";
  for (const auto* sw : {&sw_c, &sw_s}) {
    const bool comp = sw == &sw_c;
    Series s{comp ? "composite" : "spheres, Haff-Werner", {}, {}, {}, true};
    for (const auto& p : sw->points) {
      s.x.push_back(p.x), s.y.push_back(p.y.mean), s.y_err.push_back(p.y.sd);
      to_csv << (comp ? "composite" : "sphere_haff_werner") << ',' << p.x << ',' << p.y.mean << ',' << p.y.sd << ','
             << p.y.n << '\n';
    }
    fig3.series.push_back(s);
    if (sw->fit.ok && !sw->points.empty()) {
      Series f{std::string(comp ? "fit composite" : "fit spheres") + ": m = " + f3(sw->fit.m, 2), {}, {}, {}, false};
      const double lo = sw->points.front().x, hi = sw->points.back().x;
      for (int k = 0; k <= 60; ++k) {
        const double om = lo * std::pow(hi / lo, k / 60.0);
        f.x.push_back(om), f.y.push_back(sw->fit.theta_c + sw->fit.amplitude * std::pow(om, 1.0 / sw->fit.m));
      }
      fig3.series.push_back(f);
    }
  }
  write_file(out / "fig3_theta_omega.svg", plot::render_plot(fig3));
  write_file(out / "theta_omega.csv", to_csv.str());

  // ---- heap growth ----
  std::ostringstream hg_csv;
  hg_csv << "model,seed,grains_on_platform,phi_deg,phi_err_deg\n";
  PlotSpec hg{"Heap slope Phi against the number of grains (unbounded plane)", "grains on the plane", "Phi (deg)", {}, false, false, 760, 440};
  std::map<GrainModel, std::vector<double>> phi_half, phi_full, phi_change;
  for (const auto* r : select("heap_growth")) {
    const auto m = r->params.grains.model;
    std::vector<double> t;
    // phi samples are recorded at rest; grains_on_platform at the sampling interval:
    // take N from the summary-free route: pair each phi with the latest grain count.
    const auto phi = samples_of(*r, "phi", &t);
    std::vector<double> tn;
    const auto n = samples_of(*r, "grains_on_platform", &tn);
    Series s{r->params.seed == 1 ? model_label(r->params) : "", {}, {}, {}, false};
    std::size_t k = 0;
    for (std::size_t i = 0; i < phi.size(); ++i) {
      while (k + 1 < tn.size() && tn[k + 1] <= t[i]) ++k;
      const double ni = tn.empty() ? 0.0 : n[k];
      hg_csv << model_label(r->params) << ',' << r->params.seed << ',' << ni << ',' << phi[i] << ",\n";
      s.x.push_back(ni), s.y.push_back(phi[i]);
    }
    if (r->params.seed == 1) hg.series.push_back(s);
    if (r->error.empty() && r->get("phi_grains", 0) > 0) {
      // Window means (run.cpp: (0.4 .. 0.5] and (0.8 .. 1] of the final count): single
      // samples jump by several degrees from drop to drop.
      const double half = r->get("phi_half_mean_deg", r->get("phi_half_deg")), full = r->get("phi_mean_deg", r->get("phi_deg"));
      phi_half[m].push_back(half);
      phi_full[m].push_back(full);
      phi_change[m].push_back(full - half);
    }
  }
  write_file(out / "heap_growth.svg", plot::render_plot(hg));
  write_file(out / "heap_growth.csv", hg_csv.str());

  // ---- finite platform: heap mass (fig. 4), avalanches (fig. 5) ----
  std::ostringstream hm_csv, av_csv, hist_csv;
  hm_csv << "model,seed,t,heap_mass\n";
  av_csv << "model,seed,t,size_grains,mass\n";
  const auto platform_runs = select("heap_platform");
  const double P_used = platform_runs.empty() ? 0.0 : heap_spec(platform_runs.front()->params).platform_length;
  PlotSpec fig4{"Fig. 4: heap mass on a platform of length P = " + f3(P_used, 0) + " (composite, seed 1)",
                "t (T)", "m_h (M)", {}, false, false, 760, 440};
  std::vector<double> sizes_c;
  std::map<GrainModel, std::vector<double>> av_counts, av_mle, av_lsq, av_decades;
  for (const auto* r : select("heap_platform")) {
    const auto m = r->params.grains.model;
    std::vector<double> t;
    const auto mh = samples_of(*r, "heap_mass", &t);
    for (std::size_t i = 0; i < mh.size(); ++i) hm_csv << model_label(r->params) << ',' << r->params.seed << ',' << t[i] << ',' << mh[i] << '\n';
    if (r->params.seed == 1 && m == GrainModel::composite) fig4.series.push_back({"composite", t, mh, {}, false});
    std::vector<double> sizes;
    for (const auto& e : r->events)
      if (e.type == "avalanche") {
        double n = 0, mass = 0;
        for (const auto& [k, v] : e.fields) {
          if (k == "size_grains") n = v;
          if (k == "mass") mass = v;
        }
        av_csv << model_label(r->params) << ',' << r->params.seed << ',' << e.t << ',' << n << ',' << mass << '\n';
        sizes.push_back(n);
      }
    av_counts[m].push_back(static_cast<double>(sizes.size()));
    av_decades[m].push_back(decades_spanned(sizes));
    const auto mle = fit_power_law_mle(sizes);
    if (mle.ok) av_mle[m].push_back(mle.exponent);
    const auto lsq = fit_power_law_lsq(sizes);
    if (lsq.ok) av_lsq[m].push_back(lsq.exponent);
    if (m == GrainModel::composite) sizes_c.insert(sizes_c.end(), sizes.begin(), sizes.end());
  }
  write_file(out / "fig4_heap_mass.svg", plot::render_plot(fig4));
  write_file(out / "heap_mass.csv", hm_csv.str());
  write_file(out / "avalanches.csv", av_csv.str());
  const auto pooled_mle = fit_power_law_mle(sizes_c);
  const auto pooled_lsq = fit_power_law_lsq(sizes_c);
  PlotSpec fig5{"Fig. 5: avalanche size distribution (composite, all seeds pooled)", "N_A (grains)", "h(N_A)", {}, true, true, 760, 460};
  {
    Series h{"log-binned histogram", {}, {}, {}, true};
    hist_csv << "lo,hi,centre,count,density\n";
    for (const auto& b : log_histogram(sizes_c)) {
      hist_csv << b.lo << ',' << b.hi << ',' << b.centre << ',' << b.count << ',' << b.density << '\n';
      if (b.count > 0) h.x.push_back(b.centre), h.y.push_back(b.density), h.y_err.push_back(b.density / std::sqrt(b.count));
    }
    fig5.series.push_back(h);
    if (!h.x.empty()) {
      auto line = [&](double m, const std::string& label) {
        Series l{label, {}, {}, {}, false};
        for (double x = 1; x <= h.x.back() * 1.01; x *= 1.2) l.x.push_back(x), l.y.push_back(h.y.front() * std::pow(x / h.x.front(), m));
        return l;
      };
      if (pooled_lsq.ok) fig5.series.push_back(line(pooled_lsq.exponent, "least squares: m = " + f3(pooled_lsq.exponent, 2)));
      fig5.series.push_back(line(-1.4, "paper: m = -1.4"));
    }
  }
  write_file(out / "fig5_avalanche_sizes.svg", plot::render_plot(fig5));
  write_file(out / "avalanche_histogram.csv", hist_csv.str());

  // ---- Phi(S) at constant mass (fig. 6) ----
  const auto ps = phi_shape_analyse(select("phi_shape"));
  std::ostringstream psc;
  psc << "series,Y,L_over_r,S,seed,phi_mean_deg,phi_mean_sd_deg,phi_last_deg,error\n";
  for (const char* tag : {"phi_shape", "phi_shape_paper_y"})
    for (const auto* r : select(tag))
      psc << tag << ',' << r->params.material.Y << ',' << r->params.grains.L_over_r << ',' << shape_value(r->params.grains.L_over_r)
          << ',' << r->params.seed << ',' << r->get("phi_mean_deg", std::nan("")) << ',' << r->get("phi_mean_sd_deg", std::nan(""))
          << ',' << r->get("phi_deg", std::nan("")) << ",\"" << r->error << "\"\n";
  write_file(out / "phi_shape.csv", psc.str());
  const auto sphere_phi = mean_sd(phi_half[GrainModel::sphere]);
  const auto ps_paper_y = phi_shape_analyse(select("phi_shape_paper_y"));
  PlotSpec fig6{"Fig. 6: heap slope Phi against the shape value S at constant grain mass", "S", "Phi (deg)", {}, false, false, 760, 460};
  {
    const std::string material = ", Y x " + f3(phi_shape_stiffening(kThinnestCornerRatio), 0);
    Series b{"L/r <= 9.657 (paper: circles)" + material, {}, {}, {}, true}, a{"L/r >= 9.657 (paper: +)" + material, {}, {}, {}, true};
    for (const auto& p : ps.below) b.x.push_back(p.x), b.y.push_back(p.y.mean), b.y_err.push_back(p.y.sd);
    for (const auto& p : ps.above) a.x.push_back(p.x), a.y.push_back(p.y.mean), a.y_err.push_back(p.y.sd);
    fig6.series.push_back(b);
    fig6.series.push_back(a);
    Series py{"paper's Y (thinner corners end on the overlap limit)", {}, {}, {}, true};
    for (const auto& p : ps_paper_y.below) py.x.push_back(p.x), py.y.push_back(p.y.mean), py.y_err.push_back(p.y.sd);
    if (!py.x.empty()) fig6.series.push_back(py);
    if (sphere_phi.n > 0)
      fig6.series.push_back({"spheres (Haff-Werner), same grain count", {0.0, kShapeMax}, {sphere_phi.mean, sphere_phi.mean}, {}, false});
  }
  write_file(out / "fig6_phi_shape.svg", plot::render_plot(fig6));

  // ---- LAMMPS cross-check ----
  std::map<engine::FrictionModel, std::vector<double>> lmp;
  std::ostringstream lc;
  lc << "law,seed,theta_mean_deg,theta_sd_deg,dt,error\n";
  for (const auto* r : select("lammps")) {
    lc << engine::friction_name(r->params.grains.friction) << ',' << r->params.seed << ',' << r->get("theta_mean_deg") << ','
       << r->get("theta_sd_deg") << ',' << r->get("dt") << ",\"" << r->error << "\"\n";
    if (r->error.empty()) lmp[r->params.grains.friction].push_back(r->get("theta_mean_deg"));
  }
  write_file(out / "lammps_check.csv", lc.str());

  // ---- snapshots ----
  for (const auto& r : results) {
    if (r.params.seed != 1 || r.final_frame.x.empty()) continue;
    std::string name;
    if (r.tag == "theta_omega" && drum_spec(r.params).omega == om0) name = "snapshot_drum_" + model_label(r.params) + ".svg";
    if (r.tag == "heap_growth") name = "snapshot_heap_" + model_label(r.params) + ".svg";
    if (r.tag == "heap_platform") name = "snapshot_platform_" + model_label(r.params) + ".svg";
    if (!name.empty()) write_file(out / name, plot::render_snapshot({r.final_frame.t, r.final_frame.x, r.final_frame.y, r.final_frame.radius, r.final_frame.grain}, name));
  }

  // ---- the table ----
  std::vector<double> th_c, th_s;
  for (const auto* r : select("theta_omega"))
    if (drum_spec(r->params).omega == om0 && r->error.empty())
      (r->params.grains.model == GrainModel::composite ? th_c : th_s).push_back(r->get("theta_mean_deg"));
  const auto Tc = mean_sd(th_c), Ts = mean_sd(th_s);
  const double ratio = Ts.mean != 0 ? Tc.mean / Ts.mean : std::nan("");
  // Error of the ratio from the two standard errors (first order).
  const double ratio_err = std::fabs(ratio) * std::hypot(Tc.mean != 0 ? Tc.sem / Tc.mean : 0, Ts.mean != 0 ? Ts.sem / Ts.mean : 0);
  const auto dC = mean_sd(phi_change[GrainModel::composite]), dS = mean_sd(phi_change[GrainModel::sphere]);
  const auto Pc_half = mean_sd(phi_half[GrainModel::composite]), Pc_full = mean_sd(phi_full[GrainModel::composite]);
  const auto Ps_half = mean_sd(phi_half[GrainModel::sphere]), Ps_full = mean_sd(phi_full[GrainModel::sphere]);
  double phi_sm = std::nan(""), phi_sm_sd = 0;
  int phi_sm_n = 0;
  for (const auto& p : ps.below)
    if (std::fabs(p.x - kShapeMax) < 1e-6) phi_sm = p.y.mean, phi_sm_sd = p.y.sd, phi_sm_n = static_cast<int>(p.y.n);
  const auto mle_c = mean_sd(av_mle[GrainModel::composite]), lsq_c = mean_sd(av_lsq[GrainModel::composite]);
  const auto dec_c = mean_sd(av_decades[GrainModel::composite]);
  const auto cnt_c = mean_sd(av_counts[GrainModel::composite]), cnt_s = mean_sd(av_counts[GrainModel::sphere]);
  const auto l_hw = mean_sd(lmp[engine::FrictionModel::haff_werner]), l_cs = mean_sd(lmp[engine::FrictionModel::cundall_strack]);
  const double pooled_decades = decades_spanned(sizes_c);

  // Phi(S) at the paper's Y beside the stiffened series, ratio by ratio.
  std::string stiffness_rows;
  const double stiff = phi_shape_stiffening(kThinnestCornerRatio);
  for (const auto& p : ps_paper_y.below) {
    std::string stiffer = "n/a";
    for (const auto& q : ps.below)
      if (std::fabs(q.x - p.x) < 1e-9) stiffer = pm(q.y);
    stiffness_rows += "| Phi at S = " + f3(p.x, 3) + ", paper's Y / Y x " + f3(stiff, 0) + " (deg) | | | " + pm(p.y) + " / " + stiffer + " |\n";
  }
  std::ostringstream md;
  md << "# Reproduction: preset `" << o.preset << "`, " << o.seeds << " seed(s)\n\n"
     << "Values are mean ± seed-to-seed standard deviation (n = number of seeds). Runs: " << results.size()
     << ", failed: " << failures << ", wall time " << f3(total_wall / 60.0, 1) << " min on " << o.workers
     << " worker(s).\n\n"
     << "| quantity | paper's simulation | experiment cited | ours |\n|---|---|---|---|\n"
     << "| mean drum slope, composite grains, Omega = " << f3(om0, 5) << " (deg) | 19 | about 27 | " << pm(Tc) << " |\n"
     << "| mean drum slope, spheres with Coulomb friction (Haff-Werner) (deg) | 7 | | " << pm(Ts) << " |\n"
     << "| ratio composite / spheres | 2.7 (19/7) | | " << f3(ratio, 2) << " ± " << f3(ratio_err, 2) << " |\n"
     << "| exponent m in Omega ~ (Theta - Theta_c)^m, composite | about 1.25 (stick-slip) | 0.5 ± 0.1 (continuous) | "
     << (sw_c.fit.ok ? f3(sw_c.fit.m, 2) + " ± " + f3(sw_c.fit.m_err, 2) + " (Theta_c = " + f3(sw_c.fit.theta_c, 1) + " ± " +
                           f3(sw_c.fit.theta_c_err, 1) + " deg)"
                     : "fit failed: " + sw_c.fit.reason)
     << " |\n"
     << "| exponent m, spheres | | | "
     << (sw_s.fit.ok ? f3(sw_s.fit.m, 2) + " ± " + f3(sw_s.fit.m_err, 2) + " (Theta_c = " + f3(sw_s.fit.theta_c, 1) + " ± " +
                           f3(sw_s.fit.theta_c_err, 1) + " deg)"
                     : "fit failed: " + sw_s.fit.reason)
     << " |\n"
     << "| avalanche size exponent, maximum likelihood (per seed) | about -1.4 | -2.5, -2.134 | " << pm(mle_c, 2) << " |\n"
     << "| avalanche size exponent, least squares on log bins (per seed) | about -1.4 | -2.5, -2.134 | " << pm(lsq_c, 2) << " |\n"
     << "| avalanche size exponent, pooled seeds: MLE / LSQ | about -1.4 | | "
     << (pooled_mle.ok ? f3(pooled_mle.exponent, 2) + " ± " + f3(pooled_mle.error, 2) + " (x_min " + f3(pooled_mle.x_min, 0) + ")" : "n/a")
     << " / " << (pooled_lsq.ok ? f3(pooled_lsq.exponent, 2) + " ± " + f3(pooled_lsq.error, 2) : "n/a") << " |\n"
     << "| avalanches per run (composite / spheres) | spheres: none | | " << pm(cnt_c, 0) << " / " << pm(cnt_s, 0) << " |\n"
     << "| decades spanned by avalanche sizes (per seed / pooled) | about 1.5 (fig. 5) | | " << pm(dec_c, 2) << " / "
     << f3(pooled_decades, 2) << " |\n"
     << "| heap slope at S = S_m, Y x " << f3(stiff, 0) << " (deg) | 23.1 | about 25 | " << f3(phi_sm, 1) << " ± " << f3(phi_sm_sd, 1) << " (n=" << phi_sm_n
     << ") |\n"
     << stiffness_rows
     << "| S of the steepest heap, Y x " << f3(stiff, 0) << " | S_m = 0.255 | | " << f3(ps.s_at_max, 3) << " (L/r = " << f3(ps.ratio_at_max, 2) << ", Phi = "
     << f3(ps.phi_max, 1) << " ± " << f3(ps.phi_max_sd, 1) << ") |\n"
     << "| heap of composite grains: Phi at N/2 -> N (deg) | independent of N | | " << pm(Pc_half) << " -> " << pm(Pc_full)
     << "; change " << pm(dC) << " |\n"
     << "| heap of spheres: Phi at N/2 -> N (deg) | falls as the heap grows | | " << pm(Ps_half) << " -> " << pm(Ps_full)
     << "; change " << pm(dS) << " |\n"
     << "| LAMMPS cross-check, Haff-Werner drum (deg) | LAMMPS 16.0 ± 0.8 | | " << pm(l_hw) << " |\n"
     << "| LAMMPS cross-check, Cundall-Strack drum (deg) | LAMMPS 24.1 ± 1.5 | | " << pm(l_cs) << " |\n\n";
  // The checks, measured.
  auto verdict = [](bool ok, bool measured) { return !measured ? "not measured" : ok ? "yes" : "NO"; };
  const bool c1 = ratio >= 1.5;
  const bool c2a = dC.n > 0 && std::fabs(dC.mean) <= 2.0;
  const bool c2b = dS.n > 0 && dS.mean < 0.0;
  const bool c3 = pooled_decades >= 1.5;
  // "Highest near S_m": the steepest heap is the S_m grain or one of its neighbours in L/r.
  const bool c4 = ps.ratio_at_max >= 6.0 - 1e-9 && ps.ratio_at_max <= 14.0 + 1e-9;
  md << "## Checks of issue 3\n\n| check | measured | holds |\n|---|---|---|\n"
     << "| composite drum slope >= 1.5 x sphere drum slope at the same Omega | ratio " << f3(ratio, 2) << " ± " << f3(ratio_err, 2)
     << " | " << verdict(c1, std::isfinite(ratio)) << " |\n"
     << "| composite heap slope steady within 2 deg as the grain count doubles | change " << pm(dC) << " | " << verdict(c2a, dC.n > 0) << " |\n"
     << "| sphere heap slope falls as the grain count doubles | change " << pm(dS) << " | " << verdict(c2b, dS.n > 0) << " |\n"
     << "| avalanche distribution spans >= 1.5 decades | pooled " << f3(pooled_decades, 2) << " decades (per seed " << pm(dec_c, 2)
     << ") | " << verdict(c3, !sizes_c.empty()) << " |\n"
     << "| Phi(S) highest near S_m | steepest at S = " << f3(ps.s_at_max, 3) << " (L/r = " << f3(ps.ratio_at_max, 2) << ") | "
     << verdict(c4, !ps.below.empty() || !ps.above.empty()) << " |\n\n"
     << "Files: fig2_theta_t.svg, fig2_vbar_t.svg, fig3_theta_omega.svg, fig4_heap_mass.svg, fig5_avalanche_sizes.svg, "
        "fig6_phi_shape.svg, heap_growth.svg, snapshot_*.svg; CSV: drum_runs, drum_timeseries, theta_omega, heap_growth, "
        "heap_mass, avalanches, avalanche_histogram, phi_shape, lammps_check.\n";
  // Per-experiment cost, for the record.
  std::map<std::string, std::pair<double, double>> cost;
  for (const auto& r : results) {
    auto& [secs, n] = cost[r.tag + " " + model_label(r.params)];
    secs += r.wall_seconds;
    n += 1;
  }
  md << "\n## Cost\n\n| experiment | runs | wall s (sum) | dt (T) |\n|---|---|---|---|\n";
  for (const auto& [k, v] : cost) {
    double dt = 0;
    for (const auto& r : results)
      if (r.tag + " " + model_label(r.params) == k) dt = r.get("dt");
    md << "| " << k << " | " << v.second << " | " << f3(v.first, 0) << " | " << dt << " |\n";
  }
  write_file(out / "results.md", md.str());
  log << md.str();
  return failures ? 1 : 0;
}

}  // namespace granular::studies
