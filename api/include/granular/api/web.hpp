// The web app at "/" (api/web: HTML, CSS, JavaScript and Debian's dygraphs), built into the
// binary, and the routes that serve it. The page uses the public API only.
#pragma once

#include <span>
#include <string_view>

namespace granular::api {

class Router;

struct WebAsset {
  std::string_view path;          ///< URL path, e.g. "/" or "/static/app.js"
  std::string_view content_type;  ///< without charset: every file is UTF-8 text
  std::string_view body;
};

/// Every file of the web app (generated at build time by api/web/embed.cmake).
std::span<const WebAsset> web_assets();

/// GET "/" and GET "/static/{file}". They carry no data, so they need no token: the page
/// asks for it and sends it on its API requests.
void add_web_routes(Router& router);

}  // namespace granular::api
