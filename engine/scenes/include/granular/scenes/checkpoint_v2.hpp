// Version 2 of the scenes' checkpoint, kept so that runs saved by it still restore: one
// layout for drum and heap, their fields side by side (later versions: one state per scene).
#pragma once

#include <cstdint>
#include <vector>

#include "granular/scenes/analysis.hpp"
#include "granular/scenes/scene.hpp"

namespace granular::scenes {

struct LegacyCheckpointV2 {
  enum Phase : std::uint8_t { settling = 0, rotating = 1, dropping = 2, done = 3 };
  std::uint8_t phase = done;
  // drum
  int wall_motion = -1;
  double settle_min_time = 0, rotate_start = -1, rotate_end = 0;
  std::vector<double> pending_sizes;
  std::uint64_t next_pending = 0;
  double last_insert = 0, row_wait = 0;
  std::vector<double> theta_t, theta_v, vbar_v;
  // heap
  double plane_lo = 0, plane_hi = 0, base_y = 0, remove_below = 0;
  std::int64_t dropped = 0, removed = 0;
  double removed_mass = 0, last_drop = 0, min_fall_time = 0;
  AvalancheDetector av;
  std::vector<double> avalanche_sizes, avalanche_masses, avalanche_times;
  std::vector<double> phi_n, phi_deg, phi_err;
  double next_phi_time = 0;
};

/// Reads what follows the engine blob of a version-2 checkpoint into the common state
/// (RNG, failure, cadence, accumulators, buffers) and the scene fields.
void read_checkpoint_v2(CheckpointReader& r, RunCore& core, LegacyCheckpointV2& scene);
/// The samples and events not yet drained, as every version stores them (run.cpp).
void read_run_buffers(CheckpointReader& r, RunCore& core);

}  // namespace granular::scenes
