# granular::api: JSON DTOs, validation, problem+json, routes (HTTP/JSON lives here).
add_library(granular_api
  src/problem.cpp
  src/sha256.cpp
  src/request.cpp
  src/router.cpp
  src/http_pool.cpp
  src/http_util.cpp
  src/http_gate.cpp
  src/http_server.cpp
  src/volume.cpp
  src/api.cpp
  src/routes_health.cpp
  src/routes_scenarios.cpp
  src/routes_runs.cpp
  src/routes_events.cpp
  src/routes_observables.cpp
  src/routes_frames.cpp
  src/trajectory_format.cpp
  src/openapi.cpp
  src/openapi_frames.cpp
  src/web.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
)
add_library(granular::api ALIAS granular_api)
target_include_directories(granular_api PUBLIC include)
target_link_libraries(granular_api PUBLIC granular::scenes granular::storage granular::options nlohmann_json::nlohmann_json PkgConfig::HTTPLIB Threads::Threads PRIVATE granular::plot)

# The web app's files, built into the daemon. dygraphs comes from Debian (libjs-dygraphs).
find_file(DYGRAPH_JS dygraph.min.js PATHS /usr/share/javascript/dygraphs NO_DEFAULT_PATH REQUIRED)
find_file(DYGRAPH_CSS dygraph.min.css PATHS /usr/share/javascript/dygraphs NO_DEFAULT_PATH REQUIRED)
set(web_dir ${CMAKE_CURRENT_SOURCE_DIR}/web)
# url|content type|file, one entry per served file.
set(web_files
  "/|text/html|${web_dir}/index.html"
  "/static/app.js|text/javascript|${web_dir}/app.js"
  "/static/runs.js|text/javascript|${web_dir}/runs.js"
  "/static/frames.js|text/javascript|${web_dir}/frames.js"
  "/static/run.js|text/javascript|${web_dir}/run.js"
  "/static/submit.js|text/javascript|${web_dir}/submit.js"
  "/static/app.css|text/css|${web_dir}/app.css"
  "/static/dygraph.min.js|text/javascript|${DYGRAPH_JS}"
  "/static/dygraph.min.css|text/css|${DYGRAPH_CSS}")
string(JOIN "!" web_files_arg ${web_files})
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp -DFILES=${web_files_arg}
          -P ${web_dir}/embed.cmake
  DEPENDS ${web_dir}/index.html ${web_dir}/app.js ${web_dir}/runs.js ${web_dir}/frames.js ${web_dir}/run.js ${web_dir}/submit.js ${web_dir}/app.css ${DYGRAPH_JS} ${DYGRAPH_CSS} ${web_dir}/embed.cmake
  COMMENT "Embedding the web app"
  VERBATIM)
