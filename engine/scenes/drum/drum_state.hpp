// The drum's part of a run: pouring rows into the drum at rest, settling, rotation, and the
// slope Theta and surface speed accumulated while it turns.
#pragma once

#include <optional>
#include <vector>

#include "drum/drum.hpp"
#include "granular/scenes/scene.hpp"
#include "granular/scenes/steady_state.hpp"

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
  /// Theta, slips and v_bar over the measured window: from the transient's end, or over the
  /// second half of the rotation when no window was stationary (steady_state = 0).
  void summarize(const RunCore& core, Summary& out) const override;
  void load(CheckpointReader& r);
  /// Steps and spheres of the whole run from the parameters (the rows at the mean size).
  static PhaseEstimate estimate(const ScenarioParams& P, const EstimateClock& clock);
  /// The sizes build() draws from the seed (after the ring's radii), the first row's first.
  static DrawnSizes drawn_sizes(const ScenarioParams& P);
  /// Wait between rows: twice the fall time of a row's height (unit: T).
  static double row_wait_of(const ScenarioParams& P);
  /// Neither sim_time nor revolutions: turn until the transient is over, then measure.
  static bool protocol(const ScenarioParams& P);
  /// The stationarity test on Theta (deg): windows of kWindowRevolutions in 8 blocks, none
  /// starting before the end of Theta's first fall of kSlipDropDeg.
  static StationarityRule stationarity_rule(const ScenarioParams& P);
  /// Slip events of Theta: drops of at least kSlipDropDeg within kSlipMaxRevolutions.
  static SlipRule slip_rule(const ScenarioParams& P);
  /// Xi = mu g (m/m_eff) / (gamma_s Omega D/2) with m/m_eff = 2; 0 when undefined.
  static double creep_number(const ScenarioParams& P);

  /// Fixed before any study ran (docs/scenes.md, "Steady state").
  static constexpr double kWindowRevolutions = 1.0;
  static constexpr double kSlipDropDeg = 2.0, kSlipReversalDeg = 0.5, kSlipMaxRevolutions = 0.05;

  Phase phase_ = Phase::settling;
  int wall_motion = -1;
  double settle_min_time = 0, rotate_start = -1, rotate_end = 0;
  std::vector<double> pending_sizes;  // grains still to pour, in order
  std::size_t next_pending = 0;
  double last_insert = 0, row_wait = 0;
  std::vector<double> theta_t, theta_v, vbar_v;  // while rotating
  double transient_at = -1;        // the protocol's transient end (T); not saved, found again
  std::size_t windows_tested = 0;  // windows found not stationary so far; not saved

 private:
  /// The band a row is poured into from y_bottom up (raised until its chord holds the next
  /// grain) and how many of sizes[from...] fit in it side by side.
  struct RowBand {
    double y_bottom, half_chord;
    std::size_t count;
  };
  static RowBand row_band(const ScenarioParams& P, const std::vector<double>& sizes, std::size_t from, double y_bottom);
  /// Places the next grains in a row from y_bottom up; returns how many.
  std::size_t pour_row(RunCore& core, double y_bottom);
  /// The next row, just above the highest grain point.
  std::size_t pour_next_row(RunCore& core);
};

}  // namespace granular::scenes
