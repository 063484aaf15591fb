// One run's life, whichever executor drives it: build or resume, advance in chunks, record
// samples, domain events, frames, progress and checkpoints. The local executor records into
// the store on a daemon thread; `granulard worker` (a Slurm job) posts the same records to
// the daemon's worker endpoint. One loop for both keeps their series bit-identical.
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "granular/scenes/scenario.hpp"
#include "granular/service/scheduler.hpp"
#include "granular/storage/store.hpp"

namespace granular::service {

/// Where a run's records go. Each call returns once the record is committed (or, for the
/// worker, accepted or spooled); a refusal throws.
class RunSink {
 public:
  virtual ~RunSink() = default;
  /// The kept checkpoint `back` places before the newest; throws storage::CorruptCheckpointError.
  virtual std::optional<storage::Checkpoint> checkpoint_back(int back) = 0;
  virtual void discard_frames_after(std::int64_t step) = 0;
  virtual double trajectory_bytes() = 0;
  virtual void append(const std::string& type, const std::string& payload) = 0;
  virtual void append_samples(const std::vector<storage::SampleRow>& samples) = 0;
  virtual void put_checkpoint(const storage::Checkpoint& checkpoint) = 0;
  virtual void put_frames(const std::vector<storage::TrajectoryFrame>& frames) = 0;
  virtual void publish_live(scenes::Frame frame) = 0;
};

/// What the driver reads of the stored run.
struct RunInput {
  std::string id;
  nlohmann::json params;  ///< resolved parameters (params_from_json)
  std::string status;     ///< "interrupted" resumes from the newest usable checkpoint
  std::string progress;   ///< the latest progress payload (its wall_seconds carry on)
  int max_threads = 1;    ///< --threads-per-run: the run's threads are clamped to it
};

struct RunFlags {
  const std::atomic<bool>* cancel = nullptr;    ///< cancel asked: record "cancelled" and return
  const std::atomic<bool>* stopping = nullptr;  ///< shutdown: checkpoint, record "interrupted"
  std::atomic<bool>* stop_build = nullptr;      ///< read by the scene's placement loops
  std::string stop_reason = "daemon shutdown";  ///< the "interrupted" event's reason
};

/// Drives the run to its end (completed, failed, cancelled or interrupted), recording into `sink`.
void drive_run(RunSink& sink, const RunInput& input, const SchedulerOptions& options, const RunFlags& flags);

}  // namespace granular::service
