// Run requests: JSON body -> ScenarioParams (defaults, then preset, then user fields),
// strict about unknown fields and types; resolved parameters back to canonical JSON;
// the canonical parameter hash that identifies identical runs.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "granular/api/problem.hpp"
#include "granular/scenes/scenario.hpp"

namespace granular::api {

/// Caps a daemon puts on a single run (configurable on the command line).
struct RunLimits {
  std::int64_t max_grains = 20000;
  std::uint64_t max_steps = 200'000'000;
  int max_threads = 1;  ///< threads per run the daemon grants
  int default_threads = 0;  ///< threads when the request names none; 0 = max_threads
  std::string threads_source = "--threads-per-run";  ///< what sets max_threads, for the 422
  // Setup cost, checked from the parameters before anything is built (scenes::setup_cost).
  double max_wall_spheres = 20000;    ///< --max-wall-spheres
  double max_spheres = 120000;        ///< --max-spheres: wall and grain spheres
  double max_setup_seconds = 5.0;     ///< --max-setup-seconds: estimated build time
  double max_setup_bytes = 256e6;     ///< --max-setup-bytes: estimated memory of the built scene
  // Volume, checked from the estimate before a run is queued (api/volume.hpp); 0 = unbounded.
  double max_samples_per_series = 1e6;  ///< --max-samples-per-series
  double max_run_bytes = 2e9;           ///< --max-run-bytes: what a run adds to the database
  double max_wall_seconds = 86400;      ///< --max-wall-seconds: estimated wall time on one thread
  bool slurm_executor = false;  ///< --executor slurm: a request may carry /execution/slurm job options
};

/// The setup-cost limits a run exceeds, each naming the field that drives it and the limit
/// (empty when it is affordable).
std::vector<Issue> setup_limit_issues(const scenes::ScenarioParams& params, const RunLimits& limits);

struct ParsedRequest {
  scenes::ScenarioParams params;
  nlohmann::json resolved;   ///< every parameter, canonical (see params_to_json)
  std::string param_hash;    ///< hex SHA-256 of the canonical identity
};

/// Parses and validates a POST /runs body. Syntax, structure (type, unknown field) -> 400;
/// values out of bounds or cross-field rules -> 422. Never throws for any input.
std::variant<ParsedRequest, Problem> parse_run_request(std::string_view body,
                                                       const RunLimits& limits);

/// Resolved parameters as JSON: {"scenario", "seed", "preset", ...every table field}.
nlohmann::json params_to_json(const scenes::ScenarioParams& params);
/// Inverse of params_to_json for stored (already validated) parameters. Throws on junk.
scenes::ScenarioParams params_from_json(const nlohmann::json& resolved);

/// Hex SHA-256 over the canonical JSON of (parameters without threads, seed, engine version).
std::string param_hash(const nlohmann::json& resolved, std::string_view engine_version);

/// Hex SHA-256 of arbitrary bytes.
std::string sha256_hex(std::string_view data);

/// `given` equals the secret `expected` (never when `expected` is empty), in a time that does
/// not depend on where they differ: for bearer tokens and per-run worker tokens.
bool constant_time_equal(const std::string& given, const std::string& expected);

/// Canonical JSON text of a body (sorted keys, fixed number format) for Idempotency-Key
/// comparison; "" when the body is not JSON.
std::string canonical_body(std::string_view body);

}  // namespace granular::api
