// GET /health and GET /openapi.json: parse, call, serialise.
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

  router.add("GET", "/openapi.json", [](const Request& req, Response& res, const PathParams&) {
    if (!check_query(req, res, {})) return;
    send_json(res, 200, openapi_document());
  });
}

}  // namespace granular::api::detail
