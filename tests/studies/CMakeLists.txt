# Studies tests: the pool, the sweeps, reproduce's options and dry run, and its resume from run files and budget (smoke plan, ~10 s).
add_executable(studies_test test_studies.cpp test_resume.cpp test_units.cpp test_paper_drum.cpp)
target_link_libraries(studies_test PRIVATE granular::studies granular::options nlohmann_json::nlohmann_json GTest::gtest_main)
# The standard study's committed run files: the plan must keep reading them (their keys).
target_compile_definitions(studies_test PRIVATE STANDARD_RUNS_DIR="${PROJECT_SOURCE_DIR}/docs/reproduction/standard/runs")
gtest_discover_tests(studies_test PROPERTIES LABELS "studies")
# reproduce --url on a daemon with the local executor: interrupted and rerun, no run
# submitted twice, the report identical to the in-process one (~20 s).
add_test(NAME studies.reproduce_url COMMAND ${CMAKE_SOURCE_DIR}/tests/slurm/reproduce.sh local $<TARGET_FILE:granulard>)
set_tests_properties(studies.reproduce_url PROPERTIES LABELS "studies;e2e" TIMEOUT 400)
