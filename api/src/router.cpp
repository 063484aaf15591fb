#include "granular/api/router.hpp"

#include <algorithm>

namespace granular::api {

void Router::add(std::string method, std::string pattern, RouteHandler handler) {
  std::string re = "^";
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    const char c = pattern[i];
    if (c == '{') {
      i = pattern.find('}', i);
      re += "([^/]+?)";  // lazy, so "{name}.svg" leaves the suffix to the literal
    } else if (std::string_view(".+*?^$()[]|\\").find(c) != std::string_view::npos) {
      re += '\\';
      re += c;
    } else {
      re += c;
    }
  }
  re += "$";
  routes_.push_back({std::move(method), std::move(pattern), std::move(handler), std::regex(re)});
}

Router::Match Router::match(const std::string& method, const std::string& path) const {
  Match m;
  // HEAD is served by GET routes (cpp-httplib drops the body).
  const std::string& want = method == "HEAD" ? std::string("GET") : method;
  for (const auto& r : routes_) {
    std::smatch sm;
    if (!std::regex_match(path, sm, r.regex)) continue;
    if (r.method == want) {
      m.route = &r;
      m.params.clear();
      for (std::size_t i = 1; i < sm.size(); ++i) m.params.push_back(sm[i].str());
      return m;
    }
    if (std::find(m.allowed.begin(), m.allowed.end(), r.method) == m.allowed.end()) m.allowed.push_back(r.method);
  }
  return m;
}

}  // namespace granular::api
