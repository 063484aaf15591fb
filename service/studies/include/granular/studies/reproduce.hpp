// The reproduction of Pöschel & Buchholtz's figures 2-6 and table (`granulard reproduce`):
// runs the experiments on a worker pool and writes SVG figures, CSV data and results.md.
#pragma once

#include <cstdint>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include "granular/studies/pool.hpp"

namespace granular::studies {

/// Runs a plan's jobs and returns their outputs in job order, calling `on_done` (serialised)
/// after each: run_pool in this process, or a daemon's executor (granulard reproduce --url).
using PlanRunner = std::function<std::vector<RunOutput>(
    const std::vector<Job>& jobs, const std::function<void(std::size_t, const RunOutput&)>& on_done)>;

struct ReproduceOptions {
  std::string preset = "quick";  ///< quick | paper | smoke (a few runs of seconds, for tests)
  int seeds = 3;
  int workers = 2;
  std::string out_dir;
  bool dry_run = false;          ///< print the plan and the estimate only
  /// > 0: no run starts later than this after the start (unit: minutes); the report is
  /// then written from the runs done (OUT/runs/ keeps them for the next reproduce) and
  /// says which parts are partial. Local runs only (not with `runner`).
  double budget_minutes = 0.0;
  /// Write the report from the runs in out_dir/runs/ and start none (the missing ones are
  /// listed as for a budget; exit status 3 when some are missing).
  bool report_only = false;
  /// Experiments to run (experiment_tags(): theta_omega, theta_stiffness, xi_map,
  /// heap_growth, heap_platform, phi_shape, phi_shape_paper_y, lammps, units, paper_drum); empty = all. The
  /// report leaves the others empty.
  std::vector<std::string> only;
  PlanRunner runner;             ///< empty: run_pool on `workers` threads in this process
  /// Local runs: every run in progress writes OUT/runs/<key>.partial this often (minutes of
  /// wall time) and a later reproduce resumes it from there (0: no checkpoints).
  double checkpoint_minutes = 5.0;
  /// Test hook (no command-line option): each run stops after this many steps in this
  /// process, checkpointed there, as a kill just after a checkpoint would leave it.
  std::uint64_t interrupt_after_steps = 0;
};
/// The experiment tags of a reproduction, in plan order.
std::vector<std::string> experiment_tags();
/// Runs the paper's experiments, writes figures (SVG), raw data (CSV) and results.md into
/// out_dir, and each finished run to out_dir/runs/<key>.json as it ends; a run whose file
/// there matches (tag and every parameter) is read back instead of run again. Returns 0 on
/// success, 1 when runs failed, 3 when the budget (or report_only) left runs not run, 2 on
/// bad options.
int reproduce(const ReproduceOptions& options, std::ostream& log);

}  // namespace granular::studies
