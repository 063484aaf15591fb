# granular::api: JSON DTOs, validation, problem+json, routes (HTTP/JSON lives here).
add_library(granular_api
  src/placeholder.cpp
)
add_library(granular::api ALIAS granular_api)
target_include_directories(granular_api PUBLIC include)
target_link_libraries(granular_api PUBLIC granular::scenes granular::storage granular::options nlohmann_json::nlohmann_json PkgConfig::HTTPLIB)
