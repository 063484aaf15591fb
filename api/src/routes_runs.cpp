// The runs resource: POST /runs (submit or dry run), GET /runs (filtered, paginated),
// GET /runs/{id} (ETag), POST /runs/{id}/cancel; and the run's JSON form.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <map>
#include <set>

#include "granular/api/api.hpp"
#include "granular/api/volume.hpp"
#include "granular/scenes/scene.hpp"
#include "routes.hpp"

namespace granular::api {

using namespace detail;

bool is_terminal_status(const std::string& status) { return storage::is_terminal_status(status); }

std::string etag_of(const storage::RunRow& row) {
  return "\"" + row.id + "-v" + std::to_string(row.version) + "\"";
}

json run_to_json(const storage::RunRow& row) {
  json j = {{"id", row.id},
            {"scenario", row.scenario},
            {"status", row.status},
            {"grain_model", row.grain_model},
            {"params", parse_or(row.params, json::object())},
            {"param_hash", row.param_hash},
            {"progress", parse_or(row.progress, json::object())},
            {"summary", parse_or(row.summary, json::object())},
            {"version", row.version},
            {"created", iso_time(row.created_ms)},
            {"updated", iso_time(row.updated_ms)},
            {"links",
             {{"self", "/runs/" + row.id},
              {"events", "/runs/" + row.id + "/events"},
              {"observables", "/runs/" + row.id + "/observables"},
              {"snapshot", "/runs/" + row.id + "/snapshot.svg"},
              {"frame", "/runs/" + row.id + "/frame.json"},
              {"trajectory", "/runs/" + row.id + "/trajectory"},
              {"cancel", "/runs/" + row.id + "/cancel"}}}};
  if (!row.failure_reason.empty()) j["failure_reason"] = row.failure_reason;
  return j;
}

namespace detail {

void add_run_routes(Router& router, const RouteContext& ctx) {
  router.add("POST", "/runs", [ctx](const Request& req, Response& res, const PathParams&) {
    if (!check_query(req, res, {"dry_run"})) return;
    bool dry = false;
    if (req.has_param("dry_run")) {
      const auto v = req.get_param_value("dry_run");
      if (v == "true" || v == "1" || v.empty())
        dry = true;
      else if (v != "false" && v != "0")
        return param_problem(res, 400, "dry_run", "must be true or false");
    }
    const auto parsed = parse_run_request(req.body, ctx.config.run_limits);
    if (const auto* p = std::get_if<Problem>(&parsed)) return send_problem(res, *p);
    const auto& run = std::get<ParsedRequest>(parsed);

    // From the parameters alone, here: the scene is built once, by the worker that runs it.
    const auto est = ctx.backend.estimate(run);
    if (const auto* be = std::get_if<scenes::BuildError>(&est))
      return send_problem(res, field_problem(422, "Scene cannot be built", {{be->pointer, "", be->message}}));
    const auto& e = std::get<scenes::Estimate>(est);
    if (e.steps > ctx.config.run_limits.max_steps) {
      // What makes the steps is named: a dt given explicitly or chosen by a tolerance when
      // it is far below the stability limit, else the duration.
      const bool by_tolerance = e.dt_source == "tolerance";
      const bool by_dt = e.dt_source == "explicit" && e.dt_limit > 0 && e.dt < 0.01 * e.dt_limit;
      char dt_text[32];
      std::snprintf(dt_text, sizeof dt_text, "%.3g", e.dt);
      const std::string field = by_tolerance ? "/integrator/tolerance" : by_dt ? "/integrator/dt" : "/duration/sim_time";
      const std::string remedy = by_tolerance ? " (loosen the tolerance, shorten the duration or raise --max-steps)"
                                 : by_dt      ? " (a larger dt, a shorter duration or a higher --max-steps)"
                                              : " (shorten the duration or raise --max-steps)";
      return send_problem(res, field_problem(422, "Limit exceeded",
                                             {{field, "",
                                               "the run would take " + std::to_string(e.steps) + " steps" +
                                                   (by_tolerance ? std::string(" at the dt = ") + dt_text + " this tolerance needs"
                                                    : by_dt      ? std::string(" at dt = ") + dt_text
                                                                 : std::string()) +
                                                   "; this daemon accepts at most " + std::to_string(ctx.config.run_limits.max_steps) +
                                                   remedy}}));
    }
    json estimate = {{"dt", e.dt},
                     {"dt_limit", e.dt_limit},
                     {"dt_over_limit", e.dt_limit > 0 ? e.dt / e.dt_limit : 0.0},
                     {"dt_source", e.dt_source},
                     {"predicted_error", e.predicted_error},
                     {"steps", e.steps},
                     {"spheres", e.spheres},
                     {"wall_seconds", e.wall_seconds},
                     {"memory_bytes", e.memory_bytes}};
    if (e.tolerance > 0) estimate["tolerance"] = e.tolerance;
    if (e.static_overlap > 0) {
      // The static load alone would reach the health limit: refused before the run spends
      // its hours (a 1000-grain quick heap failed at 630 grains after 894 s, issue 15).
      const double limit = run.params.health.max_overlap;
      if (e.static_overlap >= limit)
        return send_problem(res, field_problem(422, "Predicted to fail",
                                               {{"/material/Y", "",
                                                 "the predicted static overlap at the heap's base is " +
                                                     scenes::fmt_num(e.static_overlap, 3) +
                                                     " of the smallest radius, at or above /health/max_overlap = " +
                                                     scenes::fmt_num(limit, 3) + "; accepted: Y >= " +
                                                     scenes::fmt_num(run.params.material.Y * e.static_overlap / (0.5 * limit), 3) +
                                                     " (half the limit), or fewer grains (/grains/count)"}}));
      estimate["static_overlap"] = e.static_overlap;
      // Impacts and flows add to the static load (a platform heap measured 0.72 where 0.36 was
      // predicted, docs/scenes.md): half the limit is already a warning.
      if (e.static_overlap >= 0.5 * run.params.health.max_overlap)
        estimate["warnings"] = json::array({{{"pointer", "/material/Y"},
                                             {"detail", "the predicted static overlap at the heap's base is " +
                                                            scenes::fmt_num(e.static_overlap, 3) +
                                                            " of the smallest radius, over half of /health/max_overlap = " +
                                                            scenes::fmt_num(run.params.health.max_overlap, 3) +
                                                            "; impacts add to it: a stiffer Y or fewer grains"}}});
    }
    if (auto too_big = trajectory_estimate(run.params, e, ctx.config.max_trajectory_bytes, estimate))
      return send_problem(res, *too_big);
    if (auto over = check_volume(run.params, e, ctx.config.run_limits, estimate)) return send_problem(res, *over);
    const auto identical = ctx.backend.store().find_by_hash(run.param_hash);

    if (dry) {
      json j = {{"dry_run", true}, {"params", run.resolved}, {"param_hash", run.param_hash}, {"estimate", estimate}};
      if (identical) j["identical_run"] = *identical;
      return send_json(res, 200, j);
    }

    const bool has_key = req.has_header("Idempotency-Key");
    const auto key = req.get_header_value("Idempotency-Key");
    if (has_key && (key.empty() || key.size() > 200 ||
                    !std::all_of(key.begin(), key.end(), [](char c) { return c > 0x20 && c < 0x7f; })))
      return param_problem(res, 400, "Idempotency-Key", "must be 1 to 200 printable ASCII characters");

    auto answer = [&](const std::string& id, bool replay) {
      auto row = ctx.backend.store().run(id);
      if (!row) return send_problem(res, 500, "Internal Server Error", "the run was not recorded");
      json j = run_to_json(*row);
      j["estimate"] = estimate;
      if (identical && *identical != id) j["identical_run"] = *identical;
      res.set_header("Location", "/runs/" + id);
      res.set_header("ETag", etag_of(*row));
      if (replay) res.set_header("Idempotent-Replayed", "true");
      send_json(res, 202, j);
    };
    auto queue_full = [&] {
      res.set_header("Retry-After", "10");
      send_problem(res, problem(429, "Too Many Requests",
                                "the run queue is full (" + std::to_string(ctx.config.max_queued) +
                                    " queued); retry later or raise --max-queued"));
    };

    if (!has_key) {
      const auto id = ctx.backend.submit(run);
      if (!id) return queue_full();
      return answer(*id, false);
    }
    // Same key, same body: the same run; same key, another body: 422.
    const auto body_hash = sha256_hex(canonical_body(req.body));
    std::lock_guard lock(ctx.idempotency_mutex);
    if (const auto prior = ctx.backend.store().idempotency(key)) {
      if (prior->second != body_hash)
        return param_problem(res, 422, "Idempotency-Key", "this key was used with a different request body");
      return answer(prior->first, true);
    }
    const auto id = ctx.backend.submit(run);
    if (!id) return queue_full();
    ctx.backend.store().put_idempotency(key, body_hash, *id);
    answer(*id, false);
  });

  router.add("GET", "/runs", [ctx](const Request& req, Response& res, const PathParams&) {
    storage::RunFilter f;
    std::set<std::string> param_keys;
    std::map<std::string, std::set<std::string>> choice_keys;  // dotted path -> values any scene allows
    for (const auto& s : scenes::scene_names())
      for (const auto& info : scenes::parameter_table(s)) {
        std::string dotted = info.pointer.substr(1);
        std::replace(dotted.begin(), dotted.end(), '/', '.');
        if (info.type == scenes::ParamType::number || info.type == scenes::ParamType::integer) param_keys.insert(dotted);
        if (info.type == scenes::ParamType::choice) choice_keys[dotted].insert(info.choices.begin(), info.choices.end());
        if (info.type == scenes::ParamType::boolean) choice_keys[dotted].insert({"true", "false"});
      }
    param_keys.insert("seed");
    for (const auto& [key, value] : req.params) {
      if (req.get_param_value_count(key) > 1) return param_problem(res, 400, key, "given more than once");
      if (key == "scenario") {
        if (!scenes::find_scene(value))
          return param_problem(res, 400, key, "must be one of " + join_names(scenes::scene_names()));
        f.scenario = value;
      } else if (key == "status") {
        const auto& ok = storage::run_statuses();
        if (std::find(ok.begin(), ok.end(), value) == ok.end())
          return param_problem(res, 400, key, "must be one of " + join_names(ok));
        f.status = value;
      } else if (key == "grain_model") {
        if (value != "composite" && value != "sphere") return param_problem(res, 400, key, "must be composite or sphere");
        f.grain_model = value;
      } else if (key == "sort") {
        const bool desc = !value.empty() && value[0] == '-';
        const std::string k = desc ? value.substr(1) : value;
        static const std::set<std::string> columns = {"created", "updated", "status", "scenario", "grain_model"};
        const bool summary = k.rfind("summary.", 0) == 0 && k.size() > 8 && k.size() < 72 &&
                             std::all_of(k.begin() + 8, k.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; });
        if (columns.count(k) || summary || k == "progress.fraction" || k == "progress.sim_time") f.sort = k;
        else if (param_keys.count(k) || choice_keys.count(k)) f.sort = "$." + k;
        else
          return param_problem(res, 400, key, "unknown sort key '" + k.substr(0, 60) +
                                                  "'; use created, updated, status, scenario, grain_model, a dotted parameter path "
                                                  "(drum.omega), summary.<name> or progress.fraction, with a leading - for descending");
        f.descending = desc;
      } else if (const auto choice = choice_keys.find(key); choice != choice_keys.end()) {
        if (!choice->second.count(value))
          return param_problem(res, 400, key, "must be one of " + join_names({choice->second.begin(), choice->second.end()}));
        if (value == "true" || value == "false") f.equals.push_back({"$." + key, "", value == "true" ? 1.0 : 0.0});
        else f.equals.push_back({"$." + key, value, std::nullopt});
      } else if (key == "page_size") {
        const auto n = parse_int(value);
        if (!n || *n < 1 || *n > 500) return param_problem(res, 400, key, "must be an integer in [1, 500]");
        f.page_size = static_cast<int>(*n);
      } else if (key == "page_token") {
        if (value.size() > 512) return param_problem(res, 400, key, "not a token this daemon issued");
        f.page_token = value;
      } else if (key.rfind("min.", 0) == 0 || key.rfind("max.", 0) == 0) {
        const std::string field = key.substr(4);
        std::string store_key;
        if (field.rfind("summary.", 0) == 0) {
          const std::string name = field.substr(8);
          const bool ok = !name.empty() && name.size() < 64 && std::all_of(name.begin(), name.end(), [](char c) {
            return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
          });
          if (!ok) return param_problem(res, 400, key, "summary values are named summary.<name>, e.g. min.summary.theta_mean_deg");
          store_key = field;
        } else if (param_keys.count(field)) {
          store_key = "$." + field;
        } else {
          return param_problem(res, 400, key, "unknown parameter '" + field.substr(0, 60) +
                                                  "'; use a dotted parameter path such as min.drum.omega or a summary value such as min.summary.theta_mean_deg");
        }
        const auto v = parse_double(value);
        if (!v) return param_problem(res, 400, key, "must be a finite number");
        auto it = std::find_if(f.ranges.begin(), f.ranges.end(), [&](const auto& r) { return r.key == store_key; });
        if (it == f.ranges.end()) {
          f.ranges.push_back({store_key, std::nullopt, std::nullopt});
          it = f.ranges.end() - 1;
        }
        (key[1] == 'i' ? it->min : it->max) = *v;
      } else {
        return param_problem(res, 400, key,
                             "unknown query parameter; accepted: scenario, status, grain_model, sort, page_size, page_token, "
                             "a choice parameter by dotted path (grains.friction=haff_werner), "
                             "min.<param>, max.<param>, min.summary.<name>, max.summary.<name>");
      }
    }
    storage::RunPage page;
    try {
      page = ctx.backend.store().list_runs(f);
    } catch (const storage::StoreError&) {
      return param_problem(res, 400, "page_token", "not a token this daemon issued for this filter");
    }
    json runs = json::array();
    for (const auto& r : page.runs) runs.push_back(run_to_json(r));
    json j = {{"runs", runs}};
    if (!page.next_page_token.empty()) {
      j["next_page_token"] = page.next_page_token;
      std::string next = "/runs?page_token=" + httplib::detail::encode_query_param(page.next_page_token);
      for (const auto& [k, v] : req.params)
        if (k != "page_token") next += "&" + httplib::detail::encode_query_param(k) + "=" + httplib::detail::encode_query_param(v);
      res.set_header("Link", "<" + next + ">; rel=\"next\"");
    } else {
      j["next_page_token"] = "";
    }
    send_json(res, 200, j);
  });

  router.add("GET", "/runs/{id}", [ctx](const Request& req, Response& res, const PathParams& p) {
    if (!check_query(req, res, {})) return;
    const auto row = ctx.load_run(p[0], res);
    if (!row) return;
    const auto tag = etag_of(*row);
    res.set_header("ETag", tag);
    res.set_header("Cache-Control", "no-cache");
    const auto inm = req.get_header_value("If-None-Match");
    if (!inm.empty() && (inm == "*" || inm.find(tag) != std::string::npos)) {
      res.status = 304;
      return;
    }
    send_json(res, 200, run_to_json(*row));
  });

  router.add("POST", "/runs/{id}/cancel", [ctx](const Request& req, Response& res, const PathParams& p) {
    if (!check_query(req, res, {})) return;
    if (!ctx.load_run(p[0], res)) return;
    switch (ctx.backend.cancel(p[0])) {
      case CancelOutcome::not_found: return param_problem(res, 404, "id", "no run with id " + p[0]);
      case CancelOutcome::already_terminal: {
        const auto row = ctx.backend.store().run(p[0]);
        Problem pr = problem(409, "Conflict", "the run has already finished; nothing to cancel");
        pr.extra = {{"run_id", p[0]}, {"current_state", row ? row->status : ""}};
        return send_problem(res, pr);
      }
      case CancelOutcome::requested: break;
    }
    const auto row = ctx.backend.store().run(p[0]);
    json j = row ? run_to_json(*row) : json{{"id", p[0]}};
    j["cancel"] = "requested";
    res.set_header("Location", "/runs/" + p[0]);
    send_json(res, 202, j);
  });
}

}  // namespace detail
}  // namespace granular::api
