# granular::bench: the benchmarks behind `granulard bench <name>` (Release build, JSON out).
add_library(granular_bench
  throughput.cpp
  store.cpp
  api.cpp
  accuracy.cpp
  accuracy_study.cpp
  accuracy_stiff.cpp
  accuracy_effects.cpp
)
add_library(granular::bench ALIAS granular_bench)
target_include_directories(granular_bench PUBLIC .)
target_link_libraries(granular_bench PUBLIC granular::api granular::plot granular::scenes granular::storage granular::engine granular::options nlohmann_json::nlohmann_json)
