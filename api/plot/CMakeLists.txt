# granular::plot: SVG line plots and disk snapshots. Standard library only: it depends on no
# engine or scene target, so the API, the studies and the benchmarks can all draw with it.
add_library(granular_plot
  src/svg.cpp
)
add_library(granular::plot ALIAS granular_plot)
target_include_directories(granular_plot PUBLIC include)
target_link_libraries(granular_plot PUBLIC granular::options)
