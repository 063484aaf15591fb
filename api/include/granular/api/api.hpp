// The HTTP/JSON API: route handlers that parse, call the backend or the store, and
// serialise. Installs itself on a cpp-httplib server (router, error and exception
// handlers, limits, timeouts, task queue).
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "granular/api/backend.hpp"
#include "granular/api/router.hpp"

namespace granular::api {

class Api {
 public:
  Api(Backend& backend, ApiConfig config);
  /// Routes, handlers, payload limit, timeouts and the elastic task queue.
  void install(httplib::Server& server);
  /// The address the server is bound to (after binding, before serving): the Host and
  /// Origin checks accept its names with this port.
  void set_address(const std::string& host, int port);
  const Router& router() const { return router_; }
  int live_streams() const { return streams_.load(); }

 private:
  void dispatch(const httplib::Request& req, httplib::Response& res);
  std::string timeout_detail() const;

  Backend& backend_;
  ApiConfig config_;
  Router router_;
  std::atomic<int> streams_{0};
  std::atomic<int> large_reads_{0};
  std::mutex idempotency_mutex_;
  std::chrono::steady_clock::time_point started_;
  std::vector<std::string> hosts_;  // accepted Host values (http_gate.hpp)
};

/// The OpenAPI 3.1 document served at /openapi.json (written by hand, checked by a test
/// against the router).
nlohmann::json openapi_document();

/// JSON representation of a stored run (GET /runs/{id}, list items, submit answers).
nlohmann::json run_to_json(const storage::RunRow& row);
std::string etag_of(const storage::RunRow& row);
bool is_terminal_status(const std::string& status);

}  // namespace granular::api
