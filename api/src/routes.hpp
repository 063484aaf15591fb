// What the route files share: the handlers' context (backend, configuration, live-stream
// counter) and the HTTP helpers every resource uses (JSON and problem answers, query checks).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <initializer_list>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "granular/api/backend.hpp"
#include "granular/api/problem.hpp"
#include "granular/api/router.hpp"

namespace granular::api::detail {

using nlohmann::json;
using httplib::Request;
using httplib::Response;

inline constexpr const char* kJson = "application/json";
inline constexpr const char* kSse = "text/event-stream";  // exactly: cpp-httplib compresses anything else

std::string dump(const json& j);
void send_json(Response& res, int status, const json& body);
void send_problem(Response& res, const Problem& p);
void send_problem(Response& res, int status, const std::string& title, const std::string& detail);
/// A problem naming a query parameter, header or path segment.
void param_problem(Response& res, int status, const std::string& name, const std::string& detail);
std::string iso_time(std::int64_t ms);
json parse_or(const std::string& text, json fallback);
std::optional<double> parse_double(const std::string& s);
std::optional<std::int64_t> parse_int(const std::string& s);
/// 17 significant digits: CSV and XYZ numbers that read back exactly.
std::string fmt17(double v);
std::string join_names(const std::vector<std::string>& names);
/// ?from= and ?to= (simulated time, inclusive) when given; false after answering 400 naming the bad one.
bool parse_time_bounds(const Request& req, Response& res, std::optional<double>& from, std::optional<double>& to);
/// Query parameters not named in `allowed` are refused (400), so typos do not silently do nothing.
bool check_query(const Request& req, Response& res, std::initializer_list<std::string_view> allowed);

/// References to what the handlers need from the Api; copied into each handler.
struct RouteContext {
  Backend& backend;
  const ApiConfig& config;
  std::atomic<int>& streams;
  std::mutex& idempotency_mutex;
  std::chrono::steady_clock::time_point started;
  std::atomic<int>& large_reads;  ///< full-series reads being streamed (--max-large-reads)

  /// Loads a run or answers 404; used by every /runs/{id}... route.
  std::optional<storage::RunRow> load_run(const std::string& id, Response& res) const;
};

void add_health_routes(Router& router, const RouteContext& ctx);      // /health, /openapi.json
void add_scenario_routes(Router& router, const RouteContext& ctx);    // /scenarios...
void add_run_routes(Router& router, const RouteContext& ctx);         // /runs, /runs/{id}, cancel
void add_event_routes(Router& router, const RouteContext& ctx);       // /runs/{id}/events (JSON, SSE)
void add_observable_routes(Router& router, const RouteContext& ctx);  // observables, plots, snapshots
void add_frame_routes(Router& router, const RouteContext& ctx);       // live frame, trajectory (routes_frames.cpp)
void add_frame_paths(json& paths, const json& run_id);                // their OpenAPI entries (openapi_frames.cpp)
/// Adds the trajectory's frames and bytes to a submit's estimate; a problem naming
/// /output/trajectory_interval when they pass --max-trajectory-bytes.
std::optional<Problem> trajectory_estimate(const scenes::ScenarioParams& params, const scenes::Estimate& e,
                                           double max_bytes, json& estimate);

}  // namespace granular::api::detail
