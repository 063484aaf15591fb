// Runs of scenes to their end, one engine thread each, on a pool of worker threads: the
// threads live here, above the engine, which parallelises only its own force loop.
#pragma once

#include <cstddef>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "granular/scenes/scenario.hpp"

namespace granular::studies {

/// Everything a finished run leaves for analysis.
struct RunOutput {
  scenes::ScenarioParams params;
  std::string tag;  ///< experiment label, e.g. "drum", "theta_omega", "heap_growth"
  scenes::Summary summary;
  std::vector<scenes::Sample> samples;
  std::vector<scenes::DomainEvent> events;
  scenes::Frame final_frame;
  std::string error;  ///< build error or engine failure; empty when fine
  double wall_seconds = 0.0;
  double cpu_seconds = std::numeric_limits<double>::quiet_NaN();  ///< CPU time of the thread that ran it (the engine's one thread); NaN when not known
  bool not_started = false;  ///< run_pool's budget ran out before this job could start
  std::string built_by;      ///< reproduce: the commit and engine version that ran it (its run file's)
  double get(const std::string& key, double fallback = 0.0) const;
};

/// Runs one scene to the end.
RunOutput run_to_completion(const scenes::ScenarioParams& params, const std::string& tag = {});

struct Job {
  scenes::ScenarioParams params;
  std::string tag;
  double cost = 1.0;  ///< relative cost; the pool starts the dearest jobs first
  /// Lower starts first, before cost: a study cut short by a budget has its most wanted
  /// runs (standard: the drums at Omega_0, seed by seed).
  int priority = 0;
};
/// `params` with its seed set to `seed`, as a job.
Job seeded_job(scenes::ScenarioParams params, int seed, std::string tag, double cost);

/// Runs `jobs` on `workers` threads (one engine thread each); results in job order.
/// `on_done` is called (serialised) after each job. With `budget_seconds` > 0 no job starts
/// later than that after the call: the rest come back with `not_started`.
std::vector<RunOutput> run_pool(const std::vector<Job>& jobs, int workers,
                                const std::function<void(std::size_t, const RunOutput&)>& on_done = {},
                                double budget_seconds = 0.0);

}  // namespace granular::studies
