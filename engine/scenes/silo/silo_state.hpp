// The silo's part of a run: walls, floor with its orifice and the gate under it; grains
// rained in on top, the gate opened once they settle, grains below the floor removed and
// put back on top (recycling); the discharge record, clogs and the flow rate.
#pragma once

#include <optional>
#include <vector>

#include "granular/scenes/scene.hpp"
#include "silo/flow.hpp"
#include "silo/silo.hpp"

namespace granular::scenes {

class SiloState final : public SceneState {
 public:
  enum class Phase : std::uint8_t { filling, settling, discharging };

  // What SceneOf calls: build, load (restore) and the estimate from the parameters.
  std::optional<BuildError> build(RunCore& core);
  void load(CheckpointReader& r);
  /// Steps and spheres of the whole run from the fill rate, the settling cap and the
  /// discharge time (or, for a silo that drains, a Beverloo guess of it).
  static PhaseEstimate estimate(const ScenarioParams& P, const EstimateClock& clock);
  /// Grains let in per unit time while filling: /silo/fill_rate, else one layer per two fall times (unit: 1/T).
  static double fill_rate_of(const ScenarioParams& P);

  // SceneState
  std::string_view phase() const override;  ///< filling, settling, discharging
  /// Removes the grains that left, places pending ones, opens the gate once settled, moves
  /// it, polls for clogs; ends sim_time after the gate opened (or at a clog, end_on_clog).
  void check(RunCore& core) override;
  /// Discharged mass, flow rate since the last sample, grains in the silo, kinetic energy, contacts.
  void sample(RunCore& core) override;
  /// Fraction of sim_time_end: fill, settling cap and discharge before the gate opens, then
  /// the discharge (sim_time, else clog_time) after it.
  void progress(const RunCore& core, Progress& p) const override;
  /// Grain width, fill rate, gate time, discharged grains and mass, clogs, the flow rate.
  void summarize(const RunCore& core, Summary& out) const override;
  void save(CheckpointWriter& w) const override;

 private:
  void build_walls(RunCore& core);
  /// Puts a grain of `size` at a random x on top of the bed: its spheres dropped straight
  /// down until one touches a sphere below (a gap of 0.02 mean sizes), at the velocity of
  /// that sphere. False when the draw lands on nothing or on a sphere faster than
  /// v_support (falling grains are not a bed), or above the walls.
  bool put_on_top(RunCore& core, double size);
  void place_pending(RunCore& core);
  void remove_discharged(RunCore& core);
  void open_gate(RunCore& core);
  void move_gate(RunCore& core);
  void flow_stopped(RunCore& core);
  /// Grains whose centre is above the floor (in the silo).
  std::int64_t grains_in_silo(const RunCore& core) const;
  FlowRate steady_rate(const RunCore& core) const;

  Phase phase_ = Phase::filling;
  // geometry (unit: L)
  double half_width = 0, remove_below = 0, wall_top = 0, gate_hinge = 0, v_support = 0;
  int gate_motion = -1;
  // filling: sizes waiting to be put on top, in order (the fill, then recycled grains)
  std::vector<double> pending;
  std::uint64_t next_pending = 0;
  std::int64_t filled = 0;  // grains of the fill put in
  double fill_rate = 0, fill_end = -1;
  // gate and discharge
  double gate_open = -1;
  bool gate_moving = false;
  std::vector<double> out_t, out_m;  // time and mass of each grain that left
  double discharged_mass = 0;
  double mass_at_sample = 0, last_sample_time = 0;
  ClogDetector clog;
  std::int64_t clogs = 0;
  double first_clog = -1, clogged_time = 0;
};

}  // namespace granular::scenes
