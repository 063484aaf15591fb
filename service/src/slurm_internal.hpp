// Shared by the Slurm executor, the worker endpoint and `granulard worker`: the spool layout
// on the shared folder and the event types the executor declares.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <httplib.h>

#include "granular/service/scheduler.hpp"
#include "granular/service/slurm.hpp"
#include "granular/storage/event_types.hpp"

namespace granular::service {

/// job_submitted and job_lost (slurm_executor.cpp).
std::vector<storage::EventType> slurm_event_types();

/// <spool>/<run id>: the run's tokens, job scripts and logs, and its worker's spool.
std::filesystem::path run_spool(const SlurmOptions& o, const std::string& id);
/// <run spool>/a<attempt>: the records a worker could not deliver, one file each, named by
/// the worker's sequence number so that they are ingested in order.
std::filesystem::path attempt_spool(const std::filesystem::path& run_dir, int attempt);

/// The whole file, its bytes as they are ("" when it cannot be read).
std::string read_whole_file(const std::filesystem::path& p);
/// `text` written to path.tmp, given `mode` (0 = the umask's), then renamed over `path`: a
/// reader on the shared folder sees the old file or the new one, never a part. Throws when
/// it cannot write.
void replace_file(const std::filesystem::path& path, const std::string& text, unsigned mode = 0);

/// A spooled record: a JSON header line {"kind","k","query"} and the body after it.
std::string encode_spooled(const WorkerOp& op);
std::optional<WorkerOp> decode_spooled(const std::string& text);

/// The worker endpoint's routes, on a server of its own (its own body limit, no public API).
void install_worker_endpoint(httplib::Server& server, Scheduler& scheduler, const SlurmOptions& options);

}  // namespace granular::service
