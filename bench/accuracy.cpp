// `granulard bench accuracy [--quick] [--json] [--out DIR] [--effects] [--stiff] [--implicit]`:
// integrator error against cost (docs/accuracy.md). Every number is measured in this run:
// the errors against analytic results or a small-dt reference, and the wall time of the
// same runs.
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <numbers>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "granular/bench/accuracy_study.hpp"
#include "accuracy_extra.hpp"
#include "cli.hpp"
#include "granular/bench/bench.hpp"
#include "granular/plot/svg.hpp"

namespace granular::bench {

namespace {

using nlohmann::json;
namespace acc = accuracy;

struct Row {
  std::string problem, metric, variant;
  double dt = 0, dt_over_limit = 0, omega_dt = 0, gamma_dt = 0;
  double error = NAN, error_max = NAN;
  double wall_per_sim_s = NAN;       ///< wall seconds per simulated second (measured, gas/drum)
  double sphere_steps_per_s = NAN;   ///< measured (gas/drum)
  double cost_ns_per_sphere_tc = NAN;  ///< collisions: ns per sphere per contact time (gas's ns/sphere-step x t_c/dt)
  bool ok = true;
  std::string failure;
};

double c_w0_omega(double dt, double w0) { return w0 * dt; }

Row mk(std::string problem, std::string metric, std::string variant, double dt, double over, double wdt, double gdt) {
  Row r;
  r.problem = std::move(problem), r.metric = std::move(metric), r.variant = std::move(variant);
  r.dt = dt, r.dt_over_limit = over, r.omega_dt = wdt, r.gamma_dt = gdt;
  return r;
}

json row_json(const Row& r) {
  auto num = [](double v) -> json { return std::isfinite(v) ? json(v) : json(nullptr); };
  return {{"problem", r.problem}, {"metric", r.metric}, {"variant", r.variant}, {"dt", r.dt},
          {"dt_over_limit", r.dt_over_limit}, {"omega_dt", r.omega_dt}, {"gamma_dt", r.gamma_dt},
          {"error", num(r.error)}, {"error_max", num(r.error_max)}, {"wall_per_sim_s", num(r.wall_per_sim_s)},
          {"sphere_steps_per_s", num(r.sphere_steps_per_s)}, {"cost_ns_per_sphere_tc", num(r.cost_ns_per_sphere_tc)},
          {"ok", r.ok}, {"failure", r.failure}};
}

std::string g6(double v) {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

struct Options {
  bool quick = false, json_out = false, effects = false, stiff = false, no_drum = false, implicit = false;
  bool no_reference = false, forks = false;
  double reference_fraction = 0.25, fork_every = 2.0, fork_span = 1.5;
  double solver_tolerance = engine::IntegratorConfig{}.solver_tolerance;
  int seeds = 0, first_seed = 1;
  double revolutions = 0.0, g = 0.0, pour_cap = 600.0;
  int grains = 0, threads = 2;
  bool paper_cost = false;
  std::vector<double> fractions;
  std::vector<std::string> scenes;
  std::string out, only;
  long steps = 0;
  long warmup = 0;
};

void write_file(const std::filesystem::path& p, const std::string& s) {
  std::ofstream f(p);
  f << s;
}

std::string plot(const std::vector<Row>& rows, const std::string& problem, const std::string& metric,
                 bool measured_cost, const std::string& title, const std::string& xl, const std::string& yl) {
  plot::PlotSpec spec;
  spec.title = title;
  spec.x_label = xl;
  spec.y_label = yl;
  spec.log_x = spec.log_y = true;
  std::map<std::string, plot::Series> by;
  std::vector<std::string> order;
  for (const auto& r : rows) {
    if (r.problem != problem || r.metric != metric || !r.ok) continue;
    const double x = measured_cost ? r.wall_per_sim_s : r.cost_ns_per_sphere_tc;
    if (!(x > 0) || !(r.error > 0) || !std::isfinite(r.error)) continue;
    if (!by.count(r.variant)) order.push_back(r.variant);
    auto& s = by[r.variant];
    s.label = r.variant;
    s.markers = false;
    s.x.push_back(x);
    s.y.push_back(r.error);
  }
  for (const auto& v : order) spec.series.push_back(by[v]);
  return plot::render_plot(spec);
}

}  // namespace

int bench_accuracy(int argc, char** argv) {
  Options o;
  auto usage = [](std::FILE* f) {
    std::fputs(R"(usage: granulard bench accuracy [--quick] [--json] [--out DIR] [--effects] [--stiff] [--implicit]
  integrator error against cost for velocity Verlet and Gear 3-6 (both correctors)
  --quick    smoke-test size (about a minute)
  --json     print the rows and fits as JSON on stdout
  --out DIR  write accuracy.md, accuracy.csv and pareto_*.svg into DIR
  --effects  only the cost of each effect on one scene (docs/effects_cost.md)
  --only CASE --steps N [--warmup W]  (with --effects) one case, N timed steps after W
             warm-up steps (default none), for callgrind
             (for instruction counts under callgrind)
  --no-drum  skip the drum (collisions, oscillator and gas only)
  --stiff    only the stiff case: the paper's damping, explicit schemes against
             the exact-dashpot splitting prototype
  --implicit only issue 14's accuracy check: implicit_damping against velocity Verlet at
             0.25 of its limit, 5 seeds (--quick: 2 seeds, one fraction), on the stiff
             drum, 150 Haff-Werner spheres in a drum and a 200-grain heap; --scenes
             drum,spheres,heap,sphere_heap chooses (sphere_heap: 200 Haff-Werner
             spheres; not in the default set), --seeds N (seeds K..K+N-1 with --first-seed K,
             default 1: a long study split into parts), --fractions F1,F2,... (of its limit),
             --revolutions R (after the drums' transient; default 6 and 1),
             --no-reference (no Verlet runs), --reference-fraction F (Verlet's
             fraction of its own limit, 0 < F <= 0.99, default 0.25), --solver-tolerance X
             (implicit_damping's /integrator/solver_tolerance, default 1e-3); --forks: by forks
             of one run at the largest fraction, every --fork-every T (default 2) from
             the start of rotation, each fork turned --fork-span T (default 1.5) under
             Verlet and each fraction: largest overlaps paired by window (JSON)
  --paper-cost  only the cost of fig. 2's drum with implicit_damping: pour, then time
             --steps N (default 300) steps; --grains N, --threads N (default 2), --g G,
             --pour-cap S (wall seconds, default 600), safety = --fractions' first (0.25)
)",
               f);
  };
  const CliOption fractions{"--fractions", [&o](const char* v) {
                              std::stringstream f(v);
                              for (std::string x; std::getline(f, x, ',');) o.fractions.push_back(std::atof(x.c_str()));
                              return !o.fractions.empty();
                            }};
  const CliOption scenes{"--scenes", [&o](const char* v) {
                           std::stringstream f(v);
                           for (std::string x; std::getline(f, x, ',');) {
                             if (x != "drum" && x != "spheres" && x != "heap" && x != "sphere_heap") return false;
                             o.scenes.push_back(x);
                           }
                           return !o.scenes.empty();
                         }};
  if (auto stop = parse_cli(argc, argv, "accuracy",
                            {flag_option("--quick", o.quick), flag_option("--json", o.json_out),
                             flag_option("--effects", o.effects), flag_option("--stiff", o.stiff),
                             flag_option("--implicit", o.implicit), flag_option("--no-reference", o.no_reference),
                             number_option("--reference-fraction", o.reference_fraction), flag_option("--forks", o.forks),
                             number_option("--solver-tolerance", o.solver_tolerance),
                             number_option("--fork-every", o.fork_every), number_option("--fork-span", o.fork_span),
                             number_option("--seeds", o.seeds), number_option("--first-seed", o.first_seed), fractions, scenes,
                             number_option("--revolutions", o.revolutions), flag_option("--paper-cost", o.paper_cost),
                             number_option("--grains", o.grains), number_option("--threads", o.threads),
                             number_option("--g", o.g), number_option("--pour-cap", o.pour_cap), flag_option("--no-drum", o.no_drum),
                             text_option("--out", o.out), text_option("--only", o.only),
                             number_option("--steps", o.steps), number_option("--warmup", o.warmup)},
                            usage))
    return *stop;
  const auto T0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - T0).count(); };
  auto log = [&](const std::string& s) {
    std::fprintf(stderr, "[%7.1f s] %s\n", elapsed(), s.c_str());
  };

  if (o.effects) {
    const json j = accuracy::effects_study(o.quick, log, o.only, o.steps, o.warmup);
    if (!o.out.empty()) {
      std::filesystem::create_directories(o.out);
      write_file(std::filesystem::path(o.out) / "effects_cost.md", accuracy::effects_markdown(j));
    }
    std::printf("%s\n", o.json_out ? j.dump(2).c_str() : accuracy::effects_markdown(j).c_str());
    return 0;
  }
  if (o.paper_cost) {
    accuracy::PaperCostOptions pc;
    pc.grains = o.grains, pc.threads = o.threads, pc.g = o.g, pc.pour_wall_cap = o.pour_cap;
    if (!o.fractions.empty()) pc.safety = o.fractions.front();
    if (o.steps > 0) pc.steps_after = static_cast<std::uint64_t>(o.steps);
    std::printf("%s\n", accuracy::paper_drum_cost(pc, log).dump(2).c_str());
    return 0;
  }
  // Options that would otherwise be ignored without a word (a fork option off its default).
  const Options defaults;
  if (((o.forks || o.solver_tolerance != defaults.solver_tolerance) && !o.implicit) || ((o.fork_every != defaults.fork_every || o.fork_span != defaults.fork_span) && !o.forks)) {
    std::fprintf(stderr, "granulard bench accuracy: --forks and --solver-tolerance go with --implicit, --fork-every and --fork-span with --forks\n");
    return 2;
  }
  if (o.implicit) {
    accuracy::ImplicitOptions io;
    io.fractions = !o.fractions.empty() ? o.fractions : o.quick ? std::vector<double>{0.5} : std::vector<double>{0.1, 0.25, 0.5};
    io.seeds = o.seeds > 0 ? o.seeds : o.quick ? 2 : 5;
    if (o.first_seed < 1) {
      std::fprintf(stderr, "granulard bench accuracy: --first-seed must be at least 1\n");
      return 2;
    }
    io.first_seed = o.first_seed;
    io.reference = !o.no_reference;
    // Verlet's enforced limit is a stability bound: above 0.99 of it nothing is a reference.
    if (!(o.reference_fraction > 0.0 && o.reference_fraction <= 0.99)) {
      std::fprintf(stderr, "granulard bench accuracy: --reference-fraction must be in (0, 0.99]\n");
      return 2;
    }
    io.reference_fraction = o.reference_fraction;
    // The run request's bounds (/integrator/solver_tolerance).
    if (!(o.solver_tolerance >= 0.0 && o.solver_tolerance <= 0.1)) {
      std::fprintf(stderr, "granulard bench accuracy: --solver-tolerance must be in [0, 0.1]\n");
      return 2;
    }
    io.solver_tolerance = o.solver_tolerance;
    io.revolutions = o.revolutions;
    if (!o.scenes.empty()) io.scenes = o.scenes;
    if (o.forks) {
      // Forks compare turning drums from the same state; a heap has no rotation to fork from.
      if (o.scenes.empty()) io.scenes = {"drum"};
      for (const auto& sc : io.scenes)
        if (sc != "drum" && sc != "spheres") {
          std::fprintf(stderr, "granulard bench accuracy: --forks takes the drums only (--scenes drum,spheres)\n");
          return 2;
        }
      if (!(o.fork_span > 0.0 && o.fork_every >= o.fork_span && std::isfinite(o.fork_every))) {
        std::fprintf(stderr, "granulard bench accuracy: --fork-span must be > 0 and at most --fork-every, a finite time\n");
        return 2;
      }
      if (o.no_reference) {
        std::fprintf(stderr, "granulard bench accuracy: --forks compares against the reference; drop --no-reference\n");
        return 2;
      }
      // Each branch is a JSON key per window: two equal fractions would be one.
      std::vector<double> fs = io.fractions;
      std::sort(fs.begin(), fs.end());
      if (std::adjacent_find(fs.begin(), fs.end()) != fs.end() || !(fs.front() > 0.0) || fs.back() > 1.0) {
        std::fprintf(stderr, "granulard bench accuracy: --forks needs distinct --fractions in (0, 1]\n");
        return 2;
      }
      const accuracy::ForkOptions fo{io, o.fork_every, o.fork_span};
      const json j = accuracy::fork_study(fo, log);
      if (!o.out.empty()) {
        std::filesystem::create_directories(o.out);
        write_file(std::filesystem::path(o.out) / "forks.json", j.dump(2));
      }
      std::printf("%s\n", j.dump(2).c_str());
      return 0;
    }
    const json j = accuracy::implicit_study(io, log);
    if (!o.out.empty()) {
      std::filesystem::create_directories(o.out);
      write_file(std::filesystem::path(o.out) / "implicit.md", accuracy::implicit_markdown(j));
      write_file(std::filesystem::path(o.out) / "implicit.json", j.dump(2));
    }
    std::printf("%s\n", o.json_out ? j.dump(2).c_str() : accuracy::implicit_markdown(j).c_str());
    return 0;
  }
  if (o.stiff) {
    const json j = accuracy::stiff_study(o.quick, log);
    if (!o.out.empty()) {
      std::filesystem::create_directories(o.out);
      write_file(std::filesystem::path(o.out) / "stiff.md", accuracy::stiff_markdown(j));
    }
    std::printf("%s\n", o.json_out ? j.dump(2).c_str() : accuracy::stiff_markdown(j).c_str());
    return 0;
  }

  const double ratio = o.quick ? 2.0 : std::sqrt(2.0);
  const int phases = o.quick ? 3 : 8;
  std::vector<acc::Variant> variants = acc::all_variants();
  std::vector<Row> rows;

  // ---- gas first: its ns/sphere-step per scheme prices the collision rows ----
  acc::GasSetup gs;
  if (o.quick) gs.spheres = 64, gs.sim_time = 2.0;
  std::map<std::string, double> ns_per_ss;
  for (const auto& v : variants) {
    const auto si = acc::gas_stability(v, gs);
    std::vector<double> nss;
    for (double dt : acc::dt_grid(v, si.omega_max, si.gamma_max, ratio * ratio)) {
      const auto r = acc::gas(v, gs, dt);
      Row row = mk("gas", "energy_drift", v.name, dt, dt / si.dt_limit, si.omega_max * dt, 0.0);
      row.ok = r.ok;
      row.failure = r.failure;
      if (r.ok) {
        row.error = row.error_max = r.drift;
        row.wall_per_sim_s = r.wall_seconds / r.sim_seconds;
        row.sphere_steps_per_s = r.sphere_steps_per_s;
        nss.push_back(1e9 / r.sphere_steps_per_s);
      }
      rows.push_back(row);
    }
    std::sort(nss.begin(), nss.end());
    ns_per_ss[v.name] = nss.empty() ? NAN : nss[nss.size() / 2];
  }
  log("gas done");

  // ---- collisions ----
  const double meff = std::numbers::pi / 2.0, Y = 1e4, w0 = std::sqrt(Y / meff);
  const std::vector<acc::CollisionCase> cases = {
      {"collision_undamped", Y, 0.0},
      {"collision_underdamped", Y, 20.0},           // zeta = 0.125, e = 0.67
      {"collision_overdamped", Y, 4.0 * w0},        // zeta = 2
  };
  for (const auto& c : cases) {
    for (const auto& v : variants) {
      const double lim = acc::dt_limit(v, c.omega0(), c.gamma);
      for (double dt : acc::dt_grid(v, c.omega0(), c.gamma, ratio)) {
        const auto r = acc::collide(v, c, dt, phases);
        const double tc = c.gamma > 2 * c.omega0() ? 1.0 / c.omega0() : acc::exact_contact_time(c);
        auto base = [&](const char* metric) {
          Row row = mk(c.name, metric, v.name, dt, dt / lim, c.omega0() * dt, c.gamma * dt);
          row.ok = r.ok;
          row.failure = r.failure;
          row.cost_ns_per_sphere_tc = ns_per_ss[v.name] * tc / dt;
          return row;
        };
        if (c.gamma > 2 * c.omega0()) {
          Row row = base("overlap");
          row.error = r.xi_err, row.error_max = r.xi_err_max;
          rows.push_back(row);
        } else {
          Row re = base("restitution");
          re.error = r.e_err, re.error_max = r.e_err_max;
          rows.push_back(re);
          Row rt = base("contact_time");
          rt.error = r.tc_err, rt.error_max = r.tc_err_max;
          rows.push_back(rt);
        }
      }
    }
    log(c.name + " done");
  }

  // ---- oscillator ----
  for (const auto& v : variants) {
    const double lim = acc::dt_limit(v, 1.0, 0.0);
    for (double dt : acc::dt_grid(v, 1.0, 0.0, ratio)) {
      const auto r = acc::oscillator(v, dt);
      Row a = mk("oscillator", "phase", v.name, dt, dt / lim, dt, 0.0);
      a.ok = r.ok;
      a.error = a.error_max = r.ok ? r.phase_err : NAN;
      a.cost_ns_per_sphere_tc = ns_per_ss[v.name] * std::numbers::pi / dt;
      rows.push_back(a);
      Row b = a;
      b.metric = "damped";
      b.gamma_dt = 0.2 * dt;
      b.error = b.error_max = r.ok ? r.damped_err : NAN;
      rows.push_back(b);
    }
  }
  log("oscillator done");

  // ---- drum: mean Theta against a small-dt reference ----
  acc::DrumSetup ds;
  if (o.quick) ds.rotate_time = 0.6, ds.settle_max_time = 0.5;
  std::vector<acc::Variant> drum_variants = variants;
  if (o.quick) drum_variants = {variants[0], variants[6]};
  if (o.no_drum) drum_variants.clear();
  const acc::Variant ref_v = variants[6];
  const auto ref_si = acc::drum_stability(ref_v, ds);
  const double ref_dt = ref_si.dt_default / (o.quick ? 4.0 : 8.0);
  const auto ref = o.no_drum ? acc::DrumResult{} : acc::drum(ref_v, ds, ref_dt);
  log("drum reference (gear6_vel, dt " + g6(ref_dt) + "): Theta " + g6(ref.theta_mean_deg) + " deg, " +
      g6(ref.wall_seconds) + " s" + (ref.ok ? "" : " FAILED: " + ref.failure));
  // Noise floor of the observable: the reference against itself at twice its dt.
  const auto ref2 = o.no_drum ? acc::DrumResult{} : acc::drum(ref_v, ds, 2.0 * ref_dt);
  for (const auto& v : drum_variants) {
    const auto si = acc::drum_stability(v, ds);
    for (double dt : acc::dt_grid(v, si.omega_max, si.gamma_max, o.quick ? 8.0 : 3.0)) {
      const auto r = acc::drum(v, ds, dt);
      Row t = mk("drum", "theta_deg", v.name, dt, dt / si.dt_limit, si.omega_max * dt, si.gamma_max * dt);
      t.ok = r.ok && ref.ok;
      t.failure = r.failure;
      if (t.ok) {
        t.error = t.error_max = std::abs(r.theta_mean_deg - ref.theta_mean_deg);
        t.wall_per_sim_s = r.wall_seconds / r.sim_seconds;
        t.sphere_steps_per_s = r.sphere_steps_per_s;
      }
      rows.push_back(t);
      Row d = t;
      d.metric = "divergence_grains";
      if (d.ok) d.error = d.error_max = acc::divergence(r, ref);
      rows.push_back(d);
    }
    log("drum " + v.name + " done");
  }

  // ---- fits: err = C (omega dt)^p on the asymptotic range (dt <= scheme default) ----
  json fits = json::array();
  std::map<std::pair<std::string, std::string>, std::vector<const Row*>> groups;
  for (const auto& r : rows)
    if (r.ok) groups[{r.problem + "/" + r.metric, r.variant}].push_back(&r);
  for (const auto& [key, rs] : groups) {
    std::vector<double> x, e;
    for (const Row* r : rs) {
      const auto v = std::find_if(variants.begin(), variants.end(), [&](const auto& q) { return q.name == r->variant; });
      const double safety = engine::scheme_limits(v->scheme, v->corrector).default_safety;
      if (r->dt_over_limit > safety * 1.01) continue;
      x.push_back(r->problem == "collision_overdamped" ? r->gamma_dt : (r->problem == "drum" ? r->dt : r->omega_dt));
      e.push_back(r->error_max);
    }
    const auto f = acc::fit_power(x, e, key.first.rfind("drum", 0) == 0 ? 0.0 : 1e-12);
    fits.push_back({{"problem", key.first}, {"variant", key.second}, {"ok", f.ok}, {"C", f.C}, {"p", f.p},
                    {"points", f.points},
                    {"x", key.first.rfind("collision_overdamped", 0) == 0 ? "gamma_dt" : (key.first.rfind("drum", 0) == 0 ? "dt" : "omega_dt")}});
  }

  // ---- error model: err = C_w (omega dt)^p_w + C_g (gamma dt)^p_g, worst case over phases of
  // the restitution and contact-time errors; p from least squares in log-log, C the upper
  // envelope of the fitted points (the model bounds every measured point it was fitted on).
  json model = json::array();
  std::ostringstream snippet;
  for (const auto& v : variants) {
    const double safety = engine::scheme_limits(v.scheme, v.corrector).default_safety;
    auto worst = [&](const std::string& problem) {
      std::map<double, std::pair<double, double>> by_dt;  // dt -> (x, worst err)
      for (const auto& r : rows) {
        if (r.problem != problem || r.variant != v.name || !r.ok || r.dt_over_limit > safety * 1.01) continue;
        auto& slot = by_dt[r.dt];
        slot.first = problem == "collision_undamped" ? r.omega_dt : r.gamma_dt;
        slot.second = std::max(slot.second, r.error_max);
      }
      return by_dt;
    };
    const auto und = worst("collision_undamped");
    std::vector<double> xw, ew;
    for (const auto& [dt, xe] : und) xw.push_back(xe.first), ew.push_back(xe.second);
    auto fw = acc::fit_power(xw, ew, 1e-12);
    double Cw = 0;
    for (std::size_t i = 0; i < xw.size(); ++i)
      if (ew[i] > 1e-12) Cw = std::max(Cw, ew[i] / std::pow(xw[i], fw.p));
    // Damping term on the underdamped residual (same omega dt grid: omega0 is the same).
    const auto udd = worst("collision_underdamped");
    std::vector<double> xg, eg;
    for (const auto& [dt, xe] : udd) {
      const double res = xe.second - Cw * std::pow(c_w0_omega(dt, w0), fw.p);
      if (res > 1e-12) xg.push_back(xe.first), eg.push_back(res);
    }
    // The damping term is first order by construction: the damping force gamma m_eff v0
    // switches on at contact start between two steps (an impulse error ~ gamma dt).
    acc::PowerFit fg;
    fg.p = 1.0;
    fg.points = static_cast<int>(xg.size());
    double Cg = 0;
    for (std::size_t i = 0; i < xg.size(); ++i) Cg = std::max(Cg, eg[i] / xg[i]);
    model.push_back({{"variant", v.name}, {"Cw", Cw}, {"pw", fw.p}, {"points_w", fw.points}, {"Cg", Cg}, {"pg", fg.p},
                     {"points_g", fg.points}});
    snippet << "constexpr Fit k" << v.name << "{" << Cw << ", " << fw.p << ", " << Cg << ", " << fg.p << "};\n";
  }
  log("error model fitted");
  const double wall = elapsed();
  json out = {{"quick", o.quick}, {"wall_seconds", wall}, {"phases", phases}, {"dt_ratio", ratio},
              {"gas", {{"spheres", gs.spheres}, {"sim_time", gs.sim_time}}},
              {"drum", {{"grains", ds.grains}, {"diameter", ds.diameter}, {"omega", ds.omega},
                        {"rotate_time", ds.rotate_time}, {"reference_variant", ref_v.name}, {"reference_dt", ref_dt},
                        {"reference_theta_deg", ref.theta_mean_deg}, {"reference_ok", ref.ok},
                        {"reference_wall_seconds", ref.wall_seconds},
                        {"noise_floor_theta_deg", ref2.ok ? std::abs(ref2.theta_mean_deg - ref.theta_mean_deg) : -1.0},
                        {"noise_floor_divergence", ref2.ok ? acc::divergence(ref2, ref) : -1.0}}},
              {"rows", json::array()}, {"fits", fits}, {"error_model", model},
              {"error_model_snippet", snippet.str()}};
  for (const auto& r : rows) out["rows"].push_back(row_json(r));

  if (!o.out.empty()) {
    namespace fs = std::filesystem;
    fs::create_directories(o.out);
    const fs::path dir(o.out);
    std::ostringstream csv;
    csv << "problem,metric,variant,dt,dt_over_limit,omega_dt,gamma_dt,error,error_max,wall_per_sim_s,"
           "sphere_steps_per_s,cost_ns_per_sphere_tc,ok,failure\n";
    for (const auto& r : rows)
      csv << r.problem << ',' << r.metric << ',' << r.variant << ',' << r.dt << ',' << r.dt_over_limit << ','
          << r.omega_dt << ',' << r.gamma_dt << ',' << r.error << ',' << r.error_max << ',' << r.wall_per_sim_s
          << ',' << r.sphere_steps_per_s << ',' << r.cost_ns_per_sphere_tc << ',' << (r.ok ? 1 : 0) << ",\""
          << r.failure.substr(0, 120) << "\"\n";
    write_file(dir / "accuracy.csv", csv.str());
    std::ostringstream md;
    md << "# Accuracy study (" << (o.quick ? "--quick" : "full") << "), wall time " << g6(wall) << " s\n\n";
    md << "| problem | metric | variant | dt | dt/limit | omega dt | error (mean) | error (max) | wall s / sim s | sphere-steps/s | ns/sphere/t_c |\n";
    md << "|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& r : rows)
      md << "| " << r.problem << " | " << r.metric << " | " << r.variant << " | " << g6(r.dt) << " | "
         << g6(r.dt_over_limit) << " | " << g6(r.omega_dt) << " | " << (r.ok ? g6(r.error) : "failed") << " | "
         << g6(r.error_max) << " | " << g6(r.wall_per_sim_s) << " | " << g6(r.sphere_steps_per_s) << " | "
         << g6(r.cost_ns_per_sphere_tc) << " |\n";
    md << "\n## Fits err = C x^p (dt <= the scheme's default dt)\n\n| problem | variant | x | C | p | points |\n|---|---|---|---|---|---|\n";
    for (const auto& f : fits)
      md << "| " << f["problem"].get<std::string>() << " | " << f["variant"].get<std::string>() << " | "
         << f["x"].get<std::string>() << " | " << g6(f["C"].get<double>()) << " | " << g6(f["p"].get<double>())
         << " | " << f["points"].get<int>() << " |\n";
    md << "\n## Error model (restitution / contact time, worst phase)\n\n| variant | C_w | p_w | C_g | p_g |\n|---|---|---|---|---|\n";
    for (const auto& m : model)
      md << "| " << m["variant"].get<std::string>() << " | " << g6(m["Cw"].get<double>()) << " | " << g6(m["pw"].get<double>())
         << " | " << g6(m["Cg"].get<double>()) << " | " << g6(m["pg"].get<double>()) << " |\n";
    write_file(dir / "accuracy.md", md.str());
    write_file(dir / "pareto_collision.svg",
               plot(rows, "collision_underdamped", "restitution", false,
                    "Underdamped collision: restitution error against cost",
                    "cost: ns per sphere per contact time (measured ns/sphere-step x t_c/dt)", "|e - e_exact| / e_exact"));
    write_file(dir / "pareto_overdamped.svg",
               plot(rows, "collision_overdamped", "overlap", false, "Overdamped collision: overlap error against cost",
                    "cost: ns per sphere per 1/omega0", "|xi - xi_exact| / xi_max"));
    write_file(dir / "pareto_gas.svg", plot(rows, "gas", "energy_drift", true, "Undamped gas: energy drift against cost",
                                            "wall s per simulated s (measured)", "max |E - E0| / E0"));
    write_file(dir / "pareto_drum.svg", plot(rows, "drum", "theta_deg", true, "Small drum: mean Theta error against cost",
                                             "wall s per simulated s (measured)", "|Theta - Theta_ref| (deg)"));
  }
  log("total");
  if (o.json_out) std::printf("%s\n", out.dump(1).c_str());
  else std::printf("accuracy study: %zu rows, %.1f s wall%s\n", rows.size(), wall, o.out.empty() ? " (use --out DIR for the tables)" : "");
  return 0;
}

}  // namespace granular::bench
