// The reproduction's report, one function per section: each writes its figures and CSV
// into the output folder and returns what the results table (results.md) needs.
#pragma once

#include <filesystem>
#include <map>
#include <ostream>
#include <utility>
#include <string>
#include <vector>

#include "granular/plot/svg.hpp"
#include "granular/scenes/analysis.hpp"
#include "granular/studies/reproduce.hpp"
#include "granular/studies/sweeps.hpp"
#include "plan.hpp"

namespace granular::studies {

/// The finished runs, looked up by experiment tag (and grain model), in plan order.
struct Runs {
  const std::vector<RunOutput>& all;
  std::vector<const RunOutput*> select(const std::string& tag) const;
  std::vector<const RunOutput*> select(const std::string& tag, scenes::GrainModel model) const;
};

// ---- text and files ----
/// `v` with `prec` decimals (printf %.*f).
std::string f3(double v, int prec = 3);
/// "mean ± sd (n = N)"; "mean (n = 1)" for one seed, which has no spread; or a note that
/// nothing was measured.
std::string pm(const scenes::MeanSd& m, int prec = 1);
/// The standard error of a mean over seeds for an error bar: NaN (no bar) for fewer than 2
/// seeds, whose sem of 0 is not a measured error.
double seed_error(const scenes::MeanSd& m);
/// A spread or standard error for a CSV cell: empty for fewer than 2 seeds.
std::string csv_error(double e, std::size_t n);
/// "composite" or "sphere_<friction law>": the report's name of a run's grain model.
std::string model_label(const scenes::ScenarioParams& p);
void write_file(const std::filesystem::path& p, const std::string& s);
/// The values of one observable in time order; their times into `t` if given.
std::vector<double> samples_of(const RunOutput& r, const std::string& name, std::vector<double>* t = nullptr);
/// The values kept under `key`, none if there are none.
template <class Key, class V = double>
const std::vector<V>& values_of(const std::map<Key, std::vector<V>>& by, Key key) {
  static const std::vector<V> none;
  const auto it = by.find(key);
  return it == by.end() ? none : it->second;
}

// ---- sections ----
struct DrumFindings {
  ThetaOmegaSweep composite, sphere, sphere_cs;    ///< Theta(Omega) and its fit: composite, Haff-Werner, Cundall-Strack
  scenes::MeanSd theta_composite, theta_sphere, theta_sphere_cs;  ///< mean Theta at Omega_0 over seeds (deg)
  std::vector<const RunOutput*> runs;              ///< every drum run of Theta(Omega), the stiffness check and the Xi map
  /// Theta at Omega_0 (deg) over seeds 1 to kStiffnessSeeds, by model_label and drum_stiffening
  /// (theta_omega's runs at 4, theta_stiffness's above).
  std::map<std::string, std::map<double, scenes::MeanSd>> stiffness;
};
/// Fig. 2's two panels, with these titles, for the runs of `tag` at Omega `om`: Theta(t) and
/// v_bar(t) of seed 1 per model, the end of its transient dashed. Every seed's samples into
/// `ts_csv` when given.
std::pair<plot::PlotSpec, plot::PlotSpec> fig2_panels(const Runs& runs, const std::string& tag, double om, const std::string& theta_title,
                                                      const std::string& vbar_title, std::ostream* ts_csv);
/// Fig. 2 (Theta(t), v_bar(t) at Omega_0), fig. 3 (Theta(Omega) and the fit), the Xi map,
/// the stiffness check (theta_stiffness.svg) and their CSV.
DrumFindings report_drum(const Runs& runs, double omega0, const std::filesystem::path& out);

struct HeapGrowthFindings {
  /// Per run, by grain model: Phi over (0.4, 0.5] and (0.8, 1] of the final count, and
  /// their difference (deg).
  std::map<scenes::GrainModel, std::vector<double>> phi_half, phi_full, phi_change;
  /// Phi over (0.4, 0.5] of the final count, per (grain model, final count N).
  std::map<std::pair<scenes::GrainModel, int>, std::vector<double>> phi_half_by_n;
};
/// Heap slope against the grain count on an unbounded plane (heap_growth.svg, .csv).
HeapGrowthFindings report_heap_growth(const Runs& runs, const std::filesystem::path& out);

struct AvalancheFindings {
  std::vector<double> sizes_composite;  ///< every composite avalanche's size, seeds pooled
  /// Per run, by grain model: avalanche count, exponent fits, decades spanned.
  std::map<scenes::GrainModel, std::vector<double>> counts, mle, lsq, decades;
  scenes::PowerLawFit pooled_mle, pooled_lsq;  ///< over sizes_composite
};
/// Fig. 4 (heap mass on the platform), fig. 5 (avalanche sizes) and their CSV.
AvalancheFindings report_platform(const Runs& runs, const std::filesystem::path& out);

struct PhiShapeFindings {
  PhiShapeSweep stiffened, paper_y;  ///< Phi(S) with Y x the thinnest corner's factor, and at the paper's Y
};
/// Fig. 6 (Phi(S) at constant grain mass, spheres' Phi as the S -> 0 line) and phi_shape.csv.
PhiShapeFindings report_phi_shape(const Runs& runs, const HeapGrowthFindings& growth, const std::filesystem::path& out);

/// The LAMMPS cross-check (lammps_check.csv); Theta (deg) per friction law, per run.
std::map<engine::FrictionModel, std::vector<double>> report_lammps(const Runs& runs, const std::filesystem::path& out);

/// The final state of seed 1 of the drums at Omega_0, the heaps and the platforms.
void write_snapshots(const Runs& runs, double omega0, const std::filesystem::path& out);

struct Findings {
  DrumFindings drum;
  HeapGrowthFindings growth;
  AvalancheFindings avalanches;
  PhiShapeFindings phi_shape;
  std::map<engine::FrictionModel, std::vector<double>> lammps;
};
/// How much of each part of the plan is done (report_partial.cpp).
struct Completeness {
  struct Part {
    int planned = 0, done = 0;
    std::vector<std::string> missing;  ///< "<model> <point>: seeds ..." per point with runs not done
  };
  std::map<std::string, Part> parts;  ///< by experiment tag; "theta_omega@Omega_0" for fig. 2's drums alone
  bool complete() const;
  /// Empty when the part is complete or not in the plan; else " (partial: n of N runs; not final)".
  std::string mark(const std::string& tag) const;
  /// Whether the part is in the plan and not complete.
  bool partial(const std::string& tag) const;
};
/// The point of the plan a job measures, without its seed: what "missing" lists, and the
/// dry run's start order.
std::string point_of(const Job& j);
/// Counts, per part, the plan's runs done (`have`, in plan order).
Completeness completeness(const Plan& plan, const std::vector<char>& have);
/// results.md's section naming every partial part and its missing runs; empty when complete.
std::string partial_markdown(const Completeness& c);

struct RunTotals {
  int failures = 0;
  double wall_seconds = 0.0;  ///< of this reproduce's pool
  double run_seconds = 0.0;   ///< the runs' wall seconds summed, reused runs included (one engine thread each)
  double cpu_seconds = 0.0;   ///< their thread CPU seconds summed, over the `cpu_known` runs that recorded it
  int cpu_known = 0;
  int reused = 0;
  Completeness completeness;
};
/// Whether a mean reads as the paper's value: within 2 standard errors or 2 deg, the larger
/// (the paper's 19 and 7 deg are read from its figure, to about a degree, with no error).
bool reads_as(const scenes::MeanSd& m, double paper);

/// results.md's section on fig. 2 at the paper's own material (report_paper_drum.cpp),
/// fig2_paper_theta_t.svg and fig2_paper_vbar_t.svg; empty when the plan has no paper_drum.
std::string paper_drum_markdown(const Runs& runs, const Plan& plan, const Completeness& c, const std::filesystem::path& out);

/// results.md's section on the unit hypotheses (report_units.cpp) and units.csv; empty when
/// the plan has none.
std::string units_markdown(const Runs& runs, const std::vector<UnitPoint>& points, const Completeness& c,
                           const std::filesystem::path& out);

/// results.md: the paper's numbers beside ours, the checks, the files, the cost.
std::string results_markdown(const ReproduceOptions& o, const Runs& runs, const RunTotals& totals, double omega0,
                             const Findings& f);

}  // namespace granular::studies
