# granular::api: JSON DTOs, validation, problem+json, routes (HTTP/JSON lives here).
add_library(granular_api
  src/problem.cpp
  src/sha256.cpp
  src/request.cpp
  src/router.cpp
  src/http_pool.cpp
  src/http_util.cpp
  src/api.cpp
  src/routes_health.cpp
  src/routes_scenarios.cpp
  src/routes_runs.cpp
  src/routes_events.cpp
  src/routes_observables.cpp
  src/openapi.cpp
)
add_library(granular::api ALIAS granular_api)
target_include_directories(granular_api PUBLIC include)
target_link_libraries(granular_api PUBLIC granular::scenes granular::storage granular::options nlohmann_json::nlohmann_json PkgConfig::HTTPLIB Threads::Threads)
