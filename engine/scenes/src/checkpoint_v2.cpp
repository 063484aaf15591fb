// Reader of version-2 scene checkpoints (drum and heap fields in one layout), so that runs
// saved before the scenes had a state each still restore and resume bit for bit.
#include "granular/scenes/checkpoint_v2.hpp"

namespace granular::scenes {

void read_checkpoint_v2(CheckpointReader& r, RunCore& core, LegacyCheckpointV2& s) {
  for (auto& v : core.rng.s) v = r.get<std::uint64_t>();
  s.phase = r.get<std::uint8_t>();
  core.done = s.phase == LegacyCheckpointV2::done;
  core.failure = r.str();
  core.check_every = r.get<std::uint64_t>(), core.sample_every = r.get<std::uint64_t>();
  s.wall_motion = r.get<int>(), s.settle_min_time = r.get<double>(), s.rotate_start = r.get<double>();
  s.rotate_end = r.get<double>();
  s.pending_sizes = r.vec<double>(), s.next_pending = r.get<std::uint64_t>(), s.last_insert = r.get<double>();
  s.row_wait = r.get<double>();
  s.plane_lo = r.get<double>(), s.plane_hi = r.get<double>(), s.base_y = r.get<double>(), s.remove_below = r.get<double>();
  s.dropped = r.get<std::int64_t>(), s.removed = r.get<std::int64_t>(), s.removed_mass = r.get<double>();
  s.last_drop = r.get<double>(), s.min_fall_time = r.get<double>();
  s.av.quiet = r.get<double>(), s.av.open = r.get<std::uint8_t>() != 0;
  s.av.current.start = r.get<double>(), s.av.current.end = r.get<double>();
  s.av.current.grains = r.get<std::int64_t>(), s.av.current.mass = r.get<double>();
  s.avalanche_sizes = r.vec<double>(), s.avalanche_masses = r.vec<double>(), s.avalanche_times = r.vec<double>();
  s.phi_n = r.vec<double>(), s.phi_deg = r.vec<double>(), s.phi_err = r.vec<double>(), s.next_phi_time = r.get<double>();
  s.theta_t = r.vec<double>(), s.theta_v = r.vec<double>(), s.vbar_v = r.vec<double>();
  core.max_overlap = r.get<double>(), core.wall_seconds = r.get<double>(), core.steps_run = r.get<std::uint64_t>();
  read_run_buffers(r, core);
}

}  // namespace granular::scenes
