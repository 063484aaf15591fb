// OpenAPI 3.1 description of the daemon, written out by hand (a test checks that every
// route of the router is here, so the two cannot drift apart silently).
#include "granular/api/api.hpp"
#include "granular/engine/simulation.hpp"
#include "granular/scenes/scenario.hpp"
#include "routes.hpp"

namespace granular::api {
namespace {

using nlohmann::json;

json ref(const std::string& name) { return {{"$ref", "#/components/schemas/" + name}}; }
json resp_ref(const std::string& name) { return {{"$ref", "#/components/responses/" + name}}; }

json json_content(const json& schema) { return {{"application/json", {{"schema", schema}}}}; }

json path_param(const std::string& name, const std::string& description) {
  return {{"name", name}, {"in", "path"}, {"required", true}, {"description", description}, {"schema", {{"type", "string"}}}};
}

json query(const std::string& name, const std::string& type, const std::string& description) {
  return {{"name", name}, {"in", "query"}, {"required", false}, {"description", description}, {"schema", {{"type", type}}}};
}

json errors(std::initializer_list<int> codes) {
  json r = json::object();
  for (int c : codes) r[std::to_string(c)] = resp_ref("Problem");
  return r;
}

// The run request from the scene registry: every scenario's name and every group of its
// parameter table (GET /scenarios/{name} lists the fields inside).
json run_request_schema() {
  json props = {{"scenario", {{"type", "string"}, {"enum", scenes::scene_names()}}},
                {"preset", {{"type", "string"}}},
                {"seed", {{"type", "integer"}, {"minimum", 0}}}};
  // How the executor runs it (docs/cluster.md); checked in request.cpp (Execution).
  const json slurm_name = {{"type", "string"}, {"pattern", "^[A-Za-z0-9_.-]{1,64}$"}};
  props["execution"] = {
      {"type", "object"},
      {"description", "the run's own Slurm job options over the daemon's --slurm-* flags; a local-executor daemon answers 422"},
      {"additionalProperties", false},
      {"properties",
       {{"slurm",
         {{"type", "object"},
          {"additionalProperties", false},
          {"properties",
           {{"partition", slurm_name}, {"account", slurm_name}, {"qos", slurm_name},
            {"time_limit_minutes", {{"type", "integer"}, {"minimum", 1}, {"maximum", 527040}}}}}}}}}};
  for (const auto& name : scenes::scene_names())
    for (const auto& info : scenes::parameter_table(name)) {
      const auto slash = info.pointer.find('/', 1);
      const auto key = info.pointer.substr(1, slash == std::string::npos ? std::string::npos : slash - 1);
      if (props.contains(key)) continue;
      if (slash != std::string::npos)
        props[key] = {{"type", "object"}};
      else
        props[key] = {{"type", info.type == scenes::ParamType::integer ? "integer" : "string"}};
    }
  return {{"type", "object"},
          {"required", json::array({"scenario"})},
          {"description", "scenario, preset, seed, then any parameter of GET /scenarios/{name}, nested by its pointer; "
                          "unknown fields are refused"},
          {"properties", props},
          {"additionalProperties", false},
          {"examples",
           json::array({{{"scenario", "drum"}, {"seed", 7}, {"preset", "quick"},
                         {"grains", {{"model", "composite"}, {"count", 300}}},
                         {"drum", {{"diameter", 80}, {"omega", 0.05}}}, {"duration", {{"sim_time", 20}}}}})}};
}

json op(const std::string& id, const std::string& summary, json parameters, json responses) {
  json o = {{"operationId", id}, {"summary", summary}, {"responses", std::move(responses)}};
  if (!parameters.empty()) o["parameters"] = std::move(parameters);
  return o;
}

json merge(json a, const json& b) {
  for (auto it = b.begin(); it != b.end(); ++it) a[it.key()] = it.value();
  return a;
}

}  // namespace

json openapi_document() {
  const json run_id = path_param("id", "run id, as returned by POST /runs");
  const json obs_query = json::array({query("from", "number", "start of the window in simulated time (T)"),
                                      query("to", "number", "end of the window in simulated time (T)"),
                                      query("max_points", "integer",
                                            "downsample into at most this many buckets (min, max, mean, last per bucket)")});
  json paths = json::object();

  paths["/health"]["get"] = op("getHealth", "Liveness, versions and scheduler counters", json::array(),
                               {{"200", {{"description", "daemon is up"}, {"content", json_content({{"type", "object"}})}}}});
  paths["/limits"]["get"] =
      op("getLimits", "Every bound this daemon puts on a request: its value, unit, the flag that sets it and the answer beyond it",
         json::array(), {{"200", {{"description", "the limits"}, {"content", json_content({{"type", "object"}})}}}});
  const json html = {{"text/html", {{"schema", {{"type", "string"}}}}}};
  paths["/"]["get"] = op("getWebApp", "The web app: runs table, run pages with live plots, compare, submit (no token needed)",
                         json::array(), {{"200", {{"description", "the page"}, {"content", html}}}});
  paths["/static/{file}"]["get"] =
      op("getWebAsset", "A file of the web app (script, style sheet, plotting library)",
         json::array({path_param("file", "file name, e.g. app.js")}),
         {{"200", {{"description", "the file"}}}, {"404", {{"description", "no such file"}}}});
  paths["/openapi.json"]["get"] =
      op("getOpenApi", "This document", json::array(),
         {{"200", {{"description", "OpenAPI 3.1 document"}, {"content", json_content({{"type", "object"}})}}}});
  paths["/scenarios"]["get"] =
      op("listScenarios", "Scenarios with every parameter (default, unit, bounds, description), presets, observables and domain event types",
         json::array(), {{"200", {{"description", "all scenarios"}, {"content", json_content({{"type", "object"}})}}}});
  paths["/scenarios/{name}"]["get"] =
      op("getScenario", "One scenario", json::array({path_param("name", "drum, heap or silo")}),
         merge({{"200", {{"description", "the scenario"}, {"content", json_content(ref("Scenario"))}}}}, errors({404})));

  paths["/runs"]["post"] = merge(
      op("submitRun", "Submit a run (fields not given come from the preset, then from the defaults)",
         json::array({query("dry_run", "boolean", "validate and estimate only; nothing is run"),
                      {{"name", "Idempotency-Key"}, {"in", "header"}, {"required", false},
                       {"description", "same key and body: the same run; same key, other body: 422"},
                       {"schema", {{"type", "string"}}}}}),
         merge({{"200", {{"description", "dry run: resolved parameters, dt, steps, estimated wall time and memory"},
                         {"content", json_content(ref("DryRun"))}}},
                {"202", {{"description", "accepted; Location: /runs/{id}"},
                         {"headers", {{"Location", {{"schema", {{"type", "string"}}}}}}},
                         {"content", json_content(ref("Run"))}}}},
               errors({400, 401, 413, 415, 422, 429}))),
      json{{"requestBody", {{"required", true}, {"content", json_content(ref("RunRequest"))}}}});
  paths["/runs"]["get"] = op(
      "listRuns", "Runs, newest first, filtered, with cursor pagination",
      json::array({query("scenario", "string", "drum or heap"),
                   query("status", "string", "queued, running, succeeded, failed, cancelled, interrupted"),
                   query("grain_model", "string", "composite or sphere"),
                   query("sort", "string",
                         "sort key, - first for descending: created (default -created), updated, status, scenario, "
                         "grain_model, a dotted parameter path (drum.omega), summary.<name>, progress.fraction; "
                         "runs without the value come last; a sorted listing pages by offset"),
                   {{"name", "{choice parameter}"}, {"in", "query"}, {"required", false},
                    {"description", "equality on a choice or boolean parameter by dotted path, e.g. "
                                    "grains.friction=haff_werner, integrator.scheme=gear6, material.normal_law=hertz; "
                                    "a value the parameter cannot take is 400"},
                    {"schema", {{"type", "string"}}}},
                   query("page_size", "integer", "1..500, default 50"),
                   query("page_token", "string", "next_page_token of the previous page"),
                   {{"name", "min.{param}"}, {"in", "query"}, {"required", false},
                    {"description", "lower bound on a parameter (dotted path, e.g. min.drum.omega) or a summary value "
                                    "(min.summary.theta_mean_deg); max.{param} likewise"},
                    {"schema", {{"type", "number"}}}}}),
      merge({{"200", {{"description", "a page of runs"}, {"content", json_content(ref("RunPage"))}}}}, errors({400, 401})));
  paths["/runs/{id}"]["get"] =
      op("getRun", "Status, resolved parameters, progress, summary values, failure reason",
         json::array({run_id, {{"name", "If-None-Match"}, {"in", "header"}, {"required", false}, {"schema", {{"type", "string"}}}}}),
         merge({{"200", {{"description", "the run; ETag header"}, {"content", json_content(ref("Run"))}}},
                {"304", {{"description", "not modified since the ETag given"}}}},
               errors({401, 404})));
  paths["/runs/{id}/cancel"]["post"] =
      op("cancelRun", "Cancel a queued or running run (cooperative, within a second)", json::array({run_id}),
         merge({{"202", {{"description", "cancellation requested"}, {"content", json_content(ref("Run"))}}}},
               errors({401, 404, 409})));
  paths["/runs/{id}/events"]["get"] = op(
      "runEvents",
      "Events of a run: Server-Sent Events with Accept: text/event-stream (id = event sequence; resume with "
      "Last-Event-ID or ?after=), JSON pages otherwise",
      json::array({run_id, query("after", "integer", "only events with a larger sequence number"),
                   query("limit", "integer", "JSON pages: 1..1000, default 100"),
                   query("types", "string", "comma-separated event types to include (terminal events always are)"),
                   {{"name", "Last-Event-ID"}, {"in", "header"}, {"required", false}, {"schema", {{"type", "string"}}}}}),
      merge({{"200", {{"description", "event page, or a stream that ends after the terminal event"},
                      {"content", {{"application/json", {{"schema", ref("EventPage")}}},
                                   {"text/event-stream", {{"schema", {{"type", "string"}}},
                                                          {"x-itemSchema", ref("Event")}}}}}}}},
            errors({400, 401, 404, 503})));
  paths["/runs/{id}/observables"]["get"] =
      op("listObservables", "Observable names with units", json::array({run_id}),
         merge({{"200", {{"description", "observables"}, {"content", json_content({{"type", "object"}})}}}}, errors({401, 404})));
  json series_params = json::array({run_id, path_param("name", "observable name, e.g. theta")});
  for (const auto& q : obs_query) series_params.push_back(q);
  series_params.push_back(query("format", "string", "json (default) or csv"));
  paths["/runs/{id}/observables/{name}"]["get"] =
      op("getObservable", "An observable's series (JSON or CSV), optionally windowed and downsampled", series_params,
         merge({{"200", {{"description", "points (t, value) or buckets (t_start, t_end, min, max, mean, last, count)"},
                         {"content", {{"application/json", {{"schema", ref("Series")}}},
                                      {"text/csv", {{"schema", {{"type", "string"}}}}}}}}}},
               errors({400, 401, 404})));
  json plot_params = json::array({run_id, path_param("name", "observable name")});
  for (const auto& q : obs_query) plot_params.push_back(q);
  paths["/runs/{id}/plots/{name}.svg"]["get"] =
      op("plotObservable", "SVG plot of an observable with axes, units and title", plot_params,
         merge({{"200", {{"description", "SVG"}, {"content", {{"image/svg+xml", {{"schema", {{"type", "string"}}}}}}}}}},
               errors({400, 401, 404})));
  const json t_param = query("t", "number", "simulated time: the saved state nearest to it (default: the latest)");
  paths["/runs/{id}/snapshot.svg"]["get"] =
      op("snapshotSvg", "Grains and walls of the latest saved state (composite grains as their five disks)",
         json::array({run_id, t_param}),
         merge({{"200", {{"description", "SVG"}, {"content", {{"image/svg+xml", {{"schema", {{"type", "string"}}}}}}}}}},
               errors({400, 401, 404})));
  paths["/runs/{id}/snapshot.xyz"]["get"] =
      op("snapshotXyz", "The same frame as extended XYZ (species, pos, radius, velo, grain_id) for OVITO/ParaView",
         json::array({run_id, t_param}),
         merge({{"200", {{"description", "extended XYZ"}, {"content", {{"chemical/x-xyz", {{"schema", {{"type", "string"}}}}}}}}}},
               errors({400, 401, 404})));
  detail::add_frame_paths(paths, run_id);

  const json number = {{"type", "number"}};
  const json schemas = {
      {"Problem",
       {{"type", "object"},
        {"description", "RFC 9457 problem details"},
        {"required", json::array({"type", "title", "status"})},
        {"properties",
         {{"type", {{"type", "string"}}},
          {"title", {{"type", "string"}}},
          {"status", {{"type", "integer"}}},
          {"detail", {{"type", "string"}}},
          {"pointer", {{"type", "string"}, {"description", "JSON pointer of the first offending body field"}}},
          {"parameter", {{"type", "string"}, {"description", "offending query parameter or header"}}},
          {"errors",
           {{"type", "array"},
            {"items",
             {{"type", "object"},
              {"properties",
               {{"pointer", {{"type", "string"}}}, {"parameter", {{"type", "string"}}}, {"detail", {{"type", "string"}}}}}}}}}}}}},
      {"RunRequest", run_request_schema()},
      {"Run",
       {{"type", "object"},
        {"properties",
         {{"id", {{"type", "string"}}},
          {"scenario", {{"type", "string"}}},
          {"status", {{"type", "string"},
                      {"enum", storage::run_statuses()}}},
          {"grain_model", {{"type", "string"}}},
          {"params", {{"type", "object"}}},
          {"param_hash", {{"type", "string"}}},
          {"progress",
           {{"type", "object"},
            {"properties",
             {{"phase", {{"type", "string"}}}, {"step", {{"type", "integer"}}}, {"sim_time", number},
              {"sim_time_end", number}, {"fraction", number}, {"wall_seconds", number}, {"eta_seconds", number},
              {"sphere_steps_per_second", number}}}}},
          {"summary", {{"type", "object"}, {"additionalProperties", number}}},
          {"failure_reason", {{"type", "string"}}},
          {"version", {{"type", "integer"}}},
          {"created", {{"type", "string"}, {"format", "date-time"}}},
          {"updated", {{"type", "string"}, {"format", "date-time"}}},
          {"links", {{"type", "object"}}}}}}},
      {"RunPage",
       {{"type", "object"},
        {"properties", {{"runs", {{"type", "array"}, {"items", ref("Run")}}}, {"next_page_token", {{"type", "string"}}}}}}},
      {"DryRun",
       {{"type", "object"},
        {"properties",
         {{"dry_run", {{"type", "boolean"}}},
          {"params", {{"type", "object"}}},
          {"param_hash", {{"type", "string"}}},
          {"estimate",
           {{"type", "object"},
            {"properties",
             {{"dt", number}, {"dt_limit", number}, {"dt_over_limit", number},
              {"dt_source", {{"type", "string"}, {"enum", {"explicit", "tolerance", "default"}}}},
              {"tolerance", number}, {"predicted_error", number},
              {"steps", {{"type", "integer"}}}, {"spheres", {{"type", "integer"}}},
              {"wall_seconds", number}, {"memory_bytes", {{"type", "integer"}}}, {"static_overlap", number},
              {"warnings", {{"type", "array"}, {"items", {{"type", "object"}}}}}}}}}}}}},
      {"Event",
       {{"type", "object"},
        {"properties",
         {{"seq", {{"type", "integer"}}}, {"run_id", {{"type", "string"}}}, {"version", {{"type", "integer"}}},
          {"type", {{"type", "string"}}}, {"timestamp", {{"type", "string"}}}, {"payload", {{"type", "object"}}}}}}},
      {"EventPage",
       {{"type", "object"},
        {"properties",
         {{"events", {{"type", "array"}, {"items", ref("Event")}}}, {"next_after", {{"type", "integer"}}},
          {"status", {{"type", "string"}}}, {"more", {{"type", "boolean"}}}}}}},
      {"Series",
       {{"type", "object"},
        {"properties",
         {{"name", {{"type", "string"}}}, {"unit", {{"type", "string"}}}, {"downsampled", {{"type", "boolean"}}},
          {"points", {{"type", "array"}}}, {"buckets", {{"type", "array"}}}}}}},
      {"Scenario", {{"type", "object"}}}};

  return {{"openapi", "3.1.0"},
          {"info",
           {{"title", "granulard"},
            {"version", std::string(engine::engine_version())},
            {"description",
             "2D discrete-element simulations of granular matter (Poeschel & Buchholtz): submit, watch, fetch, "
             "browse and cancel runs. Errors are application/problem+json (RFC 9457). When the daemon binds "
             "beyond loopback every route except /health and /openapi.json needs Authorization: Bearer."}}},
          {"paths", paths},
          {"components",
           {{"schemas", schemas},
            {"responses",
             {{"Problem",
               {{"description", "problem details",},
                {"content", {{"application/problem+json", {{"schema", ref("Problem")}}}}}}}}},
            {"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}}}}};
}

}  // namespace granular::api
