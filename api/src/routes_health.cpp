// GET /health, GET /limits (every bound a request meets, with the flag that sets it) and
// GET /openapi.json: parse, call, serialise.
#include "granular/api/api.hpp"
#include "granular/engine/simulation.hpp"
#include "routes.hpp"

namespace granular::api::detail {

void add_health_routes(Router& router, const RouteContext& ctx) {
  router.add("GET", "/health", [ctx](const Request& req, Response& res, const PathParams&) {
    if (!check_query(req, res, {})) return;
    json j = {{"status", ctx.backend.stopping() ? "stopping" : "ok"},
              {"engine_version", std::string(engine::engine_version())},
              {"schema_version", ctx.backend.store().schema_version()},
              {"streams", ctx.streams.load()},
              {"max_streams", ctx.config.max_streams},
              {"uptime_seconds",
               std::chrono::duration<double>(std::chrono::steady_clock::now() - ctx.started).count()}};
    j["scheduler"] = ctx.backend.stats();
    send_json(res, 200, j);
  });

  router.add("GET", "/limits", [ctx](const Request& req, Response& res, const PathParams&) {
    if (!check_query(req, res, {})) return;
    const auto& c = ctx.config;
    const auto& r = c.run_limits;
    auto limit = [](const json& value, const char* flag, const char* unit, const char* refused) {
      return json{{"value", value}, {"flag", flag}, {"unit", unit}, {"refused_with", refused}};
    };
    json j = {
        {"max_body_bytes", limit(c.max_body_bytes, "--max-body", "bytes", "413")},
        {"max_grains", limit(r.max_grains, "--max-grains", "grains", "422 /grains/count")},
        {"max_steps", limit(r.max_steps, "--max-steps", "steps", "422 /duration/sim_time or /integrator/tolerance")},
        {"threads_per_run", limit(r.max_threads, "--threads-per-run", "threads", "422 /threads")},
        {"max_wall_spheres", limit(r.max_wall_spheres, "--max-wall-spheres", "spheres", "422 the scene's length field")},
        {"max_spheres", limit(r.max_spheres, "--max-spheres", "spheres", "422 /grains/count or the scene's length field")},
        {"max_setup_seconds", limit(r.max_setup_seconds, "--max-setup-seconds", "s", "422 /grains/count or the scene's length field")},
        {"max_setup_bytes", limit(r.max_setup_bytes, "--max-setup-bytes", "bytes", "422 /grains/count or the scene's length field")},
        {"max_trajectory_bytes", limit(c.max_trajectory_bytes, "--max-trajectory-bytes", "bytes", "422 /output/trajectory_interval")},
        {"max_samples_per_series", limit(r.max_samples_per_series, "--max-samples-per-series", "samples", "422 /sampling/interval")},
        {"max_run_bytes", limit(r.max_run_bytes, "--max-run-bytes", "bytes", "422 /sampling/interval or /duration/sim_time")},
        {"max_wall_seconds", limit(r.max_wall_seconds, "--max-wall-seconds", "s", "422 /duration/sim_time")},
        {"max_queued", limit(c.max_queued, "--max-queued", "runs", "429")},
        {"max_streams", limit(c.max_streams, "--max-streams", "streams", "503")},
        {"max_large_reads", limit(c.max_large_reads, "--max-large-reads", "reads", "429")},
        {"request_timeout_seconds",
         limit(static_cast<double>(c.request_deadline.count()) / 1000.0, "--request-timeout", "s", "408")},
        {"max_pending_per_client", limit(c.max_pending_per_client, "--max-pending-per-client", "connections", "429")},
        {"max_pending", limit(c.max_pending, "--max-pending", "connections", "the oldest closed")}};
    send_json(res, 200, j);
  });

  router.add("GET", "/openapi.json", [](const Request& req, Response& res, const PathParams&) {
    if (!check_query(req, res, {})) return;
    send_json(res, 200, openapi_document());
  });
}

}  // namespace granular::api::detail
