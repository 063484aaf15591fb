// The Slurm executor's settings and its calls into Slurm (sbatch, scancel, squeue). Each
// accepted run becomes a batch job running `granulard worker` for that run; the worker posts
// its records to the daemon's worker endpoint, so the daemon stays the store's only writer.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace granular::service {

struct SlurmOptions {
  std::string partition, account, qos;  ///< sbatch -p / -A / --qos ("" = the cluster's default)
  int time_limit_minutes = 0;           ///< sbatch --time; 0 = from the run's cost estimate
  /// The default time limit is the estimate's wall time on one thread times this margin (the
  /// estimate is stated to within a factor of 1.5; a job that still runs out is resubmitted
  /// from its checkpoint), and at least min_time_minutes.
  double time_margin = 3.0;
  int min_time_minutes = 5;
  int max_attempts = 3;                 ///< jobs per run before it fails with the last job's end
  std::string spool;                    ///< shared folder: tokens, job logs, the worker's spool
  std::string worker_host = "127.0.0.1";  ///< the worker endpoint binds here ...
  int worker_port = 0;                  ///< ... on this port (0 = any free one)
  std::string worker_url;               ///< what jobs connect to ("" = http://worker_host:port)
  std::string worker_command;           ///< the granulard a job runs ("" = this binary)
  std::size_t worker_max_body = 64u << 20;  ///< worker endpoint bodies (checkpoints reach ~10 MB)
  double poll_seconds = 1.0;            ///< how often job states are read (squeue)
  /// How long a worker whose run has ended waits for an unreachable daemon before it leaves
  /// its records spooled for the daemon to ingest when the job has ended (worker --drain-seconds).
  double drain_seconds = 120.0;
};

/// What a Slurm call returned: exit status and output (stdout and stderr together).
struct CommandResult {
  int status = -1;
  std::string output;
};
/// Runs argv (no shell) and collects its output, at most 1 MB of it.
CommandResult run_command(const std::vector<std::string>& argv);

/// Slurm's job states, as the daemon groups them.
enum class JobPhase { pending, running, ended, unknown };
struct JobState {
  JobPhase phase = JobPhase::unknown;
  std::string state;   ///< Slurm's name: PENDING, RUNNING, COMPLETED, CANCELLED, NODE_FAIL, ...
  std::string reason;  ///< squeue's %r
};

/// Job states from one squeue call per poll interval for every job asked about: many runs
/// waiting on their jobs cost one process per interval, not one each.
class JobWatcher {
 public:
  explicit JobWatcher(double poll_seconds) : poll_(poll_seconds) {}
  /// The job's state, at most poll_seconds old. A job Slurm no longer lists (purged after
  /// MinJobAge, or the controller restarted without its state) is ended with state "GONE".
  JobState state(const std::string& job_id);

 private:
  void refresh();
  double poll_;
  std::mutex mu_;
  std::chrono::steady_clock::time_point last_{};
  bool listed_ = false;
  std::map<std::string, JobState> states_;
  std::map<std::string, std::chrono::steady_clock::time_point> asked_;  // when each job was first asked about
};

}  // namespace granular::service
