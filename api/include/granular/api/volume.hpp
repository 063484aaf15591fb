// What a run will write and how long it will take, from its parameters and estimate (issue
// 18.4): samples per series, bytes on disk, wall time; refused at submission beyond the
// daemon's limits, and counted while it runs so a run that writes more anyway fails with the
// reason instead of thinning its samples.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "granular/api/problem.hpp"
#include "granular/api/request.hpp"
#include "granular/scenes/scenario.hpp"

namespace granular::api {

/// Bytes the store takes per sample: the samples row and its key, the sample's share of its
/// block and the [t, value] text in the samples event. Measured 63.6 on a drum of 1.9e5
/// samples (database pages over samples, docs/api.md "Volume"); 70 leaves a margin.
inline constexpr double kBytesPerSample = 70.0;
/// Bytes of one progress event (measured 196), written every progress interval of wall time.
inline constexpr double kBytesPerProgressEvent = 250.0;
/// A checkpoint blob over the estimate's memory_bytes: 293 KB for 15.6 KB on that drum (the
/// scene's state and the engine's tables come on top of the particles), so twice the memory
/// plus this much.
inline constexpr double kCheckpointOverheadBytes = 320e3;

struct VolumeEstimate {
  double samples_per_series = 0;  ///< samples of each observable over the whole run
  std::size_t series = 0;         ///< observables the scene samples
  double sample_bytes = 0;
  double event_bytes = 0;       ///< progress events over the estimated wall time
  double checkpoint_bytes = 0;  ///< the kept checkpoints
  double disk_bytes = 0;        ///< all of the above: what the run adds to the database
  double wall_seconds = 0;      ///< the estimate's, on one thread
};

/// `checkpoints_kept` and `progress_seconds` are the daemon's (StoreOptions, SchedulerOptions).
VolumeEstimate estimate_volume(const scenes::ScenarioParams& params, const scenes::Estimate& estimate,
                               int checkpoints_kept = 3, double progress_seconds = 0.5);

/// The submit path's one call: adds samples_per_series, disk_bytes and the wall-time bound
/// to the answer's `estimate` object, and returns the 422 when a limit is exceeded (pointer:
/// /sampling/interval for samples, /duration/sim_time for disk and wall time).
std::optional<Problem> check_volume(const scenes::ScenarioParams& params, const scenes::Estimate& estimate,
                                    const RunLimits& limits, nlohmann::json& estimate_json);

/// Counts what a running run writes; add() returns the failure reason once a series passes
/// max_samples_per_series or the samples pass max_run_bytes (0 = unbounded).
class VolumeMeter {
 public:
  VolumeMeter(double max_samples_per_series, double max_run_bytes)
      : max_samples_(max_samples_per_series), max_bytes_(max_run_bytes) {}
  std::optional<std::string> add(const std::string& name);

 private:
  double max_samples_, max_bytes_;
  std::map<std::string, std::uint64_t> counts_;
  std::uint64_t total_ = 0;
};

}  // namespace granular::api
