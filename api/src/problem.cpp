#include "granular/api/problem.hpp"

namespace granular::api {

nlohmann::json Problem::to_json() const {
  nlohmann::json j = extra.is_object() ? extra : nlohmann::json::object();
  j["type"] = type;
  j["title"] = title.empty() ? status_title(status) : title;
  j["status"] = status;
  if (!detail.empty()) j["detail"] = detail;
  if (!errors.empty()) {
    auto arr = nlohmann::json::array();
    for (const auto& e : errors) {
      nlohmann::json item;
      if (!e.parameter.empty())
        item["parameter"] = e.parameter;
      else
        item["pointer"] = e.pointer;
      item["detail"] = e.detail;
      arr.push_back(std::move(item));
    }
    j["errors"] = std::move(arr);
    // The first offender at the top level too, so a one-line client can quote it.
    if (!errors.front().parameter.empty())
      j["parameter"] = errors.front().parameter;
    else
      j["pointer"] = errors.front().pointer;
  }
  return j;
}

Problem problem(int status, std::string title, std::string detail) {
  Problem p;
  p.status = status;
  p.title = std::move(title);
  p.detail = std::move(detail);
  return p;
}

Problem field_problem(int status, std::string title, std::vector<Issue> issues) {
  Problem p;
  p.status = status;
  p.title = std::move(title);
  p.errors = std::move(issues);
  if (!p.errors.empty()) {
    const auto& e = p.errors.front();
    const std::string where = !e.parameter.empty() ? e.parameter
                              : e.pointer.empty()  ? std::string("body")
                                                   : e.pointer;
    p.detail = where + ": " + e.detail;
    if (p.errors.size() > 1) p.detail += " (and " + std::to_string(p.errors.size() - 1) + " more)";
  }
  return p;
}

std::string status_title(int status) {
  switch (status) {
    case 200: return "OK";
    case 202: return "Accepted";
    case 304: return "Not Modified";
    case 400: return "Bad Request";
    case 401: return "Unauthorized";
    case 403: return "Forbidden";
    case 404: return "Not Found";
    case 405: return "Method Not Allowed";
    case 406: return "Not Acceptable";
    case 408: return "Request Timeout";
    case 409: return "Conflict";
    case 413: return "Content Too Large";
    case 414: return "URI Too Long";
    case 415: return "Unsupported Media Type";
    case 422: return "Unprocessable Content";
    case 429: return "Too Many Requests";
    case 500: return "Internal Server Error";
    case 503: return "Service Unavailable";
    default: return "Error";
  }
}

}  // namespace granular::api
