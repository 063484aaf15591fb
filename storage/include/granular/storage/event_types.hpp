// Event types as the parts that emit them declare them: in which run statuses one may be
// appended, the status after it, how durably it commits and what it does to the projections.
// The store knows the run lifecycle its runs table is made of; everything else is declared.
#pragma once

#include <string>
#include <vector>

namespace granular::storage {

/// What an event does to the projections besides the run's version, last_seq, updated_ms
/// and status (each effect is implemented once, in the store).
enum class Projection {
  none,         ///< the log only
  create_run,   ///< the runs row, from {"params", "seed", "engine_version", "param_hash"}
  progress,     ///< runs.progress = the payload
  summary,      ///< runs.summary = payload.summary
  reason,       ///< runs.failure_reason = payload.reason
  cancel_flag,  ///< runs.cancel_requested = 1
  restart,      ///< the run's samples and event rows are discarded (recomputed from scratch)
  resume,       ///< those after payload.sim_time are discarded (recomputed from a checkpoint)
  samples,      ///< the samples projection (written by Store::append_samples only)
  checkpoint,   ///< the checkpoint's blob is kept beside it (Store::put_checkpoint only)
  row,          ///< one row of `table` per event: seq, run_id, t and `columns` from the payload
};

struct EventType {
  std::string name;
  std::string description;               ///< one line, for listings
  std::vector<std::string> allowed_in;   ///< run statuses it may be appended in; empty: only as a run's first event
  std::string status_after;              ///< "" = the status is unchanged
  bool durable = true;                   ///< committed with synchronous=FULL (else NORMAL: recomputable)
  Projection projection = Projection::none;
  std::string table;                     ///< Projection::row: an existing projection table ...
  std::vector<std::string> columns;      ///< ... and the payload fields copied to its same-named columns
};

/// The statuses a run can have.
const std::vector<std::string>& run_statuses();
/// succeeded, failed and cancelled: nothing is appended after them.
bool is_terminal_status(const std::string& status);

/// The run lifecycle every store accepts: submitted, started, progress, samples, checkpoint,
/// cancel_requested, completed, failed, cancelled, interrupted, resumed (docs/storage.md).
const std::vector<EventType>& lifecycle_event_types();

/// The types a store accepts: the lifecycle plus the declared ones, each name once.
class EventTypes {
 public:
  /// Throws StoreError for a name declared twice, an unknown status or a row projection
  /// without table or t-less columns.
  explicit EventTypes(const std::vector<EventType>& declared = {});
  const EventType* find(const std::string& name) const;
  const std::vector<EventType>& all() const { return types_; }
  std::vector<std::string> names() const;
  /// The tables that declared types project rows into (each once).
  std::vector<std::string> row_tables() const;

 private:
  std::vector<EventType> types_;
};

}  // namespace granular::storage
