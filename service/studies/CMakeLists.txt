# granular::studies: multi-run studies above the scenes (the paper's reproduction): the
# worker pool, the sweeps, their analysis and the files they write (CSV, SVG, markdown).
add_library(granular_studies
  src/pool.cpp
  src/sweeps.cpp
  src/plan.cpp
  src/plan_smoke.cpp
  src/report_common.cpp
  src/report_drum.cpp
  src/report_heap.cpp
  src/report_results.cpp
  src/reproduce.cpp
)
add_library(granular::studies ALIAS granular_studies)
target_include_directories(granular_studies PUBLIC include)
target_link_libraries(granular_studies PUBLIC granular::scenes granular::options PRIVATE granular::plot Threads::Threads)
