// Event-sourced run store on SQLite. Events are the source of truth; projections
// (runs, samples, and the row tables of declared event types such as avalanches) are
// updated in the same transaction and can be rebuilt. Payloads are JSON text produced
// by api/ and service/; storage reads them with SQLite's JSON1.
//
// Lifecycle payloads (granular/storage/event_types.hpp declares the types; docs/storage.md
// has the full table):
//   submitted  {"params": {..resolved, "scenario", "grains": {"model"}..}, "seed",
//               "engine_version", "param_hash"}              -> status queued
//   started    {}  (a second one, after interrupted, restarts from scratch: the run's
//               samples and event rows are discarded)           -> running
//   progress   {"step","sim_time","fraction","wall_seconds","eta_seconds",
//               "sphere_steps_per_second",...} (kept whole as RunRow::progress)
//   cancel_requested {...}    completed {"summary": {name: number}} -> succeeded
//   failed / cancelled  {"reason": "..."}  (RunRow::failure_reason)
//   interrupted {...}                                           -> interrupted
//   resumed    {"step","sim_time"}: samples and event rows with t > sim_time are
//               discarded, since the resumed run recomputes them -> running
//   samples / checkpoint: written by append_samples / put_checkpoint only.
// Declared types (StoreOptions::event_types) say their own statuses, durability and
// projection, e.g. the service's warning and the heap's avalanche {"t","size_grains","mass"}.
// Durability: lifecycle events and checkpoints commit with synchronous=FULL; progress and
// samples, and declared types marked so, with synchronous=NORMAL (WAL: safe against any
// process crash; after an OS crash or power cut the database is a consistent prefix of
// commits and only recomputable events after the last durable one can be missing).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "granular/storage/event_types.hpp"

namespace granular::storage {

class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
/// Append refused: wrong expected version or an illegal status transition.
class ConflictError : public StoreError {
 public:
  using StoreError::StoreError;
};
/// The database stayed locked by another connection (another process) for longer than
/// StoreOptions::busy_timeout_ms, through SQLite's retries with backoff.
class BusyError : public StoreError {
 public:
  using StoreError::StoreError;
};
/// A stored checkpoint whose blob does not match the checksum in its event.
class CorruptCheckpointError : public StoreError {
 public:
  using StoreError::StoreError;
};
/// Request refused before touching the database: unknown event type, malformed payload,
/// non-finite sample, bad page token or range key. Maps to HTTP 400/422, not 500.
class InvalidInputError : public StoreError {
 public:
  using StoreError::StoreError;
};

struct StoreOptions {
  /// How long a write waits for a lock another connection holds, retried with SQLite's
  /// backoff (1 ms growing to 100 ms between tries), before it fails with BusyError.
  int busy_timeout_ms = 60000;
  int checkpoints_kept = 3;
  /// Event types beyond the run lifecycle, declared by the parts that emit them (the
  /// service's own and the scenes' domain events). A rebuild projects what they declare.
  std::vector<EventType> event_types;
};

struct EventRecord {
  std::int64_t seq = 0;        ///< global sequence number
  std::string run_id;
  std::int64_t version = 0;    ///< per-run version, 1 for "submitted"
  std::string type;            ///< a lifecycle type (submitted, ..., resumed) or a declared one
  std::string payload;         ///< JSON text
  std::int64_t timestamp_ms = 0;
};

struct RunRow {
  std::string id;
  std::string scenario;
  std::string status;          ///< queued, running, succeeded, failed, cancelled, interrupted
  std::string grain_model;
  std::string params;          ///< resolved parameters, JSON
  std::string progress;        ///< latest progress, JSON ("{}" if none)
  std::string summary;         ///< summary values, JSON ("{}" if none)
  std::string failure_reason;
  std::string param_hash;
  std::int64_t version = 0;
  std::int64_t last_seq = 0;
  std::int64_t created_ms = 0;
  std::int64_t updated_ms = 0;
  bool cancel_requested = false;  ///< a cancel_requested event was appended (schema v2+)
};

struct RunFilter {
  std::optional<std::string> scenario, status, grain_model;
  /// Numeric ranges on resolved parameters or summary values: JSON path like
  /// "$.drum.omega" (params) or "summary.theta_mean_deg", inclusive bounds. Also
  /// "params.x" and "progress.x". Rows whose value is missing or not a number are
  /// excluded. A malformed key or page_token throws InvalidInputError.
  struct Range {
    std::string key;
    std::optional<double> min, max;
  };
  std::vector<Range> ranges;
  /// Equality on resolved parameters: JSON path ("$.grains.friction") and the value, as
  /// text or a number (a boolean is 1 or 0).
  struct Equal {
    std::string key;
    std::string text;
    std::optional<double> number;
  };
  std::vector<Equal> equals;
  /// Sort key: "" or "created" (the default, newest first), "updated", "status",
  /// "scenario", "grain_model", or a range key ("$.drum.omega", "summary.theta_mean_deg",
  /// "progress.fraction"); rows without the value come last. A sorted listing pages by
  /// offset (its page token says so), the default one by key.
  std::string sort;
  bool descending = true;
  int page_size = 50;
  std::string page_token;      ///< opaque; "" = first page
};

struct RunPage {
  std::vector<RunRow> runs;
  std::string next_page_token; ///< "" = no more
};

struct SamplePoint {
  double t = 0.0;
  double value = 0.0;
};
struct SampleRow {
  std::string name;
  double t = 0.0;
  double value = 0.0;
};
/// How many samples a series has in a time range and the t of the last: a paged read that
/// stops at t_last returns exactly `count` samples while the run appends more.
struct SeriesExtent {
  std::int64_t count = 0;
  double t_last = 0.0;
};
struct Bucket {
  double t_start = 0.0, t_end = 0.0;
  double min = 0.0, max = 0.0, mean = 0.0, last = 0.0;
  std::int64_t count = 0;
};

struct Checkpoint {
  std::string run_id;
  std::int64_t step = 0;
  double sim_time = 0.0;
  std::vector<std::uint8_t> blob;
};

/// One trajectory frame: per sphere its position, velocity, angular velocity (rad/T), radius,
/// grain (-1 for a wall sphere) and kind (0 grain sphere, 1 wall sphere); all arrays one
/// entry per sphere. The count may change from frame to frame (a heap grows).
struct TrajectoryFrame {
  std::int64_t step = 0;
  double t = 0.0;
  std::vector<double> x, y, vx, vy, wz, radius;
  std::vector<std::int64_t> grain;
  std::vector<std::uint8_t> kind;
};
struct TrajectoryInfo {
  std::int64_t frames = 0;
  std::int64_t bytes = 0;        ///< stored size of the frames' data
  std::int64_t max_spheres = 0;
};
/// Stored bytes per sphere of a frame (the daemon's trajectory limit counts these).
inline constexpr int kTrajectoryBytesPerSphere = 53;

class Store {
 public:
  /// Opens or creates the database, migrating older schemas. Throws StoreError for a
  /// database newer than this binary (message names both versions).
  static std::unique_ptr<Store> open(const std::string& path, const StoreOptions& options = {});
  virtual ~Store() = default;

  // ---- writes: serialised through the single writer thread; return after commit ----
  /// Appends one event; `expected_version` is the run's current version (0 for a new run).
  /// Returns the stored record. Throws ConflictError on a version mismatch or an illegal
  /// transition. Lifecycle events are durable (synchronous=FULL) when this returns.
  /// Throws InvalidInputError for a type neither in the lifecycle nor declared,
  /// "samples"/"checkpoint" (use the calls below), or a payload that is not a JSON object
  /// ("submitted" needs "params").
  virtual EventRecord append(const std::string& run_id, std::int64_t expected_version,
                             const std::string& type, const std::string& payload) = 0;
  /// Appends a batch of observable samples as one "samples" event plus projection rows.
  /// Per name, t must increase strictly, within the batch (else InvalidInputError) and
  /// beyond the name's last stored t (else ConflictError); t and value must be finite.
  /// Payload: {"series": {"<name>": [[t, value], ...]}} with shortest round-trip decimals.
  virtual EventRecord append_samples(const std::string& run_id, std::int64_t expected_version,
                                     const std::vector<SampleRow>& samples) = 0;
  /// Stores a checkpoint blob (and a "checkpoint" event {"step","sim_time","bytes",
  /// "fnv1a64"}); keeps the last StoreOptions::checkpoints_kept per run (at least 1).
  /// Reads verify the blob against the checksum in its event (StoreError if corrupt).
  virtual EventRecord put_checkpoint(const std::string& run_id, std::int64_t expected_version,
                                     const Checkpoint& checkpoint) = 0;

  /// Stores trajectory frames (steps increasing, beyond any stored one of the run; a frame
  /// whose step is stored already is replaced). synchronous=NORMAL, like samples.
  virtual void put_frames(const std::string& run_id, const std::vector<TrajectoryFrame>& frames) = 0;
  /// Drops the run's frames after `step` (all for step < 0): what a resumed run recomputes.
  virtual void discard_frames_after(const std::string& run_id, std::int64_t step) = 0;

  // ---- reads: each reader thread uses its own connection ----
  /// At most `limit` frames with step > after_step and t_from <= t <= t_to, by step (paged
  /// reads for streaming).
  virtual std::vector<TrajectoryFrame> frames(const std::string& run_id, std::int64_t after_step, int limit,
                                              double t_from, double t_to) = 0;
  virtual TrajectoryInfo trajectory_info(const std::string& run_id) = 0;
  /// The run's frame number `index` (0 = the first), in step order.
  virtual std::optional<TrajectoryFrame> frame_at(const std::string& run_id, std::int64_t index) = 0;
  virtual std::optional<RunRow> run(const std::string& run_id) = 0;
  virtual RunPage list_runs(const RunFilter& filter) = 0;
  /// Events of a run with seq > after_seq in seq order; run_id "" reads all runs;
  /// limit <= 0 means no limit.
  virtual std::vector<EventRecord> events(const std::string& run_id, std::int64_t after_seq,
                                          int limit) = 0;
  /// Observable names in order of first appearance.
  virtual std::vector<std::string> observable_names(const std::string& run_id) = 0;
  /// Samples with from <= t <= to (inclusive; nullopt = unbounded), by t.
  virtual std::vector<SamplePoint> series(const std::string& run_id, const std::string& name,
                                          std::optional<double> from,
                                          std::optional<double> to) = 0;
  /// With `cap` > 0 at most `cap` samples are counted (a cheap "more than a page?"), and
  /// t_last is the last of those.
  virtual SeriesExtent series_extent(const std::string& run_id, const std::string& name,
                                     std::optional<double> from, std::optional<double> to,
                                     std::int64_t cap = 0) = 0;
  /// One page of series(): at most `limit` samples with after < t <= to, by t (keyset
  /// paging, so a long series is read without holding it in memory).
  virtual std::vector<SamplePoint> series_page(const std::string& run_id, const std::string& name, double after,
                                               double to, int limit) = 0;
  /// [from, to] (default: the series' first and last t) cut into `buckets` equal
  /// intervals [t_start, t_end), the last one closed; empty buckets are omitted.
  /// buckets < 1 throws InvalidInputError. Reads ~1/64 of the rows via sample_blocks.
  virtual std::vector<Bucket> series_buckets(const std::string& run_id, const std::string& name,
                                             std::optional<double> from,
                                             std::optional<double> to, int buckets) = 0;
  virtual std::optional<Checkpoint> latest_checkpoint(const std::string& run_id) = 0;
  /// The kept checkpoint `n` places before the newest (0 = the newest); nullopt past the
  /// oldest kept. Throws StoreError when its blob does not match its checksum.
  virtual std::optional<Checkpoint> checkpoint_back(const std::string& run_id, int n) = 0;
  /// The kept checkpoint with sim_time closest to `sim_time` (ties: the later one).
  virtual std::optional<Checkpoint> checkpoint_nearest(const std::string& run_id,
                                                       double sim_time) = 0;
  /// A run with this hash: the newest succeeded one, else the newest still queued,
  /// running or interrupted; failed and cancelled runs never match.
  virtual std::optional<std::string> find_by_hash(const std::string& param_hash) = 0;
  /// Run ids with this status, oldest first.
  virtual std::vector<std::string> runs_with_status(const std::string& status) = 0;
  /// Idempotency keys: returns the run id stored for the key and its body hash.
  virtual std::optional<std::pair<std::string, std::string>> idempotency(const std::string& key) = 0;
  /// Binds key -> (body_hash, run_id); repeating the same binding is a no-op, another
  /// binding for a used key throws ConflictError.
  virtual void put_idempotency(const std::string& key, const std::string& body_hash,
                               const std::string& run_id) = 0;

  // ---- maintenance ----
  /// Drops and rebuilds every projection from the events alone.
  virtual void rebuild_projections() = 0;
  virtual int schema_version() = 0;
  /// The types this store accepts: the lifecycle plus StoreOptions::event_types.
  virtual const EventTypes& event_types() const = 0;
};

}  // namespace granular::storage
