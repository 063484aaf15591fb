// Route handlers: parse, call, serialise. Every error is problem+json; no exception text
// reaches a client (it goes to stderr).
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <set>
#include <sstream>

#include "granular/api/api.hpp"
#include "granular/api/http_pool.hpp"
#include "granular/engine/simulation.hpp"
#include "granular/scenes/svg.hpp"

namespace granular::api {
namespace {

using nlohmann::json;
using httplib::Request;
using httplib::Response;

constexpr const char* kJson = "application/json";
constexpr const char* kSse = "text/event-stream";  // exactly: cpp-httplib compresses anything else

std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

void send_json(Response& res, int status, const json& body) {
  res.status = status;
  res.set_content(dump(body), kJson);
}

void send_problem(Response& res, const Problem& p) {
  res.status = p.status;
  res.set_content(dump(p.to_json()), kProblemType);
}

void send_problem(Response& res, int status, const std::string& title, const std::string& detail) {
  send_problem(res, problem(status, title, detail));
}

void param_problem(Response& res, int status, const std::string& name, const std::string& detail) {
  send_problem(res, field_problem(status, status_title(status), {{"", name, detail}}));
}

std::string iso_time(std::int64_t ms) {
  const std::time_t s = static_cast<std::time_t>(ms / 1000);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1,
                tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, int(ms % 1000));
  return buf;
}

json parse_or(const std::string& text, json fallback) {
  if (text.empty()) return fallback;
  json j = json::parse(text, nullptr, false);
  return j.is_discarded() ? fallback : j;
}

bool valid_run_id(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_';
  });
}

std::optional<double> parse_double(const std::string& s) {
  if (s.empty() || s.size() > 64) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<std::int64_t> parse_int(const std::string& s) {
  std::int64_t v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || r.ec != std::errc() || r.ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

std::string fmt17(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// Query parameters not named in `allowed` are refused, so typos do not silently do nothing.
bool check_query(const Request& req, Response& res, std::initializer_list<std::string_view> allowed) {
  for (const auto& [key, value] : req.params) {
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      std::string list;
      for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      param_problem(res, 400, key, "unknown query parameter" + (list.empty() ? std::string() : "; accepted: " + list));
      return false;
    }
    if (req.get_param_value_count(key) > 1) {
      param_problem(res, 400, key, "given more than once");
      return false;
    }
  }
  return true;
}

std::string join_names(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

// A stored run of a scenario this build does not know lists no declared observables.
const std::vector<scenes::ObservableInfo>& scene_observables(const std::string& scenario) {
  static const std::vector<scenes::ObservableInfo> none;
  return scenes::find_scene(scenario) ? scenes::observables(scenario) : none;
}

std::string param_type_name(scenes::ParamType t) {
  switch (t) {
    case scenes::ParamType::number: return "number";
    case scenes::ParamType::integer: return "integer";
    case scenes::ParamType::boolean: return "boolean";
    case scenes::ParamType::choice: return "choice";
    case scenes::ParamType::text: return "text";
  }
  return "text";
}

json value_json(const scenes::ParamValue& v) {
  return std::visit([](const auto& x) { return json(x); }, v);
}

json scenario_json(const std::string& s) {
  const scenes::ScenarioParams defaults = scenes::default_params(s);
  json params = json::array();
  for (const auto& info : scenes::parameter_table(s)) {
    json p = {{"pointer", info.pointer},
              {"type", param_type_name(info.type)},
              {"unit", info.unit},
              {"description", info.description},
              {"default", value_json(scenes::get_param(defaults, info))}};
    if (info.type == scenes::ParamType::number || info.type == scenes::ParamType::integer) {
      p["min"] = info.min;
      p["max"] = info.max;
    }
    if (!info.choices.empty()) p["choices"] = info.choices;
    params.push_back(std::move(p));
  }
  json presets = json::array();
  for (const auto& name : scenes::preset_names()) {
    const auto pr = scenes::preset(s, name);
    if (!pr) continue;
    json values = json::object();
    for (const auto& info : scenes::parameter_table(s)) {
      const auto a = scenes::get_param(*pr, info), b = scenes::get_param(defaults, info);
      if (a != b) values[info.pointer] = value_json(a);
    }
    presets.push_back({{"name", name}, {"description", scenes::preset_description(s, name)}, {"overrides", values}});
  }
  json obs = json::array();
  for (const auto& o : scenes::observables(s))
    obs.push_back({{"name", o.name}, {"unit", o.unit}, {"description", o.description}});
  return {{"name", s},
          {"parameters", params},
          {"presets", presets},
          {"observables", obs},
          {"fixed", {{"/scenario", "scenario name"}, {"/preset", "preset name, applied before your fields"},
                     {"/seed", "random seed (non-negative integer)"}}}};
}

json event_json(const storage::EventRecord& e) {
  return {{"seq", e.seq},
          {"run_id", e.run_id},
          {"version", e.version},
          {"type", e.type},
          {"timestamp", iso_time(e.timestamp_ms)},
          {"payload", parse_or(e.payload, json::object())}};
}

bool terminal_event(const std::string& type) {
  return type == "completed" || type == "failed" || type == "cancelled";
}

const scenes::ObservableInfo* find_observable(const std::string& s, const std::string& name) {
  for (const auto& o : scene_observables(s))
    if (o.name == name) return &o;
  return nullptr;
}

struct ObservableQuery {
  std::optional<double> from, to;
  std::optional<int> max_points;
  bool csv = false;
};

bool parse_observable_query(const Request& req, Response& res, ObservableQuery& q, bool allow_format) {
  if (allow_format ? !check_query(req, res, {"from", "to", "max_points", "format"})
                   : !check_query(req, res, {"from", "to", "max_points"}))
    return false;
  for (const char* key : {"from", "to"}) {
    if (!req.has_param(key)) continue;
    const auto v = parse_double(req.get_param_value(key));
    if (!v) {
      param_problem(res, 400, key, "must be a finite number (simulated time, unit T)");
      return false;
    }
    (std::string_view(key) == "from" ? q.from : q.to) = *v;
  }
  if (q.from && q.to && *q.from > *q.to) {
    param_problem(res, 400, "from", "must not be greater than 'to'");
    return false;
  }
  if (req.has_param("max_points")) {
    const auto v = parse_int(req.get_param_value("max_points"));
    if (!v || *v < 1 || *v > 100000) {
      param_problem(res, 400, "max_points", "must be an integer in [1, 100000]");
      return false;
    }
    q.max_points = static_cast<int>(*v);
  }
  if (req.has_param("format")) {
    const auto f = req.get_param_value("format");
    if (f != "csv" && f != "json") {
      param_problem(res, 400, "format", "must be 'json' or 'csv'");
      return false;
    }
    q.csv = f == "csv";
  } else if (allow_format) {
    const auto accept = req.get_header_value("Accept");
    q.csv = accept.find("text/csv") != std::string::npos && accept.find(kJson) == std::string::npos;
  }
  return true;
}

std::string xyz_of(const scenes::Frame& f, const std::string& run_id) {
  std::ostringstream os;
  const std::size_t n = f.x.size();
  double xmin = 0, xmax = 0, ymin = 0, ymax = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = i < f.radius.size() ? f.radius[i] : 0.0;
    if (i == 0 || f.x[i] - r < xmin) xmin = f.x[i] - r;
    if (i == 0 || f.x[i] + r > xmax) xmax = f.x[i] + r;
    if (i == 0 || f.y[i] - r < ymin) ymin = f.y[i] - r;
    if (i == 0 || f.y[i] + r > ymax) ymax = f.y[i] + r;
  }
  const double lx = std::max(xmax - xmin, 1.0), ly = std::max(ymax - ymin, 1.0);
  os << n << "\n";
  // Extended XYZ comment line: a non-periodic cell around the frame so OVITO/ParaView size
  // the view; species W = wall sphere, G = sphere of a grain.
  os << "Lattice=\"" << fmt17(lx) << " 0 0 0 " << fmt17(ly) << " 0 0 0 1\" Origin=\"" << fmt17(xmin) << " "
     << fmt17(ymin) << " -0.5\" Properties=species:S:1:pos:R:3:radius:R:1:velo:R:3:grain_id:I:1 Time="
     << fmt17(f.t) << " pbc=\"F F F\" run_id=" << run_id << "\n";
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t g = i < f.grain.size() ? f.grain[i] : -1;
    os << (g < 0 ? "W " : "G ") << fmt17(f.x[i]) << " " << fmt17(f.y[i]) << " 0 "
       << fmt17(i < f.radius.size() ? f.radius[i] : 0.0) << " " << fmt17(i < f.vx.size() ? f.vx[i] : 0.0) << " "
       << fmt17(i < f.vy.size() ? f.vy[i] : 0.0) << " 0 " << g << "\n";
  }
  return os.str();
}

bool constant_time_equal(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i % (b.size() ? b.size() : 1)]);
  return diff == 0 && !b.empty();
}

// State of one SSE connection, shared by the provider and the releaser; its destructor
// releases the stream slot whichever way the connection ends.
struct StreamState {
  std::atomic<int>& counter;
  std::string run_id;
  std::int64_t cursor = 0;
  std::set<std::string> types;  // empty = all
  bool started = false;
  std::chrono::steady_clock::time_point last_write = std::chrono::steady_clock::now();
  ~StreamState() { --counter; }
};

// One call of the SSE provider: catch up from the store, or wait briefly and heartbeat.
// Returns false to drop the connection (client gone).
bool sse_step(StreamState& state, Backend& backend_ref, std::chrono::milliseconds heartbeat,
              std::chrono::milliseconds poll, httplib::DataSink& sink) {
  StreamState* st = &state;
  Backend* backend = &backend_ref;
  auto write = [&](const std::string& s) {
    st->last_write = std::chrono::steady_clock::now();
    return sink.write(s.data(), s.size());
  };
  if (!st->started) {
    st->started = true;
    if (!write("retry: 2000\n: stream of run " + st->run_id + "\n\n")) return false;
  }
  if (backend->stopping()) {
    sink.done();
    return true;
  }
  const auto batch = backend->store().events(st->run_id, st->cursor, 200);
  bool terminal = false;
  for (const auto& e : batch) {
    st->cursor = e.seq;
    terminal = terminal || terminal_event(e.type);
    if (!st->types.empty() && !st->types.count(e.type) && !terminal_event(e.type)) continue;
    if (!write("id: " + std::to_string(e.seq) + "\nevent: " + e.type + "\ndata: " + dump(event_json(e)) + "\n\n"))
      return false;
  }
  if (terminal) {
    sink.done();
    return true;
  }
  if (!batch.empty()) return true;
  // Caught up: a finished run has nothing more to say.
  if (const auto row_now = backend->store().run(st->run_id); !row_now || is_terminal_status(row_now->status)) {
    if (!backend->store().events(st->run_id, st->cursor, 1).empty()) return true;
    sink.done();
    return true;
  }
  backend->wait_for_event(st->run_id, st->cursor, poll);
  if (std::chrono::steady_clock::now() - st->last_write >= heartbeat) {
    if (!write(": heartbeat\n\n")) return false;
  }
  return sink.is_writable();
}

}  // namespace

bool is_terminal_status(const std::string& status) {
  return status == "succeeded" || status == "failed" || status == "cancelled";
}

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
              {"cancel", "/runs/" + row.id + "/cancel"}}}};
  if (!row.failure_reason.empty()) j["failure_reason"] = row.failure_reason;
  return j;
}

Api::Api(Backend& backend, ApiConfig config)
    : backend_(backend), config_(std::move(config)), started_(std::chrono::steady_clock::now()) {
  build_routes();
}

void Api::install(httplib::Server& server) {
  // Headroom: every stream slot, plus room for ordinary and idle keep-alive connections.
  const auto max_threads = static_cast<std::size_t>(config_.max_streams) + 64;
  server.new_task_queue = [max_threads] { return new ElasticPool(8, max_threads); };
  server.set_payload_max_length(config_.max_body_bytes);
  server.set_keep_alive_timeout(2);  // short: idle connections hold a worker
  server.set_keep_alive_max_count(100);
  server.set_read_timeout(5, 0);
  server.set_write_timeout(5, 0);
  server.set_tcp_nodelay(true);
  server.Get(".*", [this](const Request& q, Response& r) { dispatch(q, r); });
  server.Post(".*", [this](const Request& q, Response& r) { dispatch(q, r); });
  server.Put(".*", [this](const Request& q, Response& r) { dispatch(q, r); });
  server.Patch(".*", [this](const Request& q, Response& r) { dispatch(q, r); });
  server.Delete(".*", [this](const Request& q, Response& r) { dispatch(q, r); });
  server.Options(".*", [this](const Request& q, Response& r) { dispatch(q, r); });
  // `curl -X POST URL` sends no Content-Length; cpp-httplib 0.11.4 would answer 400 before
  // routing. Such a request has an empty body: route it from here.
  server.set_pre_routing_handler([this](const Request& req, Response& res) {
    if ((req.method == "POST" || req.method == "PUT" || req.method == "PATCH") && !req.has_header("Content-Length") &&
        !req.has_header("Transfer-Encoding")) {
      dispatch(req, res);
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  server.set_exception_handler([](const Request& req, Response& res, std::exception_ptr ep) {
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "granulard: internal error on %s %s: %s\n", req.method.c_str(), req.path.c_str(), e.what());
    } catch (...) {
      std::fprintf(stderr, "granulard: internal error on %s %s\n", req.method.c_str(), req.path.c_str());
    }
    res.headers.clear();
    send_problem(res, 500, "Internal Server Error", "the daemon failed to answer this request; see its log");
  });
  // cpp-httplib's own errors (413 from the payload limit, 400 for unparsable requests)
  // come here with an empty body; handler-made problems are left alone.
  server.set_error_handler([](const Request&, Response& res) {
    if (!res.body.empty()) return;
    std::string detail = status_title(res.status);
    if (res.status == 413) detail = "the request body is larger than this daemon accepts (--max-body)";
    send_problem(res, res.status, status_title(res.status), detail);
  });
}

void Api::dispatch(const Request& req, Response& res) {
  const auto m = router_.match(req.method, req.path);
  const bool open_route = req.path == "/health" || req.path == "/openapi.json";
  if (!config_.token.empty() && !open_route) {
    const auto auth = req.get_header_value("Authorization");
    const std::string prefix = "Bearer ";
    if (auth.compare(0, prefix.size(), prefix) != 0 || !constant_time_equal(auth.substr(prefix.size()), config_.token)) {
      res.set_header("WWW-Authenticate", "Bearer realm=\"granulard\"");
      param_problem(res, 401, "Authorization", "a bearer token is required: Authorization: Bearer <token>");
      return;
    }
  }
  if (!m.route) {
    if (m.allowed.empty()) {
      send_problem(res, 404, "Not Found", "no such route: " + req.path.substr(0, 200) + " (see /openapi.json)");
    } else {
      std::string allow;
      for (const auto& a : m.allowed) allow += (allow.empty() ? "" : ", ") + a;
      res.set_header("Allow", allow);
      send_problem(res, 405, "Method Not Allowed", req.method + " is not allowed here; allowed: " + allow);
    }
    return;
  }
  // cpp-httplib merges an x-www-form-urlencoded body (curl -d's default) into params;
  // only the query string counts as query parameters here.
  if (req.method == "POST" && req.get_header_value("Content-Type").rfind("application/x-www-form-urlencoded", 0) == 0) {
    Request copy = req;
    copy.params.clear();
    const auto q = req.target.find('?');
    if (q != std::string::npos) httplib::detail::parse_query_text(req.target.substr(q + 1), copy.params);
    return m.route->handler(copy, res, m.params);
  }
  m.route->handler(req, res, m.params);
}

void Api::build_routes() {
  // Loads a run or answers 404; used by every /runs/{id}... route.
  auto load_run = [this](const std::string& id, Response& res) -> std::optional<storage::RunRow> {
    if (!valid_run_id(id)) {
      param_problem(res, 404, "id", "no run with this id");
      return std::nullopt;
    }
    auto row = backend_.store().run(id);
    if (!row) param_problem(res, 404, "id", "no run with id " + id);
    return row;
  };

  router_.add("GET", "/health", [this](const Request& req, Response& res, const PathParams&) {
    if (!check_query(req, res, {})) return;
    json j = {{"status", backend_.stopping() ? "stopping" : "ok"},
              {"engine_version", std::string(engine::engine_version())},
              {"schema_version", backend_.store().schema_version()},
              {"streams", streams_.load()},
              {"max_streams", config_.max_streams},
              {"uptime_seconds",
               std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count()}};
    j["scheduler"] = backend_.stats();
    send_json(res, 200, j);
  });

  router_.add("GET", "/openapi.json", [](const Request& req, Response& res, const PathParams&) {
    if (!check_query(req, res, {})) return;
    send_json(res, 200, openapi_document());
  });

  router_.add("GET", "/scenarios", [](const Request& req, Response& res, const PathParams&) {
    if (!check_query(req, res, {})) return;
    json list = json::array();
    for (const auto& s : scenes::scene_names()) list.push_back(scenario_json(s));
    send_json(res, 200, {{"scenarios", list}});
  });

  router_.add("GET", "/scenarios/{name}", [](const Request& req, Response& res, const PathParams& p) {
    if (!check_query(req, res, {})) return;
    if (!scenes::find_scene(p[0]))
      return param_problem(res, 404, "name", "no such scenario; known: " + join_names(scenes::scene_names()));
    send_json(res, 200, scenario_json(p[0]));
  });

  router_.add("POST", "/runs", [this](const Request& req, Response& res, const PathParams&) {
    if (!check_query(req, res, {"dry_run"})) return;
    bool dry = false;
    if (req.has_param("dry_run")) {
      const auto v = req.get_param_value("dry_run");
      if (v == "true" || v == "1" || v.empty())
        dry = true;
      else if (v != "false" && v != "0")
        return param_problem(res, 400, "dry_run", "must be true or false");
    }
    const auto ctype = req.get_header_value("Content-Type");
    const auto base = ctype.substr(0, ctype.find(';'));
    // curl -d sends x-www-form-urlencoded unless told otherwise; the body still has to be JSON.
    if (!base.empty() && base != kJson && base != "application/x-www-form-urlencoded" &&
        !(base.size() > 5 && base.compare(base.size() - 5, 5, "+json") == 0))
      return param_problem(res, 415, "Content-Type", "send the run as application/json");

    const auto parsed = parse_run_request(req.body, config_.run_limits);
    if (const auto* p = std::get_if<Problem>(&parsed)) return send_problem(res, *p);
    const auto& run = std::get<ParsedRequest>(parsed);

    const auto est = scenes::estimate(run.params);
    if (const auto* be = std::get_if<scenes::BuildError>(&est))
      return send_problem(res, field_problem(422, "Scene cannot be built", {{be->pointer, "", be->message}}));
    const auto& e = std::get<scenes::Estimate>(est);
    if (e.steps > config_.run_limits.max_steps) {
      // A tolerance-chosen dt is what makes the steps; name it then, not the duration.
      const bool by_tolerance = e.dt_source == "tolerance";
      char dt_text[32];
      std::snprintf(dt_text, sizeof dt_text, "%.3g", e.dt);
      return send_problem(res, field_problem(422, "Limit exceeded",
                                             {{by_tolerance ? "/integrator/tolerance" : "/duration/sim_time", "",
                                               "the run would take " + std::to_string(e.steps) + " steps" +
                                                   (by_tolerance ? std::string(" at the dt = ") + dt_text + " this tolerance needs" : "") +
                                                   "; this daemon accepts at most " + std::to_string(config_.run_limits.max_steps) +
                                                   (by_tolerance ? " (loosen the tolerance, shorten the duration or raise --max-steps)"
                                                                 : " (shorten the duration or raise --max-steps)")}}));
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
    const auto identical = backend_.store().find_by_hash(run.param_hash);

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
      auto row = backend_.store().run(id);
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
                                "the run queue is full (" + std::to_string(config_.max_queued) +
                                    " queued); retry later or raise --max-queued"));
    };

    if (!has_key) {
      const auto id = backend_.submit(run);
      if (!id) return queue_full();
      return answer(*id, false);
    }
    // Same key, same body: the same run; same key, another body: 422.
    const auto body_hash = sha256_hex(canonical_body(req.body));
    std::lock_guard lock(idempotency_mutex_);
    if (const auto prior = backend_.store().idempotency(key)) {
      if (prior->second != body_hash)
        return param_problem(res, 422, "Idempotency-Key", "this key was used with a different request body");
      return answer(prior->first, true);
    }
    const auto id = backend_.submit(run);
    if (!id) return queue_full();
    backend_.store().put_idempotency(key, body_hash, *id);
    answer(*id, false);
  });

  router_.add("GET", "/runs", [this](const Request& req, Response& res, const PathParams&) {
    storage::RunFilter f;
    std::set<std::string> param_keys;
    for (const auto& s : scenes::scene_names())
      for (const auto& info : scenes::parameter_table(s)) {
        std::string dotted = info.pointer.substr(1);
        std::replace(dotted.begin(), dotted.end(), '/', '.');
        param_keys.insert(dotted);
      }
    param_keys.insert("seed");
    for (const auto& [key, value] : req.params) {
      if (req.get_param_value_count(key) > 1) return param_problem(res, 400, key, "given more than once");
      if (key == "scenario") {
        if (!scenes::find_scene(value))
          return param_problem(res, 400, key, "must be one of " + join_names(scenes::scene_names()));
        f.scenario = value;
      } else if (key == "status") {
        static const std::set<std::string> ok = {"queued", "running", "succeeded", "failed", "cancelled", "interrupted"};
        if (!ok.count(value))
          return param_problem(res, 400, key, "must be one of queued, running, succeeded, failed, cancelled, interrupted");
        f.status = value;
      } else if (key == "grain_model") {
        if (value != "composite" && value != "sphere") return param_problem(res, 400, key, "must be composite or sphere");
        f.grain_model = value;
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
                             "unknown query parameter; accepted: scenario, status, grain_model, page_size, page_token, "
                             "min.<param>, max.<param>, min.summary.<name>, max.summary.<name>");
      }
    }
    storage::RunPage page;
    try {
      page = backend_.store().list_runs(f);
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

  router_.add("GET", "/runs/{id}", [load_run](const Request& req, Response& res, const PathParams& p) {
    if (!check_query(req, res, {})) return;
    const auto row = load_run(p[0], res);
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

  router_.add("POST", "/runs/{id}/cancel", [this, load_run](const Request& req, Response& res, const PathParams& p) {
    if (!check_query(req, res, {})) return;
    if (!load_run(p[0], res)) return;
    switch (backend_.cancel(p[0])) {
      case CancelOutcome::not_found: return param_problem(res, 404, "id", "no run with id " + p[0]);
      case CancelOutcome::already_terminal: {
        const auto row = backend_.store().run(p[0]);
        Problem pr = problem(409, "Conflict", "the run has already finished; nothing to cancel");
        pr.extra = {{"run_id", p[0]}, {"current_state", row ? row->status : ""}};
        return send_problem(res, pr);
      }
      case CancelOutcome::requested: break;
    }
    const auto row = backend_.store().run(p[0]);
    json j = row ? run_to_json(*row) : json{{"id", p[0]}};
    j["cancel"] = "requested";
    res.set_header("Location", "/runs/" + p[0]);
    send_json(res, 202, j);
  });

  router_.add("GET", "/runs/{id}/events", [this, load_run](const Request& req, Response& res, const PathParams& p) {
    if (!check_query(req, res, {"after", "limit", "types"})) return;
    const auto row = load_run(p[0], res);
    if (!row) return;
    std::int64_t after = 0;
    if (req.has_param("after")) {
      const auto v = parse_int(req.get_param_value("after"));
      if (!v || *v < 0) return param_problem(res, 400, "after", "must be a non-negative event sequence number");
      after = *v;
    }
    // A reconnecting EventSource keeps its URL and adds Last-Event-ID, so the header wins.
    if (req.has_header("Last-Event-ID")) {
      const auto v = parse_int(req.get_header_value("Last-Event-ID"));
      if (!v || *v < 0) return param_problem(res, 400, "Last-Event-ID", "must be a non-negative event sequence number");
      after = *v;
    }
    std::set<std::string> types;
    if (req.has_param("types")) {
      std::stringstream ss(req.get_param_value("types"));
      std::string t;
      static const std::set<std::string> known = {"submitted", "started", "progress", "samples", "avalanche",
                                                  "warning", "checkpoint", "cancel_requested", "completed",
                                                  "failed", "cancelled", "interrupted", "resumed"};
      while (std::getline(ss, t, ','))
        if (!t.empty()) {
          if (!known.count(t)) return param_problem(res, 400, "types", "unknown event type '" + t.substr(0, 40) + "'");
          types.insert(t);
        }
    }
    const bool sse = req.get_header_value("Accept").find(kSse) != std::string::npos;
    if (!sse) {
      int limit = 100;
      if (req.has_param("limit")) {
        const auto v = parse_int(req.get_param_value("limit"));
        if (!v || *v < 1 || *v > 1000) return param_problem(res, 400, "limit", "must be an integer in [1, 1000]");
        limit = static_cast<int>(*v);
      }
      json events = json::array();
      std::int64_t cursor = after;
      bool more = true;
      // Filtered pages still advance the cursor over skipped events.
      while (static_cast<int>(events.size()) < limit && more) {
        const auto batch = backend_.store().events(p[0], cursor, limit);
        more = static_cast<int>(batch.size()) == limit;
        for (const auto& e : batch) {
          cursor = e.seq;
          if (types.empty() || types.count(e.type)) events.push_back(event_json(e));
          if (static_cast<int>(events.size()) >= limit) break;
        }
      }
      const auto now_row = backend_.store().run(p[0]);
      return send_json(res, 200,
                       {{"run_id", p[0]},
                        {"events", events},
                        {"next_after", cursor},
                        {"status", now_row ? now_row->status : row->status},
                        {"more", more}});
    }
    if (streams_.fetch_add(1) >= config_.max_streams) {
      --streams_;
      res.set_header("Retry-After", "5");
      return send_problem(res, problem(503, "Service Unavailable",
                                       "too many live streams (" + std::to_string(config_.max_streams) +
                                           "); retry later, or poll GET /runs/{id}/events without text/event-stream"));
    }
    auto st = std::shared_ptr<StreamState>(new StreamState{streams_, p[0], after, std::move(types)});
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Accel-Buffering", "no");
    Backend* backend = &backend_;
    const auto heartbeat = config_.heartbeat;
    const auto poll = config_.stream_poll;
    res.set_chunked_content_provider(
        kSse,
        [st, backend, heartbeat, poll](std::size_t, httplib::DataSink& sink) {
          // cpp-httplib does not catch exceptions from providers: end the stream instead.
          try {
            return sse_step(*st, *backend, heartbeat, poll, sink);
          } catch (const std::exception& e) {
            std::fprintf(stderr, "granulard: stream of run %s ended: %s\n", st->run_id.c_str(), e.what());
            return false;
          }
        },
        [st](bool) {});
  });

  router_.add("GET", "/runs/{id}/observables", [this, load_run](const Request& req, Response& res, const PathParams& p) {
    if (!check_query(req, res, {})) return;
    const auto row = load_run(p[0], res);
    if (!row) return;
    const auto stored = backend_.store().observable_names(p[0]);
    json list = json::array();
    std::set<std::string> seen;
    for (const auto& o : scene_observables(row->scenario)) {
      seen.insert(o.name);
      const bool has = std::find(stored.begin(), stored.end(), o.name) != stored.end();
      list.push_back({{"name", o.name}, {"unit", o.unit}, {"description", o.description}, {"has_samples", has},
                      {"links", {{"series", "/runs/" + p[0] + "/observables/" + o.name},
                                 {"csv", "/runs/" + p[0] + "/observables/" + o.name + "?format=csv"},
                                 {"plot", "/runs/" + p[0] + "/plots/" + o.name + ".svg"}}}});
    }
    for (const auto& n : stored)
      if (!seen.count(n))
        list.push_back({{"name", n}, {"unit", ""}, {"description", ""}, {"has_samples", true},
                        {"links", {{"series", "/runs/" + p[0] + "/observables/" + n}}}});
    send_json(res, 200, {{"run_id", p[0]}, {"observables", list}});
  });

  auto known_observable = [this](const storage::RunRow& row, const std::string& name, std::string& unit) {
    if (const auto* o = find_observable(row.scenario, name)) {
      unit = o->unit;
      return true;
    }
    const auto stored = backend_.store().observable_names(row.id);
    return std::find(stored.begin(), stored.end(), name) != stored.end();
  };

  router_.add("GET", "/runs/{id}/observables/{name}",
              [this, load_run, known_observable](const Request& req, Response& res, const PathParams& p) {
                ObservableQuery q;
                if (!parse_observable_query(req, res, q, true)) return;
                const auto row = load_run(p[0], res);
                if (!row) return;
                std::string unit;
                if (!known_observable(*row, p[1], unit))
                  return param_problem(res, 404, "name", "no observable '" + p[1].substr(0, 60) + "' in this run; see /runs/" + p[0] + "/observables");
                json j = {{"run_id", p[0]}, {"name", p[1]}, {"unit", unit}};
                if (q.from) j["from"] = *q.from;
                if (q.to) j["to"] = *q.to;
                if (q.max_points) {
                  const auto buckets = backend_.store().series_buckets(p[0], p[1], q.from, q.to, *q.max_points);
                  if (q.csv) {
                    std::string csv = "t_start,t_end,min,max,mean,last,count\n";
                    for (const auto& b : buckets)
                      csv += fmt17(b.t_start) + "," + fmt17(b.t_end) + "," + fmt17(b.min) + "," + fmt17(b.max) + "," +
                             fmt17(b.mean) + "," + fmt17(b.last) + "," + std::to_string(b.count) + "\n";
                    res.status = 200;
                    return res.set_content(csv, "text/csv");
                  }
                  json arr = json::array();
                  for (const auto& b : buckets)
                    arr.push_back({{"t_start", b.t_start}, {"t_end", b.t_end}, {"min", b.min}, {"max", b.max},
                                   {"mean", b.mean}, {"last", b.last}, {"count", b.count}});
                  j["downsampled"] = true;
                  j["max_points"] = *q.max_points;
                  j["count"] = arr.size();
                  j["buckets"] = std::move(arr);
                  return send_json(res, 200, j);
                }
                const auto points = backend_.store().series(p[0], p[1], q.from, q.to);
                if (q.csv) {
                  std::string csv = "t,value\n";
                  csv.reserve(points.size() * 40 + 8);
                  for (const auto& pt : points) csv += fmt17(pt.t) + "," + fmt17(pt.value) + "\n";
                  res.status = 200;
                  return res.set_content(csv, "text/csv");
                }
                json arr = json::array();
                for (const auto& pt : points) arr.push_back({{"t", pt.t}, {"value", pt.value}});
                j["downsampled"] = false;
                j["count"] = arr.size();
                j["points"] = std::move(arr);
                send_json(res, 200, j);
              });

  router_.add("GET", "/runs/{id}/plots/{name}.svg",
              [this, load_run, known_observable](const Request& req, Response& res, const PathParams& p) {
                ObservableQuery q;
                if (!parse_observable_query(req, res, q, false)) return;
                const auto row = load_run(p[0], res);
                if (!row) return;
                std::string unit;
                if (!known_observable(*row, p[1], unit))
                  return param_problem(res, 404, "name", "no observable '" + p[1].substr(0, 60) + "' in this run; see /runs/" + p[0] + "/observables");
                // Plot the bucket means (and the envelope) so the SVG stays small for long runs.
                const auto buckets = backend_.store().series_buckets(p[0], p[1], q.from, q.to, q.max_points.value_or(1000));
                scenes::Series mean{p[1], {}, {}, {}, false};
                for (const auto& b : buckets) {
                  if (b.count == 0) continue;
                  mean.x.push_back(0.5 * (b.t_start + b.t_end));
                  mean.y.push_back(b.mean);
                }
                scenes::PlotSpec spec;
                spec.title = p[1] + " of run " + p[0] + " (" + row->scenario + ", " + row->grain_model + ")";
                spec.x_label = "t (T)";
                spec.y_label = unit.empty() ? p[1] : p[1] + " (" + unit + ")";
                spec.series.push_back(std::move(mean));
                res.status = 200;
                res.set_content(scenes::render_plot(spec), "image/svg+xml");
              });

  auto frame_of = [this, load_run](const Request& req, Response& res, const PathParams& p,
                                   std::optional<storage::RunRow>& row) -> std::optional<scenes::Frame> {
    if (!check_query(req, res, {"t"})) return std::nullopt;
    std::optional<double> t;
    if (req.has_param("t")) {
      t = parse_double(req.get_param_value("t"));
      if (!t) {
        param_problem(res, 400, "t", "must be a finite number (simulated time, unit T)");
        return std::nullopt;
      }
    }
    row = load_run(p[0], res);
    if (!row) return std::nullopt;
    const auto cp = t ? backend_.store().checkpoint_nearest(p[0], *t) : backend_.store().latest_checkpoint(p[0]);
    if (!cp) {
      Problem pr = problem(404, "Not Found", "no saved state of this run yet; states are saved periodically and at the end");
      pr.extra = {{"run_id", p[0]}, {"current_state", row->status}};
      send_problem(res, pr);
      return std::nullopt;
    }
    const auto params = params_from_json(parse_or(row->params, json::object()));
    return scenes::ScenarioRun::restore(params, cp->blob).frame();
  };

  router_.add("GET", "/runs/{id}/snapshot.svg", [frame_of](const Request& req, Response& res, const PathParams& p) {
    std::optional<storage::RunRow> row;
    const auto frame = frame_of(req, res, p, row);
    if (!frame) return;
    res.status = 200;
    // render_snapshot appends the frame's time to the title.
    res.set_content(scenes::render_snapshot(*frame, "run " + p[0] + " (" + row->scenario + ", " + row->grain_model + ")"),
                    "image/svg+xml");
  });

  router_.add("GET", "/runs/{id}/snapshot.xyz", [frame_of](const Request& req, Response& res, const PathParams& p) {
    std::optional<storage::RunRow> row;
    const auto frame = frame_of(req, res, p, row);
    if (!frame) return;
    res.status = 200;
    res.set_header("Content-Disposition", "attachment; filename=\"" + p[0] + ".xyz\"");
    res.set_content(xyz_of(*frame, p[0]), "chemical/x-xyz");
  });
}

}  // namespace granular::api
