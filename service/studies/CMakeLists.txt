# granular::studies: multi-run studies above the scenes (the paper's reproduction): the
# worker pool, the sweeps, their analysis and the files they write (CSV, SVG, markdown, and
# one JSON file per finished run, so that a study resumes).
# build_id.cpp: the commit the library was built from, written into every run file; checked
# at every build (a target that always runs, rewriting the file only when the id changes).
set(build_id_cpp ${CMAKE_CURRENT_BINARY_DIR}/build_id.cpp)
add_custom_target(granular_studies_build_id
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${build_id_cpp} -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/build_id.cmake
  BYPRODUCTS ${build_id_cpp}
  COMMENT "")
add_library(granular_studies
  src/pool.cpp
  src/sweeps.cpp
  src/plan.cpp
  src/plan_smoke.cpp
  src/report_common.cpp
  src/report_drum.cpp
  src/report_heap.cpp
  src/report_results.cpp
  src/report_verdicts.cpp
  src/report_partial.cpp
  src/run_files.cpp
  src/partial_run.cpp
  src/reproduce.cpp
  src/units.cpp
  src/report_paper_drum.cpp
  src/report_units.cpp
  ${build_id_cpp}
)
add_dependencies(granular_studies granular_studies_build_id)
add_library(granular::studies ALIAS granular_studies)
target_include_directories(granular_studies PUBLIC include)
target_link_libraries(granular_studies PUBLIC granular::scenes granular::options PRIVATE granular::api granular::plot nlohmann_json::nlohmann_json Threads::Threads)
