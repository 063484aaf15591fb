// Serves the built-in web app's files (web_assets(), generated from api/web at build time).
// Pages are tiny and change with the binary, so they are revalidated by ETag, never stale.
#include "granular/api/web.hpp"

#include <cstdint>
#include <cstdio>
#include <string>

#include "granular/api/problem.hpp"
#include "granular/api/router.hpp"

namespace granular::api {
namespace {

const WebAsset* find_asset(std::string_view path) {
  for (const auto& a : web_assets())
    if (a.path == path) return &a;
  return nullptr;
}

// FNV-1a of the body: a validator that changes when the file does.
std::string etag_of(std::string_view body) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : body) h = (h ^ c) * 1099511628211ull;
  char buf[24];
  std::snprintf(buf, sizeof buf, "\"%016llx\"", static_cast<unsigned long long>(h));
  return buf;
}

void serve(const WebAsset& asset, const httplib::Request& req, httplib::Response& res) {
  const std::string etag = etag_of(asset.body);
  res.set_header("ETag", etag);
  res.set_header("Cache-Control", "no-cache");
  res.set_header("X-Content-Type-Options", "nosniff");
  // The page loads nothing from elsewhere; say so to the browser as well.
  res.set_header("Content-Security-Policy",
                 "default-src 'self'; img-src 'self' blob: data:; style-src 'self' 'unsafe-inline'; "
                 "frame-ancestors 'none'");
  if (req.get_header_value("If-None-Match") == etag) {
    res.status = 304;
    return;
  }
  res.set_content(std::string(asset.body), std::string(asset.content_type) + "; charset=utf-8");
}

}  // namespace

void add_web_routes(Router& router) {
  router.add("GET", "/", [](const httplib::Request& req, httplib::Response& res, const PathParams&) {
    serve(*find_asset("/"), req, res);
  });
  router.add("GET", "/static/{file}", [](const httplib::Request& req, httplib::Response& res, const PathParams& p) {
    const WebAsset* asset = find_asset("/static/" + p.at(0));
    if (asset == nullptr) {
      res.status = 404;
      res.set_content(problem(404, status_title(404), "no such file of the web app: " + p.at(0).substr(0, 200)).to_json().dump(),
                      kProblemType);
      return;
    }
    serve(*asset, req, res);
  });
}

}  // namespace granular::api
