// The checks every request passes before routing and before its body is read: Host and
// Origin against the daemon's own address (cross-site and DNS-rebinding requests), the body's
// media type and encoding, and a readable Content-Length.
#include "http_gate.hpp"

#include <algorithm>
#include <cctype>

namespace granular::api::detail {
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t") - a + 1);
}

Issue header_issue(const std::string& name, std::string detail) { return {"", name, std::move(detail)}; }

}  // namespace

std::vector<std::string> allowed_hosts(const ApiConfig& config, const std::string& bound_host) {
  std::vector<std::string> names = {"localhost", "127.0.0.1", "[::1]"};
  if (!bound_host.empty() && bound_host != "0.0.0.0" && bound_host != "::")
    names.push_back(bound_host.find(':') != std::string::npos && bound_host.front() != '[' ? "[" + bound_host + "]" : bound_host);
  std::vector<std::string> out;
  const std::string port = std::to_string(config.port);
  for (const auto& n : names) {
    out.push_back(lower(n) + ":" + port);
    if (config.port == 80) out.push_back(lower(n));
  }
  for (const auto& h : config.allowed_hosts) {
    // NAME or NAME:PORT ([v6]:PORT); a bare name means this daemon's port.
    const auto colon = h.rfind(':');
    const bool digits_after = colon != std::string::npos && colon + 1 < h.size() &&
                              std::all_of(h.begin() + static_cast<std::ptrdiff_t>(colon) + 1, h.end(),
                                          [](unsigned char c) { return std::isdigit(c); });
    const bool has_port = digits_after && (h.front() == '[' ? colon > 0 && h[colon - 1] == ']' : h.find(':') == colon);
    out.push_back(lower(has_port ? h : h + ":" + port));
  }
  return out;
}

std::optional<Problem> gate(const httplib::Request& req, const ApiConfig& config, const std::vector<std::string>& hosts) {
  // Host: required by HTTP/1.1 and one of the daemon's own names, so a page on another site
  // that rebinds its DNS name to 127.0.0.1 is refused.
  if (!req.has_header("Host")) {
    if (req.version == "HTTP/1.1")
      return field_problem(400, "Bad Request", {header_issue("Host", "HTTP/1.1 requires a Host header")});
  } else if (config.check_host) {
    const auto host = lower(trim(req.get_header_value("Host")));
    if (std::find(hosts.begin(), hosts.end(), host) == hosts.end())
      return field_problem(403, "Forbidden",
                           {header_issue("Host", "this daemon answers only for its own address (e.g. " + hosts.front() +
                                                     "); list other names with --allow-host")});
  }
  // Origin: a browser names the page that made the request; only the daemon's own pages
  // (the web app at /) may make one.
  if (req.has_header("Origin") && config.check_host) {
    const auto origin = lower(trim(req.get_header_value("Origin")));
    bool ok = false;
    for (const auto& h : hosts) ok = ok || origin == "http://" + h || origin == "https://" + h;
    if (!ok)
      return field_problem(403, "Forbidden",
                           {header_issue("Origin", "requests from other sites are refused; this daemon's own origin is http://" +
                                                       hosts.front() + " (list others with --allow-host)")});
  }
  // A Content-Length that is not a plain decimal number (e.g. -1 or 1e20) is refused here;
  // the HTTP library would close the connection without an answer.
  if (req.has_header("Content-Length")) {
    const auto cl = trim(req.get_header_value("Content-Length"));
    if (cl.empty() || cl.size() > 19 || !std::all_of(cl.begin(), cl.end(), [](unsigned char c) { return std::isdigit(c); }))
      return field_problem(400, "Bad Request", {header_issue("Content-Length", "must be a decimal number of bytes")});
    if (std::stoull(cl) > config.max_body_bytes)
      return field_problem(413, "Content Too Large",
                           {header_issue("Content-Length", "the body is larger than this daemon accepts (" +
                                                               std::to_string(config.max_body_bytes) + " bytes, --max-body)")});
  }
  const bool chunked = lower(req.get_header_value("Transfer-Encoding")).find("chunked") != std::string::npos;
  const bool has_body = chunked || (req.has_header("Content-Length") && trim(req.get_header_value("Content-Length")) != "0");
  // Compressed bodies are refused rather than inflated: their size on the wire says nothing
  // about the size they inflate to.
  if (req.has_header("Content-Encoding") && lower(trim(req.get_header_value("Content-Encoding"))) != "identity")
    return field_problem(415, "Unsupported Media Type",
                         {header_issue("Content-Encoding", "compressed request bodies are not accepted; send the body uncompressed")});
  // A body must be JSON: a form (which any web page can post without asking) is not a run.
  if (has_body) {
    const auto ctype = lower(trim(req.get_header_value("Content-Type")));
    const auto base = trim(ctype.substr(0, ctype.find(';')));
    const bool json = base == "application/json" || (base.size() > 5 && base.compare(base.size() - 5, 5, "+json") == 0);
    if (!json)
      return field_problem(415, "Unsupported Media Type",
                           {header_issue("Content-Type", "a request body must be sent as application/json" +
                                                             std::string(base.empty() ? " (none was given)" : ", got " + base.substr(0, 60)))});
  }
  return std::nullopt;
}

}  // namespace granular::api::detail
