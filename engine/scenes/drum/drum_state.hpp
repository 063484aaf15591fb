// The drum's part of a run: pouring rows into the drum at rest, settling, rotation, and the
// slope Theta and surface speed accumulated while it turns.
#pragma once

#include <optional>
#include <vector>

#include "drum/drum.hpp"
#include "granular/scenes/scene.hpp"

namespace granular::scenes {

class DrumState final : public SceneState {
 public:
  enum class Phase : std::uint8_t { settling, rotating };

  std::optional<BuildError> build(RunCore& core);
  std::string_view phase() const override { return phase_ == Phase::settling ? "settling" : "rotating"; }
  /// Pours the next row every row_wait, starts the rotation once settled, ends after it.
  void check(RunCore& core) override;
  /// Theta, v_bar, kinetic energy, contacts; Theta and v_bar are kept while rotating.
  void sample(RunCore& core) override;
  void progress(const RunCore& core, Progress& p) const override;
  void save(CheckpointWriter& w) const override;
  /// Theta and v_bar over the second half of the rotation (the first builds the slope up).
  void summarize(const RunCore& core, Summary& out) const override;
  void load(CheckpointReader& r);
  /// Steps and spheres of the whole run from the parameters (the rows at the mean size).
  static PhaseEstimate estimate(const ScenarioParams& P, const EstimateClock& clock);
  /// Wait between rows: twice the fall time of a row's height (unit: T).
  static double row_wait_of(const ScenarioParams& P);

  Phase phase_ = Phase::settling;
  int wall_motion = -1;
  double settle_min_time = 0, rotate_start = -1, rotate_end = 0;
  std::vector<double> pending_sizes;  // grains still to pour, in order
  std::size_t next_pending = 0;
  double last_insert = 0, row_wait = 0;
  std::vector<double> theta_t, theta_v, vbar_v;  // while rotating

 private:
  /// Places the next grains in a row from y_bottom up; returns how many.
  std::size_t pour_row(RunCore& core, double y_bottom);
  /// The next row, just above the highest grain point.
  std::size_t pour_next_row(RunCore& core);
};

}  // namespace granular::scenes
