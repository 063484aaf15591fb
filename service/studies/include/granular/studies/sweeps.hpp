// Sweeps and the reproduction of the paper's figures 2-6 and its table of numbers.
// Used by `granulard reproduce`: the studies layer above the scenes (it runs the worker pool
// and writes the files; the scenes only compute).
#pragma once

#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include "granular/scenes/analysis.hpp"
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
  double get(const std::string& key, double fallback = 0.0) const;
};

/// Runs one scene to the end.
RunOutput run_to_completion(const scenes::ScenarioParams& params, const std::string& tag = {});

struct Job {
  scenes::ScenarioParams params;
  std::string tag;
  double cost = 1.0;  ///< relative cost; the pool starts the dearest jobs first
};
/// Runs `jobs` on `workers` threads (one engine thread each); results in job order.
/// `on_done` is called (serialised) after each job.
std::vector<RunOutput> run_pool(const std::vector<Job>& jobs, int workers,
                                const std::function<void(std::size_t, const RunOutput&)>& on_done = {});

// ---- sweeps ----
struct SweepPoint {
  double x = 0.0;             ///< swept value (Omega, S, ...)
  scenes::MeanSd y;           ///< over seeds
  std::vector<double> values; ///< one per seed
};
/// Theta against Omega: one job per (Omega, seed). Duration in revolutions is kept, so
/// every Omega sees the same rotation angle.
std::vector<Job> theta_omega_jobs(const scenes::ScenarioParams& base, const std::vector<double>& omegas, int seeds);
struct ThetaOmegaSweep {
  std::vector<SweepPoint> points;  ///< x = Omega (1/T), y = mean Theta (deg)
  scenes::CriticalFit fit;         ///< Omega ~ (Theta - Theta_c)^m
};
ThetaOmegaSweep theta_omega_analyse(const std::vector<const RunOutput*>& runs);

/// Factor on Y and alpha for Phi(S) heaps of composite grains whose thinnest corner has
/// L/r = x: (x/4)^2 above 4, so that corner's overlap relative to its radius stays as at
/// L/r = 4 with the unscaled Y.
double phi_shape_stiffening(double L_over_r);
/// Phi against S at constant grain mass: one heap per (L/r, seed), fixed_mass on, every
/// ratio with Y and alpha times `stiffening` (one material for the whole series).
std::vector<Job> phi_shape_jobs(const scenes::ScenarioParams& base, const std::vector<double>& ratios, int seeds,
                                double stiffening = 1.0);
struct PhiShapeSweep {
  std::vector<SweepPoint> below, above;  ///< x = S; L/r <= 9.657 and L/r >= 9.657
  double s_at_max = 0.0;                 ///< S of the highest mean Phi
  double ratio_at_max = 0.0;
  double phi_max = 0.0, phi_max_sd = 0.0;
};
PhiShapeSweep phi_shape_analyse(const std::vector<const RunOutput*>& runs);

// ---- reproduction ----
struct ReproduceOptions {
  std::string preset = "quick";  ///< quick | paper
  int seeds = 3;
  int workers = 2;
  std::string out_dir;
  bool dry_run = false;          ///< print the plan and the estimate only
  /// Experiments to run (tags: theta_omega, heap_growth, heap_platform, phi_shape,
  /// phi_shape_paper_y, lammps); empty = all. The report leaves the others empty.
  std::vector<std::string> only;
};
/// The experiment tags of a reproduction, in plan order.
std::vector<std::string> experiment_tags();
/// Runs the paper's experiments, writes figures (SVG), raw data (CSV) and results.md into
/// out_dir. Returns 0 on success, 1 when runs failed, 2 on bad options.
int reproduce(const ReproduceOptions& options, std::ostream& log);

}  // namespace granular::studies
