// What the HTTP layer needs from the daemon: the store for reads, and the scheduler for
// everything that changes a run (submit, cancel) or waits on one (live streams).
// service/ implements it; tests may implement it too.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "granular/api/request.hpp"
#include "granular/storage/store.hpp"

namespace granular::api {

struct ApiConfig {
  RunLimits run_limits;
  std::size_t max_body_bytes = 1 << 20;  ///< larger request bodies get 413
  int max_streams = 32;                  ///< live SSE streams; beyond: 503 + Retry-After
  std::size_t max_queued = 64;           ///< queued runs; beyond: 429 + Retry-After
  std::string token;                     ///< bearer token; "" = none required
  int port = 0;                          ///< the port bound (Api::set_address), for the Host check
  std::vector<std::string> allowed_hosts;  ///< --allow-host: more Host names (NAME or NAME:PORT)
  bool check_host = true;                ///< Host and Origin must be the daemon's own
  std::chrono::milliseconds heartbeat{15000};  ///< SSE comment line while idle
  std::chrono::milliseconds stream_poll{250};  ///< provider wake-up (bounds stop() latency)
  double max_trajectory_bytes = 256e6;   ///< --max-trajectory-bytes: a run's stored frames (422 beyond)
  std::chrono::milliseconds request_deadline{10000};  ///< --request-timeout: a request's headers and body
  int max_large_reads = 2;  ///< --max-large-reads: full series of more than a page streamed at once; 429 beyond
  int max_pending_per_client = 16;  ///< --max-pending-per-client: incomplete requests of one address
  int max_pending = 32;  ///< --max-pending: incomplete requests of all addresses; the oldest is closed beyond
};

enum class CancelOutcome { requested, already_terminal, not_found };

class Backend {
 public:
  virtual ~Backend() = default;
  virtual storage::Store& store() = 0;
  /// Records a validated run as submitted and queues it. nullopt = the queue is full.
  virtual std::optional<std::string> submit(const ParsedRequest& request) = 0;
  virtual CancelOutcome cancel(const std::string& run_id) = 0;
  /// Blocks until an event newer than `after_seq` of the run is committed, or the timeout.
  /// Returns the newest seq the daemon knows for the run, or -1 if it does not track it.
  virtual std::int64_t wait_for_event(const std::string& run_id, std::int64_t after_seq,
                                      std::chrono::milliseconds timeout) = 0;
  virtual bool stopping() const = 0;
  /// Scheduler counters for /health: queued, running, workers.
  virtual nlohmann::json stats() = 0;
  /// The cost model dry runs and submits estimate with: this machine's once calibrated,
  /// the built-in rates until then.
  virtual scenes::CostModel cost_model() { return scenes::builtin_cost_model(); }
  /// The estimate of a parsed (so validated) request from its parameters alone: nothing is
  /// built, no engine step, at this backend's cost model; microseconds, on the caller's thread.
  std::variant<scenes::Estimate, scenes::BuildError> estimate(const ParsedRequest& request) {
    return scenes::estimate_validated(request.params, cost_model());
  }
  /// The latest frame of a running run, taken at its sampling interval (running = true), or
  /// the last one of a run that ended lately (running = false); null when there is none.
  virtual std::shared_ptr<const scenes::Frame> live_frame(const std::string& /*run_id*/, bool& running) {
    running = false;
    return nullptr;
  }
};

}  // namespace granular::api
