# granular::bench: the benchmarks behind `granulard bench <name>` (Release build, JSON out).
# Public headers in include/granular/bench (the commands; the accuracy study, which
# tests/accuracy checks); the rest of this folder is private.
add_library(granular_bench
  throughput.cpp
  store.cpp
  api.cpp
  accuracy.cpp
  accuracy_study.cpp
  accuracy_stiff.cpp
  accuracy_implicit.cpp
  accuracy_effects.cpp
  stability.cpp
  peers.cpp
  stored.cpp
)
add_library(granular::bench ALIAS granular_bench)
target_include_directories(granular_bench PUBLIC include PRIVATE .)
# `bench api` runs an in-process daemon through the service's public header.
target_link_libraries(granular_bench PUBLIC granular::engine granular::options
  PRIVATE granular::service granular::api granular::plot granular::scenes granular::storage nlohmann_json::nlohmann_json)
