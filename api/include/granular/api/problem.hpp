// RFC 9457 problem details: every error answer of the daemon is one of these.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace granular::api {

/// One offending input. Body fields are named by JSON pointer (RFC 6901); query
/// parameters, headers and path segments by name in `parameter`.
struct Issue {
  std::string pointer;    ///< JSON pointer into the request body ("" = whole body)
  std::string parameter;  ///< query parameter / header name when not a body field
  std::string detail;
};

struct Problem {
  int status = 400;
  std::string title;
  std::string detail;
  std::string type = "about:blank";
  std::vector<Issue> errors;
  nlohmann::json extra = nlohmann::json::object();  ///< extension members (run_id, ...)

  nlohmann::json to_json() const;
};

Problem problem(int status, std::string title, std::string detail);
Problem field_problem(int status, std::string title, std::vector<Issue> issues);
/// Standard reason phrase for a status code (for titles).
std::string status_title(int status);

inline constexpr const char* kProblemType = "application/problem+json";

}  // namespace granular::api
