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
  std::chrono::milliseconds request_deadline{10000};  ///< --request-timeout: a request's headers and body
  int max_large_reads = 2;  ///< --max-large-reads: full series of more than a page streamed at once; 429 beyond
  int max_pending_per_client = 16;  ///< --max-pending-per-client: incomplete requests of one address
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
  /// The run's estimate (its scene built for dt and phases). The daemon builds on its setup
  /// threads, not the caller's; nullopt when it cannot take the build now (queue full or
  /// stopping: the request answers 503). This default builds on the caller's thread.
  virtual std::optional<std::variant<scenes::Estimate, scenes::BuildError>> estimate(const scenes::ScenarioParams& params) {
    return scenes::estimate(params, cost_model());
  }
};

}  // namespace granular::api
