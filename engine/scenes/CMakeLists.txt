# granular::scenes: the scene interface and registry, the shared run machinery, and one
# folder per scene (drum/, heap/, ...: every .cpp in them is built). No JSON/HTTP/SQLite.
# Paths relative to this folder, so that a checkout below a directory named src keeps its scenes.
file(GLOB scene_folder_sources RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
list(FILTER scene_folder_sources EXCLUDE REGEX "^(src|include)/")
add_library(granular_scenes
  src/params.cpp
  src/registry.cpp
  src/placement.cpp
  src/run.cpp
  src/checkpoint_v2.cpp
  src/estimate.cpp
  src/analysis.cpp
  src/steady_state.cpp
  ${scene_folder_sources}
)
add_library(granular::scenes ALIAS granular_scenes)
# The scene folders' headers are included as "drum/drum.hpp", "heap/heap.hpp", ...
target_include_directories(granular_scenes PUBLIC include ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(granular_scenes PUBLIC granular::engine granular::options)
