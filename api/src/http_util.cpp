// The HTTP helpers the route files share (answers, query checks, number parsing) and the
// run lookup every /runs/{id}... route starts with.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <ctime>

#include "routes.hpp"

namespace granular::api::detail {
namespace {

bool valid_run_id(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_';
  });
}

}  // namespace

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

std::optional<storage::RunRow> RouteContext::load_run(const std::string& id, Response& res) const {
  if (!valid_run_id(id)) {
    param_problem(res, 404, "id", "no run with this id");
    return std::nullopt;
  }
  auto row = backend.store().run(id);
  if (!row) param_problem(res, 404, "id", "no run with id " + id);
  return row;
}

}  // namespace granular::api::detail
