# Studies tests: the pool, the sweeps and reproduce's options and dry run (no long runs).
add_executable(studies_test test_studies.cpp)
target_link_libraries(studies_test PRIVATE granular::studies granular::options GTest::gtest_main)
gtest_discover_tests(studies_test PROPERTIES LABELS "studies")
