// The heap's part of a run: the drop rule, grains lost over the platform edges and the
// avalanches they make, the slope Phi against the grains on the platform.
#pragma once

#include <optional>
#include <vector>

#include "granular/scenes/analysis.hpp"
#include "granular/scenes/scene.hpp"
#include "heap/heap.hpp"

namespace granular::scenes {

/// Length of the plane when the platform is unbounded: long enough that a heap spread down
/// to a 5 degree slope still fits (docs/scenes.md).
double unbounded_plane_length(const GrainSpec& g);

class HeapState final : public SceneState {
 public:
  std::optional<BuildError> build(RunCore& core);
  std::string_view phase() const override { return "dropping"; }
  /// Removes lost grains, closes avalanches, drops the next grain when at rest or timed out.
  void check(RunCore& core) override;
  void sample(RunCore& core) override;
  /// Fraction by grains dropped (or by sim_time when it caps the run).
  void progress(const RunCore& core, Progress& p) const override;
  /// Phi (last, at half the grains, window means), losses, avalanche statistics.
  void summarize(const RunCore& core, Summary& out) const override;
  void save(CheckpointWriter& w) const override;
  void load(CheckpointReader& r);
  /// Steps and spheres of the whole run from the drop rule and what the platform holds.
  static PhaseEstimate estimate(const ScenarioParams& P, const EstimateClock& clock);
  /// The sizes the run draws from the seed (after the plane's radii), one grain per drop.
  static DrawnSizes drawn_sizes(const ScenarioParams& P);

  double plane_lo = 0, plane_hi = 0, base_y = 0, remove_below = 0;
  std::int64_t dropped = 0, removed = 0;
  double removed_mass = 0, last_drop = 0, min_fall_time = 0;
  AvalancheDetector av;  // losses -> avalanches (quiet-interval rule); its state is checkpointed
  std::vector<double> avalanche_sizes, avalanche_masses, avalanche_times;
  std::vector<double> phi_n, phi_deg, phi_err;  // Phi against grains on the platform, at rest
  double next_phi_time = 0;

 private:
  void drop_grain(RunCore& core);
  void remove_lost(RunCore& core);
  void record_phi(RunCore& core);
  void record_avalanche(RunCore& core, const std::optional<Avalanche>& a);
  /// Mass and number of the grains above the platform.
  void heap_counts(const RunCore& core, double& mass, std::int64_t& n) const;
  SlopeFit current_slope(const RunCore& core) const;
};

}  // namespace granular::scenes
