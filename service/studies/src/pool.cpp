// Runs of scenes to their end and the worker pool that runs many of them (dearest first).
#include "granular/studies/pool.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <ctime>
#include <cstdint>
#include <mutex>
#include <thread>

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

RunOutput run_to_completion(const ScenarioParams& params, const std::string& tag) {
  RunOutput out;
  out.params = params;
  out.tag = tag;
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = thread_cpu_seconds();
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
  // The energy books' totals (M L^2/T^2), beside the residual the summary has: what the
  // literal damping's net dissipation is against the walls' work (issue 15, item 6).
  const auto books = run.simulation().energy();
  out.summary.emplace_back("energy_dissipated", books.dissipated);
  out.summary.emplace_back("energy_wall_work", books.wall_work);
  out.final_frame = run.frame();
  out.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.cpu_seconds = params.threads > 1 ? std::nan("") : thread_cpu_seconds() - cpu0;  // more threads: not this thread's alone
  return out;
}

Job seeded_job(ScenarioParams params, int seed, std::string tag, double cost) {
  params.seed = static_cast<std::uint64_t>(seed);
  return {std::move(params), std::move(tag), cost};
}

std::vector<RunOutput> run_pool(const std::vector<Job>& jobs, int workers,
                                const std::function<void(std::size_t, const RunOutput&)>& on_done, double budget_seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<RunOutput> out(jobs.size());
  for (auto& r : out) r.not_started = true;
  std::vector<std::size_t> order(jobs.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  // By priority, then dearest first, so the pool does not end on one long job.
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

}  // namespace granular::studies
