// Runs of scenes to their end and the worker pool that runs many of them (by priority, then dearest first).
#include "granular/studies/pool.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <ctime>
#include <cstdint>
#include <mutex>
#include <optional>
#include <thread>

#include "granular/engine/simulation.hpp"
#include "partial_run.hpp"
#include "run_files.hpp"

namespace granular::studies {

using namespace scenes;

double RunOutput::get(const std::string& key, double fallback) const {
  for (const auto& [k, v] : summary)
    if (k == key) return v;
  return fallback;
}

namespace {
/// CPU seconds of the calling thread: a run's cost apart from how busy the machine was.
double thread_cpu_seconds() {
  timespec ts{};
  if (clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts) != 0) return std::nan("");
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
}  // namespace

namespace {

std::string label(const ScenarioParams& p, const std::string& tag) {
  return tag + " " + std::string(p.grains.model == GrainModel::composite ? "composite" : "sphere") + " seed " +
         std::to_string(p.seed);
}

/// The run's partial read back and restored, or nothing (with a log line when one was there
/// but could not be used: the run then starts from scratch).
std::optional<ScenarioRun> resume(const ScenarioParams& params, const std::string& tag, const Checkpoints& cp,
                                  const std::filesystem::path& path, const std::string& identity, const std::string& key,
                                  RunOutput& out, double& wall_before, double& cpu_before) {
  std::string why;
  auto p = load_partial(path, identity, &why);
  if (p) {
    try {
      std::optional<ScenarioRun> run(ScenarioRun::restore(params, p->blob));
      out.samples = std::move(p->so_far.samples), out.events = std::move(p->so_far.events);
      wall_before = p->so_far.wall_seconds, cpu_before = p->so_far.cpu_seconds;
      out.resumed_from = std::move(p->so_far.resumed_from);
      out.resumed_from.push_back(p->build + " at t = " + std::to_string(p->sim_time) + " T");
      if (cp.log)
        cp.log("  resumed " + key + " (" + label(params, tag) + ") at t = " + std::to_string(p->sim_time) + " T, step " +
               std::to_string(p->step) + ", from runs/" + key + ".partial (written by " + p->build + ")");
      return run;
    } catch (const std::exception& e) {
      why = std::string("does not restore: ") + e.what();
    }
  }
  if (!why.empty() && cp.log) cp.log("  ignored runs/" + key + ".partial (" + label(params, tag) + "): it " + why + "; run from the start");
  return std::nullopt;
}

void drain(ScenarioRun& run, RunOutput& out) {
  auto s = run.drain_samples();
  out.samples.insert(out.samples.end(), s.begin(), s.end());
  auto e = run.drain_events();
  out.events.insert(out.events.end(), e.begin(), e.end());
}

}  // namespace

RunOutput run_to_completion(const ScenarioParams& params, const std::string& tag, const Checkpoints* cp) {
  RunOutput out;
  out.params = params;
  out.tag = tag;
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = thread_cpu_seconds();
  const auto since = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  };
  // The run's identity (what its key hashes) once: every checkpoint writes it.
  const std::string identity = cp ? run_identity(Job{params, tag}) : std::string();
  const std::string key = cp ? run_key(Job{params, tag}) : std::string();
  const auto partial = cp ? partial_path(cp->dir, key) : std::filesystem::path();
  double wall_before = 0.0, cpu_before = 0.0;  // of the sessions before this one (from the partial)
  std::optional<ScenarioRun> resumed =
      cp ? resume(params, tag, *cp, partial, identity, key, out, wall_before, cpu_before) : std::nullopt;
  if (!resumed) {
    auto built = ScenarioRun::build(params);
    if (auto* e = std::get_if<BuildError>(&built)) {
      out.error = e->pointer + ": " + e->message;
      return out;
    }
    resumed.emplace(std::move(std::get<ScenarioRun>(built)));
  }
  auto& run = *resumed;
  const auto cpu_now = [&] { return params.threads > 1 ? std::nan("") : cpu_before + thread_cpu_seconds() - cpu0; };
  auto last_checkpoint = std::chrono::steady_clock::now();
  const std::uint64_t interrupt = cp ? cp->interrupt_after_steps : 0;
  std::uint64_t steps_here = 0;
  while (!run.finished()) {
    const std::uint64_t before = run.simulation().step_count();
    const auto st = run.advance(interrupt > 0 ? std::min<std::uint64_t>(50000, interrupt - steps_here) : 50000);
    steps_here += run.simulation().step_count() - before;
    drain(run, out);
    if (!st.ok) {
      out.error = st.reason;
      break;
    }
    if (!cp || run.finished()) continue;
    const bool stop = interrupt > 0 && steps_here >= interrupt;
    if (stop || (cp->period_seconds > 0 && since(last_checkpoint) >= cp->period_seconds)) {
      // Samples and events drained above go into the partial beside the blob, which then
      // holds none: resumed, the run adds to them exactly what it would have.
      PartialRun p{identity, std::string(engine::engine_version()), std::string(build_id()),
                   run.simulation().time(), run.simulation().step_count(), {}, run.checkpoint()};
      std::swap(p.so_far.samples, out.samples), std::swap(p.so_far.events, out.events);
      p.so_far.resumed_from = out.resumed_from;
      p.so_far.wall_seconds = wall_before + since(t0), p.so_far.cpu_seconds = cpu_now();
      const bool saved = save_partial(partial, p);
      std::swap(p.so_far.samples, out.samples), std::swap(p.so_far.events, out.events);
      if (!saved && cp->log) cp->log("  could not write runs/" + key + ".partial (" + label(params, tag) + "); the run goes on");
      last_checkpoint = std::chrono::steady_clock::now();
    }
    if (stop) {
      out.interrupted = true;
      if (cp->log) cp->log("  interrupted " + key + " (" + label(params, tag) + ") at t = " + std::to_string(run.simulation().time()) +
                           " T (test hook: after " + std::to_string(steps_here) + " steps)");
      return out;
    }
  }
  drain(run, out);
  out.summary = run.summary();
  // The energy books' totals (M L^2/T^2), beside the residual the summary has: what the
  // literal damping's net dissipation is against the walls' work (issue 15, item 6).
  const auto books = run.simulation().energy();
  out.summary.emplace_back("energy_dissipated", books.dissipated);
  out.summary.emplace_back("energy_wall_work", books.wall_work);
  out.final_frame = run.frame();
  out.wall_seconds = wall_before + since(t0);
  out.cpu_seconds = cpu_now();  // more threads: not this thread's alone
  return out;
}

Job seeded_job(ScenarioParams params, int seed, std::string tag, double cost) {
  params.seed = static_cast<std::uint64_t>(seed);
  return {std::move(params), std::move(tag), cost};
}

std::vector<RunOutput> run_pool(const std::vector<Job>& jobs, int workers,
                                const std::function<void(std::size_t, const RunOutput&)>& on_done, double budget_seconds,
                                const Checkpoints* checkpoints) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<RunOutput> out(jobs.size());
  for (auto& r : out) r.not_started = true;
  std::vector<std::size_t> order(jobs.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  // By priority, then dearest first, so the pool does not end on one long job (reproduce's
  // local runs come with unique priorities, their rank cheapest first: the cost is then unused).
  std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) {
    return jobs[a].priority != jobs[b].priority ? jobs[a].priority < jobs[b].priority : jobs[a].cost > jobs[b].cost;
  });
  std::atomic<std::size_t> next{0};
  std::mutex mu;
  const auto over_budget = [&] {
    return budget_seconds > 0 &&
           std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >= budget_seconds;
  };
  auto work = [&] {
    for (std::size_t k; !over_budget() && (k = next.fetch_add(1)) < order.size();) {
      const std::size_t i = order[k];
      RunOutput r = run_to_completion(jobs[i].params, jobs[i].tag, checkpoints);
      std::lock_guard lock(mu);
      out[i] = std::move(r);
      if (out[i].interrupted) continue;
      if (on_done) on_done(i, out[i]);
      // Only once its result is kept: a kill before this, or a run file the disk refused,
      // leaves the partial to resume from.
      if (!checkpoints || (checkpoints->kept && !checkpoints->kept(i))) continue;
      const auto partial = partial_path(checkpoints->dir, run_key(jobs[i]));
      std::error_code ec;
      std::filesystem::remove(partial, ec);
      std::filesystem::remove(std::filesystem::path(partial) += ".tmp", ec);
    }
  };
  std::vector<std::thread> pool;
  for (int w = 0; w < std::max(1, workers); ++w) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  return out;
}

}  // namespace granular::studies
