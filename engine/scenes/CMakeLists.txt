# granular::scenes: drum and heap scenes, observables, analysis, SVG. No JSON/HTTP/SQLite.
add_library(granular_scenes
  src/params.cpp
  src/analysis.cpp
  src/svg.cpp
  src/run.cpp
  src/sweeps.cpp
)
add_library(granular::scenes ALIAS granular_scenes)
target_include_directories(granular_scenes PUBLIC include)
target_link_libraries(granular_scenes PUBLIC granular::engine granular::options)
