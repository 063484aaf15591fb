// A small router over cpp-httplib: OpenAPI-style patterns ("/runs/{id}"), 404 vs 405 with
// Allow, and a route list the OpenAPI test compares with the document.
#pragma once

#include <functional>
#include <regex>
#include <string>
#include <vector>

#include <httplib.h>

namespace granular::api {

using PathParams = std::vector<std::string>;
using RouteHandler = std::function<void(const httplib::Request&, httplib::Response&, const PathParams&)>;

struct Route {
  std::string method;   ///< GET, POST
  std::string pattern;  ///< OpenAPI path template
  RouteHandler handler;
  std::regex regex;
};

class Router {
 public:
  void add(std::string method, std::string pattern, RouteHandler handler);
  struct Match {
    const Route* route = nullptr;
    PathParams params;
    std::vector<std::string> allowed;  ///< methods for the path when route is null
  };
  Match match(const std::string& method, const std::string& path) const;
  const std::vector<Route>& routes() const { return routes_; }

 private:
  std::vector<Route> routes_;
};

}  // namespace granular::api
