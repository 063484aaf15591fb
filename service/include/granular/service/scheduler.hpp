// The scheduler: a queue of runs and N workers. Each worker drives a ScenarioRun and
// records its life in the store (started/resumed, progress, samples, the scene's domain
// events, checkpoints, completed/failed/cancelled/interrupted). It is the only writer of a run's
// events while the daemon is up, so it keeps each run's expected version itself. With the
// Slurm executor (SchedulerOptions::slurm) a worker holds one Slurm job instead and the
// job's `granulard worker` records through worker_op() (docs/cluster.md).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "granular/api/backend.hpp"
#include "granular/scenes/scenario.hpp"
#include "granular/storage/store.hpp"

namespace granular::service {

class LiveFrames;
class JobWatcher;
class StoreSink;
struct SlurmOptions;

/// One request of a Slurm job's worker to the daemon's worker endpoint (worker_endpoint.cpp),
/// or one the worker spooled to the shared folder while the daemon was unreachable.
struct WorkerOp {
  std::string run_id;
  int attempt = 0;
  std::string token;
  std::string kind;     ///< start, get_checkpoint, event, samples, checkpoint, frames, discard_frames
  std::int64_t k = -1;  ///< event, samples, checkpoint: the attempt's records before this one
  std::map<std::string, std::string> query;  ///< back, step, sim_time, after
  std::string body;
};
struct WorkerAnswer {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::map<std::string, std::string> headers;
};

struct SchedulerOptions {
  int workers = 1;
  int threads_per_run = 1;
  std::size_t max_queued = 64;
  std::uint64_t checkpoint_steps = 0;  ///< checkpoint every K steps (0 = by wall time only)
  double checkpoint_seconds = 30.0;    ///< ... or every T seconds of wall time
  double progress_seconds = 0.5;       ///< progress event cadence (wall time)
  std::size_t sample_batch = 4096;     ///< samples buffered before a "samples" event
  double chunk_seconds = 0.05;         ///< wall time per advance() call: bounds cancel latency
  bool probe_cost = true;              ///< calibrate the estimate's cost model at start()
  int busy_timeout_ms = 60000;         ///< the store's, named in a run's failure when it ran out
  double max_trajectory_bytes = 256e6; ///< a run stops recording frames here (submits are refused before)
  double max_samples_per_series = 0;   ///< a run recording more fails (api::VolumeMeter); 0 = unbounded
  double max_run_bytes = 0;            ///< ... or whose samples pass this many bytes
  /// The Slurm executor (slurm.hpp); null = the local one, runs on the workers' threads.
  /// With it each worker thread holds one Slurm job at a time (--workers = jobs at once).
  std::shared_ptr<const SlurmOptions> slurm;
};
/// The options that shape how a run is recorded (checkpoints, progress, batches, chunks,
/// volume bounds), which the daemon hands a Slurm job's worker: one list for both ends.
nlohmann::json recording_options_to_json(const SchedulerOptions& o);
/// Sets those options of `o` from recording_options_to_json's output; throws on a missing one.
void recording_options_from_json(const nlohmann::json& j, SchedulerOptions& o);

class Scheduler final : public api::Backend {
 public:
  Scheduler(storage::Store& store, SchedulerOptions options);
  ~Scheduler() override;
  Scheduler(const Scheduler&) = delete;
  Scheduler& operator=(const Scheduler&) = delete;

  /// Startup recovery: runs left "running" get an "interrupted" event; interrupted and
  /// queued runs are queued again (oldest first) and resume from their latest checkpoint.
  void recover();
  void start();
  /// Sets the stopping flag: streams end, workers checkpoint and record "interrupted".
  void begin_stop();
  /// begin_stop() and joins the workers.
  void stop();

  // ---- api::Backend ----
  storage::Store& store() override { return store_; }
  std::optional<std::string> submit(const api::ParsedRequest& request) override;
  api::CancelOutcome cancel(const std::string& run_id) override;
  std::int64_t wait_for_event(const std::string& run_id, std::int64_t after_seq,
                              std::chrono::milliseconds timeout) override;
  bool stopping() const override { return stopping_.load(); }
  nlohmann::json stats() override;
  scenes::CostModel cost_model() override;
  std::shared_ptr<const scenes::Frame> live_frame(const std::string& run_id, bool& running) override;

  /// The worker endpoint's requests: checked against the run's current attempt and token,
  /// each record taken once (k), bad input answered 4xx (worker_endpoint.cpp).
  WorkerAnswer worker_op(const WorkerOp& op, bool spooled = false);

 private:
  friend class StoreSink;
  struct RunState {
    std::mutex m;              // serialises appends of this run
    std::int64_t version = 0;  // expected version for the next append
    std::atomic<bool> cancel{false};
    std::atomic<bool> stop_build{false};  // cancel or shutdown: read by the scene's placement loops
    bool running = false;
    // Slurm executor, under m: the current attempt's job, its token's hash and the records
    // its worker has delivered (the next one must carry k = worker_records).
    int attempt = 0;
    std::string job_id;
    std::string token_sha256;
    std::int64_t worker_records = 0;
    std::string last_end;  // how the previous job ended, for the failure after the last attempt
  };

  std::shared_ptr<RunState> track(const std::string& id, std::int64_t version, std::int64_t last_seq);
  storage::EventRecord append(RunState& st, const std::string& id, const std::string& type,
                              const std::string& payload);
  void committed(const std::string& id, std::int64_t seq);
  void worker_loop();
  void execute(const std::string& id, const std::shared_ptr<RunState>& st);
  // The Slurm executor (slurm_executor.cpp): submit, watch and resubmit one run's jobs;
  // recover() reattaches to the jobs a previous daemon left.
  void execute_slurm(const std::string& id, const std::shared_ptr<RunState>& st);
  bool submit_job(const std::string& id, RunState& st);
  void recover_slurm();
  void ingest_spool(const std::string& id, int attempt);
  storage::EventRecord append_locked(RunState& st, const std::string& id, const std::string& type,
                                     const std::string& payload);
  /// Takes a record just appended to the run (any kind): the run's next expected version,
  /// and its seq for the streams. Returns it.
  const storage::EventRecord& took(RunState& st, const std::string& id, const storage::EventRecord& rec);

  storage::Store& store_;
  SchedulerOptions options_;
  std::atomic<bool> stopping_{false};
  std::atomic<int> running_{0};

  std::mutex mu_;  // queue_, runs_
  std::condition_variable cv_;
  std::deque<std::string> queue_;
  std::unordered_map<std::string, std::shared_ptr<RunState>> runs_;
  std::vector<std::thread> workers_;

  // The cost model probed once at start() on its own thread (about a second of engine
  // steps), so no request waits for it; dry runs use the built-in rates until it is done.
  std::mutex cost_mu_;
  std::optional<scenes::CostModel> cost_;
  std::thread cost_probe_;

  std::unique_ptr<LiveFrames> live_;  // one frame per running run (frames.hpp)
  std::unique_ptr<JobWatcher> jobs_;  // Slurm executor only

  std::mutex ev_mu_;  // newest committed seq per run, for live streams
  std::condition_variable ev_cv_;
  std::unordered_map<std::string, std::int64_t> last_seq_;
};

/// A fresh run id: time-ordered prefix plus randomness ("r" + 16 hex digits).
std::string new_run_id();

}  // namespace granular::service
