// Runs of scenes to their end, one engine thread each, on a pool of worker threads: the
// threads live here, above the engine, which parallelises only its own force loop.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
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
  bool interrupted = false;  ///< stopped by Checkpoints::interrupt_after_steps: left in its partial, unfinished
  std::string built_by;      ///< reproduce: the commit and engine version that ran it (its run file's)
  /// Each resume from a partial, in order: "<build that wrote it> at t = <sim time> T" (a run
  /// finished over several sessions, perhaps by several builds of one engine version).
  std::vector<std::string> resumed_from;
  double get(const std::string& key, double fallback = 0.0) const;
};

/// Checkpoints of the runs in progress (reproduce's local runner): a run writes
/// dir/<run_key>.partial (partial_run.hpp) every `period_seconds` of wall time, and a run
/// that finds its partial there resumes from it instead of starting again.
struct Checkpoints {
  std::filesystem::path dir;
  double period_seconds = 300.0;  ///< 0: none written (an existing partial is still resumed)
  /// Test hook: a run stops after this many steps taken in this call (0: never), writing its
  /// checkpoint there first, as a kill right after that checkpoint leaves it.
  std::uint64_t interrupt_after_steps = 0;
  /// "resumed <key> at t = ...", a partial ignored and why, an interruption; called
  /// from the worker threads (the callee serialises).
  std::function<void(const std::string&)> log;
  /// run_pool: whether job i's result was kept by `on_done` (its run file written); its
  /// partial is removed only then. Empty: always.
  std::function<bool(std::size_t)> kept;
};

/// Runs one scene to the end; with `checkpoints`, resumed from its partial and checkpointed
/// while it runs.
RunOutput run_to_completion(const scenes::ScenarioParams& params, const std::string& tag = {},
                            const Checkpoints* checkpoints = nullptr);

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
/// later than that after the call: the rest come back with `not_started`. With `checkpoints`
/// every run is checkpointed and resumed as run_to_completion says, and a finished run's
/// partial is removed after `on_done` if Checkpoints::kept says so; an interrupted run gets no
/// `on_done`.
std::vector<RunOutput> run_pool(const std::vector<Job>& jobs, int workers,
                                const std::function<void(std::size_t, const RunOutput&)>& on_done = {},
                                double budget_seconds = 0.0, const Checkpoints* checkpoints = nullptr);

}  // namespace granular::studies
