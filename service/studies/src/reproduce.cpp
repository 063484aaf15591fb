// `granulard reproduce`: checks the options, prints the plan (and its estimate), reads back
// the runs already done (OUT/runs/), runs the rest on the worker pool with a progress line
// per run, each saved as it ends, then writes the report's sections from the runs done.
#include "granular/studies/reproduce.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <optional>

#include "drum/drum.hpp"
#include "partial_run.hpp"
#include "plan.hpp"
#include "report.hpp"
#include "run_files.hpp"

namespace granular::studies {

using namespace scenes;

namespace {

/// A reason the options cannot run, or empty.
std::string bad_options(const ReproduceOptions& o) {
  if (o.preset != "quick" && o.preset != "standard" && o.preset != "paper" && o.preset != "smoke")
    return "unknown preset '" + o.preset + "' (quick, standard, paper or smoke)";
  if (o.seeds < 1 || o.out_dir.empty()) return "need --seeds >= 1 and --out DIR";
  if (!(o.budget_minutes >= 0)) return "--budget-minutes must be >= 0";
  if (!(o.checkpoint_minutes >= 0) || o.checkpoint_minutes > 1e6) return "--checkpoint-minutes must be in [0, 1e6]";
  if (o.budget_minutes > 0 && o.runner) return "--budget-minutes bounds the runs of this process; with --url the daemon runs them";
  if (o.report_only && (o.dry_run || o.budget_minutes > 0 || o.runner))
    return "--report-only starts no run: it takes none of --dry-run, --budget-minutes, --url";
  const auto tags = experiment_tags();
  for (const auto& tag : o.only)
    if (std::find(tags.begin(), tags.end(), tag) == tags.end()) return "unknown experiment '" + tag + "' in --only";
  return {};
}

std::string readable(double secs) {
  if (!std::isfinite(secs)) return "no estimate";
  if (secs < 120) return f3(secs, 0) + " s";
  if (secs < 7200) return f3(secs / 60.0, 1) + " min";
  return f3(secs / 3600.0, 1) + " h";
}

/// Estimates every run: steps from its own parameters, the cost per step measured once per
/// experiment and model; prints them grouped so, and the total on `o.workers` workers.
void print_estimate(const Plan& plan, const ReproduceOptions& o, std::ostream& log) {
  struct PerKey {
    Estimate first;
    int runs = 0;
    double seconds = 0, steps = 0;
  };
  std::map<std::string, PerKey> per_key;
  for (const auto& j : plan.jobs) {
    // The stiffness check's factors apart: their dt differ when Y, not the damping, bounds it.
    std::string key = j.tag + "/" + model_label(j.params) + (j.tag == "theta_stiffness" ? " Y x" + f3(drum_stiffening(j.params), 0) : "");
    if (const auto* h = j.tag == "units" ? hypothesis_of(j.params) : nullptr) key = j.tag + "/" + h->name + " " + units_config(j.params);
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
  double total = 0;
  std::map<std::string, std::pair<int, double>> per_part;  // experiment tag: runs, CPU seconds
  for (const auto& [key, k] : per_key) {
    if (k.runs == 0) continue;
    log << "  " << key << ": " << k.runs << " runs, dt " << k.first.dt << " T, " << f3(k.steps / k.runs, 0)
        << " steps, " << k.first.spheres << " spheres (mean over the steps), ~" << readable(k.seconds / k.runs) << " each\n";
    total += k.seconds;
    auto& part = per_part[key.substr(0, key.find('/'))];
    part.first += k.runs, part.second += k.seconds;
  }
  for (const auto& [tag, part] : per_part)
  {
    const auto scope = part_scope(o.preset, tag);
    log << "  part " << tag << ": " << part.first << " runs, " << readable(part.second) << " of one core" << (scope.empty() ? "" : "; " + scope)
        << "\n";
  }
  for (const auto& u : plan.units)  // every hypothesis, run or not (units.hpp)
    log << "  units " << u.hypothesis.name << ": Fr " << f3(u.study.froude, 5) << ", strain " << u.study.strain << ", damping ratio "
        << u.study.damping_ratio << ", Xi " << u.study.xi << " (fig. 2's drum: " << u.paper.xi << "), base overlap "
        << f3(u.study.base_overlap, 4)
        << (!u.study.healthy ? " OVER THE LIMIT" : u.study.well_inside ? "" : " (healthy, not well inside: over a quarter of the limit)")
        << "; fig. 2 at D = 260 ~" << readable(u.fig2_seconds) << "; "
        << (u.planned ? "planned, dearest run ~" + readable(u.run_seconds_max) + ", all ~" + readable(u.total_seconds) : "not planned")
        << (u.why_not.empty() ? "" : "; " + u.why_not) << "\n";
  log << "estimated cost: " << readable(total) << " of one core; ";
  log << "estimated time: " << f3(total / 3600.0 / std::max(1, o.workers), 1) << " h on " << o.workers
      << " worker(s) (" << f3(total / 86400.0 / 365.0 / std::max(1, o.workers), 2) << " years)\n";
  log.flush();
}

/// Local runs start by priority (the standard plan's wanted-first order: its drums at Omega_0
/// seed by seed, ...; every heap part shares one priority), then cheapest first by the dry-run
/// estimate, then in plan order: a session that a stop ends has finished as many runs as it
/// could, and a run longer than a session goes on from its partial in the next. Sets each
/// job's priority to its rank (priorities are not in the keys: every run file is still read)
/// and returns the estimates (one core, s) in job order.
std::vector<double> order_cheapest_first(std::vector<Job>& jobs) {
  std::vector<double> seconds(jobs.size(), std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < jobs.size(); ++i)
    if (const auto e = estimate(jobs[i].params); const auto* est = std::get_if<Estimate>(&e)) seconds[i] = est->wall_seconds;
  std::vector<std::size_t> order(jobs.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) {
    return jobs[a].priority != jobs[b].priority ? jobs[a].priority < jobs[b].priority : seconds[a] < seconds[b];
  });
  for (std::size_t k = 0; k < order.size(); ++k) jobs[order[k]].priority = static_cast<int>(k);
  return seconds;
}

/// The dry run's start order of the local runs (order_cheapest_first), with the cumulated
/// one-core time: how far a session of so many hours gets.
void print_order(const std::vector<Job>& jobs, const std::vector<double>& seconds, std::ostream& log) {
  std::vector<std::size_t> order(jobs.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return jobs[a].priority < jobs[b].priority; });
  log << "start order (local runs: by the plan's priority, then cheapest first by the estimate; one core, cumulated):\n";
  double sum = 0;
  for (std::size_t k = 0; k < order.size(); ++k) {
    const auto& j = jobs[order[k]];
    sum += seconds[order[k]];
    log << "  " << k + 1 << ". " << run_key(j) << " " << j.tag << " " << point_of(j) << " seed " << j.params.seed << ": ~"
        << readable(seconds[order[k]]) << " (" << readable(sum) << ")\n";
  }
}

/// Runs `jobs` on the pool (or o.runner), one progress line per finished run; `on_done`
/// gets each finished run with its index in `jobs`.
std::vector<RunOutput> run_plan(const std::vector<Job>& jobs, const ReproduceOptions& o, const std::filesystem::path& runs_dir,
                                std::ostream& log, RunTotals& totals, const std::function<bool(std::size_t, RunOutput&)>& keep) {
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t finished = 0;
  std::mutex log_mu;  // the pool's workers log resumes and interruptions while others finish
  Checkpoints cp;
  cp.dir = runs_dir;
  cp.period_seconds = o.checkpoint_minutes * 60.0;
  cp.interrupt_after_steps = o.interrupt_after_steps;
  cp.log = [&](const std::string& line) {
    std::lock_guard lock(log_mu);
    log << line << "\n";
    log.flush();
  };
  // Every local run looks for its partial, also with --checkpoint-minutes 0 (which writes none).
  const bool checkpointing = !o.runner;
  std::vector<char> written(jobs.size(), 0);
  cp.kept = [&](std::size_t i) { return written[i] != 0; };
  const auto on_done = [&](std::size_t i, const RunOutput& r) {
    std::lock_guard lock(log_mu);
    ++finished;
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    log << "  [" << finished << "/" << jobs.size() << " " << f3(el / 60.0, 1) << " min] " << r.tag << " "
        << model_label(r.params) << " seed " << r.params.seed << ": " << f3(r.wall_seconds, 1) << " s"
        << (r.error.empty() ? "" : "  FAILED: " + r.error);
    for (const char* k : {"theta_mean_deg", "phi_deg", "phi_half_deg", "avalanches", "avalanche_max", "grains_removed", "max_overlap",
                          "rotation_start", "sim_time", "steps"}) {
      const double v = r.get(k, std::nan(""));
      if (!std::isnan(v)) log << " " << k << "=" << f3(v, 2);
    }
    log << "\n";
    log.flush();
    RunOutput kept = r;
    written[i] = keep(i, kept);
    if (!written[i])
      log << "  could not write runs/" << run_key(jobs[i]) << ".json; its partial (if any) is kept to resume from\n";
  };
  auto results = o.runner ? o.runner(jobs, on_done)
                          : run_pool(jobs, o.workers, on_done, o.budget_minutes * 60.0, checkpointing ? &cp : nullptr);
  totals.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return results;
}

}  // namespace

int reproduce(const ReproduceOptions& o, std::ostream& log) {
  if (const auto why = bad_options(o); !why.empty()) {
    log << "reproduce: " << why << "\n";
    return 2;
  }
  Plan plan = make_plan(o);
  if (!o.only.empty())
    std::erase_if(plan.jobs, [&](const Job& j) { return std::find(o.only.begin(), o.only.end(), j.tag) == o.only.end(); });
  log << "reproduce: preset " << o.preset << ", " << plan.seeds << " seed(s), " << plan.jobs.size() << " runs "
      << (o.runner ? "on the daemon's executor (--url)" : "on " + std::to_string(o.workers) + " worker(s)") << "\n";
  const auto seconds = o.runner ? std::vector<double>{} : order_cheapest_first(plan.jobs);
  if (o.preset == "paper" || o.dry_run) {
    print_estimate(plan, o, log);
    if (o.dry_run && !o.runner) print_order(plan.jobs, seconds, log);
    if (o.dry_run) return 0;
  }
  std::filesystem::create_directories(o.out_dir);
  const std::filesystem::path out(o.out_dir);
  const auto runs_dir = out / "runs";
  std::filesystem::create_directories(runs_dir);
  // One reproduce at a time on a folder that it writes (not --report-only, which only reads).
  std::optional<RunsLock> lock;
  if (!o.report_only && !lock.emplace(runs_dir).held()) {
    log << "reproduce: another reproduce is using " << runs_dir.string() << " (its lock is held); one reproduce per --out\n";
    return 2;
  }
  const double om0 = plan.omegas.front();
  // What the report reads of each run (run_files.hpp): fig. 2's series only at Omega_0 and on
  // the paper's material, every heap's series, the final frame where a snapshot is drawn.
  const auto trim = [&](const Job& j, RunOutput& r) {
    const bool sweep_drum = j.tag == "theta_omega" || j.tag == "theta_stiffness" || j.tag == "xi_map" || j.tag == "lammps";
    const bool series = !sweep_drum || (j.tag == "theta_omega" && drum_spec(j.params).omega == om0);
    const bool frame = j.params.seed == 1 && (j.tag == "theta_omega" ? drum_spec(j.params).omega == om0
                                                                      : j.tag == "heap_growth" || j.tag == "heap_platform" || j.tag == "paper_drum");
    trim_for_report(r, series, frame);
  };
  // Resume: every run whose file matches the plan's run is read back, the rest is run.
  std::vector<RunOutput> results(plan.jobs.size());
  std::vector<char> have(plan.jobs.size(), 0);
  std::vector<Job> todo;
  std::vector<std::size_t> todo_index;
  std::error_code ec;
  if (lock)  // a temp file now is a write a kill cut short: no process of ours is writing it
    for (const auto& e : std::filesystem::directory_iterator(runs_dir, ec))
      if (e.path().extension() == ".tmp") std::filesystem::remove(e.path(), ec);
  for (std::size_t i = 0; i < plan.jobs.size(); ++i) {
    std::string why;
    if (auto r = load_run(runs_dir, plan.jobs[i], &why)) {
      results[i] = std::move(*r), have[i] = 1;
      // A kill between the run file's rename and the partial's removal left both.
      if (lock) std::filesystem::remove(partial_path(runs_dir, run_key(plan.jobs[i])), ec);
      continue;
    }
    if (!why.empty()) log << "  ignored runs/" << run_key(plan.jobs[i]) << ".json (" << plan.jobs[i].tag << "): it " << why << "; run again\n";
    todo.push_back(plan.jobs[i]), todo_index.push_back(i);
  }
  log << "reproduce: reused " << plan.jobs.size() - todo.size() << " of " << plan.jobs.size() << " runs (" << runs_dir.string()
      << "), " << todo.size() << (o.report_only ? " not run (--report-only: none started)" : " to run");
  if (o.budget_minutes > 0) log << ", none started after " << f3(o.budget_minutes, 1) << " min";
  log << "\n";
  log.flush();
  RunTotals totals;
  totals.reused = static_cast<int>(plan.jobs.size() - todo.size());
  if (!o.report_only)
    run_plan(todo, o, runs_dir, log, totals, [&](std::size_t k, RunOutput& r) {
      trim(todo[k], r);
      r.built_by = built_here() + (o.runner ? " (through a daemon)" : "");
      const bool saved = save_run(runs_dir, todo[k], r);
      results[todo_index[k]] = std::move(r), have[todo_index[k]] = 1;
      return saved;
    });
  std::vector<RunOutput> done;
  for (std::size_t i = 0; i < plan.jobs.size(); ++i)
    if (have[i]) done.push_back(std::move(results[i]));
  for (const auto& r : done) {
    totals.failures += !r.error.empty(), totals.run_seconds += r.wall_seconds;
    if (std::isfinite(r.cpu_seconds)) totals.cpu_seconds += r.cpu_seconds, ++totals.cpu_known;
  }
  totals.completeness = completeness(plan, have);
  const Runs runs{done};
  Findings f;
  f.drum = report_drum(runs, om0, out);
  f.growth = report_heap_growth(runs, out);
  f.avalanches = report_platform(runs, out);
  f.phi_shape = report_phi_shape(runs, f.growth, out);
  f.lammps = report_lammps(runs, out);
  write_snapshots(runs, om0, out);
  const std::string md = results_markdown(o, runs, totals, om0, f) + paper_drum_markdown(runs, plan, totals.completeness, out) +
                         units_markdown(runs, plan.units, totals.completeness, out);
  write_file(out / "results.md", md);
  log << md;
  return totals.failures ? 1 : totals.completeness.complete() ? 0 : 3;
}

}  // namespace granular::studies
