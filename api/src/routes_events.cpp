// GET /runs/{id}/events: JSON pages of a run's events, or a Server-Sent Events stream that
// replays from a cursor and then follows the run live.
#include <cstdio>
#include <memory>
#include <set>
#include <sstream>

#include "granular/api/api.hpp"
#include "routes.hpp"

namespace granular::api::detail {
namespace {

json event_json(const storage::EventRecord& e) {
  return {{"seq", e.seq},
          {"run_id", e.run_id},
          {"version", e.version},
          {"type", e.type},
          {"timestamp", iso_time(e.timestamp_ms)},
          {"payload", parse_or(e.payload, json::object())}};
}

// An event after which the run takes a final status (completed, failed, cancelled, or a
// declared type that ends a run): streams always send it, then end.
bool terminal_event(const storage::EventTypes& types, const std::string& type) {
  const auto* t = types.find(type);
  return t && storage::is_terminal_status(t->status_after);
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
    const bool ends = terminal_event(backend->store().event_types(), e.type);
    terminal = terminal || ends;
    if (!st->types.empty() && !st->types.count(e.type) && !ends) continue;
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

void add_event_routes(Router& router, const RouteContext& ctx) {
  router.add("GET", "/runs/{id}/events", [ctx](const Request& req, Response& res, const PathParams& p) {
    if (!check_query(req, res, {"after", "limit", "types"})) return;
    const auto row = ctx.load_run(p[0], res);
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
      const auto& known = ctx.backend.store().event_types();
      while (std::getline(ss, t, ','))
        if (!t.empty()) {
          if (!known.find(t))
            return param_problem(res, 400, "types", "unknown event type '" + t.substr(0, 40) + "'; known: " +
                                                        join_names(known.names()));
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
        const auto batch = ctx.backend.store().events(p[0], cursor, limit);
        more = static_cast<int>(batch.size()) == limit;
        for (const auto& e : batch) {
          cursor = e.seq;
          if (types.empty() || types.count(e.type)) events.push_back(event_json(e));
          if (static_cast<int>(events.size()) >= limit) break;
        }
      }
      const auto now_row = ctx.backend.store().run(p[0]);
      return send_json(res, 200,
                       {{"run_id", p[0]},
                        {"events", events},
                        {"next_after", cursor},
                        {"status", now_row ? now_row->status : row->status},
                        {"more", more}});
    }
    if (ctx.streams.fetch_add(1) >= ctx.config.max_streams) {
      --ctx.streams;
      res.set_header("Retry-After", "5");
      return send_problem(res, problem(503, "Service Unavailable",
                                       "too many live streams (" + std::to_string(ctx.config.max_streams) +
                                           "); retry later, or poll GET /runs/{id}/events without text/event-stream"));
    }
    auto st = std::shared_ptr<StreamState>(new StreamState{ctx.streams, p[0], after, std::move(types)});
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Accel-Buffering", "no");
    Backend* backend = &ctx.backend;
    const auto heartbeat = ctx.config.heartbeat;
    const auto poll = ctx.config.stream_poll;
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
}

}  // namespace granular::api::detail
