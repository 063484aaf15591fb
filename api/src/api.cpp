// The Api object: installs the router on a cpp-httplib server (limits, timeouts, the
// elastic task queue, error and exception handlers) and dispatches with the token check.
#include <algorithm>
#include <cctype>
#include <cstdio>

#include "granular/api/api.hpp"
#include "granular/api/http_pool.hpp"
#include "granular/api/http_server.hpp"
#include "granular/api/web.hpp"
#include "http_gate.hpp"
#include "routes.hpp"

namespace granular::api {

using namespace detail;

Api::Api(Backend& backend, ApiConfig config)
    : backend_(backend), config_(std::move(config)), started_(std::chrono::steady_clock::now()) {
  const detail::RouteContext ctx{backend_, config_, streams_, idempotency_mutex_, started_, large_reads_};
  detail::add_health_routes(router_, ctx);
  detail::add_scenario_routes(router_, ctx);
  detail::add_run_routes(router_, ctx);
  detail::add_event_routes(router_, ctx);
  detail::add_observable_routes(router_, ctx);
  detail::add_frame_routes(router_, ctx);
  add_web_routes(router_);
  hosts_ = allowed_hosts(config_, "");
}

void Api::set_address(const std::string& host, int port) {
  config_.port = port;
  hosts_ = allowed_hosts(config_, host);
}

void Api::install(httplib::Server& server) {
  // Every stream slot, every incomplete request (the bound closes the oldest beyond it, so
  // they never hold more), and 32 threads for requests read in full whose handlers run: a
  // new connection always finds a thread to be counted (or to close the oldest) on.
  const auto max_threads = static_cast<std::size_t>(config_.max_streams + config_.max_pending) + 32;
  server.new_task_queue = [max_threads] { return new ElasticPool(8, max_threads); };
  if (auto* own = dynamic_cast<HttpServer*>(&server)) {
    auto limits = own->connection_limits();
    limits.request_deadline = config_.request_deadline;
    limits.max_pending_per_client = config_.max_pending_per_client;
    limits.max_pending = config_.max_pending;
    own->set_connection_limits(limits);
  }
  server.set_payload_max_length(config_.max_body_bytes);
  server.set_keep_alive_timeout(2);  // short: idle connections hold a worker
  server.set_keep_alive_max_count(100);
  server.set_read_timeout(5, 0);
  server.set_write_timeout(5, 0);
  server.set_tcp_nodelay(true);
  // Bodies are read here, counted as they arrive (chunked ones too: the library's own
  // limit only checks Content-Length), and refused past --max-body.
  auto with_body = [this](const Request& req, Response& res, const httplib::ContentReader& read) {
    std::string body;
    bool over = false;
    const bool ok = read([&](const char* data, std::size_t n) {
      if (body.size() + n > config_.max_body_bytes) return !(over = true);
      body.append(data, n);
      return true;
    });
    if (over || res.status == 413) {
      res.set_header("Connection", "close");
      return send_problem(res, field_problem(413, "Content Too Large",
                                             {{"", "", "the request body is larger than this daemon accepts (" +
                                                           std::to_string(config_.max_body_bytes) + " bytes, --max-body)"}}));
    }
    if (!ok && HttpServer::request_timed_out()) {
      res.set_header("Connection", "close");
      return send_problem(res, field_problem(408, "Request Timeout", {{"", "", timeout_detail()}}));
    }
    if (!ok) return send_problem(res, field_problem(400, "Bad Request", {{"", "", "the request body could not be read"}}));
    Request copy = req;
    copy.body = std::move(body);
    dispatch(copy, res);
  };
  server.Get(".*", [this](const Request& q, Response& r) { dispatch(q, r); });
  server.Post(".*", with_body);
  server.Put(".*", with_body);
  server.Patch(".*", with_body);
  server.Delete(".*", [this](const Request& q, Response& r) { dispatch(q, r); });
  server.Options(".*", [this](const Request& q, Response& r) { dispatch(q, r); });
  // Before routing and before any body is read: the gate (Host, Origin, media type,
  // encoding, length). A refused body is left unread, so the connection closes after.
  // `curl -X POST URL` sends no Content-Length; cpp-httplib 0.11.4 would answer 400 before
  // routing. Such a request has an empty body: route it from here.
  server.set_pre_routing_handler([this](const Request& req, Response& res) {
    if (auto p = gate(req, config_, hosts_)) {
      res.set_header("Connection", "close");
      send_problem(res, *p);
      return httplib::Server::HandlerResponse::Handled;
    }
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
  server.set_error_handler([this](const Request&, Response& res) {
    if (!res.body.empty()) return;
    if (HttpServer::request_timed_out()) {  // the headers did not arrive in time
      res.status = 408;
      res.set_header("Connection", "close");
      return send_problem(res, 408, status_title(408), timeout_detail());
    }
    std::string detail = status_title(res.status);
    if (res.status == 413) detail = "the request body is larger than this daemon accepts (--max-body)";
    if (res.status == 414) detail = "the request line (method, path and query) is longer than this daemon reads";
    send_problem(res, res.status, status_title(res.status), detail);
  });
}

std::string Api::timeout_detail() const {
  if (HttpServer::request_evicted())
    return "the request was closed before it arrived whole: " + std::to_string(config_.max_pending) +
           " newer incomplete requests were open (--max-pending)";
  char secs[32];
  std::snprintf(secs, sizeof secs, "%g", static_cast<double>(config_.request_deadline.count()) / 1000.0);
  return std::string("the request's headers and body did not arrive within ") + secs + " s (--request-timeout)";
}

void Api::dispatch(const Request& req, Response& res) {
  HttpServer::request_read();  // headers and body are in: the request deadline is over
  const auto m = router_.match(req.method, req.path);
  // The web app's files carry no data; the page asks for the token and sends it itself.
  const bool open_route = req.path == "/health" || req.path == "/openapi.json" || req.path == "/" ||
                          req.path.rfind("/static/", 0) == 0;
  if (!config_.token.empty() && !open_route) {
    const auto auth = req.get_header_value("Authorization");
    // The scheme is case-insensitive (RFC 9110 11.1): "bearer" is "Bearer".
    const std::string prefix = "bearer ";
    const bool scheme_ok = auth.size() >= prefix.size() &&
                           std::equal(prefix.begin(), prefix.end(), auth.begin(), [](char a, char b) {
                             return a == std::tolower(static_cast<unsigned char>(b));
                           });
    if (!scheme_ok || !constant_time_equal(auth.substr(prefix.size()), config_.token)) {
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
  m.route->handler(req, res, m.params);
}

}  // namespace granular::api
